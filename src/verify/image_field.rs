//! The field as a robot on the projector sees it: the emitted 8-bit image, turned
//! back into intensity by the projector calibration (its response, times the flat
//! field at each pixel), convolved with the optics'
//! point spread (`projector blur`), and interpolated bilinearly between pixel
//! centres.
//!
//! A motor's photovoltaic cell (`robot sensor`) sees the exact mean of that
//! interpolant over an axis-aligned box, in O(1) from three prefix tables (see
//! [`ImageField::box_mean`]). A cell turning with the robot is replaced by the
//! axis-aligned box with the same second moments: the square itself (a square's
//! second-moment tensor is isotropic, `s^2/12` in every direction), and for a disk
//! of diameter `s` the square of side `s sqrt(3)/2` (`s^2/16` in every direction).
//! Means of constant, linear and quadratic fields are then exactly those of the
//! turned cell; the first difference is of fourth order in the cell size (and, on
//! the piecewise-bilinear interpolant, of the order of its own interpolation error
//! `p^2/8 |I''|`, `p` the pixel).

use super::robot::{Kind, Model};
use super::scene::Scene;
use crate::geometry::WallIndex;
use crate::projector::Calibration;
use crate::resolve::program::{Field, Sensor, SensorShape};
use ode::dopri::StepBound;
use std::sync::OnceLock;

pub struct ImageField {
    grid: sc::Grid,
    width: usize,
    height: usize,
    /// The last pixel centre's coordinates, `(width - 1, height - 1)` as `f64` (what
    /// a position is clamped to), and the first index of the last cell
    /// (`width - 2`, `height - 2`, at least 0), kept: converting them per lookup
    /// was a fifth of its cost.
    last: (f64, f64),
    last_cell: (u32, u32),
    /// Per pixel centre `(i, j)`, row-major from the top: the intensity `v` the
    /// sample receives.
    values: Vec<f64>,
    /// Per pixel centre: `[S, C, R]`, `S = int_0^i int_0^j u`, `C = int_0^j u(i, y) dy`
    /// and `R = int_0^i u(x, j) dx`, `u` the bilinear interpolant, in pixel units
    /// (pixel centres on whole numbers). Only box means read them: built on the
    /// first, so the frames of a time field seen by point motors never pay for
    /// them ([`prefix_tables`]). Kept with the pixel's value, `[S, C, R, v]`: a
    /// box corner reads its four nodes from one table.
    prefix: OnceLock<Vec<[f64; 4]>>,
    /// Region boundaries and their open sides, as on the analytic field, each
    /// boundary indexed for its distance where that helps.
    walls: Vec<(Vec<[f64; 2]>, Vec<usize>)>,
    indexed: Vec<Option<WallIndex>>,
}

/// `int_0^t (1 - s) ds` and `int_0^t s ds`: a linear interpolant's weights, integrated.
fn g(t: f64) -> f64 {
    t - 0.5 * t * t
}
fn h(t: f64) -> f64 {
    0.5 * t * t
}

impl ImageField {
    pub fn new(field: &Field, gray8: &[u8], cal: &Calibration) -> ImageField {
        let walls = field
            .regions
            .iter()
            .map(|r| (r.polygon.clone(), r.exits.iter().map(|x| x.side).collect()))
            .collect();
        // What the sample receives: each gray level's light (the response), times
        // the flat field there.
        let lut: Vec<f64> = (0..256)
            .map(|g| cal.intensity(f64::from(g), 255.0))
            .collect();
        ImageField::from_intensity(
            field.pixel_grid(),
            gray8
                .iter()
                .enumerate()
                .map(|(k, &g)| lut[g as usize] * cal.flat_at(k))
                .collect(),
            field.projector.blur_um / field.pixel_um,
            walls,
        )
    }

    /// An image from the intensity of each pixel (row-major from the top), blurred by
    /// a Gaussian of `blur_px` pixels ([`gaussian_blur`]).
    pub fn from_intensity(
        grid: sc::Grid,
        mut values: Vec<f64>,
        blur_px: f64,
        walls: Vec<(Vec<[f64; 2]>, Vec<usize>)>,
    ) -> ImageField {
        let (width, height) = (grid.width, grid.height);
        assert_eq!(values.len(), width * height);
        if blur_px > 0.0 {
            gaussian_blur(&mut values, width, height, blur_px);
        }
        // Cell indices are `u32` (cheaper to convert than `usize`).
        assert!(
            width < 1 << 31 && height < 1 << 31,
            "an image of {width} x {height}"
        );
        ImageField {
            grid,
            width,
            height,
            last: ((width - 1) as f64, (height - 1) as f64),
            last_cell: (
                width.saturating_sub(2) as u32,
                height.saturating_sub(2) as u32,
            ),
            values,
            prefix: OnceLock::new(),
            indexed: walls.iter().map(|(w, _)| WallIndex::new(w)).collect(),
            walls,
        }
    }

    /// The prefix tables, built on first use.
    fn prefix(&self) -> &[[f64; 4]] {
        self.prefix.get_or_init(|| {
            prefix_tables(&self.values, self.width, self.height)
                .into_iter()
                .zip(&self.values)
                .map(|([s, c, r], &v)| [s, c, r, v])
                .collect()
        })
    }

    /// The pixel grid the image is read on.
    pub fn grid(&self) -> &sc::Grid {
        &self.grid
    }

