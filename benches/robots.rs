//! 1000 robots through two joined 90 deg lenses (turn180), on the analytic field
//! and on its 8-bit image (target: under 0.5 s on 2 cores for the analytic field).
//! Writes `target/bench/robots.json` for `bench/compare_scipy.py`, which runs the
//! same robots, image and tolerance in scipy's `solve_ivp`.
//!
//! Then N robots (default 1000) through `examples/maze.stm` (a corridor mapped to a
//! strip) as `stmc build` simulates them: per-robot time (wall and CPU), steps,
//! evaluations and end-point error, on the field (through the checked table, and on
//! the exact map alone) and on the image; writes `target/bench/maze.json` for
//! `bench/compare_scipy.py --maze`.
//!
//! Then samples (`samples N`, default 10 000 for turn180 and 100 for the maze, whose
//! robots take about half a second each) of
//! each example's first robot with realistic variation and noise, against the same
//! samples with no spread (the deterministic robot's cost).
//!
//! Then N robots (ROBOTS) through the relay of issue 12, a field in two phases
//! (`relay`; `-- N --relay-only` runs it alone).
//!
//! `cargo bench --bench robots [-- ROBOTS RTOL MAZE_ROBOTS SAMPLES MAZE_SAMPLES]`; `-- 2 1e-6 N --maze-only`
//! runs the maze alone; `-- N --noise-pieces` the noise scheme's own cost on N maze
//! robots (`noise_pieces`).

use std::time::Instant;

use rayon::prelude::*;
use stmc::build::build_field;
use stmc::resolve::program::Model as ModelKind;
use stmc::resolve::{self, SearchPath};
use stmc::source::Sources;
use stmc::verify::image_field::ImageField;
use stmc::verify::run::robot_model;
use stmc::verify::scene::Scene;
use stmc::verify::simulate::{Pose, SimOptions, Trajectory, simulate};

