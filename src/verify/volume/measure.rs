//! What a volume robot's expectations ask of its run (closest approaches to
//! targets, closest returns to the start, how far it got) and the path kept for
//! the picture, measured on the dense output at [`PER_STEP`] points a step.
//!
//! Points that cannot change any of them are not evaluated. A step's positions
//! lie within a ball about its start, and move at most a bounded distance from
//! one point to the next, both from the interpolant's coefficients ([`Reach`]);
//! so a step far from every target, not nearer the start than its best return
//! and not farther than the farthest point yet is passed whole, and within a
//! step the points too near the last kept one to be kept are skipped. Where the
//! distance from the start provably grows over a step, only its last point can
//! be the farthest, and where it provably shrinks (every return begun), only
//! its last point can be the closest return. Every bound has a margin far above the rounding of the
//! points, so the results are those of visiting every point, to the bit
//! (`tests` below, against [`measure_every_point`]).

use ode::dopri::Segment;

use crate::resolve::volume::Vec3;

/// Points of the interpolant checked per step.
pub const PER_STEP: usize = 32;

/// What was measured: squared distances (rooted by the caller), and the path.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// Least squared distance to each target.
    pub closest2: Vec<f64>,
    /// Per `away`: the least squared distance to the start after first going
    /// farther (`None`: never did).
    pub returns2: Vec<Option<f64>>,
    /// The largest squared distance from the start.
    pub far2: f64,
    /// Points kept, each at least `keep` from the last kept, and the end.
    pub path: Vec<(f64, Vec3)>,
}

/// What to measure: from `start`, to `targets`, returns after going beyond the
/// squares `beyond` (`simulate::beyond_root`), a path point where it moved
/// `keep` (`None`: no path).
pub struct Queries<'a> {
    pub start: Vec3,
    pub targets: &'a [Vec3],
    pub beyond: &'a [f64],
    pub keep: Option<f64>,
}

struct State {
    m: Measured,
    keep2: f64,
    keep_path: bool,
}

impl State {
    fn new(q: &Queries, path_room: usize) -> State {
        let keep = q.keep.unwrap_or(0.0);
        State {
            m: Measured {
                closest2: vec![f64::INFINITY; q.targets.len()],
                returns2: vec![None; q.beyond.len()],
                far2: 0.0,
                path: Vec::with_capacity(if q.keep.is_some() { path_room } else { 0 }),
            },
            keep2: keep * keep,
            keep_path: q.keep.is_some(),
        }
    }

    /// One point of the path, in time order (`last`: the end, always kept);
    /// whether it was kept.
    #[inline(always)]
    fn visit(&mut self, q: &Queries, t: f64, p: Vec3, last: bool) -> bool {
        let m = &mut self.m;
        for (c, q) in m.closest2.iter_mut().zip(q.targets) {
            *c = c.min((p - q).norm_squared());
        }
        let d2 = (p - q.start).norm_squared();
        m.far2 = m.far2.max(d2);
        for (r, &b) in m.returns2.iter_mut().zip(q.beyond) {
            match r {
                Some(best) => *best = best.min(d2),
                None if d2 > b => *r = Some(d2),
                None => {}
            }
        }
        if self.keep_path
            && (last
                || m.path
                    .last()
                    .is_none_or(|(_, k)| (p - k).norm_squared() >= self.keep2))
        {
            m.path.push((t, p));
            return true;
        }
        false
    }
}

/// The time of point `j` of `seg` (as every measurement of it has computed it).
#[inline]
fn time(seg: &Segment<9>, j: usize) -> f64 {
    seg.t0 + seg.h * j as f64 / PER_STEP as f64
}

/// How far a step's positions reach, from its interpolant's coefficients: with
/// `q(s) = p(s) - c0 = s c1 + s(1-s) c2 + s²(1-s) c3 + s²(1-s)² c4` on
/// `0 <= s <= 1`, `|q| <= r` (the factors at most 1, 1/4, 4/27, 1/16) and
/// `|q'| <= v` (their derivatives at most 1, 1, 1, 0.1925 in size).
struct Reach {
    c0: Vec3,
    c: [Vec3; 4],
    r: f64,
    v: f64,
    /// `|c1| + … + |c4|`: the size of the terms a point's rounding is relative to.
    span: f64,
}