    /// The intensity the sample receives at pixel centre `(i, j)`.
    pub fn pixel(&self, i: usize, j: usize) -> f64 {
        self.values[j * self.width + i]
    }

    /// Continuous pixel coordinates of `p`: `sc::Grid::locate`'s, inline (the
    /// call was not: another crate's), the same operations.
    fn locate(&self, p: [f64; 2]) -> (f64, f64) {
        let g = &self.grid;
        ((p[0] - g.x0) / g.pixel - 0.5, (g.y1 - p[1]) / g.pixel - 0.5)
    }

    /// Continuous pixel coordinates of `p`, clamped to the pixel centres.
    fn clamped(&self, p: [f64; 2]) -> (f64, f64) {
        let (fx, fy) = self.locate(p);
        (fx.clamp(0.0, self.last.0), fy.clamp(0.0, self.last.1))
    }

    /// The cell holding `(fx, fy)` (inside the centres): its four nodes' indices,
    /// top-left first, row by row, and the position in it.
    fn cell_at(&self, fx: f64, fy: f64) -> ([usize; 4], f64, f64) {
        // `as u32` truncates toward zero and saturates: for `fx >= 0` the floor,
        // below 0 (or NaN) 0, as `floor` then `as` gave, without libm's call (the
        // target has no rounding instruction); every index fits (`from_intensity`).
        let i = (fx as u32).min(self.last_cell.0);
        let j = (fy as u32).min(self.last_cell.1);
        // The next node right (below), or the same one on an image one pixel wide (high).
        let di = usize::from(self.width > 1);
        let dj = if self.height > 1 { self.width } else { 0 };
        let k = j as usize * self.width + i as usize;
        (
            [k, k + di, k + dj, k + dj + di],
            fx - f64::from(i),
            fy - f64::from(j),
        )
    }

    /// The four neighbouring pixel centres and the position between them.
    fn cell(&self, p: [f64; 2]) -> ([f64; 4], f64, f64) {
        let (fx, fy) = self.clamped(p);
        let (k, tx, ty) = self.cell_at(fx, fy);
        (k.map(|k| self.values[k]), tx, ty)
    }

    /// One coordinate of a corner of a box (pixel units) as [`ImageField::corner`]
    /// reads it: clamped to the centres, its cell and the position in it, the
    /// integrated weights there, and the excess beyond the centres. A box's four
    /// corners share two of each.
    #[inline(always)]
    fn axis(v: f64, last: f64, last_cell: u32) -> Axis {
        let c = v.clamp(0.0, last);
        // (as `cell_at`: truncation is the floor here, every index fits)
        let i = (c as u32).min(last_cell);
        let t = c - f64::from(i);
        Axis {
            i,
            t,
            g: g(t),
            h: h(t),
            e: v - c,
        }
    }

    /// `F(X, Y) = int_0^X int_0^Y u` at the corner `(X, Y)` (pixel units), its
    /// coordinates read by [`ImageField::axis`]; `u` the interpolant extended as it
    /// is read: constant beyond the outermost pixel centres.
    #[inline(always)]
    fn corner(&self, prefix: &[[f64; 4]], x: &Axis, y: &Axis) -> f64 {
        // The next node right (below), or the same one on an image one pixel wide (high).
        let di = usize::from(self.width > 1);
        let dj = if self.height > 1 { self.width } else { 0 };
        let k = y.i as usize * self.width + x.i as usize;
        // `[S, C, R, v]` at each node.
        let (a, b, c, d) = (
            prefix[k],
            prefix[k + di],
            prefix[k + dj],
            prefix[k + dj + di],
        );
        let (tx, ty) = (x.t, y.t);
        let (gx, hx, gy, hy) = (x.g, x.h, y.g, y.h);
        let f = a[0]
            + a[1] * gx
            + b[1] * hx
            + a[2] * gy
            + c[2] * hy
            + a[3] * gx * gy
            + b[3] * hx * gy
            + c[3] * gx * hy
            + d[3] * hx * hy;
        let (ex, ey) = (x.e, y.e);
        if ex == 0.0 && ey == 0.0 {
            return f;
        }
        // Beyond the centres: the edge column (row) integral times the excess.
        let col = (1.0 - tx) * (a[1] + a[3] * gy + c[3] * hy) + tx * (b[1] + b[3] * gy + d[3] * hy);
        let row = (1.0 - ty) * (a[2] + a[3] * gx + b[3] * hx) + ty * (c[2] + c[3] * gx + d[3] * hx);
        let u = (a[3] * (1.0 - tx) + b[3] * tx) * (1.0 - ty) + (c[3] * (1.0 - tx) + d[3] * tx) * ty;
        f + ex * col + ey * row + ex * ey * u
    }

    /// The exact mean of the interpolant over the axis-aligned square of half-side
    /// `half` (µm) centred on `p`: `F` at its four corners, whose two `x` and two
    /// `y` are each read once.
    pub fn box_mean(&self, p: [f64; 2], half: f64) -> f64 {
        let a = half / self.grid.pixel;
        if a <= 0.0 {
            return self.intensity(p);
        }
        let (fx, fy) = self.locate(p);
        let (lx, ly) = self.last;
        let (cx, cy) = self.last_cell;
        let (x0, x1) = (Self::axis(fx - a, lx, cx), Self::axis(fx + a, lx, cx));
        let (y0, y1) = (Self::axis(fy - a, ly, cy), Self::axis(fy + a, ly, cy));
        let prefix = self.prefix();
        let f = self.corner(prefix, &x1, &y1)
            - self.corner(prefix, &x0, &y1)
            - self.corner(prefix, &x1, &y0)
            + self.corner(prefix, &x0, &y0);
        f / (4.0 * a * a)
    }
}

