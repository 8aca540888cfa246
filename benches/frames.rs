//! Build a 600 s field at 4 frames per second (2400 frames of 1280 x 800, a rally
//! target moving across the frame, every frame distinct), as `stmc build` does,
//! and write its outputs: time per frame (target < 10 ms on 2 cores), the
//! stages of one frame on one thread, and peak memory.
//!
//! `cargo bench --bench frames [-- FRAMES [max|value]]` (default 2400 max; 0:
//! only the stages of one frame).
//!
//! `cargo bench --bench frames -- pulse`: instead, `examples/pulse.stm`'s frames
//! (the whole field modulated by its background) on one thread, each sampled
//! directly and each scaled from one shared index (`SharedIndex`), the two
//! checked equal bit for bit.

use std::time::Instant;

use stmc::emit::bound::brightest_counted;
use stmc::emit::held_layers::HeldLayers;
use stmc::emit::sequence::{Frame, SharedIndex};
use stmc::ir::{BinOp, Code, Local};
use stmc::place::FieldModel;
use stmc::png::{Pixels, encode_fast};
use stmc::resolve::program::White;
use stmc::resolve::time::{Motion, Timeline};
use stmc::resolve::{self, SearchPath};
use stmc::source::Sources;

const PROGRAM: &str = "
use lenses
field moving {
  frame 1280 x 800 px
  pixel 5 um
  rally at (0, 0)
  lens a: turn 90 deg in lens at (-1.6 mm, 0.9 mm) radius 0.6 mm
}
";

/// Peak resident memory of this process, MB (Linux).
fn peak_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// CPU time of the calling thread so far, s (Linux: `/proc/thread-self/schedstat`,
/// nanoseconds on a CPU), which other processes' load does not inflate.
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}

/// CPU time of this process so far (all threads), s (Linux, 100 ticks per s).
fn cpu_s() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit_once(')').map_or("", |r| r.1);
    let f: Vec<f64> = rest
        .split_whitespace()
        .map(|x| x.parse().unwrap_or(0.0))
        .collect();
    (f.get(11).unwrap_or(&0.0) + f.get(12).unwrap_or(&0.0)) / 100.0
}

