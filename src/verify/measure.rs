//! Quantities read off a trajectory: closest approach, return distance, period.
//!
//! A long trajectory is [`compact`]ed as soon as it is simulated: what the
//! expectations and laws will ask of it is measured on the full path and dense
//! output and kept ([`Measured`]), and the path is cut down to at most
//! [`MAX_PATH_POINTS`] points about a pixel apart (enough for the paths picture).
//! So what a robot keeps is bounded by its outputs, not by its simulated time.

use std::collections::HashSet;

use super::simulate::{PathPoint, Pose, Trajectory};

/// A trajectory with more path points than this is compacted.
pub const MAX_PATH_POINTS: usize = 8192;

/// What to measure on a trajectory before compacting it: every question the
/// expectations and laws of its block will ask.
#[derive(Clone, Debug, Default)]
pub struct Queries {
    /// `closest` to each point (`arrive` targets).
    pub targets: Vec<[f64; 2]>,
    /// `return_distance` from the start after going farther than each distance.
    pub returns_away: Vec<f64>,
    /// `return_time` from the start after going farther than each distance.
    pub return_time_away: Vec<f64>,
    /// `period`.
    pub period: bool,
    /// Visit chains (`visit … then …`, `arrive … by`): when each stop is met.
    pub visits: Vec<Vec<super::visit::Stop>>,
    /// `no collision`: the path sampled every this many seconds
    /// (`collision::Track`).
    pub track_dt: Option<f64>,
}

/// A visit chain, when each stop was met, and how close the first missed one came.
type MeasuredVisits = (Vec<super::visit::Stop>, Vec<Option<f64>>, Option<f64>);

/// Answers measured on the full trajectory before it was compacted.
#[derive(Clone, Debug, Default)]
pub struct Measured {
    closest: Vec<([f64; 2], f64)>,
    return_distance: Vec<(Pose, f64, Option<f64>)>,
    return_time: Vec<(Pose, f64, Option<f64>)>,
    period: Option<Option<f64>>,
    visits: Vec<MeasuredVisits>,
    track: Option<super::collision::Track>,
    /// Whether [`measure_visits`] has run.
    visits_measured: bool,
}

/// The visit times measured before compaction for this chain, if any.
pub fn measured_visits(t: &Trajectory, stops: &[super::visit::Stop]) -> Option<Vec<Option<f64>>> {
    t.measured
        .visits
        .iter()
        .find(|(s, _, _)| s == stops)
        .map(|(_, v, _)| v.clone())
}

/// [`missed_by`] measured before compaction for this chain, if any.
fn measured_miss(t: &Trajectory, stops: &[super::visit::Stop]) -> Option<Option<f64>> {
    t.measured
        .visits
        .iter()
        .find(|(s, _, _)| s == stops)
        .map(|(_, _, m)| *m)
}

/// How far the path stayed from the first stop of a chain it did not meet
/// (`times` as [`super::visit::visit_times`] gives them), after meeting the stop
/// before it: its closest approach there ([`super::visit::closest_after`]). `None`
/// when every stop was met. On a compacted trajectory, what was measured on the
/// full one (as [`super::visit::visit_times`] reads its times).
pub fn missed_by(
    t: &Trajectory,
    stops: &[super::visit::Stop],
    times: &[Option<f64>],
) -> Option<f64> {
    if let Some(m) = measured_miss(t, stops) {
        return m;
    }
    let i = times.iter().position(Option::is_none)?;
    let after = if i == 0 {
        f64::NEG_INFINITY
    } else {
        times[i - 1]?
    };
    Some(super::visit::closest_after(t, stops.get(i)?.0, after))
}

/// The collision track measured before compaction at this interval, if any.
pub fn measured_track(t: &Trajectory, dt: f64) -> Option<&super::collision::Track> {
    t.measured.track.as_ref().filter(|k| k.dt == dt)
}

/// The collision track at this interval: measured before compaction if it was,
/// else sampled from the trajectory now.
pub fn track(t: &Trajectory, dt: f64) -> std::borrow::Cow<'_, super::collision::Track> {
    match measured_track(t, dt) {
        Some(k) => std::borrow::Cow::Borrowed(k),
        None => std::borrow::Cow::Owned(super::collision::Track::new(t, dt)),
    }
}

