//! The exact laws of PHYSICS.md, on fields compiled from `lib/lenses.stm`:
//! the simulator must reproduce them to the stated tolerances.

mod common;

use std::f64::consts::PI;

use stmc::place::FieldModel;
use stmc::verify::robot::{Model, TurnSign};
use stmc::verify::simulate::{Frame, Outcome, Pose, SimOptions, Target, Trajectory, simulate};

const DEG: f64 = PI / 180.0;

fn opts(t_max: f64, rtol: f64) -> SimOptions {
    let mut o = SimOptions {
        t_max,
        ..SimOptions::default()
    };
    o.ode.rtol = rtol;
    o.ode.atol = rtol * 1e-3;
    o.ode.dense = true;
    o
}

fn run(model: &FieldModel, robot: &Model, start: Pose, o: &SimOptions) -> Trajectory {
    simulate(model, robot, start, o)
}

/// A frame with one placement, `scale`/`radius` 1 mm, background 1.
fn single(placement: &str) -> FieldModel {
    common::field_model(&format!(
        "use lenses\nfield f {{\n frame 2000 x 2000 px\n pixel 10 um\n {placement}\n}}\n"
    ))
}

#[test]
fn rally_radius_decays_as_r0_exp_minus_k_t_cos_a0() {
    // I = |z| / R with R = 1 mm: r(t) = r0 exp(-(k / R) t cos a0).
    let field = single("rally at (0, 0) scale 1 mm");
    let k = 10.0;
    let robot = Model::geodesic(k);
    let r0 = 2000.0;
    for a0_deg in [-85.0, -60.0, -30.0, 0.0, 20.0, 45.0, 70.0, 84.0] {
        let a0: f64 = a0_deg * DEG;
        // Start at (r0, 0): the target lies at 180 deg; heading 180 + a0.
        let start = Pose {
            x: r0,
            y: 0.0,
            heading: PI + a0,
        };
        let rate = k / 1000.0 * a0.cos();
        let t_max = (10.0f64).ln() / rate; // down to r0 / 10
        let t = run(&field, &robot, start, &opts(t_max, 1e-11));
        assert_eq!(t.outcome, Outcome::Timeout, "a0 = {a0_deg}");
        for i in 1..=10 {
            let s = t_max * i as f64 / 10.0;
            let p = t.sample(s).unwrap();
            let r = p.x.hypot(p.y);
            let want = r0 * (-rate * s).exp();
            assert!(
                ((r - want) / want).abs() < 1e-6,
                "a0 = {a0_deg} deg, t = {s}: r = {r}, law {want}"
            );
        }
    }
}

#[test]
fn rally_robots_beyond_90_degrees_never_arrive() {
    let field = single("rally at (0, 0) scale 1 mm");
    let robot = Model::geodesic(10.0);
    for a0_deg in [91.0, 100.0, 135.0, 180.0, -95.0, -150.0] {
        let start = Pose {
            x: 1000.0,
            y: 0.0,
            heading: PI + a0_deg * DEG,
        };
        let mut o = opts(50_000.0, 1e-9);
        o.target = Some(Target {
            p: [0.0, 0.0],
            radius: 50.0,
        });
        o.frame = Some(Frame {
            x0: -9000.0,
            x1: 9000.0,
            y0: -9000.0,
            y1: 9000.0,
        });
        let t = run(&field, &robot, start, &o);
        assert_eq!(t.outcome, Outcome::LeftFrame, "a0 = {a0_deg}");
        // r only grows.
        let mut last = 0.0;
        for q in &t.path {
            let r = q.x.hypot(q.y);
            assert!(r >= last - 1e-9, "a0 = {a0_deg}: r fell from {last} to {r}");
            last = r;
        }
    }
}

#[test]
fn robots_turn_away_from_light_so_they_rally() {
    let field = single("rally at (0, 0) scale 1 mm");
    for sign in [TurnSign::AwayFromLight, TurnSign::TowardLight] {
        let robot = Model::finite(10.0, 5.0).with_turn_sign(sign);
        let mut arrived = 0;
        for a0_deg in [-60.0, -20.0, 20.0, 60.0] {
            let start = Pose {
                x: 1000.0,
                y: 0.0,
                heading: PI + a0_deg * DEG,
            };
            let mut o = opts(5000.0, 1e-8);
            o.target = Some(Target {
                p: [0.0, 0.0],
                radius: 50.0,
            });
            o.frame = Some(Frame {
                x0: -4000.0,
                x1: 4000.0,
                y0: -4000.0,
                y1: 4000.0,
            });
            arrived += usize::from(run(&field, &robot, start, &o).outcome == Outcome::Arrived);
        }
        match sign {
            TurnSign::AwayFromLight => assert_eq!(arrived, 4, "our convention must converge"),
            TurnSign::TowardLight => assert_eq!(arrived, 0, "the opposite sign must flee"),
        }
    }
}

