//! The analytic field inside mapped regions, read through a table on the pixel grid.
//!
//! Inverting a region's map costs microseconds; a robot with two sensing motors asks
//! for eight intensities per right-hand side. So inside a region the field is
//! tabulated at the pixel centres, with its exact gradient (the map is analytic:
//! `f''` comes with `f'`), and read through the bicubic Hermite interpolant of those
//! values and derivatives: C¹, exact for cubics, error `O(p^4)` in the pixel `p`.
//! The twist `d²I/dx dy` at a node is the central difference of the neighbouring
//! exact gradients (its error enters at `O(p^4)` too).
//!
//! The table is built lazily, one tile of `TILE x TILE` cells at a time, as robots
//! first reach it; a tile is a pure function of its position (its nodes' inverse maps
//! start from the tile's own first node), so results do not depend on which robot or
//! thread built it. A cell is used only if
//! - its square lies inside one region, clear of the boundary (walls are where the
//!   field jumps to the white outside), and
//! - the interpolant at its centre, where a cubic Hermite's error peaks, agrees with
//!   the exact map's intensity to [`TABLE_TOL`] (relative): the error is measured
//!   against the exact map, not assumed. Near a corner, where `|f'|` is singular,
//!   cells fail this and are read exactly.
//!
//! Every other point (and every point of a field without regions) is evaluated
//! exactly, through [`Tracked`].

use std::sync::OnceLock;

use num_complex::Complex64 as C;

use super::scene::{Scene, Tracked, field_patch_mean};
use crate::place::FieldModel;
use crate::resolve::program::Sensor;

/// Cells per tile side.
const TILE: usize = 8;
/// Nodes per tile side, with a one-node halo each side for the twist.
const SIDE: usize = TILE + 3;

/// Robots in a field (all its verify blocks) from which the build reads regions
/// through one shared table:
/// its tiles cost about as much as a few robots mapping their own points, so it pays
/// off when many robots share it (the maze's 100: 240 ms of CPU per robot on the exact
/// map, 36 ms through the table, its building included).
pub const TABLE_MIN_ROBOTS: usize = 16;

/// Whether a field's robots read its regions through a table: at least
/// [`TABLE_MIN_ROBOTS`] robots over all its blocks, every sample counted, and
/// counted whole whatever `--partition` runs (a shard must simulate its samples as
/// the unsharded run does, bit for bit).
pub fn wanted(field: &crate::resolve::program::Field) -> bool {
    let robots: usize = field
        .verifies
        .iter()
        .map(|v| {
            let starts: usize = v.groups.iter().map(|g| g.starts.len()).sum();
            starts * (1 + v.samples.unwrap_or(0))
        })
        .sum();
    robots >= TABLE_MIN_ROBOTS
}

/// Largest relative difference from the exact map's intensity allowed at a cell's
/// centre for the cell to be read from the table, relative to the larger of the
/// intensity there and [`TABLE_FLOOR`] times the field's white.
pub const TABLE_TOL: f64 = 1e-8;

/// Below this fraction of white the check is absolute (`TABLE_TOL * TABLE_FLOOR *
/// white`): near a rally point the intensity falls to 0 like the distance (a cone),
/// whose Hermite error relative to the vanishing value grows without bound although
/// a motor's drive, `k I`, is off by far less than one gray level (`white / 255`)
/// of light. Without a known white (a model not yet built) the check stays relative.
pub const TABLE_FLOOR: f64 = 1e-2;

/// The error allowed at a cell whose exact intensity is `want`.
pub fn allowed(want: f64, white: f64) -> f64 {
    let floor = if white.is_finite() && white > 0.0 {
        TABLE_FLOOR * white
    } else {
        0.0
    };
    TABLE_TOL * want.abs().max(floor)
}

/// Interpolation order; `false` (bilinear in the values alone) only to show that
/// the table's own check and the tests reject a first-order interpolant.
const HERMITE: bool = true;