impl Reach {
    fn of(seg: &Segment<9>) -> Reach {
        let k = seg.coefficients();
        let v3 = |i: usize| Vec3::new(k[i][0], k[i][1], k[i][2]);
        let c = [v3(1), v3(2), v3(3), v3(4)];
        let n = c.map(|c| c.norm());
        Reach {
            c0: v3(0),
            c,
            r: n[0] + 0.25 * n[1] + n[2] * (4.0 / 27.0) + 0.0625 * n[3],
            v: n[0] + n[1] + n[2] + 0.2 * n[3],
            span: n[0] + n[1] + n[2] + n[3],
        }
    }

    /// Whether the squared distance from `o` provably grows over the whole step,
    /// by more than `margin` from each point to the next: `(|p - o|²)' =
    /// 2 (u + q) . q'` with `u = c0 - o`, at least `2 D` with `D = u . c1 - |u . c2|
    /// - |u . c3| - 0.2 |u . c4| - r v` (the factors' derivatives bounded as in
    /// `v`), and the points are `1 / PER_STEP` apart in `s`.
    fn grows_from(&self, o: Vec3, margin: f64) -> bool {
        let u = self.c0 - o;
        let [a, b, c, d] = self.c.map(|c| u.dot(&c));
        let lower = a - b.abs() - c.abs() - 0.2 * d.abs() - self.r * self.v;
        2.0 * lower / PER_STEP as f64 > margin
    }

    /// Whether the squared distance from `o` provably shrinks over the whole
    /// step, by more than `margin` from each point to the next: the derivative
    /// of [`Reach::grows_from`] is at most `2 U` with `U = u . c1 + |u . c2| +
    /// |u . c3| + 0.2 |u . c4| + r v`.
    fn shrinks_from(&self, o: Vec3, margin: f64) -> bool {
        let u = self.c0 - o;
        let [a, b, c, d] = self.c.map(|c| u.dot(&c));
        let upper = a + b.abs() + c.abs() + 0.2 * d.abs() + self.r * self.v;
        2.0 * upper / (PER_STEP as f64) < -margin
    }
}

