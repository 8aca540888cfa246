//! Rotational and translational diffusion of a robot: Gaussian kicks between
//! deterministic integrations.
//!
//! The scheme is operator splitting with the kick in the middle of its interval.
//! Time is cut into intervals `[k h, (k + 1) h]` (`h` is [`Kicks::interval`]); the
//! deterministic robot is integrated by the adaptive Dormand–Prince integrator
//! exactly as without noise (same tolerances, same events, so its accuracy is
//! untouched) from one kick to the next, and at each interval's midpoint
//! `(k + 1/2) h` the heading gets `N(0, 2 D_r h)` and each coordinate `N(0, 2 D h)`
//! (the last interval, cut by the end of the run, its own length's share, at its
//! midpoint or at the end if the run ends before it). On a uniform field this is
//! exact in law for any `h` (the kicks add up to the diffusion's Gaussian over
//! `[0, t]`). Where the field steers, a small heading or position disturbance moves
//! the robot linearly in it (`G(t, s)`, the response at `t` to a kick at `s`), and
//! the kicks replace the variance integral `int 2 D G(t, s)^2 ds` by its midpoint
//! rule: second order in `h` against the field's steering time (a kick at the
//! interval's end would be first order). [`interval`] bounds `h` by what keeps each
//! kick small (the heading-variance error), not by a fixed time: without it the
//! pieces, not the field, would set the step count. Terminal events are located
//! inside each piece, and checked again after each kick (a kick may carry a robot
//! onto a wall, a target or out of the frame: the event fires at the kick).

use ode::dopri::{self, Options, Solution, Status};
use ode::events::Event;

use super::rng::Rng;

/// The noise of one robot's run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kicks {
    /// D_r, rad^2/s.
    pub rotation: f64,
    /// D, µm^2/s.
    pub position: f64,
    /// Longest time between kicks, s.
    pub interval: f64,
    /// The kicks' random stream.
    pub seed: u64,
}

/// The kick interval: at most `longest` (the run's duration), and short enough that
/// one kick is small: a heading kick's standard deviation at most 0.05 rad (its
/// variance, the splitting error's scale, at most 0.0025 rad^2), a position kick's
/// at most 5 % of `length` (the smallest feature or target radius), so that no
/// kick jumps over a wall or a target.
pub fn interval(longest: f64, length: f64, rotation: f64, position: f64) -> f64 {
    let mut h = longest;
    if rotation > 0.0 {
        h = h.min(0.05f64.powi(2) / (2.0 * rotation));
    }
    if position > 0.0 {
        h = h.min((0.05 * length).powi(2) / (2.0 * position));
    }
    h
}

