//! One robot through a volume on Dormand–Prince, to the end of its time or
//! until it leaves the box; what its expectations ask is measured on the dense
//! output.

use ode::dopri::{self, Status};
use ode::events::{Direction, Event};

use super::population::kick3;
use super::robot::{Model3, unit};
use super::scene::Scene3;
use crate::resolve::volume::Start3;
use crate::verify::noise::{self, Kicks};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome3 {
    /// Ran for its whole time.
    Timeout,
    /// Crossed a face of the box.
    LeftVolume,
    /// Came within the arrival distance of the block's first `arrive` target
    /// (the simulation stops there, as in a field).
    Arrived,
    /// The integrator gave up (step limit, or a singular field).
    Failed(Status),
}

#[derive(Clone, Debug)]
pub struct Trajectory3 {
    /// Points of the path, `(t, position)`: interpolated points at least a
    /// 2000th of the box apart, and the end.
    pub path: Vec<(f64, [f64; 3])>,
    pub end: Start3,
    pub t_end: f64,
    pub outcome: Outcome3,
    /// Closest approach to each queried target, µm.
    pub closest: Vec<f64>,
    /// For each queried `away`: the closest return to the start after first
    /// going farther than it (`None`: never went that far).
    pub returns: Vec<Option<f64>>,
    /// The farthest it got from its start, µm (over the finite points).
    pub farthest: f64,
}

/// Points of the interpolant checked per step for closest approaches.
const PER_STEP: usize = 32;

#[inline]
fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

#[inline]
fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    dist2(a, b).sqrt()
}

/// Simulate `start` for `t_max` seconds, stopping if it leaves the box or comes
/// within `stop.1` of the point `stop.0`; `targets` and `aways` are what the
/// expectations will ask (closest approaches, returns to the start).
#[allow(clippy::too_many_arguments)]
pub fn simulate3<S: Scene3 + ?Sized>(
    model: &Model3,
    field: &S,
    start: Start3,
    t_max: f64,
    ode_opts: &dopri::Options,
    stop: Option<([f64; 3], f64)>,
    targets: &[[f64; 3]],
    aways: &[f64],
) -> Trajectory3 {
    simulate3_noisy(
        model, field, start, t_max, ode_opts, stop, targets, aways, None,
    )
}

/// [`simulate3`] with rotational and translational diffusion (`kicks`), as a
/// field's robots get it: deterministic Dormand–Prince pieces between kicks
/// (`noise::integrate_with`, the heading kicked on the sphere by
/// [`kick3`]). Without kicks the integration is [`simulate3`]'s, bit for bit.
#[allow(clippy::too_many_arguments)]
pub fn simulate3_noisy<S: Scene3 + ?Sized>(
    model: &Model3,
    field: &S,
    start: Start3,
    t_max: f64,
    ode_opts: &dopri::Options,
    stop: Option<([f64; 3], f64)>,
    targets: &[[f64; 3]],
    aways: &[f64],
    kicks: Option<&Kicks>,
) -> Trajectory3 {
    let y0 = Model3::state(start.pos, unit(start.heading));
    let ext = field.extent_um();
    let inside = move |y: &[f64; 9]| {
        (0..3)
            .map(|i| (y[i] - ext[i][0]).min(ext[i][1] - y[i]))
            .fold(f64::INFINITY, f64::min)
    };
    let (goal, within) = stop.unwrap_or(([f64::NAN; 3], 0.0));
    let mut events = [
        Event::new(move |_, y: &[f64; 9]| inside(y), Direction::Falling, true),
        // Crossings within a step are caught on interior points of the interpolant.
        Event::new(
            move |_, y: &[f64; 9]| {
                if goal[0].is_nan() {
                    1.0
                } else {
                    dist([y[0], y[1], y[2]], goal) - within
                }
            },
            Direction::Falling,
            true,
        )
        .with_samples(8),
    ];
    let mut opts = ode_opts.clone();
    opts.dense = true;
    let rhs = |_: f64, y: &[f64; 9]| model.rhs(field, y);
    let sol = match kicks {
        None => dopri::integrate(rhs, 0.0, y0, t_max, &opts, &mut events),
        Some(k) => noise::integrate_with(rhs, y0, t_max, &opts, &mut events, k, kick3),
    };
    let outcome = match sol.status {
        Status::Finished => Outcome3::Timeout,
        Status::Terminated(0) => Outcome3::LeftVolume,
        Status::Terminated(_) => Outcome3::Arrived,
        s => Outcome3::Failed(s),
    };
    // What the expectations ask is measured on every interpolated point; the
    // path kept (for the picture) only where it moved a 2000th of the box's
    // longest side from the last point kept.
    let keep = (0..3).map(|i| ext[i][1] - ext[i][0]).fold(0.0, f64::max) / 2000.0;
    let keep2 = keep * keep;
    let mut path: Vec<(f64, [f64; 3])> = Vec::new();
    // Squared distances, rooted at the end (the root is monotone, so the least
    // root is the root of the least square, to the bit).
    let mut closest2 = vec![f64::INFINITY; targets.len()];
    // Per `away`: the closest return after first going farther (None: not yet).
    let mut returns2: Vec<Option<f64>> = vec![None; aways.len()];
    let mut far2 = 0.0f64;
    let mut visit = |t: f64, p: [f64; 3], last: bool| {
        for (c, &q) in closest2.iter_mut().zip(targets) {
            *c = c.min(dist2(p, q));
        }
        let d2 = dist2(p, start.pos);
        far2 = far2.max(d2);
        for (r, &away) in returns2.iter_mut().zip(aways) {
            match r {
                Some(best) => *best = best.min(d2),
                None if d2.sqrt() > away => *r = Some(d2),
                None => {}
            }
        }
        if last || path.last().is_none_or(|&(_, q)| dist2(p, q) >= keep2) {
            path.push((t, p));
        }
    };
    let t_last = sol.t_last();
    for seg in &sol.segments {
        for j in 0..PER_STEP {
            let t = seg.t0 + seg.h * j as f64 / PER_STEP as f64;
            // The last step runs past a terminal event: not the robot's path.
            if t >= t_last {
                break;
            }
            let y = seg.eval(t);
            visit(t, [y[0], y[1], y[2]], false);
        }
    }
    let y = sol.y_last();
    visit(t_last, [y[0], y[1], y[2]], true);
    let closest = closest2.into_iter().map(f64::sqrt).collect();
    let returns = returns2.into_iter().map(|r| r.map(f64::sqrt)).collect();
    Trajectory3 {
        path,
        end: Start3 {
            pos: [y[0], y[1], y[2]],
            heading: unit([y[3], y[4], y[5]]),
        },
        t_end: sol.t_last(),
        outcome,
        closest,
        returns,
        farthest: far2.sqrt(),
    }
}