/// CPU seconds this process has used (user + system, all threads), from
/// `/proc/self/stat`: unlike wall clock it does not count other processes' load.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the command name (which ends with ')'): utime and stime are 14 and 15.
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

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn run_all(
    field: &(dyn Scene + Sync),
    robot: &stmc::verify::robot::Model,
    starts: &[Pose],
    o: &SimOptions,
) -> Vec<Trajectory> {
    starts
        .par_iter()
        .map(|&s| simulate(field, robot, s, o))
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let n: usize = args.first().and_then(|a| a.parse().ok()).unwrap_or(1000);
    let rtol: f64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1e-6);
    if std::env::args().any(|a| a == "--relay-only") {
        relay(n);
        return;
    }
    if std::env::args().any(|a| a == "--image-steps") {
        image_steps(n);
        return;
    }
    if std::env::args().any(|a| a == "--noise-pieces") {
        noise_pieces(n);
        return;
    }
    if std::env::args().any(|a| a == "--maze-only") {
        maze(args.get(2).and_then(|a| a.parse().ok()).unwrap_or(1000));
        return;
    }
    let src =
        std::fs::read_to_string("examples/turn180.stm").expect("run from the repository root");
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        "turn180.stm",
        None,
        src.clone().into_bytes(),
        &SearchPath::default(),
    );
    let program = out.program;
    let field = &program.fields[0];
    let built = build_field(&program, field, &|| {}).expect("turn180 builds");
    let cal = built.images.calibration.clone();
    let image = ImageField::new(field, &built.images.gray8, &cal);
    let robot = robot_model(field, &cal, ModelKind::Finite);

    let starts = stmc::verify::turn180_robots::starts(n);
    let o = stmc::verify::turn180_robots::options(field, rtol);

    let time = |f: &(dyn Scene + Sync)| {
        let mut times = Vec::new();
        let mut last = Vec::new();
        for _ in 0..5 {
            let t = Instant::now();
            last = run_all(f, &robot, &starts, &o);
            times.push(t.elapsed().as_secs_f64());
        }
        (median(times), last)
    };
    let (t_field, on_field) = time(&built.model);
    let (t_image, on_image) = time(&image);
    // A tight reference on the image, for the accuracy comparison.
    let mut tight = o.clone();
    tight.ode.rtol = 1e-11;
    tight.ode.atol = 1e-11;
    let reference = run_all(&image, &robot, &starts, &tight);
    // Median and worst end-point distance from the reference.
    let err = |runs: &[Trajectory]| {
        let e: Vec<f64> = runs
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a.end.x - b.end.x).hypot(a.end.y - b.end.y))
            .collect();
        let worst = e.iter().copied().fold(0.0, f64::max);
        (median(e), worst)
    };
    let threads = rayon::current_num_threads();
    let per_robot = |runs: &[Trajectory]| {
        let n = runs.len().max(1) as f64;
        (
            runs.iter().map(|t| t.steps).sum::<usize>() as f64 / n,
            runs.iter().map(|t| t.nfev).sum::<usize>() as f64 / n,
        )
    };
    let (sf, ef) = per_robot(&on_field);
    let (si, ei) = per_robot(&on_image);
    println!(
        "  steps per robot: {sf:.0} on the field ({ef:.0} evaluations), {si:.0} on the image ({ei:.0} evaluations)"
    );
    let turned: Vec<f64> = on_field.iter().map(|t| t.turned.to_degrees()).collect();
    println!(
        "stmc: {n} robots through turn180, finite-width model, rtol = atol = {rtol:e}, {threads} threads"
    );
    println!(
        "  analytic field: {:.3} s ({:.1} us per robot), turned {:.2} … {:.2} deg",
        t_field,
        1e6 * t_field / n as f64,
        turned.iter().copied().fold(f64::INFINITY, f64::min),
        turned.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    );
    let (med, worst) = err(&on_image);
    println!(
        "  8-bit image:    {:.3} s ({:.1} us per robot), end-point error vs rtol 1e-11: median {med:.3e} um, worst {worst:.3e} um",
        t_image,
        1e6 * t_image / n as f64
    );
    // As `stmc build` runs image robots: steps from kink to kink
    // (`verify::run::image_options`), against Dormand–Prince with the same bound at
    // rtol 1e-12 (the plain rtol 1e-11 run above is itself off by up to 10 um).
    let oi = stmc::verify::run::image_options(field, &robot, &o);
    let (t_kinks, on_kinks) = {
        let mut times = Vec::new();
        let mut last = Vec::new();
        for _ in 0..5 {
            let t = Instant::now();
            last = run_all(&image, &robot, &starts, &oi);
            times.push(t.elapsed().as_secs_f64());
        }
        (median(times), last)
    };
    let mut kink_ref = tight.clone();
    kink_ref.ode.rtol = 1e-12;
    kink_ref.ode.atol = 1e-12;
    kink_ref.ode.step_bound = oi.ode.step_bound.clone();
    let kink_ref = run_all(&image, &robot, &starts, &kink_ref);
    let e: Vec<f64> = on_kinks
        .iter()
        .zip(&kink_ref)
        .map(|(a, b)| (a.end.x - b.end.x).hypot(a.end.y - b.end.y))
        .collect();
    let (sk, ek) = per_robot(&on_kinks);
    println!(
        "  8-bit image as built (kink to kink, Bogacki-Shampine, rtol {:e}): {:.3} s ({:.1} us per robot), {sk:.0} steps, {ek:.0} evaluations per robot, end-point error vs the bounded rtol 1e-12: median {:.3e} um, worst {:.3e} um",
        oi.ode.rtol,
        t_kinks,
        1e6 * t_kinks / n as f64,
        median(e.clone()),
        e.iter().copied().fold(0.0, f64::max)
    );

    // The bench model (PHYSICS.md §7): the image blurred by the optics (sigma 8 um)
    // and each motor seeing the mean over a 40 um photovoltaic square (target: at
    // most 1.5x the point motors' time on the image).
    let mut bench_field = field.clone();
    bench_field.projector.blur_um = 8.0;
    let t = Instant::now();
    let blurred = ImageField::new(&bench_field, &built.images.gray8, &cal);
    let t_build = t.elapsed().as_secs_f64();
    let sensed = robot.with_sensor(stmc::resolve::program::Sensor {
        shape: stmc::resolve::program::SensorShape::Square,
        size_um: 40.0,
    });
    let mut times = Vec::new();
    let mut on_bench = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        on_bench = run_all(&blurred, &sensed, &starts, &o);
        times.push(t.elapsed().as_secs_f64());
    }
    let t_bench = median(times);
    let (sb, eb) = per_robot(&on_bench);
    println!(
        "  image, blur 8 um + sensor 40 um: {:.3} s ({:.1} us per robot, {:.2}x the point motors; {sb:.0} steps, {eb:.0} evaluations per robot); blurred image built in {:.1} ms",
        t_bench,
        1e6 * t_bench / n as f64,
        t_bench / t_image,
        1e3 * t_build
    );

    // The calibrated bench (docs/bench.md): the same field emitted through the
    // measured response and flat field of examples/calibration, with and without
    // error diffusion, then blurred and read by 40 um cells. The reading costs the
    // same per step (the response and flat field are folded into the pixel values
    // when the image is built); what can change is the number of steps.
    for dither in ["none", "diffusion"] {
        let csrc = src.replacen(
            "background 1",
            &format!(
                "background 1\n  projector response \"examples/calibration/gamma22.csv\", flatfield \"examples/calibration/flat.png\", white 1.34, dither {dither}, blur 8 um"
            ),
            1,
        );
        let mut csources = Sources::new();
        let cout = resolve::resolve_bytes(
            &mut csources,
            "turn180.stm",
            None,
            csrc.into_bytes(),
            &SearchPath::default(),
        );
        assert!(!cout.has_errors(), "the calibrated turn180 resolves");
        let cfield = &cout.program.fields[0];
        let cbuilt = build_field(&cout.program, cfield, &|| {}).expect("calibrated turn180 builds");
        let t = Instant::now();
        let cimage = ImageField::new(cfield, &cbuilt.images.gray8, &cbuilt.images.calibration);
        let t_cbuild = t.elapsed().as_secs_f64();
        let crobot = robot_model(cfield, &cbuilt.images.calibration, ModelKind::Finite)
            .with_sensor(stmc::resolve::program::Sensor {
                shape: stmc::resolve::program::SensorShape::Square,
                size_um: 40.0,
            });
        let mut times = Vec::new();
        let mut runs = Vec::new();
        for _ in 0..5 {
            let t = Instant::now();
            runs = run_all(&cimage, &crobot, &starts, &o);
            times.push(t.elapsed().as_secs_f64());
        }
        let t_c = median(times);
        let (sc_, ec) = per_robot(&runs);
        println!(
            "  image, calibrated (response + flat field, dither {dither}) + blur 8 um + sensor 40 um: {:.3} s ({:.1} us per robot, {:.2}x the point motors; {sc_:.0} steps, {ec:.0} evaluations per robot); image built in {:.1} ms",
            t_c,
            1e6 * t_c / n as f64,
            t_c / t_image,
            1e3 * t_cbuild
        );
    }

    let json = serde_json::json!({
        "image_png": "target/bench/turn180.png",
        "image_raw": "target/bench/turn180.gray",
        "width_px": field.width_px, "height_px": field.height_px, "pixel_um": field.pixel_um,
        "extent_um": field.extent_um,
        "white": cal.white, "gamma": field.projector.gamma, "floor": field.projector.floor,
        "k": robot.k, "half_width_um": field.robot.width_um / 2.0,
        "t_max": o.t_max, "rtol": rtol, "atol": rtol,
        "threads": threads,
        "starts": starts.iter().map(|s| [s.x, s.y, s.heading]).collect::<Vec<_>>(),
        "stmc_image_seconds": t_image,
        "stmc_field_seconds": t_field,
        "stmc_image_end": on_image.iter().map(|t| [t.end.x, t.end.y, t.end.heading, t.t_end]).collect::<Vec<_>>(),
        "reference_end": reference.iter().map(|t| [t.end.x, t.end.y, t.end.heading, t.t_end]).collect::<Vec<_>>(),
    });
    std::fs::create_dir_all("target/bench").expect("target/bench");
    std::fs::write(
        "target/bench/turn180.png",
        stmc::png::encode(
            built.raster.width,
            built.raster.height,
            stmc::png::Pixels::Gray8(&built.images.gray8),
        ),
    )
    .expect("image");
    std::fs::write("target/bench/turn180.gray", &built.images.gray8).expect("raw image");
    std::fs::write(
        "target/bench/robots.json",
        serde_json::to_string(&json).expect("json"),
    )
    .expect("json file");
    let maze_n: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(1000);
    maze(maze_n);
    let sample_n: usize = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(10_000);
    let maze_sample_n: usize = args.get(4).and_then(|a| a.parse().ok()).unwrap_or(100);
    samples("examples/turn180.stm", sample_n);
    samples("examples/maze.stm", maze_sample_n);
    relay(n);
}

