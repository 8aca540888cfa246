//! Frame sequences of fields that vary in time (issue 12): the frame index, frames
//! equal to static builds byte for byte, one calibration, per-frame checks, whole
//! output sets. The IR is built by hand (a static program resolved, then phases
//! and motion set in Rust) until the language has the syntax.

mod common;

use std::path::Path;

use stmc::build::{Built, build_field};
use stmc::emit::sequence::{Distinct, FramesIndex};
use stmc::ir::{BinOp, Code, Local};
use stmc::png::{Pixels, encode_fast};
use stmc::resolve::program::{Field, Placed, Program, White};
use stmc::resolve::time::{Motion, Phase, Timeline};
use stmc::resolve::{self, SearchPath};
use stmc::source::Sources;

const LENSES: &str = "use lenses

field seq {
  frame 80 x 50 px
  pixel 40 um
  background 1
  lens a: turn 90 deg in lens at (-0.8 mm, 0) radius 0.5 mm
  lens b: turn 90 deg in lens at (0.8 mm, 0) radius 0.5 mm
  rally at (0, 0)
  lens x: turn 45 deg in lens at (-0.5 mm, 0) radius 0.4 mm
}
";

fn compile(src: &str) -> (Program, Sources) {
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        "seq.stm",
        None,
        src.as_bytes().to_vec(),
        &SearchPath::default(),
    );
    assert!(
        !out.has_errors(),
        "{}",
        common::render(&out.diagnostics, &sources)
    );
    (out.program, sources)
}

fn phase(
    name: &str,
    start: f64,
    d: f64,
    fade: f64,
    varies: bool,
    placements: Vec<Placed>,
) -> Phase {
    let span = placements[0].span;
    Phase {
        name: name.into(),
        start_s: start,
        duration_s: Some(d),
        fade_in_s: fade,
        placements,
        region_placements: Vec::new(),
        varies,
        span,
    }
}

/// `x0 + u t` (µm, µm/s).
fn moving(x0: f64, u: f64) -> Code {
    Code::Bin(
        BinOp::Add,
        Box::new(Code::Const(x0)),
        Box::new(Code::Bin(
            BinOp::Mul,
            Box::new(Code::Const(u)),
            Box::new(Code::Local(Local::T)),
        )),
    )
}

/// Phases `a` (lens a, 10 s), `b` (lens b, 10 s), `c` (a rally moving at
/// 100 µm/s, 1 s at 4 frames/s), `d` (lens a again, 2 s, faded into over 1 s).
fn relay() -> (Program, Sources, Field) {
    let (program, sources) = compile(LENSES);
    let mut field = program.fields[0].clone();
    let ps = std::mem::take(&mut field.placements);
    let (a, b, mut rally) = (ps[0].clone(), ps[1].clone(), ps[2].clone());
    rally.motion = Motion {
        centre: Some([moving(-500.0, 100.0), Code::Const(0.0)]),
        ..Motion::default()
    };
    field.timeline = Some(Timeline {
        background: None,
        phases: vec![
            phase("a", 0.0, 10.0, 0.0, false, vec![a.clone()]),
            phase("b", 10.0, 10.0, 0.0, false, vec![b]),
            phase("c", 20.0, 1.0, 0.0, true, vec![rally]),
            phase("d", 21.0, 2.0, 1.0, true, vec![a]),
        ],
        cycle_from: None,
        frames_per_s: Some(4.0),
        frames_span: None,
        varies: true,
        horizon_s: 23.0,
    });
    (program, sources, field)
}

fn build(program: &Program, field: &Field) -> Built {
    match build_field(program, field, &|| {}) {
        Ok(b) => b,
        Err(e) => panic!("{e:?}"),
    }
}

fn temp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("stmc-frames-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn gray8(png: &[u8]) -> Vec<u8> {
    image::load_from_memory(png).unwrap().to_luma8().into_raw()
}

fn gray16(png: &[u8]) -> Vec<u16> {
    image::load_from_memory(png).unwrap().to_luma16().into_raw()
}