/// One tile: node data `[I, dI/di, dI/dj, d²I/di dj]` in pixel units (`j` counts
/// rows downward), `(TILE + 1)^2` nodes row by row, and which cells may be read.
struct Tile {
    nodes: Vec<[f64; 4]>,
    /// Bit `j * TILE + i`: cell `(i, j)` of the tile is read from the table.
    cells: u64,
}

/// The lazily built table of a field's regions (one per field, shared by its robots).
pub struct Table<'a> {
    model: &'a FieldModel,
    grid: sc::Grid,
    tiles_x: usize,
    tiles_y: usize,
    tiles: Vec<OnceLock<Option<Box<Tile>>>>,
}

/// Cubic Hermite basis on `[0, 1]`: weights of the values and slopes at 0 and 1,
/// and their derivatives.
fn hermite(t: f64) -> ([f64; 4], [f64; 4]) {
    let (t2, t3) = (t * t, t * t * t);
    if HERMITE {
        (
            [
                2.0 * t3 - 3.0 * t2 + 1.0,
                t3 - 2.0 * t2 + t,
                3.0 * t2 - 2.0 * t3,
                t3 - t2,
            ],
            [
                6.0 * t2 - 6.0 * t,
                3.0 * t2 - 4.0 * t + 1.0,
                6.0 * t - 6.0 * t2,
                3.0 * t2 - 2.0 * t,
            ],
        )
    } else {
        ([1.0 - t, 0.0, t, 0.0], [-1.0, 0.0, 1.0, 0.0])
    }
}

/// The interpolant on a cell with corner data `a` (0, 0), `b` (1, 0), `c` (0, 1),
/// `d` (1, 1) at `(tx, ty)`: value and derivatives in pixel units.
fn bicubic(n: [&[f64; 4]; 4], tx: f64, ty: f64) -> (f64, f64, f64) {
    let (hx, dx) = hermite(tx);
    let (hy, dy) = hermite(ty);
    let (mut v, mut vx, mut vy) = (0.0, 0.0, 0.0);
    // corner k at (cx, cy): value weight H0/H1, slope weight G0/G1
    for (k, node) in n.iter().enumerate() {
        let (cx, cy) = (2 * (k & 1), 2 * (k >> 1));
        let wx = [hx[cx], hx[cx + 1]];
        let wy = [hy[cy], hy[cy + 1]];
        let ex = [dx[cx], dx[cx + 1]];
        let ey = [dy[cy], dy[cy + 1]];
        let [f, fi, fj, fij] = **node;
        v += f * wx[0] * wy[0] + fi * wx[1] * wy[0] + fj * wx[0] * wy[1] + fij * wx[1] * wy[1];
        vx += f * ex[0] * wy[0] + fi * ex[1] * wy[0] + fj * ex[0] * wy[1] + fij * ex[1] * wy[1];
        vy += f * wx[0] * ey[0] + fi * wx[1] * ey[0] + fj * wx[0] * ey[1] + fij * wx[1] * ey[1];
    }
    (v, vx, vy)
}