/// The relay of issue 12: `examples/relay.stm` as written, its robots replaced by
/// `robots N from (-3 mm, -0.1 mm) to (-3 mm, 0.1 mm) heading 0 deg for 2000 s` (the
/// example's five spread over the same line; N default 1000), verified as `stmc
/// build` verifies a field in time: the base model at `t = 0`, the frames drawn with
/// one calibration (`render_frames`), then `verify_timed` (every robot on the
/// analytic field, piece by piece, and on the frames in lockstep; target under 1 s).
/// Prints wall and CPU time of the verification, steps and evaluations per robot on
/// each field, the robots' outcomes, and every verdict.
fn relay(n: usize) {
    use stmc::place::FieldModel;
    use stmc::verify::timed::{Frames, Held, render_frames, verify_timed};
    let src = std::fs::read_to_string("examples/relay.stm").expect("run from the repository root");
    let line = src
        .lines()
        .find(|l| l.trim_start().starts_with("robots "))
        .expect("relay.stm starts a row of robots");
    let src = src.replace(
        line,
        &format!(
            "    robots {n} from (-3 mm, -0.1 mm) to (-3 mm, 0.1 mm) heading 0 deg for 2000 s"
        ),
    );
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        "relay.stm",
        None,
        src.into_bytes(),
        &SearchPath::default(),
    );
    assert!(!out.has_errors(), "{:?}", out.diagnostics);
    let program = out.program;
    let field = &program.fields[0];
    let clock = Instant::now();
    let mut base = FieldModel::new(&program, &field.at(0.0).field).expect("places");
    let (specs, gray8, cal) = render_frames(&program, field, &base).expect("frames");
    base.outside = cal.white;
    let draw = clock.elapsed().as_secs_f64();
    let held = Held(gray8.iter().map(Vec::as_slice).collect());
    let frames = Frames::each(&specs, &held, &cal);
    let threads = rayon::current_num_threads();
    let (t, cpu) = (Instant::now(), cpu_seconds());
    let v = verify_timed(&program, field, &base, &frames, &|| {}, &|_| {});
    let (wall, cpu) = (t.elapsed().as_secs_f64(), cpu_seconds() - cpu);
    let robots = v.robots.len().max(1);
    let per = |f: &dyn Fn(&stmc::verify::run::RobotRun) -> usize| {
        v.robots.iter().map(f).sum::<usize>() / robots
    };
    // Outcomes, e.g. "arrived 1000", on one field.
    let outcomes = |on: &dyn Fn(&stmc::verify::run::RobotRun) -> &Trajectory| {
        let mut counts: Vec<(&str, usize)> = Vec::new();
        for r in &v.robots {
            let name = stmc::verify::run::outcome_name(on(r).outcome);
            match counts.iter_mut().find(|c| c.0 == name) {
                Some(c) => c.1 += 1,
                None => counts.push((name, 1)),
            }
        }
        counts
            .iter()
            .map(|(k, c)| format!("{k} {c}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!(
        "stmc: {n} robots through examples/relay.stm ({} frames, drawn in {draw:.2} s), field + image, {threads} threads: verify {wall:.3} s wall, {cpu:.2} s CPU (target < 1 s)",
        specs.len(),
    );
    println!(
        "  per robot: field {} steps / {} evaluations, image {} steps / {} evaluations; outcomes: field {}, image {}",
        per(&|r| r.field.steps),
        per(&|r| r.field.nfev),
        per(&|r| r.image.steps),
        per(&|r| r.image.nfev),
        outcomes(&|r| &r.field),
        outcomes(&|r| &r.image),
    );
    // EXPERIMENT: image end points to a file, or against one.
    let ends: Vec<[f64; 3]> = v
        .robots
        .iter()
        .map(|r| [r.image.end.x, r.image.end.y, r.image.t_end])
        .collect();
    if let Ok(p) = std::env::var("RELAY_DUMP") {
        std::fs::write(p, serde_json::to_string(&ends).unwrap()).unwrap();
    }
    if let Ok(p) = std::env::var("RELAY_REF") {
        let r: Vec<[f64; 3]> = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        let e: Vec<f64> = ends
            .iter()
            .zip(&r)
            .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
            .collect();
        let dt = ends
            .iter()
            .zip(&r)
            .map(|(a, b)| (a[2] - b[2]).abs())
            .fold(0.0, f64::max);
        println!(
            "  image end points vs reference: worst {:.3e} um, median {:.3e} um; arrival times worst {dt:.3e} s",
            e.iter().copied().fold(0.0, f64::max),
            median(e.clone())
        );
    }
    for e in &v.expectations {
        println!(
            "  {} {}: {}",
            if e.passed { "pass" } else { "FAIL" },
            e.text,
            e.detail
        );
    }
}

/// `examples/maze.stm`'s field with only its first verify block, built.
fn maze_built() -> (stmc::resolve::program::Field, stmc::build::Built) {
    let src = std::fs::read_to_string("examples/maze.stm").expect("run from the repository root");
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        "maze.stm",
        None,
        src.into_bytes(),
        &SearchPath::default(),
    );
    let mut field = out.program.fields[0].clone();
    field.verifies.truncate(1);
    let built = build_field(&out.program, &field, &|| {}).expect("maze builds");
    (field, built)
}