#[test]
fn the_frame_index_round_trips_and_matches_the_timeline() {
    let (program, _, field) = relay();
    let built = build(&program, &field);
    let dir = temp("index");
    let written = built.write(&field, &dir).unwrap();
    let names: Vec<String> = written
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "seq.frames.json",
            "seq.apng",
            "seq.report.json",
            "seq.report.md",
            "seq.paths.png",
            "seq.frames"
        ]
    );
    // No single image stands for a sequence.
    assert!(!dir.join("seq.png").exists());
    let text = std::fs::read_to_string(dir.join("seq.frames.json")).unwrap();
    let index: FramesIndex = serde_json::from_str(&text).unwrap();
    assert_eq!(index.to_json(), text, "deterministic and complete");
    let tl = field.timeline.as_ref().unwrap();
    let specs = tl.frames();
    // a, b: one frame each; c: 4 frames of 0.25 s; d: 8.
    assert_eq!(specs.len(), 14);
    assert_eq!(index.frames.len(), specs.len());
    for (e, s) in index.frames.iter().zip(&specs) {
        assert_eq!(e.index, s.index);
        assert_eq!(e.start_s, s.start_s);
        assert_eq!(e.duration_s, s.duration_s);
        assert_eq!(
            e.phase.as_deref(),
            s.phase.map(|k| tl.phases[k].name.as_str())
        );
        assert_eq!(e.file, format!("{:04}.png", s.index));
        assert!(dir.join("seq.frames").join(&e.file).is_file());
        assert!(dir.join("seq.frames").join(&e.file16).is_file());
    }
    assert_eq!(
        std::fs::read_dir(dir.join("seq.frames")).unwrap().count(),
        28
    );
    assert_eq!(
        (index.width_px, index.height_px, index.pixel_um),
        (80, 50, 40.0)
    );
    assert_eq!(index.duration_s, 23.0);
    assert_eq!(index.loop_from, None);
    // The preview is an animated PNG: an `acTL` chunk before the image data.
    let apng = std::fs::read(dir.join("seq.apng")).unwrap();
    let actl = apng.windows(4).position(|w| w == b"acTL").unwrap();
    let idat = apng.windows(4).position(|w| w == b"IDAT").unwrap();
    assert!(actl < idat);
    std::fs::remove_dir_all(&dir).ok();
}

/// Every frame outside a fade is the static build of the field its phase shows
/// at that frame's time, with the sequence's white, to the byte (8-bit and
/// 16-bit, the 8-bit dithered as configured); a fade frame is the blend of the
/// two static fields' intensities, quantised with the same calibration.
#[test]
fn every_frame_is_the_static_build_of_its_phase() {
    for dither in ["", "  projector dither diffusion\n"] {
        let src = LENSES.replace("  background 1\n", &format!("  background 1\n{dither}"));
        let (program, _, mut field) = relay_from(&src);
        field.projector.white = White::Max;
        let built = build(&program, &field);
        let seq = built.sequence.as_ref().unwrap();
        let white = seq.index.white;
        assert_eq!(built.images.calibration.white, white);
        let tl = field.timeline.as_ref().unwrap();
        let mut whites = Vec::new();
        for s in &seq.specs {
            let i = seq.distinct.image_of[s.index];
            let (png8, png16) = (&seq.frames.png8(i), &seq.frames.png16(i));
            let shown = field.at(s.sample_s);
            let mut alone = shown.field.clone();
            alone.projector.white = White::Value(white);
            let b = build(&program, &alone);
            let (w, h) = (b.raster.width, b.raster.height);
            match &shown.fading_from {
                None => {
                    let mut max = alone.clone();
                    max.projector.white = White::Max;
                    whites.push(build(&program, &max).images.calibration.white);
                    assert_eq!(gray8(png8), b.images.gray8, "frame {}", s.index);
                    assert_eq!(gray16(png16), b.images.gray16, "frame {}", s.index);
                    // The frame's files are these images, encoded for sequences.
                    assert_eq!(*png8, encode_fast(w, h, Pixels::Gray8(&b.images.gray8)));
                    assert_eq!(*png16, encode_fast(w, h, Pixels::Gray16(&b.images.gray16)));
                }
                Some((from, a)) => {
                    assert!(tl.phases[s.phase.unwrap()].fade_in_s > 0.0);
                    let mut from = from.clone();
                    from.projector.white = White::Value(white);
                    let f = build(&program, &from);
                    let mut blend = b.raster.clone();
                    for (v, u) in blend.values.iter_mut().zip(&f.raster.values) {
                        *v = (1.0 - a) * u + a * *v;
                    }
                    let want = stmc::emit::Images::new(
                        &blend,
                        &vec![true; w * h],
                        b.images.calibration.clone(),
                        field.projector.dither,
                    );
                    whites.push(stmc::emit::calibrate(&field.projector, &blend).white);
                    assert_ne!(want.gray8, b.images.gray8, "the fade shows");
                    assert_eq!(gray8(png8), want.gray8, "fade frame {}", s.index);
                    assert_eq!(gray16(png16), want.gray16, "fade frame {}", s.index);
                }
            }
        }
        // `white max`: the brightest frame's white, which is a white some frame chose.
        let max = whites.iter().copied().fold(0.0, f64::max);
        assert_eq!(white, max);
        assert!(
            whites.iter().any(|&w| w < max),
            "frames differ in brightness"
        );
    }
}

