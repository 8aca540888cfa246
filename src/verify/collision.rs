//! `no collision within D`: whether two robots of a block (on the same field) ever
//! come within `D` of each other at the same time. Robots do not interact; this
//! judges the design.
//!
//! Method: each path is sampled on one time grid `k dt` from its dense output
//! ([`Track`], with the path length `s` there). Between two grid times a robot
//! stays within `s(t) - s(a)` of where it was at `a` and within `s(b) - s(t)` of
//! where it is at `b`, so over the interval the distance of two robots is at least
//! `(d_a + d_b - ds_1 - ds_2) / 2` (a lower bound) and at most `min(d_a, d_b)`. A
//! pair collides when a grid time finds them within `D`; it is clear when every
//! interval's bound is above `D`; otherwise (the closest approach within about
//! `ds` of `D`: [`TRACK_TOL`] of `D` at full speed) it cannot be ruled out and
//! counts as a collision. Pairs are found per interval through a grid of cells
//! `D + 2 max ds` wide, so a block costs O(robots x grid times).

use std::collections::HashMap;

use super::simulate::{EVENT_LIPSCHITZ, Trajectory};
use crate::resolve::program::{Field, Verify};

/// The grid interval is chosen so a robot at full speed moves this fraction of
/// `D` in one.
pub const TRACK_TOL: f64 = 0.01;

/// Grid times per robot at most (the interval grows to fit, the bound widens).
pub const MAX_TRACK: f64 = 20_000.0;

/// The grid interval for a block: [`TRACK_TOL`] `D` at `speed` (µm/s), at most
/// [`MAX_TRACK`] grid times over `duration`.
pub fn track_dt(within_um: f64, speed: f64, duration: f64) -> f64 {
    let dt = TRACK_TOL * within_um / speed.max(1e-300);
    dt.max(duration / MAX_TRACK).max(1e-9)
}

/// The grid interval of a verify block's `no collision within D`: [`track_dt`] at
/// the field's robot speed over the block's longest run.
pub fn block_dt(field: &Field, v: &Verify, within_um: f64) -> f64 {
    let duration = v.groups.iter().map(|g| g.duration_s).fold(0.0, f64::max);
    track_dt(within_um, field.robot.speed_um_per_s, duration)
}

/// A path sampled at `k dt` (`k = 0, 1, …` before its end) and at its end:
/// `[x, y, s]` each.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    pub dt: f64,
    pub t_end: f64,
    pub pts: Vec<[f64; 3]>,
}

impl Track {
    pub fn new(t: &Trajectory, dt: f64) -> Track {
        let n = (t.t_end / dt).ceil().max(0.0) as usize;
        let mut pts = Vec::with_capacity(n + 1);
        let times = (0..n)
            .map(|k| k as f64 * dt)
            .filter(|&s| s < t.t_end)
            .chain(std::iter::once(t.t_end));
        match t.solution.as_ref().filter(|s| !s.segments.is_empty()) {
            Some(sol) => {
                for s in times {
                    let y = sol.sample(s);
                    pts.push([y[0], y[1], y[3]]);
                }
            }
            None => {
                // Steps only: straight between path points, their chord length as
                // the path length (a fallback; `verify` keeps the dense output).
                let path: Vec<_> = t.path.iter().filter(|p| !p.t.is_nan()).collect();
                let mut s_acc = vec![0.0];
                for w in path.windows(2) {
                    let l = (w[1].x - w[0].x).hypot(w[1].y - w[0].y);
                    s_acc.push(s_acc.last().unwrap() + l);
                }
                let mut j = 0;
                for s in times {
                    while j + 2 < path.len() && path[j + 1].t < s {
                        j += 1;
                    }
                    if path.len() < 2 {
                        let p = path.first().map_or([t.end.x, t.end.y], |p| [p.x, p.y]);
                        pts.push([p[0], p[1], 0.0]);
                        continue;
                    }
                    let (a, b) = (path[j], path[j + 1]);
                    let u = if b.t > a.t {
                        ((s - a.t) / (b.t - a.t)).clamp(0.0, 1.0)
                    } else {
                        1.0
                    };
                    pts.push([
                        a.x + u * (b.x - a.x),
                        a.y + u * (b.y - a.y),
                        s_acc[j] + u * (s_acc[j + 1] - s_acc[j]),
                    ]);
                }
            }
        }
        Track {
            dt,
            t_end: t.t_end,
            pts,
        }
    }

    /// Whether grid point `k` is at the grid time `k dt` (not a shortened end).
    fn on_grid(&self, k: usize) -> bool {
        k + 1 < self.pts.len() || (k as f64 * self.dt - self.t_end).abs() <= 1e-12 * self.t_end
    }
}

/// What one robot's closest approach to the others was.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Approach {
    /// Within `D` of another robot at a grid time.
    pub collided: bool,
    /// Not ruled out: the bound came within `D` between grid times.
    pub undecided: bool,
    /// The closest distance to another robot found at a common grid time (among
    /// robots that came near at all).
    pub nearest: Option<f64>,
}

impl Approach {
    /// Clear of every other robot: no collision, nor one left undecided.
    pub fn clear(&self) -> bool {
        !self.collided && !self.undecided
    }
}

