//! Polygon validation and plane geometry.

use num_complex::Complex64 as C;

use super::error::PolygonError;

/// A validated simple polygon, stored counter-clockwise.
#[derive(Debug, Clone)]
pub struct Polygon {
    /// Vertices in CCW order; internal index k is user index `user_index(k)`.
    pub vertices: Vec<C>,
    /// Interior angles as multiples of pi (CCW order).
    pub alpha: Vec<f64>,
    /// The user gave the vertices clockwise.
    pub reversed: bool,
    pub area: f64,
    pub perimeter: f64,
    pub diameter: f64,
}

impl Polygon {
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// User's vertex number of internal vertex `k` (reversal keeps vertex 0 first).
    pub fn user_index(&self, k: usize) -> usize {
        let n = self.len();
        if self.reversed { (n - k) % n } else { k }
    }

    /// Internal index of user vertex `u` (the mapping is an involution).
    pub fn internal_index(&self, u: usize) -> usize {
        self.user_index(u)
    }

    /// Side k runs from vertex k to vertex k+1 (CCW).
    pub fn side(&self, k: usize) -> (C, C) {
        let n = self.len();
        (self.vertices[k], self.vertices[(k + 1) % n])
    }

    pub fn side_length(&self, k: usize) -> f64 {
        let (a, b) = self.side(k);
        (b - a).norm()
    }

    /// Point-in-polygon by crossing number (boundary points count as inside).
    pub fn contains(&self, z: C) -> bool {
        // The crossing test first: it settles every point inside, and the boundary
        // distance (a square root per side) is only needed for the rest.
        crossing_inside(&self.vertices, z) || self.boundary_distance(z) <= 1e-14 * self.diameter
    }

    /// Distance from z to the boundary.
    pub fn boundary_distance(&self, z: C) -> f64 {
        // One square root for the nearest side (the root is monotone and correctly
        // rounded: the same bits as the least of the sides' distances).
        (0..self.len())
            .map(|k| {
                let (a, b) = self.side(k);
                segment_distance_sqr(z, a, b)
            })
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    }

    /// Sorted x coordinates where the horizontal line Im z = y crosses the boundary.
    pub fn row_crossings(&self, y: f64, out: &mut Vec<f64>) {
        out.clear();
        for k in 0..self.len() {
            let (a, b) = self.side(k);
            if (a.im > y) != (b.im > y) {
                out.push(a.re + (y - a.im) * (b.re - a.re) / (b.im - a.im));
            }
        }
        out.sort_by(f64::total_cmp);
    }

    /// Does the open segment p-q stay inside (cross no side)?
    pub fn segment_inside(&self, p: C, q: C) -> bool {
        (0..self.len()).all(|k| {
            let (a, b) = self.side(k);
            !segments_cross(p, q, a, b)
        }) && self.contains((p + q) * 0.5)
    }
}

/// Point-in-polygon by the crossing number, for any closed vertex list (either
/// winding; points on the boundary may fall either way).
pub fn crossing_inside(vertices: &[C], z: C) -> bool {
    crossing_inside_by(vertices.len(), |k| vertices[k], z)
}

/// [`crossing_inside`] for `n` vertices given by `vertex(k)`, so callers that keep
/// their vertices in another layout need not copy them.
pub fn crossing_inside_by(n: usize, vertex: impl Fn(usize) -> C, z: C) -> bool {
    let mut inside = false;
    if n == 0 {
        return inside;
    }
    // Side k runs from vertex k to k + 1; the last closes the loop (taken first:
    // the parity does not depend on the order, and no `%` per side).
    let mut prev = vertex(n - 1);
    for k in 0..n {
        let (a, b) = (prev, vertex(k));
        prev = b;
        if (a.im > z.im) != (b.im > z.im) {
            let x = a.re + (z.im - a.im) * (b.re - a.re) / (b.im - a.im);
            if x > z.re {
                inside = !inside;
            }
        }
    }
    inside
}

/// Distance from z to the segment a–b.
pub fn segment_distance(z: C, a: C, b: C) -> f64 {
    segment_distance_sqr(z, a, b).sqrt()
}

/// The square of [`segment_distance`] (whose root it is, bit for bit): the nearest
/// of many sides needs one root.
pub fn segment_distance_sqr(z: C, a: C, b: C) -> f64 {
    let d = b - a;
    let t = ((z - a) * d.conj()).re / d.norm_sqr();
    let t = t.clamp(0.0, 1.0);
    (z - (a + d * t)).norm_sqr()
}

