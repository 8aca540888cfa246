//! One robot through a volume on Dormand–Prince, to the end of its time or
//! until it leaves the box; what its expectations ask is measured on the dense
//! output.

use std::cell::RefCell;

use ode::dopri::{self, Solution, Status};
use ode::events::{Direction, Event};

use super::measure::{Queries, measure};
use super::population::kick3;
use super::robot::{Model3, parts};
use super::scene::Scene3;
use super::voxels::VoxelReader;
use crate::resolve::volume::{Start3, Vec3};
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
    pub path: Vec<(f64, Vec3)>,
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
    /// When asked: the period of its heading's oscillation, s ([`heading_period`]).
    pub period: Option<f64>,
    /// The integrator's counts: steps accepted and rejected, evaluations.
    pub stats: dopri::Stats,
}

thread_local! {
    /// A finished run's vectors (steps, dense output), cleared and refilled by the
    /// next run on this thread: their room grows once per thread, not per robot
    /// (the slices' robots take five times the steps the estimate below allows).
    static SPARE: RefCell<Option<Solution<9>>> = const { RefCell::new(None) };
}

/// Runs of more steps than this give their vectors back (a spare of this many
/// segments holds about 6 MB).
const SPARE_STEPS: usize = 16384;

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
    stop: Option<(Vec3, f64)>,
    targets: &[Vec3],
    aways: &[f64],
) -> Trajectory3 {
    let q = Queries3 {
        stop,
        targets: targets.to_vec(),
        aways: aways.to_vec(),
        ..Default::default()
    };
    simulate3_with(model, field, start, t_max, ode_opts, &q, None)
}

/// What a block's expectations ask of a robot's run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Queries3 {
    /// Stop within `.1` of the point `.0` (the block's first `arrive`).
    pub stop: Option<(Vec3, f64)>,
    /// Closest approaches to these points.
    pub targets: Vec<Vec3>,
    /// Closest returns to the start after first going farther than these.
    pub aways: Vec<f64>,
    /// The period of the heading's oscillation ([`heading_period`]).
    pub period: bool,
    /// The run is not drawn (a sampled robot): keep no path (only its end).
    pub skip_path: bool,
}