/// Each robot's approach to the others (tracks on one grid, same `dt`).
pub fn approaches(tracks: &[&Track], within_um: f64) -> Vec<Approach> {
    let n = tracks.len();
    let mut out = vec![Approach::default(); n];
    let longest = tracks.iter().map(|t| t.pts.len()).max().unwrap_or(0);
    let mut cells: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    let mut pair: HashMap<(usize, usize), (bool, bool)> = HashMap::new();
    for k in 0..longest {
        // Robots still running at grid time k, and how far each goes by k + 1.
        let alive: Vec<usize> = (0..n).filter(|&i| k < tracks[i].pts.len()).collect();
        if alive.len() < 2 {
            break;
        }
        let ds = |i: usize| {
            let p = &tracks[i].pts;
            p.get(k + 1)
                .map_or(0.0, |b| EVENT_LIPSCHITZ * (b[2] - p[k][2]).abs())
        };
        let most = alive.iter().map(|&i| ds(i)).fold(0.0, f64::max);
        let cell = (within_um + 2.0 * most).max(1e-9);
        cells.clear();
        for &i in &alive {
            let p = tracks[i].pts[k];
            let key = ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64);
            cells.entry(key).or_default().push(i);
        }
        for &i in &alive {
            let p = tracks[i].pts[k];
            let (cx, cy) = ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    let Some(others) = cells.get(&(cx + dx, cy + dy)) else {
                        continue;
                    };
                    for &j in others {
                        if j <= i {
                            continue;
                        }
                        let q = tracks[j].pts[k];
                        let da = (p[0] - q[0]).hypot(p[1] - q[1]);
                        let reach = ds(i) + ds(j);
                        if da > within_um + reach {
                            continue;
                        }
                        let same_time = tracks[i].on_grid(k) && tracks[j].on_grid(k);
                        let e = pair.entry((i, j)).or_insert((false, false));
                        if same_time {
                            for r in [i, j] {
                                let m = &mut out[r].nearest;
                                *m = Some(m.map_or(da, |m: f64| m.min(da)));
                            }
                            if da <= within_um {
                                e.0 = true;
                            }
                        }
                        let (Some(pb), Some(qb)) =
                            (tracks[i].pts.get(k + 1), tracks[j].pts.get(k + 1))
                        else {
                            continue;
                        };
                        let db = (pb[0] - qb[0]).hypot(pb[1] - qb[1]);
                        if 0.5 * (da + db - reach) <= within_um {
                            e.1 = true;
                        }
                    }
                }
            }
        }
    }
    for (&(i, j), &(collided, low)) in &pair {
        for r in [i, j] {
            out[r].collided |= collided;
            out[r].undecided |= low && !collided;
        }
    }
    for a in &mut out {
        a.undecided &= !a.collided;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(from: [f64; 2], v: [f64; 2], t_end: f64, dt: f64) -> Track {
        let speed = v[0].hypot(v[1]);
        let n = (t_end / dt).ceil() as usize;
        let mut pts: Vec<[f64; 3]> = (0..n)
            .map(|k| k as f64 * dt)
            .filter(|&s| s < t_end)
            .map(|s| [from[0] + v[0] * s, from[1] + v[1] * s, speed * s])
            .collect();
        pts.push([
            from[0] + v[0] * t_end,
            from[1] + v[1] * t_end,
            speed * t_end,
        ]);
        Track { dt, t_end, pts }
    }

    #[test]
    fn crossing_at_the_same_time_collides_at_different_times_not() {
        // Both through the origin at t = 10 (speed 1): collide within 20.
        let dt = track_dt(20.0, 1.0, 20.0);
        let a = straight([-10.0, 0.0], [1.0, 0.0], 20.0, dt);
        let b = straight([0.0, -10.0], [0.0, 1.0], 20.0, dt);
        let r = approaches(&[&a, &b], 20.0);
        assert!(r[0].collided && r[1].collided, "{r:?}");
        assert!(r[0].nearest.unwrap() < 1e-9);
        // b 100 s late: at t = 10 it is at (0, -110); its closest approach to a
        // (whose run ends at t = 20, at (10, 0)) is far beyond 20.
        let b = straight([0.0, -110.0], [0.0, 1.0], 200.0, dt);
        let r = approaches(&[&a, &b], 20.0);
        assert!(!r[0].collided && !r[0].undecided, "{r:?}");
        // Parallel 20.5 apart: clear; 19.5 apart: collided.
        let a = straight([0.0, 0.0], [1.0, 0.0], 20.0, dt);
        let b = straight([0.0, 20.5], [1.0, 0.0], 20.0, dt);
        assert!(!approaches(&[&a, &b], 20.0)[0].collided);
        assert!(!approaches(&[&a, &b], 20.0)[0].undecided);
        let b = straight([0.0, 19.5], [1.0, 0.0], 20.0, dt);
        assert!(approaches(&[&a, &b], 20.0)[1].collided);
    }

    #[test]
    fn a_close_pass_between_grid_times_is_not_ruled_out() {
        // Two robots that come within 20 um of each other on a coarse grid
        // (dt = 1 s): the verdict must never be `clear`.
        let dt = 1.0;
        let a = straight([-10.5, 0.0], [1.0, 0.0], 21.0, dt);
        let b = straight([10.5, 25.0], [-1.0, -0.5], 21.0, dt);
        let r = approaches(&[&a, &b], 20.0);
        // Closest approach of these lines (exact): their distance at time s is
        // |(-21 + 2 s, -25 + 0.5 s)|, minimum 19.65... at s ~ 12.5.
        let exact = (0..=210000)
            .map(|k| {
                let s = k as f64 * 1e-4;
                (-21.0 + 2.0 * s).hypot(-25.0 + 0.5 * s)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(exact < 20.0);
        assert!(r[0].collided || r[0].undecided, "{r:?}");
    }
}