fn relay_from(src: &str) -> (Program, Sources, Field) {
    let (program, sources) = compile(src);
    let (_, _, mut field) = relay();
    let f = &program.fields[0];
    field.projector = f.projector.clone();
    (program, sources, field)
}

#[test]
fn frames_identical_by_construction_are_rendered_once() {
    let (program, _, mut field) = relay();
    let tl = field.timeline.as_mut().unwrap();
    // Two passes of a cycle of a and b: four frames, two images.
    tl.phases.truncate(2);
    tl.cycle_from = Some(0);
    tl.varies = false;
    tl.horizon_s = 40.0;
    let specs = tl.frames();
    assert_eq!(specs.len(), 4);
    let d = Distinct::of(&field, field.timeline.as_ref().unwrap(), &specs);
    assert_eq!(d.image_of, [0, 1, 0, 1]);
    assert_eq!(d.first, [0, 1]);
    let built = build(&program, &field);
    let seq = built.sequence.as_ref().unwrap();
    assert_eq!(seq.frames.len(), 2);
    let lp = seq.index.loop_from.as_ref().unwrap();
    assert_eq!((lp.frame, lp.start_s, lp.period_s), (0, 0.0, 20.0));
    // The varying phase of the relay: each of its frames is its own image.
    let (_, _, field) = relay();
    let tl = field.timeline.as_ref().unwrap();
    let d = Distinct::of(&field, tl, &tl.frames());
    assert_eq!(d.first.len(), 14);
}

/// A phase whose lens overlaps a lens that holds throughout: the error names the
/// phase and the time, once, and nothing is built.
#[test]
fn a_frame_that_fails_its_check_names_phase_and_time() {
    let (program, sources) = compile(LENSES);
    let mut field = program.fields[0].clone();
    let ps = std::mem::take(&mut field.placements);
    field.placements = vec![ps[0].clone()];
    let x = ps[3].clone();
    field.timeline = Some(Timeline {
        background: None,
        phases: vec![
            phase("a", 0.0, 600.0, 0.0, false, vec![ps[1].clone()]),
            phase("b", 600.0, 24.0, 0.0, false, vec![x]),
        ],
        cycle_from: None,
        frames_per_s: None,
        frames_span: None,
        varies: false,
        horizon_s: 624.0,
    });
    let errors = match build_field(&program, &field, &|| {}) {
        Ok(_) => panic!("the overlap in phase b is an error"),
        Err(e) => e,
    };
    let rendered = common::render(&errors, &sources);
    // `stmc check` runs the same per-frame checks.
    assert_eq!(
        common::render(&stmc::build::check_field(&program, &field), &sources),
        rendered
    );
    insta::assert_snapshot!(rendered);
}

