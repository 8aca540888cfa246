//! The rectangle map: similarities, L-shapes, moduli, and composition with strips.
//! Rectangle maps: virtual rectangle 0, L, L+i, i.
#[path = "common/polygons.rs"]
mod polygons;

use sc::{Complex64 as C, Grid, MapKind, ScMap};

fn c(x: f64, y: f64) -> C {
    C::new(x, y)
}

/// The serpentine corridor and its four corridor-end corners in CCW order.
fn maze(segments: usize, run: f64) -> (Vec<C>, [usize; 4]) {
    let (poly, nr) = polygons::serpentine(segments, run);
    let n = poly.len();
    (poly, [0, nr - 1, nr, n - 1])
}

/// Points filling the rectangle, `margin` inside its boundary.
fn rect_grid(len: f64, nx: usize, ny: usize, margin: f64) -> Vec<C> {
    let mut v = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            v.push(c(
                margin + (len - 2.0 * margin) * i as f64 / (nx - 1) as f64,
                margin + (1.0 - 2.0 * margin) * j as f64 / (ny - 1) as f64,
            ));
        }
    }
    v
}

/// Fourth-order central difference of f at w along the complex step h.
pub fn fd4(f: impl Fn(C) -> C, w: C, h: impl Into<C>) -> C {
    let h = h.into();
    (8.0 * (f(w + h) - f(w - h)) - (f(w + 2.0 * h) - f(w - 2.0 * h))) / (12.0 * h)
}

/// Vertices reproduced, inverse(forward(w)) = w, f' against central
/// differences, inverse_grid consistent with forward.
fn check_rect(map: &ScMap, poly: &[C], nx: usize, tol_fd: f64) {
    let len = map.rectangle_length().unwrap();
    let mut worst_v: f64 = 0.0;
    for (u, v) in poly.iter().enumerate() {
        let w = map.prevertex_of(u).unwrap();
        assert!(map.virtual_contains(w));
        worst_v = worst_v.max((map.forward(w) - v).norm());
    }
    assert!(worst_v < 1e-10, "vertex error {worst_v:e}");
    let (mut worst_inv, mut worst_fd): (f64, f64) = (0.0, 0.0);
    let d_mid = map.derivative(c(0.5 * len, 0.5)).norm();
    for w in rect_grid(len, nx, 9, 0.01) {
        let z = map.forward(w);
        let back = map.inverse(z).unwrap();
        worst_inv = worst_inv.max((back - w).norm());
        // Fourth-order central differences along both axes, with a step
        // scaled to the distance from the boundary (error ~ (h/dist)^4).
        let dist = w.re.min(len - w.re).min(w.im).min(1.0 - w.im);
        let h = (0.01 * dist).min(1e-3);
        let fd = fd4(|t| map.forward(t), w, h);
        let fdi = fd4(|t| map.forward(t), w, c(0.0, h));
        let d = map.derivative(w);
        // Relative to |f'| or, where f' is small (reflex corners, whose f is
        // rounded to |f| * 1e-16), to its value at the centre.
        let scale = d.norm().max(d_mid);
        worst_fd = worst_fd.max(((fd - d).norm().max((fdi - d).norm())) / scale);
    }
    assert!(worst_inv < 1e-10, "inverse error {worst_inv:e}");
    assert!(worst_fd < tol_fd, "f' vs differences {worst_fd:e}");
    // A coarse pixel grid over the polygon.
    let (mut lo, mut hi) = (poly[0], poly[0]);
    for v in poly {
        lo = c(lo.re.min(v.re), lo.im.min(v.im));
        hi = c(hi.re.max(v.re), hi.im.max(v.im));
    }
    // Pixel centres off the vertices (Newton cannot land on a reflex corner).
    lo -= c(0.00123, 0.00071);
    let pixel = (hi.re - lo.re).max(hi.im - lo.im) / 97.0;
    let grid = Grid {
        x0: lo.re,
        y1: hi.im,
        pixel,
        width: ((hi.re - lo.re) / pixel).ceil() as usize,
        height: ((hi.im - lo.im) / pixel).ceil() as usize,
    };
    let img = map.inverse_grid(&grid);
    let mut n_in = 0;
    for j in 0..grid.height {
        for i in 0..grid.width {
            let z = grid.centre(i, j);
            if let Some(w) = img[j * grid.width + i] {
                n_in += 1;
                assert!(map.virtual_contains(w));
                assert!((map.forward(w) - z).norm() < 1e-10, "pixel {i},{j}");
            } else {
                assert!(!map.contains(z), "pixel {i},{j} inside but not inverted");
            }
        }
    }
    assert!(n_in > 100);
}

