//! The paths picture: steps drawn as the curves the robots drove (not chords that
//! cut across walls), and the same bytes on any number of threads.

mod common;

use stmc::geometry::signed_distance;
use stmc::report::paths::drawn_curves;
use stmc::report::step_curve::point;
use stmc::verify::robot::Model;
use stmc::verify::simulate::{Pose, SimOptions, simulate};

/// A maze robot (the example's first, on the exact field) through all five
/// U-turns. Recorded at every step (at most 46 um apart), its chords stay inside
/// the corridor too; recorded at every 32nd step (up to 1.4 mm apart, as an
/// integrator taking far longer steps would record it), the chords between the
/// recorded points cut through the walls at the turns (112 um deep, measured)
/// while the curves the picture draws through the same points, tangent to the
/// robot's headings, stay inside the corridor (44 um clear, measured; the robot
/// itself keeps 68 um).
#[test]
fn steps_are_drawn_inside_the_corridor_where_chords_cut_through_walls() {
    let src =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/maze.stm")).unwrap();
    let program = common::compile(&src);
    let corridor = program.fields[0].regions[0].polygon.clone();
    let model = common::field_model(&src);
    // The maze's robot: 20 um/s at white (61899.8, as the build chooses it).
    let robot = Model::finite(20.0 / 61899.8, 10.0);
    let mut o = SimOptions {
        t_max: 20000.0,
        ..SimOptions::default()
    };
    o.ode.max_step = 5.0;
    let start = Pose {
        x: -2000.0,
        y: -1600.0,
        heading: 0.0,
    };
    let mut t = simulate(&model, &robot, start, &o);
    assert!(
        t.solution.is_none() && t.path.len() > 2000,
        "{}",
        t.path.len()
    );
    let clearance = t.min_clearance.unwrap();
    assert!(clearance > 50.0, "{clearance}");
    // Clearance of the chords and of the drawn curves, sampled 32 times a step.
    let worst = |t: &stmc::verify::simulate::Trajectory| {
        let (mut chord, mut curve) = (f64::INFINITY, f64::INFINITY);
        for w in t.path.windows(2) {
            for k in 0..=32 {
                let s = k as f64 / 32.0;
                let p = [
                    w[0].x + (w[1].x - w[0].x) * s,
                    w[0].y + (w[1].y - w[0].y) * s,
                ];
                chord = chord.min(signed_distance(&corridor, p));
            }
        }
        let mut n = 0;
        for c in drawn_curves(t, 5.0) {
            let c = c.expect("no breaks in an uncompacted path");
            n += 1;
            for k in 0..=32 {
                curve = curve.min(signed_distance(&corridor, point(&c, k as f64 / 32.0)));
            }
        }
        // Steps closer than two pixels are drawn as one curve.
        assert!(n < t.path.len() && n > t.path.len() / 8, "{n} curves");
        (chord, curve)
    };
    let (chord, curve) = worst(&t);
    assert!(
        chord > 0.9 * clearance && curve > 0.9 * clearance,
        "{chord} {curve}"
    );
    let last = *t.path.last().unwrap();
    t.path = t.path.iter().step_by(32).copied().collect();
    if t.path.last() != Some(&last) {
        t.path.push(last);
    }
    let (chord, curve) = worst(&t);
    assert!(chord < -50.0, "the chords cut through a wall: {chord} um");
    assert!(
        curve > 20.0,
        "the drawn curves stay in the corridor: {curve} um"
    );
}

/// `RAYON_NUM_THREADS` 1 and 4: the same picture, byte for byte (and the same
/// projector image and report).
#[test]
fn the_picture_is_the_same_on_one_thread_and_four() {
    let dir = std::env::temp_dir().join(format!("stmc-paths-threads-{}", std::process::id()));
    let mut outs = Vec::new();
    for threads in ["1", "4"] {
        let out = dir.join(threads);
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_stmc"))
            .args(["build", "-o", out.to_str().unwrap()])
            .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/sorter.stm"))
            .env_remove("STM_PATH")
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .expect("run stmc");
        assert!(
            status.status.success(),
            "{}",
            String::from_utf8_lossy(&status.stderr)
        );
        let mut files: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        outs.push(
            files
                .iter()
                .map(|p| (p.file_name().unwrap().to_owned(), std::fs::read(p).unwrap()))
                .collect::<Vec<_>>(),
        );
    }
    assert!(
        outs[0]
            .iter()
            .any(|(n, _)| n.to_string_lossy().ends_with(".paths.png"))
    );
    assert_eq!(outs[0].len(), outs[1].len());
    for (a, b) in outs[0].iter().zip(&outs[1]) {
        assert_eq!(a.0, b.0);
        assert!(a.1 == b.1, "{:?} differs between 1 and 4 threads", a.0);
    }
    std::fs::remove_dir_all(&dir).ok();
}