/// A corner's coordinate as the prefix integrals read it ([`ImageField::axis`]).
struct Axis {
    i: u32,
    t: f64,
    g: f64,
    h: f64,
    e: f64,
}

/// `[S, C, R]` of [`ImageField`]'s prefix tables from the pixel values, row by
/// row: C down each column, then R and S along the row (S is the row prefix of
/// C: trapezoid, exact, as C is linear between columns). Each sum is the one
/// the per-pixel loop before it made, in the same order (`old_tables` in the
/// tests), without its tests of the first row and column per pixel.
fn prefix_tables(values: &[f64], width: usize, height: usize) -> Vec<[f64; 3]> {
    let mut t = vec![[0.0; 3]; values.len()];
    for j in 0..height {
        let (done, rest) = t.split_at_mut(j * width);
        let row = &mut rest[..width];
        let v = &values[j * width..(j + 1) * width];
        if j > 0 {
            let (up, vu) = (
                &done[(j - 1) * width..],
                &values[(j - 1) * width..j * width],
            );
            for i in 0..width {
                row[i][1] = up[i][1] + 0.5 * (vu[i] + v[i]);
            }
        }
        for i in 1..width {
            let c = row[i][1];
            let prev = row[i - 1];
            row[i][2] = prev[2] + 0.5 * (v[i - 1] + v[i]);
            row[i][0] = prev[0] + 0.5 * (prev[1] + c);
        }
    }
    t
}

/// Steps of a robot on the image that end where its light's next kink is. The
/// interpolant is bilinear inside each cell between pixel centres and only C0 across
/// their grid lines, so a point motor's drive has a kink whenever the motor crosses one
/// (a box-mean sensor's, C1, whenever an edge of its box does; the point robot's
/// gradient jumps there). A step straddling a kink makes the error control reject and
/// shrink steps until the kink falls into a sliver; a step that ends just past it
/// sees a polynomial right-hand side and can be long and accurate. Each probe (motor,
/// or its box's edges; the centre of a point robot) is followed along its velocity from
/// the step's start, and the step ends [`KINK_PAST`] pixels past the first line one
/// of them reaches; a line nearer than [`KINK_SKIP`] ahead is let through (a step
/// that ended just short of it straddles it by no more). Larger margins merge more
/// nearby kinks into one step but straddle them further from its ends: the
/// end-point error grew about in proportion (0.02 px: 20 times the error of these,
/// bench/README.md). The bound only shortens steps (`ode::dopri::StepBound`): a
/// crossing predicted wrongly (the path curves) costs rejections, not accuracy.
pub fn kink_bound(grid: &sc::Grid, model: &Model) -> StepBound {
    let (x0, y1, px) = (grid.x0, grid.y1, grid.pixel);
    let d = match model.kind {
        Kind::FiniteWidth { half_width } => half_width,
        Kind::Geodesic => 0.0,
    };
    // Offsets (pixels) of the kinks' carriers from each motor, along x and along y.
    let half = match (model.kind, model.sensor) {
        (Kind::FiniteWidth { .. }, Some(c)) => sensor_half(c) / px,
        _ => 0.0,
    };
    let at = (x0, y1, px, d);
    // Fixed-length offsets, so each bound's loops unroll (over heap vectors they
    // were a tenth of an image step): the same operations in the same order.
    match (d > 0.0, half > 0.0) {
        (true, true) => bound_over(at, [1.0, -1.0], [-half, half]),
        (true, false) => bound_over(at, [1.0, -1.0], [0.0]),
        (false, true) => bound_over(at, [0.0], [-half, half]),
        (false, false) => bound_over(at, [0.0], [0.0]),
    }
}

/// [`kink_bound`] for motors at `sides` (times the half-width `at.3`) and kink
/// carriers at `edges` pixels from each, on the grid `at` = `(x0, y1, pixel, d)`.
fn bound_over<const M: usize, const E: usize>(
    (x0, y1, px, d): (f64, f64, f64, f64),
    motors: [f64; M],
    edges: [f64; E],
) -> StepBound {
    StepBound(std::sync::Arc::new(move |_t, y, f| {
        // At a step's start: the heading of the last stage's evaluation, remembered.
        let (sin, cos) = super::robot::heading_sin_cos(y[2]);
        let mut tau = f64::INFINITY;
        for side in motors {
            // Motor at p + side d (-sin, cos), moving at p' + side d theta' (-cos, -sin).
            let mx = y[0] - side * d * sin;
            let my = y[1] + side * d * cos;
            let vx = f[0] - side * d * f[2] * cos;
            let vy = f[1] - side * d * f[2] * sin;
            // Continuous pixel coordinates (centres on whole numbers; rows downward).
            let (u, v) = ((mx - x0) / px - 0.5, (y1 - my) / px - 0.5);
            let (wu, wv) = (vx / px, -vy / px);
            for e in edges {
                tau = tau.min(next_line(u + e, wu)).min(next_line(v + e, wv));
            }
        }
        tau
    }))
}

