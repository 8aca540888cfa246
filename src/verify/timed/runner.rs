//! One robot's run through a field that changes at given times, piece by piece:
//! each piece `[t_a, t_b]` is integrated on the field shown then (a scene fixed for
//! the piece, or one that follows `t` inside it), starting from the state where the
//! last piece stopped, and the pieces' solutions are joined (`Solution::append`).
//! No step straddles a switch, so a switch costs no accuracy; the run is resumable,
//! so image robots can be advanced frame by frame, all through one frame at a time.

use ode::dopri::{self, Solution, Status};

use super::super::noise::{self, KickClock};
use super::super::robot::Model;
use super::super::scene::Scene;
use super::super::simulate::{
    LastSpeed, Outcome, PathPoint, Pose, SimOptions, Trajectory, checks, events,
    min_clearance_along,
};

/// Looks at most, per piece, for a stalled robot's light coming back.
const MAX_LOOKS: f64 = 4096.0;

/// A robot part-way through its run.
#[derive(Clone, Debug)]
pub struct Runner {
    pub start: Pose,
    /// Where the run has got to.
    pub t: f64,
    y: [f64; 4],
    sol: Solution<4>,
    /// Set once the run is over (its end, an event, a failure).
    outcome: Option<Outcome>,
    /// The step the last piece was taking, to start the next with.
    h_next: Option<f64>,
    min_clearance: Option<f64>,
    clock: Option<KickClock>,
}

impl Runner {
    pub fn new(start: Pose, opts: &SimOptions) -> Runner {
        Runner::with_capacity(start, opts, 1)
    }

    /// [`Runner::new`] with room for `points` accepted steps (the points of the
    /// path, and their dense output if kept): a run that needs no more moves no
    /// memory as it grows.
    pub fn with_capacity(start: Pose, opts: &SimOptions, points: usize) -> Runner {
        let y0 = [start.x, start.y, start.heading, 0.0];
        let mut t = Vec::with_capacity(points.max(1));
        let mut y = Vec::with_capacity(points.max(1));
        t.push(0.0);
        y.push(y0);
        let segments = if opts.ode.dense {
            Vec::with_capacity(points)
        } else {
            Vec::new()
        };
        Runner {
            start,
            t: 0.0,
            y: y0,
            sol: Solution {
                t,
                y,
                segments,
                events: Vec::new(),
                status: Status::Finished,
                stats: Default::default(),
            },
            outcome: None,
            h_next: None,
            min_clearance: None,
            clock: opts.noise.map(KickClock::new),
        }
    }

    /// Whether the run is over (nothing left to integrate).
    pub fn done(&self) -> bool {
        self.outcome.is_some()
    }

    /// Integrate from where the run is to `t1` (or its time limit, if sooner) on
    /// `field`, the field shown over that piece, fixed over it (a stalled robot
    /// waits for the piece's end: `wait_if_stalled`).
    pub fn advance<F: Scene + ?Sized>(
        &mut self,
        field: &F,
        model: &Model,
        opts: &SimOptions,
        t1: f64,
    ) {
        self.advance_watching(field, model, opts, t1, None);
    }

    /// [`Runner::advance`] on a piece whose field varies inside it: a robot that
    /// stalls watches its spot, at times `scan_s` apart (the crossing then refined
    /// by bisection), and sets off again as soon as the light there would move it
    /// (`light_returns`), rather than waiting for the piece's end. Light that comes
    /// and goes again between two looks is not seen.
    pub fn advance_watching<F: Scene + ?Sized>(
        &mut self,
        field: &F,
        model: &Model,
        opts: &SimOptions,
        t1: f64,
        scan_s: Option<f64>,
    ) {
        if self.done() {
            return;
        }
        let t_end = t1.min(opts.t_max);
        loop {
            if t_end <= self.t {
                if self.t >= opts.t_max {
                    self.outcome = Some(Outcome::Timeout);
                }
                return;
            }
            self.integrate(field, model, opts, t_end);
            if self.outcome != Some(Outcome::Stalled) {
                return;
            }
            let back = scan_s.and_then(|dt| self.light_returns(field, model, opts, t_end, dt));
            match back {
                Some(t) => {
                    self.sol.hold(t, opts.ode.dense);
                    self.t = t;
                    self.outcome = None;
                    // The steps before the stall were shrinking towards it.
                    self.h_next = None;
                }
                None => {
                    self.wait_if_stalled(t_end, opts);
                    return;
                }
            }
        }
    }

