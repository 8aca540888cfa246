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
//!   the exact map's intensity to [`TABLE_TOL`] (of the larger of the intensity
//!   and 1 % of white, [`allowed`]): the error is measured against the exact map,
//!   not assumed.
//!
//! Near a corner, where `|f'|` is singular, cells fail this. With enough robots
//! ([`REFINE_MIN_ROBOTS`]) a failed cell, when a robot first reads it, is cut into `FINE x FINE` sub-cells with their own exact
//! nodes and the same two checks (the Hermite error falls as the fourth power of
//! the spacing); a sub-cell that fails too is read exactly. The distance from each
//! cell's centre to the walls, measured for the first check, also tells a motor's
//! square cell that it is clear of the walls without measuring again
//! ([`Table::clear_by`]).
//!
//! Every other point (and every point of a field without regions) is evaluated
//! exactly, through [`Tracked`].

use std::cell::Cell;
use std::sync::OnceLock;

use num_complex::Complex64 as C;

use super::clipped_cell::wholly_inside;
use super::scene::{Scene, Tracked, field_patch_mean_by, node_mean_turned};
use crate::geometry::WallIndex;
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
    robots(field) >= TABLE_MIN_ROBOTS
}

/// Robots in a field, all its blocks, every sample counted.
pub fn robots(field: &crate::resolve::program::Field) -> usize {
    field
        .verifies
        .iter()
        .map(|v| {
            let starts: usize = v.groups.iter().map(|g| g.starts.len()).sum();
            starts * (1 + v.samples.unwrap_or(0))
        })
        .sum()
}

/// Robots in a field from which failed cells are refined: a refined cell costs 65
/// exact points, repaid only when enough robots read it. Measured (`stmc build`,
/// user time): refining cost 0.37 s more on the sorter's 85 robots and 0.27 s on
/// each corridor's 31, nothing on the maze's 144; 6 % fewer instructions for 100
/// robots spread over the maze's first leg (`cargo bench --bench robots`), more at
/// 1000.
pub const REFINE_MIN_ROBOTS: usize = 200;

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
    /// The tile's region.
    region: usize,
    /// Newton starts at the nodes, for refining the cells that failed.
    ws: Vec<Option<(C, C, C)>>,
    /// Signed distance of each cell's centre to the region's boundary (`-inf`
    /// where not measured): a motor's cell within it is clear of the walls
    /// without measuring again ([`Table::clear_by`]).
    clearance: Vec<f64>,
    /// Per cell that failed its check (empty if none did): its refinement into
    /// `FINE x FINE` sub-cells, built on first use.
    fine: Vec<OnceLock<Option<Box<Fine>>>>,
}

/// A failed cell cut into `FINE x FINE` sub-cells, each with its own Hermite data
/// (in sub-cell units) and its own check, as a tile's cells.
struct Fine {
    nodes: Vec<[f64; 4]>,
    cells: u64,
}

/// Sub-cells per side of a refined cell: the Hermite error falls as the fourth
/// power of the spacing, so a cell near a corner that misses [`TABLE_TOL`] by up to
/// `FINE^4 = 256` times passes refined.
const FINE: usize = 4;

/// Node data on an `n x n`-cell patch of spacing `s` (µm) whose node `(0, 0)` is at
/// `z00`: `[I, dI/da, dI/db, d²I/da db]` per node in units of `s` (`b` downward),
/// `(n + 1)^2` row by row, whether each is inside the region, and each node's
/// Newton start.
type Patch = (Vec<[f64; 4]>, Vec<bool>, Vec<Option<(C, C, C)>>);

/// The lazily built table of a field's regions (one per field, shared by its robots).
pub struct Table<'a> {
    model: &'a FieldModel,
    grid: sc::Grid,
    tiles_x: usize,
    tiles_y: usize,
    tiles: Vec<OnceLock<Option<Box<Tile>>>>,
    /// Whether failed cells are refined (else read exactly).
    refine: bool,
    /// Each region's boundary indexed for its distance, where that helps.
    walls: Vec<Option<WallIndex>>,
}