/// Lines (whole numbers) nearer than this ahead of a probe (in grid cells: pixels,
/// or a volume's voxels) are let through.
pub const KINK_SKIP: f64 = 2e-4;
/// A step ends this far (grid cells) past the line it is bounded by.
pub const KINK_PAST: f64 = 5e-4;

/// Time for a coordinate `u` moving at `w` to pass [`KINK_PAST`] beyond the next whole
/// number more than [`KINK_SKIP`] ahead: the kink bound of the image's robots, and
/// of the slices' (`verify::volume::kinks`, one plane per coordinate).
pub(crate) fn next_line(u: f64, w: f64) -> f64 {
    let dist = if w > 0.0 {
        floor(u + KINK_SKIP) + 1.0 - u
    } else if w < 0.0 {
        u - (ceil(u - KINK_SKIP) - 1.0)
    } else {
        return f64::INFINITY;
    };
    (dist + KINK_PAST) / w.abs()
}

/// `x.floor()` by truncation (`as i64`), without libm's call (the target has no
/// rounding instruction): the same number for every `|x| < 2^52` but `-0.0`
/// (`0.0` here), which `next_line` only adds 1 to; libm's beyond.
fn floor(x: f64) -> f64 {
    if x.abs() < 4.0e15 {
        let t = x as i64 as f64;
        if t > x { t - 1.0 } else { t }
    } else {
        x.floor()
    }
}

/// `x.ceil()` as [`floor`] (`0.0` for `-1 < x <= -0.0`, where `ceil` gives
/// `-0.0`; `next_line` only subtracts 1 from it).
fn ceil(x: f64) -> f64 {
    if x.abs() < 4.0e15 {
        let t = x as i64 as f64;
        if t < x { t + 1.0 } else { t }
    } else {
        x.ceil()
    }
}

/// Half the side of the axis-aligned box a sensor is read as (module docs).
fn sensor_half(sensor: Sensor) -> f64 {
    match sensor.shape {
        SensorShape::Square => 0.5 * sensor.size_um,
        SensorShape::Disk => 0.25 * 3f64.sqrt() * sensor.size_um,
    }
}

/// Convolve an image (row-major, `width x height`) with a Gaussian of `sigma` pixels,
/// separably. The kernel is the discrete Gaussian on `-m ..= m`, `m = ceil(7 sigma)`
/// (tails below 1e-10), whose width parameter is solved so that its variance is
/// exactly `sigma^2` (from `sigma` = 1 px up it is the sampled Gaussian to 1e-7
/// relative, far closer above; below 1 px, sampling alone would get the variance
/// wrong): so a linear field is unchanged and `x^2` gains
/// exactly `sigma^2` at the pixel centres. Beyond the frame the edge pixel is
/// repeated, as the image is read beyond its outermost pixel centres; within `m`
/// pixels of the frame the blur is therefore not that of a dark surround.
pub fn gaussian_blur(values: &mut [f64], width: usize, height: usize, sigma: f64) {
    let kernel = gaussian_kernel(sigma);
    let m = (kernel.len() / 2) as isize;
    let mut line = Vec::new();
    let mut pass = |values: &mut [f64], n: usize, stride: usize, lines: usize, step: usize| {
        for l in 0..lines {
            // The line padded by `m` repeated edge pixels each side: no clamping in
            // the inner loop (same terms, same order, same sums).
            line.clear();
            line.extend(
                (-m..n as isize + m)
                    .map(|k| values[l * step + k.clamp(0, n as isize - 1) as usize * stride]),
            );
            for k in 0..n {
                let mut acc = 0.0;
                for (w, v) in kernel.iter().zip(&line[k..k + kernel.len()]) {
                    acc += w * v;
                }
                values[l * step + k * stride] = acc;
            }
        }
    };
    pass(values, width, 1, height, width);
    pass(values, height, width, width, 1);
}