/// The `away` of `returns to start within TOL` (what `expect` asks `return_distance`).
pub fn returns_away(tol_um: f64, robot_width_um: f64) -> f64 {
    (10.0 * tol_um).max(2.0 * robot_width_um)
}

/// A break between two pieces of a compacted path (not drawn across).
pub const BREAK: PathPoint = PathPoint {
    t: f64::NAN,
    x: f64::NAN,
    y: f64::NAN,
    heading: f64::NAN,
};

/// Measure what `q` asks on the full trajectory, then (if it is long) drop the dense
/// output and cut the path down to at most [`MAX_PATH_POINTS`] points, none closer
/// than `cell` (about a pixel, doubled until the points fit) to one already kept:
/// a stretch that retraces where the path has been is left out (a [`BREAK`] marks
/// the gap). The start and the end are always kept.
pub fn compact(t: &mut Trajectory, start: Pose, q: &Queries, cell: f64) {
    compact_to(t, start, q, cell, MAX_PATH_POINTS);
}

fn compact_to(t: &mut Trajectory, start: Pose, q: &Queries, cell: f64, max: usize) {
    if t.path.len() <= max {
        return;
    }
    let mut m = Measured::default();
    for &p in &q.targets {
        m.closest.push((p, closest(t, p)));
    }
    for &away in &q.returns_away {
        m.return_distance
            .push((start, away, return_distance(t, start, away)));
    }
    for &away in &q.return_time_away {
        m.return_time
            .push((start, away, return_time(t, start, away)));
    }
    if q.period {
        m.period = Some(period(t));
    }
    measure_visits(t, q);
    m.visits = std::mem::take(&mut t.measured.visits);
    m.visits_measured = true;
    if let Some(dt) = q.track_dt {
        m.track = Some(super::collision::Track::new(t, dt));
    }
    let mut cell = cell.max(1e-9);
    let path = loop {
        if let Some(p) = thin(timed_samples(t, 4), cell, max) {
            break p;
        }
        cell *= 2.0;
    };
    t.path = path;
    t.solution = None;
    t.measured = m;
}

/// Measure `q`'s visit chains on the full trajectory into `t.measured` (once), where
/// the expectations read them: the numbers they would compute when the block is
/// judged (one thread), computed where the robot's run is (in parallel). Every
/// visit and `arrive` expectation asks them; the other queries are measured only
/// for compaction (a block's judging may not need them).
pub fn measure_visits(t: &mut Trajectory, q: &Queries) {
    if t.measured.visits_measured {
        return;
    }
    let mut visits: Vec<MeasuredVisits> = Vec::with_capacity(q.visits.len());
    for stops in &q.visits {
        // Two expectations may ask one chain (`arrive … by` twice).
        if visits.iter().any(|v| &v.0 == stops) {
            continue;
        }
        let times = super::visit::visit_times(t, stops);
        let miss = missed_by(t, stops, &times);
        visits.push((stops.clone(), times, miss));
    }
    t.measured.visits = visits;
    t.measured.visits_measured = true;
}

/// Path points with their times, `per_step` per step from the dense output if any.
fn timed_samples(t: &Trajectory, per_step: usize) -> Box<dyn Iterator<Item = PathPoint> + '_> {
    match &t.solution {
        Some(_) if t.path.len() > 1 => Box::new(
            t.path
                .windows(2)
                .flat_map(move |w| {
                    (0..per_step).filter_map(move |k| {
                        let s = w[0].t + (w[1].t - w[0].t) * k as f64 / per_step as f64;
                        t.sample(s).map(|p| PathPoint {
                            t: s,
                            x: p.x,
                            y: p.y,
                            heading: p.heading,
                        })
                    })
                })
                .chain(t.path.last().copied()),
        ),
        _ => Box::new(t.path.iter().copied()),
    }
}