/// Measure `segs` (a run's dense output, up to `t_last`, where it is at `end`)
/// for `q`, visiting only the points that can change the result; `path_room`:
/// the path's expected length.
pub fn measure(
    segs: &[Segment<9>],
    t_last: f64,
    end: Vec3,
    q: &Queries,
    path_room: usize,
) -> Measured {
    let mut st = State::new(q, path_room);
    // Lengths of the problem, for the margins: every bound is widened by a
    // billionth of them, far above the rounding of a point (about 1e-16 of them).
    let scale = q
        .targets
        .iter()
        .map(|t| t.norm())
        .fold(q.start.norm(), f64::max);
    let keep = q.keep.unwrap_or(0.0);
    for seg in segs {
        let n = if time(seg, PER_STEP - 1) < t_last {
            PER_STEP
        } else {
            // The last step runs past a terminal event: not the robot's path.
            (0..PER_STEP).take_while(|&j| time(seg, j) < t_last).count()
        };
        if n == 0 {
            continue;
        }
        let at = |j: usize| {
            #[cfg(test)]
            tests::EVALS.with(|e| e.set(e.get() + 1));
            Vec3::from(seg.eval_head::<3>(time(seg, j)))
        };
        let rch = Reach::of(seg);
        let size = 1.0 + rch.c0.norm() + rch.span + scale;
        let eps = 1e-9 * size;
        // A NaN anywhere fails every test below: the step is visited whole.
        let reach = rch.r + eps;
        let from_start = (rch.c0 - q.start).norm();
        let targets_pass = q
            .targets
            .iter()
            .zip(&st.m.closest2)
            .all(|(t, &c)| (rch.c0 - t).norm() - reach > c.sqrt());
        let returns_pass = q.beyond.iter().zip(&st.m.returns2).all(|(&b, r)| match r {
            None => from_start + reach < b.sqrt(),
            Some(best) => from_start - reach > best.sqrt(),
        });
        let far_pass = from_start + reach < st.m.far2.sqrt();
        // Only the last point can be the farthest of this step.
        let far_last = !far_pass && rch.grows_from(q.start, 1e-9 * size * size);
        // Only the last point can be the closest return of this step, when every
        // return has begun (a robot heading home: each step nearer than the last).
        let returns_last = !returns_pass
            && st.m.returns2.iter().all(Option::is_some)
            && rch.shrinks_from(q.start, 1e-9 * size * size);
        let last_only = far_last || returns_last;
        let whole = !(targets_pass
            && (returns_pass || returns_last)
            && (far_pass || far_last)
            && rch.v.is_finite());
        if whole {
            for j in 0..n {
                st.visit(q, time(seg, j), at(j), false);
            }
            continue;
        }
        // Points of the path: after one at `d` from the last kept, the next `m`
        // are nearer it than `d + m v / PER_STEP` (and rounding): not kept while
        // that is under `keep`.
        let step = rch.v * (1.0 + 1e-9) / PER_STEP as f64;
        // After a point just kept (`d = 0`, no root), how far on the next can
        // be: `ceil((keep - eps) / step)`, once a step.
        let after_kept = {
            let room = keep - eps;
            if room > step {
                let m = (room / step).min(PER_STEP as f64);
                let k = m as usize;
                k + usize::from((k as f64) < m)
            } else {
                1
            }
        };
        let mut j = if st.keep_path {
            0
        } else if last_only {
            n - 1
        } else {
            n
        };
        while j < n {
            let p = at(j);
            let kept = st.visit(q, time(seg, j), p, false);
            let mut next = n;
            if kept {
                next = j + after_kept;
            } else if st.keep_path {
                // The next point, unless the points are much closer than `keep`
                // (else the root and division below, one chain from point to
                // point, cost more than the points they pass): then past the last
                // of them provably within `keep` of the last kept, `ceil(room /
                // step)` on (by truncation: `floor` and `ceil` are calls here).
                next = j + 1;
                if 4.0 * step < keep {
                    let d = st.m.path.last().map_or(0.0, |(_, k)| (p - k).norm());
                    let room = keep - eps - d;
                    if room > step {
                        let m = (room / step).min(PER_STEP as f64);
                        let k = m as usize;
                        next = j + k + usize::from((k as f64) < m);
                    }
                }
            }
            if last_only && j < n - 1 {
                next = next.min(n - 1);
            }
            j = next;
        }
    }
    st.visit(q, t_last, end, true);
    st.m
}

/// [`measure`] by visiting every point: what it must equal.
pub fn measure_every_point(
    segs: &[Segment<9>],
    t_last: f64,
    end: Vec3,
    q: &Queries,
    path_room: usize,
) -> Measured {
    let mut st = State::new(q, path_room);
    for seg in segs {
        for j in 0..PER_STEP {
            let t = time(seg, j);
            // The last step runs past a terminal event: not the robot's path.
            if t >= t_last {
                break;
            }
            st.visit(q, t, Vec3::from(seg.eval_head::<3>(t)), false);
        }
    }
    st.visit(q, t_last, end, true);
    st.m
}

#[cfg(test)]
mod tests {
    use std::cell::Cell;

    use ode::dopri::{self, Method, Options};

    use super::*;
    use crate::verify::volume::robot::Model3;
    use crate::verify::volume::scene::Scene3;

    thread_local! {
        /// Points [`measure`] evaluated.
        pub static EVALS: Cell<usize> = const { Cell::new(0) };
    }

    /// A Maxwell fisheye's light, `I = (1 + r² / R²) / 2` about the origin
    /// (orbits through the start), and a kink: brighter by a third for `x > 300`.
    struct Fisheye;
    const R: f64 = 800.0;
    impl Scene3 for Fisheye {
        fn intensity(&self, p: Vec3) -> f64 {
            let kink = if p.x > 300.0 {
                (p.x - 300.0) / 900.0
            } else {
                0.0
            };
            0.5 * (1.0 + p.norm_squared() / (R * R)) + kink
        }
        fn intensity_grad(&self, p: Vec3) -> (f64, Vec3) {
            let kink = if p.x > 300.0 { 1.0 / 900.0 } else { 0.0 };
            (self.intensity(p), p / (R * R) + Vec3::x() * kink)
        }
        fn extent_um(&self) -> [[f64; 2]; 3] {
            [[-2e3, 2e3]; 3]
        }
    }

