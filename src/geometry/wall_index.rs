//! A polygon's signed distance (`walls::signed_distance`) from a few of its sides:
//! a robot asks for it at every step's end and inside steps (the wall event, the
//! path's least clearance), and a corridor's point is near only a few of its
//! sides. The plane around the polygon is cut into square cells; each keeps the
//! sides that can be the nearest to one of its points, and whether it lies wholly
//! inside or outside. The least squared distance over those sides is the least over
//! all of them bit for bit (the nearest side is among them, and a minimum does not
//! depend on the order), its root the same root; the sign is the crossing test's.

use num_complex::Complex64 as C;

/// Cells along the polygon's longer side.
const CELLS: f64 = 64.0;

/// A cell's side (µm-scaled) relative margin on the candidates' bound: distances
/// are compared after rounding, so a side a few ulps past the bound is kept.
const MARGIN: f64 = 1e-9;

/// Whether a cell is known to lie inside or outside the polygon (or meets its
/// boundary: measured per point).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Side {
    Inside,
    Outside,
    Unknown,
}

/// The cells of one polygon.
#[derive(Clone, Debug)]
pub struct WallIndex {
    poly: Vec<[f64; 2]>,
    /// Lower-left corner of cell `(0, 0)`, the cells' side, and their counts.
    x0: f64,
    y0: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    /// Per cell `(nx * row + column)`: its candidate sides, `sides[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    sides: Vec<u16>,
    side: Vec<Side>,
}

/// Distance between the boxes `[a0, a1] x [b0, b1]` and `[c0, c1] x [d0, d1]`.
fn box_gap(a: [f64; 4], b: [f64; 4]) -> f64 {
    let dx = (a[0] - b[1]).max(b[0] - a[1]).max(0.0);
    let dy = (a[2] - b[3]).max(b[2] - a[3]).max(0.0);
    dx.hypot(dy)
}

impl WallIndex {
    /// The index of `poly`; `None` for polygons it would not help (a few sides, more
    /// than `u16` of them, or not finite).
    pub fn new(poly: &[[f64; 2]]) -> Option<WallIndex> {
        let n = poly.len();
        if n < 8 || n > usize::from(u16::MAX) || poly.iter().flatten().any(|v| !v.is_finite()) {
            return None;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for v in poly {
            for k in 0..2 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        if extent <= 0.0 {
            return None;
        }
        let cell = extent / CELLS;
        // (the vertices are finite: so are the extent and the gaps below)
        // One cell of margin round the polygon: points near it outside are common.
        let (x0, y0) = (lo[0] - cell, lo[1] - cell);
        let nx = ((hi[0] - x0) / cell).ceil() as usize + 1;
        let ny = ((hi[1] - y0) / cell).ceil() as usize + 1;
        let side_box = |k: usize| {
            let (a, b) = (poly[k], poly[(k + 1) % n]);
            [
                a[0].min(b[0]),
                a[0].max(b[0]),
                a[1].min(b[1]),
                a[1].max(b[1]),
            ]
        };
        let boxes: Vec<[f64; 4]> = (0..n).map(side_box).collect();
        let z = |p: [f64; 2]| C::new(p[0], p[1]);
        let (mut start, mut sides, mut side) = (vec![0u32], Vec::new(), Vec::new());
        for r in 0..ny {
            for c in 0..nx {
                let (cx0, cy0) = (x0 + c as f64 * cell, y0 + r as f64 * cell);
                let b = [cx0, cx0 + cell, cy0, cy0 + cell];
                let corners = [[b[0], b[2]], [b[1], b[2]], [b[0], b[3]], [b[1], b[3]]];
                // The nearest side to any point of the cell is within the least,
                // over sides, of their farthest distance from the cell (at a corner:
                // distance to a segment is convex), and no side nearer to the
                // cell than that can be ruled out.
                let far = (0..n)
                    .map(|k| {
                        corners
                            .iter()
                            .map(|&q| sc::segment_distance(z(q), z(poly[k]), z(poly[(k + 1) % n])))
                            .fold(0.0, f64::max)
                    })
                    .fold(f64::INFINITY, f64::min);
                let bound = far + MARGIN * (cell + far);
                let mut touches = false;
                for (k, sb) in boxes.iter().enumerate() {
                    let gap = box_gap(b, *sb);
                    if gap <= bound {
                        sides.push(k as u16);
                    }
                    touches |= gap <= MARGIN * cell;
                }
                start.push(sides.len() as u32);
                side.push(if touches {
                    Side::Unknown
                } else {
                    // No side meets the cell (with a margin): all of it is on the
                    // side of its centre.
                    let m = [0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])];
                    if sc::crossing_inside_by(n, |k| z(poly[k]), z(m)) {
                        Side::Inside
                    } else {
                        Side::Outside
                    }
                });
            }
        }
        Some(WallIndex {
            poly: poly.to_vec(),
            x0,
            y0,
            cell,
            nx,
            ny,
            start,
            sides,
            side,
        })
    }