/// [`dopri::integrate`] of the robot state `[x, y, theta, s]` from t = 0 with kicks.
/// The solution's points include both the state before and after each kick (at
/// the same time); its dense segments cover the pieces.
pub fn integrate<F>(
    f: F,
    y0: [f64; 4],
    t_end: f64,
    opts: &Options,
    events: &mut [Event<'_, 4>],
    kicks: &Kicks,
) -> Solution<4>
where
    F: FnMut(f64, &[f64; 4]) -> [f64; 4],
{
    integrate_with(f, y0, t_end, opts, events, kicks, |y, sr, sp, rng| {
        y[2] += sr * rng.normal();
        y[0] += sp * rng.normal();
        y[1] += sp * rng.normal();
    })
}

/// [`integrate`] of any state, kicked by `kick(y, sr, sp, rng)`: `sr` and `sp` are
/// the interval's heading and position standard deviations, `sqrt(2 D_r h)` and
/// `sqrt(2 D h)` (a volume's robot turns its heading on the sphere,
/// `verify::volume::population`).
pub fn integrate_with<const N: usize, F, K>(
    mut f: F,
    y0: [f64; N],
    t_end: f64,
    opts: &Options,
    events: &mut [Event<'_, N>],
    kicks: &Kicks,
    mut kick: K,
) -> Solution<N>
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
    K: FnMut(&mut [f64; N], f64, f64, &mut Rng),
{
    let mut rng = Rng::new(kicks.seed);
    let mut out = Solution {
        t: vec![0.0],
        y: vec![y0],
        segments: Vec::new(),
        events: Vec::new(),
        status: Status::Finished,
        stats: Default::default(),
    };
    let mut t = 0.0;
    let mut o = opts.clone();
    let dt = kicks.interval.max(1e-12 * t_end);
    // Kick k stands for the interval [k dt, (k + 1) dt] (cut at t_end) and lands at
    // its midpoint, or at t_end when the run ends first.
    let mut k = 0u64;
    while t < t_end {
        let lo = k as f64 * dt;
        let covers = (((k + 1) as f64 * dt).min(t_end) - lo).max(0.0);
        let mut t1 = (lo + 0.5 * dt).min(t_end);
        // No sliver of a last piece.
        if t1 >= t_end - 1e-9 * dt {
            t1 = t_end;
        }
        k += 1;
        let used = out.stats.naccept + out.stats.nreject;
        o.max_steps = opts.max_steps.saturating_sub(used).max(1);
        // The piece's steps go onto the run's own (no solution per piece to copy).
        let first = out.t.len() - 1;
        dopri::integrate_onto(&mut f, &mut out, t1, &o, events);
        if out.status != Status::Finished {
            return out;
        }
        // The next piece starts with the step this one was taking.
        if let Some(h) = out.next_step_from(first) {
            o.h0 = Some(h);
        }
        let mut y = out.y_last();
        t = t1;
        if covers == 0.0 {
            continue;
        }
        let (sr, sp) = (
            (2.0 * kicks.rotation * covers).sqrt(),
            (2.0 * kicks.position * covers).sqrt(),
        );
        kick(&mut y, sr, sp, &mut rng);
        out.t.push(t);
        out.y.push(y);
        if let Some(i) = events
            .iter_mut()
            .position(|e| e.terminal && e.eval(t, &y) <= 0.0)
        {
            out.status = Status::Terminated(i);
            return out;
        }
    }
    out
}

/// One robot's kicks across the pieces of a field that varies in time
/// (`verify::timed`), as [`integrate`] places them in one run: kick `k` stands for
/// `[k dt, (k + 1) dt]` (cut at `t_max`) and lands at its midpoint, or at `t_max`
/// when the run ends first, whatever the pieces (a switch is not a kick); the
/// random stream runs on from piece to piece, so the diffusion is the same as in
/// one integration.
#[derive(Clone, Debug)]
pub struct KickClock {
    kicks: Kicks,
    rng: Rng,
    /// Index of the next kick on the grid.
    next: u64,
    /// The time up to which kicks have stood for the diffusion.
    covered: f64,
}

impl KickClock {
    pub fn new(kicks: Kicks) -> KickClock {
        KickClock {
            rng: Rng::new(kicks.seed),
            kicks,
            next: 0,
            covered: 0.0,
        }
    }

    fn dt(&self, t_max: f64) -> f64 {
        self.kicks.interval.max(1e-12 * t_max)
    }

    /// Kick the state for the diffusion from `covered` to `until`; false if that
    /// is no time at all.
    fn kick(&mut self, until: f64, y: &mut [f64; 4]) -> bool {
        let h = (until - self.covered).max(0.0);
        if h == 0.0 {
            return false;
        }
        let (sr, sp) = (
            (2.0 * self.kicks.rotation * h).sqrt(),
            (2.0 * self.kicks.position * h).sqrt(),
        );
        y[2] += sr * self.rng.normal();
        y[0] += sp * self.rng.normal();
        y[1] += sp * self.rng.normal();
        self.covered = until;
        true
    }
}

/// [`integrate`] over one piece `[t0, t1]` of a longer run ending at `t_max`,
/// with the kicks of `clock`: on its grid, and at `t_max` for the rest.
#[allow(clippy::too_many_arguments)]
pub fn integrate_piece<F>(
    mut f: F,
    t0: f64,
    y0: [f64; 4],
    t1: f64,
    t_max: f64,
    opts: &Options,
    events: &mut [Event<'_, 4>],
    clock: &mut KickClock,
) -> Solution<4>
where
    F: FnMut(f64, &[f64; 4]) -> [f64; 4],
{
    let mut out = Solution {
        t: vec![t0],
        y: vec![y0],
        segments: Vec::new(),
        events: Vec::new(),
        status: Status::Finished,
        stats: Default::default(),
    };
    let mut t = t0;
    let mut o = opts.clone();
    let dt = clock.dt(t_max);
    while t < t1 {
        let k = clock.next as f64;
        let mid = (k + 0.5) * dt;
        // The next kick, unless the piece ends first (or a sliver before it).
        let kick_here = mid <= t1 && mid < t_max - 1e-9 * dt;
        let te = if kick_here { mid.max(t) } else { t1 };
        let used = out.stats.naccept + out.stats.nreject;
        o.max_steps = opts.max_steps.saturating_sub(used).max(1);
        let first = out.t.len() - 1;
        dopri::integrate_onto(&mut f, &mut out, te, &o, events);
        if let Some(h) = out.next_step_from(first) {
            o.h0 = Some(h);
        }
        let mut y = out.y_last();
        if out.status != Status::Finished {
            return out;
        }
        t = te;
        let at_end = te >= t_max;
        if kick_here || at_end {
            let until = if kick_here {
                clock.next += 1;
                ((k + 1.0) * dt).min(t_max)
            } else {
                t_max
            };
            if !clock.kick(until, &mut y) {
                continue;
            }
            out.t.push(t);
            out.y.push(y);
            if let Some(i) = events
                .iter_mut()
                .position(|e| e.terminal && e.eval(t, &y) <= 0.0)
            {
                out.status = Status::Terminated(i);
                return out;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::{Boxed, Uniform};
    use super::super::robot::Model;
    use super::super::simulate::{Outcome, Pose, SimOptions, simulate};
    use super::*;

    fn noisy(rotation: f64, position: f64, interval: f64, seed: u64, t_max: f64) -> SimOptions {
        SimOptions {
            t_max,
            stall_speed: None,
            record_path: false,
            noise: Some(Kicks {
                rotation,
                position,
                interval,
                seed,
            }),
            ..Default::default()
        }
    }

    const EAST: Pose = Pose {
        x: 0.0,
        y: 0.0,
        heading: 0.0,
    };

    /// Sample variance over `n` runs of `f(seed)`.
    fn variance(n: u64, f: impl Fn(u64) -> f64) -> (f64, f64) {
        let v: Vec<f64> = (0..n).map(&f).collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        (mean, var)
    }

    #[test]
    fn heading_variance_grows_as_2_dr_t() {
        // Uniform light: no deterministic turn, so the heading change is the sum of
        // the kicks; 100 s in kicks of 7 s (the last one 2 s) must give 2 D_r t.
        // n = 8000: the variance estimate's relative standard error is
        // sqrt(2 / (n - 1)) = 1.6 %, so a 5 % bound is 3.2 standard errors and a
        // D_r 10 % off (6.2 standard errors from the bound) fails it.
        let (dr, t) = (0.002, 100.0);
        for m in [Model::geodesic(2.0), Model::finite(2.0, 10.0)] {
            let (mean, var) = variance(8000, |s| {
                let tr = simulate(
                    &Uniform(1.0),
                    &m,
                    EAST,
                    &noisy(dr, 0.0, 7.0, derive_seed(s), t),
                );
                assert_eq!(tr.outcome, Outcome::Timeout);
                tr.turned
            });
            let exact = 2.0 * dr * t;
            assert!((var / exact - 1.0).abs() < 0.05, "{m:?}: {var} vs {exact}");
            // the mean's standard error is sqrt(0.4 / 8000) = 0.0071
            assert!(mean.abs() < 0.03, "{mean}");
        }
    }

    #[test]
    fn mean_square_displacement_of_a_still_robot_is_4_d_t() {
        // Speed 0: only the position kicks move it. |r|^2 / (2 D t) is chi-squared
        // with 2 degrees of freedom, so the MSD over n runs has relative standard
        // error 1/sqrt(n) = 1.1 % at n = 8000; bound 4 %.
        let (d, t) = (0.05, 100.0);
        let m = Model::geodesic(0.0);
        let n = 8000;
        let msd = (0..n)
            .map(|s| {
                let tr = simulate(
                    &Uniform(1.0),
                    &m,
                    EAST,
                    &noisy(0.0, d, 9.0, derive_seed(s), t),
                );
                tr.end.x.powi(2) + tr.end.y.powi(2)
            })
            .sum::<f64>()
            / n as f64;
        let exact = 4.0 * d * t;
        assert!((msd / exact - 1.0).abs() < 0.04, "{msd} vs {exact}");
    }

    #[test]
    fn a_kick_onto_a_wall_ends_the_run_there() {
        // A still robot 0.2 um from a wall, kicks of sd sqrt(2 * 1 * 1) = 1.4 um a
        // second: it touches the wall at a kick time, the middle of a second (it
        // cannot move between kicks), where it was kicked to.
        let boxed = Boxed {
            inner: Uniform(1.0),
            walls: [-1000.0, 0.2, -1000.0, 1000.0],
        };
        for seed in 0..20 {
            let o = noisy(0.0, 1.0, 1.0, derive_seed(seed), 1000.0);
            let tr = simulate(&boxed, &Model::geodesic(0.0), EAST, &o);
            assert_eq!(tr.outcome, Outcome::Wall, "{tr:?}");
            let k = tr.t_end - 0.5;
            assert_eq!(k, k.round(), "at a kick: {}", tr.t_end);
            assert!(tr.end.x >= 0.2, "{:?}", tr.end);
        }
    }

    #[test]
    fn kicks_stay_small_against_the_field() {
        assert_eq!(interval(10.0, 100.0, 0.0, 0.0), 10.0);
        // heading kick sd sqrt(2 * 0.01 * h) <= 0.05 -> h <= 0.125
        assert!((interval(10.0, 100.0, 0.01, 0.0) - 0.125).abs() < 1e-12);
        // position kick sd sqrt(2 * 1 * h) <= 5 um -> h <= 12.5
        assert!((interval(100.0, 100.0, 0.0, 1.0) - 12.5).abs() < 1e-12);
    }

    fn derive_seed(s: u64) -> u64 {
        super::super::rng::derive(0x5eed, &[s])
    }
}
