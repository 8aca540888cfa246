//! Robots on the image step from kink to kink (`verify::run::image_options`): the
//! bilinear light is only C0 across the grid lines between pixel centres, and each
//! step ends where a motor next crosses one. Asserted as counts and distances, not
//! times: the end points agree with a tight reference (rtol 1e-10 and tighter), and
//! the evaluations per robot stay below what was measured, so that a regression in
//! the step control shows here (speed itself: `cargo bench --bench robots --
//! N --image-steps`, bench/README.md).

mod common;

use std::cell::Cell;
use stmc::place::FieldModel;
use stmc::resolve::program::{Model as ModelKind, Sensor, SensorShape};
use stmc::verify::image_field::{ImageField, kink_bound};
use stmc::verify::run::{image_options, robot_model};
use stmc::verify::scene::Scene;
use stmc::verify::simulate::{Trajectory, simulate};
use stmc::verify::timed::{Frames, Held, render_frames, verify_timed};
use stmc::verify::turn180_robots;

fn example(name: &str) -> String {
    std::fs::read_to_string(format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

/// Mean evaluations per robot, and the worst end-point distance (µm) from `reference`
/// (every outcome the reference's).
fn compare(runs: &[Trajectory], reference: &[Trajectory]) -> (f64, f64) {
    let nfev = runs.iter().map(|t| t.nfev).sum::<usize>() as f64 / runs.len() as f64;
    let worst = runs
        .iter()
        .zip(reference)
        .map(|(a, b)| {
            assert_eq!(a.outcome, b.outcome);
            (a.end.x - b.end.x).hypot(a.end.y - b.end.y)
        })
        .fold(0.0, f64::max);
    (nfev, worst)
}

/// turn180's point motors on its image, 12 robots of the robots bench: as adopted,
/// against Dormand–Prince with the same kink bound at rtol 1e-12. Measured: 14 393
/// evaluations per robot, worst end point 0.14 µm. Dormand–Prince at the field's
/// rtol 1e-8 without the bound (before): 48 000 evaluations, worst 30 µm (100 robots;
/// 11 µm at rtol 1e-10, so that is no reference).
#[test]
fn point_motors_on_the_image_step_from_kink_to_kink() {
    let src = example("turn180.stm");
    let built = common::build_first(&src);
    let program = common::compile(&src);
    let field = &program.fields[0];
    let cal = built.images.calibration;
    let image = ImageField::new(field, &built.images.gray8, &cal);
    let robot = robot_model(field, &cal, ModelKind::Finite);
    let starts = turn180_robots::starts(12);
    let o = turn180_robots::options(field, 1e-8);
    let run = |o: &stmc::verify::simulate::SimOptions| -> Vec<Trajectory> {
        starts
            .iter()
            .map(|&s| simulate(&image as &dyn Scene, &robot, s, o))
            .collect()
    };
    let mut tight = o.clone();
    tight.ode.rtol = 1e-12;
    tight.ode.atol = 1e-12;
    tight.ode.step_bound = Some(kink_bound(&field.pixel_grid(), &robot));
    let reference = run(&tight);
    let (nfev, worst) = compare(&run(&image_options(field, &robot, &o)), &reference);
    eprintln!("turn180 image: {nfev:.0} evaluations per robot, worst {worst:e} um");
    assert!(nfev < 16_000.0, "{nfev} evaluations per robot");
    assert!(worst < 0.5, "worst end point {worst} um from the reference");
}

/// Box-mean sensors read a C1 light: their options are the field's, unchanged
/// (bounding their steps at the boxes' kinks cost ten times the evaluations).
#[test]
fn box_mean_sensors_keep_the_fields_steps() {
    let src = example("turn180.stm");
    let program = common::compile(&src);
    let field = &program.fields[0];
    let cal = stmc::projector::Calibration::power(1.0, 1.0, 0.0);
    let robot = robot_model(field, &cal, ModelKind::Finite).with_sensor(Sensor {
        shape: SensorShape::Square,
        size_um: 40.0,
    });
    let o = turn180_robots::options(field, 1e-8);
    let io = image_options(field, &robot, &o);
    assert!(io.ode.step_bound.is_none());
    assert_eq!((io.ode.rtol, io.ode.method), (o.ode.rtol, o.ode.method));
    // The point robot and point motors are bounded.
    for m in [
        robot_model(field, &cal, ModelKind::Geodesic),
        robot_model(field, &cal, ModelKind::Finite),
    ] {
        assert!(image_options(field, &m, &o).ode.step_bound.is_some());
    }
}

/// The relay (issue 12) as the example has it, its five robots on both frames in
/// lockstep: every verdict holds and the image robots' evaluations stay below what
/// was measured (6 597 per robot; the bench's 1000 relay robots took 35 700 before, at rtol 1e-8 without the bound).
#[test]
fn relay_image_robots_step_from_kink_to_kink() {
    let src = example("relay.stm");
    let program = common::compile(&src);
    let field = &program.fields[0];
    let mut base = FieldModel::new(&program, &field.at(0.0).field).unwrap();
    let (specs, gray8, cal) = render_frames(&program, field, &base).unwrap();
    base.outside = cal.white;
    let held = Held(gray8.iter().map(Vec::as_slice).collect());
    let frames = Frames::each(&specs, &held, &cal);
    let v = verify_timed(&program, field, &base, &frames, &|| {}, &|_| {});
    assert!(
        v.expectations.iter().all(|e| e.passed),
        "{:?}",
        v.expectations
    );
    let nfev = v.robots.iter().map(|r| r.image.nfev).sum::<usize>() as f64 / v.robots.len() as f64;
    eprintln!("relay image: {nfev:.0} evaluations per robot");
    assert!(nfev < 7_000.0, "{nfev} evaluations per robot");
}

/// A scene counting its light lookups (a motor pair, a point, a gradient or a box
/// mean each count one): what the robot really asks of the light, which `nfev`
/// (the integrator's right-hand-side evaluations) does not see on its own.
struct Counted<'a> {
    inner: &'a dyn Scene,
    lookups: Cell<usize>,
}

impl Counted<'_> {
    fn count(&self) {
        self.lookups.set(self.lookups.get() + 1);
    }
}

