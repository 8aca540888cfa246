//! Issue 13's volume benchmarks (targets on 2 cores):
//!
//! - 1000 robots through `examples/fisheye3d.stm` for one period `2 pi R / k`, as
//!   `stmc build` runs them (the finite model; on the analytic field, and on the
//!   16-bit slices read back): target under 0.2 s on the field.
//! - Sampling a 256³ volume holding 2 lenses (a Luneburg lens and an exact 90°
//!   lens, whose index is a root solved per voxel) at its voxel centres, as the
//!   build writes the slices: target under 1 s.
//!
//! - Samples: `examples/swimmers3d.stm` built whole (600 samples, half of them
//!   noisy, each on the field and on the slices).
//!
//! Wall time is the median of 3 runs; CPU seconds (all threads, from
//! `/proc/self/stat`) do not count other processes' load on a shared machine.
//!
//! `cargo bench --bench volumes [-- ROBOTS SIDE] [--field-only] [--fisheye-only] [--slices-only] [--slices-steps]` (defaults
//! 1000, 256; `--fisheye-only` stops after the robots, `--slices-only` runs
//! them on the slices alone); the fingerprints hash every bit of the robots'
//! results; with
//! `STMC_BENCH_RTOL=1` also the slices' robots at rtol 1e-8 … 1e-6 against 1e-9;
//! with `--slices-steps` the slices' step candidates against a tight reference
//! (steps, evaluations, CPU per robot, worst end point and return).

use std::time::Instant;

use rayon::prelude::*;
use stmc::emit::slices;
use stmc::place::volume::VolumeModel;
use stmc::resolve::volume::{Start3, Vec3};
use stmc::resolve::{self, SearchPath};
use stmc::source::Sources;
use stmc::verify::measure::returns_away;
use stmc::verify::volume::judge::ode_options;
use stmc::verify::volume::kinks::{self, SLICES_RTOL};
use stmc::verify::volume::simulate::{Queries3, simulate3_with};
use stmc::verify::volume::{Model3, Scene3, VoxelField, simulate3};

fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = stat.rsplit_once(')').map_or("", |r| r.1);
    let f: Vec<f64> = rest
        .split_whitespace()
        .map(|x| x.parse().unwrap_or(0.0))
        .collect();
    if f.len() < 13 {
        return f64::NAN;
    }
    (f[11] + f[12]) / 100.0
}

/// Median wall and CPU seconds of 3 runs of `f`.
fn time<T>(mut f: impl FnMut() -> T) -> (f64, f64, T) {
    let mut walls = Vec::new();
    let mut cpus = Vec::new();
    let mut last = None;
    for _ in 0..3 {
        let (t, c) = (Instant::now(), cpu_seconds());
        last = Some(f());
        walls.push(t.elapsed().as_secs_f64());
        cpus.push(cpu_seconds() - c);
    }
    walls.sort_by(f64::total_cmp);
    cpus.sort_by(f64::total_cmp);
    (walls[1], cpus[1], last.expect("ran"))
}

fn compile(name: &str, src: String) -> stmc::resolve::program::Program {
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        name,
        None,
        src.into_bytes(),
        &SearchPath::default(),
    );
    assert!(
        out.diagnostics.iter().all(|d| !d.is_error()),
        "{name} resolves"
    );
    out.program
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let n: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(1000);
    let side: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(256);
    println!("rayon threads: {}", rayon::current_num_threads());
    fisheye(n);
    // Only the robots (e.g. under callgrind).
    if std::env::args().any(|a| a == "--fisheye-only") {
        return;
    }
    slicing(side);
    samples();
}

