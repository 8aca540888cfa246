//! The exact laws of docs/physics.md, on fields compiled from `lib/lenses.stm`:
//! the simulator must reproduce them to the stated tolerances.

mod common;

use std::f64::consts::PI;

use stmc::place::FieldModel;
use stmc::verify::robot::{Model, TurnSign};
use stmc::verify::simulate::{Frame, Outcome, Pose, SimOptions, Target, Trajectory, simulate};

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
        let a0: f64 = f64::to_radians(a0_deg);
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
            heading: PI + f64::to_radians(a0_deg),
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
                heading: PI + f64::to_radians(a0_deg),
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
            heading: f64::to_radians(h),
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
            heading: f64::to_radians(0.1),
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
        // Starting upwards on the axis: upward crossings at 1, 2 and 3 periods.
        assert_eq!(ups.len(), 3, "A = {a}: crossings at {ups:?}");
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
        let turned = deflection(&field, &robot, b).to_degrees();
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
        let turned = -deflection(&field, &robot, b).to_degrees();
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
        heading: f64::to_radians(60.0),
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
        (free.turned.abs() - f64::to_radians(90.0)).abs() < f64::to_radians(0.5),
        "free robot turned {}",
        free.turned.to_degrees()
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
        limited.turned.abs() < free.turned.abs() - f64::to_radians(1.0),
        "limited robot turned {} deg",
        limited.turned.to_degrees()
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

// ---------------------------------------------------------------------------
// Laws moved here from the unit tests of `src/verify` (which used Rust copies of
// the library's lenses): now on metrics compiled from `lib/lenses.stm`.

/// Angle in (-pi, pi].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(2.0 * PI);
    if w > PI { w - 2.0 * PI } else { w }
}

#[test]
fn rally_paths_are_log_spirals_at_a_constant_angle_to_the_target() {
    // I = r / R, so n = R / r and Bouguer's invariant n r sin(psi) = R sin(psi):
    // the angle a0 between heading and the direction to the target is constant.
    // With the target at the origin, position angle phi, heading theta and
    // a0 = theta - (phi + pi) (counter-clockwise positive):
    //   dr/ds = chi . e_r = cos(pi + a0) = -cos a0,
    //   r dphi/ds = chi . e_phi = sin(pi + a0) = -sin a0,
    // so dr/dphi = r cot a0: r(phi) = r0 exp((phi - phi0) cot a0), a logarithmic
    // spiral (a0 > 0 winds clockwise inwards), and theta - phi = pi + a0 stays fixed.
    // Tolerance: |ln(r/r0) - (phi - phi0) cot a0| < 1e-7 and the angle to the target
    // within 1e-7 rad of a0, at rtol 1e-11 over a fall of r0 to r0 / 20.
    const TOL: f64 = 1e-7;
    let field = single("rally at (0, 0) scale 1 mm");
    let k = 10.0;
    let robot = Model::geodesic(k);
    let (x0, y0) = (1500.0, -800.0);
    let (r0, phi0) = (f64::hypot(x0, y0), f64::atan2(y0, x0));
    for a0_deg in [-80.0, -60.0, -30.0, -5.0, 5.0, 30.0, 60.0, 80.0] {
        let a0: f64 = f64::to_radians(a0_deg);
        let start = Pose {
            x: x0,
            y: y0,
            heading: phi0 + PI + a0,
        };
        let t_max = 20f64.ln() / (k / 1000.0 * a0.cos()); // r0 -> r0 / 20
        let t = run(&field, &robot, start, &opts(t_max, 1e-11));
        assert_eq!(t.outcome, Outcome::Timeout, "a0 = {a0_deg}");
        // Unwrapped polar angle along the dense output.
        let (mut phi, mut prev, mut worst_r, mut worst_a) = (phi0, phi0, 0.0f64, 0.0f64);
        let n = 2000;
        for i in 1..=n {
            let q = t.sample(t_max * i as f64 / n as f64).unwrap();
            let raw = q.y.atan2(q.x);
            phi += wrap(raw - prev);
            prev = raw;
            let spiral = ((q.x.hypot(q.y) / r0).ln() - (phi - phi0) / a0.tan()).abs();
            let angle = wrap(q.heading - phi - PI - a0).abs();
            worst_r = worst_r.max(spiral);
            worst_a = worst_a.max(angle);
        }
        eprintln!("log spiral a0 {a0_deg}: ln r off {worst_r:.1e}, angle off {worst_a:.1e}");
        assert!(
            worst_r < TOL,
            "a0 = {a0_deg}: off the spiral by {worst_r:e} in ln r"
        );
        assert!(
            worst_a < TOL,
            "a0 = {a0_deg}: angle to target drifts by {worst_a:e}"
        );
        // The total winding follows: it is not a straight line (checks the sign).
        let wound = phi - phi0;
        let want = 20f64.recip().ln() * a0.tan();
        assert!(
            (wound - want).abs() < TOL,
            "a0 = {a0_deg}: wound {wound} rad, law {want}"
        );
        assert!((t.turned - wound).abs() < TOL, "heading turns with phi");
    }
}

