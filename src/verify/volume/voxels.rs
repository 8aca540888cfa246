//! The volume as robots see it once it is realised: the emitted 16-bit slices read
//! back (gray `g` is intensity `g / 65535 · white`, black where the index was not
//! positive), interpolated trilinearly between voxel centres. Beyond the outermost
//! centres the interpolant is constant (the nearest face's values), so its
//! gradient across that face is zero there. The geodesic model steers by the
//! gradient of this interpolant (piecewise linear along each axis within a cell);
//! the finite model reads it at its four sensors.

use super::scene::{Reads3, Scene3};
use crate::resolve::volume::{Vec3, Volume};

pub struct VoxelField {
    /// Voxels along x, y, z.
    size: [usize; 3],
    /// Gray per voxel, in the slices' order: slice by slice from z0, each row-major
    /// from its top row (y1), columns from x0.
    gray: Vec<u16>,
    /// Intensity of one gray level (`white / 65535`).
    step: f64,
    voxel_um: f64,
    /// `1 / voxel_um`, once (the same number every read computed).
    inv_voxel: f64,
    extent_um: [[f64; 2]; 3],
    /// Per axis, the outermost centre's voxel coordinate `n - 1` (0: a single
    /// layer, where nothing varies) and the last cell's lower node `n - 2`.
    top: [f64; 3],
    last: [i64; 3],
    /// Index offsets of a cell's eight nodes from its lowest (bit `a` of the
    /// node's number: the upper node along axis `a`; no step on a single layer).
    corners: [usize; 8],
}

impl VoxelField {
    /// The field of gray levels `gray` (the slices' order), `white` the intensity
    /// of 65535.
    pub fn new(v: &Volume, gray: Vec<u16>, white: f64) -> VoxelField {
        let size = v.size_vox.map(|n| n as usize);
        assert_eq!(gray.len(), size[0] * size[1] * size[2]);
        let [nx, ny, _] = size;
        let varies = size.map(|n| n >= 2);
        let stride = [1, nx, nx * ny];
        let corners = std::array::from_fn(|m| {
            (0..3)
                .filter(|&a| m >> a & 1 == 1 && varies[a])
                .map(|a| stride[a])
                .sum()
        });
        VoxelField {
            size,
            gray,
            step: white / 65535.0,
            voxel_um: v.voxel_um,
            inv_voxel: 1.0 / v.voxel_um,
            extent_um: v.extent_um,
            top: size.map(|n| if n >= 2 { (n - 1) as f64 } else { 0.0 }),
            last: size.map(|n| n as i64 - 2),
            corners,
        }
    }

    /// The intensity of voxel `(i, j, k)` (`j` counts rows from the top).
    pub fn voxel(&self, i: usize, j: usize, k: usize) -> f64 {
        let [nx, ny, _] = self.size;
        f64::from(self.gray[(k * ny + j) * nx + i]) * self.step
    }

    /// Along axis `a`: the lower node of the cell holding continuous voxel
    /// coordinate `f` (centres on whole numbers), the position in the cell, and
    /// whether `f` lies between the outermost centres (else the interpolant is
    /// constant across that face).
    #[inline]
    fn axis(&self, f: f64, a: usize) -> (usize, f64, bool) {
        let top = self.top[a];
        if top == 0.0 {
            return (0, 0.0, false);
        }
        let inside = 0.0 <= f && f <= top;
        // `f.clamp(0.0, top)` (NaN stays NaN), without its check of the bounds'
        // order (`0 < top` here), a branch to a panic in every read.
        let c = if f < 0.0 {
            0.0
        } else if f > top {
            top
        } else {
            f
        };
        // `c` is not negative (or NaN, which truncates to 0): truncation is its
        // floor; through `i64`, one instruction each way.
        let i = (c as i64).min(self.last[a]);
        (i as usize, c - i as f64, inside)
    }

    /// The cell around `p`: the index of its lowest node, the position in the
    /// cell, and which axes vary there.
    #[inline(always)]
    fn locate(&self, p: Vec3) -> (usize, [f64; 3], [bool; 3]) {
        let [ex, ey, ez] = self.extent_um;
        let inv = self.inv_voxel;
        let [nx, ny, _] = self.size;
        let (i, tx, ix) = self.axis((p[0] - ex[0]) * inv - 0.5, 0);
        let (j, ty, iy) = self.axis((ey[1] - p[1]) * inv - 0.5, 1);
        let (k, tz, iz) = self.axis((p[2] - ez[0]) * inv - 0.5, 2);
        ((k * ny + j) * nx + i, [tx, ty, tz], [ix, iy, iz])
    }

    /// The intensities of the eight nodes of the cell whose lowest node is
    /// `base` (bit `a` of the index: the upper node along axis `a`).
    #[inline]
    fn nodes(&self, base: usize) -> [f64; 8] {
        let g = |m: usize| f64::from(self.gray[base + self.corners[m]]) * self.step;
        [g(0), g(1), g(2), g(3), g(4), g(5), g(6), g(7)]
    }

