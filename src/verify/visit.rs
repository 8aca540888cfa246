//! `visit P within D then …` and `arrive … by T`: when a path first comes within a
//! distance of each point of a chain, each after the one before.
//!
//! The distance to a point changes no faster than the path length `s` (state
//! component 3), so on a stretch of the dense output whose ends are `d0, d1` apart
//! from the point over a length `ds`, the path stays farther than
//! `(d0 + d1 - ds) / 2` (with the events' margin, [`EVENT_LIPSCHITZ`]). Stretches
//! that cannot come within `D` are skipped, the others halved, left half first, so
//! the first entry is found however briefly the path grazes the disk inside one long
//! step; the crossing is then refined by bisection.

use super::measure;
use super::simulate::{EVENT_LIPSCHITZ, PathPoint, Trajectory};

/// One stop: a point and the distance within which it counts as visited.
pub type Stop = ([f64; 2], f64);

/// Halvings of one step before a stretch counts as not entered (its length is
/// then below 2^-50 of the step's).
const DEPTH: u32 = 50;

/// Halvings of a step before the entry is refined in the stretch found.
const NARROW: u32 = 16;

/// The time each stop is met, in order, each after the previous; `None` for a stop
/// never met (and every one after it).
pub fn visit_times(t: &Trajectory, stops: &[Stop]) -> Vec<Option<f64>> {
    if let Some(v) = measure::measured_visits(t, stops) {
        return v;
    }
    let mut out = Vec::with_capacity(stops.len());
    let mut after = 0.0;
    for &(p, d) in stops {
        match first_within(t, p, d, after) {
            Some(at) => {
                out.push(Some(at));
                after = at;
            }
            None => break,
        }
    }
    out.resize(stops.len(), None);
    out
}

/// The first time at or after `after` that the path is within `d` of `p`.
pub fn first_within(t: &Trajectory, p: [f64; 2], d: f64, after: f64) -> Option<f64> {
    let dist = |y: &[f64; 4]| (y[0] - p[0]).hypot(y[1] - p[1]);
    let Some(sol) = t.solution.as_ref().filter(|s| !s.segments.is_empty()) else {
        // Steps only (no dense output): the path's points, joined by chords.
        return chords(t, p, d, after);
    };
    if sol.t[0] >= after && dist(&sol.y[0]) <= d {
        return Some(sol.t[0]);
    }
    for seg in &sol.segments {
        let (a, b) = (seg.t0, seg.t0 + seg.h);
        if b < after || seg.h <= 0.0 {
            continue;
        }
        let a = a.max(after);
        let ya = seg.eval(a);
        let yb = seg.eval(b);
        // Most steps are far from `p`: skipped on a bound below `hypot` (the root
        // of the squared distance, less its rounding) before `hypot` is paid for.
        // The bound is below the distances, so it skips only steps the test on
        // the distances below would skip: the same verdicts, bit for bit.
        let ds = (yb[3] - ya[3]).abs();
        let (la, lb) = (below(&ya, p), below(&yb, p));
        if la > d && lb > d && 0.5 * (la + lb - EVENT_LIPSCHITZ * ds) > d {
            continue;
        }
        let (da, db) = (dist(&ya), dist(&yb));
        if da <= d {
            return Some(a);
        }
        // Depth first, left half first: the first stretch entered is the earliest.
        // Each end's distance is carried with it (computed once).
        let mut stack = vec![(a, ya, da, b, yb, db, 0u32)];
        while let Some((a, ya, da, b, yb, db, depth)) = stack.pop() {
            // Inside at the right end: narrowed first (an earlier pass may hide in
            // the left part), then the crossing refined.
            if db <= d && depth >= NARROW {
                return Some(entry(|s| dist(&seg.eval(s)), a, b, d));
            }
            let ds = (yb[3] - ya[3]).abs();
            if db > d && (0.5 * (da + db - EVENT_LIPSCHITZ * ds) > d || depth >= DEPTH) {
                continue;
            }
            let m = 0.5 * (a + b);
            let ym = seg.eval(m);
            let dm = dist(&ym);
            stack.push((m, ym, dm, b, yb, db, depth + 1));
            stack.push((a, ya, da, m, ym, dm, depth + 1));
        }
    }
    None
}

/// A lower bound on `hypot` of `y`'s offset from `p`: the square root of the
/// squared distance (within 1.25 ulp of the exact distance, as `hypot` is within 1
/// ulp), scaled down by far more than both roundings. 0 where the squares could
/// underflow (the bound then skips nothing).
fn below(y: &[f64; 4], p: [f64; 2]) -> f64 {
    let (dx, dy) = (y[0] - p[0], y[1] - p[1]);
    let q = dx * dx + dy * dy;
    if q < 1e-200 {
        return 0.0;
    }
    q.sqrt() * (1.0 - 1e-14)
}