#[test]
fn every_fisheye_robot_returns_to_its_start_pose_after_2_pi_r_over_k() {
    let r_scale = 1000.0;
    let field = single("orbit at (0, 0) scale 1 mm");
    let k = 10.0;
    let robot = Model::geodesic(k);
    let period = 2.0 * PI * r_scale / k;
    for (x, y, h) in [
        (500.0, 0.0, 90.0),
        (300.0, 400.0, 10.0),
        (-800.0, 200.0, 250.0),
        (0.0, 900.0, 0.0),
        (1200.0, -300.0, 135.0),
    ] {
        let start = Pose {
            x,
            y,
            heading: h * DEG,
        };
        let t = run(&field, &robot, start, &opts(period, 1e-12));
        let p = t.sample(period).unwrap();
        let d = (p.x - x).hypot(p.y - y);
        assert!(
            d < 1e-6 * r_scale,
            "start ({x}, {y}, {h}): misses by {d} um"
        );
        let turns = (p.heading - start.heading) / (2.0 * PI);
        assert!(
            (turns - turns.round()).abs() < 1e-6 && turns.round().abs() == 1.0,
            "heading after one orbit: {turns} turns"
        );
    }
}

#[test]
fn grin_paraxial_period_is_2_pi_over_sqrt_a() {
    for a in [0.5f64, 1.0, 2.0] {
        let field = single(&format!("oscillate with gradient {a} at (0, 0) scale 1 mm"));
        let k = 10.0;
        let robot = Model::geodesic(k);
        // Small amplitude: start on the axis with a 0.1 deg tilt.
        let start = Pose {
            x: 0.0,
            y: 0.0,
            heading: 0.1 * DEG,
        };
        let want = 2.0 * PI * 1000.0 / a.sqrt(); // µm along the axis
        let t = run(&field, &robot, start, &opts(3.5 * want / k, 1e-12));
        // Upward zero crossings of y, located on the dense output.
        let mut ups = Vec::new();
        let n = 20_000;
        let mut prev = t.sample(0.0).unwrap();
        for i in 1..=n {
            let q = t.sample(t.t_end * i as f64 / n as f64).unwrap();
            if prev.y < 0.0 && q.y >= 0.0 {
                ups.push(prev.x + (q.x - prev.x) * (-prev.y) / (q.y - prev.y));
            }
            prev = q;
        }
        assert!(ups.len() >= 2, "A = {a}: {} crossings", ups.len());
        let period = (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64;
        assert!(
            ((period - want) / want).abs() < 1e-4,
            "A = {a}: period {period} um, law {want} um"
        );
    }
}

/// Net deflection of a robot crossing a unit lens at the origin with impact parameter `b`.
fn deflection(field: &FieldModel, robot: &Model, b: f64) -> f64 {
    let start = Pose {
        x: -1500.0,
        y: b * 1000.0,
        heading: 0.0,
    };
    let mut o = opts(1e4, 1e-10);
    o.frame = Some(Frame {
        x0: -1600.0,
        x1: 1600.0,
        y0: -1600.0,
        y1: 1600.0,
    });
    let t = run(field, robot, start, &o);
    assert_eq!(t.outcome, Outcome::LeftFrame, "b = {b}");
    t.turned
}

#[test]
fn exact_90_degree_lens_turns_every_impact_parameter_by_90() {
    let field = single("lens l: turn 90 deg in lens at (0, 0) radius 1 mm");
    let robot = Model::geodesic(10.0);
    for b in [0.1, 0.2, 0.3, 0.5, 0.7, 0.9, -0.3, -0.8] {
        let turned = deflection(&field, &robot, b) / DEG;
        // Above the centre the lens bends the robot clockwise, below counter-clockwise.
        let want = -90.0 * f64::signum(b);
        assert!((turned - want).abs() < 0.05, "b = {b}: turned {turned} deg");
    }
}

#[test]
fn kims_90_degree_lens_turns_by_92_8_at_b_0_3_and_70_8_at_b_0_9() {
    let field = single("lens l: turn 90 deg in kim lens at (0, 0) radius 1 mm");
    let robot = Model::geodesic(10.0);
    for (b, want) in [
        (0.1, 91.7),
        (0.3, 92.8),
        (0.5, 91.7),
        (0.7, 87.2),
        (0.9, 70.8),
    ] {
        let turned = -deflection(&field, &robot, b) / DEG;
        assert!(
            (turned - want).abs() < 0.1,
            "b = {b}: turned {turned} deg, expected about {want}"
        );
    }
}

#[test]
fn finite_width_robot_converges_to_the_geodesic_as_width_squared() {
    let field = single("lens l: turn 90 deg in lens at (0, 0) radius 1 mm");
    let k = 10.0;
    let exact = deflection(&field, &Model::geodesic(k), 0.5);
    let widths = [80.0, 40.0, 20.0, 10.0];
    let errors: Vec<f64> = widths
        .iter()
        .map(|&w| (deflection(&field, &Model::finite(k, w / 2.0), 0.5) - exact).abs())
        .collect();
    for i in 1..widths.len() {
        let slope = (errors[i - 1] / errors[i]).ln() / 2f64.ln();
        assert!(
            (1.8..2.2).contains(&slope),
            "error {:?} for widths {widths:?}: slope {slope}",
            errors
        );
    }
}

#[test]
fn bouguer_invariant_is_conserved_in_the_fisheye() {
    let field = single("orbit at (0, 0) scale 1 mm");
    let robot = Model::geodesic(10.0);
    let start = Pose {
        x: 700.0,
        y: -200.0,
        heading: 60.0 * DEG,
    };
    let t = run(&field, &robot, start, &opts(500.0, 1e-12));
    let inv = |x: f64, y: f64, h: f64| field.index([x, y]) * (x * h.sin() - y * h.cos());
    let l0 = inv(start.x, start.y, start.heading);
    for q in &t.path {
        let l = inv(q.x, q.y, q.heading);
        assert!(
            ((l - l0) / l0).abs() < 1e-8,
            "invariant drifted from {l0} to {l}"
        );
    }
}

/// Largest curvature and speed along a trajectory, from its dense output.
fn curvature_and_speed(t: &Trajectory) -> (f64, f64) {
    let n = 4000;
    let dt = t.t_end / n as f64;
    let (mut kmax, mut vmax) = (0.0f64, 0.0f64);
    let mut prev = t.sample(0.0).unwrap();
    for i in 1..=n {
        let q = t.sample(dt * i as f64).unwrap();
        let ds = (q.x - prev.x).hypot(q.y - prev.y);
        if ds > 1e-9 {
            kmax = kmax.max((q.heading - prev.heading).abs() / ds);
            vmax = vmax.max(ds / dt);
        }
        prev = q;
    }
    (kmax, vmax)
}

#[test]
fn robots_never_turn_tighter_than_their_minimum_radius_nor_beyond_saturation() {
    // A program's `robot` options reach the model.
    let program = common::compile(
        "use lenses\nfield f {\n frame 400 x 400 px\n pixel 10 um\n robot width 20 um, speed 20 um/s, min turn radius 700 um, saturation 0.9\n lens l: turn 90 deg in lens at (0, 0) radius 1 mm\n}\n",
    );
    let spec = &program.fields[0].robot;
    assert_eq!(spec.min_turn_radius_um, Some(700.0));
    assert_eq!(spec.saturation, Some(0.9));
    let field = FieldModel::new(&program, &program.fields[0]).unwrap();
    let k = 10.0;
    let start = Pose {
        x: -1500.0,
        y: 300.0,
        heading: 0.0,
    };
    let mut o = opts(1e4, 1e-9);
    o.frame = Some(Frame {
        x0: -1600.0,
        x1: 1600.0,
        y0: -1600.0,
        y1: 1600.0,
    });
    let free = run(&field, &Model::finite(k, 10.0), start, &o);
    let (k_free, v_free) = curvature_and_speed(&free);
    assert!(
        (free.turned.abs() - 90.0 * DEG).abs() < 0.5 * DEG,
        "free robot turned {}",
        free.turned / DEG
    );
    // A radius the free robot would violate: the limit must bind and hold.
    let rho = 2.0 / k_free;
    let limited = run(&field, &Model::finite(k, 10.0).with_rho_min(rho), start, &o);
    let (k_lim, _) = curvature_and_speed(&limited);
    assert!(k_lim <= (1.0 + 1e-3) / rho, "curvature {k_lim} > 1/{rho}");
    assert!(
        k_lim >= 0.95 / rho,
        "the limit never bound: {k_lim} vs 1/{rho}"
    );
    assert!(
        limited.turned.abs() < free.turned.abs() - 1.0 * DEG,
        "limited robot turned {} deg",
        limited.turned / DEG
    );
    // Saturated motors: never faster than k * i_sat, though the free robot is.
    let i_sat = 0.5;
    let saturated = run(
        &field,
        &Model::finite(k, 10.0).with_saturation(i_sat),
        start,
        &o,
    );
    let (_, v_sat) = curvature_and_speed(&saturated);
    assert!(v_free > k * i_sat * 1.5, "free speed {v_free}");
    assert!(
        v_sat <= k * i_sat * (1.0 + 1e-3),
        "speed {v_sat} above saturation"
    );
}
