//! The Schwarz–Christoffel maps against closed forms, round trips and hard polygons.
#[path = "common/polygons.rs"]
mod polygons;

use sc::{Complex64 as C, MapKind, PolygonError, ScError, ScMap};

fn c(x: f64, y: f64) -> C {
    C::new(x, y)
}

/// The serpentine corridor with its strip ends (start corner, far-end corner).
fn maze(segments: usize, run: f64) -> (Vec<C>, (usize, usize)) {
    let (poly, nr) = polygons::serpentine(segments, run);
    (poly, (0, nr))
}

/// 2F1(a, b; c; x) by its series (|x| < 1).
fn hyp2f1(a: f64, b: f64, cc: f64, x: C) -> C {
    let mut term = C::new(1.0, 0.0);
    let mut sum = term;
    for k in 0..2000 {
        let k = k as f64;
        term *= x * ((a + k) * (b + k) / ((cc + k) * (k + 1.0)));
        sum += term;
        if term.norm() < 1e-18 {
            break;
        }
    }
    sum
}

#[test]
fn disk_square_matches_hypergeometric_closed_form() {
    // Square +-1, +-i: prevertices 1, i, -1, -i by symmetry, f(0) = 0 (centroid),
    // f(w) = w 2F1(1/2, 1/4; 5/4; w^4) / 2F1(..; 1) with 2F1(..; 1) =
    // Gamma(5/4) Gamma(1/2) / Gamma(3/4) = 1.3110287771460599 (lemniscate constant / 2).
    let sq = [c(1.0, 0.0), c(0.0, 1.0), c(-1.0, 0.0), c(0.0, -1.0)];
    let map = ScMap::new(&sq, MapKind::Disk, 1e-12).unwrap();
    let k = 1.3110287771460599;
    let mut worst: f64 = 0.0;
    for i in -19..=19 {
        for j in -19..=19 {
            let w = c(i as f64 * 0.05, j as f64 * 0.05);
            if w.norm() > 0.95 {
                continue;
            }
            let exact = w * hyp2f1(0.5, 0.25, 1.25, w.powi(4)) / k;
            worst = worst.max((map.forward(w) - exact).norm());
            // Derivative: (1 - w^4)^(-1/2) / K.
            let d = (C::new(1.0, 0.0) - w.powi(4)).powf(-0.5) / k;
            worst = worst.max((map.derivative(w) - d).norm());
        }
    }
    assert!(worst < 1e-10, "worst error {worst:e}");
}

#[test]
fn strip_square_with_diagonal_ends_is_symmetric() {
    // Ends at opposite corners 0 and 2: the reflection of the square in the
    // diagonal through the ends is w -> conj(w) + i, so the top prevertex sits
    // exactly above the bottom one (f' = C sinh(pi w)^(-1/2)), the midline
    // Im w = 1/2 maps onto that diagonal, and the half-turn w -> i - w swaps
    // the ends, so f(i/2) is the centre of the square.
    let sq = [c(0.0, 0.0), c(1.0, 0.0), c(1.0, 1.0), c(0.0, 1.0)];
    let map = ScMap::new(&sq, MapKind::Strip { ends: (0, 2) }, 1e-12).unwrap();
    let pv = map.prevertices();
    assert_eq!(pv.len(), 2);
    assert!(
        (pv[0] - c(0.0, 0.0)).norm() < 1e-12 && (pv[1] - c(0.0, 1.0)).norm() < 1e-10,
        "{pv:?}"
    );
    assert!((map.forward(c(0.0, 0.5)) - c(0.5, 0.5)).norm() < 1e-10);
    for x in [-3.0, -1.0, -0.2, 0.4, 2.0, 4.0] {
        let z = map.forward(c(x, 0.5));
        assert!((z.re - z.im).abs() < 1e-10, "x={x}: {z}");
        // Closed form of the derivative up to the constant.
        let ratio =
            map.derivative(c(x, 0.5)) / (c(x, 0.5) * std::f64::consts::PI).sinh().powf(-0.5);
        let r0 =
            map.derivative(c(0.3, 0.5)) / (c(0.3, 0.5) * std::f64::consts::PI).sinh().powf(-0.5);
        assert!((ratio - r0).norm() < 1e-9 * r0.norm(), "x={x}");
    }
}

