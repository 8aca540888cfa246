//! Inverse map: Newton, with an ODE along a straight physical path for a
//! start, and continuation over pixel grids.

use num_complex::Complex64 as C;
use rayon::prelude::*;

use super::complex::nrm;
use super::error::ScError;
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
    pub fn centre(&self, i: usize, j: usize) -> C {
        C::new(
            self.x0 + (i as f64 + 0.5) * self.pixel,
            self.y1 - (j as f64 + 0.5) * self.pixel,
        )
    }

    /// Continuous pixel coordinates `(i, j)` of a point: the inverse of `centre`,
    /// so pixel centres fall on whole numbers.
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
    pub anchors: &'a [(C, C)],
    pub tol: f64,
}

/// Interior sample points with known images, to start inverse maps.
pub fn anchors(fwd: &Forward) -> Vec<(C, C)> {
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
    anchors.into_par_iter().map(|w| (w, fwd.eval(w))).collect()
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
        let tol = self.inverse_tol();
        let mut w = self.fwd.ig.clamp_virtual(w_guess);
        for _ in 0..30 {
            let (f, d) = self.fwd.eval_der(w);
            let r = z - f;
            if nrm(r) <= tol {
                return Some(w);
            }
            if !d.is_finite() || nrm(d) == 0.0 {
                return None;
            }
            let mut step = r / d;
            // Keep steps local: the series are local and Newton overshoots near corners.
            let lim = 0.25 * self.step_scale(w);
            if nrm(step) > lim {
                step *= lim / nrm(step);
            }
            w = self.fwd.ig.clamp_virtual(w + step);
        }
        let (f, _) = self.fwd.eval_der(w);
        (nrm(z - f) <= 100.0 * tol).then_some(w)
    }

    /// A length scale in w below which the map is nearly linear at w.
    fn step_scale(&self, w: C) -> f64 {
        let mut r = f64::INFINITY;
        for wj in &self.fwd.ig.w {
            r = r.min(nrm(w - wj));
        }
        r.max(1e-3 * r.min(1.0)).clamp(1e-12, 1.0)
    }

    /// Lone-point inverse (internal coordinates).
    pub fn lone(&self, z: C) -> Result<C, ScError> {
        if !self.polygon.contains(z) {
            return Err(ScError::Outside);
        }
        // Nearest anchors first; each distance computed once (a sort that computes
        // them in its comparisons cost more than the integration below).
        let mut order: Vec<(f64, usize)> = self
            .anchors
            .iter()
            .enumerate()
            .map(|(i, a)| (nrm(a.1 - z), i))
            .collect();
        // Only the nearest few are ever tried: select them, then order those (a
        // full sort of thousands of anchors per call was most of its cost).
        let by = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        let near = NEAREST_ANCHORS.min(order.len());
        if near < order.len() {
            order.select_nth_unstable_by(near, by);
        }
        order[..near].sort_by(by);
        let mut tried = 0;
        for k in 0..order.len() {
            if k == near {
                // Every near one failed: the rest, in order.
                order[near..].sort_by(by);
            }
            let ai = order[k].1;
            let (wa, za) = self.anchors[ai];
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
        let w = grid.width;
        let (j0, j1) = (rows.start, rows.end.min(grid.height));
        let mut out: Vec<Option<C>> = vec![None; w * j1.saturating_sub(j0)];
        let mut cross = Vec::new();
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
                let above = if r > 0 { out[(r - 1) * w + i] } else { None };
                let wz = prev
                    .and_then(|g| self.near(z, g))
                    .or_else(|| above.and_then(|g| self.near(z, g)))
                    .or_else(|| self.lone(z).ok());
                out[r * w + i] = wz;
                prev = wz;
            }
        }
        out
    }
}
