//! Right-hand-side evaluations per image robot: counts, not times, so that a
//! regression in the step control or in the smoothness of what robots read shows
//! here (speed itself is shown by `cargo bench --bench robots`). Each count is
//! asserted with the end points' agreement with a tight reference (rtol 1e-10).

mod common;

use stmc::resolve::program::{Model as ModelKind, Sensor, SensorShape};
use stmc::verify::image_field::ImageField;
use stmc::verify::run::robot_model;
use stmc::verify::scene::Scene;
use stmc::verify::simulate::{Trajectory, simulate};
use stmc::verify::turn180_robots;

/// Mean evaluations per robot, and the worst end-point distance (µm) from `reference`.
fn compare(runs: &[Trajectory], reference: &[Trajectory]) -> (f64, f64) {
    let nfev = runs.iter().map(|t| t.nfev).sum::<usize>() as f64 / runs.len() as f64;
    let worst = runs
        .iter()
        .zip(reference)
        .map(|(a, b)| (a.end.x - b.end.x).hypot(a.end.y - b.end.y))
        .fold(0.0, f64::max);
    (nfev, worst)
}

/// turn180 on its image with the bench model (blur 8 um, 40 um sensors), robots as
/// in the robots bench, rtol 1e-6. Measured: 807 evaluations per robot, worst end
/// point 2.0 um from the reference.
#[test]
fn turn180_image_robots_with_the_bench_model() {
    let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/turn180.stm"))
        .unwrap();
    let built = common::build_first(&src);
    let program = common::compile(&src);
    let mut field = program.fields[0].clone();
    field.projector.blur_um = 8.0;
    let cal = built.images.calibration;
    let image = ImageField::new(&field, &built.images.gray8, &cal);
    let robot = robot_model(&field, &cal, ModelKind::Finite).with_sensor(Sensor {
        shape: SensorShape::Square,
        size_um: 40.0,
    });
    let starts = turn180_robots::starts(12);
    let o = turn180_robots::options(&field, 1e-6);
    let run = |rtol: f64| -> Vec<Trajectory> {
        let mut o = o.clone();
        o.ode.rtol = rtol;
        o.ode.atol = rtol;
        starts
            .iter()
            .map(|&s| simulate(&image as &dyn Scene, &robot, s, &o))
            .collect()
    };
    let reference = run(1e-10);
    let (nfev, worst) = compare(&run(1e-6), &reference);
    eprintln!("turn180 image, bench model: {nfev:.0} evaluations per robot, worst {worst:e} um");
    assert!(nfev < 880.0, "{nfev} evaluations per robot");
    assert!(worst < 3.0, "worst end point {worst} um from the reference");
}
