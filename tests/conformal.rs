//! Conformal invariance, the decisive test of a map, its derivative and the
//! composition: a robot simulated in the physical region, its path mapped into the
//! virtual domain, is the robot simulated directly there, at the same times.

mod common;

use sc::Complex64 as C;
use stmc::verify::robot::Model;
use stmc::verify::scene::Virtual;
use stmc::verify::simulate::{Pose, SimOptions, simulate};

fn check(src: &str, starts: &[(f64, f64, f64)], t_max: f64, tol: f64) {
    let model = common::field_model(src);
    let region = &model.regions[0];
    let robot = Model::geodesic(10.0);
    let mut o = SimOptions {
        t_max,
        ..SimOptions::default()
    };
    o.ode.rtol = 1e-12;
    o.ode.atol = 1e-12;
    o.ode.dense = true;
    o.stall_speed = None;
    for &(x, y, heading_deg) in starts {
        let heading = heading_deg.to_radians();
        let phys = simulate(&model, &robot, Pose { x, y, heading }, &o);
        let w0 = region.map.inverse(C::new(x, y)).expect("start inside");
        // dz = f'(w) dw: directions turn by arg f'.
        let vheading = heading - region.map.derivative(w0).arg();
        let virt = simulate(
            &Virtual(region),
            &robot,
            Pose {
                x: w0.re,
                y: w0.im,
                heading: vheading,
            },
            &o,
        );
        let t_end = phys.t_end.min(virt.t_end);
        assert!(
            t_end > 0.5 * t_max,
            "a robot stopped early: {:?} / {:?}",
            phys.outcome,
            virt.outcome
        );
        let mut worst = 0.0f64;
        for k in 0..=200 {
            let t = t_end * k as f64 / 200.0;
            let p = phys.sample(t).unwrap();
            let q = virt.sample(t).unwrap();
            let w = region.map.inverse(C::new(p.x, p.y)).unwrap();
            worst = worst.max((w - C::new(q.x, q.y)).norm());
        }
        assert!(
            worst < tol,
            "start ({x}, {y}, {heading_deg}): mapped physical path is {worst:e} from the virtual one"
        );
    }
}

#[test]
fn rally_in_an_l_shaped_corridor_strip_map() {
    let src = "use lenses
field f {
  frame 800 x 500 px
  pixel 10 um
  region l {
    boundary polygon (0, 0) (6, 0) (6, 3) (5, 3) (5, 1) (0, 1) mm
    map to strip ends 0, 3
    rally at (5.5 mm, 2.5 mm)
  }
}";
    // Virtual units are strip widths: agreement to 1e-6 of one.
    check(
        src,
        &[
            (1000.0, 500.0, 0.0),
            (2500.0, 300.0, 10.0),
            (4000.0, 700.0, -20.0),
        ],
        0.3,
        1e-6,
    );
}

#[test]
fn turning_lens_in_a_junction_disk_map() {
    let src = "use lenses
field f {
  frame 300 x 260 px
  pixel 5 um
  region j {
    boundary polygon (-0.3, -1) (0.3, -1) (0.3, 0) (0.9, 0) (0.9, 0.6) (-0.9, 0.6) (-0.9, 0) (-0.3, 0) mm
    map to disk
    lens sort: turn 90 deg in lens at virtual (0, 0) radius 0.6
  }
}";
    check(
        src,
        &[(0.0, -500.0, 70.0), (50.0, -500.0, 100.0)],
        0.1,
        1e-6,
    );
}

/// A robot's motors in a region are placed from its mapped centre to second order,
/// then corrected by one Newton step (`RegionModel::motor_pair`): along a maze
/// robot's path the intensities they see agree with the exact map's to 3e-7
/// (relative; 1.8e-7 measured, near the rally point).
#[test]
fn motors_placed_from_the_centre_see_the_exact_field() {
    use stmc::verify::scene::{Scene, Tracked};
    let src =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/maze.stm")).unwrap();
    let model = common::field_model(&src);
    let half = 10.0;
    // The maze's robot: 20 um/s at white (61899.8, as the build chooses it).
    let robot = Model::finite(20.0 / 61899.8, half);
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
    // The path on the exact field (each motor mapped on its own).
    let path = simulate(&model, &robot, start, &o).path;
    assert!(path.len() > 100, "{} points", path.len());
    let tracked = Tracked::new(&model);
    let mut worst = 0.0f64;
    for p in &path {
        let off = [-half * p.heading.sin(), half * p.heading.cos()];
        let (l, r) = tracked.intensity_pair([p.x, p.y], off);
        let el = model.intensity([p.x + off[0], p.y + off[1]]);
        let er = model.intensity([p.x - off[0], p.y - off[1]]);
        let e = ((l - el) / el).abs().max(((r - er) / er).abs());
        worst = worst.max(e);
    }
    assert!(worst < 3e-7, "relative error {worst:e}");
    eprintln!("motors from the centre: relative error at most {worst:e}");
}