/// Cubic Hermite basis on `[0, 1]`: weights of the values and slopes at 0 and 1.
fn hermite_weights(t: f64) -> [f64; 4] {
    let (t2, t3) = (t * t, t * t * t);
    if HERMITE {
        [
            2.0 * t3 - 3.0 * t2 + 1.0,
            t3 - 2.0 * t2 + t,
            3.0 * t2 - 2.0 * t3,
            t3 - t2,
        ]
    } else {
        [1.0 - t, 0.0, t, 0.0]
    }
}

/// The weights ([`hermite_weights`]) and their derivatives.
fn hermite(t: f64) -> ([f64; 4], [f64; 4]) {
    let t2 = t * t;
    let slopes = if HERMITE {
        [
            6.0 * t2 - 6.0 * t,
            3.0 * t2 - 4.0 * t + 1.0,
            6.0 * t - 6.0 * t2,
            3.0 * t2 - 2.0 * t,
        ]
    } else {
        [-1.0, 0.0, 1.0, 0.0]
    };
    (hermite_weights(t), slopes)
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

/// [`bicubic`]'s value alone, by the same operations in the same order (so the
/// same bits) without the derivatives: a motor's cell mean reads values only.
fn bicubic_value(n: [&[f64; 4]; 4], tx: f64, ty: f64) -> f64 {
    let (hx, hy) = (hermite_weights(tx), hermite_weights(ty));
    let mut v = 0.0;
    for (k, node) in n.iter().enumerate() {
        let (cx, cy) = (2 * (k & 1), 2 * (k >> 1));
        let wx = [hx[cx], hx[cx + 1]];
        let wy = [hy[cy], hy[cy + 1]];
        let [f, fi, fj, fij] = **node;
        v += f * wx[0] * wy[0] + fi * wx[1] * wy[0] + fj * wx[0] * wy[1] + fij * wx[1] * wy[1];
    }
    v
}

impl<'a> Table<'a> {
    /// The table for `robots` robots: refining failed cells from
    /// [`REFINE_MIN_ROBOTS`] on.
    pub fn for_robots(model: &'a FieldModel, grid: sc::Grid, robots: usize) -> Table<'a> {
        Table {
            refine: robots >= REFINE_MIN_ROBOTS,
            ..Table::new(model, grid)
        }
    }

    /// The table, refining failed cells.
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
            refine: true,
            walls: model
                .regions
                .iter()
                .map(|r| WallIndex::new(&r.polygon))
                .collect(),
        }
    }

    /// The tile holding `p` (built if it was not), the tile's and the cell's
    /// position, and the pixel coordinates of `p`.
    #[allow(clippy::type_complexity)]
    #[inline]
    fn tile_at(&self, p: [f64; 2]) -> Option<(&Tile, [usize; 4], f64, f64)> {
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
        Some((tile, [ti, tj, i - ti * TILE, j - tj * TILE], fx, fy))
    }

    /// Whether the square of side `side` centred on `p`, turned any way, is
    /// wholly inside the region (as [`wholly_inside`] of its signed distance),
    /// known from the distance measured at its cell's centre (distance is
    /// 1-Lipschitz: `p` is within half a cell's diagonal of it). `false`: not
    /// known, measure.
    #[inline]
    pub fn clear_by(&self, p: [f64; 2], side: f64) -> bool {
        let Some((tile, [_, _, ci, cj], _, _)) = self.tile_at(p) else {
            return false;
        };
        let half_diagonal = std::f64::consts::FRAC_1_SQRT_2 * self.grid.pixel;
        // (the margin covers the rounding of the bound itself)
        let d = tile.clearance[cj * TILE + ci] - half_diagonal * (1.0 + 1e-9);
        wholly_inside(d, side)
    }

    /// `model.clearance(p)` (`FieldModel::clearance`), bit for bit, through the
    /// regions' wall indices.
    pub fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        self.model
            .regions
            .iter()
            .zip(&self.walls)
            .map(|(r, ix)| match ix {
                Some(ix) => ix.wall_clearance(|k| r.exits.iter().any(|e| e.1 == k), p),
                None => r.clearance(p),
            })
            .reduce(f64::max)
    }

    /// `model.inside(p)` (`FieldModel::inside`), bit for bit, through the
    /// regions' wall indices.
    pub fn inside(&self, p: [f64; 2]) -> Option<f64> {
        let regions = &self.model.regions;
        if regions.iter().all(|r| r.exits.is_empty()) {
            return None;
        }
        regions
            .iter()
            .zip(&self.walls)
            .map(|(r, ix)| self.signed_distance(r, ix.as_ref(), p))
            .reduce(f64::max)
    }

    /// Region `k`'s signed distance at `p` (`geometry::signed_distance` of its
    /// polygon, bit for bit), through its index if it has one.
    pub fn region_distance(&self, k: usize, p: [f64; 2]) -> f64 {
        self.signed_distance(&self.model.regions[k], self.walls[k].as_ref(), p)
    }

    /// A region's signed distance at `p`, through its index if it has one.
    fn signed_distance(
        &self,
        r: &crate::place::RegionModel,
        ix: Option<&WallIndex>,
        p: [f64; 2],
    ) -> f64 {
        match ix {
            Some(ix) => ix.signed_distance(p),
            None => crate::geometry::signed_distance(&r.polygon, p),
        }
    }

    /// Value and gradient (µm⁻¹) at `p` from the table, if its cell may be read.
    pub fn lookup(&self, p: [f64; 2]) -> Option<(f64, [f64; 2])> {
        let (nodes, tx, ty, s) = self.cell(p)?;
        let (v, vi, vj) = bicubic(nodes, tx, ty);
        Some((v, [vi / s, -vj / s]))
    }

    /// [`Table::lookup`]'s value alone (the same bits).
    #[inline]
    pub fn value(&self, p: [f64; 2]) -> Option<f64> {
        let (nodes, tx, ty, _) = self.cell(p)?;
        Some(bicubic_value(nodes, tx, ty))
    }

    /// The Hermite cell holding `p`, if it may be read: its corner data, the
    /// position in it and its side (µm), a tile's cell or a refined sub-cell.
    #[allow(clippy::type_complexity)]
    #[inline]
    fn cell(&self, p: [f64; 2]) -> Option<([&[f64; 4]; 4], f64, f64, f64)> {
        let (tile, [ti, tj, ci, cj], fx, fy) = self.tile_at(p)?;
        let (i, j) = (ti * TILE + ci, tj * TILE + cj);
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let h = self.grid.pixel;
        if tile.cells & (1u64 << (cj * TILE + ci)) != 0 {
            let at = |a: usize, b: usize| &tile.nodes[(cj + b) * (TILE + 1) + ci + a];
            return Some(([at(0, 0), at(1, 0), at(0, 1), at(1, 1)], tx, ty, h));
        }
        // A cell that failed: its sub-cells, where they pass.
        if !self.refine {
            return None;
        }
        let fine = tile
            .fine
            .get(cj * TILE + ci)?
            .get_or_init(|| self.refine(tile, ti, tj, ci, cj))
            .as_deref()?;
        let f = FINE as f64;
        let (si, sj) = (
            ((tx * f) as usize).min(FINE - 1),
            ((ty * f) as usize).min(FINE - 1),
        );
        if fine.cells & (1u64 << (sj * FINE + si)) == 0 {
            return None;
        }
        let at = |a: usize, b: usize| &fine.nodes[(sj + b) * (FINE + 1) + si + a];
        Some((
            [at(0, 0), at(1, 0), at(0, 1), at(1, 1)],
            tx * f - si as f64,
            ty * f - sj as f64,
            h / f,
        ))
    }

    /// Exact intensity and gradient at `z` in region `k`, by Newton from `guess`
    /// (`w` and `f'` of a nearby point, moved to first order); `None` outside it.
    /// `guess` becomes this point's.
    fn exact(&self, k: usize, z: C, guess: &mut Option<(C, C, C)>) -> Option<(f64, [f64; 2])> {
        let r = &self.model.regions[k];
        // (the index's cell answers most points as the polygon would)
        let p = [z.re, z.im];
        let inside = match self.walls[k].as_ref().and_then(|ix| ix.known_inside(p)) {
            Some(known) => known,
            None => r.contains(p),
        };
        if !inside {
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
        let z00 = self.node_z(i0 + 1, j0 + 1);
        let patch = self.patch(k, z00, self.grid.pixel, TILE, None);
        let mut clearance = vec![f64::NEG_INFINITY; TILE * TILE];
        let cells = self.check(k, z00, self.grid.pixel, TILE, &patch, &mut clearance);
        let (nodes, _, ws) = patch;
        let all = if TILE * TILE == 64 {
            u64::MAX
        } else {
            (1u64 << (TILE * TILE)) - 1
        };
        let fine = if cells == all {
            Vec::new()
        } else {
            (0..TILE * TILE).map(|_| OnceLock::new()).collect()
        };
        Some(Box::new(Tile {
            nodes,
            cells,
            region: k,
            ws,
            clearance,
            fine,
        }))
    }

    /// Exact values and gradients on the patch and a one-node halo, each row's
    /// Newton started from the node above its first, along the row from the last
    /// (the first row from `start`); the twist at a node is the central difference
    /// of its neighbours' slopes, averaged over the directions that have both.
    fn patch(&self, k: usize, z00: C, s: f64, n: usize, start: Option<(C, C, C)>) -> Patch {
        let side = n + 3;
        let at_z = |a: usize, b: usize| z00 + C::new((a as f64 - 1.0) * s, -(b as f64 - 1.0) * s);
        let mut exact: Vec<Option<(f64, [f64; 2])>> = vec![None; side * side];
        let mut ws: Vec<Option<(C, C, C)>> = vec![None; side * side];
        let mut above = start;
        for b in 0..side {
            let mut guess = above;
            let mut first = None;
            for a in 0..side {
                let e = self.exact(k, at_z(a, b), &mut guess);
                if e.is_some() {
                    ws[b * side + a] = guess;
                    first = first.or(guess);
                }
                exact[b * side + a] = e;
            }
            above = first.or(above);
        }
        // In patch units: d/da = s d/dx, d/db = -s d/dy.
        let unit = |e: (f64, [f64; 2])| [e.0, s * e.1[0], -s * e.1[1]];
        let at = |a: usize, b: usize| exact[b * side + a].map(unit);
        let m = n + 1;
        let mut nodes = vec![[0.0; 4]; m * m];
        let mut present = vec![false; m * m];
        let mut starts = vec![None; m * m];
        for b in 1..side - 1 {
            for a in 1..side - 1 {
                let Some([v, vi, vj]) = at(a, b) else {
                    continue;
                };
                // (on the stack: a node's one or two estimates)
                let (mut twist, mut count) = ([0.0; 2], 0);
                if let (Some(u), Some(d)) = (at(a, b - 1), at(a, b + 1)) {
                    twist[count] = 0.5 * (d[1] - u[1]);
                    count += 1;
                }
                if let (Some(l), Some(r)) = (at(a - 1, b), at(a + 1, b)) {
                    twist[count] = 0.5 * (r[2] - l[2]);
                    count += 1;
                }
                let vij = if count == 0 {
                    0.0
                } else {
                    twist[..count].iter().sum::<f64>() / count as f64
                };
                let q = (b - 1) * m + a - 1;
                nodes[q] = [v, vi, vj, vij];
                present[q] = true;
                starts[q] = ws[b * side + a];
            }
        }
        (nodes, present, starts)
    }

    /// Which cells of a patch may be read: bit `j * n + i` for cell `(i, j)` whose
    /// square is clear of the boundary and whose interpolant at the centre, where a
    /// cubic Hermite's error peaks, is within [`allowed`] of the exact map; and
    /// each measured centre's signed distance to the boundary, in `clearance`.
    fn check(
        &self,
        k: usize,
        z00: C,
        s: f64,
        n: usize,
        (nodes, present, ws): &Patch,
        clearance: &mut [f64],
    ) -> u64 {
        let region = &self.model.regions[k];
        let mut cells = 0u64;
        for cj in 0..n {
            for ci in 0..n {
                let q = cj * (n + 1) + ci;
                let corners = [q, q + 1, q + n + 1, q + n + 2];
                if !corners.iter().all(|&c| present[c]) {
                    continue;
                }
                let zc = z00 + C::new((ci as f64 + 0.5) * s, -(cj as f64 + 0.5) * s);
                let p = [zc.re, zc.im];
                let d = self.signed_distance(region, self.walls[k].as_ref(), p);
                clearance[cj * n + ci] = d;
                if d <= std::f64::consts::FRAC_1_SQRT_2 * s {
                    continue;
                }
                // Measured, not assumed: the interpolant at the centre against the map.
                let mut guess = ws[q];
                let Some((want, _)) = self.exact(k, zc, &mut guess) else {
                    continue;
                };
                let (got, _, _) = bicubic(corners.map(|c| &nodes[c]), 0.5, 0.5);
                if (got - want).abs() <= allowed(want, self.model.outside) {
                    cells |= 1u64 << (cj * n + ci);
                }
            }
        }
        cells
    }

    /// The refinement of cell `(ci, cj)` of tile `(ti, tj)`.
    fn refine(&self, tile: &Tile, ti: usize, tj: usize, ci: usize, cj: usize) -> Option<Box<Fine>> {
        let z00 = self.node_z((ti * TILE + ci) as isize, (tj * TILE + cj) as isize);
        let s = self.grid.pixel / FINE as f64;
        let k = tile.region;
        let start = tile.ws[cj * (TILE + 1) + ci].or(tile.ws[(cj + 1) * (TILE + 1) + ci + 1]);
        let patch = self.patch(k, z00, s, FINE, start);
        let mut clearance = [0.0; FINE * FINE];
        let cells = self.check(k, z00, s, FINE, &patch, &mut clearance);
        (cells != 0).then(|| {
            Box::new(Fine {
                nodes: patch.0,
                cells,
            })
        })
    }
}

