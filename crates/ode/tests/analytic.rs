//! The integrator on ODEs with exact solutions: harmonic oscillator, exponential
//! decay, a pendulum-free linear system. Each check states its tolerance; all are
//! global errors against the exact solution, not against another run.

use std::f64::consts::PI;

use ode::dopri::{Options, integrate};
use ode::events::{Direction, Event};

fn osc(_t: f64, y: &[f64; 2]) -> [f64; 2] {
    [y[1], -y[0]]
}

fn tol(rtol: f64) -> Options {
    Options {
        rtol,
        atol: rtol,
        ..Default::default()
    }
}

#[test]
fn harmonic_oscillator_keeps_energy_and_phase_over_100_periods() {
    // x = cos t, v = -sin t. DOPRI5 is not symplectic: with a local error held to
    // the tolerance, energy and phase errors grow linearly in time. Over N = 100
    // periods at rtol = atol = 1e-10 both stay below 10 rtol per period, 1e-7.
    let t_end = 200.0 * PI;
    let s = integrate(osc, 0.0, [1.0, 0.0], t_end, &tol(1e-10), &mut []);
    assert_eq!(s.status, ode::Status::Finished);
    let mut worst_e = 0.0f64;
    let mut worst_phase = 0.0f64;
    for (t, y) in s.t.iter().zip(&s.y) {
        worst_e = worst_e.max(((y[0] * y[0] + y[1] * y[1]) - 1.0).abs());
        // phase of (x, v) = (cos t, -sin t) is -t
        let phase = (-y[1]).atan2(y[0]);
        let d = (phase - t).rem_euclid(2.0 * PI);
        worst_phase = worst_phase.max(d.min(2.0 * PI - d));
    }
    eprintln!("oscillator: energy {worst_e:.1e}, phase {worst_phase:.1e}");
    assert!(
        worst_e < 10.0 * 1e-10 * 100.0,
        "energy drifts by {worst_e:e}"
    );
    assert!(
        worst_phase < 10.0 * 1e-10 * 100.0,
        "phase drifts by {worst_phase:e}"
    );
    // The final state against the exact one.
    let y = s.y_last();
    assert!((y[0] - 1.0).abs() < 1e-7 && y[1].abs() < 1e-7, "{y:?}");
}

#[test]
fn exponential_decay_follows_exp_minus_lambda_t() {
    // y' = -lambda y: relative error of y(t) < 20 rtol at every step, over 30 e-folds
    // (the error of a decaying mode is relative, and atol is set far below y).
    let mut steps = Vec::new();
    for lambda in [0.5, 2.0, 10.0] {
        let o = Options {
            rtol: 1e-9,
            atol: 1e-30,
            ..Default::default()
        };
        let t_end = 30.0 / lambda;
        let s = integrate(
            |_, y: &[f64; 1]| [-lambda * y[0]],
            0.0,
            [1.0],
            t_end,
            &o,
            &mut [],
        );
        let worst =
            s.t.iter()
                .zip(&s.y)
                .map(|(t, y)| (y[0] / (-lambda * t).exp() - 1.0).abs())
                .fold(0.0, f64::max);
        eprintln!(
            "decay lambda {lambda}: rel. error {worst:.1e}, {} steps",
            s.stats.naccept
        );
        assert!(worst < 20.0 * 1e-9, "lambda {lambda}: {worst:e}");
        steps.push(s.stats.naccept as i64);
    }
    // The problem is scale-free in t (steps scale with 1 / lambda, starting step
    // too): the step count does not depend on lambda, up to rounding.
    assert!(steps.iter().all(|n| (n - steps[0]).abs() <= 2), "{steps:?}");
}

#[test]
fn dense_output_matches_the_exact_solution_between_steps() {
    // At off-step times (thirds, and an irrational fraction of each step) the 4th
    // order interpolant is within 10 x the step-end error: at rtol 1e-10, < 1e-9 abs.
    let s = integrate(osc, 0.0, [1.0, 0.0], 20.0, &tol(1e-10), &mut []);
    assert!(s.segments.len() > 20, "{} steps", s.segments.len());
    let mut worst = 0.0f64;
    for w in s.t.windows(2) {
        for frac in [1.0 / 3.0, 0.5, 2.0 / 3.0, 1.0 / std::f64::consts::E] {
            let t = w[0] + frac * (w[1] - w[0]);
            let y = s.sample(t);
            worst = worst.max((y[0] - t.cos()).abs().max((y[1] + t.sin()).abs()));
        }
    }
    eprintln!("dense output: max error {worst:.1e}");
    assert!(worst < 1e-9, "dense output off by {worst:e}");
    // Exponential decay: relative error between steps, too.
    let o = Options {
        rtol: 1e-9,
        atol: 1e-30,
        ..Default::default()
    };
    let s = integrate(|_, y: &[f64; 1]| [-y[0]], 0.0, [1.0], 25.0, &o, &mut []);
    let worst = (0..=1000)
        .map(|k| {
            let t = 25.0 * (k as f64 + 0.37) / 1000.37;
            (s.sample(t)[0] / (-t).exp() - 1.0).abs()
        })
        .fold(0.0, f64::max);
    eprintln!("dense decay: rel. error {worst:.1e}");
    assert!(worst < 1e-8, "{worst:e}");
}