/// `robots N from (-2.0 mm, -1.62 mm) to (-1.0 mm, -1.58 mm) heading 0 deg for 20000 s`
/// on `examples/maze.stm`'s field, simulated and compacted as `stmc build` does: on
/// the analytic field as the build reads it (the checked table, built during the
/// run as a build builds it), on the exact map alone (every lookup inverted, a
/// subset), and on the image (blur and sensors, as the example states them). End
/// points are compared with a tight reference (rtol 1e-11: the exact map for the
/// field, the same image for the image) on a subset of the robots.
fn maze(n: usize) {
    use stmc::verify::measure;
    use stmc::verify::scene::Tracked;
    use stmc::verify::tabulated::{Table, Tabulated};
    // The images and the map, without the example's own robots.
    let (field, built) = maze_built();
    let field = &field;
    let cal = built.images.calibration.clone();
    let image = ImageField::new(field, &built.images.gray8, &cal);
    let robot = robot_model(field, &cal, ModelKind::Finite);
    let v = &field.verifies[0];
    let o = stmc::verify::run::options(field, v, 20000.0);
    let starts: Vec<Pose> = (0..n)
        .map(|i| {
            let t = i as f64 / (n.max(2) - 1) as f64;
            Pose {
                x: -2000.0 + 1000.0 * t,
                y: -1620.0 + 40.0 * t,
                heading: 0.0,
            }
        })
        .collect();
    let q = measure::Queries {
        targets: vec![[2600.0, 1600.0]],
        ..Default::default()
    };
    let threads = rayon::current_num_threads();
    println!(
        "stmc: {n} robots through maze, finite-width model, sensor 40 um, blur 8 um, as `stmc build` runs them, {threads} threads"
    );
    #[derive(Clone, Copy, PartialEq)]
    enum On {
        Table,
        Exact,
        Image,
    }
    let run = |on: On, starts: &[Pose], rtol: f64| {
        let mut o = o.clone();
        o.ode.rtol = rtol;
        o.ode.atol = rtol;
        let table = Table::new(&built.model, field.pixel_grid());
        let (t, cpu) = (Instant::now(), cpu_seconds());
        let runs: Vec<Trajectory> = starts
            .par_iter()
            .map(|&s| {
                let mut tr = match on {
                    On::Table => simulate(&Tabulated::new(&table, &built.model), &robot, s, &o),
                    On::Exact => simulate(&Tracked::new(&built.model), &robot, s, &o),
                    On::Image => simulate(&image as &dyn Scene, &robot, s, &o),
                };
                measure::compact(&mut tr, s, &q, field.pixel_um);
                tr
            })
            .collect();
        ((t.elapsed().as_secs_f64(), cpu_seconds() - cpu), runs)
    };
    // The accuracy subset: 10 robots spread over the N.
    let k = n.clamp(1, 10);
    let subset: Vec<Pose> = (0..k)
        .map(|i| starts[i * (n - 1) / (k - 1).max(1)])
        .collect();
    let rtol = o.ode.rtol;
    if let Ok(list) = std::env::var("MAZE_RTOLS") {
        for r in list.split(',') {
            let r: f64 = r.parse().unwrap();
            if let Ok(dx) = std::env::var("MAZE_SHIFT") {
                let dx: f64 = dx.parse().unwrap();
                let mut od = o.clone();
                od.ode.rtol = r;
                od.ode.atol = r;
                let a = simulate(&image as &dyn Scene, &robot, subset[0], &od);
                let mut s1 = subset[0];
                s1.x += dx;
                let b = simulate(&image as &dyn Scene, &robot, s1, &od);
                let mut s2 = subset[0];
                s2.y += dx;
                let c = simulate(&image as &dyn Scene, &robot, s2, &od);
                println!(
                    "shift {dx}: {:.4} {:.4}",
                    (a.end.x - b.end.x).hypot(a.end.y - b.end.y),
                    (a.end.x - c.end.x).hypot(a.end.y - c.end.y)
                );
                continue;
            }
            let (_, runs) = run(On::Image, &subset, r);
            let mut od = o.clone();
            od.ode.rtol = r;
            od.ode.atol = r;
            od.ode.dense = true;
            let a = simulate(&image as &dyn Scene, &robot, subset[0], &od);
            od.ode.rtol = 1e-13;
            od.ode.atol = 1e-13;
            let b = simulate(&image as &dyn Scene, &robot, subset[0], &od);
            let mut t = 0.0;
            while t < a.t_end.min(b.t_end) {
                let (pa, pb) = (a.sample(t).unwrap(), b.sample(t).unwrap());
                println!(
                    "  t {t:.0} at ({:.1}, {:.1}) heading {:.3} off {:.3e}",
                    pb.x,
                    pb.y,
                    pb.heading,
                    (pa.x - pb.x).hypot(pa.y - pb.y)
                );
                t += 250.0;
            }
            for t in &runs {
                println!(
                    "rtol {r:e}: {:?} t {:.4} end ({:.5}, {:.5}) steps {} nfev {}",
                    t.outcome, t.t_end, t.end.x, t.end.y, t.steps, t.nfev
                );
            }
        }
        return;
    }
    // `MAZE_ON=table|exact|image`: that one alone, no references (for profiling).
    if let Ok(which) = std::env::var("MAZE_ON") {
        let on = match which.as_str() {
            "table" => On::Table,
            "exact" => On::Exact,
            _ => On::Image,
        };
        let ((secs, cpu), runs) = run(on, &starts, rtol);
        let m = starts.len() as f64;
        let nfev = runs.iter().map(|t| t.nfev).sum::<usize>() as f64 / m;
        println!(
            "  {which}: {:.3} ms per robot, CPU {:.3} ms, {nfev:.0} evaluations",
            1e3 * secs / m,
            1e3 * cpu / m
        );
        return;
    }
    // `MAZE_IMAGE_RTOL=R`: the image's robots at rtol = atol = R instead of the
    // build's (for a comparison with scipy at equal error; scipy keeps the build's).
    let image_rtol: f64 = std::env::var("MAZE_IMAGE_RTOL")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(rtol);
    let (_, ref_field) = run(On::Exact, &subset, 1e-11);
    let (_, ref_image) = run(On::Image, &subset, 1e-11);
    let worst = |runs: &[Trajectory], reference: &[Trajectory]| {
        runs.iter()
            .zip(reference)
            .map(|(a, b)| (a.end.x - b.end.x).hypot(a.end.y - b.end.y))
            .fold(0.0, f64::max)
    };
    for (name, on) in [
        ("field (table)", On::Table),
        ("field (exact)", On::Exact),
        ("image", On::Image),
    ] {
        // The exact map alone is slow: time it on the subset.
        let these = if on == On::Exact { &subset } else { &starts };
        let rtol = if on == On::Image { image_rtol } else { rtol };
        let ((secs, cpu), runs) = run(on, these, rtol);
        let m = these.len().max(1) as f64;
        let steps = runs.iter().map(|t| t.steps).sum::<usize>() as f64 / m;
        let nfev = runs.iter().map(|t| t.nfev).sum::<usize>() as f64 / m;
        let arrived = runs
            .iter()
            .filter(|t| t.outcome == stmc::verify::simulate::Outcome::Arrived)
            .count();
        // `MAZE_DUMP=PREFIX`: every robot's outcome, end and counts to
        // `PREFIX.table` / `.exact` / `.image`, every number to its last bit (for
        // checking a change that means to keep them).
        if let Ok(prefix) = std::env::var("MAZE_DUMP") {
            let lines: Vec<String> = runs
                .iter()
                .map(|t| {
                    format!(
                        "{:?} {:?} {:?} {:?} {:?} {:?} {:?} {} {}",
                        t.outcome,
                        t.t_end,
                        t.end.x,
                        t.end.y,
                        t.end.heading,
                        t.path_length,
                        t.min_clearance,
                        t.steps,
                        t.nfev
                    )
                })
                .collect();
            let tag = match on {
                On::Table => "table",
                On::Exact => "exact",
                On::Image => "image",
            };
            std::fs::write(format!("{prefix}.{tag}"), lines.join("\n")).expect("MAZE_DUMP");
        }
        let (_, sub) = if on == On::Exact {
            ((0.0, 0.0), runs.clone())
        } else {
            run(on, &subset, rtol)
        };
        let reference = if on == On::Image {
            &ref_image
        } else {
            &ref_field
        };
        if on == On::Image {
            maze_json(
                field,
                &image,
                &robot,
                &o,
                &subset,
                &sub,
                reference,
                (cpu / m, secs / m, rtol),
            );
        }
        if std::env::var_os("MAZE_DETAIL").is_some() {
            for ((a, b), s) in sub.iter().zip(reference).zip(&subset) {
                println!(
                    "    start ({:.1}, {:.1}): {:?} at {:.1} s vs {:?} at {:.1} s, {} steps, off {:.3e} um",
                    s.x,
                    s.y,
                    a.outcome,
                    a.t_end,
                    b.outcome,
                    b.t_end,
                    a.steps,
                    (a.end.x - b.end.x).hypot(a.end.y - b.end.y)
                );
            }
        }
        println!(
            "  {name:<14} {secs:.3} s ({:.3} ms per robot; CPU {:.3} ms per robot), {steps:.0} steps and {nfev:.0} evaluations per robot, {arrived}/{} arrived; worst end point {:.2e} um from rtol 1e-11",
            1e3 * secs / m,
            1e3 * cpu / m,
            these.len(),
            worst(&sub, reference),
        );
    }
}