/// One robot's view of the analytic field: the table where it may be read, the
/// exact map (with the robot's own inverse-map hints) everywhere else.
pub struct Tabulated<'a> {
    table: &'a Table<'a>,
    exact: Tracked<'a>,
    model: &'a FieldModel,
    /// Whether a lookup fell back to the exact map (whose hints move) since
    /// [`Scene::pure_lookups`] was last asked: until one does, the lookups are
    /// table reads, the same numbers when asked again.
    moved: Cell<bool>,
}

impl<'a> Tabulated<'a> {
    pub fn new(table: &'a Table<'a>, model: &'a FieldModel) -> Tabulated<'a> {
        Tabulated {
            table,
            exact: Tracked::new(model),
            model,
            moved: Cell::new(false),
        }
    }
}

impl Scene for Tabulated<'_> {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        match self.table.value(p) {
            Some(v) => v,
            None => {
                self.moved.set(true);
                self.exact.intensity(p)
            }
        }
    }

    fn intensity_pair(&self, c: [f64; 2], o: [f64; 2]) -> (f64, f64) {
        let (a, b) = ([c[0] + o[0], c[1] + o[1]], [c[0] - o[0], c[1] - o[1]]);
        match (self.table.value(a), self.table.value(b)) {
            (Some(l), Some(r)) => (l, r),
            _ => {
                self.moved.set(true);
                self.exact.intensity_pair(c, o)
            }
        }
    }

    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.table.lookup(p).unwrap_or_else(|| {
            self.moved.set(true);
            self.exact.intensity_grad(p)
        })
    }

    /// True when every lookup since the last asking was read from the table (a
    /// function of the point alone; the table's lazily built tiles are functions
    /// of their position): the stall event then reads the speed the right-hand
    /// side found instead of reading the motors' cells again, the same number.
    fn pure_lookups(&self) -> bool {
        !self.moved.replace(false)
    }

    fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        self.table.clearance(p)
    }

    fn inside(&self, p: [f64; 2]) -> Option<f64> {
        self.table.inside(p)
    }

    fn patch_mean(&self, p: [f64; 2], sensor: Sensor, heading: f64) -> f64 {
        // Mid-corridor the table knows the cell is clear of the walls: the same
        // four-node rule `field_patch_mean` would choose, without measuring.
        if self.table.clear_by(p, sensor.size_um) {
            // (the heading's sine and cosine as the right-hand side just found them)
            let turned = super::robot::heading_sin_cos(heading);
            return node_mean_turned(|q| self.intensity(q), p, sensor, turned);
        }
        let distance = |k: usize, q| self.table.region_distance(k, q);
        field_patch_mean_by(
            self.model,
            distance,
            |q| self.intensity(q),
            p,
            sensor,
            heading,
        )
    }
}