fn cross(a: C, b: C) -> f64 {
    a.re * b.im - a.im * b.re
}

/// Proper or touching intersection of closed segments p1p2 and q1q2.
pub fn segments_cross(p1: C, p2: C, q1: C, q2: C) -> bool {
    let d1 = cross(q2 - q1, p1 - q1);
    let d2 = cross(q2 - q1, p2 - q1);
    let d3 = cross(p2 - p1, q1 - p1);
    let d4 = cross(p2 - p1, q2 - p1);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |a: C, b: C, z: C, d: f64| {
        d == 0.0
            && z.re >= a.re.min(b.re)
            && z.re <= a.re.max(b.re)
            && z.im >= a.im.min(b.im)
            && z.im <= a.im.max(b.im)
    };
    on(q1, q2, p1, d1) || on(q1, q2, p2, d2) || on(p1, p2, q1, d3) || on(p1, p2, q2, d4)
}

/// Check a polygon and compute its geometry; CW input is reversed to CCW.
pub fn validate_polygon(vertices: &[C]) -> Result<Polygon, PolygonError> {
    let n = vertices.len();
    if n < 3 {
        return Err(PolygonError::TooFewVertices { n });
    }
    if let Some(i) = vertices
        .iter()
        .position(|v| !v.re.is_finite() || !v.im.is_finite())
    {
        return Err(PolygonError::NonFinite { i });
    }
    // Areas and angles multiply coordinates: beyond 1e150 they overflow.
    if let Some(i) = vertices
        .iter()
        .position(|v| v.re.abs() > 1e150 || v.im.abs() > 1e150)
    {
        return Err(PolygonError::TooLarge { i });
    }
    let mut diameter: f64 = 0.0;
    for i in 0..n {
        for j in i + 1..n {
            diameter = diameter.max((vertices[i] - vertices[j]).norm());
        }
    }
    for i in 0..n {
        for j in i + 1..n {
            if (vertices[i] - vertices[j]).norm() <= 1e-14 * diameter {
                return Err(PolygonError::RepeatedVertex { i, j });
            }
        }
    }
    // Shoelace area decides the winding.
    let mut area2 = 0.0;
    for k in 0..n {
        area2 += cross(vertices[k], vertices[(k + 1) % n]);
    }
    let reversed = area2 < 0.0;
    let user = |k: usize| if reversed { (n - k) % n } else { k };
    let v: Vec<C> = (0..n).map(|k| vertices[user(k)]).collect();
    let mut alpha = vec![0.0; n];
    let mut turning = 0.0;
    for k in 0..n {
        let din = v[k] - v[(k + n - 1) % n];
        let dout = v[(k + 1) % n] - v[k];
        let q = dout * din.conj();
        let turn = q.im.atan2(q.re);
        let s = (q.im / q.norm()).abs();
        if s < 1e-12 {
            if q.re > 0.0 {
                return Err(PolygonError::CollinearAt { i: user(k) });
            }
            return Err(PolygonError::Degenerate { i: user(k) });
        }
        alpha[k] = 1.0 - turn / std::f64::consts::PI;
        turning += turn;
    }
    for a in 0..n {
        for b in a + 2..n {
            if a == 0 && b == n - 1 {
                continue;
            }
            let (p1, p2) = (v[a], v[(a + 1) % n]);
            let (q1, q2) = (v[b], v[(b + 1) % n]);
            if segments_cross(p1, p2, q1, q2) {
                let (ea, eb) = (user_edge(a, n, reversed), user_edge(b, n, reversed));
                return Err(PolygonError::SelfIntersection {
                    edge_a: ea.min(eb),
                    edge_b: ea.max(eb),
                });
            }
        }
    }
    if (turning - 2.0 * std::f64::consts::PI).abs() > 1e-6 {
        // A non-simple winding that the pairwise test missed.
        return Err(PolygonError::SelfIntersection {
            edge_a: 0,
            edge_b: 0,
        });
    }
    let perimeter = (0..n).map(|k| (v[(k + 1) % n] - v[k]).norm()).sum();
    Ok(Polygon {
        vertices: v,
        alpha,
        reversed,
        area: 0.5 * area2.abs(),
        perimeter,
        diameter,
    })
}

/// User's number of internal edge k (edge k joins vertices k and k+1).
fn user_edge(k: usize, n: usize, reversed: bool) -> usize {
    if reversed {
        // Internal edge k joins user vertices (n-k)%n and (n-k-1)%n.
        (2 * n - k - 1) % n
    } else {
        k
    }
}
