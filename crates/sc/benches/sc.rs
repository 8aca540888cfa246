//! Schwarz–Christoffel maps: the strip map of a 40-vertex maze to 1e-10 (target
//! < 10 ms whole; also its parameter problem and evaluator setup), forward evaluation (target < 2 µs per point) and the inverse of a whole
//! 1280 x 800 frame by continuation (target < 1 s on 2 cores).

#[path = "../tests/common/polygons.rs"]
mod polygons;

use criterion::{Criterion, criterion_group, criterion_main};
use rayon::prelude::*;
use sc::{Complex64 as C, Grid, MapKind, ScMap};

/// The 40-vertex serpentine in mm, with its strip ends.
fn maze(legs: usize, run: f64) -> (Vec<C>, (usize, usize)) {
    let (poly, nr) = polygons::serpentine(2 * legs - 1, run);
    (poly.into_iter().map(|z| z * 1000.0).collect(), (0, nr))
}

fn sc(c: &mut Criterion) {
    let (poly, ends) = maze(10, 9.0);
    assert_eq!(poly.len(), 40);
    let kind = MapKind::Strip { ends };
    let map = ScMap::new(&poly, kind, 1e-10).expect("maze maps");
    let a = map.accuracy();
    // The parameter problem and the evaluator setup (series, anchors, accuracy
    // check), as each map reports them, over 20 maps.
    let (mut solves, mut setups): (Vec<f64>, Vec<f64>) = (0..20)
        .map(|_| {
            let a = ScMap::new(&poly, kind, 1e-10)
                .expect("maze maps")
                .accuracy();
            (a.solve_seconds * 1e3, a.setup_seconds * 1e3)
        })
        .unzip();
    solves.sort_by(f64::total_cmp);
    setups.sort_by(f64::total_cmp);
    println!(
        "40-vertex maze strip map: side residual {:.1e}, boundary error {:.1e}, {} iterations; over 20 maps, parameter problem median {:.2} ms (min {:.2}, max {:.2}), evaluator setup median {:.2} ms (min {:.2}, max {:.2})",
        a.side_residual,
        a.boundary_error,
        a.iterations,
        solves[10],
        solves[0],
        solves[19],
        setups[10],
        setups[0],
        setups[19]
    );
    c.bench_function(
        "strip map of a 40-vertex maze to 1e-10 (whole ScMap::new)",
        |b| b.iter(|| ScMap::new(&poly, kind, 1e-10).expect("maze maps")),
    );

    // Forward map at points spread through the strip.
    let ws: Vec<C> = (0..1000)
        .map(|i| {
            C::new(
                -20.0 + 60.0 * (i as f64 / 1000.0),
                0.05 + 0.9 * ((i * 7919 % 1000) as f64 / 1000.0),
            )
        })
        .collect();
    c.bench_function("forward map, 1000 points (divide by 1000 for one)", |b| {
        b.iter(|| {
            ws.iter()
                .map(|&w| map.forward(w))
                .fold(C::new(0.0, 0.0), |s, z| s + z)
        })
    });

    // The inverse of a whole frame over the maze, in bands of rows on every core.
    // A frame over the maze (10 x 19 mm in 30.7 x 19.2 mm of 24 µm pixels).
    let grid = Grid {
        x0: -600.0,
        y1: 18_600.0,
        pixel: 24.0,
        width: 1280,
        height: 800,
    };
    let bands: Vec<usize> = (0..grid.height).step_by(16).collect();
    let inside = bands
        .par_iter()
        .map(|&j| {
            map.inverse_grid_rows(&grid, j..(j + 16).min(grid.height))
                .iter()
                .filter(|w| w.is_some())
                .count()
        })
        .sum::<usize>();
    println!(
        "inverse frame: {inside} of {} pixels lie inside the maze",
        grid.width * grid.height
    );
    c.bench_function("inverse map of a 1280 x 800 frame", |b| {
        b.iter(|| {
            bands
                .par_iter()
                .map(|&j| map.inverse_grid_rows(&grid, j..(j + 16).min(grid.height)))
                .collect::<Vec<_>>()
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = sc
}
criterion_main!(benches);