/// The weights of [`gaussian_blur`]'s kernel, `2m + 1` of them, summing to 1, with
/// variance `sigma^2`.
pub fn gaussian_kernel(sigma: f64) -> Vec<f64> {
    let m = (7.0 * sigma).ceil().max(1.0) as i64;
    let weights = |tau: f64| -> Vec<f64> {
        let w: Vec<f64> = (-m..=m)
            .map(|k| (-((k * k) as f64) / (2.0 * tau * tau)).exp())
            .collect();
        let sum: f64 = w.iter().sum();
        w.into_iter().map(|x| x / sum).collect()
    };
    let variance = |w: &[f64]| -> f64 {
        w.iter()
            .enumerate()
            .map(|(k, x)| x * ((k as i64 - m) as f64).powi(2))
            .sum()
    };
    // The variance grows monotonically with tau, from 0 towards m (m + 1)/3; at
    // tau = 2 sigma + 1 it already exceeds sigma^2.
    let (mut lo, mut hi) = (1e-3 * sigma, 2.0 * sigma + 1.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if variance(&weights(mid)) < sigma * sigma {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    weights(0.5 * (lo + hi))
}

impl Scene for ImageField {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        let ([a, b, c, d], tx, ty) = self.cell(p);
        (a * (1.0 - tx) + b * tx) * (1.0 - ty) + (c * (1.0 - tx) + d * tx) * ty
    }

    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let ([a, b, c, d], tx, ty) = self.cell(p);
        let v = (a * (1.0 - tx) + b * tx) * (1.0 - ty) + (c * (1.0 - tx) + d * tx) * ty;
        let dx = ((b - a) * (1.0 - ty) + (d - c) * ty) / self.grid.pixel;
        // Rows count downward, physical y upward.
        let dy = -((c - a) * (1.0 - tx) + (d - b) * tx) / self.grid.pixel;
        (v, [dx, dy])
    }

    fn pure_lookups(&self) -> bool {
        true
    }

    /// The axis-aligned box with the cell's second moments (module docs).
    fn patch_mean(&self, p: [f64; 2], sensor: Sensor, _heading: f64) -> f64 {
        self.box_mean(p, sensor_half(sensor))
    }

    fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        self.walls
            .iter()
            .zip(&self.indexed)
            .map(|((w, x), ix)| match ix {
                Some(ix) => ix.wall_clearance(|k| x.contains(&k), p),
                None => crate::geometry::wall_clearance(w, |k| x.contains(&k), p),
            })
            .reduce(f64::max)
    }

    fn inside(&self, p: [f64; 2]) -> Option<f64> {
        if self.walls.iter().all(|(_, x)| x.is_empty()) {
            return None;
        }
        self.walls
            .iter()
            .zip(&self.indexed)
            .map(|((w, _), ix)| match ix {
                Some(ix) => ix.signed_distance(p),
                None => crate::geometry::signed_distance(w, p),
            })
            .reduce(f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncating_floor_and_ceil_are_libms_where_next_line_reads_them() {
        // Whole numbers, their neighbours to the last bit, halves, both signs, huge
        // values and NaN: the same number (zero's sign aside, as documented), and the
        // same `floor + 1` and `ceil - 1` that `next_line` computes.
        let mut xs = vec![0.0, -0.0, 1e-300, -1e-300, 4.5e15, -4.5e15, 1e300, f64::NAN];
        for k in -3000..3000 {
            let w = k as f64;
            for x in [w, w + 0.5, w + KINK_SKIP, w - KINK_SKIP] {
                xs.extend([x, x.next_up(), x.next_down()]);
            }
        }
        for x in xs {
            let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
            assert!(same(floor(x), x.floor()), "floor {x}");
            assert!(same(ceil(x), x.ceil()), "ceil {x}");
            assert_eq!(
                (floor(x) + 1.0).to_bits(),
                (x.floor() + 1.0).to_bits(),
                "{x}"
            );
            assert_eq!((ceil(x) - 1.0).to_bits(), (x.ceil() - 1.0).to_bits(), "{x}");
        }
    }

    /// The kink bound as it was before its offsets were fixed-length arrays: the
    /// motors' and edges' offsets in heap vectors.
    fn old_kink_bound(grid: &sc::Grid, model: &Model) -> StepBound {
        let (x0, y1, px) = (grid.x0, grid.y1, grid.pixel);
        let d = match model.kind {
            Kind::FiniteWidth { half_width } => half_width,
            Kind::Geodesic => 0.0,
        };
        let edges: Vec<f64> = match (model.kind, model.sensor) {
            (Kind::FiniteWidth { .. }, Some(c)) => {
                let a = sensor_half(c) / px;
                if a > 0.0 { vec![-a, a] } else { vec![0.0] }
            }
            _ => vec![0.0],
        };
        let motors: Vec<f64> = if d > 0.0 { vec![1.0, -1.0] } else { vec![0.0] };
        StepBound(std::sync::Arc::new(move |_t, y, f| {
            let (sin, cos) = y[2].sin_cos();
            let mut tau = f64::INFINITY;
            for &side in &motors {
                let mx = y[0] - side * d * sin;
                let my = y[1] + side * d * cos;
                let vx = f[0] - side * d * f[2] * cos;
                let vy = f[1] - side * d * f[2] * sin;
                let (u, v) = ((mx - x0) / px - 0.5, (y1 - my) / px - 0.5);
                let (wu, wv) = (vx / px, -vy / px);
                for &e in &edges {
                    tau = tau.min(next_line(u + e, wu)).min(next_line(v + e, wv));
                }
            }
            tau
        }))
    }

    #[test]
    fn kink_bounds_are_the_old_ones_bit_for_bit() {
        // Point and finite robots, without a sensor, with a square and a disk cell
        // and with one of size 0; states and velocities over every direction,
        // on and beside grid lines, at rest and turning.
        let grid = sc::Grid {
            x0: -13.7,
            y1: 21.1,
            pixel: 3.3,
            width: 61,
            height: 37,
        };
        let sensor = |shape, size_um| Sensor { shape, size_um };
        let mut models = vec![Model::geodesic(2.0), Model::finite(2.0, 5.0)];
        for c in [
            sensor(SensorShape::Square, 4.0),
            sensor(SensorShape::Disk, 4.0),
            sensor(SensorShape::Square, 0.0),
        ] {
            models.push(Model::finite(2.0, 5.0).with_sensor(c));
            models.push(Model::geodesic(2.0).with_sensor(c));
        }
        let mut n = 0;
        for m in &models {
            let (new, old) = (kink_bound(&grid, m), old_kink_bound(&grid, m));
            for k in 0..400 {
                let a = k as f64 * 0.37;
                let x = grid.x0 + 3.3 * (k % 23) as f64 + [0.0, 1e-12, 1.65][k % 3];
                let y = grid.y1 - 3.3 * (k % 17) as f64 - [0.0, 2e-12, 0.8][k % 3];
                let state = [x, y, a, 0.0];
                let speed = [0.0, 1.3, 20.0][k % 3];
                let turn = [0.0, 0.05, -0.4][(k / 3) % 3];
                let f = [speed * a.cos(), speed * a.sin(), turn, speed];
                let (b, c) = ((new.0)(0.0, &state, &f), (old.0)(0.0, &state, &f));
                assert_eq!(b.to_bits(), c.to_bits(), "{m:?} {state:?} {f:?}");
                n += usize::from(b.is_finite());
            }
        }
        assert!(n > 2000, "{n} finite bounds");
    }

    /// The cell lookup as it was before `locate` was inlined and the bounds kept:
    /// `sc::Grid::locate`, clamps and indices computed per lookup.
    fn old_cell(f: &ImageField, p: [f64; 2]) -> ([f64; 4], f64, f64) {
        let (fx, fy) = f.grid.locate(sc::Complex64::new(p[0], p[1]));
        let (fx, fy) = (
            fx.clamp(0.0, (f.width - 1) as f64),
            fy.clamp(0.0, (f.height - 1) as f64),
        );
        let i = (fx.floor() as usize).min(f.width.saturating_sub(2));
        let j = (fy.floor() as usize).min(f.height.saturating_sub(2));
        let (i1, j1) = ((i + 1).min(f.width - 1), (j + 1).min(f.height - 1));
        let n = |i: usize, j: usize| f.values[j * f.width + i];
        (
            [n(i, j), n(i1, j), n(i, j1), n(i1, j1)],
            fx - i as f64,
            fy - j as f64,
        )
    }

    /// Every lookup reads the nodes and position the old one did, bit for bit:
    /// inside, on centres and cell edges and their neighbours to the last bit,
    /// beyond every side, NaN, on images one pixel wide or high.
    #[test]
    fn lookups_are_the_old_ones_bit_for_bit() {
        for (w, h) in [(1, 1), (1, 7), (7, 1), (2, 2), (61, 37)] {
            let grid = sc::Grid {
                x0: -13.7,
                y1: 21.1,
                pixel: 3.3,
                width: w,
                height: h,
            };
            let v: Vec<f64> = (0..w * h).map(|k| (k as f64 * 0.917).sin() + 2.0).collect();
            let f = ImageField::from_intensity(grid, v, 0.0, Vec::new());
            let mut ps = vec![[f64::NAN, 0.0], [0.0, f64::NAN], [1e300, -1e300]];
            for a in -40..(w as i32 + 40) {
                for b in [-3.0, 0.5, 7.25, 1e9] {
                    let c = grid.centre(0, 0);
                    let x = c.re + 0.5 * f64::from(a) * grid.pixel;
                    for x in [x, x.next_up(), x.next_down(), x + 0.3] {
                        ps.push([x, b]);
                        ps.push([b, x]);
                        ps.push([x, c.im - 0.37 * f64::from(a) * grid.pixel]);
                    }
                }
            }
            let bits = |(n, tx, ty): ([f64; 4], f64, f64)| {
                (n.map(f64::to_bits), tx.to_bits(), ty.to_bits())
            };
            for p in ps {
                let (a, b) = (f.locate(p), f.grid.locate(sc::Complex64::new(p[0], p[1])));
                assert_eq!(
                    (a.0.to_bits(), a.1.to_bits()),
                    (b.0.to_bits(), b.1.to_bits())
                );
                assert_eq!(bits(f.cell(p)), bits(old_cell(&f, p)), "{w}x{h} at {p:?}");
            }
        }
    }

    /// The box mean as it was before a box's corners shared their coordinates and
    /// the tables held the values: `F` from scratch at each corner, from the
    /// tables `prefix` and the values apart.
    fn old_box_mean(f: &ImageField, prefix: &[[f64; 3]], p: [f64; 2], half: f64) -> f64 {
        let integral = |x: f64, y: f64| -> f64 {
            let xc = x.clamp(0.0, f.last.0);
            let yc = y.clamp(0.0, f.last.1);
            let (k, tx, ty) = f.cell_at(xc, yc);
            let values = &f.values;
            let [a, b, c, d] = k.map(|k| {
                let [s, c, r] = prefix[k];
                [s, c, r, values[k]]
            });
            let (gx, hx, gy, hy) = (g(tx), h(tx), g(ty), h(ty));
            let s = a[0]
                + a[1] * gx
                + b[1] * hx
                + a[2] * gy
                + c[2] * hy
                + a[3] * gx * gy
                + b[3] * hx * gy
                + c[3] * gx * hy
                + d[3] * hx * hy;
            let (ex, ey) = (x - xc, y - yc);
            if ex == 0.0 && ey == 0.0 {
                return s;
            }
            let col =
                (1.0 - tx) * (a[1] + a[3] * gy + c[3] * hy) + tx * (b[1] + b[3] * gy + d[3] * hy);
            let row =
                (1.0 - ty) * (a[2] + a[3] * gx + b[3] * hx) + ty * (c[2] + c[3] * gx + d[3] * hx);
            let u =
                (a[3] * (1.0 - tx) + b[3] * tx) * (1.0 - ty) + (c[3] * (1.0 - tx) + d[3] * tx) * ty;
            s + ex * col + ey * row + ex * ey * u
        };
        let a = half / f.grid.pixel;
        if a <= 0.0 {
            return f.intensity(p);
        }
        let (fx, fy) = f.locate(p);
        let (x0, x1, y0, y1) = (fx - a, fx + a, fy - a, fy + a);
        let s = integral(x1, y1) - integral(x0, y1) - integral(x1, y0) + integral(x0, y0);
        s / (4.0 * a * a)
    }

    /// Every box mean is the old one bit for bit: boxes inside, across every
    /// side and corner, wholly beyond, on cell edges and their neighbours to the
    /// last bit, of several sizes (0 and NaN among them), on images one pixel wide
    /// or high.
    #[test]
    fn box_means_are_the_old_ones_bit_for_bit() {
        let mut n = 0;
        for (w, h) in [(1, 1), (1, 7), (7, 1), (2, 2), (61, 37)] {
            let grid = sc::Grid {
                x0: -13.7,
                y1: 21.1,
                pixel: 3.3,
                width: w,
                height: h,
            };
            let v: Vec<f64> = (0..w * h).map(|k| (k as f64 * 0.917).sin() + 2.0).collect();
            let f = ImageField::from_intensity(grid, v, 0.0, Vec::new());
            let tables = prefix_tables(&f.values, w, h);
            let c = grid.centre(0, 0);
            for a in -20..(w as i32 + 20) {
                for b in -20..(h as i32 + 20) {
                    let x = c.re + 0.5 * f64::from(a) * grid.pixel;
                    let y = c.im - 0.5 * f64::from(b) * grid.pixel;
                    for p in [[x, y], [x.next_up(), y.next_down()], [x + 0.31, y - 1.17]] {
                        for half in [0.0, 1.0, 3.3, 6.6, 13.2, 20.0, f64::NAN] {
                            let (new, old) =
                                (f.box_mean(p, half), old_box_mean(&f, &tables, p, half));
                            let same =
                                new.to_bits() == old.to_bits() || (new.is_nan() && old.is_nan());
                            assert!(same, "{w}x{h} at {p:?}, {half}: {new} vs {old}");
                            n += usize::from(new.is_finite());
                        }
                    }
                }
            }
        }
        assert!(n > 50_000, "{n} finite means");
    }

    /// A 60 x 50 image of `f(x, y)` (µm) with 5 µm pixels, centred on the origin.
    fn image(f: impl Fn(f64, f64) -> f64, blur_px: f64) -> ImageField {
        let grid = sc::Grid {
            x0: -150.0,
            y1: 125.0,
            pixel: 5.0,
            width: 60,
            height: 50,
        };
        let mut v = Vec::new();
        for j in 0..grid.height {
            for i in 0..grid.width {
                let c = grid.centre(i, j);
                v.push(f(c.re, c.im));
            }
        }
        ImageField::from_intensity(grid, v, blur_px, Vec::new())
    }

    fn square(s: f64) -> Sensor {
        Sensor {
            shape: SensorShape::Square,
            size_um: s,
        }
    }

    /// The prefix tables as the per-pixel loop built them before they were made
    /// lazy and row-wise: `[S, C, R, v]` per pixel.
    fn old_tables(values: &[f64], width: usize, height: usize) -> Vec<[f64; 4]> {
        let mut nodes = vec![[0.0; 4]; values.len()];
        for j in 0..height {
            for i in 0..width {
                let k = j * width + i;
                let v = values[k];
                let c = if j == 0 {
                    0.0
                } else {
                    nodes[k - width][1] + 0.5 * (nodes[k - width][3] + v)
                };
                let r = if i == 0 {
                    0.0
                } else {
                    nodes[k - 1][2] + 0.5 * (nodes[k - 1][3] + v)
                };
                let s = if i == 0 {
                    0.0
                } else {
                    nodes[k - 1][0] + 0.5 * (nodes[k - 1][1] + c)
                };
                nodes[k] = [s, c, r, v];
            }
        }
        nodes
    }

    /// The row-wise tables are the per-pixel loop's, bit for bit, on frames
    /// from one pixel to odd sizes both ways (values spanning orders of
    /// magnitude, so that the order of the sums shows); point reads leave
    /// them unbuilt, a box mean builds them.
    #[test]
    fn prefix_tables_are_the_old_ones_and_built_only_for_box_means() {
        for (w, h) in [(1, 1), (1, 7), (7, 1), (2, 3), (61, 37)] {
            let values: Vec<f64> = (0..w * h)
                .map(|k| ((k as f64 * 0.7371).sin() + 1.1) * 10f64.powi((k % 7) as i32 - 3))
                .collect();
            let bits = |t: Vec<[f64; 4]>| -> Vec<u64> {
                t.iter().flatten().map(|x| x.to_bits()).collect()
            };
            let new: Vec<[f64; 4]> = prefix_tables(&values, w, h)
                .iter()
                .zip(&values)
                .map(|(&[s, c, r], &v)| [s, c, r, v])
                .collect();
            assert_eq!(bits(new), bits(old_tables(&values, w, h)), "{w}x{h}");
        }
        let f = image(|x, y| 1.0 + 0.001 * x * y, 0.0);
        let _ = (
            f.intensity([3.0, 4.0]),
            f.intensity_grad([-7.0, 2.0]),
            f.pixel(3, 4),
        );
        assert!(f.prefix.get().is_none());
        let m = f.box_mean([3.0, 4.0], 6.0);
        assert!(f.prefix.get().is_some() && m.is_finite());
    }

    #[test]
    fn box_means_are_exact_on_the_interpolant() {
        // Linear: the centre value, to rounding, for any box (also across the edge,
        // where the image is read as constant... so only inside here).
        let lin = image(|x, y| 3.0 + 0.01 * x - 0.02 * y, 0.0);
        for (p, s) in [
            ([1.3, -2.7], 40.0),
            ([-40.1, 30.3], 17.0),
            ([0.0, 0.0], 3.0),
        ] {
            let m = lin.patch_mean(p, square(s), 0.7);
            assert!((m - lin.intensity(p)).abs() < 1e-12, "{m}");
        }
        // x^2: the interpolant of x^2 is exact at pixel centres and piecewise linear
        // in x between them; a box with its sides on pixel centres gets exactly the
        // trapezoid sum, and any box is within the interpolation error p^2/4 of
        // x0^2 + s^2/12.
        let sq = image(|x, _| x * x, 0.0);
        // sides at x = 2.5 +- 20: pixel centres are at 2.5 + 5 k
        let m = sq.box_mean([2.5, 0.0], 20.0);
        let trapezoid = {
            let xs: Vec<f64> = (0..=8).map(|k| -17.5 + 5.0 * k as f64).collect();
            let inner: f64 = xs[1..8].iter().map(|x| x * x).sum();
            5.0 * (inner + 0.5 * (xs[0] * xs[0] + xs[8] * xs[8])) / 40.0
        };
        assert!((m - trapezoid).abs() < 1e-9, "{m} vs {trapezoid}");
        for x0 in [0.0, 1.1, 2.5, -33.3] {
            let m = sq.patch_mean([x0, 4.0], square(40.0), 0.3);
            let exact = x0 * x0 + 40.0 * 40.0 / 12.0;
            assert!(
                (m - exact).abs() <= 25.0 / 4.0 + 1e-9,
                "{x0}: {m} vs {exact}"
            );
            // and strictly better than the point value
            assert!((m - exact).abs() < (sq.intensity([x0, 4.0]) - exact).abs());
        }
        // A disk of diameter s: the box of side s sqrt(3)/2 has the disk's second
        // moments, so r^2 averages to r0^2 + s^2/8 (within the interpolation error).
        let r2 = image(|x, y| x * x + y * y, 0.0);
        let disk = Sensor {
            shape: SensorShape::Disk,
            size_um: 40.0,
        };
        let m = r2.patch_mean([10.0, -5.0], disk, 1.0);
        let exact = 125.0 + 1600.0 / 8.0;
        assert!((m - exact).abs() <= 2.0 * 25.0 / 4.0, "{m} vs {exact}");
    }

    #[test]
    fn box_means_beyond_the_edge_read_the_edge() {
        // Constant extension: a box half outside a constant-in-x image sees it.
        let f = image(|_, y| 1.0 + 0.01 * y, 0.0);
        let m = f.box_mean([150.0, 10.0], 20.0);
        assert!((m - 1.1).abs() < 1e-12, "{m}");
        let m = f.box_mean([-200.0, -200.0], 10.0);
        assert!((m - f.pixel(0, 49)).abs() < 1e-12, "{m}");
    }

    #[test]
    fn gaussian_kernel_has_the_variance_asked() {
        for sigma in [0.2, 0.5, 1.0, 1.6, 3.7] {
            let k = gaussian_kernel(sigma);
            let m = (k.len() / 2) as f64;
            let sum: f64 = k.iter().sum();
            let mean: f64 = k.iter().enumerate().map(|(i, w)| w * (i as f64 - m)).sum();
            let var: f64 = k
                .iter()
                .enumerate()
                .map(|(i, w)| w * (i as f64 - m).powi(2))
                .sum();
            assert!((sum - 1.0).abs() < 1e-14 && mean.abs() < 1e-14);
            assert!(
                (var - sigma * sigma).abs() < 1e-12 * sigma * sigma,
                "{sigma}: {var}"
            );
        }
        // At a few pixels it is the sampled Gaussian.
        let k = gaussian_kernel(2.0);
        let (c, w1) = (k[k.len() / 2], k[k.len() / 2 + 1]);
        assert!((w1 / c - (-1.0f64 / 8.0).exp()).abs() < 1e-8);
    }

    #[test]
    fn blur_keeps_a_linear_field_and_adds_sigma_squared_to_x_squared() {
        // sigma = 8 um on 5 um pixels; kernel radius 12 px: checked 13 px from the edge.
        let sigma = 8.0;
        let lin = image(|x, y| 2.0 + 0.003 * x + 0.001 * y, sigma / 5.0);
        let sq = image(|x, _| x * x, sigma / 5.0);
        let plain = image(|x, _| x * x, 0.0);
        for j in 13..37 {
            for i in 13..47 {
                let c = lin.grid.centre(i, j);
                let want = 2.0 + 0.003 * c.re + 0.001 * c.im;
                assert!((lin.pixel(i, j) - want).abs() < 1e-12);
                let d = sq.pixel(i, j) - (c.re * c.re + sigma * sigma);
                assert!(d.abs() < 1e-9, "{i} {j}: {d}");
            }
        }
        // Between centres, the blurred image is the interpolant of the blurred samples.
        let p = [3.3, 7.1];
        assert!((sq.intensity(p) - plain.intensity(p) - sigma * sigma).abs() < 1e-9);
        // Near the edge the repeated edge pixel shows: not x^2 + sigma^2 there.
        assert!((sq.pixel(0, 25) - (147.5f64.powi(2) + 64.0)).abs() > 1.0);
    }
}