    /// The polygon indexed.
    pub fn polygon(&self) -> &[[f64; 2]] {
        &self.poly
    }

    /// The cell holding `p`, if any.
    #[inline]
    fn cell_of(&self, p: [f64; 2]) -> Option<usize> {
        let (u, v) = ((p[0] - self.x0) / self.cell, (p[1] - self.y0) / self.cell);
        // (false for NaN)
        if !(u >= 0.0 && v >= 0.0) {
            return None;
        }
        let (c, r) = (u as usize, v as usize);
        (c < self.nx && r < self.ny).then_some(r * self.nx + c)
    }

    /// [`super::wall_clearance`] of the polygon at `p` with its sides `is_exit`
    /// open, bit for bit (indexed without exits, else the plain one).
    pub fn wall_clearance(&self, is_exit: impl Fn(usize) -> bool, p: [f64; 2]) -> f64 {
        if (0..self.poly.len()).any(&is_exit) {
            return super::wall_clearance(&self.poly, is_exit, p);
        }
        self.signed_distance(p)
    }

    /// Whether `p` is inside the polygon, if its cell alone tells (no side within
    /// the margin of the cell): then `sc::Polygon::contains` of the same vertices,
    /// in either orientation, says the same, as `p` is at least `MARGIN` cells
    /// (far more than the crossing test's rounding, or `contains`'s boundary
    /// tolerance of 1e-14 diameters) from every side's bounding box. `None`: ask
    /// the polygon.
    #[inline]
    pub fn known_inside(&self, p: [f64; 2]) -> Option<bool> {
        match self.side[self.cell_of(p)?] {
            Side::Inside => Some(true),
            Side::Outside => Some(false),
            Side::Unknown => None,
        }
    }

