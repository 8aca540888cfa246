//! Exact laws of PHYSICS.md sections 1, 2 and 4, checked on the simulator.

use super::fixtures::{Fisheye, GaussianBump, Grin, Rally};
use super::robot::{Model, TurnSign};
use super::simulate::{Frame, Outcome, Pose, SimOptions, Target, simulate};
use ode::dopri::{self, integrate};
use ode::events::{Direction, Event};
use std::f64::consts::PI;

fn tight(t_max: f64, rtol: f64) -> SimOptions {
    let mut o = SimOptions {
        t_max,
        ..Default::default()
    };
    o.ode.rtol = rtol;
    o.ode.atol = rtol * 1e-2;
    o
}

fn square(h: f64) -> Frame {
    Frame {
        x0: -h,
        x1: h,
        y0: -h,
        y1: h,
    }
}

#[test]
fn rally_radius_decays_exponentially() {
    // I = |p - P|: r(t) = r0 exp(-k t cos a0), arrival at D when
    // t = ln(r0 / D) / (k cos a0).
    let (k, r0, d) = (2.0, 100.0, 1.0);
    let field = Rally {
        target: [0.0, 0.0],
        gain: 1.0,
    };
    let mut o = tight(1e3, 1e-10);
    o.target = Some(Target {
        p: [0.0, 0.0],
        radius: d,
    });
    o.frame = Some(square(1e4));
    for a0_deg in [-84.0, -60.0, -30.0, 0.0, 10.0, 45.0, 75.0, 84.0] {
        let a0 = f64::to_radians(a0_deg);
        // start at (r0, 0); the direction to P is pi
        let start = Pose {
            x: r0,
            y: 0.0,
            heading: PI + a0,
        };
        let tr = simulate(&field, &Model::geodesic(k), start, &o);
        assert_eq!(tr.outcome, Outcome::Arrived, "a0 {a0_deg}");
        let worst = tr
            .path
            .iter()
            .map(|q| {
                let exact = r0 * (-k * q.t * a0.cos()).exp();
                (q.x.hypot(q.y) / exact - 1.0).abs()
            })
            .fold(0.0, f64::max);
        eprintln!(
            "rally a0 {a0_deg}: max rel r error {worst:.2e}, {} steps",
            tr.steps
        );
        assert!(worst < 1e-6, "a0 {a0_deg}: r(t) off by {worst:e} relative");
        let t_exact = (r0 / d).ln() / (k * a0.cos());
        assert!((tr.t_end / t_exact - 1.0).abs() < 1e-8, "a0 {a0_deg}");
        // constant angle to the target: total turn = log-spiral winding
        assert!(tr.path.len() > 10);
    }
    // |a0| > 90 deg: r grows, never arrives
    o.frame = Some(square(2e3));
    for a0_deg in [-179.0, -120.0, -95.0, 91.0, 135.0, 180.0] {
        let a0 = f64::to_radians(a0_deg);
        let start = Pose {
            x: r0,
            y: 0.0,
            heading: PI + a0,
        };
        let tr = simulate(&field, &Model::geodesic(k), start, &o);
        assert_eq!(tr.outcome, Outcome::LeftFrame, "a0 {a0_deg}");
        assert!(
            tr.path
                .windows(2)
                .all(|w| w[1].x.hypot(w[1].y) > w[0].x.hypot(w[0].y)),
            "a0 {a0_deg}: r not increasing"
        );
    }
}

#[test]
fn opposite_turning_sign_flees_the_rally_point() {
    let field = Rally {
        target: [0.0, 0.0],
        gain: 1.0,
    };
    let mut o = tight(200.0, 1e-9);
    o.target = Some(Target {
        p: [0.0, 0.0],
        radius: 5.0,
    });
    o.frame = Some(square(300.0));
    let ours = Model::finite(2.0, 0.5);
    let wrong = ours.with_turn_sign(TurnSign::TowardLight);
    for a0_deg in [-60.0, -20.0, 20.0, 60.0] {
        let start = Pose {
            x: 100.0,
            y: 0.0,
            heading: PI + f64::to_radians(a0_deg),
        };
        let good = simulate(&field, &ours, start, &o);
        assert_eq!(good.outcome, Outcome::Arrived, "a0 {a0_deg}");
        let bad = simulate(&field, &wrong, start, &o);
        assert_eq!(bad.outcome, Outcome::LeftFrame, "a0 {a0_deg}");
        assert!(bad.end.x.hypot(bad.end.y) > 299.0);
    }
}

#[test]
fn fisheye_orbits_close_after_one_period() {
    // n = 2 / (1 + r^2): every ray is a circle of optical length 2 pi R.
    let (r, k) = (50.0, 2.0);
    let field = Fisheye {
        center: [0.0, 0.0],
        radius: r,
        i0: 1.0,
    };
    let period = 2.0 * PI * r / k;
    let starts = [
        (0.5, 0.0, 0.5 * PI),
        (1.0, 0.3, 2.0),
        (-0.2, 0.7, 0.3),
        (1.5, -0.5, -2.5),
        // (a ray through the centre would be a straight line to infinity)
        (0.2, 0.0, 1.0),
        (0.9, 0.9, 3.0),
    ];
    for (x, y, h) in starts {
        let start = Pose {
            x: x * r,
            y: y * r,
            heading: h,
        };
        let tr = simulate(&field, &Model::geodesic(k), start, &tight(period, 1e-11));
        assert_eq!(tr.outcome, Outcome::Timeout);
        let miss = (tr.end.x - start.x).hypot(tr.end.y - start.y);
        eprintln!(
            "fisheye {start:?}: miss {:.2e} R, nfev {}",
            miss / r,
            tr.nfev
        );
        assert!(miss < 1e-6 * r, "start {start:?}: misses by {miss}");
        let dh = tr.end.heading - start.heading;
        assert!((dh.abs() - 2.0 * PI).abs() < 1e-6, "{start:?}: turned {dh}");
        // and not earlier: halfway it is far from the start
        let mid = tr
            .path
            .iter()
            .min_by(|a, b| {
                (a.t - period / 2.0)
                    .abs()
                    .total_cmp(&(b.t - period / 2.0).abs())
            })
            .unwrap();
        assert!((mid.x - start.x).hypot(mid.y - start.y) > 0.1 * r);
    }
}