impl Scene for Counted<'_> {
    fn at_time(&self, t: f64) {
        self.inner.at_time(t)
    }
    fn intensity(&self, p: [f64; 2]) -> f64 {
        self.count();
        self.inner.intensity(p)
    }
    fn intensity_pair(&self, c: [f64; 2], o: [f64; 2]) -> (f64, f64) {
        self.count();
        self.inner.intensity_pair(c, o)
    }
    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.count();
        self.inner.intensity_grad(p)
    }
    fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        self.inner.clearance(p)
    }
    fn inside(&self, p: [f64; 2]) -> Option<f64> {
        self.inner.inside(p)
    }
    fn patch_mean(&self, p: [f64; 2], sensor: Sensor, heading: f64) -> f64 {
        self.count();
        self.inner.patch_mean(p, sensor, heading)
    }
}

/// The stall event (speed below `stall_speed`) is checked at every step's end, where
/// the integrator's last stage has just evaluated the right-hand side: it reads the
/// speed kept from there (`simulate::LastSpeed`) and looks nothing up. So point
/// motors on turn180's image ask the light exactly once per evaluation, plus once for
/// the start's checks; before, once more per step (2140 of the relay's 6740 per
/// robot, uncounted).
#[test]
fn the_stall_event_reads_the_last_stages_speed() {
    let src = example("turn180.stm");
    let built = common::build_first(&src);
    let program = common::compile(&src);
    let field = &program.fields[0];
    let cal = built.images.calibration;
    let image = ImageField::new(field, &built.images.gray8, &cal);
    let robot = robot_model(field, &cal, ModelKind::Finite);
    let mut o = image_options(field, &robot, &turn180_robots::options(field, 1e-8));
    o.stall_speed = Some(1e-6 * field.robot.speed_um_per_s);
    for s in turn180_robots::starts(4) {
        let counted = Counted {
            inner: &image,
            lookups: Cell::new(0),
        };
        let t = simulate(&counted as &dyn Scene, &robot, s, &o);
        let lookups = counted.lookups.get();
        eprintln!(
            "{:?}: {} steps, {} evaluations, {lookups} lookups",
            t.outcome, t.steps, t.nfev
        );
        assert!(t.steps > 100, "{} steps: too short a run to tell", t.steps);
        assert_eq!(lookups, t.nfev + 1, "{} steps", t.steps);
    }
}
