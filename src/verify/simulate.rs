//! Run one robot through a field: integrator + events -> outcome.
//!
//! The integrated state is `[x, y, theta, s]`: the model's three plus the
//! path length `s' = speed`, a quadrature the integrator's error control
//! covers at no extra field evaluations (chord sums would be O(h^2) short on
//! curved paths).

use std::cell::Cell;

use super::robot::Model;
use super::scene::Scene;
use ode::dopri::{self, Solution, Status};
use ode::events::{Direction, Event};

pub use crate::geometry::Pose;

/// Axis-aligned box `[x0, x1] x [y0, y1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    pub p: [f64; 2],
    /// Arrived when the robot's centre is within this distance.
    pub radius: f64,
}

#[derive(Clone, Debug)]
pub struct SimOptions {
    pub t_max: f64,
    pub target: Option<Target>,
    pub frame: Option<Frame>,
    /// Stalled when the speed falls below this (µm/s); `None`: never.
    pub stall_speed: Option<f64>,
    /// Record every accepted step in `Trajectory::path`.
    pub record_path: bool,
    pub ode: dopri::Options,
    /// Diffusion: Gaussian kicks between deterministic pieces (`noise.rs`);
    /// `None`: the deterministic integration alone.
    pub noise: Option<super::noise::Kicks>,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            t_max: 100.0,
            target: None,
            frame: None,
            stall_speed: Some(1e-6),
            record_path: true,
            noise: None,
            ode: dopri::Options {
                // Only events need the interpolant; they are located either way.
                dense: false,
                ..Default::default()
            },
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Arrived,
    /// The field's clearance fell to the robot's half-width (0 for the
    /// geodesic model): the body, not only the centre, touches the wall.
    Wall,
    LeftFrame,
    /// Crossed an open side (`exit`) of its region.
    Exited,
    Stalled,
    Timeout,
    /// The integrator gave up (step limit, or step size underflow at a singularity).
    Failed(Status),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub heading: f64,
}

#[derive(Clone, Debug)]
pub struct Trajectory {
    pub outcome: Outcome,
    pub t_end: f64,
    pub end: Pose,
    /// Unwrapped heading change `theta(t_end) - theta(0)`, rad (signed, CCW +).
    pub turned: f64,
    pub path_length: f64,
    /// Minimum of `field.clearance` of the centre along the path, resolved
    /// within steps to [`CLEARANCE_TOL`] (`min_clearance_along`); `None`
    /// without walls.
    pub min_clearance: Option<f64>,
    /// Every accepted step; after [`super::measure::compact`] (long runs) at most
    /// `measure::MAX_PATH_POINTS` points about a pixel apart, pieces separated by
    /// `measure::BREAK` (NaN) points.
    pub path: Vec<PathPoint>,
    /// Right-hand-side evaluations (each is 1 gradient or 2 intensity lookups).
    pub nfev: usize,
    pub steps: usize,
    /// The integrator's solution (state `[x, y, theta, s]`) when
    /// `opts.ode.dense` is set, for sampling the path at arbitrary times.
    pub solution: Option<Solution<4>>,
    /// What was measured before the trajectory was compacted.
    pub measured: super::measure::Measured,
}

impl Trajectory {
    /// Pose at time `t` (clamped to `[0, t_end]`) from the dense output;
    /// `None` unless simulated with `opts.ode.dense = true`.
    pub fn sample(&self, t: f64) -> Option<Pose> {
        let s = self.solution.as_ref()?;
        let y = s.sample(t);
        Some(Pose {
            x: y[0],
            y: y[1],
            heading: y[2],
        })
    }
}

/// The geometric events (wall, frame, exit, target) are distances of the centre,
/// which change no faster than the path length `s` (state component 3): declared
/// Lipschitz in it, a grazing contact inside a step of any length is found
/// (`ode::events`). The constant is 1 plus a margin for the dense output's error
/// (the interpolated position and path length agree to the local error, far below
/// 1 % of a step).
pub const EVENT_LIPSCHITZ: f64 = 1.01;

/// Resolution of the reported minimum clearance (µm): sub-intervals of a step are
/// not split below this path length, so the true minimum along the step curve is
/// within half of it of the one reported (clearance is 1-Lipschitz in path length).
pub const CLEARANCE_TOL: f64 = 0.5;