#[test]
fn rally_arrival_time_is_ln_r0_over_d_over_k_cos_a0() {
    // Arrival at distance D (a terminal event on the dense output):
    // t = R ln(r0 / D) / (k cos a0). Rel. error < 1e-8 at rtol 1e-11.
    const TOL: f64 = 1e-8;
    let field = single("rally at (0, 0) scale 1 mm");
    let k = 10.0;
    let (r0, d) = (2000.0, 20.0);
    for a0_deg in [-84.0, -45.0, 0.0, 30.0, 75.0] {
        let a0: f64 = f64::to_radians(a0_deg);
        let start = Pose {
            x: r0,
            y: 0.0,
            heading: PI + a0,
        };
        let want = 1000.0 * (r0 / d).ln() / (k * a0.cos());
        let mut o = opts(2.0 * want, 1e-11);
        o.target = Some(Target {
            p: [0.0, 0.0],
            radius: d,
        });
        let t = run(&field, &Model::geodesic(k), start, &o);
        assert_eq!(t.outcome, Outcome::Arrived, "a0 = {a0_deg}");
        let err = (t.t_end / want - 1.0).abs();
        eprintln!("rally arrival a0 {a0_deg}: rel. error {err:.1e}");
        assert!(
            err < TOL,
            "a0 = {a0_deg}: arrived at {} s, law {want} s",
            t.t_end
        );
        assert!((t.end.x.hypot(t.end.y) / d - 1.0).abs() < TOL);
    }
}

#[test]
fn robots_with_the_opposite_turning_sign_flee_to_the_frame_edge() {
    // docs/physics.md §1: turning toward light, robots that start within 60 deg of
    // the rally point leave the frame instead of arriving (and r only grows after
    // the first turn); turning away from light they arrive.
    let field = single("rally at (0, 0) scale 1 mm");
    let edge = 4000.0;
    for a0_deg in [-60.0, -20.0, 20.0, 60.0] {
        let start = Pose {
            x: 1000.0,
            y: 0.0,
            heading: PI + f64::to_radians(a0_deg),
        };
        let mut o = opts(20_000.0, 1e-9);
        o.target = Some(Target {
            p: [0.0, 0.0],
            radius: 50.0,
        });
        o.frame = Some(Frame {
            x0: -edge,
            x1: edge,
            y0: -edge,
            y1: edge,
        });
        let ours = Model::finite(10.0, 5.0);
        let good = run(&field, &ours, start, &o);
        assert_eq!(good.outcome, Outcome::Arrived, "a0 = {a0_deg}");
        let wrong = ours.with_turn_sign(TurnSign::TowardLight);
        let bad = run(&field, &wrong, start, &o);
        assert_eq!(bad.outcome, Outcome::LeftFrame, "a0 = {a0_deg}");
        let (x, y) = (bad.end.x, bad.end.y);
        assert!(
            (x.abs().max(y.abs()) - edge).abs() < 1e-6,
            "a0 = {a0_deg}: stopped at ({x}, {y}), not on the frame edge"
        );
        // Turning toward light, the robot turns to face away from the target.
        let away = wrap(bad.end.heading - y.atan2(x)).abs();
        assert!(
            away < f64::to_radians(30.0),
            "a0 = {a0_deg}: leaves at {} deg to the radius",
            away.to_degrees()
        );
    }
}

#[test]
fn fisheye_robots_are_far_from_their_start_half_a_period_in() {
    // Returning after exactly one period must not be returning earlier: half way, a
    // robot is on the far side of its circle (at least 0.1 R from its start).
    let r_scale = 1000.0;
    let field = single("orbit at (0, 0) scale 1 mm");
    let k = 10.0;
    let period = 2.0 * PI * r_scale / k;
    for (x, y, h) in [
        (500.0, 0.0, 90.0),
        (300.0, 400.0, 10.0),
        (1200.0, -300.0, 135.0),
    ] {
        let start = Pose {
            x,
            y,
            heading: f64::to_radians(h),
        };
        let t = run(&field, &Model::geodesic(k), start, &opts(period, 1e-12));
        let closest = (1..1000)
            .map(|i| {
                let q = t.sample(period * i as f64 / 1000.0).unwrap();
                (q.x - x).hypot(q.y - y)
            })
            .fold(f64::INFINITY, f64::min);
        let q = t.sample(period / 2.0).unwrap();
        assert!(
            (q.x - x).hypot(q.y - y) > 0.1 * r_scale,
            "({x}, {y}): back at T/2"
        );
        // the only return is at T (a 1/1000 grid point is at most 1 pi R / 1000 away)
        assert!(
            closest > 1e-3 * r_scale,
            "({x}, {y}): returned early, {closest} um"
        );
    }
}

#[test]
fn bouguer_invariant_holds_between_steps_on_the_dense_output() {
    // n(r) r sin(psi) on the dense output (not only at accepted steps) for several
    // fisheye orbits: rel. drift < 1e-8 at rtol 1e-12 over a full period.
    const TOL: f64 = 1e-8;
    let field = single("orbit at (0, 0) scale 1 mm");
    let k = 10.0;
    let period = 2.0 * PI * 1000.0 / k;
    let inv = |x: f64, y: f64, h: f64| field.index([x, y]) * (x * h.sin() - y * h.cos());
    for (x, y, h) in [
        (500.0, 0.0, 90.0),
        (1500.0, -500.0, -143.0),
        (-300.0, 1200.0, 11.0),
    ] {
        let start = Pose {
            x,
            y,
            heading: f64::to_radians(h),
        };
        let t = run(&field, &Model::geodesic(k), start, &opts(period, 1e-12));
        let l0 = inv(x, y, start.heading);
        let worst = (0..=997)
            .map(|i| {
                let q = t.sample(period * i as f64 / 997.0).unwrap();
                (inv(q.x, q.y, q.heading) / l0 - 1.0).abs()
            })
            .fold(0.0, f64::max);
        eprintln!("bouguer dense ({x}, {y}): {worst:.1e}");
        assert!(worst < TOL, "({x}, {y}): invariant drifts by {worst:e}");
    }
}