    /// The first time before `t_end` at which the stalled robot, where it stands,
    /// would move faster than the stall speed again: looked for every `dt` from
    /// now (or every [`MAX_LOOKS`]th of what is left of the piece, if longer), then
    /// bisected to the resolution of `t` (the time returned is on the moving side).
    fn light_returns<F: Scene + ?Sized>(
        &self,
        field: &F,
        model: &Model,
        opts: &SimOptions,
        t_end: f64,
        dt: f64,
    ) -> Option<f64> {
        let v = opts.stall_speed?;
        let s = [self.y[0], self.y[1], self.y[2]];
        let moving = |t: f64| {
            field.at_time(t);
            model.speed(field, &s) > v
        };
        // At most `MAX_LOOKS` looks a piece: a robot stalled for good on a long
        // piece costs no more than a few thousand evaluations of its speed.
        let dt = dt
            .max((t_end - self.t) / MAX_LOOKS)
            .max(1e-9 * self.t.abs());
        let mut dark = self.t;
        let mut k = 1.0;
        let lit = loop {
            let t = self.t + k * dt;
            if t >= t_end {
                return None;
            }
            if moving(t) {
                break t;
            }
            dark = t;
            k += 1.0;
        };
        let mut lit = lit;
        for _ in 0..80 {
            let m = 0.5 * (dark + lit);
            if m <= dark || m >= lit {
                break;
            }
            if moving(m) {
                lit = m;
            } else {
                dark = m;
            }
        }
        Some(lit)
    }

    /// One integration from where the run is to `t_end` (after `self.t`), setting
    /// the outcome if it ended early.
    fn integrate<F: Scene + ?Sized>(
        &mut self,
        field: &F,
        model: &Model,
        opts: &SimOptions,
        t_end: f64,
    ) {
        let (t0, y0) = (self.t, self.y);
        field.at_time(t0);
        let last = LastSpeed::default();
        let checks = checks(field, model, opts, [y0[0], y0[1]], &last);
        let has_walls = field.clearance([y0[0], y0[1]]).is_some();
        // A start on an event ends the run there (at t = 0 exactly as `simulate`;
        // later, a switch may put a robot in the dark: it stalls), except a stall
        // with a switch still to come: the robot waits for it (`wait_if_stalled`).
        if let Some(o) = checks.iter().find(|c| (c.1)(t0, &y0) <= 0.0).map(|c| c.0) {
            self.outcome = Some(o);
            if let Some(c) = field.clearance([y0[0], y0[1]]) {
                self.min_clearance = Some(self.min_clearance.map_or(c, |m: f64| m.min(c)));
            }
            return;
        }
        let (outcomes, mut evs) = events(checks);
        let rhs = |t: f64, y: &[f64; 4]| last.rhs(field, model, t, y);
        let mut o = opts.ode.clone();
        let used = self.sol.stats.naccept + self.sol.stats.nreject;
        o.max_steps = opts.ode.max_steps.saturating_sub(used).max(1);
        if self.h_next.is_some() {
            o.h0 = self.h_next;
        }
        // The piece's steps go straight onto the run's (no copy of each piece's).
        // (Room reserved at the run's rate before each piece saved nothing: the
        // reservation copies what the run holds, as the vectors' doubling did.)
        let first = self.sol.t.len() - 1;
        match self.clock.as_mut() {
            None => dopri::integrate_onto(rhs, &mut self.sol, t_end, &o, &mut evs),
            Some(c) => {
                let mut piece =
                    noise::integrate_piece(rhs, t0, y0, t_end, opts.t_max, &o, &mut evs, c);
                if !opts.ode.dense {
                    // Steps only: events are located either way.
                    piece.segments.clear();
                }
                self.sol.append(piece);
            }
        }
        // Next piece: the larger of the last two steps (the last one was cut to
        // end on the switch).
        if let Some(h) = self.sol.next_step_from(first).filter(|&h| h > 0.0) {
            self.h_next = Some(h);
        }
        if has_walls && let Some(c) = min_clearance_along(field, &self.sol.y[first..]) {
            self.min_clearance = Some(self.min_clearance.map_or(c, |m: f64| m.min(c)));
        }
        let status = self.sol.status;
        self.t = self.sol.t_last();
        self.y = self.sol.y_last();
        self.outcome = match status {
            Status::Finished if self.t >= opts.t_max => Some(Outcome::Timeout),
            Status::Finished => None,
            Status::Terminated(i) => Some(outcomes[i]),
            s => Some(Outcome::Failed(s)),
        };
    }

    /// A robot that stalled (in the dark) before the end of a piece that is not its
    /// last waits where it is until the piece ends: the field may light up at the
    /// switch, as a static field never would. Its outcome is `stalled` only if it
    /// is still dark on the last piece. (On a piece that varies inside,
    /// [`Runner::advance_watching`] looks for the light's return first.)
    fn wait_if_stalled(&mut self, t_end: f64, opts: &SimOptions) {
        if self.outcome != Some(Outcome::Stalled) || t_end >= opts.t_max {
            return;
        }
        self.sol.hold(t_end, opts.ode.dense);
        self.t = t_end;
        self.outcome = None;
    }