#[test]
fn events_are_located_to_their_tolerance() {
    // y = exp(-t) falls through 0.3 at t = ln(1 / 0.3); x = cos t rises through 0.5 at
    // t = 5 pi / 3 + 2 pi j; the terminal event y = 2^-12 stops at 12 ln 2. Roots
    // within 1e-9 of the exact times at rtol 1e-11 (the root is exact on the
    // interpolant: what is left is the interpolant's error).
    let o = tol(1e-11);
    let f = |_: f64, y: &[f64; 3]| [-y[0], y[2], -y[1]];
    let mut evs = [
        Event::new(|_, y: &[f64; 3]| y[0] - 0.3, Direction::Falling, false),
        Event::new(|_, y: &[f64; 3]| y[1] - 0.5, Direction::Rising, false),
        Event::new(
            |_, y: &[f64; 3]| y[0] - 2f64.powi(-12),
            Direction::Falling,
            true,
        ),
        // never crosses: y stays positive
        Event::new(|_, y: &[f64; 3]| y[0], Direction::Any, false),
    ];
    let s = integrate(f, 0.0, [1.0, 1.0, 0.0], 100.0, &o, &mut evs);
    assert_eq!(s.status, ode::Status::Terminated(2));
    let t12 = 12.0 * 2f64.ln();
    assert!((s.t_last() - t12).abs() < 1e-9, "{} vs {t12}", s.t_last());
    assert!((s.y_last()[0] / 2f64.powi(-12) - 1.0).abs() < 1e-9);
    let times = |i: usize| -> Vec<f64> {
        s.events
            .iter()
            .filter(|h| h.index == i)
            .map(|h| h.t)
            .collect()
    };
    let fall = times(0);
    assert_eq!(fall.len(), 1, "{fall:?}");
    assert!((fall[0] - (1.0f64 / 0.3).ln()).abs() < 1e-9, "{fall:?}");
    // cos t rises through 0.5 at 5 pi / 3 = 5.24 only (11 pi / 3 > 12 ln 2 = 8.32).
    let rising = times(1);
    assert_eq!(rising.len(), 1, "{rising:?}");
    assert!((rising[0] - 5.0 * PI / 3.0).abs() < 1e-9, "{rising:?}");
    assert!(times(3).is_empty());
    // Events come in time order and none after the terminal one.
    assert!(s.events.windows(2).all(|w| w[0].t <= w[1].t));
    assert_eq!(s.events.last().unwrap().index, 2);
}

#[test]
fn pi_controller_meets_the_tolerance_with_steps_growing_as_tol_to_minus_a_fifth() {
    // A 5th-order method's steps scale as tol^(1/5): from rtol 1e-4 to 1e-12 the step
    // count grows by about (1e8)^(1/5) = 40 (slope -0.2 within 0.03); every step
    // change stays within [facmin, facmax]; rejections are rare on a smooth problem
    // (at most 2 + 5 % of steps); and the global error is below 100 tol.
    let tols = [1e-4, 1e-6, 1e-8, 1e-10, 1e-12];
    let mut counts = Vec::new();
    for &rtol in &tols {
        let o = tol(rtol);
        let s = integrate(osc, 0.0, [1.0, 0.0], 50.0, &o, &mut []);
        let y = s.y_last();
        let err = (y[0] - 50f64.cos()).abs().max((y[1] + 50f64.sin()).abs());
        assert!(err < 100.0 * rtol, "rtol {rtol}: error {err:e}");
        let st = s.stats;
        assert!(
            st.nreject <= 2 + st.naccept / 20,
            "rtol {rtol}: {} rejected of {}",
            st.nreject,
            st.naccept
        );
        let hs: Vec<f64> = s.t.windows(2).map(|w| w[1] - w[0]).collect();
        // (the last step is cut to land on t_end)
        for w in hs[..hs.len() - 1].windows(2) {
            let r = w[1] / w[0];
            assert!(
                (o.facmin * (1.0 - 1e-12)..=o.facmax * (1.0 + 1e-12)).contains(&r),
                "rtol {rtol}: step ratio {r}"
            );
        }
        // FSAL: 6 evaluations per attempted step, plus the first and the starting-step guess.
        assert_eq!(st.nfev, 6 * (st.naccept + st.nreject) + 2);
        counts.push(st.naccept as f64);
    }
    let lx: Vec<f64> = tols.iter().map(|x| x.ln()).collect();
    let ly: Vec<f64> = counts.iter().map(|x| x.ln()).collect();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let slope = lx
        .iter()
        .zip(&ly)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / lx.iter().map(|x| (x - mx) * (x - mx)).sum::<f64>();
    eprintln!("steps {counts:?}: slope {slope:.3}");
    assert!(
        (slope + 0.2).abs() < 0.03,
        "slope {slope}, steps {counts:?}"
    );
}

#[test]
fn a_smaller_facmax_bounds_every_step_increase() {
    // y' = cos t over 16 periods at rtol 1e-8: with facmax 1.5 no accepted step is
    // more than 1.5 times the previous one, and y(100) = sin 100 within 1e-6.
    let o = Options {
        facmax: 1.5,
        ..tol(1e-8)
    };
    let s = integrate(|t, _: &[f64; 1]| [t.cos()], 0.0, [0.0], 100.0, &o, &mut []);
    let y = s.y_last()[0];
    assert!((y - 100f64.sin()).abs() < 1e-6, "{y}");
    let hs: Vec<f64> = s.t.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(hs.len() > 20);
    for w in hs[..hs.len() - 1].windows(2) {
        assert!(
            w[1] / w[0] <= 1.5 * (1.0 + 1e-12),
            "grew by {}",
            w[1] / w[0]
        );
    }
}