/// Times at which `y` crosses zero upwards, located by bisection on the dense output.
fn upward_crossings(t: &Trajectory, n: usize) -> Vec<f64> {
    let y = |s: f64| t.sample(s).unwrap().y;
    let mut out = Vec::new();
    let mut a = 0.0;
    for i in 1..=n {
        let b = t.t_end * i as f64 / n as f64;
        if y(a) < 0.0 && y(b) >= 0.0 {
            let (mut lo, mut hi) = (a, b);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if y(mid) < 0.0 { lo = mid } else { hi = mid }
            }
            out.push(0.5 * (lo + hi));
        }
        a = b;
    }
    out
}

#[test]
fn grin_paraxial_period_in_time_is_2_pi_r_over_sqrt_a_k() {
    // On the axis n = 1, so at small amplitude a period takes 2 pi R / (sqrt(A) k)
    // seconds. Slope 1e-3: amplitude 1e-3 R / sqrt(A), anharmonic shift
    // (5/16) A s^2 ~ 3e-7. Rel. error < 1e-5 per period at rtol 1e-12.
    const TOL: f64 = 1e-5;
    for a in [0.5f64, 1.0, 2.0] {
        let field = single(&format!("oscillate with gradient {a} at (0, 0) scale 1 mm"));
        let k = 10.0;
        let start = Pose {
            x: 0.0,
            y: 0.0,
            heading: -1e-3,
        };
        let want = 2.0 * PI * 1000.0 / (a.sqrt() * k);
        let t = run(&field, &Model::geodesic(k), start, &opts(3.6 * want, 1e-12));
        let ups = upward_crossings(&t, 4000);
        // Starting downwards, it crosses upwards at 0.5, 1.5, 2.5 and 3.5 periods.
        assert_eq!(ups.len(), 4, "A = {a}: crossings at {ups:?}");
        let mut prev = -want / 2.0;
        for &s in &ups {
            let err = ((s - prev) / want - 1.0).abs();
            eprintln!("grin A {a}: period in time rel. error {err:.1e}");
            assert!(err < TOL, "A = {a}: period {} s, law {want} s", s - prev);
            prev = s;
        }
    }
}

#[test]
fn grin_period_at_large_amplitude_is_the_quadrature_of_its_profile() {
    // n = 1 - y^2 / 2 (A = 1, R = 1 mm), robots starting on their turning point at
    // amplitude s R heading along the axis. The paraxial period 2 pi R / k is off by
    // about (5/16) s^2 (2.8, 7.8, 15 %); the exact one (verify::profile_period, the
    // quadrature a `period across y` law reports) is what the simulator reproduces:
    // rel. error < 1e-11 per period at rtol 1e-12 (measured: 5e-13 at most).
    const TOL: f64 = 1e-11;
    let field = single("oscillate with gradient 1 at (0, 0) scale 1 mm");
    let k = 10.0;
    let paraxial = 2.0 * PI * 1000.0 / k;
    for s in [0.3, 0.5, 0.7] {
        let (x0, y0) = (-9000.0, 1000.0 * s);
        let profile = |d: f64| field.index([x0, y0 + d]);
        let exact =
            stmc::verify::profile_period::period(profile, profile(0.0), k, 1000.0 / 256.0, 64e3)
                .expect("the ray turns");
        let off = (exact / paraxial - 1.0).abs();
        assert!(off > 0.01, "s = {s}: paraxial is off by only {off:e}");
        let start = Pose {
            x: x0,
            y: y0,
            heading: 0.0,
        };
        let t = run(
            &field,
            &Model::geodesic(k),
            start,
            &opts(2.9 * exact, 1e-12),
        );
        assert_eq!(t.outcome, Outcome::Timeout, "s = {s}");
        // From the top turning point, y crosses zero upwards at 3/4 and 7/4 periods.
        let ups = upward_crossings(&t, 4000);
        assert_eq!(ups.len(), 3, "s = {s}: crossings at {ups:?}");
        for (i, w) in ups.windows(2).enumerate() {
            let err = ((w[1] - w[0]) / exact - 1.0).abs();
            eprintln!("grin s {s}: period {i} rel. error {err:.1e} (paraxial off by {off:.1e})");
            assert!(
                err < TOL,
                "s = {s}: period {} s, exact {exact} s",
                w[1] - w[0]
            );
        }
        let first = ((ups[0] / exact) - 0.75).abs();
        assert!(
            first < TOL,
            "s = {s}: first crossing at {} periods",
            ups[0] / exact
        );
    }
}