    /// The trajectory, once the run is over (or wherever it got to: a run that
    /// is not over counts as timed out there).
    pub fn finish(self, opts: &SimOptions) -> Trajectory {
        let outcome = self.outcome.unwrap_or(Outcome::Timeout);
        let mut sol = self.sol;
        let last = sol.y_last();
        let path = if opts.record_path {
            // The steps become the path, collected in place (a state is a path
            // point's size): no second copy of a run's points is ever allocated;
            // the solution keeps the ends, all its sampling reads besides the
            // segments.
            let (t, y) = sol.take_steps();
            y.into_iter()
                .zip(t)
                .map(|(y, t)| PathPoint {
                    t,
                    x: y[0],
                    y: y[1],
                    heading: y[2],
                })
                .collect()
        } else {
            Vec::new()
        };
        Trajectory {
            outcome,
            t_end: sol.t_last(),
            end: Pose {
                x: last[0],
                y: last[1],
                heading: last[2],
            },
            turned: last[2] - self.start.heading,
            path_length: last[3],
            min_clearance: self.min_clearance,
            path,
            nfev: sol.stats.nfev,
            steps: sol.stats.naccept,
            solution: opts.ode.dense.then_some(sol),
            measured: Default::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::fixtures::Uniform;
    use super::super::super::noise::Kicks;
    use super::super::super::rng::derive;
    use super::*;

    #[test]
    fn kicks_across_switches_diffuse_as_one_run() {
        // Uniform light, pieces cut at switches off the kick grid (7 s): the heading
        // change is the sum of the kicks, variance 2 D_r t whatever the cuts. n =
        // 3000: relative standard error of the variance sqrt(2 / 2999) = 2.6 %;
        // bound 9 % (3.5 standard errors; a D_r 15 % off fails it).
        let (dr, t_max) = (0.002, 100.0);
        let cuts = [13.7, 40.1, 77.7, t_max];
        let run = |seed: u64| {
            let o = SimOptions {
                t_max,
                stall_speed: None,
                record_path: false,
                noise: Some(Kicks {
                    rotation: dr,
                    position: 0.0,
                    interval: 7.0,
                    seed: derive(0x7e57, &[seed]),
                }),
                ..Default::default()
            };
            let start = Pose {
                x: 0.0,
                y: 0.0,
                heading: 0.0,
            };
            let mut r = Runner::new(start, &o);
            for &c in &cuts {
                r.advance(&Uniform(1.0), &Model::geodesic(2.0), &o, c);
            }
            assert!(r.done());
            r.finish(&o)
        };
        let n = 3000;
        let turned: Vec<f64> = (0..n).map(|s| run(s).turned).collect();
        let mean = turned.iter().sum::<f64>() / n as f64;
        let var = turned.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let exact = 2.0 * dr * t_max;
        assert!((var / exact - 1.0).abs() < 0.09, "{var} vs {exact}");
        // The same stream gives the same run.
        let (a, b) = (run(7), run(7));
        assert_eq!((a.end, a.t_end), (b.end, b.t_end));
        assert_eq!(a.outcome, Outcome::Timeout);
        assert!((a.t_end - t_max).abs() < 1e-12);
    }

    #[test]
    fn one_piece_kicks_as_a_static_run() {
        // Without a switch the timed run is the static one bit for bit: the kicks at
        // the same times (the middle of each interval, the last cut at t_max), the
        // same draws, the same pieces between them.
        let o = SimOptions {
            t_max: 100.0,
            stall_speed: None,
            record_path: false,
            noise: Some(Kicks {
                rotation: 0.002,
                position: 0.05,
                interval: 7.0,
                seed: derive(0x7e57, &[3]),
            }),
            ..Default::default()
        };
        let start = Pose {
            x: 0.0,
            y: 0.0,
            heading: 0.3,
        };
        let field = super::super::super::fixtures::LinearRamp {
            i0: 1.0,
            g: [0.001, 0.002],
        };
        let m = Model::finite(2.0, 5.0);
        let mut r = Runner::new(start, &o);
        r.advance(&field, &m, &o, o.t_max);
        let timed = r.finish(&o);
        let fixed = super::super::super::simulate::simulate(&field, &m, start, &o);
        assert_eq!((timed.end, timed.t_end), (fixed.end, fixed.t_end));
        assert_eq!(timed.path_length, fixed.path_length);
    }
}