    /// [`super::signed_distance`] of the polygon at `p`, bit for bit.
    pub fn signed_distance(&self, p: [f64; 2]) -> f64 {
        let Some(k) = self.cell_of(p) else {
            return super::signed_distance(&self.poly, p);
        };
        let (n, zp) = (self.poly.len(), C::new(p[0], p[1]));
        let vertex = |k: usize| C::new(self.poly[k][0], self.poly[k][1]);
        let mut best = f64::INFINITY;
        for &s in &self.sides[self.start[k] as usize..self.start[k + 1] as usize] {
            let s = usize::from(s);
            let next = if s + 1 == n { 0 } else { s + 1 };
            best = best.min(sc::segment_distance_sqr(zp, vertex(s), vertex(next)));
        }
        let d = best.sqrt();
        let inside = match self.side[k] {
            Side::Inside => true,
            Side::Outside => false,
            Side::Unknown => sc::crossing_inside_by(n, vertex, zp),
        };
        if inside { d } else { -d }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The maze's corridor (mm), and a star with slanted sides.
    fn polygons() -> Vec<Vec<[f64; 2]>> {
        let maze = [
            (-2.8, -1.8),
            (3.0, -1.8),
            (3.0, -0.6),
            (-2.6, -0.6),
            (-2.6, -0.2),
            (3.0, -0.2),
            (3.0, 1.0),
            (-2.6, 1.0),
            (-2.6, 1.4),
            (2.8, 1.4),
            (2.8, 1.8),
            (-3.0, 1.8),
            (-3.0, 0.6),
            (2.6, 0.6),
            (2.6, 0.2),
            (-3.0, 0.2),
            (-3.0, -1.0),
            (2.6, -1.0),
            (2.6, -1.4),
            (-2.8, -1.4),
        ]
        .map(|(x, y)| [1000.0 * x, 1000.0 * y])
        .to_vec();
        let star = (0..14)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 14.0;
                let r = if k % 2 == 0 {
                    1500.0
                } else {
                    600.0 + 35.0 * k as f64
                };
                [r * a.cos() + 12.5, r * a.sin() - 3.0]
            })
            .collect();
        vec![maze, star]
    }

    /// Bit for bit the plain signed distance: on a fine lattice over and round the
    /// polygon (cells wholly inside, outside and on the walls), on the vertices and
    /// sides and next to them to the last bit, far away and at NaN.
    #[test]
    fn indexed_distances_are_the_plain_ones_bit_for_bit() {
        for poly in polygons() {
            let index = WallIndex::new(&poly).expect("indexed");
            let mut ps = vec![[f64::NAN, 0.0], [0.0, f64::NAN], [1e9, -1e9], [-1e300, 0.0]];
            for (k, v) in poly.iter().enumerate() {
                let w = poly[(k + 1) % poly.len()];
                for t in [0.0, 0.25, 0.5, 0.999] {
                    let q = [v[0] + t * (w[0] - v[0]), v[1] + t * (w[1] - v[1])];
                    ps.extend([q, [q[0].next_up(), q[1]], [q[0], q[1].next_down()]]);
                    ps.extend([[q[0] + 0.5, q[1] - 0.5], [q[0] - 3.0, q[1] + 7.0]]);
                }
            }
            let (lo, hi) = (-3400.0, 3400.0);
            let steps = 700;
            for a in 0..=steps {
                for b in 0..=steps / 2 {
                    let x = lo + (hi - lo) * a as f64 / steps as f64 + 0.123;
                    let y = lo + (hi - lo) * 2.0 * b as f64 / steps as f64 - 0.077;
                    ps.push([x, y]);
                }
            }
            let (mut inside, mut outside) = (0, 0);
            for &p in &ps {
                let (got, want) = (
                    index.signed_distance(p),
                    super::super::signed_distance(&poly, p),
                );
                let same = got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan());
                assert!(same, "at {p:?}: {got} vs {want}");
                inside += usize::from(want > 0.0);
                outside += usize::from(want < 0.0);
            }
            assert!(
                inside > 1000 && outside > 1000,
                "{inside} inside, {outside} outside"
            );
            // Where a cell knows its side, so does the map's polygon test (the
            // vertices validated, counter-clockwise as the map keeps them).
            let verts: Vec<C> = poly.iter().map(|v| C::new(v[0], v[1])).collect();
            let reversed: Vec<C> = verts.iter().rev().copied().collect();
            let polygons = [&verts, &reversed].map(|v| sc::validate_polygon(v).expect("simple"));
            let mut told = 0;
            for p in &ps {
                if let Some(known) = index.known_inside(*p) {
                    told += 1;
                    for polygon in &polygons {
                        assert_eq!(known, polygon.contains(C::new(p[0], p[1])), "at {p:?}");
                    }
                }
            }
            // (not vacuous: 88 578 of the maze's 246 455 points are told)
            assert!(told > 1000, "{told} of {} told", ps.len());
            // And it reads few sides where it knows the side.
            let known = index.side.iter().filter(|s| **s != Side::Unknown).count();
            assert!(
                known > index.side.len() / 4,
                "{known} of {} cells known",
                index.side.len()
            );
        }
    }
}