/// Minimum clearance of the centre along the whole path, not only at step ends:
/// steps are long (walls are Lipschitz events, not a step cap), so a bend can dip
/// closer to a wall between two accepted points. Inside a step the centre follows
/// the cubic Hermite curve in path length through its ends, tangent to the
/// headings (a robot drives along its heading); clearance changes no faster than
/// path length, so a sub-interval whose ends' values `g0, g1` over length `ds`
/// give `(g0 + g1 - ds) / 2` above the best found cannot hold a lower point and is
/// not looked into; none is split below [`CLEARANCE_TOL`]. Only steps near the
/// minimum are split.
pub(crate) fn min_clearance_along<F: Scene + ?Sized>(field: &F, ys: &[[f64; 4]]) -> Option<f64> {
    let g = |p: [f64; 2]| field.clearance(p).unwrap_or(f64::INFINITY);
    let ends: Vec<f64> = ys.iter().map(|y| g([y[0], y[1]])).collect();
    let mut best = ends.iter().copied().fold(f64::INFINITY, f64::min);
    if !best.is_finite() {
        return None;
    }
    for (k, w) in ys.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let ds = b[3] - a[3];
        if ds.is_nan()
            || ds <= CLEARANCE_TOL
            || 0.5 * (ends[k] + ends[k + 1] - EVENT_LIPSCHITZ * ds) >= best
        {
            continue;
        }
        let (ta, tb) = (a[2].sin_cos(), b[2].sin_cos());
        // Hermite basis in u = (s - s_a) / ds.
        let at = |u: f64| {
            let (u2, u3) = (u * u, u * u * u);
            let (h00, h10, h01, h11) = (
                2.0 * u3 - 3.0 * u2 + 1.0,
                u3 - 2.0 * u2 + u,
                -2.0 * u3 + 3.0 * u2,
                u3 - u2,
            );
            [
                h00 * a[0] + h10 * ds * ta.1 + h01 * b[0] + h11 * ds * tb.1,
                h00 * a[1] + h10 * ds * ta.0 + h01 * b[1] + h11 * ds * tb.0,
            ]
        };
        let mut stack = vec![(0.0, 1.0, ends[k], ends[k + 1])];
        while let Some((u0, u1, g0, g1)) = stack.pop() {
            let len = ds * (u1 - u0);
            if len <= CLEARANCE_TOL || 0.5 * (g0 + g1 - EVENT_LIPSCHITZ * len) >= best {
                continue;
            }
            let um = 0.5 * (u0 + u1);
            let gm = g(at(um));
            best = best.min(gm);
            stack.push((u0, um, g0, gm));
            stack.push((um, u1, gm, g1));
        }
    }
    Some(best)
}

/// The speed the right-hand side computed last, keyed by its `(t, x, y, theta)`
/// bits. The stall event is asked where a step ended, where the integrator's last
/// stage (FSAL) has just evaluated the right-hand side: it reads the speed here
/// instead of looking the light up again (a third of the image robots' lookups),
/// the same number, so the same comparisons. (Not read from the stage's
/// derivative: `s' = hypot(x', y')` is the speed only to rounding.)
#[derive(Default)]
pub(crate) struct LastSpeed(Cell<Option<([u64; 4], f64)>>);

impl LastSpeed {
    fn key(t: f64, y: &[f64; 4]) -> [u64; 4] {
        [t.to_bits(), y[0].to_bits(), y[1].to_bits(), y[2].to_bits()]
    }

    /// The integrated right-hand side `[x', y', theta', s']` at `(t, y)`, keeping
    /// the speed.
    pub(crate) fn rhs<F: Scene + ?Sized>(
        &self,
        field: &F,
        model: &Model,
        t: f64,
        y: &[f64; 4],
    ) -> [f64; 4] {
        field.at_time(t);
        let (d, v) = model.rhs_speed(field, &[y[0], y[1], y[2]]);
        self.0.set(v.map(|v| (Self::key(t, y), v)));
        [d[0], d[1], d[2], d[0].hypot(d[1])]
    }

    /// The robot's speed at `(t, y)`: kept from the right-hand side if it was
    /// evaluated there last, looked up otherwise.
    pub(crate) fn speed<F: Scene + ?Sized>(
        &self,
        field: &F,
        model: &Model,
        t: f64,
        y: &[f64; 4],
    ) -> f64 {
        if let Some((k, v)) = self.0.get()
            && k == Self::key(t, y)
        {
            return v;
        }
        field.at_time(t);
        model.speed(field, &[y[0], y[1], y[2]])
    }
}

/// A terminal check of a run: its outcome, `g(t, y)` (the run ends where it falls
/// to 0), and whether it is a distance (Lipschitz in the path length).
pub(crate) type Check<'a> = (Outcome, Box<dyn Fn(f64, &[f64; 4]) -> f64 + 'a>, bool);