impl<'a> Table<'a> {
    pub fn new(model: &'a FieldModel, grid: sc::Grid) -> Table<'a> {
        let cells = |n: usize| n.saturating_sub(1).div_ceil(TILE);
        let (tiles_x, tiles_y) = if model.regions.is_empty() {
            (0, 0)
        } else {
            (cells(grid.width), cells(grid.height))
        };
        Table {
            model,
            grid,
            tiles_x,
            tiles_y,
            tiles: (0..tiles_x * tiles_y).map(|_| OnceLock::new()).collect(),
        }
    }

    /// Value and gradient (µm⁻¹) at `p` from the table, if its cell may be read.
    pub fn lookup(&self, p: [f64; 2]) -> Option<(f64, [f64; 2])> {
        if self.tiles.is_empty() {
            return None;
        }
        let (fx, fy) = self.grid.locate(C::new(p[0], p[1]));
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (i, j) = (fx as usize, fy as usize);
        let (ti, tj) = (i / TILE, j / TILE);
        if ti >= self.tiles_x || tj >= self.tiles_y {
            return None;
        }
        let tile = self.tiles[tj * self.tiles_x + ti]
            .get_or_init(|| self.build(ti, tj))
            .as_deref()?;
        let (ci, cj) = (i - ti * TILE, j - tj * TILE);
        if tile.cells & (1u64 << (cj * TILE + ci)) == 0 {
            return None;
        }
        let at = |a: usize, b: usize| &tile.nodes[(cj + b) * (TILE + 1) + ci + a];
        let (v, vi, vj) = bicubic(
            [at(0, 0), at(1, 0), at(0, 1), at(1, 1)],
            fx - i as f64,
            fy - j as f64,
        );
        let h = self.grid.pixel;
        Some((v, [vi / h, -vj / h]))
    }

    /// Exact intensity and gradient at `z` in region `k`, by Newton from `guess`
    /// (`w` and `f'` of a nearby point, moved to first order); `None` outside it.
    /// `guess` becomes this point's.
    fn exact(&self, k: usize, z: C, guess: &mut Option<(C, C, C)>) -> Option<(f64, [f64; 2])> {
        let r = &self.model.regions[k];
        if !r.contains([z.re, z.im]) {
            return None;
        }
        let start = guess.map(|(z0, w0, d0)| w0 + (z - z0) / d0);
        let w = r.to_virtual([z.re, z.im], start)?;
        let (_, d, dd) = r.map.forward_with_derivatives(w);
        *guess = Some((z, w, d));
        Some(r.intensity_grad_with(w, d, dd))
    }

    fn node_z(&self, i: isize, j: isize) -> C {
        let h = self.grid.pixel;
        C::new(
            self.grid.x0 + (i as f64 + 0.5) * h,
            self.grid.y1 - (j as f64 + 0.5) * h,
        )
    }

    fn build(&self, ti: usize, tj: usize) -> Option<Box<Tile>> {
        let (i0, j0) = ((ti * TILE) as isize - 1, (tj * TILE) as isize - 1);
        let centre = self.node_z(i0 + 1 + TILE as isize / 2, j0 + 1 + TILE as isize / 2);
        // The tile's region: the one holding its centre, else any holding a node.
        let k = self
            .model
            .regions
            .iter()
            .position(|r| r.contains([centre.re, centre.im]))
            .or_else(|| {
                (0..SIDE * SIDE).find_map(|n| {
                    let z = self.node_z(i0 + (n % SIDE) as isize, j0 + (n / SIDE) as isize);
                    self.model
                        .regions
                        .iter()
                        .position(|r| r.contains([z.re, z.im]))
                })
            })?;
        // Exact values and gradients on the tile and its halo, each row's Newton
        // started from the node above its first, along the row from the last.
        let mut exact: Vec<Option<(f64, [f64; 2])>> = vec![None; SIDE * SIDE];
        let mut ws: Vec<Option<(C, C, C)>> = vec![None; SIDE * SIDE];
        let mut above: Option<(C, C, C)> = None;
        for b in 0..SIDE {
            let mut guess = above;
            let mut first = None;
            for a in 0..SIDE {
                let z = self.node_z(i0 + a as isize, j0 + b as isize);
                let e = self.exact(k, z, &mut guess);
                if e.is_some() {
                    ws[b * SIDE + a] = guess;
                    first = first.or(guess);
                }
                exact[b * SIDE + a] = e;
            }
            above = first.or(above);
        }
        let h = self.grid.pixel;
        // In pixel units: d/di = h d/dx, d/dj = -h d/dy.
        let pix = |e: (f64, [f64; 2])| [e.0, h * e.1[0], -h * e.1[1]];
        let at = |a: usize, b: usize| exact[b * SIDE + a].map(pix);
        let mut nodes = vec![[0.0; 4]; (TILE + 1) * (TILE + 1)];
        let mut present = vec![false; nodes.len()];
        for b in 1..SIDE - 1 {
            for a in 1..SIDE - 1 {
                let Some([v, vi, vj]) = at(a, b) else {
                    continue;
                };
                // Twist: central differences of the neighbours' slopes, averaged.
                let mut twist = Vec::with_capacity(2);
                if let (Some(u), Some(d)) = (at(a, b - 1), at(a, b + 1)) {
                    twist.push(0.5 * (d[1] - u[1]));
                }
                if let (Some(l), Some(r)) = (at(a - 1, b), at(a + 1, b)) {
                    twist.push(0.5 * (r[2] - l[2]));
                }
                let vij = if twist.is_empty() {
                    0.0
                } else {
                    twist.iter().sum::<f64>() / twist.len() as f64
                };
                let n = (b - 1) * (TILE + 1) + a - 1;
                nodes[n] = [v, vi, vj, vij];
                present[n] = true;
            }
        }
        let region = &self.model.regions[k];
        let mut cells = 0u64;
        for cj in 0..TILE {
            for ci in 0..TILE {
                let n = cj * (TILE + 1) + ci;
                let corners = [n, n + 1, n + TILE + 1, n + TILE + 2];
                if !corners.iter().all(|&c| present[c]) {
                    continue;
                }
                // The cell's square clear of the boundary (half its diagonal).
                let zc = self.node_z(i0 + 1 + ci as isize, j0 + 1 + cj as isize)
                    + C::new(0.5 * h, -0.5 * h);
                let p = [zc.re, zc.im];
                if crate::geometry::signed_distance(&region.polygon, p)
                    <= std::f64::consts::FRAC_1_SQRT_2 * h
                {
                    continue;
                }
                // Measured, not assumed: the interpolant at the centre against the map.
                let mut guess = ws[(cj + 1) * SIDE + ci + 1];
                let Some((want, _)) = self.exact(k, zc, &mut guess) else {
                    continue;
                };
                let c = corners.map(|c| &nodes[c]);
                let (got, _, _) = bicubic(c, 0.5, 0.5);
                if (got - want).abs() <= allowed(want, self.model.outside) {
                    cells |= 1u64 << (cj * TILE + ci);
                }
            }
        }
        Some(Box::new(Tile { nodes, cells }))
    }
}

/// One robot's view of the analytic field: the table where it may be read, the
/// exact map (with the robot's own inverse-map hints) everywhere else.
pub struct Tabulated<'a> {
    table: &'a Table<'a>,
    exact: Tracked<'a>,
    model: &'a FieldModel,
}

