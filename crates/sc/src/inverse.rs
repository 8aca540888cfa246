//! Inverse map: Newton, with an ODE along a straight physical path for a
//! start, and continuation over pixel grids.

use num_complex::Complex64 as C;
use rayon::prelude::*;

use super::complex::nrm;
use super::error::ScError;
use super::expansion::Hint;
use super::forward::Forward;
use super::integrand::Shape;
use super::polygon::Polygon;

/// A W x H grid of pixel centres: pixel (i, j) is at
/// (x0 + (i + 0.5) p, y1 - (j + 0.5) p) (row 0 at the top, y up).
#[derive(Debug, Clone, Copy)]
pub struct Grid {
    pub x0: f64,
    pub y1: f64,
    pub pixel: f64,
    pub width: usize,
    pub height: usize,
}

impl Grid {
    #[inline]
    pub fn centre(&self, i: usize, j: usize) -> C {
        C::new(
            self.x0 + (i as f64 + 0.5) * self.pixel,
            self.y1 - (j as f64 + 0.5) * self.pixel,
        )
    }

    /// Continuous pixel coordinates `(i, j)` of a point: the inverse of `centre`,
    /// so pixel centres fall on whole numbers. (Inlined: every table lookup of a
    /// robot's sensors starts here.)
    #[inline]
    pub fn locate(&self, z: C) -> (f64, f64) {
        (
            (z.re - self.x0) / self.pixel - 0.5,
            (self.y1 - z.im) / self.pixel - 0.5,
        )
    }
}

/// What the inverse map needs: the forward map, the polygon, interior
/// points with known images (see `anchors`) and the map's tolerance. All
/// virtual coordinates here are internal ones.
#[derive(Debug, Clone, Copy)]
pub struct Inverse<'a> {
    pub fwd: &'a Forward,
    pub polygon: &'a Polygon,
    pub anchors: &'a Anchors,
    pub tol: f64,
}

/// Interior points `(w, z)` with known images, and their order by `Re z`, so the
/// nearest to a point are found by scanning outwards from it instead of measuring
/// all of them.
#[derive(Debug, Clone, Default)]
pub struct Anchors {
    pub points: Vec<(C, C)>,
    /// Indices of the points with a finite `z`, by `Re z` (then index).
    by_re: Vec<u32>,
    /// Indices of the others (always measured: a NaN sorts anywhere).
    odd: Vec<u32>,
}

impl Anchors {
    pub fn new(points: Vec<(C, C)>) -> Anchors {
        let (mut by_re, odd): (Vec<u32>, Vec<u32>) =
            (0..points.len() as u32).partition(|&i| points[i as usize].1.is_finite());
        by_re.sort_by(|&a, &b| {
            let (x, y) = (points[a as usize].1.re, points[b as usize].1.re);
            x.total_cmp(&y).then(a.cmp(&b))
        });
        Anchors { points, by_re, odd }
    }

    /// The key ordering anchor `i` by its distance from `z` (`f64::total_cmp`'s
    /// order), then by index, as one integer: the distance's order bits above the
    /// index.
    fn key(&self, i: usize, z: C) -> i128 {
        let d = nrm(self.points[i].1 - z).to_bits() as i64;
        // `f64::total_cmp`'s key: flip the magnitude bits of negative values.
        let d = d ^ (((d >> 63) as u64) >> 1) as i64;
        ((d as i128) << 64) | i as i128
    }

    /// The `near` least keys from `z` ([`Anchors::key`]), in order: the same list
    /// as sorting every anchor's key and keeping the first `near`. Points are
    /// taken outwards from `Re z` in `Re z` order, nearer side first, and the scan
    /// stops once both sides are farther in `Re` alone than the `near`-th distance
    /// (with a margin for the rounding of the distances): no point beyond can
    /// come before it.
    fn nearest(&self, z: C, near: usize) -> Vec<i128> {
        let mut best: Vec<i128> = Vec::with_capacity(near + 1);
        let take = |best: &mut Vec<i128>, key: i128| {
            if best.len() == near && best.last().is_none_or(|&l| key > l) {
                return;
            }
            let at = best.partition_point(|&k| k < key);
            best.insert(at, key);
            best.truncate(near);
        };
        for &i in &self.odd {
            take(&mut best, self.key(i as usize, z));
        }
        let re = |k: usize| self.points[self.by_re[k] as usize].1.re;
        let mut hi = self
            .by_re
            .partition_point(|&i| self.points[i as usize].1.re < z.re);
        let mut lo = hi;
        loop {
            let gap_lo = if lo > 0 {
                z.re - re(lo - 1)
            } else {
                f64::INFINITY
            };
            let gap_hi = if hi < self.by_re.len() {
                re(hi) - z.re
            } else {
                f64::INFINITY
            };
            let gap = gap_lo.min(gap_hi);
            if gap == f64::INFINITY {
                break;
            }
            if best.len() == near {
                // (the near-th distance, back from its key's top half)
                let d = best.last().map_or(f64::INFINITY, |&k| {
                    let d = (k >> 64) as i64;
                    f64::from_bits((d ^ (((d >> 63) as u64) >> 1) as i64) as u64)
                });
                if gap > d * (1.0 + 1e-12) {
                    break;
                }
            }
            let k = if gap_lo <= gap_hi {
                lo -= 1;
                lo
            } else {
                hi += 1;
                hi - 1
            };
            take(&mut best, self.key(self.by_re[k] as usize, z));
        }
        best
    }
}