/// What `bench/compare_scipy.py --maze` needs: the blurred image's intensities
/// (`target/bench/maze.f64`, row-major from the top), the walls, the robot and the
/// options (`rtol` the build's, scipy's; `stmc_rtol` the image robots' here), and
/// stmc's end points on the subset with their rtol 1e-11 reference.
#[allow(clippy::too_many_arguments)]
fn maze_json(
    field: &stmc::resolve::program::Field,
    image: &ImageField,
    robot: &stmc::verify::robot::Model,
    o: &SimOptions,
    starts: &[Pose],
    ends: &[Trajectory],
    reference: &[Trajectory],
    (cpu_per_robot, wall_per_robot, stmc_rtol): (f64, f64, f64),
) {
    let (w, h) = (field.width_px as usize, field.height_px as usize);
    let mut raw = Vec::with_capacity(8 * w * h);
    for j in 0..h {
        for i in 0..w {
            raw.extend_from_slice(&image.pixel(i, j).to_le_bytes());
        }
    }
    std::fs::create_dir_all("target/bench").expect("target/bench");
    std::fs::write("target/bench/maze.f64", raw).expect("maze image");
    let target = o.target.expect("the maze has a target");
    let end = |t: &[Trajectory]| {
        t.iter()
            .map(|t| [t.end.x, t.end.y, t.end.heading, t.t_end])
            .collect::<Vec<_>>()
    };
    let json = serde_json::json!({
        "image_f64": "target/bench/maze.f64",
        "width_px": w, "height_px": h, "pixel_um": field.pixel_um,
        "extent_um": field.extent_um,
        "polygon": field.regions[0].polygon,
        "k": robot.k, "half_width_um": robot.half_width(),
        "sensor_half_um": robot.sensor.map_or(0.0, |s| 0.5 * s.size_um),
        "target": target.p, "target_radius_um": target.radius,
        "stall_speed": o.stall_speed,
        "t_max": o.t_max, "rtol": o.ode.rtol, "stmc_rtol": stmc_rtol, "max_step": o.ode.max_step,
        "threads": rayon::current_num_threads(),
        "starts": starts.iter().map(|s| [s.x, s.y, s.heading]).collect::<Vec<_>>(),
        "stmc_cpu_per_robot": cpu_per_robot,
        "stmc_wall_per_robot": wall_per_robot,
        "stmc_end": end(ends),
        "reference_end": end(reference),
        "outcomes": ends.iter().map(|t| stmc::verify::run::outcome_name(t.outcome)).collect::<Vec<_>>(),
    });
    std::fs::write(
        "target/bench/maze.json",
        serde_json::to_string(&json).expect("json"),
    )
    .expect("maze json");
}