/// `examples/swimmers3d.stm` built as `stmc build` builds it: 6 starts drawn 100
/// times each (300 of them with rotational noise), on the field and the slices.
fn samples() {
    let src =
        std::fs::read_to_string("examples/swimmers3d.stm").expect("run from the repository root");
    let program = compile("swimmers3d.stm", src);
    let v = &program.volumes[0];
    let (wall, cpu, _) = time(|| {
        stmc::build::volume::build_volume(&program, v).unwrap_or_else(|_| panic!("builds"))
    });
    let drawn: usize = v
        .verifies
        .iter()
        .map(|b| b.groups.iter().map(|g| g.starts.len()).sum::<usize>() * b.samples.unwrap_or(0))
        .sum();
    println!(
        "swimmers3d: {drawn} samples (field and slices): {wall:.3} s wall, {cpu:.3} s CPU, {:.2} ms CPU per sample",
        1e3 * cpu / drawn as f64
    );
}

/// `n` robots of fisheye3d's first block for one period.
fn fisheye(n: usize) {
    let src =
        std::fs::read_to_string("examples/fisheye3d.stm").expect("run from the repository root");
    let program = compile("fisheye3d.stm", src);
    let v = &program.volumes[0];
    let model = VolumeModel::new(&program, v);
    let s = slices::sample(&model, v);
    let image = VoxelField::new(v, s.gray16_all(), s.white);
    let k = v.robot.speed_um_per_s / s.white;
    let robot = Model3::finite(k, 0.5 * v.robot.width_um);
    let scale = v.placements[0].size;
    let period = 2.0 * std::f64::consts::PI * scale / k;
    // Starts at 0.625 ... 1 R on the x axis, headings in planes tilted by 0 ... 80°
    // about it, tangential: every robot on its own orbit.
    let starts: Vec<Start3> = (0..n)
        .map(|i| {
            let t = i as f64 / n.max(2) as f64;
            let r = scale * (0.625 + 0.375 * ((i * 7919) % n) as f64 / n as f64);
            let tilt = (80.0 * t).to_radians();
            Start3 {
                pos: Vec3::new(r, 0.0, 0.0),
                heading: Vec3::new(0.0, tilt.cos(), tilt.sin()),
            }
        })
        .collect();
    let opts = ode_options(v, &v.verifies[0]);
    // The tilted block's `returns to start within 20 um`.
    let away = returns_away(20.0, v.robot.width_um);
    let run = |f: &(dyn Scene3 + Sync)| {
        starts
            .par_iter()
            .map(|&s| simulate3(&robot, f, s, period, &opts, None, &[], &[away]))
            .collect::<Vec<_>>()
    };
    let slices_only = std::env::args().any(|a| a == "--slices-only");
    let (wall, cpu, runs) = if slices_only {
        (0.0, 0.0, Vec::new())
    } else {
        time(|| run(&model))
    };
    // The orbit closes after one period: how far from the start each ends.
    let miss = runs
        .iter()
        .zip(&starts)
        .map(|(t, s)| (t.end.pos - s.pos).norm())
        .fold(0.0, f64::max);
    println!(
        "fisheye3d, {n} robots for one period ({period:.0} s), field: {:.3} s wall, {:.3} s CPU; worst return {miss:.3} um",
        wall, cpu
    );
    // What the kept path (for the picture and the laws) costs: the same runs as
    // a sampled robot's, judged but not drawn.
    let undrawn = Queries3 {
        aways: vec![away],
        skip_path: true,
        ..Default::default()
    };
    if !slices_only {
        let (wall, cpu, _) = time(|| {
            starts
                .par_iter()
                .map(|&s| simulate3_with(&robot, &model, s, period, &opts, &undrawn, None))
                .collect::<Vec<_>>()
        });
        println!("  the same robots not drawn (no path kept): {wall:.3} s wall, {cpu:.3} s CPU");
    }
    if std::env::args().any(|a| a == "--field-only") {
        return;
    }
    let image_opts = kinks::image_options(v, &robot, &opts);
    let (wall, cpu, built) = time(|| {
        starts
            .par_iter()
            .map(|&s| simulate3(&robot, &image, s, period, &image_opts, None, &[], &[away]))
            .collect::<Vec<_>>()
    });
    println!(
        "fisheye3d, {n} robots for one period, slices (kink to kink, Bogacki-Shampine at rtol {SLICES_RTOL:e}, as built): {:.3} s wall, {:.3} s CPU",
        wall, cpu
    );
    println!("  per robot on the field: {}", counts(&runs));
    println!("  per robot on the slices: {}", counts(&built));
    println!(
        "  fingerprints: field {:016x}, slices {:016x}",
        fingerprint(&runs),
        fingerprint(&built)
    );
    if std::env::args().any(|a| a == "--slices-steps") {
        slices_steps(&robot, &image, v, &starts, (period, away), &opts);
    }
    if std::env::var("STMC_BENCH_RTOL").is_err() {
        return;
    }
    // What the slices' tolerance changes: ends against rtol 1e-9's.
    let reference = run(&image);
    {
        for tol in [1e-8, 1e-7, 1e-6] {
            let mut o = opts.clone();
            (o.rtol, o.atol) = (tol, tol);
            let (wall, cpu, runs) = time(|| {
                starts
                    .par_iter()
                    .map(|&s| simulate3(&robot, &image, s, period, &o, None, &[], &[away]))
                    .collect::<Vec<_>>()
            });
            let d = runs
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a.end.pos - b.end.pos).norm())
                .fold(0.0, f64::max);
            let pts: usize = runs.iter().map(|t| t.path.len()).sum();
            let pts0: usize = reference.iter().map(|t| t.path.len()).sum();
            println!(
                "  slices at rtol {tol:e}: {wall:.3} s wall, {cpu:.3} s CPU, ends within {d:.4} um of rtol 1e-9's, path points {pts} vs {pts0}"
            );
        }
    }
}