/// Interior sample points with known images, to start inverse maps.
pub fn anchors(fwd: &Forward) -> Anchors {
    let ig = &fwd.ig;
    let mut anchors = Vec::new();
    match ig.shape {
        Shape::Disk => {
            for r in [0.0, 0.3, 0.55, 0.75, 0.88, 0.95] {
                let m = if r == 0.0 { 1 } else { (40.0 * r) as usize + 8 };
                for i in 0..m {
                    let w = C::from_polar(r, std::f64::consts::TAU * i as f64 / m as f64);
                    anchors.push(w);
                }
            }
        }
        Shape::Rect { len } => {
            let m = (len * 6.0).ceil() as usize + 1;
            for i in 0..=m {
                let x = len * (0.02 + 0.96 * i as f64 / m as f64);
                for y in [0.02, 0.1, 0.3, 0.5, 0.7, 0.9, 0.98] {
                    anchors.push(C::new(x, y));
                }
            }
        }
        Shape::Strip { .. } => {
            let (a, b) = (ig.left - 1.0, ig.right + 1.0);
            let m = ((b - a) * 6.0).ceil() as usize + 1;
            for i in 0..=m {
                let x = a + (b - a) * i as f64 / m as f64;
                for y in [0.1, 0.3, 0.5, 0.7, 0.9] {
                    anchors.push(C::new(x, y));
                }
            }
        }
    }
    // Independent evaluations: on rayon's threads, collected in order.
    Anchors::new(anchors.into_par_iter().map(|w| (w, fwd.eval(w))).collect())
}

/// A length scale in w below which the map is nearly linear at w, from w's
/// distance to the nearest prevertex.
#[inline]
fn scale_of(r: f64) -> f64 {
    r.max(1e-3 * r.min(1.0)).clamp(1e-12, 1.0)
}

/// What a run of Newton solves over neighbouring points carries from one to
/// the next, to skip work whose result is already known, never to change it.
/// A pixel's solve starts where its neighbour's ended, at the point whose f and
/// f' that solve's convergence test evaluated: they are kept, and read again
/// for the same `w` (same bits; the evaluation is a pure function). And the
/// distance to the nearest prevertex from the last point it was measured at
/// bounds it below nearby (triangle inequality), so a step surely shorter than
/// the local limit needs no measurement.
#[derive(Debug, Clone, Copy, Default)]
struct Newton {
    /// The last `(w, f(w), f'(w))` evaluated.
    last: Option<(C, C, C)>,
    /// A point and its distance to the nearest prevertex.
    measured: Option<(C, f64)>,
    /// The evaluator's leaf of the last point evaluated.
    hint: Hint,
}

impl Newton {
    #[inline]
    fn eval_der(&mut self, fwd: &Forward, w: C) -> (C, C) {
        if let Some((lw, f, d)) = self.last
            && lw.re.to_bits() == w.re.to_bits()
            && lw.im.to_bits() == w.im.to_bits()
        {
            return (f, d);
        }
        let (f, d) = fwd.eval_der_near(w, &mut self.hint);
        self.last = Some((w, f, d));
        (f, d)
    }

    /// f'(w): the last evaluation's if it was at `w` (a solve that converged
    /// there ended with it), else `Forward::der` (the same bits either way).
    #[inline]
    fn der(&self, fwd: &Forward, w: C) -> C {
        match self.last {
            Some((lw, _, d))
                if lw.re.to_bits() == w.re.to_bits() && lw.im.to_bits() == w.im.to_bits() =>
            {
                d
            }
            _ => fwd.der(w),
        }
    }