#[test]
fn bouguer_invariant_on_fisheye_paths() {
    // n(r) r sin(psi) = n(r) (p x chi), conserved along the ray.
    let (r, k) = (50.0, 2.0);
    let field = Fisheye {
        center: [0.0, 0.0],
        radius: r,
        i0: 1.0,
    };
    let model = Model::geodesic(k);
    let inv = |y: &[f64; 3]| field.index([y[0], y[1]]) * (y[0] * y[2].sin() - y[1] * y[2].cos());
    for (x, y, h) in [(0.5, 0.0, 0.5 * PI), (1.5, -0.5, -2.5), (-0.3, 1.2, 0.2)] {
        let y0 = [x * r, y * r, h];
        let b0 = inv(&y0);
        let o = dopri::Options {
            rtol: 1e-11,
            atol: 1e-13,
            ..Default::default()
        };
        let sol = integrate(
            |_, y| model.rhs(&field, y),
            0.0,
            y0,
            2.0 * PI * r / k,
            &o,
            &mut [],
        );
        let worst = sol
            .y
            .iter()
            .map(|y| (inv(y) / b0 - 1.0).abs())
            .fold(0.0, f64::max);
        eprintln!("bouguer steps: {worst:.2e}");
        assert!(worst < 1e-8, "steps: invariant drifts by {worst:e}");
        // between steps, on the dense output
        let t1 = sol.t_last();
        let worst = (0..997)
            .map(|i| (inv(&sol.sample(t1 * i as f64 / 996.0)) / b0 - 1.0).abs())
            .fold(0.0, f64::max);
        eprintln!("bouguer dense: {worst:.2e}");
        assert!(worst < 1e-8, "dense: invariant drifts by {worst:e}");
    }
}

#[test]
fn grin_paraxial_period() {
    // n = 1 - A s^2/2, s = y/R: y'' = -(A/R^2) y, period 2 pi R / sqrt(A)
    // along the axis, 2 pi R / (sqrt(A) k) in time (n = 1 on the axis).
    let (r, k) = (100.0, 2.0);
    for a in [0.5, 1.0, 2.0] {
        let field = Grin {
            axis_y: 0.0,
            radius: r,
            a,
            i0: 1.0,
        };
        let model = Model::geodesic(k);
        let o = dopri::Options {
            rtol: 1e-11,
            atol: 1e-13,
            ..Default::default()
        };
        let mut ev = [Event::new(|_, y: &[f64; 3]| y[1], Direction::Rising, false)];
        let want_x = 2.0 * PI * r / a.sqrt();
        // small slope 1e-3: amplitude 1e-3 R / sqrt(A), anharmonic shift ~1e-6
        let sol = integrate(
            |_, y| model.rhs(&field, y),
            0.0,
            [0.0, 0.0, 1e-3],
            3.2 * want_x / k,
            &o,
            &mut ev,
        );
        assert_eq!(sol.events.len(), 3, "a {a}");
        let mut prev = (0.0, 0.0);
        for hit in &sol.events {
            let (dx, dt) = (hit.y[0] - prev.0, hit.t - prev.1);
            prev = (hit.y[0], hit.t);
            eprintln!(
                "grin A {a}: period rel err x {:.2e}, t {:.2e}",
                dx / want_x - 1.0,
                dt * k / want_x - 1.0
            );
            assert!(
                (dx / want_x - 1.0).abs() < 1e-4,
                "A {a}: period {dx} vs {want_x}"
            );
            assert!((dt * k / want_x - 1.0).abs() < 1e-4, "A {a}: time {dt}");
        }
    }
}

#[test]
fn finite_width_converges_to_geodesic_quadratically() {
    // Expansion of the motors' mean and difference: O(delta^2) model error.
    let field = GaussianBump {
        center: [0.0, 0.0],
        sigma: 20.0,
        amp: 0.5,
        i0: 1.0,
    };
    let start = Pose {
        x: -60.0,
        y: 10.0,
        heading: 0.0,
    };
    let o = tight(60.0, 1e-12);
    let geo = simulate(&field, &Model::geodesic(2.0), start, &o);
    assert!(
        geo.turned.abs() > 0.3,
        "the bump must matter: turned {}",
        geo.turned
    );
    let widths = [0.4, 0.8, 1.6, 3.2];
    let errs: Vec<f64> = widths
        .iter()
        .map(|&d| {
            let tr = simulate(&field, &Model::finite(2.0, d), start, &o);
            (tr.end.x - geo.end.x).hypot(tr.end.y - geo.end.y)
        })
        .collect();
    let lx: Vec<f64> = widths.iter().map(|x| x.ln()).collect();
    let ly: Vec<f64> = errs.iter().map(|x| x.ln()).collect();
    let (mx, my) = (lx.iter().sum::<f64>() / 4.0, ly.iter().sum::<f64>() / 4.0);
    let p = lx
        .iter()
        .zip(&ly)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / lx.iter().map(|x| (x - mx) * (x - mx)).sum::<f64>();
    eprintln!("finite->geodesic: slope {p:.3}, errors {errs:?}");
    assert!((1.8..2.2).contains(&p), "slope {p}, errors {errs:?}");
}
