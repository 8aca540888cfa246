//! Regular polygons mapped to the disk. Their parameter problem is solved
//! by symmetry (equal prevertex gaps), but before the fix of the fast
//! evaluator every n-gon with 8 | n could fail with residual inf: a
//! quadtree box centre on a diagonal clamps radially onto e^(i pi/4),
//! which is a prevertex, and a quadrature segment started there met the
//! singularity exactly (see `Evaluator::build`).
//!
//! Always run: every n in 3..=64, and n = 96, 128, 200, 256 (debug/test
//! profile, about 15 s on a loaded 2-core machine). The sweep up to 600
//! (`regular_polygons_sweep_to_600`, ignored) takes every n in 3..=64,
//! every multiple of 8 up to 600 (the class that failed) and every 13th n
//! in between; run it in release:
//!
//! ```sh
//! cargo test --release -p sc --test regular -- --ignored --nocapture
//! ```

use sc::{Complex64 as C, MapKind, Progress, ScError, ScMap};
use std::cell::Cell;
use std::f64::consts::{FRAC_PI_4, TAU};

/// Vertices r (cos 2 pi k / n, sin 2 pi k / n).
fn regular(n: usize, r: f64) -> Vec<C> {
    (0..n)
        .map(|k| C::from_polar(r, TAU * k as f64 / n as f64))
        .collect()
}

/// The disk map of the regular n-gon of radius r builds, is accurate, has
/// the n-th roots of unity as prevertices, and inverts.
fn check(n: usize, r: f64) {
    let v = regular(n, r);
    let map = ScMap::new(&v, MapKind::Disk, 1e-10).unwrap_or_else(|e| panic!("n = {n}: {e}"));
    let a = map.accuracy();
    assert!(
        a.side_residual < 1e-8 && a.boundary_error < 1e-8,
        "n = {n}: side residual {:.1e}, boundary error {:.1e}",
        a.side_residual,
        a.boundary_error
    );
    for k in 0..n {
        let w = map.prevertex_of(k).unwrap();
        let exact = C::from_polar(1.0, TAU * k as f64 / n as f64);
        assert!((w - exact).norm() < 1e-8, "n = {n}: prevertex {k} at {w}");
    }
    // Round trips, including the diagonal where the evaluator used to break.
    let diam = map.polygon().diameter;
    for w in [
        C::new(0.0, 0.0),
        C::from_polar(0.3, 1.0),
        C::from_polar(0.7, FRAC_PI_4),
        C::from_polar(0.9, 3.0 * FRAC_PI_4),
        C::from_polar(0.97, -2.5),
    ] {
        let z = map.forward(w);
        assert!(
            (z - map.forward_quadrature(w)).norm() < 1e-9 * diam,
            "n = {n}: series and quadrature differ at {w}"
        );
        let back = map
            .inverse(z)
            .unwrap_or_else(|e| panic!("n = {n}: inverse at {w}: {e}"));
        assert!((back - w).norm() < 1e-8, "n = {n}: {w} -> {z} -> {back}");
    }
}

#[test]
fn regular_polygons_map_to_the_disk() {
    for n in 3..=64 {
        check(n, 1500.0);
    }
    for n in [96, 128, 200, 256] {
        check(n, 1500.0);
    }
    // The same in mm: whether the clamped point hit the prevertex exactly
    // depended on the vertices' last bits.
    for n in [8, 16, 64, 256] {
        check(n, 1.5);
    }
}

#[test]
#[ignore = "slow: about 10 minutes in release; see the module docs"]
fn regular_polygons_sweep_to_600() {
    let ns =
        (3..=64).chain((65..=600).filter(|n: &usize| n.is_multiple_of(8) || n.is_multiple_of(13)));
    for n in ns {
        let t = std::time::Instant::now();
        check(n, 1500.0);
        println!("n = {n}: {:.2} s", t.elapsed().as_secs_f64());
    }
}

#[test]
fn progress_is_reported_and_the_time_limit_stops_the_solve() {
    // A perturbed 40-gon (the regular one solves in 0 iterations).
    let v: Vec<C> = (0..40)
        .map(|k| {
            let r = 1.0 + 0.2 * ((3 * k) as f64).sin().abs();
            C::from_polar(r, TAU * k as f64 / 40.0)
        })
        .collect();
    let solves = Cell::new(0usize);
    let series = Cell::new(0usize);
    let checks = Cell::new(0usize);
    let last = Cell::new((0usize, f64::INFINITY));
    let map = ScMap::with_progress(&v, MapKind::Disk, 1e-10, &|p| match p {
        Progress::Solve {
            iteration,
            residual,
        } => {
            solves.set(solves.get() + 1);
            assert!(iteration >= last.get().0);
            last.set((iteration, residual));
        }
        Progress::Series { built } => {
            assert!(built > 0);
            series.set(series.get() + 1);
        }
        Progress::Check => checks.set(checks.get() + 1),
        _ => {}
    })
    .unwrap();
    assert!(solves.get() >= 3, "{} solve reports", solves.get());
    assert_eq!(last.get().0, map.accuracy().iterations);
    assert!(last.get().1 < 1e-11);
    assert!(series.get() >= 1 && checks.get() == 1);

    let options = sc::Options {
        time_limit: Some(std::time::Duration::ZERO),
        ..sc::Options::default()
    };
    match ScMap::with_options(&v, MapKind::Disk, 1e-10, &options) {
        Err(e @ ScError::TimeLimit { .. }) => {
            assert!(e.to_string().contains("time limit"), "{e}")
        }
        other => panic!("expected the time limit, got {other:?}"),
    }
}

#[test]
fn crowding_suggests_another_kind_in_words() {
    let r = [
        C::new(0.0, 0.0),
        C::new(30.0, 0.0),
        C::new(30.0, 1.0),
        C::new(0.0, 1.0),
    ];
    let e = ScMap::new(&r, MapKind::Disk, 1e-10).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.ends_with("; use a strip with ends at vertices 0 and 2 instead"),
        "{msg}"
    );
    assert!(!msg.contains('{'), "{msg}");
    assert_eq!(
        MapKind::Rectangle {
            corners: [0, 1, 3, 5]
        }
        .to_string(),
        "a rectangle with corners at vertices 0, 1, 3 and 5"
    );
    // A crowded strip map is not told to use a strip.
    let e = ScError::Crowding {
        min_spacing: 1e-15,
        derivative_span: 1e13,
        suggestion: None,
    };
    assert!(e.to_string().ends_with("the map would be inaccurate"));
}