    /// Whether a step of length `len` from `w` is surely shorter than
    /// `0.25 scale_of(r(w))`, from the last measured distance alone: by
    /// `r(w) >= r(m) - |w - m|`, less 1e-12 of both terms (far more than their
    /// roundings, so this lower bound holds for the computed distances too),
    /// and the step shorter by a relative 1e-9 than the limit that bound gives.
    /// `true` means the exact test would not limit the step.
    #[inline]
    fn surely_within(&self, w: C, len: f64) -> bool {
        match self.measured {
            Some((m, r)) => {
                let d = nrm(w - m);
                let lower = r - d - 1e-12 * (r + d);
                lower > 1e-12 && len < 0.25 * lower.min(1.0) * (1.0 - 1e-9)
            }
            None => false,
        }
    }

    /// [`scale_of`] at `w`, remembering the distance measured.
    fn step_scale(&mut self, inv: &Inverse, w: C) -> f64 {
        let r = inv.prevertex_distance(w);
        self.measured = Some((w, r));
        scale_of(r)
    }
}

/// Anchors ordered first by `Inverse::lone` (the rest follow, in order, if every one
/// of these fails).
const NEAREST_ANCHORS: usize = 48;

impl Inverse<'_> {
    fn inverse_tol(&self) -> f64 {
        (self.tol * 1e-2).max(1e-13) * self.polygon.diameter
    }

    /// Newton from a guess (internal coordinates).
    pub fn near(&self, z: C, w_guess: C) -> Option<C> {
        self.near_with(z, w_guess, &mut Newton::default())
    }

    /// [`Inverse::near`] with state carried between solves (see [`Newton`]): the
    /// same iterates, bit for bit, with fewer evaluations.
    fn near_with(&self, z: C, w_guess: C, state: &mut Newton) -> Option<C> {
        let tol = self.inverse_tol();
        let mut w = self.fwd.ig.clamp_virtual(w_guess);
        for _ in 0..30 {
            let (f, d) = state.eval_der(self.fwd, w);
            let r = z - f;
            if nrm(r) <= tol {
                return Some(w);
            }
            if !d.is_finite() || nrm(d) == 0.0 {
                return None;
            }
            let mut step = r / d;
            // Keep steps local: the series are local and Newton overshoots near corners.
            if !state.surely_within(w, nrm(step)) {
                let lim = 0.25 * state.step_scale(self, w);
                if nrm(step) > lim {
                    step *= lim / nrm(step);
                }
            }
            w = self.fwd.ig.clamp_virtual(w + step);
        }
        let (f, _) = state.eval_der(self.fwd, w);
        (nrm(z - f) <= 100.0 * tol).then_some(w)
    }

    /// The distance from w to the nearest prevertex.
    fn prevertex_distance(&self, w: C) -> f64 {
        let mut r = f64::INFINITY;
        for wj in &self.fwd.ig.w {
            r = r.min(nrm(w - wj));
        }
        r
    }

    /// Lone-point inverse (internal coordinates).
    pub fn lone(&self, z: C) -> Result<C, ScError> {
        if !self.polygon.contains(z) {
            return Err(ScError::Outside);
        }
        // Nearest anchors first: by distance, then index (`Anchors::key`). Only the
        // nearest few are ever tried: found by a scan outwards from `z` (a
        // selection from every anchor's distance was most of this call's cost).
        let all = self.anchors.points.len();
        let near = NEAREST_ANCHORS.min(all);
        let mut order = self.anchors.nearest(z, near);
        let mut tried = 0;
        for k in 0..all {
            if k == near {
                // Every near one failed: the rest, in order.
                let last = order[near - 1];
                let mut rest: Vec<i128> = (0..all)
                    .map(|i| self.anchors.key(i, z))
                    .filter(|&key| key > last)
                    .collect();
                rest.sort_unstable();
                order.extend(rest);
            }
            let ai = order[k] as u64 as usize;
            let (wa, za) = self.anchors.points[ai];
            if !self.polygon.segment_inside(za, z) {
                continue;
            }
            tried += 1;
            let dz = z - za;
            let mut w = wa;
            let steps = 24;
            let h = 1.0 / steps as f64;
            let rhs = |w: C| dz / self.fwd.der(self.fwd.ig.clamp_virtual(w));
            for _ in 0..steps {
                let k1 = rhs(w);
                let k2 = rhs(w + k1 * (0.5 * h));
                let k3 = rhs(w + k2 * (0.5 * h));
                let k4 = rhs(w + k3 * h);
                w += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
                w = self.fwd.ig.clamp_virtual(w);
            }
            if let Some(w) = self.near(z, w) {
                return Ok(w);
            }
            if tried >= 6 {
                break;
            }
        }
        Err(ScError::NotConverged {
            residual: f64::NAN,
            iterations: tried,
        })
    }

    /// Inverse over the band of rows `rows` of a pixel grid (row-major,
    /// internal coordinates). Each pixel starts Newton from its left
    /// neighbour, else the pixel above (in the band), else the lone-point
    /// inverse.
    pub fn grid_rows(&self, grid: &Grid, rows: std::ops::Range<usize>) -> Vec<Option<C>> {
        self.grid_rows_with_derivative(grid, rows)
            .into_iter()
            .map(|v| v.map(|(w, _)| w))
            .collect()
    }

    /// [`Inverse::grid_rows`] with `f'(w)` at each pixel's `w`: the same bits as
    /// `Forward::der(w)`, read from the evaluation Newton's convergence test
    /// made there (one evaluation per pixel fewer for a caller that needs f').
    pub fn grid_rows_with_derivative(
        &self,
        grid: &Grid,
        rows: std::ops::Range<usize>,
    ) -> Vec<Option<(C, C)>> {
        let (j0, j1) = (rows.start, rows.end.min(grid.height));
        let mut out: Vec<Option<(C, C)>> = vec![None; grid.width * j1.saturating_sub(j0)];
        self.grid_rows_into(grid, j0, &mut out);
        out
    }

    /// [`Inverse::grid_rows_with_derivative`] for the rows from `j0` that `out`
    /// holds (whole rows), written in place (`None` outside the polygon).
    pub fn grid_rows_into(&self, grid: &Grid, j0: usize, out: &mut [Option<(C, C)>]) {
        out.fill(None);
        let w = grid.width;
        if w == 0 {
            return;
        }
        let j1 = (j0 + out.len() / w).min(grid.height);
        let mut cross = Vec::new();
        let mut state = Newton::default();
        for j in j0..j1 {
            let r = j - j0;
            let y = grid.centre(0, j).im;
            self.polygon.row_crossings(y, &mut cross);
            let mut ci = 0;
            let mut prev: Option<C> = None;
            for i in 0..w {
                let z = grid.centre(i, j);
                while ci < cross.len() && cross[ci] < z.re {
                    ci += 1;
                    prev = None;
                }
                if ci % 2 == 0 {
                    continue;
                }
                let above = if r > 0 {
                    out[(r - 1) * w + i].map(|(w, _)| w)
                } else {
                    None
                };
                let wz = prev
                    .and_then(|g| self.near_with(z, g, &mut state))
                    .or_else(|| above.and_then(|g| self.near_with(z, g, &mut state)))
                    .or_else(|| self.lone(z).ok());
                out[r * w + i] = wz.map(|wz| (wz, state.der(self.fwd, wz)));
                prev = wz;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scan outwards from `Re z` finds the same nearest anchors, in the same
    /// order, as sorting every anchor's key: on a lattice (many equal `Re z` and
    /// equal distances, so the index decides), with a NaN and an infinite image,
    /// for points inside, on and beyond the anchors, and every count.
    #[test]
    fn the_scan_finds_the_nearest_anchors_as_a_full_sort_does() {
        let mut points: Vec<(C, C)> = Vec::new();
        for i in 0..40 {
            for j in 0..5 {
                let z = C::new(0.25 * i as f64, 0.5 * j as f64);
                points.push((z, z));
            }
        }
        // a repeated point, a NaN and an infinite one
        points.push((C::new(0.0, 0.0), C::new(2.0, 1.0)));
        points.insert(17, (C::new(0.0, 0.0), C::new(f64::NAN, 0.0)));
        points.insert(60, (C::new(0.0, 0.0), C::new(-f64::NAN, 1.0)));
        points.push((C::new(0.0, 0.0), C::new(f64::INFINITY, 1.0)));
        let anchors = Anchors::new(points);
        let n = anchors.points.len();
        let mut tried = 0;
        for (x, y) in [
            (2.0, 1.0),
            (3.1, 0.7),
            (-5.0, 0.2),
            (40.0, 3.0),
            (9.75, 1.0),
            (0.125, 0.25),
        ] {
            let z = C::new(x, y);
            let mut all: Vec<i128> = (0..n).map(|i| anchors.key(i, z)).collect();
            all.sort_unstable();
            for near in [0, 1, 2, 5, 7, 48, n - 1, n] {
                assert_eq!(
                    anchors.nearest(z, near),
                    all[..near],
                    "z = {z}, {near} nearest"
                );
                tried += 1;
            }
        }
        assert_eq!(tried, 48);
    }
}