/// Inside a region the build reads the analytic field through a bicubic Hermite table
/// on the pixel grid, checked cell by cell against the exact map
/// (`verify::tabulated`). Along a maze robot's path, at every point a sensing motor
/// reads (both motors, the four nodes of each 40 um cell), the table agrees with the
/// exact map's intensity to 1e-7 of the larger of `|I|` and 1 % of white (the cell
/// check's scale, `tabulated::allowed`), and its gradient to 1e-5 of that per
/// 100 um (measured: 3.2e-8 and 4.3e-6); and it serves at least 95 % of those points
/// (all of them measured: near the corridor's corners, where cells fail their check,
/// their sub-cells pass; 83 % before cells were refined). A first-order (bilinear)
/// table, off by about `p^2 |I''| / 8`, fails its own cell check almost everywhere,
/// refined or not, and so this test.
#[test]
fn the_tabulated_field_is_the_exact_map_along_a_robot_path() {
    use stmc::resolve::program::{Sensor, SensorShape};
    use stmc::verify::scene::{Scene, patch_nodes};
    use stmc::verify::tabulated::{self, Table, Tabulated};
    let src =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/maze.stm")).unwrap();
    let program = common::compile(&src);
    let field = &program.fields[0];
    // As the build reads it: with the image's white outside the region.
    let model = common::build_first(&src).model;
    let scale = |i: f64| tabulated::allowed(i, model.outside) / tabulated::TABLE_TOL;
    let half = 10.0;
    let robot = Model::finite(20.0 / 61899.8, half);
    let mut o = SimOptions {
        t_max: 20000.0,
        ..SimOptions::default()
    };
    o.ode.max_step = 5.0;
    let start = Pose {
        x: -1500.0,
        y: -1610.0,
        heading: 0.0,
    };
    let path = simulate(&model, &robot, start, &o).path;
    assert!(path.len() > 100, "{} points", path.len());
    let table = Table::new(&model, field.pixel_grid());
    let tab = Tabulated::new(&table, &model);
    let sensor = Sensor {
        shape: SensorShape::Square,
        size_um: 40.0,
    };
    let (mut worst, mut worst_grad, mut served, mut points) = (0.0f64, 0.0f64, 0usize, 0usize);
    // every third point: each exact lookup here inverts the map from scratch
    for p in path.iter().step_by(3) {
        let off = [-half * p.heading.sin(), half * p.heading.cos()];
        for s in [1.0, -1.0] {
            let m = [p.x + s * off[0], p.y + s * off[1]];
            for q in patch_nodes(m, sensor, p.heading) {
                points += 1;
                let exact = model.intensity(q);
                let got = tab.intensity(q);
                worst = worst.max((got - exact).abs() / scale(exact));
                if let Some((v, g)) = table.lookup(q) {
                    served += 1;
                    assert_eq!(v, got);
                    let (_, eg) = model.intensity_grad(q);
                    let e = (g[0] - eg[0]).hypot(g[1] - eg[1]) * 100.0 / scale(exact);
                    worst_grad = worst_grad.max(e);
                }
            }
        }
    }
    eprintln!(
        "table along the path: error at most {worst:e} of max(|I|, 1 % white), gradient {worst_grad:e}, {served}/{points} points from the table"
    );
    assert!(worst < 1e-7, "relative error {worst:e}");
    assert!(worst_grad < 1e-5, "gradient error {worst_grad:e}");
    assert!(
        served as f64 >= 0.95 * points as f64,
        "{served}/{points} from the table"
    );
}