/// `samples N` of the first robot of the program's first verify block, as `stmc
/// build` runs them (field and image, judged, compacted): with realistic variation
/// and rotational noise, and with no spread at all (every sample then is the
/// nominal robot: the deterministic cost). Target: at most 1.2x.
fn samples(path: &str, n: usize) {
    use stmc::resolve::program::{Noise, Variation};
    use stmc::verify::sample::run_samples;
    let src = std::fs::read_to_string(path).expect("run from the repository root");
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        path,
        None,
        src.into_bytes(),
        &SearchPath::default(),
    );
    let program = out.program;
    let field = &program.fields[0];
    let built = build_field(&program, field, &|| {}).expect("builds");
    let cal = built.images.calibration;
    let image = ImageField::new(field, &built.images.gray8, &cal);
    let mut v = field.verifies[0].clone();
    v.groups.truncate(1);
    v.groups[0].starts.truncate(1);
    v.samples = Some(n);
    let time = |v: &stmc::resolve::program::Verify| {
        let t = Instant::now();
        // A table of its own for each run (as a build's): each pays for its tiles.
        let table = (n >= stmc::verify::tabulated::TABLE_MIN_ROBOTS)
            .then(|| stmc::verify::tabulated::Table::new(&built.model, field.pixel_grid()));
        let s = run_samples(
            field,
            &built.model,
            table.as_ref(),
            &image,
            &cal,
            v,
            0,
            0,
            &|| {},
        );
        let secs = t.elapsed().as_secs_f64();
        let ok = s
            .samples
            .iter()
            .filter(|x| x.field.holds.first() == Some(&true))
            .count();
        // Steps and evaluations of the kept (first few) samples on the field.
        let m = s.drawn.len().max(1) as f64;
        let steps = s.drawn.iter().map(|d| d.field.steps).sum::<usize>() as f64 / m;
        let nfev = s.drawn.iter().map(|d| d.field.nfev).sum::<usize>() as f64 / m;
        println!("    ({steps:.0} steps, {nfev:.0} evaluations per sample on the field)");
        (secs, ok)
    };
    let (t_nominal, ok_nominal) = time(&v);
    // The same robots with kicks of no consequence (D_r = 1e-12: kicks at the
    // longest interval, `run::kick_bound`, at most the 2.3e-5 one's 1.4x): the
    // cost of the noise scheme itself, on the nominal paths.
    v.noise = Noise {
        rotation: Some(1e-12),
        position: None,
    };
    let (t_kicked, ok_kicked) = time(&v);
    v.noise = Noise::default();
    let realistic = Variation {
        speed: Some(0.1),
        turn_bias: Some(0.01),
        heading: Some(2f64.to_radians()),
        start: Some(10.0),
        ..Default::default()
    };
    v.variation = realistic;
    let (t_varied, ok_varied) = time(&v);
    v.noise = Noise {
        rotation: Some(2.3e-5),
        position: None,
    };
    let (t_noisy, ok_noisy) = time(&v);
    let threads = rayon::current_num_threads();
    let per = |t: f64| 1e3 * t * threads as f64 / n.max(1) as f64;
    println!(
        "stmc: {n} samples of {path}'s first robot (field and image, judged), {threads} threads"
    );
    println!(
        "  no spread (the deterministic robot): {t_nominal:.3} s, {:.3} ms CPU per sample; first expectation holds for {ok_nominal}/{n}",
        per(t_nominal)
    );
    println!(
        "  no spread, kicked (noise 1e-12 rad^2/s): {t_kicked:.3} s, {:.3} ms CPU per sample ({:.2}x the deterministic robot); holds for {ok_kicked}/{n}",
        per(t_kicked),
        t_kicked / t_nominal
    );
    println!(
        "  speed 10 %, turn bias 1 %, heading 2 deg, start 10 um: {t_varied:.3} s, {:.3} ms CPU per sample ({:.2}x; other paths); holds for {ok_varied}/{n}",
        per(t_varied),
        t_varied / t_nominal
    );
    println!(
        "  + rotation noise 2.3e-5 rad^2/s: {t_noisy:.3} s, {:.3} ms CPU per sample ({:.2}x; other paths); holds for {ok_noisy}/{n}",
        per(t_noisy),
        t_noisy / t_nominal
    );
}

