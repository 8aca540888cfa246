//! Test polygons shared by the SC tests and the SC benchmark.

use sc::Complex64 as C;

/// A serpentine corridor of width 1: `segments` straight pieces alternating
/// horizontal (length `run`) and vertical (length 2). Returns the counter-clockwise
/// polygon (2 segments + 2 vertices) and the number of vertices on its right wall,
/// so that vertex 0 starts the corridor and vertex `nr` ends it on the other wall.
pub fn serpentine(segments: usize, run: f64) -> (Vec<C>, usize) {
    let mut pts = vec![C::new(0.0, 0.0)];
    let mut dir = 1.0;
    for s in 0..segments {
        let last = *pts.last().unwrap();
        if s % 2 == 0 {
            pts.push(last + C::new(dir * run, 0.0));
            dir = -dir;
        } else {
            pts.push(last + C::new(0.0, 2.0));
        }
    }
    let k = pts.len() - 1;
    let dirs: Vec<C> = (0..k)
        .map(|i| (pts[i + 1] - pts[i]) / (pts[i + 1] - pts[i]).norm())
        .collect();
    let wall = |side: f64| -> Vec<C> {
        let mut v = vec![pts[0] + dirs[0] * C::new(0.0, side * 0.5)];
        for i in 1..k {
            v.push(pts[i] + (dirs[i - 1] + dirs[i]) * C::new(0.0, side * 0.5));
        }
        v.push(pts[k] + dirs[k - 1] * C::new(0.0, side * 0.5));
        v
    };
    let right = wall(-1.0);
    let mut left = wall(1.0);
    left.reverse();
    let nr = right.len();
    let mut poly = right;
    poly.extend(left);
    (poly, nr)
}

/// The L-shape of side 2 with a unit notch, counter-clockwise from the origin.
#[allow(dead_code)]
pub fn lshape() -> Vec<C> {
    [
        (0.0, 0.0),
        (2.0, 0.0),
        (2.0, 1.0),
        (1.0, 1.0),
        (1.0, 2.0),
        (0.0, 2.0),
    ]
    .iter()
    .map(|&(x, y)| C::new(x, y))
    .collect()
}