/// Keep a point when it enters a cell (side `cell`) not visited before; a run of
/// points in visited cells is left out, with a [`BREAK`] and the last point before
/// new ground, so lines are drawn only where the robot went. `None` if more than
/// `max` points would be kept.
fn thin(mut pts: impl Iterator<Item = PathPoint>, cell: f64, max: usize) -> Option<Vec<PathPoint>> {
    let key = |p: &PathPoint| ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
    let mut visited = HashSet::new();
    let mut out: Vec<PathPoint> = Vec::new();
    let first = pts.next()?;
    out.push(first);
    visited.insert(key(&first));
    let (mut prev, mut prev_key) = (first, key(&first));
    let mut skipping = false;
    for p in pts {
        let k = key(&p);
        let before = std::mem::replace(&mut prev, p);
        if k == prev_key {
            continue;
        }
        prev_key = k;
        if visited.insert(k) {
            if skipping {
                out.push(BREAK);
                out.push(before);
                skipping = false;
            }
            out.push(p);
        } else if !skipping {
            // Into known ground: draw up to it, then leave the retrace out.
            out.push(p);
            skipping = true;
        }
        if out.len() + 3 > max {
            return None;
        }
    }
    if out.last().is_none_or(|e| e.t != prev.t) {
        if skipping {
            out.push(BREAK);
        }
        out.push(prev);
    }
    out.shrink_to_fit();
    Some(out)
}

/// Points of the path, from the dense output when there is one (finer than steps).
pub fn samples(t: &Trajectory, per_step: usize) -> Vec<Pose> {
    sample_iter(t, per_step).collect()
}

/// [`samples`] one at a time, without holding them all.
pub fn sample_iter(t: &Trajectory, per_step: usize) -> Box<dyn Iterator<Item = Pose> + '_> {
    let pose = |p: &PathPoint| Pose {
        x: p.x,
        y: p.y,
        heading: p.heading,
    };
    match &t.solution {
        Some(_) if t.path.len() > 1 => Box::new(
            t.path
                .windows(2)
                .flat_map(move |w| {
                    (0..per_step).filter_map(move |k| {
                        t.sample(w[0].t + (w[1].t - w[0].t) * k as f64 / per_step as f64)
                    })
                })
                .chain(t.sample(t.t_end)),
        ),
        _ => Box::new(t.path.iter().map(pose)),
    }
}

/// Closest distance of the path to a point.
pub fn closest(t: &Trajectory, p: [f64; 2]) -> f64 {
    if let Some(&(_, d)) = t.measured.closest.iter().find(|(q, _)| *q == p) {
        return d;
    }
    let d = |q: &Pose| (q.x - p[0]).hypot(q.y - p[1]);
    sample_iter(t, 8).map(|q| d(&q)).fold(d(&t.end), f64::min)
}

/// Closest return to the start after first going farther than `away` from it.
pub fn return_distance(t: &Trajectory, start: Pose, away: f64) -> Option<f64> {
    if let Some(&(_, _, d)) = t
        .measured
        .return_distance
        .iter()
        .find(|(s, a, _)| *s == start && *a == away)
    {
        return d;
    }
    let d = |q: Pose| (q.x - start.x).hypot(q.y - start.y);
    let mut dist = sample_iter(t, 32).map(d);
    let first = dist.find(|&x| x > away)?;
    Some(dist.fold(first, f64::min))
}