/// A GRIN channel program: `placement` of scale 0.5 mm in a 10 x 1.2 mm frame, white
/// 4 (k = 5 um/s), geodesic robots on their turning points at amplitudes 0.3, 0.5 and
/// 0.6 R heading along the channel. (Periods are measured, for the laws table too,
/// only in blocks that expect one: hence the loose `expect`.)
fn channel_program(header: &str, placement: &str) -> String {
    format!(
        "use lenses\n{header}\nfield g {{\n  frame 2000 x 240 px\n  pixel 5 um\n  \
         robot width 20 um, speed 20 um/s\n  projector white 4\n  {placement}\n  verify {{\n    \
         model geodesic\n    robot at (-4.8 mm, 0.15 mm) heading 0 deg for 1300 s\n    \
         robot at (-4.8 mm, 0.25 mm) heading 0 deg for 1300 s\n    \
         robot at (-4.8 mm, 0.3 mm) heading 0 deg for 1300 s\n    \
         expect all period 600 s within 100 s\n  }}\n}}\n"
    )
}

#[test]
fn period_across_laws_report_the_exact_period_of_the_profile() {
    // The library's `law grin: period across y`, and a user's metric along x, turned
    // by 90 deg so that it is the same channel: the laws table compares each robot
    // with the exact period at its amplitude, not the paraxial 2 pi R / k (off by
    // 2.8 .. 11 % here). Verification runs at rtol 1e-8: held to 1e-7 (measured 8e-9).
    let k = 20.0 / 4.0;
    let paraxial = 2.0 * PI * 500.0 / k;
    let grin = channel_program("", "oscillate with gradient 1 at (0, 0) scale 0.5 mm");
    let slab = channel_program(
        "metric slab(A) = index 1 - A * x^2 / 2\nlaw slab: period across x",
        "slab(1) at (0, 0) scale 0.5 mm rotate 90 deg",
    );
    let mut predicted = Vec::new();
    for (name, src) in [("grin", &grin), ("slab", &slab)] {
        let b = common::build_first(src);
        let rows = &b.verification.laws;
        assert_eq!(rows.len(), 3, "{name}: {rows:#?}");
        for row in rows {
            assert_eq!(
                row.law,
                format!(
                    "{name}: period across {}, exact at each robot's amplitude (s)",
                    if name == "grin" { "y" } else { "x" }
                )
            );
            let off = (row.predicted / paraxial - 1.0).abs();
            assert!(
                off > 0.01,
                "{name} robot {}: paraxial off by only {off:e}",
                row.robot
            );
            eprintln!(
                "{name} robot {}: rel_err {:.1e} (paraxial off by {off:.1e})",
                row.robot, row.rel_err
            );
            assert!(row.rel_err < 1e-7, "{name}: {row:?}");
        }
        predicted.push(rows.iter().map(|r| r.predicted).collect::<Vec<_>>());
    }
    for (g, s) in predicted[0].iter().zip(&predicted[1]) {
        assert!((g / s - 1.0).abs() < 1e-12, "grin {g} vs turned slab {s}");
    }
}

/// A robot crossing a unit lens at the origin along +x with impact parameter `b`
/// (from outside its rim, where paths are straight), to its exit from the frame.
fn cross(field: &FieldModel, b: f64, rtol: f64) -> Trajectory {
    let start = Pose {
        x: -1500.0,
        y: b * 1000.0,
        heading: 0.0,
    };
    let mut o = opts(1e4, rtol);
    o.frame = Some(Frame {
        x0: -1600.0,
        x1: 1600.0,
        y0: -1600.0,
        y1: 1600.0,
    });
    let t = run(field, &Model::geodesic(10.0), start, &o);
    assert_eq!(t.outcome, Outcome::LeftFrame, "b = {b}");
    t
}

#[test]
fn luneburg_lens_focuses_parallel_robots_on_its_rim() {
    // Bouguer at the exit (r = 1, n = 1): sin(psi) = b, and the path passes the
    // focus (R, 0), so it leaves turned by -asin(b) on a line through the focus.
    // Deflection within 1e-7 rad, exit line within 1e-4 um (1e-7 R) of the focus,
    // at rtol 1e-11.
    const TOL: f64 = 1e-7;
    let field = single("lens l: focus in lens at (0, 0) radius 1 mm");
    for b in [0.1, 0.3, 0.5, 0.7, 0.9, -0.4] {
        let t = cross(&field, b, 1e-11);
        let err = t.turned + f64::asin(b);
        let (x, y, h) = (t.end.x, t.end.y, t.end.heading);
        let miss = (x - 1000.0) * h.sin() - y * h.cos();
        eprintln!("luneburg b {b}: deflection off {err:.1e} rad, focus missed by {miss:.1e} um");
        assert!(err.abs() < TOL, "b = {b}: turned {}", t.turned);
        assert!(
            miss.abs() < TOL * 1000.0,
            "b = {b}: misses the focus by {miss} um"
        );
    }
}