#[test]
fn rectangle_polygon_maps_to_itself_by_a_similarity() {
    // A 3 x 1 rectangle, scaled by 2, rotated, shifted; also given clockwise.
    let s = C::from_polar(2.0, 0.7);
    let z0 = c(1.0, -2.0);
    let base = [c(0.0, 0.0), c(3.0, 0.0), c(3.0, 1.0), c(0.0, 1.0)];
    let ccw: Vec<C> = base.iter().map(|u| s * u + z0).collect();
    let map = ScMap::new(
        &ccw,
        MapKind::Rectangle {
            corners: [0, 1, 2, 3],
        },
        1e-12,
    )
    .unwrap();
    let len = map.rectangle_length().unwrap();
    assert!((len - 3.0).abs() < 1e-12, "L = {len}");
    for w in rect_grid(3.0, 13, 5, 0.0) {
        assert!((map.forward(w) - (s * w + z0)).norm() < 1e-12, "w={w}");
        assert!((map.derivative(w) - s).norm() < 1e-12, "w={w}");
    }
    // Clockwise input: user corners 1 and 3 trade roles (corner 3 goes to
    // L), so the reversed vertex list with corners [0, 1, 2, 3] gives the
    // same map.
    let cw: Vec<C> = vec![ccw[0], ccw[3], ccw[2], ccw[1]];
    let map = ScMap::new(
        &cw,
        MapKind::Rectangle {
            corners: [0, 1, 2, 3],
        },
        1e-12,
    )
    .unwrap();
    assert!((map.rectangle_length().unwrap() - 3.0).abs() < 1e-12);
    assert!((map.prevertex_of(3).unwrap() - c(3.0, 0.0)).norm() < 1e-12);
    for w in rect_grid(3.0, 13, 5, 0.0) {
        assert!((map.forward(w) - (s * w + z0)).norm() < 1e-12, "w={w}");
        assert!((map.derivative(w) - s).norm() < 1e-12, "w={w}");
    }
}

#[test]
fn lshape_rectangle_maps_for_all_corner_choices() {
    // Every side of the rectangle carries a vertex in some of these.
    let l = polygons::lshape();
    for corners in [[0, 1, 2, 4], [0, 1, 3, 5], [1, 2, 4, 5], [0, 2, 3, 4]] {
        let map = ScMap::new(&l, MapKind::Rectangle { corners }, 1e-12).unwrap();
        let a = map.accuracy();
        assert!(a.side_residual < 1e-11 && a.boundary_error < 1e-11, "{a:?}");
        check_rect(&map, &l, 25, 1e-8);
    }
}

#[test]
fn lshape_rectangle_symmetric_corners_give_a_square() {
    // Corners 0, 1, 3, 5 of the L-shape: the reflection in the diagonal
    // y = x swaps the roles of the rectangle's sides, so L = 1 and the
    // reflex corner's prevertex is L + i.
    let map = ScMap::new(
        &polygons::lshape(),
        MapKind::Rectangle {
            corners: [0, 1, 3, 5],
        },
        1e-12,
    )
    .unwrap();
    let len = map.rectangle_length().unwrap();
    assert!((len - 1.0).abs() < 1e-12, "L = {len}");
    let p2 = map.prevertex_of(2).unwrap();
    let p4 = map.prevertex_of(4).unwrap();
    // The reflection acts on the rectangle as u -> i conj(u), taking
    // prevertex 2 (right side, 1 + i y) to prevertex 4 (top side, y + i).
    assert!(
        p2.re == len && (p4 - c(p2.im, 1.0)).norm() < 1e-11,
        "{p2} {p4}"
    );
    for w in [c(0.3, 0.2), c(0.9, 0.5), c(0.05, 0.95)] {
        let z = map.forward(w);
        let zr = map.forward(c(0.0, 1.0) * w.conj());
        assert!((zr - c(z.im, z.re)).norm() < 1e-11, "w={w}");
    }
}

