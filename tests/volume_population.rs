//! Robot populations in a volume (`vary`, `noise`, `samples`, `with confidence`):
//! the rotational diffusion of a heading on the sphere against its exact
//! correlation laws, translational diffusion, the motor mismatch's circle, and
//! whole volumes drawn and judged over samples (determinism, seeds, the Wilson
//! verdict, the nominal robot at zero spread).

mod common;

use ode::dopri;
use stmc::resolve::volume::{Start3, Vec3};
use stmc::verify::noise::Kicks;
use stmc::verify::rng::derive;
use stmc::verify::volume::Scene3;
use stmc::verify::volume::robot::Model3;
use stmc::verify::volume::simulate::{Outcome3, Queries3, simulate3_with};

/// Uniform light in a box 2 mm on a side.
struct Uniform(f64);

impl Scene3 for Uniform {
    fn intensity(&self, _: Vec3) -> f64 {
        self.0
    }

    fn intensity_grad(&self, _: Vec3) -> (f64, Vec3) {
        (self.0, Vec3::zeros())
    }

    fn extent_um(&self) -> [[f64; 2]; 3] {
        [[-1000.0, 1000.0]; 3]
    }
}

fn opts() -> dopri::Options {
    dopri::Options {
        rtol: 1e-9,
        atol: 1e-9,
        max_step: 5.0,
        max_steps: 1_000_000,
        ..Default::default()
    }
}

/// Start at the centre, heading (2, -1, 2) / 3: off every coordinate plane.
const START: Start3 = Start3 {
    pos: Vec3::new(0.0, 0.0, 0.0),
    heading: Vec3::new(2.0 / 3.0, -1.0 / 3.0, 2.0 / 3.0),
};

/// `n` noisy runs of `model` for `t` s in uniform light, as a volume's samples
/// run (kick interval from `noise::interval`, each run its own stream).
fn runs(model: &Model3, rotation: f64, position: f64, t: f64, n: u64) -> Vec<Start3> {
    let interval = stmc::verify::noise::interval(t, 1000.0, rotation, position);
    (0..n)
        .map(|s| {
            let kicks = Kicks {
                rotation,
                position,
                interval,
                seed: derive(0x3d5e, &[s]),
            };
            let q = Queries3::default();
            let tr = simulate3_with(model, &Uniform(1.0), START, t, &opts(), &q, Some(&kicks));
            assert_eq!(tr.outcome, Outcome3::Timeout);
            assert!((tr.end.heading.norm_squared() - 1.0).abs() < 1e-12);
            tr.end
        })
        .collect()
}

/// Brownian motion of the heading on the sphere: `<chi(t) . chi(0)> = exp(-2 D_r t)`
/// and `<P2(chi(t) . chi(0))> = exp(-6 D_r t)` (the l = 1 and l = 2 harmonics
/// decay at l (l + 1) D_r). D_r = 0.01 rad²/s for 25 s: 2 D_r t = 0.5. Over
/// n = 6000 runs the standard errors are 0.0044 (cosine, its variance
/// 1/3 + 2/3 e^-1.5 - e^-1 = 0.114) and 0.0060 (P2, variance 0.218); bounds of 4
/// standard errors, 0.0175 and 0.024, so a D_r 10 % off (0.030 and 0.031 off)
/// fails both. The geodesic random walk's own bias (kicks of sd <= 0.05 rad) is
/// 4e-4 of the exponent, far below.
#[test]
fn a_heading_diffuses_on_the_sphere_at_the_stated_rate() {
    let (dr, t, n) = (0.01, 25.0, 6000);
    for model in [Model3::geodesic(1.0), Model3::finite(1.0, 10.0)] {
        let ends = runs(&model, dr, 0.0, t, n);
        let c: Vec<f64> = ends.iter().map(|e| e.heading.dot(&START.heading)).collect();
        let mean = c.iter().sum::<f64>() / n as f64;
        let p2 = c.iter().map(|c| 1.5 * c * c - 0.5).sum::<f64>() / n as f64;
        let (want, want2) = ((-2.0 * dr * t).exp(), (-6.0 * dr * t).exp());
        assert!(
            (mean - want).abs() < 0.0175,
            "{model:?}: <cos> {mean} vs {want}"
        );
        assert!(
            (p2 - want2).abs() < 0.024,
            "{model:?}: <P2> {p2} vs {want2}"
        );
    }
}