/// The terminal events of a robot on `field`, in priority order for a start
/// already on them: wall, frame, exit, target, stall.
pub(crate) fn checks<'a, F: Scene + ?Sized>(
    field: &'a F,
    model: &'a Model,
    opts: &SimOptions,
    p0: [f64; 2],
    last: &'a LastSpeed,
) -> Vec<Check<'a>> {
    let has_walls = field.clearance(p0).is_some();
    let mut checks: Vec<Check<'a>> = Vec::with_capacity(4);
    if has_walls {
        let margin = model.half_width();
        checks.push((
            Outcome::Wall,
            Box::new(move |_, y| {
                field
                    .clearance([y[0], y[1]])
                    .map_or(f64::INFINITY, |c| c - margin)
            }),
            true,
        ));
    }
    if let Some(b) = opts.frame {
        checks.push((
            Outcome::LeftFrame,
            Box::new(move |_, y| {
                (y[0] - b.x0)
                    .min(b.x1 - y[0])
                    .min(y[1] - b.y0)
                    .min(b.y1 - y[1])
            }),
            true,
        ));
    }
    if field.inside(p0).is_some() {
        checks.push((
            Outcome::Exited,
            Box::new(move |_, y| field.inside([y[0], y[1]]).unwrap_or(f64::INFINITY)),
            true,
        ));
    }
    if let Some(t) = opts.target {
        checks.push((
            Outcome::Arrived,
            Box::new(move |_, y| (y[0] - t.p[0]).hypot(y[1] - t.p[1]) - t.radius),
            true,
        ));
    }
    if let Some(v) = opts.stall_speed {
        // speed is smooth and the step control follows it: no interior samples
        checks.push((
            Outcome::Stalled,
            Box::new(move |t, y| last.speed(field, model, t, y) - v),
            false,
        ));
    }
    checks
}

/// The integrator's events for `checks` (their outcomes, in the same order).
pub(crate) fn events(checks: Vec<Check<'_>>) -> (Vec<Outcome>, Vec<Event<'_, 4>>) {
    let outcomes: Vec<Outcome> = checks.iter().map(|c| c.0).collect();
    let events = checks
        .into_iter()
        .map(|(_, g, distance)| {
            let e = Event::new(g, Direction::Falling, true);
            if distance {
                e.with_lipschitz(3, EVENT_LIPSCHITZ)
            } else {
                e
            }
        })
        .collect();
    (outcomes, events)
}