/// The noise scheme's own cost: N maze robots (the starts of [`maze`]) on the table
/// and on the image, deterministic, and cut into the pieces of the maze's
/// `noise rotation 2.3e-5 rad^2/s` (a kick every 54 s) with kicks of zero size, so
/// that both run the same robot: the extra steps and evaluations are the pieces'
/// (each a restart), and the end points may differ by the integrator's tolerance
/// alone. Then the same robots with the real kicks (other paths), for scale.
fn noise_pieces(n: usize) {
    use stmc::verify::noise::{self, Kicks};
    use stmc::verify::tabulated::{Table, Tabulated};
    // The images and the map, without the example's own robots.
    let (field, built) = maze_built();
    let field = &field;
    let cal = built.images.calibration.clone();
    let image = ImageField::new(field, &built.images.gray8, &cal);
    let robot = robot_model(field, &cal, ModelKind::Finite);
    let o = stmc::verify::run::options(field, &field.verifies[0], 20000.0);
    let oi = stmc::verify::run::image_options(field, &robot, &o);
    let table = Table::new(&built.model, field.pixel_grid());
    let starts: Vec<Pose> = (0..n)
        .map(|i| {
            let t = i as f64 / (n.max(2) - 1) as f64;
            Pose {
                x: -2000.0 + 1000.0 * t,
                y: -1620.0 + 40.0 * t,
                heading: 0.0,
            }
        })
        .collect();
    let dr = 2.3e-5;
    let interval = noise::interval(20000.0, 1.0e3, dr, 0.0);
    let kicked = |o: &SimOptions, rotation: f64, i: usize| {
        let mut o = o.clone();
        o.noise = Some(Kicks {
            rotation,
            position: 0.0,
            interval,
            seed: 0x5eed + i as u64,
        });
        o
    };
    println!(
        "stmc: noise pieces, {n} maze robots, kick interval {interval:.1} s, {} threads",
        rayon::current_num_threads()
    );
    for (name, on_image, o) in [("field (table)", false, &o), ("image", true, &oi)] {
        let run = |make: &(dyn Fn(usize) -> SimOptions + Sync)| {
            let cpu = cpu_seconds();
            let runs: Vec<Trajectory> = starts
                .par_iter()
                .enumerate()
                .map(|(i, &s)| {
                    // A tabulated view per robot (it keeps a robot's lookup hints).
                    if on_image {
                        simulate(&image as &dyn Scene, &robot, s, &make(i))
                    } else {
                        simulate(&Tabulated::new(&table, &built.model), &robot, s, &make(i))
                    }
                })
                .collect();
            (cpu_seconds() - cpu, runs)
        };
        let per = |runs: &[Trajectory]| {
            let m = runs.len().max(1) as f64;
            (
                runs.iter().map(|t| t.steps).sum::<usize>() as f64 / m,
                runs.iter().map(|t| t.nfev).sum::<usize>() as f64 / m,
            )
        };
        let (c0, plain) = run(&|_| o.clone());
        let (c1, pieces) = run(&|i| kicked(o, 0.0, i));
        let (c2, noisy) = run(&|i| kicked(o, dr, i));
        let (s0, e0) = per(&plain);
        let (s1, e1) = per(&pieces);
        let (s2, e2) = per(&noisy);
        let worst = plain
            .iter()
            .zip(&pieces)
            .map(|(a, b)| (a.end.x - b.end.x).hypot(a.end.y - b.end.y))
            .fold(0.0, f64::max);
        let same = plain
            .iter()
            .zip(&pieces)
            .filter(|(a, b)| a.outcome == b.outcome)
            .count();
        let ms = |c: f64| 1e3 * c / n.max(1) as f64;
        println!("  {name}:");
        println!(
            "    deterministic: {s0:.1} steps, {e0:.1} evaluations, {:.2} ms CPU per robot",
            ms(c0)
        );
        println!(
            "    in kick pieces, zero kicks: {s1:.1} steps, {e1:.1} evaluations ({:.3}x), {:.2} ms CPU per robot; same outcome {same}/{n}, end points within {worst:.2e} um",
            e1 / e0,
            ms(c1)
        );
        println!(
            "    kicks of 2.3e-5 rad^2/s (other paths): {s2:.1} steps, {e2:.1} evaluations, {:.2} ms CPU per robot",
            ms(c2)
        );
    }
}

