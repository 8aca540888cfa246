//! Schwarz–Christoffel maps: the strip map of a 40-vertex maze to 1e-10 (target
//! < 20 ms), forward evaluation (target < 2 µs per point) and the inverse of a whole
//! 1280 x 800 frame by continuation (target < 1 s on 2 cores).

use criterion::{Criterion, criterion_group, criterion_main};
use rayon::prelude::*;
use stmc::place::sc::{Complex64 as C, Grid, MapKind, ScMap};

/// A serpentine corridor of width 1 mm: `legs` horizontal runs of `run` mm joined by
/// 2 mm risers, as a polygon of 2 legs + 2 vertices with its strip ends.
fn maze(legs: usize, run: f64) -> (Vec<C>, (usize, usize)) {
    let mut centre = vec![C::new(0.0, 0.0)];
    let mut dir = 1.0;
    for s in 0..2 * legs - 1 {
        let last = *centre.last().unwrap();
        if s % 2 == 0 {
            centre.push(last + C::new(dir * run, 0.0));
            dir = -dir;
        } else {
            centre.push(last + C::new(0.0, 2.0));
        }
    }
    let k = centre.len() - 1;
    let dirs: Vec<C> = (0..k)
        .map(|i| (centre[i + 1] - centre[i]) / (centre[i + 1] - centre[i]).norm())
        .collect();
    let wall = |side: f64| -> Vec<C> {
        let mut v = vec![centre[0] + dirs[0] * C::new(0.0, side * 0.5)];
        for i in 1..k {
            v.push(centre[i] + (dirs[i - 1] + dirs[i]) * C::new(0.0, side * 0.5));
        }
        v.push(centre[k] + dirs[k - 1] * C::new(0.0, side * 0.5));
        v
    };
    let right = wall(-1.0);
    let mut left = wall(1.0);
    left.reverse();
    let nr = right.len();
    let mut poly = right;
    poly.extend(left);
    (poly.into_iter().map(|z| z * 1000.0).collect(), (0, nr))
}

fn sc(c: &mut Criterion) {
    let (poly, ends) = maze(10, 9.0);
    assert_eq!(poly.len(), 40);
    let kind = MapKind::Strip { ends };
    let map = ScMap::new(&poly, kind, 1e-10).expect("maze maps");
    let a = map.accuracy();
    println!(
        "40-vertex maze strip map: side residual {:.1e}, boundary error {:.1e}, parameter problem {:.2} ms in {} iterations",
        a.side_residual,
        a.boundary_error,
        a.solve_seconds * 1e3,
        a.iterations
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