/// A robot reading the table keeps the speed its right-hand side found for the
/// stall event only when every lookup was a table read (`Scene::pure_lookups`): then
/// reading the cells again gives the same number to the last bit. A lookup that fell
/// back to the exact map (its hints move) makes the next answer `false`, once.
#[test]
fn table_reads_keep_the_speed_only_when_no_lookup_was_exact() {
    use stmc::resolve::program::{Sensor, SensorShape};
    use stmc::verify::scene::Scene;
    use stmc::verify::tabulated::{Table, Tabulated};
    let src =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/maze.stm")).unwrap();
    let program = common::compile(&src);
    let field = &program.fields[0];
    let model = common::build_first(&src).model;
    let mut robot = Model::finite(20.0 / 61899.8, 10.0);
    robot.sensor = Some(Sensor {
        shape: SensorShape::Square,
        size_um: 40.0,
    });
    let table = Table::new(&model, field.pixel_grid());
    let tab = Tabulated::new(&table, &model);
    // Along the first leg, mid-corridor (table reads) and into the corner at its
    // east end, where cells near the corner are read exactly.
    let (mut kept, mut not) = (0, 0);
    for k in 0..400 {
        let s = [
            -2000.0 + 12.5 * k as f64,
            -1600.0,
            0.1 * (k as f64 * 0.37).sin(),
        ];
        let (_, v) = robot.rhs_speed(&tab, &s);
        match v {
            Some(v) => {
                kept += 1;
                assert_eq!(v.to_bits(), robot.speed(&tab, &s).to_bits(), "at {s:?}");
            }
            None => not += 1,
        }
    }
    assert!(kept > 300, "{kept} kept, {not} not");
    // An exact lookup (outside every tile: beyond the frame) answers `false` once.
    assert!(tab.pure_lookups());
    let _ = tab.intensity([1e6, 1e6]);
    assert!(!tab.pure_lookups());
    assert!(tab.pure_lookups());
}

#[test]
fn a_sensor_cell_crossing_a_wall_sees_the_white_beyond_it_continuously() {
    // The maze's first leg: its south wall is y = -1800 um. A 40 um square cell
    // slides across that wall, through the exact map (`Tracked`, as robots read it).
    use stmc::resolve::program::{Sensor, SensorShape};
    use stmc::verify::scene::{Scene, Tracked};
    let src =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/maze.stm")).unwrap();
    let mut model = common::field_model(&src);
    let cell = Sensor {
        shape: SensorShape::Square,
        size_um: 40.0,
    };
    let (x, wall, s) = (-1500.0, -1800.0, 40.0);
    let white = 4.0 * model.intensity([x, wall + 200.0]);
    // The area beyond the wall is exact: the mean changes with the light beyond by
    // exactly that area's share (a square along the wall: a strip; turned 45 deg: a
    // triangle of the diamond).
    for (y, heading, beyond) in [
        (wall + 5.0, 0.0, 15.0 * s),
        (wall + 19.0, 0.0, 1.0 * s),
        (wall - 12.5, 0.0, 32.5 * s),
        (
            wall + 20.0,
            std::f64::consts::FRAC_PI_4,
            (s / 2f64.sqrt() - 20.0).powi(2),
        ),
    ] {
        let mean = |m: &stmc::place::FieldModel| Tracked::new(m).patch_mean([x, y], cell, heading);
        model.outside = white;
        let a = mean(&model);
        model.outside = 2.0 * white;
        let b = mean(&model);
        let share = (b - a) / white;
        assert!(
            (share - beyond / (s * s)).abs() < 1e-12,
            "y {y}: {share} vs {}",
            beyond / (s * s)
        );
    }
    model.outside = white;
    // Continuity: steps of 0.01 um across the wall, and 1e-6 um where one of the
    // four nodes would cross it. The slope is at most the cell's width across the
    // motion times the contrast over s^2, plus the field's gradient.
    let tracked = Tracked::new(&model);
    for heading in [0.0, 0.2] {
        let at = |y: f64| tracked.patch_mean([x, y], cell, heading);
        let (_, g) = model.intensity_grad([x, wall + 30.0]);
        let slope = 2f64.sqrt() * white / s + 2.0 * g[0].hypot(g[1]);
        let mut prev = at(wall - 30.0);
        for k in 1..=6000 {
            let y = wall - 30.0 + 0.01 * k as f64;
            let m = at(y);
            assert!(
                (m - prev).abs() <= 0.01 * slope,
                "heading {heading}: jump {:e} at y {y}",
                m - prev
            );
            prev = m;
        }
        let node = s / (2.0 * 3f64.sqrt());
        let (sin, cos) = f64::sin_cos(heading);
        for (a, b) in [(node, node), (-node, node), (-node, -node), (node, -node)] {
            // the centre at which node (a, b) of the four-node rule is on the wall
            let y = wall - (a * sin + b * cos);
            let d = (at(y + 1e-6) - at(y)).abs();
            assert!(d <= 1e-6 * slope, "heading {heading}: {d:e} at y {y}");
        }
    }
    // Far from the walls the cell is the four-node rule, bit for bit.
    let p = [x, wall + 200.0];
    let four: f64 = stmc::verify::scene::patch_nodes(p, cell, 0.3)
        .iter()
        .map(|&q| model.intensity(q))
        .sum::<f64>()
        * 0.25;
    assert_eq!(tracked.patch_mean(p, cell, 0.3).to_bits(), four.to_bits());
}