pub fn simulate<F: Scene + ?Sized>(
    field: &F,
    model: &Model,
    start: Pose,
    opts: &SimOptions,
) -> Trajectory {
    let p0 = [start.x, start.y];
    let y0 = [start.x, start.y, start.heading, 0.0];
    let has_walls = field.clearance(p0).is_some();
    let last = LastSpeed::default();
    let checks = checks(field, model, opts, p0, &last);
    let immediate = checks.iter().find(|c| (c.1)(0.0, &y0) <= 0.0).map(|c| c.0);

    let (sol_t, sol_y, outcome, nfev, steps, solution) = if let Some(o) = immediate {
        (vec![0.0], vec![y0], o, 0, 0, None)
    } else {
        let (outcomes, mut events) = events(checks);
        let rhs = |t: f64, y: &[f64; 4]| last.rhs(field, model, t, y);
        let mut sol = match &opts.noise {
            None => dopri::integrate(rhs, 0.0, y0, opts.t_max, &opts.ode, &mut events),
            Some(k) => super::noise::integrate(rhs, y0, opts.t_max, &opts.ode, &mut events, k),
        };
        let outcome = match sol.status {
            Status::Finished => Outcome::Timeout,
            Status::Terminated(i) => outcomes[i],
            s => Outcome::Failed(s),
        };
        let (nfev, steps) = (sol.stats.nfev, sol.stats.naccept);
        if opts.ode.dense {
            // The steps stay in the solution (no copies): read them from there below.
            sol.segments.shrink_to_fit();
            sol.t.shrink_to_fit();
            sol.y.shrink_to_fit();
            (Vec::new(), Vec::new(), outcome, nfev, steps, Some(sol))
        } else {
            (sol.t, sol.y, outcome, nfev, steps, None)
        }
    };
    let (sol_t, sol_y) = match &solution {
        Some(s) => (&s.t, &s.y),
        None => (&sol_t, &sol_y),
    };

    let last = *sol_y.last().unwrap();
    let min_clearance = if has_walls {
        min_clearance_along(field, sol_y)
    } else {
        None
    };
    let path = if opts.record_path {
        sol_t
            .iter()
            .zip(sol_y)
            .map(|(&t, y)| PathPoint {
                t,
                x: y[0],
                y: y[1],
                heading: y[2],
            })
            .collect()
    } else {
        Vec::new()
    };
    let t_end = *sol_t.last().unwrap();
    Trajectory {
        outcome,
        t_end,
        end: Pose {
            x: last[0],
            y: last[1],
            heading: last[2],
        },
        turned: last[2] - start.heading,
        path_length: last[3],
        min_clearance,
        path,
        nfev,
        steps,
        solution,
        measured: Default::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::{Boxed, LinearRamp, Pillar, Uniform};
    use super::*;

    fn opts(t_max: f64) -> SimOptions {
        SimOptions {
            t_max,
            ..Default::default()
        }
    }

    #[test]
    fn straight_line_outcomes() {
        let m = Model::geodesic(2.0);
        let east = Pose {
            x: 0.0,
            y: 0.0,
            heading: 0.0,
        };
        // Timeout: uniform I = 1.5 -> speed 3, length 3 t
        let tr = simulate(&Uniform(1.5), &m, east, &opts(10.0));
        assert_eq!(tr.outcome, Outcome::Timeout);
        assert!((tr.end.x - 30.0).abs() < 1e-9 && (tr.path_length - 30.0).abs() < 1e-9);
        assert_eq!(tr.turned, 0.0);
        // Every accepted step on the line x = 3 t, y = 0.
        assert!(tr.path.len() >= 2, "{} points", tr.path.len());
        for q in &tr.path {
            assert!((q.x - 3.0 * q.t).abs() < 1e-9 && q.y == 0.0, "{q:?}");
        }
        assert_eq!(tr.path.last().unwrap().t, 10.0);
        assert!(tr.sample(1.0).is_none());
        let mut o = opts(10.0);
        o.ode.dense = true;
        let tr = simulate(&Uniform(1.5), &m, east, &o);
        let q = tr.sample(1.0).unwrap();
        assert!((q.x - 3.0).abs() < 1e-9 && q.y == 0.0);
        assert!((tr.sample(99.0).unwrap().x - 30.0).abs() < 1e-9);

        // LeftFrame at x1 = 12 -> t = 4
        let mut o = opts(10.0);
        o.frame = Some(Frame {
            x0: -1.0,
            x1: 12.0,
            y0: -1.0,
            y1: 1.0,
        });
        let tr = simulate(&Uniform(1.5), &m, east, &o);
        assert_eq!(tr.outcome, Outcome::LeftFrame);
        assert!((tr.t_end - 4.0).abs() < 1e-11 && (tr.end.x - 12.0).abs() < 1e-10);

        // Arrived within 0.5 of (9, 0) -> x = 8.5, t = 8.5/3
        // (uniform light allows arbitrarily long steps: bound them to be sure
        // the robot cannot jump over the target disk)
        let mut o = opts(10.0);
        o.ode.max_step = 0.1;
        o.target = Some(Target {
            p: [9.0, 0.0],
            radius: 0.5,
        });
        let tr = simulate(&Uniform(1.5), &m, east, &o);
        assert_eq!(tr.outcome, Outcome::Arrived);
        assert!((tr.t_end - 8.5 / 3.0).abs() < 1e-11);

        // Wall at x = 7: geodesic robot stops at clearance 0, finite one at its half-width
        let boxed = Boxed {
            inner: Uniform(1.5),
            walls: [-10.0, 7.0, -10.0, 10.0],
        };
        let tr = simulate(&boxed, &m, east, &opts(10.0));
        assert_eq!(tr.outcome, Outcome::Wall);
        assert!((tr.t_end - 7.0 / 3.0).abs() < 1e-11 && tr.min_clearance.unwrap().abs() < 1e-10);
        let tr = simulate(&boxed, &Model::finite(2.0, 0.5), east, &opts(10.0));
        assert_eq!(tr.outcome, Outcome::Wall);
        assert!((tr.t_end - 6.5 / 3.0).abs() < 1e-11, "{}", tr.t_end);
        assert!((tr.min_clearance.unwrap() - 0.5).abs() < 1e-10);

        // Immediate: starts outside the frame
        let mut o = opts(10.0);
        o.frame = Some(Frame {
            x0: 1.0,
            x1: 12.0,
            y0: -1.0,
            y1: 1.0,
        });
        let tr = simulate(&Uniform(1.5), &m, east, &o);
        assert_eq!(
            (tr.outcome, tr.t_end, tr.nfev),
            (Outcome::LeftFrame, 0.0, 0)
        );
    }

    #[test]
    fn a_graze_inside_one_long_step_is_a_wall_contact() {
        // Uniform light, heading east along y = 0 at speed 1 in one 100 s step; a
        // pillar of radius 1 at (50, 1.3): the body (half-width 0.5) touches it
        // only around x = 50, where the centre comes within 1.5 of the pillar's
        // centre, first at x = 50 - sqrt(1.5^2 - 1.3^2). The step's ends (and any
        // evenly spaced handful of points) are far from it.
        let m = Model::finite(1.0, 0.5);
        let east = Pose {
            x: 0.0,
            y: 0.0,
            heading: 0.0,
        };
        let mut o = opts(100.0);
        o.ode.fixed_step = Some(100.0);
        let pillar = |cy: f64| Pillar {
            inner: Uniform(1.0),
            centre: [50.0, cy],
            radius: 1.0,
        };
        let tr = simulate(&pillar(1.3), &m, east, &o);
        assert_eq!((tr.outcome, tr.steps), (Outcome::Wall, 1));
        let exact = 50.0 - (1.5f64.powi(2) - 1.3f64.powi(2)).sqrt();
        assert!((tr.t_end - exact).abs() < 1e-9, "{} vs {exact}", tr.t_end);
        // Missing it by 1 nm in 100 um: no contact.
        let tr = simulate(&pillar(1.5 + 1e-3), &m, east, &o);
        assert_eq!(tr.outcome, Outcome::Timeout);
    }

    #[test]
    fn min_clearance_is_resolved_inside_a_long_step() {
        // One 1000 s step east along y = 0 past a pillar of radius 10 at (500, 18):
        // the centre's clearance is 8 at x = 500 and about 490 at the step's ends.
        let m = Model::finite(1.0, 0.5);
        let east = Pose {
            x: 0.0,
            y: 0.0,
            heading: 0.0,
        };
        let mut o = opts(1000.0);
        o.ode.fixed_step = Some(1000.0);
        let pillar = Pillar {
            inner: Uniform(1.0),
            centre: [500.0, 18.0],
            radius: 10.0,
        };
        let tr = simulate(&pillar, &m, east, &o);
        assert_eq!((tr.outcome, tr.steps), (Outcome::Timeout, 1));
        let c = tr.min_clearance.unwrap();
        assert!((8.0 - 1e-9..=8.0 + 0.5 * CLEARANCE_TOL).contains(&c), "{c}");
    }

    #[test]
    fn stalls_on_a_dimming_ramp() {
        // I = 1 - x/L heading +x: x' = k (1 - x/L), speed k e^{-k t / L},
        // below v at t = (L/k) ln(k / v).
        let (k, l, v) = (2.0, 10.0, 1e-3);
        let f = LinearRamp {
            i0: 1.0,
            g: [-1.0 / l, 0.0],
        };
        let mut o = opts(1e3);
        o.ode.rtol = 1e-12;
        o.ode.atol = 1e-14;
        o.stall_speed = Some(v);
        for m in [Model::geodesic(k), Model::finite(k, 0.3)] {
            let tr = simulate(
                &f,
                &m,
                Pose {
                    x: 0.0,
                    y: 0.0,
                    heading: 0.0,
                },
                &o,
            );
            assert_eq!(tr.outcome, Outcome::Stalled);
            let exact = l / k * (k / v).ln();
            assert!(
                (tr.t_end - exact).abs() < 1e-7 * exact,
                "{} vs {exact}",
                tr.t_end
            );
            assert!((tr.path_length - tr.end.x).abs() < 1e-9);
        }
    }

    #[test]
    fn minimum_turning_radius_is_respected() {
        // A steep side gradient would turn the robot on a tight circle.
        let f = LinearRamp {
            i0: 10.0,
            g: [0.0, 1.0],
        };
        let rho = 30.0;
        let m = Model::geodesic(1.0).with_rho_min(rho);
        let tr = simulate(
            &f,
            &m,
            Pose {
                x: 0.0,
                y: 0.0,
                heading: 0.0,
            },
            &opts(2.0),
        );
        assert_eq!(tr.outcome, Outcome::Timeout);
        // clamped the whole way: |turned| = path_length / rho exactly
        assert!(
            (tr.turned.abs() - tr.path_length / rho).abs() < 1e-8,
            "{tr:?}"
        );
        let free = simulate(
            &f,
            &Model::geodesic(1.0),
            Pose {
                x: 0.0,
                y: 0.0,
                heading: 0.0,
            },
            &opts(2.0),
        );
        assert!(free.turned.abs() > 2.0 * tr.turned.abs());
    }
}