/// `examples/pulse.stm`'s frames, sampled directly and scaled from a shared index.
fn pulse() {
    let mut sources = Sources::new();
    let text = std::fs::read("examples/pulse.stm").expect("run from the repository root");
    let out = resolve::resolve_bytes(
        &mut sources,
        "pulse.stm",
        None,
        text,
        &SearchPath::default(),
    );
    assert!(!out.has_errors());
    let program = out.program;
    let field = &program.fields[0];
    let specs = field.timeline.as_ref().unwrap().frames();
    let base = FieldModel::new(&program, &field.at(0.0).field).unwrap();
    let models: Vec<FieldModel> = specs
        .iter()
        .map(|s| FieldModel::shown(&program, &field.at(s.sample_s), &base).unwrap())
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let bits = |f: &Frame| -> Vec<u64> { f.raster.values.iter().map(|v| v.to_bits()).collect() };
    let (direct_s, shared_s, same) = pool.install(|| {
        let c = thread_cpu_s();
        let direct: Vec<Vec<u64>> = models
            .iter()
            .map(|m| bits(&Frame::sample(field, m)))
            .collect();
        let direct_s = thread_cpu_s() - c;
        let c = thread_cpu_s();
        let shared = SharedIndex::of(field, &models, usize::MAX);
        let scaled: Vec<Vec<u64>> = (0..models.len())
            .map(|k| bits(&shared.frame(field, &models, k)))
            .collect();
        let shared_s = thread_cpu_s() - c;
        (direct_s, shared_s, direct == scaled)
    });
    assert!(same, "scaled frames differ from sampled ones");
    println!(
        "pulse.stm, {} frames of {} x {} on 1 thread, CPU: sampled {:.2} s ({:.0} ms per frame), scaled from one shared index {:.2} s ({:.1} ms per frame), bit for bit the same",
        models.len(),
        field.width_px,
        field.height_px,
        direct_s,
        direct_s * 1e3 / models.len() as f64,
        shared_s,
        shared_s * 1e3 / models.len() as f64
    );
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    if args.first().is_some_and(|a| a == "pulse") {
        pulse();
        return;
    }
    let frames: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(2400);
    let value = args.get(1).is_some_and(|a| a == "value");
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        "frames.stm",
        None,
        PROGRAM.into(),
        &SearchPath::default(),
    );
    assert!(!out.has_errors());
    let program = out.program;
    let mut field = program.fields[0].clone();
    // The rally target crosses 3 mm in 600 s: x = -1.5 mm + 5 um/s t.
    field.placements[0].motion = Motion {
        centre: Some([
            Code::Bin(
                BinOp::Add,
                Box::new(Code::Const(-1500.0)),
                Box::new(Code::Bin(
                    BinOp::Mul,
                    Box::new(Code::Const(3000.0 / 600.0)),
                    Box::new(Code::Local(Local::T)),
                )),
            ),
            Code::Const(0.0),
        ]),
        ..Motion::default()
    };
    if value {
        field.projector.white = White::Value(3.0);
    }
    field.timeline = Some(Timeline {
        background: None,
        phases: Vec::new(),
        cycle_from: None,
        frames_per_s: Some(4.0),
        frames_span: None,
        varies: true,
        horizon_s: frames as f64 / 4.0,
    });
    let threads = rayon::current_num_threads();

    // One frame's stages on one thread.
    let model = FieldModel::new(&program, &field.at(0.0).field).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    // CPU time of each stage on the pool's one thread, the mean of `REPS` runs
    // (the thread's CPU time is read to a scheduler tick, 4 ms).
    const REPS: usize = 8;
    let per = |c: f64| (thread_cpu_s() - c) / REPS as f64;
    // The next frame's model: the rally moved, the lens did not (`HeldLayers`).
    let next = FieldModel::new(&program, &field.at(0.25).field).unwrap();
    let (raster_s, (held_s, held_n), white_s, (bound_s, tiles), quant_s, enc8_s, enc16_s, sizes) =
        pool.install(|| {
            let c = thread_cpu_s();
            for _ in 1..REPS {
                std::hint::black_box(Frame::sample(&field, &model));
            }
            let frame = Frame::sample(&field, &model);
            let raster_s = per(c);
            // The raster as the timed build samples it, the lens's factors held.
            let held = HeldLayers::of(&field, &[&model, &next], usize::MAX);
            let c = thread_cpu_s();
            for _ in 1..REPS {
                std::hint::black_box(Frame::sample_on(&field, &model, None, &held));
            }
            let again = Frame::sample_on(&field, &model, None, &held);
            let held_s = per(c);
            let bits =
                |f: &Frame| -> Vec<u64> { f.raster.values.iter().map(|v| v.to_bits()).collect() };
            assert!(
                bits(&again) == bits(&frame),
                "held factors changed the raster"
            );
            let c = thread_cpu_s();
            for _ in 1..REPS {
                std::hint::black_box(frame.calibration(&field));
            }
            let cal = frame.calibration(&field);
            let white_s = per(c);
            // `white max` by branch and bound (the timed build's white pass): no
            // raster, only the tiles that can hold the brightest pixel.
            let c = thread_cpu_s();
            for _ in 1..REPS {
                std::hint::black_box(brightest_counted(&field, &model));
            }
            let (top, tiles) = brightest_counted(&field, &model).expect("the bound applies");
            let bound_s = per(c);
            assert_eq!(top.to_bits(), frame.white(&field).to_bits());
            let c = thread_cpu_s();
            for _ in 1..REPS {
                let copy = Frame {
                    raster: frame.raster.clone(),
                    inside: frame.inside.clone(),
                    virtual_coords: Vec::new(),
                };
                std::hint::black_box(copy.images(&field, &cal));
            }
            // (The copies above are part of the mean: a raster's clone is about 1 ms.)
            let (_, img) = frame.images(&field, &cal);
            let quant_s = per(c);
            let c = thread_cpu_s();
            for _ in 1..REPS {
                std::hint::black_box(encode_fast(1280, 800, Pixels::Gray8(&img.gray8)));
            }
            let p8 = encode_fast(1280, 800, Pixels::Gray8(&img.gray8));
            let enc8_s = per(c);
            let c = thread_cpu_s();
            for _ in 1..REPS {
                std::hint::black_box(encode_fast(1280, 800, Pixels::Gray16(&img.gray16)));
            }
            let p16 = encode_fast(1280, 800, Pixels::Gray16(&img.gray16));
            let enc16_s = per(c);
            (
                raster_s,
                (held_s, held.len()),
                white_s,
                (bound_s, tiles),
                quant_s,
                enc8_s,
                enc16_s,
                (p8.len(), p16.len()),
            )
        });
    println!(
        "one frame on 1 thread, CPU (mean of {REPS}): raster {:.1} ms ({:.1} ms with {} layer's factors held), white {:.1} ms (bounded, no raster: {:.2} ms, {} of {} tiles sampled), quantise {:.1} ms, encode 8-bit {:.1} ms ({} kB), 16-bit {:.1} ms ({} kB)",
        raster_s * 1e3,
        held_s * 1e3,
        held_n,
        white_s * 1e3,
        bound_s * 1e3,
        tiles.0,
        tiles.1,
        quant_s * 1e3,
        enc8_s * 1e3,
        sizes.0 / 1000,
        enc16_s * 1e3,
        sizes.1 / 1000
    );

    if frames == 0 {
        return;
    }
    let (c, cpu) = (Instant::now(), cpu_s());
    let built =
        stmc::build::build_field(&program, &field, &|| {}).unwrap_or_else(|e| panic!("{e:?}"));
    let build_s = c.elapsed().as_secs_f64();
    let build_cpu = cpu_s() - cpu;
    let n = built.sequence.as_ref().unwrap().specs.len();
    assert_eq!(n, frames);
    let t = &built.timings;
    let dir = std::env::temp_dir().join(format!("stmc-bench-frames-{}", std::process::id()));
    let c = Instant::now();
    built.write(&field, &dir).unwrap();
    let write_s = c.elapsed().as_secs_f64();
    let bytes: u64 = std::fs::read_dir(dir.join("moving.frames"))
        .unwrap()
        .flatten()
        .map(|e| e.metadata().unwrap().len())
        .sum();
    let preview = std::fs::metadata(dir.join("moving.apng")).unwrap().len();
    std::fs::remove_dir_all(&dir).ok();
    println!(
        "{n} frames of 1280 x 800 on {threads} threads, white {}: build {:.2} ms per frame wall, {:.2} ms CPU (check {:.2}, emit {:.2}), write {:.2} ms per frame; frames {:.0} MB on disk, preview {} kB; peak memory {:.0} MB",
        if value { "value (one pass)" } else { "max" },
        build_s * 1e3 / n as f64,
        build_cpu * 1e3 / n as f64,
        t.check * 1e3 / n as f64,
        t.emit * 1e3 / n as f64,
        write_s * 1e3 / n as f64,
        bytes as f64 / 1e6,
        preview / 1000,
        peak_mb().unwrap_or(f64::NAN)
    );
}