fn check_roundtrips(map: &ScMap, poly: &[C], samples: &[C]) {
    for (u, v) in poly.iter().enumerate() {
        if let Some(w) = map.prevertex_of(u) {
            assert!((map.forward(w) - v).norm() < 1e-10, "vertex {u}");
        }
    }
    for &w in samples {
        let z = map.forward(w);
        let back = map.inverse(z).unwrap();
        assert!((back - w).norm() < 1e-10, "w={w} back={back}");
        let h = 1e-5;
        let fd = (map.forward(w + h) - map.forward(w - h)) / (2.0 * h);
        let d = map.derivative(w);
        assert!(
            (fd - d).norm() < 1e-7 * d.norm().max(1.0),
            "w={w}: {fd} vs {d}"
        );
    }
}

#[test]
fn disk_roundtrip_on_lshape() {
    let l = [
        c(0.0, 0.0),
        c(2.0, 0.0),
        c(2.0, 1.0),
        c(1.0, 1.0),
        c(1.0, 2.0),
        c(0.0, 2.0),
    ];
    let map = ScMap::new(&l, MapKind::Disk, 1e-11).unwrap();
    assert!(map.accuracy().side_residual < 1e-10);
    let mut s = Vec::new();
    for r in [0.0, 0.3, 0.6, 0.9, 0.97] {
        for k in 0..12 {
            s.push(C::from_polar(r, 0.1 + k as f64 * 0.52));
        }
    }
    check_roundtrips(&map, &l, &s);
}