#[test]
fn eaton_lenses_retro_reflect_every_impact_parameter() {
    // n = sqrt(2/r - 1) (the library's closed form, and the exact deflection lens
    // at 180 deg): every robot leaves turned by -pi sign(b), heading back west. The
    // path is symmetric about its apse line, here the x axis, so it leaves along
    // y = -b. Deflection within 1e-6 rad, exit height within 1e-3 um, at rtol 1e-11.
    const TOL: f64 = 1e-6;
    for placement in [
        "lens l: retroreflect in lens at (0, 0) radius 1 mm",
        "lens l: turn 180 deg in lens at (0, 0) radius 1 mm",
    ] {
        let field = single(placement);
        for b in [0.2, 0.5, 0.8, -0.6] {
            let t = cross(&field, b, 1e-11);
            let want = -PI * f64::signum(b);
            eprintln!("{placement}: b {b}: deflection off {:.1e}", t.turned - want);
            assert!(
                (t.turned - want).abs() < TOL,
                "{placement}: b = {b}: {}",
                t.turned
            );
            assert!(
                (t.end.x + 1600.0).abs() < 1e-6,
                "{placement}: b = {b}: exits west"
            );
            // Retro-reflected: back along a parallel line, at height -b (the lens is
            // symmetric about the line through its centre perpendicular to the path).
            assert!(
                (t.end.y + b * 1000.0).abs() < 1e-3,
                "b = {b}: leaves at y = {}",
                t.end.y
            );
        }
    }
}

// ---------------------------------------------------------------------------
// The law rows of the reports (`verify::laws`), held to stated tolerances on every
// example: as written (finite-width robots, 20 um wide) and with the same robots
// in their geodesic limit (`model geodesic`), where the laws are exact.

/// The example with every verify block switched to the geodesic model.
fn with_geodesic_robots(src: &str) -> String {
    let mut out = String::new();
    for line in src.lines() {
        // A block that names its model gets the geodesic one instead.
        if line.trim().starts_with("model ") {
            continue;
        }
        out.push_str(line);
        out.push('\n');
        let t = line.trim();
        if t.starts_with("verify") && t.ends_with('{') {
            out.push_str("    model geodesic\n");
        }
    }
    out
}

/// The simulator's error on a period of examples/grin.stm (rtol 1e-8, crossings of
/// the heading interpolated linearly between 4000 samples of the run; measured
/// 1.6e-9), as for the other exact laws.
const GRIN_GEODESIC_TOL: f64 = 1e-8;

/// Robots of every example are 20 um wide: half-width delta = 10 um.
const DELTA: f64 = 10.0;

/// Tolerance on `rel_err` of one law row, per example, law and robot model.
/// Finite-width robots follow the geodesic laws up to O((delta / L)^2), L the
/// length on which the field varies where the robot is (docs/physics.md §1);
/// geodesic robots follow them up to the integrator (verification runs at rtol 1e-8
/// and atol 1e-8 um): exact laws are held to 1e-8 relative there, the lenses'
/// deflections (steep near the rim) to 1e-5.
fn tolerance(example: &str, law: &str, geodesic: bool) -> f64 {
    let sq = |l: f64| (DELTA / l) * (DELTA / l);
    let key = law.split(':').next().unwrap_or(law);
    match (example, key, geodesic) {
        // The capture criterion is a yes/no: it must hold exactly.
        ("rally", "proportional", _) if law.contains("arrives iff") => 0.0,
        // Arrival time at D = 50 um from r0 = 2236 um. Finite width speeds the robot
        // up by delta^2 cos^2(a0) / (2 r^2), which integrates over ln r to a relative
        // error delta^2 / (4 D^2 ln(r0 / D)) = 2.6e-3 at a0 = 0; twice that.
        ("rally", "proportional", false) => 2.0 * sq(50.0) / (4.0 * (2236.0f64 / 50.0).ln()),
        ("rally", "proportional", true) => 1e-8,
        // R sin(psi): drifts by O((delta / r)^2) near the target, r = D = 50 um.
        ("rally", "Bouguer invariant n(r) r sin(psi) (um)", false) => sq(50.0),
        ("rally", "Bouguer invariant n(r) r sin(psi) (um)", true) => 1e-8,
        // Fisheye of scale R = 800 um: the finite robot's period is exactly
        // 2 pi R / (k sqrt(1 + (delta/R)^2)) (checked separately below), so its
        // relative error is (delta/R)^2 / 2 to leading order; the invariant drifts
        // by O((delta/R)^2).
        ("fisheye", "fisheye", false) => sq(800.0),
        ("fisheye", "fisheye", true) => 1e-8,
        ("fisheye", "Bouguer invariant n(r) r sin(psi) (um)", false) => sq(800.0),
        ("fisheye", "Bouguer invariant n(r) r sin(psi) (um)", true) => 1e-8,
        // The exact period at each robot's amplitude (`period across y`; robots at
        // s = 0.15 .. 0.25 R, R = 200 um, A = 1, where the paraxial one is off by up to
        // 2 %): finite width adds (delta/R)^2 = 2.5e-3. Geodesic robots: the
        // simulator's error (rtol 1e-8, crossings interpolated on 4000 samples).
        ("grin", "grin", false) => sq(200.0),
        ("grin", "grin", true) => GRIN_GEODESIC_TOL,
        // Exact 90 deg lens of radius 1.5 mm, impact parameters b = 0.1 .. 0.9: the
        // length scale is the distance to the centre (b R) or to the rim
        // ((1 - b) R), at least 0.1 R = 150 um.
        ("turn90", "deflection", false) => sq(150.0),
        // Geodesic: the deflection is exact; 1e-5 of 90 deg is 1e-3 deg.
        ("turn90", "deflection", true) => 1e-5,
        // One radially symmetric lens alone: Bouguer's invariant about its centre,
        // with the same length scale as its deflection.
        ("turn90", "Bouguer invariant n(r) r sin(psi) (um)", false) => sq(150.0),
        // Geodesic: integration error at rtol 1e-8 near the singular centre (it
        // converges with the tolerance: see the test after this one).
        ("turn90", "Bouguer invariant n(r) r sin(psi) (um)", true) => 1e-4,
        // The same lens with 40 um photovoltaic cells (examples/calibrated.stm): a
        // cell averages the field over s = 40 um, which the geodesic laws do not
        // know: O((s / L)^2) with the same L = 150 um, on top of the finite width.
        // The geodesic limit ignores the cell: as turn90.
        ("calibrated", "deflection", false) => sq(150.0) + (40.0f64 / 150.0).powi(2),
        ("calibrated", "deflection", true) => 1e-5,
        ("calibrated", "Bouguer invariant n(r) r sin(psi) (um)", false) => {
            sq(150.0) + (40.0f64 / 150.0).powi(2)
        }
        ("calibrated", "Bouguer invariant n(r) r sin(psi) (um)", true) => 1e-4,
        // Two joined 90 deg lenses, b = 0.3 in the first: L = 0.3 R = 450 um.
        ("turn180", "deflection", false) => sq(450.0),
        ("turn180", "deflection", true) => 1e-5,
        _ => panic!("{example}: no tolerance stated for law `{law}` (geodesic {geodesic})"),
    }
}

