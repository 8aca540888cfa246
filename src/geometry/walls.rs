//! Distances to a polygon's boundary, with some sides open (a region's exits).
//! Built on the SC crate's polygon primitives, so both agree on what is inside.

use num_complex::Complex64 as C;

fn z(p: [f64; 2]) -> C {
    C::new(p[0], p[1])
}

fn side_distance(poly: &[[f64; 2]], k: usize, p: [f64; 2]) -> f64 {
    sc::segment_distance(z(p), z(poly[k]), z(poly[(k + 1) % poly.len()]))
}

/// The least squared distance from `p` to the sides `k` of `poly` with `keep(k)`.
/// Its root is the least of their distances bit for bit (the root is monotone and
/// correctly rounded), at one root instead of one per side.
fn nearest_sqr(poly: &[[f64; 2]], keep: impl Fn(usize) -> bool, p: [f64; 2]) -> f64 {
    let (n, zp) = (poly.len(), z(p));
    let mut best = f64::INFINITY;
    let Some(&last) = poly.last() else {
        return best;
    };
    let mut a = z(last);
    for (k, &v) in poly.iter().enumerate() {
        // side n - 1 first (from the last vertex to the first), then 0, 1, ...
        let side = if k == 0 { n - 1 } else { k - 1 };
        let b = z(v);
        if keep(side) {
            best = best.min(sc::segment_distance_sqr(zp, a, b));
        }
        a = b;
    }
    best
}

/// Signed distance from a point to a polygon's boundary: positive inside.
pub fn signed_distance(poly: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let d = nearest_sqr(poly, |_| true, p).sqrt();
    // (no copy of the vertices: this is on every robot's event checks)
    if sc::crossing_inside_by(poly.len(), |k| z(poly[k]), z(p)) {
        d
    } else {
        -d
    }
}

/// Distance to the walls of a polygon whose sides `is_exit` are open: positive
/// inside, and beyond an exit (where the nearest side is open), negative outside a
/// wall. (A predicate, so callers on a robot's hot path need not build a list.)
pub fn wall_clearance(poly: &[[f64; 2]], is_exit: impl Fn(usize) -> bool, p: [f64; 2]) -> f64 {
    if !(0..poly.len()).any(&is_exit) {
        return signed_distance(poly, p);
    }
    let wall = nearest_sqr(poly, |k| !is_exit(k), p).sqrt();
    let open = nearest_sqr(poly, &is_exit, p).sqrt();
    if signed_distance(poly, p) >= 0.0 || open < wall {
        wall
    } else {
        -wall
    }
}

/// The exit (index into `exits`, each a side number) nearest to a point, for where
/// a robot left.
pub fn nearest_exit(poly: &[[f64; 2]], exits: &[usize], p: [f64; 2]) -> Option<usize> {
    exits
        .iter()
        .enumerate()
        .map(|(i, &side)| (i, side_distance(poly, side, p)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}