#[test]
fn rectangle_map_composed_with_its_strip_map_is_the_polygons_strip_map() {
    // Independent check of L and the rectangle formula: with g the polygon's
    // strip map (ends at corners 0 and 2) and h the strip map of the
    // rectangle 0, L, L+i, i itself (its own parameter problem, solved by
    // ScMap), the prevertex gaps of corners 1 and 3 must agree, and
    // f(h(w - a)) = g(w) with a = g's prevertex of corner 1.
    let l = polygons::lshape();
    for corners in [[0, 1, 2, 4], [1, 2, 4, 5]] {
        let f = ScMap::new(&l, MapKind::Rectangle { corners }, 1e-12).unwrap();
        let len = f.rectangle_length().unwrap();
        let g = ScMap::new(
            &l,
            MapKind::Strip {
                ends: (corners[0], corners[2]),
            },
            1e-12,
        )
        .unwrap();
        let rect = [c(0.0, 0.0), c(len, 0.0), c(len, 1.0), c(0.0, 1.0)];
        let h = ScMap::new(&rect, MapKind::Strip { ends: (0, 2) }, 1e-12).unwrap();
        let a = g.prevertex_of(corners[1]).unwrap();
        let b = g.prevertex_of(corners[3]).unwrap();
        let hb = h.prevertex_of(3).unwrap();
        assert!(h.prevertex_of(1).unwrap().norm() < 1e-14);
        assert!((hb - (b - a)).norm() < 1e-10, "{hb} vs {}", b - a);
        let mut worst: f64 = 0.0;
        for i in 0..30 {
            for y in [0.03, 0.3, 0.5, 0.8, 0.97] {
                let w = c(a.re - 3.0 + 6.0 * i as f64 / 29.0, y);
                worst = worst.max((f.forward(h.forward(w - a)) - g.forward(w)).norm());
            }
        }
        assert!(worst < 1e-10, "{corners:?}: {worst:e}");
    }
}

#[test]
fn maze_rectangle_map() {
    // 24-vertex serpentine corridor, rectangle corners at the corridor ends:
    // an elongated rectangle (L ~ corridor length / width).
    let (poly, corners) = maze(11, 4.0);
    let t = std::time::Instant::now();
    let map = ScMap::new(&poly, MapKind::Rectangle { corners }, 1e-10).unwrap();
    let secs = t.elapsed().as_secs_f64();
    let a = map.accuracy();
    let len = map.rectangle_length().unwrap();
    println!("maze rectangle: L = {len:.6}, {:.1} ms, {a:?}", secs * 1e3);
    assert!(len > 25.0, "L = {len}");
    assert!(a.side_residual < 1e-10 && a.boundary_error < 1e-10, "{a:?}");
    check_rect(&map, &poly, 120, 1e-8);
}

#[test]
fn thin_rectangles_l_below_one() {
    // A 1 x 3 (tall) rectangle with corner 0 -> 1 along the short side:
    // L = 1/3 and f(u) = 3 u (a similarity).
    let tall = [c(0.0, 0.0), c(1.0, 0.0), c(1.0, 3.0), c(0.0, 3.0)];
    let map = ScMap::new(
        &tall,
        MapKind::Rectangle {
            corners: [0, 1, 2, 3],
        },
        1e-12,
    )
    .unwrap();
    let len = map.rectangle_length().unwrap();
    assert!((len - 1.0 / 3.0).abs() < 1e-12, "L = {len}");
    assert!((map.prevertex_of(2).unwrap() - c(len, 1.0)).norm() < 1e-12);
    for w in rect_grid(len, 5, 7, 0.0) {
        assert!((map.forward(w) - 3.0 * w).norm() < 1e-11, "w={w}");
        assert!((map.derivative(w) - c(3.0, 0.0)).norm() < 1e-11, "w={w}");
        assert!(map.virtual_contains(w));
    }
    assert!(!map.virtual_contains(c(0.5, 0.5)));
    // The maze with its corners rotated by one: L is the reciprocal of the
    // unrotated map's, and everything still round-trips.
    let (poly, k) = maze(7, 4.0);
    let long = ScMap::new(&poly, MapKind::Rectangle { corners: k }, 1e-11).unwrap();
    let rot = [k[3], k[0], k[1], k[2]];
    let t = std::time::Instant::now();
    let thin = ScMap::new(&poly, MapKind::Rectangle { corners: rot }, 1e-11).unwrap();
    let secs = t.elapsed().as_secs_f64();
    let (l1, l2) = (
        long.rectangle_length().unwrap(),
        thin.rectangle_length().unwrap(),
    );
    println!(
        "maze L = {l1:.6}, rotated L = {l2:.3e}, {:.1} ms",
        secs * 1e3
    );
    assert!((l1 * l2 - 1.0).abs() < 1e-10, "{l1} * {l2}");
    // The maps differ by the rotation of the rectangle taking i -> 0,
    // 0 -> L2, L1 -> L2 + i: u = (1 + i w) / L1.
    for w in [c(0.3, 0.2), c(5.0, 0.5), c(l1 - 0.1, 0.9)] {
        let u = (c(1.0, 0.0) + c(0.0, 1.0) * w) / l1;
        assert!(thin.virtual_contains(u), "{u}");
        assert!((thin.forward(u) - long.forward(w)).norm() < 1e-10, "w={w}");
    }
    check_rect(&thin, &poly, 9, 1e-8);
}