#[test]
fn every_law_row_of_every_example_holds_to_its_tolerance() {
    let mut paths: Vec<_> = std::fs::read_dir("examples")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "stm"))
        .collect();
    paths.sort();
    assert_eq!(paths.len(), 21, "{paths:?}");
    // Rows per example (as written and geodesic alike): none may go missing.
    let rows_expected = |ex: &str| match ex {
        "fisheye" => 8,
        "grin" => 3,
        "rally" => 37,
        "turn90" => 10,
        "calibrated" => 10,
        "turn180" => 1,
        _ => 0,
    };
    let mut summary =
        std::collections::BTreeMap::<(String, String, bool), (f64, f64, usize)>::new();
    for path in &paths {
        let example = path.file_stem().unwrap().to_string_lossy().into_owned();
        let src = std::fs::read_to_string(path).unwrap();
        for geodesic in [false, true] {
            let text = if geodesic {
                with_geodesic_robots(&src)
            } else {
                src.clone()
            };
            let program = common::compile_as(&text, path);
            let mut rows = 0;
            for field in &program.fields {
                assert!(
                    field
                        .verifies
                        .iter()
                        .all(|v| (v.model == stmc::resolve::program::Model::Geodesic) == geodesic),
                    "{example}: model not switched"
                );
                let b = stmc::build::build_field(&program, field, &|| {})
                    .unwrap_or_else(|_| panic!("{example} builds"));
                for row in &b.verification.laws {
                    rows += 1;
                    let tol = tolerance(&example, &row.law, geodesic);
                    let e = summary
                        .entry((example.clone(), row.law.clone(), geodesic))
                        .or_insert((0.0, tol, 0));
                    e.0 = e.0.max(row.rel_err);
                    e.2 += 1;
                    assert!(
                        row.rel_err <= tol,
                        "{example} (geodesic {geodesic}) robot {}: `{}`: predicted {}, simulated {}, rel. error {:e} > {tol:e}",
                        row.robot,
                        row.law,
                        row.predicted,
                        row.simulated,
                        row.rel_err
                    );
                    let run = &b.verification.robots[row.robot];
                    assert_eq!(run.id, row.robot);
                    // Sharper laws where the finite-width or amplitude correction is known.
                    if example == "fisheye" && row.law.starts_with("fisheye") && !geodesic {
                        // Exact for the finite robot in a quadratic field: it moves as a
                        // geodesic robot in a fisheye of scale R sqrt(1 + d^2), intensity
                        // (1 + d^2) higher, d = delta / R.
                        let d2 = (DELTA / 800.0) * (DELTA / 800.0);
                        let want = row.predicted / (1.0 + d2).sqrt();
                        let err = (row.simulated / want - 1.0).abs();
                        eprintln!("fisheye finite-width period: rel. error {err:.1e}");
                        assert!(
                            err < 1e-8,
                            "robot {}: period {} vs {want}",
                            row.robot,
                            row.simulated
                        );
                    }
                    if example == "grin" {
                        // The law's exact period at amplitude s (start on the turning
                        // point, heading along the axis), u = A s^2, against the paraxial
                        // one times 1 - (5/16) u + c u^2, c = 0.040 (fitted to an
                        // independent RK4 integration of the ray at s = 0.05 .. 0.25):
                        // within 1e-5 + 0.01 u^2 (4e-5 at s = 0.25), and not paraxial.
                        let p = &field.placements[0];
                        let (a, s) = (p.args[0], (run.start.y - p.centre[1]) / p.size);
                        let u = a * s * s;
                        let k = field.robot.speed_um_per_s / b.report.intensity.stats.white
                            * field.background;
                        let paraxial = 2.0 * PI * p.size / (a.sqrt() * k);
                        let want = paraxial * (1.0 - 5.0 / 16.0 * u + 0.040 * u * u);
                        let err = (row.predicted / want - 1.0).abs();
                        eprintln!("grin s {s}: exact period against the series: {err:.1e}");
                        assert!(
                            err < 1e-5 + 0.01 * u * u,
                            "robot {}: exact period {} vs series {want}",
                            row.robot,
                            row.predicted
                        );
                        assert!((row.predicted / paraxial - 1.0).abs() > 5.0 / 32.0 * u);
                    }
                }
            }
            assert_eq!(
                rows,
                rows_expected(&example),
                "{example} (geodesic {geodesic}): law rows"
            );
        }
    }
    for ((ex, law, geo), (worst, tol, n)) in &summary {
        let model = if *geo { "geodesic" } else { "finite" };
        eprintln!("{ex:8} {model:8} {n:2} rows  max rel_err {worst:9.2e}  tol {tol:8.1e}  {law}");
    }
}