/// A still robot (k = 0) kicked in position: each coordinate's variance 2 D t, the
/// mean square displacement 6 D t. |r|² / (2 D t) is chi-squared with 3 degrees of
/// freedom, so over n = 4000 runs the MSD's relative standard error is
/// sqrt(2 / 3 / n) = 1.3 %; bound 5 %.
#[test]
fn a_still_robot_spreads_as_6_d_t() {
    let (d, t, n) = (0.5, 20.0, 4000);
    let ends = runs(&Model3::geodesic(0.0), 0.0, d, t, n);
    let msd = ends.iter().map(|e| e.pos.norm_squared()).sum::<f64>() / n as f64;
    let exact = 6.0 * d * t;
    assert!((msd / exact - 1.0).abs() < 0.05, "{msd} vs {exact}");
    for axis in 0..3 {
        // Each axis 2 D t, relative standard error sqrt(2 / n) = 2.2 %; bound 9 %.
        let v = ends.iter().map(|e| e.pos[axis].powi(2)).sum::<f64>() / n as f64;
        assert!((v / (2.0 * d * t) - 1.0).abs() < 0.09, "axis {axis}: {v}");
    }
}

/// A motor mismatch `e` turns a robot at `e k I / width` towards `-e1`: started
/// level along +x it circles clockwise seen from +z, in the xy-plane, as a field's
/// robot veers right.
#[test]
fn a_turn_bias_veers_right_on_a_circle() {
    // k = 2, I = 1.5, e = 0.01, half-width 10: 0.0015 rad/s; 100 s turn 0.15 rad.
    for base in [Model3::geodesic(2.0), Model3::finite(2.0, 10.0)] {
        let m = Model3 {
            turn_bias: Some((0.01, 10.0)),
            ..base
        };
        let start = Start3 {
            pos: Vec3::zeros(),
            heading: Vec3::x(),
        };
        let tr = stmc::verify::volume::simulate3(
            &m,
            &Uniform(1.5),
            start,
            100.0,
            &opts(),
            None,
            &[],
            &[],
        );
        let h = tr.end.heading;
        let (s, c) = 0.15f64.sin_cos();
        for (got, want) in h.iter().zip([c, -s, 0.0]) {
            assert!((got - want).abs() < 1e-7, "{base:?}: {h:?}");
        }
        // On the circle of radius speed / rate = 3 / 0.0015 = 2000 um.
        let r = 2000.0;
        let want = [r * s, -r * (1.0 - c), 0.0];
        for (got, want) in tr.end.pos.iter().zip(want) {
            assert!((got - want).abs() < 1e-4, "{base:?}: {:?}", tr.end.pos);
        }
    }
}

/// A robot that is not drawn (`skip_path`, as a sampled one) keeps no path and
/// measures the same as a drawn one: on a biased circle (k = 2, I = 1.5,
/// e = 0.1, half-width 10: 0.015 rad/s, radius 200 um) for 1.5 turns, its
/// closest approach to the circle's centre is the radius and it returns to its
/// start.
#[test]
fn a_robot_not_drawn_keeps_no_path_and_measures_the_same() {
    let m = Model3 {
        turn_bias: Some((0.1, 10.0)),
        ..Model3::finite(2.0, 10.0)
    };
    let start = Start3 {
        pos: Vec3::zeros(),
        heading: Vec3::x(),
    };
    let t = 1.5 * 2.0 * std::f64::consts::PI / 0.015;
    let drawn = Queries3 {
        targets: vec![Vec3::new(0.0, -200.0, 0.0)],
        aways: vec![20.0],
        ..Default::default()
    };
    let undrawn = Queries3 {
        skip_path: true,
        ..drawn.clone()
    };
    let a = simulate3_with(&m, &Uniform(1.5), start, t, &opts(), &drawn, None);
    let b = simulate3_with(&m, &Uniform(1.5), start, t, &opts(), &undrawn, None);
    assert!(a.path.len() > 100 && b.path.is_empty(), "{}", a.path.len());
    assert_eq!(
        (a.end.pos, a.t_end, a.outcome, a.farthest),
        (b.end.pos, b.t_end, b.outcome, b.farthest)
    );
    assert_eq!((&a.closest, &a.returns), (&b.closest, &b.returns));
    assert!((a.closest[0] - 200.0).abs() < 1e-3, "{:?}", a.closest);
    assert!(a.returns[0].is_some_and(|r| r < 0.5), "{:?}", a.returns);
    assert!((a.farthest - 400.0).abs() < 1e-2, "{}", a.farthest);
}

const RALLY: &str = "use lenses\nvolume v {\n box 2 mm x 2 mm x 2 mm\n voxel 50 um\n \
    robot width 20 um, speed 20 um/s\n rally at (0, 0, 0) mm\n";