/// A set that cannot be written leaves the previous one whole: no frame of the new
/// sequence appears.
#[test]
fn a_failed_write_leaves_the_previous_sequence() {
    let (program, _, field) = relay();
    let built = build(&program, &field);
    let dir = temp("whole");
    built.write(&field, &dir).unwrap();
    let before = std::fs::read(dir.join("seq.frames/0000.png")).unwrap();
    let index = std::fs::read(dir.join("seq.frames.json")).unwrap();
    // A different sequence (lens b first), and a directory in the way of its report.
    let (_, _, mut other) = relay();
    other.timeline.as_mut().unwrap().phases.swap(0, 1);
    let tl = other.timeline.as_mut().unwrap();
    (tl.phases[0].start_s, tl.phases[1].start_s) = (0.0, 10.0);
    let rebuilt = build(&program, &other);
    std::fs::remove_file(dir.join("seq.report.md")).unwrap();
    std::fs::create_dir(dir.join("seq.report.md")).unwrap();
    assert!(rebuilt.write(&other, &dir).is_err());
    assert_eq!(
        std::fs::read(dir.join("seq.frames/0000.png")).unwrap(),
        before
    );
    assert_eq!(std::fs::read(dir.join("seq.frames.json")).unwrap(), index);
    let staged = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .any(|e| e.file_name().to_string_lossy().starts_with(".stmc-tmp-"));
    assert!(!staged, "no staging folder left");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn outputs_of_the_other_kind_are_removed_when_a_field_changes_kind() {
    let (program, _, timed) = relay();
    let mut fixed = timed.clone();
    fixed.placements = timed.timeline.as_ref().unwrap().phases[0]
        .placements
        .clone();
    fixed.timeline = None;
    let dir = temp("kind");
    build(&program, &fixed).write(&fixed, &dir).unwrap();
    assert!(dir.join("seq.png").is_file() && dir.join("seq.16.png").is_file());
    // Now in time: no `seq.png` is left for a projector to show by mistake.
    build(&program, &timed).write(&timed, &dir).unwrap();
    assert!(dir.join("seq.frames/0000.png").is_file());
    assert!(!dir.join("seq.png").exists() && !dir.join("seq.16.png").exists());
    // And back: no frames of the old sequence.
    build(&program, &fixed).write(&fixed, &dir).unwrap();
    assert!(dir.join("seq.png").is_file());
    for stale in ["seq.frames", "seq.frames.json", "seq.apng"] {
        assert!(!dir.join(stale).exists(), "{stale} left");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_static_field_has_no_sequence() {
    let (program, _) = compile(common::SMALL);
    let b = build(&program, &program.fields[0]);
    assert!(b.sequence.is_none());
    let dir = temp("static");
    let written = b.write(&program.fields[0], &dir).unwrap();
    assert_eq!(written.len(), 5);
    assert!(dir.join("small.png").exists() && !dir.join("small.frames").exists());
    std::fs::remove_dir_all(Path::new(&dir)).ok();
}

/// A fade inside a region blends the two phases' intensities through the one map
/// (`FieldModel::fading_from` read by the raster path as by the robots).
#[test]
fn a_fade_in_a_region_blends_through_its_map() {
    let (program, _) = compile(
        "use lenses
field f {
  frame 100 x 100 px
  pixel 25 um
  region r {
    boundary polygon (-1, -1) (1.2, -0.8) (0.9, 1) (-0.6, 1.1) mm
    rally at virtual (0.2, -0.1)
    rally at virtual (-0.3, 0.2)
  }
}",
    );
    let mut field = program.fields[0].clone();
    let ps = std::mem::take(&mut field.regions[0].placements);
    let mut a = phase("a", 0.0, 2.0, 0.0, false, vec![ps[0].clone()]);
    let mut b = phase("b", 2.0, 2.0, 2.0, true, vec![ps[1].clone()]);
    a.region_placements = vec![std::mem::take(&mut a.placements)];
    b.region_placements = vec![std::mem::take(&mut b.placements)];
    field.timeline = Some(Timeline {
        background: None,
        phases: vec![a, b],
        cycle_from: None,
        frames_per_s: Some(1.0),
        frames_span: None,
        varies: true,
        horizon_s: 4.0,
    });
    let built = build(&program, &field);
    let seq = built.sequence.as_ref().unwrap();
    assert_eq!(seq.specs.len(), 3);
    let white = seq.index.white;
    let mut fades = 0;
    for s in &seq.specs {
        let shown = field.at(s.sample_s);
        let png8 = &seq.frames.png8(seq.distinct.image_of[s.index]);
        let static_build = |f: &Field| {
            let mut f = f.clone();
            f.projector.white = White::Value(white);
            let b = build(&program, &f);
            let inside = stmc::emit::raster::sample_model(&f, &b.model).1;
            (b, inside)
        };
        let (to, inside) = static_build(&shown.field);
        let Some((from, a)) = &shown.fading_from else {
            assert_eq!(gray8(png8), to.images.gray8);
            continue;
        };
        fades += 1;
        let (from, _) = static_build(from);
        let mut blend = to.raster.clone();
        for ((v, u), &i) in blend
            .values
            .iter_mut()
            .zip(&from.raster.values)
            .zip(&inside)
        {
            if i {
                *v = (1.0 - a) * u + a * *v;
            }
        }
        let want = stmc::emit::Images::new(
            &blend,
            &inside,
            to.images.calibration.clone(),
            field.projector.dither,
        );
        assert_ne!(want.gray8, to.images.gray8, "the fade shows");
        assert_eq!(gray8(png8), want.gray8, "fade frame {}", s.index);
    }
    assert_eq!(fades, 2);
}

/// The gradient figure of a sequence pools its distinct frames: a first phase of
/// uniform light has no gradient to read, the lens phase after it has.
#[test]
fn the_gradient_figure_pools_the_frames_of_a_sequence() {
    let src = "use lenses

field seq {
  frame 80 x 50 px
  pixel 40 um
  phase plain for 20 s {
  }
  phase lensed {
    lens a: turn 90 deg in lens at (0, 0) radius 0.6 mm
  }
  verify {
    robot at (-1.2 mm, 0.2 mm) heading 0 deg for 60 s
    expect all leaves frame
  }
}
";
    let (program, _) = compile(src);
    let field = &program.fields[0];
    let built = build(&program, field);
    let i = &built.report.intensity;
    assert_eq!(i.gradient_frames, 2);
    let design = i.gradient_rms.expect("points");
    assert!(design > 0.05, "design gradient {design} white/mm");
    // The lens phase alone, as a static field: its own figure is of the same scale.
    let mut lensed = field.at(30.0).field;
    lensed.projector.white = White::Value(built.sequence.as_ref().unwrap().index.white);
    let alone = build(&program, &lensed);
    let a = &alone.report.intensity;
    assert_eq!(a.gradient_frames, 1);
    let d1 = a.gradient_rms.unwrap();
    // Half the points see the lens: the pooled RMS is about d1 / sqrt(2).
    assert!(
        (design / d1 - 0.5f64.sqrt()).abs() < 0.1,
        "pooled {design}, lens alone {d1}"
    );
}

/// A cycle repeats on the analytic field as the projector replays its frames: a
/// rally moving during one phase of a cycle starts over each pass on both (the
/// analytic field read `t` on, and its robots left the frame a minute later).
#[test]
fn a_cycle_repeats_on_the_field_as_on_the_images() {
    let src = "use lenses

field f {
  frame 2 mm x 2 mm
  pixel 20 um
  cycle {
    phase a for 20 s {
      rally at (-0.6 mm + 10 um/s * t, 0)
    }
    phase b for 20 s {
      rally at (0.6 mm, 0)
    }
  }
  frames 1 per s
  verify {
    robot at (0, 0.5 mm) heading 0 deg for 300 s
    expect all leaves frame
  }
}
";
    let (program, _) = compile(src);
    let built = build(&program, &program.fields[0]);
    let runs = &built.verification.robots;
    let (field, image) = (&runs[0].field, &runs[0].image);
    assert!(
        (field.t_end - image.t_end).abs() < 5.0,
        "the field's robot ends at {} s, the image's at {} s",
        field.t_end,
        image.t_end
    );
    // Past the first pass (40 s) the field replays it: the same as 40 s earlier.
    let tl = program.fields[0].timeline.as_ref().unwrap();
    assert_eq!(tl.shown_at(65.0), 25.0);
}