/// [`simulate3`] for `q`, with rotational and translational diffusion (`kicks`)
/// as a field's robots get it: deterministic Dormand–Prince pieces between kicks
/// (`noise::integrate_with`, the heading kicked on the sphere by [`kick3`]).
/// Without kicks the integration is [`simulate3`]'s, bit for bit.
pub fn simulate3_with<S: Scene3 + ?Sized>(
    model: &Model3,
    field: &S,
    start: Start3,
    t_max: f64,
    ode_opts: &dopri::Options,
    q: &Queries3,
    kicks: Option<&Kicks>,
) -> Trajectory3 {
    let (stop, targets, aways) = (q.stop, q.targets.as_slice(), q.aways.as_slice());
    let y0 = Model3::state(start.pos, start.heading.normalize());
    let ext = field.extent_um();
    let inside = move |y: &[f64; 9]| {
        (0..3)
            .map(|i| (y[i] - ext[i][0]).min(ext[i][1] - y[i]))
            .fold(f64::INFINITY, f64::min)
    };
    let mut events = vec![Event::new(
        move |_, y: &[f64; 9]| inside(y),
        Direction::Falling,
        true,
    )];
    // Without a stop there is no second event (one that never fires would still
    // cost its interior points at every step).
    if let Some((goal, within)) = stop {
        // Crossings within a step are caught on interior points of the interpolant.
        events.push(
            Event::new(
                move |_, y: &[f64; 9]| (parts(y).0 - goal).norm() - within,
                Direction::Falling,
                true,
            )
            .with_samples(8),
        );
    }
    let mut opts = ode_opts.clone();
    opts.dense = true;
    // The slices are read through this robot's own reader (its sensors' cells
    // kept between reads), the same numbers as the field's reads.
    let sol = match field.voxels() {
        Some(v) => {
            let mut r = VoxelReader::new(v);
            let rhs = |_: f64, y: &[f64; 9]| model.rhs_reading(&mut r, y);
            solve(rhs, y0, t_max, &opts, &mut events, kicks)
        }
        None => {
            let rhs = |_: f64, y: &[f64; 9]| model.rhs(field, y);
            solve(rhs, y0, t_max, &opts, &mut events, kicks)
        }
    };
    let outcome = match sol.status {
        Status::Finished => Outcome3::Timeout,
        Status::Terminated(0) => Outcome3::LeftVolume,
        Status::Terminated(_) => Outcome3::Arrived,
        s => Outcome3::Failed(s),
    };
    // What the expectations ask is measured on the interpolated points (those
    // that can change it, `measure`); the path kept (for the picture) only where
    // it moved a 2000th of the box's longest side from the last point kept.
    let keep = (0..3).map(|i| ext[i][1] - ext[i][0]).fold(0.0, f64::max) / 2000.0;
    // Room for the kept points: the path's length over `keep`, from the steps'
    // chords (an estimate: the points between them curve a little farther).
    let room = if q.skip_path {
        0
    } else {
        let chords: f64 = sol
            .y
            .windows(2)
            .map(|w| (parts(&w[1]).0 - parts(&w[0]).0).norm())
            .sum();
        (chords / keep).clamp(0.0, 1e7) as usize + 16
    };
    // Squared distances, rooted at the end (the root is monotone, so the least
    // root is the root of the least square, to the bit); returns compared on
    // their squares ([`beyond_root`]).
    let beyond: Vec<f64> = aways.iter().map(|&a| beyond_root(a)).collect();
    let queries = Queries {
        start: start.pos,
        targets,
        beyond: &beyond,
        keep: (!q.skip_path).then_some(keep),
    };
    let t_last = sol.t_last();
    let (p, chi, _) = parts(&sol.y_last());
    let m = measure(&sol.segments, t_last, p, &queries, room);
    let period = if q.period {
        heading_period(&sol.segments, t_last)
    } else {
        None
    };
    let closest = m.closest2.into_iter().map(f64::sqrt).collect();
    let returns = m.returns2.into_iter().map(|r| r.map(f64::sqrt)).collect();
    // The vectors, not too large, for this thread's next run.
    let (t_end, stats) = (sol.t_last(), sol.stats);
    if sol.segments.capacity() <= SPARE_STEPS {
        SPARE.with(|s| *s.borrow_mut() = Some(sol));
    }
    Trajectory3 {
        path: m.path,
        end: Start3 {
            pos: p,
            heading: chi.normalize(),
        },
        t_end,
        outcome,
        closest,
        returns,
        farthest: m.far2.sqrt(),
        period,
        stats,
    }
}