#[test]
fn bouguer_invariant_through_the_exact_lens_converges_with_the_tolerance() {
    // A geodesic robot crossing the exact 90 deg lens keeps n r sin(psi); what the
    // reports show at verification's rtol 1e-8 (up to a few 1e-5 near the centre,
    // where the index is singular) is integration error: at rtol 1e-12 it is below
    // 1e-8 relative, and the turn within 1e-9 rad.
    let field = single("lens l: turn 90 deg in lens at (0, 0) radius 1 mm");
    for b in [0.1, 0.5, 0.9] {
        let t = cross(&field, b, 1e-12);
        let l1 = t.end.x * t.end.heading.sin() - t.end.y * t.end.heading.cos();
        let l0 = -b * 1000.0;
        assert!(
            ((l1 - l0) / l0).abs() < 1e-8,
            "b = {b}: invariant {l1} vs {l0}"
        );
        assert!(
            (t.turned + std::f64::consts::FRAC_PI_2).abs() < 1e-9,
            "b = {b}: turned {}",
            t.turned
        );
    }
}

// ---------------------------------------------------------------- the bench (PHYSICS.md §7)

mod bench {
    use super::*;
    use stmc::resolve::program::{Sensor, SensorShape};
    use stmc::verify::scene::Scene;

    const SQUARE: SensorShape = SensorShape::Square;
    const DISK: SensorShape = SensorShape::Disk;

    /// A whole-field metric of this intensity (lens units of 1 mm), background 1.
    fn intensity(body: &str) -> FieldModel {
        common::field_model(&format!(
            "metric m = intensity {body}\nfield f {{\n frame 400 x 400 px\n pixel 10 um\n m at (0, 0) scale 1 mm\n}}\n"
        ))
    }

    fn cell(shape: SensorShape, s: f64) -> Sensor {
        Sensor { shape, size_um: s }
    }

    #[test]
    fn photovoltaic_means_are_exact_on_quadratics() {
        // In µm: x^2 in lens units is x_um^2 / 1e6.
        let lin = intensity("1 + x / 3 - y / 7");
        let quad = intensity("x^2");
        let r2 = intensity("r^2");
        for (p, heading) in [
            ([120.0, -40.0], 0.0),
            ([-310.5, 77.0], 0.9),
            ([0.0, 0.0], 2.5),
        ] {
            for (shape, s) in [(SQUARE, 40.0), (SQUARE, 3.0), (DISK, 40.0), (DISK, 11.0)] {
                let m = lin.patch_mean(p, cell(shape, s), heading);
                assert!((m - lin.intensity(p)).abs() < 1e-14, "{shape:?} {m}");
            }
            // A square of side s, turned with the robot: x0^2 + s^2/12.
            let m = quad.patch_mean(p, cell(SQUARE, 40.0), heading);
            let want = (p[0] * p[0] + 1600.0 / 12.0) / 1e6;
            assert!((m - want).abs() < 1e-15, "{m} vs {want}");
            // A disk of diameter s: r0^2 + s^2/8.
            let m = r2.patch_mean(p, cell(DISK, 40.0), heading);
            let want = (p[0] * p[0] + p[1] * p[1] + 1600.0 / 8.0) / 1e6;
            assert!((m - want).abs() < 1e-15, "{m} vs {want}");
            // and a point motor is wrong by exactly that
            assert!((quad.intensity(p) - p[0] * p[0] / 1e6).abs() < 1e-15);
        }
    }

    #[test]
    fn photovoltaic_means_on_the_image_of_a_quadratic() {
        // The image of r^2 (lens units: 1 mm), read by a 40 um disk and square: exact
        // up to the bilinear interpolation error of the pixel lattice (p^2/4 for a
        // unit second derivative in each of x and y: 2 p^2/4 here, in µm^2 / 1e6).
        let program = common::compile(
            "metric m = intensity r^2\nfield f {\n frame 400 x 400 px\n pixel 10 um\n m at (0, 0) scale 1 mm\n}\n",
        );
        let field = &program.fields[0];
        let model = FieldModel::new(&program, field).unwrap();
        let grid = field.pixel_grid();
        let mut v = Vec::new();
        for j in 0..grid.height {
            for i in 0..grid.width {
                let c = grid.centre(i, j);
                v.push(model.intensity([c.re, c.im]));
            }
        }
        let image = stmc::verify::image_field::ImageField::from_intensity(grid, v, 0.0, Vec::new());
        let tol = 2.0 * 100.0 / 4.0 / 1e6;
        for p in [[120.0, -40.0], [-311.0, 77.7], [3.0, 4.0]] {
            let r0 = p[0] * p[0] + p[1] * p[1];
            let m = image.patch_mean(p, cell(DISK, 40.0), 0.4);
            assert!((m - (r0 + 200.0) / 1e6).abs() <= tol, "{m}");
            let m = image.patch_mean(p, cell(SQUARE, 40.0), 0.4);
            assert!((m - (r0 + 2.0 * 1600.0 / 12.0) / 1e6).abs() <= tol, "{m}");
        }
    }