fn report(body: &str) -> stmc::report::volume::VolumeReport {
    let p = common::compile(&format!("{RALLY}{body}\n}}\n"));
    stmc::build::volume::build_volume(&p, &p.volumes[0])
        .unwrap_or_else(|_| panic!("builds"))
        .report
}

/// Starts well within 90 deg of the rally point: every robot arrives.
const INBOUND: &str = "robots 2 at (0.6, 0.4, 0.3) mm heading 213.69 deg elevation -22.62 deg spread 20 deg for 1200 s";

/// With no spread and no noise every sample is its nominal robot: each start's
/// samples all do what it does, on the field and on the slices.
#[test]
fn samples_without_spread_are_the_nominal_robots() {
    let r = report(&format!(
        "verify {{\n {INBOUND}\n vary speed 0 %, heading 0 deg\n samples 3\n expect all arrive within 50 um\n expect all turned 50 deg within 5 deg\n}}"
    ));
    let b = &r.blocks[0];
    assert_eq!(b.samples_per_start, Some(3));
    for robot in &b.robots {
        for run in [&robot.field, &robot.image] {
            assert_eq!(run.samples.len(), 2);
            assert!(run.outcome == "arrived", "{}", run.outcome);
            assert_eq!((run.samples[0].n, run.samples[0].succeeded), (3, 3));
            let turned = (run.turned_deg - 50.0).abs() <= 5.0;
            assert_eq!(run.samples[1].succeeded, if turned { 3 } else { 0 });
            // The arrival times are the nominal robot's.
            let a = run.arrival_s.as_ref().expect("arrived");
            assert_eq!([a.median, a.p10, a.p90], [run.t_end; 3]);
        }
    }
    assert!(r.expectations[0].passed, "{}", r.expectations[0].detail);
    assert!(
        r.expectations[0]
            .detail
            .starts_with("6/6 samples on the field"),
        "{}",
        r.expectations[0].detail
    );
}

/// `with confidence`: all 30 samples arrive, so the fraction is 100 % and the
/// Wilson interval at 95 % is 88.65 % … 100 %: `at least 85 %` holds with that
/// confidence, `at least 90 %` does not (and does without it).
#[test]
fn confidence_is_the_wilson_lower_bound_over_samples() {
    let r = report(&format!(
        "verify {{\n {INBOUND}\n vary start 5 um\n samples 15\n \
         expect at least 85 % arrive within 50 um with confidence 95 %\n \
         expect at least 90 % arrive within 50 um with confidence 95 %\n \
         expect at least 90 % arrive within 50 um\n}}"
    ));
    let e = &r.expectations;
    for x in e {
        assert!(
            x.detail.contains("30/30 samples on the field"),
            "{}",
            x.detail
        );
    }
    assert!(e[0].passed, "{}", e[0].detail);
    assert!(!e[1].passed, "{}", e[1].detail);
    assert!(
        e[1].detail
            .contains("lower bound at 95.0 % confidence 88.6 % < 90.0 %"),
        "{}",
        e[1].detail
    );
    assert!(e[2].passed, "{}", e[2].detail);
}

/// A noisy population: the same bytes on 1 and 4 threads, other draws with
/// another seed, and noise that matters (some samples fail where the nominal
/// robots all arrive).
#[test]
fn samples_are_deterministic_and_seeded() {
    let body = format!(
        "verify {{\n {INBOUND}\n vary speed 10 %, heading 5 deg, start 20 um, turn bias 2 %\n \
         noise rotation 2e-3 rad^2/s, position 0.05 um^2/s\n samples 20\n \
         expect at least 50 % arrive within 50 um\n}}"
    );
    let p = common::compile(&format!("{RALLY}{body}\n}}\n"));
    let json = |threads: usize, seed: u64| {
        let mut p = p.clone();
        p.volumes[0].verifies[0].seed = seed;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            stmc::build::volume::build_volume(&p, &p.volumes[0])
                .unwrap_or_else(|_| panic!("builds"))
                .report
                .to_json()
        })
    };
    let one = json(1, 0);
    assert_eq!(one, json(4, 0));
    let other = json(1, 7);
    assert_ne!(one, other);
    let r = report(&body);
    let s = &r.blocks[0].robots[0].field.samples[0];
    assert_eq!(s.n, 20);
    assert!(s.succeeded < 20, "noise this strong loses some: {s:?}");
    assert!(
        r.blocks[0]
            .robots
            .iter()
            .all(|r| r.field.outcome == "arrived")
    );
}