#[test]
fn maze_strip_accurate_and_invertible() {
    let (poly, ends) = maze(11, 4.0); // 24 vertices, corridor length ~ 60
    assert!(poly.len() >= 20);
    let map = ScMap::new(&poly, MapKind::Strip { ends }, 1e-10).unwrap();
    let a = map.accuracy();
    assert!(a.side_residual < 1e-10 && a.boundary_error < 1e-10, "{a:?}");
    let xs: Vec<f64> = map.prevertices().iter().map(|w| w.re).collect();
    let (lo, hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    assert!(hi - lo >= 15.0, "aspect {}", hi - lo);
    let mut s = Vec::new();
    for i in 0..40 {
        for y in [0.05, 0.5, 0.95] {
            s.push(c(lo - 1.0 + (hi - lo + 2.0) * i as f64 / 39.0, y));
        }
    }
    check_roundtrips(&map, &poly, &s);
}

#[test]
fn maze_with_narrow_pocket_stays_accurate() {
    let (mut poly, ends) = maze(7, 4.0);
    // A slot 0.1 wide and 0.6 deep in the first wall (y = -0.5, from x = 2 to 2.1).
    let slot = [c(2.0, -0.5), c(2.0, -1.1), c(2.1, -1.1), c(2.1, -0.5)];
    for (i, v) in slot.iter().enumerate() {
        poly.insert(1 + i, *v);
    }
    let ends = (ends.0, ends.1 + 4);
    let map = ScMap::new(&poly, MapKind::Strip { ends }, 1e-10).unwrap();
    let a = map.accuracy();
    // Crowding ~ exp(-pi depth / width) = exp(-6 pi) ~ 1e-8.
    println!("pocket: min prevertex spacing {:.3e}, {a:?}", a.min_spacing);
    assert!(a.min_spacing < 1e-6, "pocket should crowd: {a:?}");
    assert!(a.side_residual < 1e-10 && a.boundary_error < 1e-10, "{a:?}");
    // The pocket's own vertices, and points deep inside it, round-trip.
    for (u, v) in poly.iter().enumerate() {
        if let Some(w) = map.prevertex_of(u) {
            assert!((map.forward(w) - v).norm() < 1e-10, "vertex {u}");
        }
    }
    for z in [c(2.05, -0.6), c(2.05, -0.9), c(2.02, -1.05), c(2.08, -0.55)] {
        let w = map.inverse(z).unwrap();
        assert!((map.forward(w) - z).norm() < 1e-10, "z={z}");
        println!("pocket z={z}: w={w}");
        // Depth d in a slot of width 0.1 puts w about exp(-pi d / 0.1) from
        // the boundary.
        let depth = -0.5 - z.im;
        let bound = 30.0 * (-std::f64::consts::PI * depth / 0.1).exp();
        assert!(w.im < bound, "in the pocket: w={w}, bound {bound:e}");
    }
}

/// Fourth-order central difference of f at w along the complex step h.
fn fd4(f: impl Fn(C) -> C, w: C, h: C) -> C {
    (8.0 * (f(w + h) - f(w - h)) - (f(w + 2.0 * h) - f(w - 2.0 * h))) / (12.0 * h)
}

/// max over ws of |f' - differences| / max(|f'|, floor), along both axes,
/// steps 1% of the distance `dist(w)` to the boundary (at most 1e-3).
fn fd_error(map: &ScMap, ws: &[C], dist: impl Fn(C) -> f64, floor: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for &w in ws {
        let h = (0.01 * dist(w)).min(1e-3);
        let d = map.derivative(w);
        for step in [c(h, 0.0), c(0.0, h)] {
            let fd = fd4(|t| map.forward(t), w, step);
            worst = worst.max((fd - d).norm() / d.norm().max(floor));
        }
    }
    worst
}

#[test]
fn disk_derivative_matches_differences_and_inverse_fills_the_disk() {
    let l = polygons::lshape();
    let map = ScMap::new(&l, MapKind::Disk, 1e-12).unwrap();
    let mut ws = Vec::new();
    for i in 0..=16 {
        let r = 0.99 * i as f64 / 16.0;
        let m = if i == 0 { 1 } else { 8 + 4 * i };
        for k in 0..m {
            ws.push(C::from_polar(
                r,
                0.05 + std::f64::consts::TAU * k as f64 / m as f64,
            ));
        }
    }
    // Relative to |f'|, or to |f'(0)| where f' vanishes (the reflex corner).
    let e = fd_error(
        &map,
        &ws,
        |w| 1.0 - w.norm(),
        map.derivative(c(0.0, 0.0)).norm(),
    );
    assert!(e < 1e-8, "disk f' vs differences {e:e}");
    let mut worst: f64 = 0.0;
    for &w in &ws {
        let back = map.inverse(map.forward(w)).unwrap();
        worst = worst.max((back - w).norm());
    }
    assert!(worst < 1e-10, "disk inverse(forward(w)) - w: {worst:e}");
}

/// f'' from the evaluator's series (`forward_with_derivatives`) against fourth-order
/// differences of f', on the strip (prevertex, regular and end series) and the disk.
#[test]
fn second_derivative_matches_differences_of_the_first() {
    let (poly, ends) = maze(7, 4.0);
    let strip = ScMap::new(&poly, MapKind::Strip { ends }, 1e-11).unwrap();
    let xs: Vec<f64> = strip.prevertices().iter().map(|w| w.re).collect();
    let lo = xs.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let disk = ScMap::new(&polygons::lshape(), MapKind::Disk, 1e-12).unwrap();
    let mut cases: Vec<(&ScMap, C, f64)> = Vec::new();
    for i in 0..=60 {
        for j in 0..=6 {
            let w = c(
                lo - 4.0 + (hi - lo + 8.0) * i as f64 / 60.0,
                0.02 + 0.96 * j as f64 / 6.0,
            );
            cases.push((&strip, w, w.im.min(1.0 - w.im)));
        }
    }
    for i in 0..=10 {
        for k in 0..12 {
            let w = C::from_polar(0.95 * i as f64 / 10.0, 0.1 + 0.5 * k as f64);
            cases.push((&disk, w, 1.0 - w.norm()));
        }
    }
    let mut worst: f64 = 0.0;
    for (map, w, dist) in cases {
        let (f, d, dd) = map.forward_with_derivatives(w);
        assert!((f - map.forward(w)).norm() == 0.0 && (d - map.derivative(w)).norm() == 0.0);
        let h = (0.01 * dist).min(1e-3);
        for step in [c(h, 0.0), c(0.0, h)] {
            let fd = fd4(|t| map.derivative(t), w, step);
            // relative to |f''|, or to |f'| per unit w where f'' nearly vanishes
            worst = worst.max((fd - dd).norm() / dd.norm().max(d.norm()));
        }
    }
    assert!(worst < 1e-7, "f'' vs differences of f': {worst:e}");
}

#[test]
fn strip_derivative_matches_differences_and_inverse_fills_the_strip() {
    let (poly, ends) = maze(7, 4.0);
    let map = ScMap::new(&poly, MapKind::Strip { ends }, 1e-11).unwrap();
    let xs: Vec<f64> = map.prevertices().iter().map(|w| w.re).collect();
    let lo = xs.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    // From 4 beyond the first prevertex to 4 beyond the last (the end series).
    let mut ws = Vec::new();
    for i in 0..=120 {
        for j in 0..=8 {
            ws.push(c(
                lo - 4.0 + (hi - lo + 8.0) * i as f64 / 120.0,
                0.01 + 0.98 * j as f64 / 8.0,
            ));
        }
    }
    let e = fd_error(&map, &ws, |w| w.im.min(1.0 - w.im), 0.0);
    assert!(e < 1e-8, "strip f' vs differences {e:e}");
    // Near the ends |f'| ~ exp(-pi |x| / 2): keep to 1 beyond the prevertices
    // so that 1e-12 in z is 1e-10 in w.
    let mut worst: f64 = 0.0;
    for &w in ws.iter().filter(|w| w.re >= lo - 1.0 && w.re <= hi + 1.0) {
        let back = map.inverse(map.forward(w)).unwrap();
        worst = worst.max((back - w).norm());
    }
    assert!(worst < 1e-10, "strip inverse(forward(w)) - w: {worst:e}");
}

#[test]
fn strip_square_diagonal_midline_against_quadrature_of_closed_form() {
    // Unit square, ends at corners 0 and 2: f' = C sinh(pi w)^(-1/2) (see the
    // symmetry test), so on the midline w = x + i/2, sinh(pi w) = i cosh(pi x)
    // and f(x + i/2) = (1 + i)/2 + (1 + i)/sqrt 2 * |C| G(x) with
    // G(x) = int_0^x cosh(pi s)^(-1/2) ds. The half-diagonal fixes
    // |C| = pi sqrt 2 / B(1/4, 1/2) (int_0^inf cosh^(-1/2) u du = B(1/4, 1/2)/2).
    // G is computed here by composite Simpson, independent of the library.
    let sq = [c(0.0, 0.0), c(1.0, 0.0), c(1.0, 1.0), c(0.0, 1.0)];
    let map = ScMap::new(&sq, MapKind::Strip { ends: (0, 2) }, 1e-12).unwrap();
    let (g14, g34) = (3.625_609_908_221_908, 1.225_416_702_465_178);
    let beta = g14 * std::f64::consts::PI.sqrt() / g34;
    let cabs = std::f64::consts::PI * 2f64.sqrt() / beta;
    let g = |x: f64| {
        let m = 4000;
        let h = x / m as f64;
        let f = |s: f64| (std::f64::consts::PI * s).cosh().powf(-0.5);
        let mut sum = f(0.0) + f(x);
        for k in 1..m {
            sum += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        sum * h / 3.0
    };
    let dir = c(1.0, 1.0) / 2f64.sqrt();
    let mut worst: f64 = 0.0;
    for x in [-3.0, -1.5, -0.7, -0.2, 0.1, 0.5, 1.0, 2.0, 3.5] {
        let exact = c(0.5, 0.5) + dir * (cabs * g(x));
        worst = worst.max((map.forward(c(x, 0.5)) - exact).norm());
        let dexact = dir * cabs / (std::f64::consts::PI * x).cosh().sqrt();
        worst = worst.max((map.derivative(c(x, 0.5)) - dexact).norm());
    }
    assert!(worst < 1e-10, "worst {worst:e}");
}

#[test]
fn inverse_grid_bands_are_independent() {
    // Rows split into bands computed on two threads agree with the whole grid.
    let (poly, ends) = maze(5, 4.0);
    let map = ScMap::new(&poly, MapKind::Strip { ends }, 1e-10).unwrap();
    let grid = sc::Grid {
        x0: -0.7,
        y1: 5.6,
        pixel: 0.05,
        width: 110,
        height: 130,
    };
    let whole = map.inverse_grid(&grid);
    let (a, b) = std::thread::scope(|s| {
        let h1 = s.spawn(|| map.inverse_grid_rows(&grid, 0..57));
        let h2 = s.spawn(|| map.inverse_grid_rows(&grid, 57..130));
        (h1.join().unwrap(), h2.join().unwrap())
    });
    let bands: Vec<Option<C>> = a.into_iter().chain(b).collect();
    assert_eq!(bands.len(), whole.len());
    let mut inside = 0;
    for (k, (p, q)) in whole.iter().zip(&bands).enumerate() {
        match (p, q) {
            (Some(p), Some(q)) => {
                inside += 1;
                assert!((p - q).norm() < 1e-9, "pixel {k}");
            }
            (None, None) => {}
            _ => panic!("pixel {k}: {p:?} vs {q:?}"),
        }
    }
    assert!(inside > 2000, "{inside}");
}

#[test]
fn clockwise_input_is_normalised() {
    let sq = [c(0.0, 0.0), c(0.0, 1.0), c(3.0, 1.0), c(3.0, 0.0)];
    let map = ScMap::new(&sq, MapKind::Strip { ends: (0, 2) }, 1e-10).unwrap();
    assert!(map.polygon().reversed);
    assert!(map.prevertex_of(0).is_none() && map.prevertex_of(2).is_none());
    let w = map.prevertex_of(1).unwrap();
    assert!((map.forward(w) - sq[1]).norm() < 1e-10);
}

#[test]
fn polygon_errors() {
    let e = |v: &[C], k: MapKind| ScMap::new(v, k, 1e-10).unwrap_err();
    assert!(matches!(
        e(&[c(0.0, 0.0), c(1.0, 0.0)], MapKind::Disk),
        ScError::Polygon(PolygonError::TooFewVertices { n: 2 })
    ));
    assert!(matches!(
        e(
            &[c(0.0, 0.0), c(1.0, 0.0), c(1.0, 0.0), c(0.0, 1.0)],
            MapKind::Disk
        ),
        ScError::Polygon(PolygonError::RepeatedVertex { i: 1, j: 2 })
    ));
    assert!(matches!(
        e(
            &[c(0.0, 0.0), c(1.0, 0.0), c(2.0, 0.0), c(0.0, 1.0)],
            MapKind::Disk
        ),
        ScError::Polygon(PolygonError::CollinearAt { i: 1 })
    ));
    assert!(matches!(
        e(
            &[c(0.0, 0.0), c(2.0, 0.0), c(1.0, 0.0), c(1.0, 1.0)],
            MapKind::Disk
        ),
        ScError::Polygon(PolygonError::Degenerate { .. })
    ));
    assert!(matches!(
        e(
            &[c(0.0, 0.0), c(1.0, 1.0), c(1.0, 0.0), c(0.0, 1.0)],
            MapKind::Disk
        ),
        ScError::Polygon(PolygonError::SelfIntersection { .. })
    ));
    let sq = [c(0.0, 0.0), c(1.0, 0.0), c(1.0, 1.0), c(0.0, 1.0)];
    for ends in [(0, 0), (0, 1), (3, 0), (0, 9)] {
        assert!(
            matches!(
                e(&sq, MapKind::Strip { ends }),
                ScError::Polygon(PolygonError::BadEnds { .. })
            ),
            "{ends:?}"
        );
    }
    for corners in [[0, 1, 1, 2], [0, 2, 1, 3], [0, 1, 2, 7]] {
        assert!(matches!(
            e(&sq, MapKind::Rectangle { corners }),
            ScError::Polygon(PolygonError::BadCorners { .. })
        ));
    }
    let msg = e(
        &[c(0.0, 0.0), c(1.0, 0.0), c(2.0, 0.0), c(0.0, 1.0)],
        MapKind::Disk,
    )
    .to_string();
    assert!(msg.contains("remove this vertex"), "{msg}");
}

#[test]
fn corridor_to_disk_reports_crowding() {
    let r = [c(0.0, 0.0), c(30.0, 0.0), c(30.0, 1.0), c(0.0, 1.0)];
    match ScMap::new(&r, MapKind::Disk, 1e-10) {
        Err(ScError::Crowding { suggestion, .. }) => {
            assert!(matches!(suggestion, Some(MapKind::Strip { .. })));
        }
        other => panic!("expected crowding, got {other:?}"),
    }
    // The same corridor as a strip is fine.
    let map = ScMap::new(&r, MapKind::Strip { ends: (0, 2) }, 1e-10).unwrap();
    assert!(map.accuracy().side_residual < 1e-10);
}

#[test]
fn strip_solves_a_family_of_mazes() {
    // Robustness of the starting guess and solver: serpentines of 2 to 26
    // bends with short, medium and long runs, all to 1e-10.
    for segments in (3..=27).step_by(4) {
        for run in [1.5, 4.0, 9.0] {
            let (poly, ends) = maze(segments, run);
            let map = ScMap::new(&poly, MapKind::Strip { ends }, 1e-10)
                .unwrap_or_else(|e| panic!("segments {segments} run {run}: {e}"));
            let a = map.accuracy();
            assert!(
                a.side_residual < 1e-10 && a.boundary_error < 1e-10,
                "segments {segments} run {run}: {a:?}"
            );
            println!(
                "segments {segments:2} run {run}: {} iterations, {:.1} ms",
                a.iterations,
                a.solve_seconds * 1e3
            );
        }
    }
}

/// The grid inverse with derivatives gives `inverse_grid_rows`' points and, at
/// each, `derivative(w)` to the bit (read from Newton's last evaluation, or
/// evaluated again for the rectangle's rescaled coordinates), on each map kind,
/// band by band as a raster is sampled.
#[test]
fn the_grid_inverse_with_derivative_is_the_grid_inverse_and_derivative_bit_for_bit() {
    let bits = |z: C| (z.re.to_bits(), z.im.to_bits());
    let lshape = polygons::lshape();
    let (serp, ends) = maze(7, 5.0);
    let cases = [
        (lshape.clone(), MapKind::Disk),
        (lshape.clone(), MapKind::Strip { ends: (0, 3) }),
        (
            lshape,
            MapKind::Rectangle {
                corners: [0, 1, 3, 5],
            },
        ),
        (serp, MapKind::Strip { ends }),
    ];
    for (poly, kind) in cases {
        let map = ScMap::new(&poly, kind, 1e-10).expect("maps");
        let (mut lo, mut hi) = (poly[0], poly[0]);
        for z in &poly {
            lo = c(lo.re.min(z.re), lo.im.min(z.im));
            hi = c(hi.re.max(z.re), hi.im.max(z.im));
        }
        let pixel = (hi.re - lo.re) / 150.0;
        let grid = sc::Grid {
            x0: lo.re - 0.0013,
            y1: hi.im + 0.0007,
            pixel,
            width: 151,
            height: ((hi.im - lo.im) / pixel).ceil() as usize + 1,
        };
        let mut inside = 0;
        for j0 in (0..grid.height).step_by(16) {
            let rows = j0..(j0 + 16).min(grid.height);
            let plain = map.inverse_grid_rows(&grid, rows.clone());
            let with = map.inverse_grid_rows_with_derivative(&grid, rows);
            assert_eq!(plain.len(), with.len());
            for (p, q) in plain.iter().zip(&with) {
                match (p, q) {
                    (None, None) => {}
                    (Some(w), Some((v, d))) => {
                        assert_eq!(bits(*w), bits(*v), "{kind}: the same w");
                        assert_eq!(bits(map.derivative(*w)), bits(*d), "{kind}: f' at {w}");
                        inside += 1;
                    }
                    _ => panic!("{kind}: one inverse found a point the other did not"),
                }
            }
        }
        // Most of the bounding box is inside each polygon.
        assert!(
            inside > grid.width * grid.height / 3,
            "{kind}: {inside} inside"
        );
    }
}