/// Step candidates for the slices' robots against a tight reference (the same
/// slices, steps ending at the kinks, Dormand–Prince at rtol 1e-12): per robot
/// steps, evaluations and CPU, and the worst end point and measured return.
fn slices_steps(
    robot: &Model3,
    image: &VoxelField,
    v: &stmc::resolve::volume::Volume,
    starts: &[Start3],
    (period, away): (f64, f64),
    opts: &ode::dopri::Options,
) {
    use ode::dopri::Method::{BogackiShampine32 as Bs, DormandPrince54 as Dp};
    let bound = stmc::verify::volume::kinks::kink_bound(v, robot);
    let with = |kinks: bool, m: ode::dopri::Method, tol: f64| {
        let mut o = opts.clone();
        (o.rtol, o.atol, o.method) = (tol, tol, m);
        o.step_bound = kinks.then(|| bound.clone());
        o
    };
    let run = |o: &ode::dopri::Options| {
        starts
            .par_iter()
            .map(|&s| simulate3(robot, image, s, period, o, None, &[], &[away]))
            .collect::<Vec<_>>()
    };
    let reference = run(&with(true, Dp, 1e-12));
    println!(
        "  slices' step candidates, {} robots; reference (kinks, DP, rtol 1e-12): {}",
        starts.len(),
        counts(&reference)
    );
    let candidates = [
        ("plain DP 1e-8 (before)", with(false, Dp, 1e-8)),
        ("plain DP 1e-11", with(false, Dp, 1e-11)),
        ("kinks DP 1e-11", with(true, Dp, 1e-11)),
        ("plain DP 1e-7", with(false, Dp, 1e-7)),
        ("plain DP 1e-6", with(false, Dp, 1e-6)),
        ("kinks DP 1e-8", with(true, Dp, 1e-8)),
        ("kinks DP 1e-6", with(true, Dp, 1e-6)),
        ("kinks BS 1e-8", with(true, Bs, 1e-8)),
        ("kinks BS 1e-7", with(true, Bs, 1e-7)),
        ("kinks BS 1e-6 (as built)", with(true, Bs, 1e-6)),
        ("kinks BS 1e-5", with(true, Bs, 1e-5)),
    ];
    for (name, o) in candidates {
        let (_, cpu, runs) = time(|| run(&o));
        let end = runs
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a.end.pos - b.end.pos).norm())
            .fold(0.0, f64::max);
        let back = runs
            .iter()
            .zip(&reference)
            .map(|(a, b)| match (a.returns[0], b.returns[0]) {
                (Some(x), Some(y)) => (x - y).abs(),
                _ => f64::INFINITY,
            })
            .fold(0.0, f64::max);
        println!(
            "    {name}: {:.3} ms CPU per robot, {}; worst end {end:.2e} um, worst return {back:.2e} um from the reference's",
            1e3 * cpu / starts.len() as f64,
            counts(&runs)
        );
    }
}