/// Integrate `rhs` from `y0` for `t_max` (dense), with `kicks` between
/// Dormand–Prince pieces if any.
fn solve<F>(
    rhs: F,
    y0: [f64; 9],
    t_max: f64,
    opts: &dopri::Options,
    events: &mut [Event<'_, 9>],
    kicks: Option<&Kicks>,
) -> Solution<9>
where
    F: FnMut(f64, &[f64; 9]) -> [f64; 9],
{
    match kicks {
        None => {
            // Room for the steps the largest step allows (the solution's vectors
            // would otherwise be copied as they double); capped, as an estimate.
            let steps = (t_max / opts.max_step).ceil().clamp(0.0, 65536.0) as usize + 8;
            let mut sol = SPARE
                .with(|s| s.borrow_mut().take())
                .unwrap_or_else(|| Solution {
                    t: Vec::new(),
                    y: Vec::new(),
                    segments: Vec::new(),
                    events: Vec::new(),
                    status: Status::Finished,
                    stats: Default::default(),
                });
            sol.t.clear();
            sol.y.clear();
            sol.segments.clear();
            sol.events.clear();
            (sol.status, sol.stats) = (Status::Finished, Default::default());
            sol.t.reserve(steps);
            sol.y.reserve(steps);
            sol.segments.reserve(steps);
            sol.t.push(0.0);
            sol.y.push(y0);
            dopri::integrate_onto(rhs, &mut sol, t_max, opts, events);
            sol
        }
        Some(k) => noise::integrate_with(rhs, y0, t_max, opts, events, k, kick3),
    }
}

/// The largest `x` with `x.sqrt() <= a`: for every `x`, `x.sqrt() > a` exactly
/// when `x >` it (the root is correctly rounded, so monotone), so a distance is
/// compared with `a` on its square, unrooted, with the same answers.
pub fn beyond_root(a: f64) -> f64 {
    if a.is_nan() || a == f64::INFINITY {
        // Nothing is farther than NaN or infinity.
        return a;
    }
    if a < 0.0 {
        // Every root (of a square, never negative) is farther.
        return f64::NEG_INFINITY;
    }
    let mut x = a * a;
    while x.sqrt() > a {
        x = x.next_down();
    }
    while x.next_up().sqrt() <= a {
        x = x.next_up();
    }
    x
}

/// Heading samples per run for the period, as a field's (`measure::period`).
const PERIOD_SAMPLES: usize = 4000;

/// The period of an oscillating heading, s: the heading read at 4001 even times
/// over `[0, t_end]`, projected on its direction of largest variance (for a ray
/// oscillating in a plane, across its axis; for a helix or an orbit, any
/// direction of its plane), and the mean time between upward crossings of that
/// projection through its mean, as a field's heading angle is timed. `None`
/// with fewer than two crossings.
pub fn heading_period(segments: &[dopri::Segment<9>], t_end: f64) -> Option<f64> {
    let times: Vec<f64> = (0..=PERIOD_SAMPLES)
        .map(|k| t_end * k as f64 / PERIOD_SAMPLES as f64)
        .collect();
    let mut chis = Vec::with_capacity(times.len());
    let mut i = 0;
    for &t in &times {
        while i + 1 < segments.len() && segments[i].t0 + segments[i].h < t {
            i += 1;
        }
        chis.push(parts(&segments.get(i)?.eval(t)).1.normalize());
    }
    let n = chis.len() as f64;
    // Sums component by component, in time order, as `f64`'s `sum`.
    let mean = Vec3::from_fn(|j, _| chis.iter().map(|c| c[j]).sum::<f64>() / n);
    let dev: Vec<Vec3> = chis.iter().map(|c| c - mean).collect();
    // Rows of the covariance.
    let cov: [Vec3; 3] =
        std::array::from_fn(|a| Vec3::from_fn(|b, _| dev.iter().map(|d| d[a] * d[b]).sum()));
    // Power iteration from the largest deviation (it has a share of the principal
    // direction unless the heading does not move).
    let mut p = *dev
        .iter()
        .max_by(|a, b| a.norm_squared().total_cmp(&b.norm_squared()))?;
    for _ in 0..100 {
        let q = Vec3::new(cov[0].dot(&p), cov[1].dot(&p), cov[2].dot(&p));
        let len = q.norm();
        if len.is_nan() || len <= 0.0 {
            return None;
        }
        p = q / len;
    }
    let s: Vec<f64> = dev.iter().map(|d| d.dot(&p)).collect();
    let mut ups = Vec::new();
    for k in 1..s.len() {
        let (a, b) = (s[k - 1], s[k]);
        if a < 0.0 && b >= 0.0 {
            ups.push(times[k - 1] + (times[k] - times[k - 1]) * (-a) / (b - a));
        }
    }
    (ups.len() >= 2).then(|| (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64)
}

#[cfg(test)]
mod tests {
    use super::beyond_root;

    /// `x > beyond_root(a)` answers `x.sqrt() > a` for the squares next to the
    /// threshold, over distances of every size; the plain square `a * a` does not
    /// always (the check is not vacuous).
    #[test]
    fn a_distance_compares_as_its_square_beyond_the_threshold() {
        let mut naive_wrong = 0;
        let mut a = 1e-300f64;
        while a < 1e300 {
            for a in [a, a * 1.000_000_1, a * 0.6123, a * 3.3] {
                let b = beyond_root(a);
                let mut x = b;
                for _ in 0..4 {
                    x = x.next_down();
                }
                for _ in 0..9 {
                    assert_eq!(x > b, x.sqrt() > a, "a {a:e}, x {x:e}");
                    naive_wrong += usize::from((x > a * a) != (x.sqrt() > a));
                    x = x.next_up();
                }
            }
            a *= 1.37;
        }
        assert!(naive_wrong > 0, "a * a is the threshold for every a tried");
        for a in [0.0, -0.0, -1.0, f64::INFINITY, f64::NAN] {
            let b = beyond_root(a);
            for x in [0.0, 1e-320, 1.0, 4.0, f64::MAX, f64::INFINITY, f64::NAN] {
                assert_eq!(x > b, x.sqrt() > a, "a {a}, x {x}");
            }
        }
    }
}