/// The closest the path comes to `p` at or after `after`, on the dense output
/// (what a missed stop's detail and the report's `missed_by_um` say).
pub fn closest_after(t: &Trajectory, p: [f64; 2], after: f64) -> f64 {
    let mut best = (t.end.x - p[0]).hypot(t.end.y - p[1]);
    let Some(sol) = t.solution.as_ref().filter(|s| !s.segments.is_empty()) else {
        let pts: Vec<_> = t.path.iter().filter(|q| !q.t.is_nan()).collect();
        for w in pts.windows(2).filter(|w| w[1].t >= after) {
            let (q0, q1) = (w[0], w[1]);
            let u0 = if q1.t > q0.t {
                ((after - q0.t) / (q1.t - q0.t)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let u = chord_closest(q0, q1, p, u0);
            let (x, y) = (q0.x + u * (q1.x - q0.x), q0.y + u * (q1.y - q0.y));
            best = best.min((x - p[0]).hypot(y - p[1]));
        }
        return best;
    };
    for seg in &sol.segments {
        let (a, b) = (seg.t0.max(after), seg.t0 + seg.h);
        if b < after || seg.h <= 0.0 {
            continue;
        }
        best = closest_in(|s| seg.eval(s), p, a, b, best);
    }
    best
}

/// Halvings of a step on the Lipschitz bound before a stretch that may still come
/// closer is searched as one smooth dip ([`dip`]).
const COARSE: u32 = 4;

/// The smaller of `best` and the closest `y` comes to `p` on `[a, b]`. A stretch
/// whose ends are `da, db` from `p` over a path length `ds` comes no closer than
/// `(da + db - ds) / 2`: stretches that cannot beat the closest found are skipped,
/// the others halved, and one of a sixteenth of the step is searched by golden
/// section. Halving alone cannot end where the distance is flat (a pass's bottom,
/// a robot circling `p`): its bound is below the distances by half the length, so
/// it would halve down to the tolerance, millions of times over one step.
fn closest_in(y: impl Fn(f64) -> [f64; 4], p: [f64; 2], a: f64, b: f64, best: f64) -> f64 {
    let dist = |y: &[f64; 4]| (y[0] - p[0]).hypot(y[1] - p[1]);
    let mut best = best;
    let mut stack = vec![(a, y(a), b, y(b), 0u32)];
    while let Some((a, ya, b, yb, depth)) = stack.pop() {
        let (da, db) = (dist(&ya), dist(&yb));
        best = best.min(da).min(db);
        let ds = (yb[3] - ya[3]).abs();
        let tol = 1e-9 * best.max(1.0);
        if 0.5 * (da + db - EVENT_LIPSCHITZ * ds) >= best - tol {
            continue;
        }
        if depth >= COARSE {
            best = best.min(dip(|s| dist(&y(s)), a, b));
            continue;
        }
        let m = 0.5 * (a + b);
        let ym = y(m);
        stack.push((m, ym, b, yb, depth + 1));
        stack.push((a, ya, m, ym, depth + 1));
    }
    best
}

/// The least value golden-section search finds for `f` on `[a, b]`: the minimum
/// where `f` has one dip there (a sixteenth of a step of a smooth path), to
/// 10^-10 of the stretch.
fn dip(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    const R: f64 = 0.618_033_988_749_894_8;
    let (mut c, mut d) = (b - R * (b - a), a + R * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    let mut best = fc.min(fd);
    for _ in 0..48 {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - R * (b - a);
            fc = f(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + R * (b - a);
            fd = f(d);
        }
        best = best.min(fc).min(fd);
    }
    best
}

/// Where on the chord from `q0` to `q1` (as a fraction, at least `u0`) it comes
/// closest to `p`.
fn chord_closest(q0: &PathPoint, q1: &PathPoint, p: [f64; 2], u0: f64) -> f64 {
    let (vx, vy) = (q1.x - q0.x, q1.y - q0.y);
    let l2 = vx * vx + vy * vy;
    if l2 > 0.0 {
        (((p[0] - q0.x) * vx + (p[1] - q0.y) * vy) / l2).clamp(u0, 1.0)
    } else {
        u0
    }
}

/// Bisect for the crossing of `d` between `a` (outside) and `b` (inside).
fn entry(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, d: f64) -> f64 {
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        if f(m) <= d {
            b = m;
        } else {
            a = m;
        }
    }
    b
}

/// [`first_within`] on the path points alone, straight between them.
fn chords(t: &Trajectory, p: [f64; 2], d: f64, after: f64) -> Option<f64> {
    let pts: Vec<_> = t.path.iter().filter(|q| !q.t.is_nan()).collect();
    for w in pts.windows(2) {
        let (q0, q1) = (w[0], w[1]);
        if q1.t < after {
            continue;
        }
        let at = |u: f64| {
            let (x, y) = (q0.x + u * (q1.x - q0.x), q0.y + u * (q1.y - q0.y));
            (x - p[0]).hypot(y - p[1])
        };
        let u0 = if q1.t > q0.t {
            ((after - q0.t) / (q1.t - q0.t)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        if at(u0) <= d {
            return Some(q0.t + u0 * (q1.t - q0.t));
        }
        let u = chord_closest(q0, q1, p, u0);
        if at(u) <= d {
            let u = entry(at, u0, u, d);
            return Some(q0.t + u * (q1.t - q0.t));
        }
    }
    if pts.len() == 1 && pts[0].t >= after {
        let q = pts[0];
        return ((q.x - p[0]).hypot(q.y - p[1]) <= d).then_some(q.t);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::Uniform;
    use super::super::robot::Model;
    use super::super::simulate::{Pose, SimOptions, simulate};
    use super::*;

    fn line(t_max: f64) -> Trajectory {
        // Uniform light, speed 1 east from the origin, in very long steps.
        let mut o = SimOptions {
            t_max,
            stall_speed: None,
            ..Default::default()
        };
        o.ode.dense = true;
        let start = Pose {
            x: 0.0,
            y: 0.0,
            heading: 0.0,
        };
        simulate(&Uniform(1.0), &Model::geodesic(1.0), start, &o)
    }

    #[test]
    fn a_graze_inside_one_long_step_is_a_visit_at_its_entry() {
        let t = line(100.0);
        // Long steps: no step ends near the disk, the pass is inside one.
        assert!(
            t.path.iter().all(|q| (q.x - 50.0).abs() > 5.0),
            "{:?}",
            t.path
        );
        // (50, 0.9) within 1: entered at x = 50 - sqrt(1 - 0.81).
        let at = first_within(&t, [50.0, 0.9], 1.0, 0.0).unwrap();
        assert!((at - (50.0 - 0.19f64.sqrt())).abs() < 1e-9, "{at}");
        // Passing 1.001 away is no visit.
        assert_eq!(first_within(&t, [50.0, 1.001], 1.0, 0.0), None);
        // In order: (80, 0) then (20, 0) is not met (the second is behind).
        let v = visit_times(&t, &[([20.0, 0.0], 1.0), ([80.0, 0.0], 1.0)]);
        assert!((v[0].unwrap() - 19.0).abs() < 1e-9 && (v[1].unwrap() - 79.0).abs() < 1e-9);
        let v = visit_times(&t, &[([80.0, 0.0], 1.0), ([20.0, 0.0], 1.0)]);
        assert!(v[0].is_some() && v[1].is_none(), "{v:?}");
    }

    #[test]
    fn the_skipping_bound_is_below_hypot() {
        // Offsets over 30 decades, both signs, near-equal legs and one tiny one.
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200_000 {
            let scale = 10f64.powf(30.0 * next() - 15.0);
            let (dx, dy) = (scale * (2.0 * next() - 1.0), scale * (2.0 * next() - 1.0));
            let dy = if next() < 0.1 { dy * 1e-9 } else { dy };
            let y = [3.0 + dx, -2.0 + dy, 0.0, 0.0];
            let b = below(&y, [3.0, -2.0]);
            let h = (y[0] - 3.0).hypot(y[1] + 2.0);
            assert!(b <= h, "{b} > {h} at ({dx}, {dy})");
            assert!(b >= h * (1.0 - 1e-13) || h < 1e-99, "{b} far below {h}");
        }
    }

    #[test]
    fn the_closest_approach_costs_few_evaluations_where_the_distance_is_flat() {
        // A pass 3 from p at unit speed (d = sqrt(9 + s^2): flat at its bottom), and
        // a circle of radius 2 about p (d constant): halving on the Lipschitz bound
        // alone would evaluate each about 10^5 times or more.
        let n = std::cell::Cell::new(0usize);
        let pass = |s: f64| {
            n.set(n.get() + 1);
            [s, 3.0, 0.0, s]
        };
        let d = closest_in(pass, [1.0, 0.0], -10.0, 10.0, f64::INFINITY);
        assert!((d - 3.0).abs() < 1e-12, "{d}");
        assert!(n.get() < 1000, "{} evaluations", n.get());
        n.set(0);
        let circle = |s: f64| {
            n.set(n.get() + 1);
            [2.0 * (s / 2.0).cos(), 2.0 * (s / 2.0).sin(), 0.0, s]
        };
        let d = closest_in(circle, [0.0, 0.0], 0.0, 3.0, f64::INFINITY);
        assert!((d - 2.0).abs() < 1e-12, "{d}");
        assert!(n.get() < 2000, "{} evaluations", n.get());
    }

    #[test]
    fn a_missed_stop_reports_the_closest_approach_after_the_stop_before() {
        use super::super::measure::missed_by;
        let t = line(100.0);
        let chain = |stops: &[Stop]| missed_by(&t, stops, &visit_times(&t, stops));
        // Every stop met: nothing missed.
        assert_eq!(chain(&[([20.0, 0.0], 1.0)]), None);
        // Passed 3 away.
        let d = chain(&[([50.0, 3.0], 1.0)]).unwrap();
        assert!((d - 3.0).abs() < 1e-9, "{d}");
        // Met (80, 0) at 79: from then on (20, 0.5) is behind, closest at x = 79.
        let d = chain(&[([80.0, 0.0], 1.0), ([20.0, 0.5], 1.0)]).unwrap();
        assert!((d - 59f64.hypot(0.5)).abs() < 1e-9, "{d}");
        // The first of two missed: the later stop is not measured.
        let d = chain(&[([50.0, 3.0], 1.0), ([90.0, 0.0], 1.0)]).unwrap();
        assert!((d - 3.0).abs() < 1e-9, "{d}");
    }
}