/// A hash (FNV-1a) of every bit of the runs' results: end states and times,
/// outcomes, returns, closest approaches, counts and kept paths. Equal
/// fingerprints before and after a change: the same results, to the bit.
fn fingerprint(runs: &[stmc::verify::volume::Trajectory3]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for t in runs {
        let v3 = |v: Vec3| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>();
        let mut words = v3(t.end.pos);
        words.extend(v3(t.end.heading));
        words.push(t.t_end.to_bits());
        words.push(t.farthest.to_bits());
        words.extend(t.closest.iter().map(|c| c.to_bits()));
        words.extend(t.returns.iter().map(|r| r.map_or(u64::MAX, f64::to_bits)));
        words.extend([t.stats.naccept, t.stats.nreject, t.stats.nfev].map(|n| n as u64));
        words.push(format!("{:?}", t.outcome).len() as u64);
        for (s, p) in &t.path {
            words.push(s.to_bits());
            words.extend(v3(*p));
        }
        for w in words {
            eat(w);
        }
    }
    h
}

/// Steps accepted / rejected and evaluations per robot, and the worst return.
fn counts(runs: &[stmc::verify::volume::Trajectory3]) -> String {
    let n = runs.len().max(1) as f64;
    let sum = |f: fn(&ode::dopri::Stats) -> usize| {
        runs.iter().map(|t| f(&t.stats)).sum::<usize>() as f64 / n
    };
    let back = runs
        .iter()
        .map(|t| t.returns.first().copied().flatten().unwrap_or(f64::NAN))
        .fold(0.0, f64::max);
    format!(
        "{:.0} accepted / {:.0} rejected steps, {:.0} evaluations; worst measured return {back:.4} um",
        sum(|s| s.naccept),
        sum(|s| s.nreject),
        sum(|s| s.nfev)
    )
}

/// A `side`³ volume of 10 um voxels with two lenses, sampled at voxel centres.
fn slicing(side: usize) {
    let mm = side as f64 * 0.01;
    let src = format!(
        "use lenses\nvolume big {{\n box {mm} mm x {mm} mm x {mm} mm\n voxel 10 um\n background 1\n \
         lens a: focus in lens at ({x}, 0, 0) mm radius {r} mm\n \
         lens b: turn 90 deg in lens at (-{x}, 0, 0) mm radius {r} mm\n}}\n",
        x = 0.25 * mm,
        r = 0.2 * mm
    );
    let program = compile("big.stm", src);
    let v = &program.volumes[0];
    let model = VolumeModel::new(&program, v);
    let (wall, cpu, s) = time(|| slices::sample(&model, v));
    println!(
        "slicing {side}^3 voxels with 2 lenses: {wall:.3} s wall, {cpu:.3} s CPU (white {:.4}, {} invalid)",
        s.white, s.invalid
    );
    let (wall, cpu, g) = time(|| s.gray16_all());
    println!(
        "quantising them to 16 bits: {wall:.3} s wall, {cpu:.3} s CPU ({} voxels)",
        g.len()
    );
}