/// Mean time between upward crossings of the heading through its mean: the period
/// of an oscillating path. `None` with fewer than two crossings.
pub fn period(t: &Trajectory) -> Option<f64> {
    if let Some(p) = t.measured.period {
        return p;
    }
    let n = 4000;
    let times: Vec<f64> = (0..=n).map(|k| t.t_end * k as f64 / n as f64).collect();
    let headings: Vec<f64> = match &t.solution {
        Some(_) => times
            .iter()
            .filter_map(|&s| t.sample(s))
            .map(|p| p.heading)
            .collect(),
        None => return None,
    };
    let mean = headings.iter().sum::<f64>() / headings.len() as f64;
    let mut ups = Vec::new();
    for k in 1..headings.len() {
        let (a, b) = (headings[k - 1] - mean, headings[k] - mean);
        if a < 0.0 && b >= 0.0 {
            ups.push(times[k - 1] + (times[k] - times[k - 1]) * (-a) / (b - a));
        }
    }
    (ups.len() >= 2).then(|| (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64)
}

/// Time of the first return to the start: the closest approach during the first time
/// the path comes back within `away` after first going farther than `away` from it
/// (a later return of an orbit may pass closer, but it is a multiple of the period).
/// `None` if the path never comes back within `away` (the closest approach after
/// leaving would then be the moment of leaving: no return time at all).
pub fn return_time(t: &Trajectory, start: Pose, away: f64) -> Option<f64> {
    if let Some(&(_, _, d)) = t
        .measured
        .return_time
        .iter()
        .find(|(s, a, _)| *s == start && *a == away)
    {
        return d;
    }
    t.solution.as_ref()?;
    let n = 20_000;
    let d = |s: f64| {
        t.sample(s)
            .map_or(f64::INFINITY, |q| (q.x - start.x).hypot(q.y - start.y))
    };
    let times: Vec<f64> = (0..=n).map(|k| t.t_end * k as f64 / n as f64).collect();
    let dist: Vec<f64> = times.iter().map(|&s| d(s)).collect();
    let left = dist.iter().position(|&x| x > away)?;
    let from = left + dist[left..].iter().position(|&x| x <= away)?;
    let to = dist[from..]
        .iter()
        .position(|&x| x > away)
        .map_or(dist.len(), |j| from + j);
    let (mut best, mut best_d) = (times[from], f64::INFINITY);
    for k in from..to {
        if dist[k] < best_d {
            best = times[k];
            best_d = dist[k];
        }
    }
    // Refine by golden-section search on the dense output around the best sample.
    let h = t.t_end / n as f64;
    let (mut a, mut b) = ((best - h).max(0.0), (best + h).min(t.t_end));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (c, e) = (b - g * (b - a), a + g * (b - a));
        if d(c) < d(e) {
            b = e;
        } else {
            a = c;
        }
    }
    Some(0.5 * (a + b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::verify::simulate::{Outcome, PathPoint};
    use ode::dopri::{Options, integrate};
    use std::f64::consts::PI;

    /// A path along `(cos t, sin t) + eps (1 - cos(t / 2), 0)`, from (1, 0): it
    /// comes back 2 eps from its start at t = 2 pi and exactly onto it at 4 pi.
    fn drifting_circle(eps: f64, t_end: f64) -> Trajectory {
        let f = move |t: f64, _: &[f64; 4]| {
            let vx = -t.sin() + 0.5 * eps * (t / 2.0).sin();
            let vy = t.cos();
            [vx, vy, 1.0, vx.hypot(vy)]
        };
        let o = Options {
            rtol: 1e-12,
            atol: 1e-12,
            ..Default::default()
        };
        let sol = integrate(f, 0.0, [1.0, 0.0, PI / 2.0, 0.0], t_end, &o, &mut []);
        let y = sol.y_last();
        let path = sol
            .t
            .iter()
            .zip(&sol.y)
            .map(|(&t, y)| PathPoint {
                t,
                x: y[0],
                y: y[1],
                heading: y[2],
            })
            .collect();
        Trajectory {
            outcome: Outcome::Timeout,
            t_end,
            end: Pose {
                x: y[0],
                y: y[1],
                heading: y[2],
            },
            turned: y[2] - PI / 2.0,
            path_length: y[3],
            min_clearance: None,
            path,
            nfev: sol.stats.nfev,
            steps: sol.stats.naccept,
            solution: Some(sol),
            measured: Measured::default(),
        }
    }

    #[test]
    fn compacting_keeps_every_answer_and_bounds_the_path() {
        // Twenty loops of a slowly drifting circle: the path retraces itself.
        let eps = 0.01;
        let start = Pose {
            x: 1.0,
            y: 0.0,
            heading: PI / 2.0,
        };
        let full = drifting_circle(eps, 40.0 * PI);
        let q = Queries {
            targets: vec![[0.0, 1.0], [3.0, 3.0]],
            returns_away: vec![0.1, 0.5],
            return_time_away: vec![0.1],
            period: true,
            visits: vec![vec![([-1.0, 0.0], 0.05), ([1.0, 0.0], 0.05)]],
            track_dt: Some(0.5),
        };
        let before = (
            q.targets
                .iter()
                .map(|&p| closest(&full, p))
                .collect::<Vec<_>>(),
            q.returns_away
                .iter()
                .map(|&a| return_distance(&full, start, a))
                .collect::<Vec<_>>(),
            return_time(&full, start, 0.1),
            period(&full),
            crate::verify::visit::visit_times(&full, &q.visits[0]),
            crate::verify::collision::Track::new(&full, 0.5),
        );
        // Half a loop to (-1, 0), and back near the start a loop later.
        assert!(before.4.iter().all(Option::is_some), "{:?}", before.4);
        assert!(before.2.is_some());
        let mut small = full.clone();
        let max = 200;
        assert!(small.path.len() > max, "{} steps", small.path.len());
        compact_to(&mut small, start, &q, 0.01, max);
        assert!(small.solution.is_none());
        assert!(small.path.len() <= max, "{} points", small.path.len());
        let after = (
            q.targets
                .iter()
                .map(|&p| closest(&small, p))
                .collect::<Vec<_>>(),
            q.returns_away
                .iter()
                .map(|&a| return_distance(&small, start, a))
                .collect::<Vec<_>>(),
            return_time(&small, start, 0.1),
            period(&small),
            crate::verify::visit::visit_times(&small, &q.visits[0]),
            measured_track(&small, 0.5).unwrap().clone(),
        );
        assert_eq!(before, after, "answers measured before compacting");
        // The start and end are kept; every kept point lies on the path.
        assert_eq!(small.path[0], full.path[0]);
        assert_eq!(small.path.last(), full.path.last());
        let on_path = |p: &PathPoint| {
            let q = full.sample(p.t).unwrap();
            (q.x - p.x).hypot(q.y - p.y) < 1e-12
        };
        assert!(small.path.iter().filter(|p| !p.t.is_nan()).all(on_path));
        // The retrace is left out with breaks, so later loops cost nothing: the
        // points kept cover the circle at about the cell size, not 20 times.
        assert!(small.path.iter().any(|p| p.x.is_nan()), "no break");
        let mut short = drifting_circle(eps, 2.0 * PI);
        compact_to(&mut short, start, &q, 0.01, 10);
        assert!(short.path.len() <= 10);
        // A short trajectory is left alone.
        let mut kept = full.clone();
        compact_to(&mut kept, start, &q, 0.01, usize::MAX);
        assert_eq!(kept.path.len(), full.path.len());
        assert!(kept.solution.is_some());
    }

    #[test]
    fn return_time_is_the_first_return_not_the_closest() {
        let eps = 0.01;
        let t = drifting_circle(eps, 5.0 * PI);
        let start = Pose {
            x: 1.0,
            y: 0.0,
            heading: PI / 2.0,
        };
        // The second pass (4 pi) is closer than the first; the first return counts.
        let d = |s: f64| {
            let q = t.sample(s).unwrap();
            (q.x - 1.0).hypot(q.y)
        };
        assert!(d(4.0 * PI) < 1e-9 && (d(2.0 * PI) - 2.0 * eps).abs() < 1e-9);
        let ts = return_time(&t, start, 0.1).unwrap();
        // Nearest approach of the first pass: within O(eps^2) of 2 pi.
        assert!(
            (ts - 2.0 * PI).abs() < 1e-3,
            "first return at {ts}, not 2 pi"
        );
        // Its distance is the minimum over that pass (golden-section refined).
        let dmin = (0..=2000)
            .map(|k| d(2.0 * PI - 0.5 + k as f64 * 0.5e-3))
            .fold(f64::INFINITY, f64::min);
        assert!(d(ts) <= dmin + 1e-12, "{} vs {dmin}", d(ts));
        // A path that never comes back within `away` (2 eps = 0.4 > 0.1): no return.
        let far = drifting_circle(0.2, 3.0 * PI);
        assert_eq!(return_time(&far, start, 0.1), None);
        assert!(return_time(&far, start, 0.5).is_some_and(|t| (t - 2.0 * PI).abs() < 1e-3));
        // Never farther than `away`: no return at all.
        assert_eq!(return_time(&t, start, 10.0), None);
    }
}