impl<'a> Tabulated<'a> {
    pub fn new(table: &'a Table<'a>, model: &'a FieldModel) -> Tabulated<'a> {
        Tabulated {
            table,
            exact: Tracked::new(model),
            model,
        }
    }
}

impl Scene for Tabulated<'_> {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        match self.table.lookup(p) {
            Some((v, _)) => v,
            None => self.exact.intensity(p),
        }
    }

    fn intensity_pair(&self, c: [f64; 2], o: [f64; 2]) -> (f64, f64) {
        let (a, b) = ([c[0] + o[0], c[1] + o[1]], [c[0] - o[0], c[1] - o[1]]);
        match (self.table.lookup(a), self.table.lookup(b)) {
            (Some(l), Some(r)) => (l.0, r.0),
            _ => self.exact.intensity_pair(c, o),
        }
    }

    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.table
            .lookup(p)
            .unwrap_or_else(|| self.exact.intensity_grad(p))
    }

    fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        self.model.clearance(p)
    }

    fn inside(&self, p: [f64; 2]) -> Option<f64> {
        self.model.inside(p)
    }

    fn patch_mean(&self, p: [f64; 2], sensor: Sensor, heading: f64) -> f64 {
        field_patch_mean(self.model, |q| self.intensity(q), p, sensor, heading)
    }
}