    fn bits(m: &Measured) -> Vec<u64> {
        let mut b: Vec<u64> = m.closest2.iter().map(|x| x.to_bits()).collect();
        b.extend(m.returns2.iter().map(|r| r.map_or(u64::MAX, f64::to_bits)));
        b.push(m.far2.to_bits());
        for (t, p) in &m.path {
            b.push(t.to_bits());
            b.extend(p.iter().map(|x| x.to_bits()));
        }
        b
    }

    /// Finite and point robots on both methods, cut anywhere in a step, with
    /// targets on and off their paths, returns of every size and paths kept
    /// coarse and fine: [`measure`] gives every bit [`measure_every_point`] does,
    /// evaluating fewer points.
    #[test]
    fn measuring_only_the_points_that_matter_gives_every_points_result() {
        let (mut cases, mut fast, mut all) = (0, [0, 0], [0, 0]);
        for (m, model) in [
            (Method::DormandPrince54, Model3::finite(25.0, 10.0)),
            (Method::BogackiShampine32, Model3::finite(25.0, 10.0)),
            (Method::DormandPrince54, Model3::geodesic(25.0)),
        ] {
            let opts = Options {
                rtol: 1e-7,
                atol: 1e-7,
                max_step: 40.0,
                method: m,
                ..Default::default()
            };
            for i in 0..6 {
                let a = i as f64 * 0.9;
                let start = Vec3::new(500.0 + 40.0 * i as f64, 20.0 * a, -30.0);
                let heading = Vec3::new(-a.sin(), a.cos(), 0.3 * a.sin()).normalize();
                let y0 = Model3::state(start, heading);
                let rhs = |_: f64, y: &[f64; 9]| model.rhs(&Fisheye, y);
                let sol = dopri::integrate(rhs, 0.0, y0, 200.0, &opts, &mut []);
                let ends = sol.segments.len();
                let on = Vec3::from(sol.segments[ends / 2].eval_head::<3>(90.0));
                let targets = [start, on, Vec3::new(0.0, 0.0, 900.0), on * 1.01];
                let beyond = [0.0, 5.0, 300.0, 2e4].map(|a: f64| a * a);
                for cut in [1.0, 0.37, 1e-9] {
                    // Ends inside the last step, as at a terminal event.
                    let last = sol.segments[ends - 1];
                    let t_last = last.t0 + cut * last.h;
                    let end = Vec3::from(last.eval_head::<3>(t_last));
                    for keep in [None, Some(0.01), Some(2.0), Some(500.0)] {
                        for nt in [0, 1, 4] {
                            let q = Queries {
                                start,
                                targets: &targets[..nt],
                                beyond: &beyond[..nt.min(4)],
                                keep,
                            };
                            EVALS.with(|e| e.set(0));
                            let a = measure(&sol.segments, t_last, end, &q, 0);
                            fast[usize::from(keep.is_some())] += EVALS.with(|e| e.get());
                            let b = measure_every_point(&sol.segments, t_last, end, &q, 0);
                            all[usize::from(keep.is_some())] += (ends - 1) * PER_STEP;
                            assert_eq!(
                                bits(&a),
                                bits(&b),
                                "{m:?} robot {i} cut {cut} keep {keep:?} targets {nt}"
                            );
                            assert!(!b.path.is_empty() || keep.is_none());
                            cases += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(cases, 3 * 6 * 3 * 4 * 3);
        // Not vacuous: without a path most points are passed, with one some.
        assert!(
            2 * fast[0] < all[0],
            "{fast:?} points evaluated of about {all:?}"
        );
        assert!(
            fast[1] < all[1],
            "{fast:?} points evaluated of about {all:?}"
        );
    }
}