/// Image step candidates (bench/README.md, "Image robots and kinks"): each
/// `SPECS` entry (`;`-separated) is `adopted` (`verify::run::image_options`) or
/// `plain|kinks,RTOL[,bs]`: Dormand–Prince (or with `bs` Bogacki–Shampine) at
/// rtol = atol = RTOL, with steps ending at the image's kinks or not. Each is run
/// on turn180's image (point motors, and blur 8 µm with 40 µm sensors) and on the
/// maze's (`MAZE_N` robots, default 10), against `REF` (default `kinks,1e-12`):
/// steps, evaluations, CPU time and median and worst end-point distance per robot.
/// `cargo bench --bench robots -- N --image-steps`.
fn image_steps(n: usize) {
    use stmc::verify::image_field::kink_bound;
    let specs: Vec<String> = std::env::var("SPECS")
        .unwrap_or_else(|_| {
            "plain,1e-8;plain,1e-10;plain,1e-8,bs;kinks,1e-8;kinks,1e-6;kinks,1e-6,bs;kinks,1e-4,bs;adopted".into()
        })
        .split(';')
        .map(String::from)
        .collect();
    let reference = std::env::var("REF").unwrap_or_else(|_| "kinks,1e-12".into());
    let candidate = |field: &stmc::resolve::program::Field,
                     robot: &stmc::verify::robot::Model,
                     o: &SimOptions,
                     spec: &str| {
        if spec == "adopted" {
            return stmc::verify::run::image_options(field, robot, o);
        }
        let mut o = o.clone();
        let mut it = spec.split(',');
        if it.next() == Some("kinks") {
            o.ode.step_bound = Some(kink_bound(&field.pixel_grid(), robot));
        }
        let r: f64 = it
            .next()
            .and_then(|r| r.parse().ok())
            .expect("SPECS: an rtol");
        o.ode.rtol = r;
        o.ode.atol = r;
        if it.next() == Some("bs") {
            o.ode.method = ode::dopri::Method::BogackiShampine32;
        }
        o
    };
    let report = |name: &str,
                  image: &ImageField,
                  robot: &stmc::verify::robot::Model,
                  field: &stmc::resolve::program::Field,
                  starts: &[Pose],
                  o: &SimOptions| {
        let refs = run_all(
            image,
            robot,
            starts,
            &candidate(field, robot, o, &reference),
        );
        println!("{name}: {} robots, reference {reference}", starts.len());
        for spec in &specs {
            let so = candidate(field, robot, o, spec);
            let cpu = cpu_seconds();
            let runs = run_all(image, robot, starts, &so);
            let cpu = cpu_seconds() - cpu;
            let m = starts.len() as f64;
            let steps = runs.iter().map(|t| t.steps).sum::<usize>() as f64 / m;
            let nfev = runs.iter().map(|t| t.nfev).sum::<usize>() as f64 / m;
            let e: Vec<f64> = runs
                .iter()
                .zip(&refs)
                .map(|(a, b)| (a.end.x - b.end.x).hypot(a.end.y - b.end.y))
                .collect();
            let worst = e.iter().copied().fold(0.0, f64::max);
            let same = runs
                .iter()
                .zip(&refs)
                .filter(|(a, b)| a.outcome == b.outcome)
                .count();
            println!(
                "  {spec:<16} {steps:6.0} steps {nfev:7.0} evaluations, CPU {:.2} ms per robot, end point median {:.2e} um, worst {worst:.2e} um, outcome as the reference's {same}/{}",
                1e3 * cpu / m,
                median(e.clone()),
                starts.len()
            );
        }
    };
    let src =
        std::fs::read_to_string("examples/turn180.stm").expect("run from the repository root");
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        "turn180.stm",
        None,
        src.into_bytes(),
        &SearchPath::default(),
    );
    let program = out.program;
    let field = &program.fields[0];
    let built = build_field(&program, field, &|| {}).expect("turn180 builds");
    let cal = built.images.calibration.clone();
    let image = ImageField::new(field, &built.images.gray8, &cal);
    let robot = robot_model(field, &cal, ModelKind::Finite);
    let starts = stmc::verify::turn180_robots::starts(n);
    // The field's tolerance; each candidate sets its own.
    let o = stmc::verify::turn180_robots::options(field, 1e-8);
    report("turn180 image", &image, &robot, field, &starts, &o);
    let mut bench_field = field.clone();
    bench_field.projector.blur_um = 8.0;
    let blurred = ImageField::new(&bench_field, &built.images.gray8, &cal);
    let sensed = robot.with_sensor(stmc::resolve::program::Sensor {
        shape: stmc::resolve::program::SensorShape::Square,
        size_um: 40.0,
    });
    report(
        "turn180 image, blur 8 um + sensor 40 um",
        &blurred,
        &sensed,
        field,
        &starts,
        &o,
    );
    // The maze, its robots as the maze bench spreads them.
    // The images and the map, without the example's own robots.
    let (field, built) = maze_built();
    let field = &field;
    let cal = built.images.calibration.clone();
    let image = ImageField::new(field, &built.images.gray8, &cal);
    let robot = robot_model(field, &cal, ModelKind::Finite);
    let o = stmc::verify::run::options(field, &field.verifies[0], 20000.0);
    let k: usize = std::env::var("MAZE_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let starts: Vec<Pose> = (0..k)
        .map(|i| {
            let t = i as f64 / (k.max(2) - 1) as f64;
            Pose {
                x: -2000.0 + 1000.0 * t,
                y: -1620.0 + 40.0 * t,
                heading: 0.0,
            }
        })
        .collect();
    report(
        "maze image (blur 8 um, sensor 40 um)",
        &image,
        &robot,
        field,
        &starts,
        &o,
    );
}