    /// The eight nodes around `p`, the position in the cell, and which axes vary
    /// there.
    #[inline]
    fn cell(&self, p: Vec3) -> ([f64; 8], [f64; 3], [bool; 3]) {
        let (base, t, inside) = self.locate(p);
        (self.nodes(base), t, inside)
    }

    /// Value and gradient from a cell's nodes `v`, position `t` and varying axes.
    #[inline]
    fn value_grad(&self, v: [f64; 8], t: [f64; 3], inside: [bool; 3]) -> (f64, Vec3) {
        let (i, d) = trilinear(v, t);
        let h = self.voxel_um;
        let g = |a: usize| if inside[a] { d[a] / h } else { 0.0 };
        // Rows count downward, y upward.
        (i, Vec3::new(g(0), -g(1), g(2)))
    }
}

/// One robot's reads of the slices, each of its four sensors (the point robot:
/// the first) keeping its last cell's nodes: a sensor crosses into another cell
/// every few steps, so most reads skip fetching and scaling the eight nodes.
/// The nodes are a function of the cell alone, so every read is
/// [`VoxelField`]'s, to the bit.
pub struct VoxelReader<'a> {
    field: &'a VoxelField,
    /// Per sensor: the lowest node's index of the cell kept (`usize::MAX`: none
    /// yet) and its nodes.
    memo: [(usize, [f64; 8]); 4],
}

impl<'a> VoxelReader<'a> {
    pub fn new(field: &'a VoxelField) -> VoxelReader<'a> {
        VoxelReader {
            field,
            memo: [(usize::MAX, [0.0; 8]); 4],
        }
    }

    /// Sensor `s`'s cell around `p`: its nodes (kept or fetched), the position
    /// in it, and which axes vary there.
    #[inline(always)]
    fn cell(&mut self, s: usize, p: Vec3) -> ([f64; 8], [f64; 3], [bool; 3]) {
        let (base, t, inside) = self.field.locate(p);
        let m = &mut self.memo[s];
        if m.0 != base {
            *m = (base, self.field.nodes(base));
        }
        (m.1, t, inside)
    }
}

impl Reads3 for VoxelReader<'_> {
    fn intensity4(&mut self, p: [Vec3; 4]) -> [f64; 4] {
        std::array::from_fn(|s| {
            let (v, t, _) = self.cell(s, p[s]);
            trilinear(v, t).0
        })
    }

    fn intensity_grad(&mut self, p: Vec3) -> (f64, Vec3) {
        let (v, t, inside) = self.cell(0, p);
        self.field.value_grad(v, t, inside)
    }
}

/// A voxel centre of `v` (µm) and the voxel's side: the planes of centres, where
/// the slices' interpolant has its kinks, lie at whole multiples of the side from
/// it along each axis.
pub fn lattice(v: &Volume) -> (Vec3, f64) {
    let h = v.voxel_um;
    let [ex, ey, ez] = v.extent_um;
    (
        Vec3::new(ex[0] + 0.5 * h, ey[1] - 0.5 * h, ez[0] + 0.5 * h),
        h,
    )
}

/// Trilinear interpolation of the corners `v` (bit `a` of the index: the upper
/// node along axis `a`) at `t`, and its partial derivatives in cell units.
#[inline(always)]
fn trilinear(v: [f64; 8], t: [f64; 3]) -> (f64, [f64; 3]) {
    let lerp = |a: f64, b: f64, s: f64| a + (b - a) * s;
    // Along x, then y, then z.
    let x: [f64; 4] = std::array::from_fn(|m| lerp(v[2 * m], v[2 * m + 1], t[0]));
    let dx: [f64; 4] = std::array::from_fn(|m| v[2 * m + 1] - v[2 * m]);
    let y = [lerp(x[0], x[1], t[1]), lerp(x[2], x[3], t[1])];
    let dxy = [lerp(dx[0], dx[1], t[1]), lerp(dx[2], dx[3], t[1])];
    let dy = [x[1] - x[0], x[3] - x[2]];
    (
        lerp(y[0], y[1], t[2]),
        [
            lerp(dxy[0], dxy[1], t[2]),
            lerp(dy[0], dy[1], t[2]),
            y[1] - y[0],
        ],
    )
}

impl Scene3 for VoxelField {
    fn intensity(&self, p: Vec3) -> f64 {
        let (v, t, _) = self.cell(p);
        trilinear(v, t).0
    }

    fn intensity_grad(&self, p: Vec3) -> (f64, Vec3) {
        let (v, t, inside) = self.cell(p);
        self.value_grad(v, t, inside)
    }

    fn extent_um(&self) -> [[f64; 2]; 3] {
        self.extent_um
    }

    fn voxels(&self) -> Option<&VoxelField> {
        Some(self)
    }
}
