//! Distances to a polygon's boundary, with some sides open (a region's exits).
//! Built on the SC crate's polygon primitives, so both agree on what is inside.

use num_complex::Complex64 as C;

fn z(p: [f64; 2]) -> C {
    C::new(p[0], p[1])
}

fn side_distance(poly: &[[f64; 2]], k: usize, p: [f64; 2]) -> f64 {
    sc::segment_distance(z(p), z(poly[k]), z(poly[(k + 1) % poly.len()]))
}

/// Signed distance from a point to a polygon's boundary: positive inside.
pub fn signed_distance(poly: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let d = (0..poly.len())
        .map(|k| side_distance(poly, k, p))
        .fold(f64::INFINITY, f64::min);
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
    let (mut wall, mut open) = (f64::INFINITY, f64::INFINITY);
    for k in 0..poly.len() {
        let d = side_distance(poly, k, p);
        if is_exit(k) {
            open = open.min(d);
        } else {
            wall = wall.min(d);
        }
    }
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
