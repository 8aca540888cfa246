//! The 40-vertex serpentine maze (mm units, as in `cargo bench -p sc`) mapped
//! to the strip at 1e-10, `runs` times: median whole `ScMap::new`, parameter
//! problem and evaluator setup, and the map's accuracy (side residual,
//! boundary error, and the vertex error: each vertex reached by quadrature
//! from its neighbour's, relative to the diameter). `cargo run --release -p sc --example strip40 -- 20`; with
//! `-- 1` it suits `valgrind --tool=callgrind`.

#[path = "../tests/common/polygons.rs"]
mod polygons;

use sc::{Complex64 as C, MapKind, ScMap};
use std::time::Instant;

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .map(|a| a.parse().expect("runs"))
        .unwrap_or(20);
    let (poly, nr) = polygons::serpentine(19, 9.0);
    let poly: Vec<C> = poly.into_iter().map(|z| z * 1000.0).collect();
    let kind = MapKind::Strip { ends: (0, nr) };
    let (mut whole, mut solve, mut setup) = (Vec::new(), Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..runs {
        let t = Instant::now();
        let map = if std::env::var("TRACE").is_ok() {
            ScMap::with_progress(&poly, kind, 1e-10, &|p| eprintln!("{p:?}")).expect("maze maps")
        } else {
            ScMap::new(&poly, kind, 1e-10).expect("maze maps")
        };
        whole.push(t.elapsed().as_secs_f64() * 1e3);
        solve.push(map.accuracy().solve_seconds * 1e3);
        setup.push(map.accuracy().setup_seconds * 1e3);
        let t = Instant::now();
        drop(last.replace(map));
        if std::env::var("DROP").is_ok() {
            eprintln!("drop {:.3} ms", t.elapsed().as_secs_f64() * 1e3);
        }
    }
    if let Ok(k) = std::env::var("LOOP") {
        let k: usize = k.parse().expect("LOOP count");
        let t = Instant::now();
        for _ in 0..k {
            std::hint::black_box(ScMap::new(&poly, kind, 1e-10).expect("maze maps"));
        }
        println!(
            "loop of {k}: {:.2} ms per map",
            t.elapsed().as_secs_f64() * 1e3 / k as f64
        );
    }
    let map = last.expect("one run");
    let a = map.accuracy();
    // Each side between adjacent prevertices a, b integrated from both ends
    // to its midpoint m: |(z_a + C int_a^m) - (z_b - C int_m^b)| is the
    // error of the vertex z_b reached from z_a.
    let mut vertex_error = 0.0f64;
    for im in [0.0, 1.0] {
        let mut xs: Vec<f64> = map
            .prevertices()
            .iter()
            .filter(|w| w.im == im)
            .map(|w| w.re)
            .collect();
        xs.sort_by(f64::total_cmp);
        for p in xs.windows(2) {
            let (m, eps) = (0.5 * (p[0] + p[1]), 1e-9 * (p[1] - p[0]));
            let za = map.forward_quadrature(C::new(m - eps, im));
            let zb = map.forward_quadrature(C::new(m + eps, im));
            // The two points are 2 eps apart: f' closes the gap.
            let gap = map.derivative(C::new(m, im)) * (2.0 * eps);
            vertex_error = vertex_error.max((za + gap - zb).norm());
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "40-vertex strip map, {runs} runs: whole {:.2} ms, parameter problem {:.2} ms, evaluator setup {:.2} ms (medians; lowest {:.2}, {:.2}, {:.2})",
        median(&mut whole),
        median(&mut solve),
        median(&mut setup),
        whole[0],
        solve[0],
        setup[0]
    );
    println!(
        "accuracy: side residual {:.1e}, boundary error {:.1e}, vertex error {:.1e} (relative to the diameter), {} iterations",
        a.side_residual,
        a.boundary_error,
        vertex_error / map.polygon().diameter,
        a.iterations
    );
}