    #[test]
    fn a_sensor_in_a_linear_field_follows_the_point_motors() {
        // A ramp: every patch mean is its centre value, so the paths agree to rounding.
        let field = intensity("1 + x / 2 + y / 5");
        let point = Model::finite(10.0, 20.0);
        let o = opts(600.0, 1e-10);
        for shape in [SQUARE, DISK] {
            let sensed = point.with_sensor(cell(shape, 40.0));
            for heading in [0.3, 2.0, -1.2] {
                let start = Pose {
                    x: 100.0,
                    y: -50.0,
                    heading,
                };
                let a = run(&field, &point, start, &o);
                let b = run(&field, &sensed, start, &o);
                let d = (a.end.x - b.end.x).hypot(a.end.y - b.end.y);
                assert!(a.path_length > 1000.0 && d < 1e-9, "{shape:?}: {d}");
                assert!((a.end.heading - b.end.heading).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn in_a_rally_a_sensor_sees_the_cone_s_curvature() {
        // I = r is not linear: across the ray it curves (Laplacian 1/r), so a square
        // cell of side s sees r0 + s^2/(24 r0) + O(s^4/r0^3), not r0.
        let field = single("rally at (0, 0) scale 1 mm");
        for r0 in [500.0, 1000.0, 2000.0] {
            let p = [r0 * 0.6, r0 * 0.8];
            let m = field.patch_mean(p, cell(SQUARE, 40.0), 0.3) * 1000.0;
            let want = r0 + 1600.0 / (24.0 * r0);
            assert!(
                (m - want).abs() < 1600.0 * 1600.0 / r0.powi(3),
                "{r0}: {m} vs {want}"
            );
            // the correction to the speed is relative s^2 / (24 r^2): 7e-5 at 1 mm
            assert!(m - r0 > 0.5 * 1600.0 / (24.0 * r0));
        }
    }
}

#[test]
fn law_rows_do_not_depend_on_what_the_block_expects() {
    // The fisheye and GRIN examples with their timing expectations replaced by one
    // that needs no dense output: the laws table keeps every row (returns after
    // 2 pi R / k per robot, the exact GRIN period per robot), to the same values.
    for (example, expect, law) in [
        (
            "fisheye",
            "expect all returns to start within 20 um",
            "fisheye: returns",
        ),
        (
            "grin",
            "expect all period 94.2 s within 4 s",
            "grin: period",
        ),
    ] {
        let path = std::path::PathBuf::from(format!("examples/{example}.stm"));
        let src = std::fs::read_to_string(&path).unwrap();
        assert!(src.contains(expect), "{example}");
        let rows = |text: &str| {
            let program = common::compile_as(text, &path);
            let b = stmc::build::build_field(&program, &program.fields[0], &|| {})
                .unwrap_or_else(|_| panic!("{example} builds"));
            b.verification
                .laws
                .into_iter()
                .filter(|r| r.law.starts_with(law))
                .map(|r| (r.robot, r.simulated))
                .collect::<Vec<_>>()
        };
        let with = rows(&src);
        let without = rows(&src.replace(expect, "expect none leaves frame"));
        assert!(!with.is_empty(), "{example}");
        assert_eq!(with.len(), without.len(), "{example}: rows went missing");
        for ((ra, a), (rb, b)) in with.iter().zip(&without) {
            assert_eq!(ra, rb);
            assert!((a - b).abs() <= 1e-9 * a.abs(), "{example}: {a} vs {b}");
        }
    }
}

/// A robot that never meets an `arrive … by` (or a `visit`) is reported with how near
/// it came: here the rally law's `r(T) = r0 exp(-k T / R)` (heading at the target,
/// geodesic robot, white 4 so k = 5 um/s), r0 = 1 mm, R = 1 mm, T = 100 s: 606.5 um.
#[test]
fn a_missed_arrival_reports_its_closest_approach() {
    let b = common::build_first(
        "use lenses
field near {
  rally at (0, 0) scale 1 mm
  projector white 4
  verify {
    model geodesic
    robot at (1 mm, 0) heading 180 deg for 100 s
    expect arrive within 50 um by 90 s
    expect visit (0.8 mm, 0) within 10 um then visit (0, 0) within 50 um
  }
}
",
    );
    let exact = 1000.0 * (-0.5f64).exp();
    for e in &b.verification.expectations {
        assert!(!e.passed, "{}: {}", e.text, e.detail);
        let field = e.detail.split(';').next().unwrap();
        let near: f64 = field
            .split("closest approach ")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("{}: no closest approach in {}", e.text, e.detail));
        assert!(
            (near - exact).abs() < 0.1,
            "{}: {near} um, exact {exact:.2}",
            e.text
        );
    }
}
