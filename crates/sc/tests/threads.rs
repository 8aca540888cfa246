//! `ScMap::new` builds its side integrals and evaluator series on rayon's
//! threads; every result must be the same bits on one thread as on four
//! (and as from outside any pool, where the constructor runs as one job of
//! the global pool).
#[path = "common/polygons.rs"]
mod polygons;

use sc::{Complex64 as C, MapKind, ScMap};

/// Every bit a map reports or computes that could depend on the order of
/// its construction: prevertices, accuracy figures, f and f' over a grid of
/// the virtual domain, and a few inverses.
fn fingerprint(map: &ScMap, lo: C, hi: C) -> Vec<u64> {
    let mut out = Vec::new();
    let mut push = |z: C| out.extend([z.re.to_bits(), z.im.to_bits()]);
    for &w in map.prevertices() {
        push(w);
    }
    let a = map.accuracy();
    for v in [
        a.side_residual,
        a.boundary_error,
        a.min_spacing,
        a.derivative_span,
    ] {
        push(C::new(v, a.iterations as f64));
    }
    for i in 0..120 {
        for j in 0..24 {
            let w = lo
                + C::new(
                    (hi.re - lo.re) * (i as f64 + 0.37) / 120.0,
                    (hi.im - lo.im) * (j as f64 + 0.41) / 24.0,
                );
            if map.virtual_contains(w) {
                let (z, d) = map.forward_with_derivative(w);
                push(z);
                push(d);
                if i % 10 == 0 && j % 6 == 0 {
                    push(map.inverse(z).expect("an image inverts"));
                }
            }
        }
    }
    out
}

fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
        .install(f)
}

#[test]
fn maps_are_the_same_bits_on_one_thread_and_on_four() {
    let (maze, nr) = polygons::serpentine(19, 9.0);
    let lshape = polygons::lshape();
    let ngon: Vec<C> = (0..300)
        .map(|k| C::from_polar(1.5, std::f64::consts::TAU * k as f64 / 300.0))
        .collect();
    let cases = [
        (
            &maze,
            MapKind::Strip { ends: (0, nr) },
            C::new(-25.0, 0.0),
            C::new(60.0, 1.0),
        ),
        (&lshape, MapKind::Disk, C::new(-1.0, -1.0), C::new(1.0, 1.0)),
        (
            &lshape,
            MapKind::Rectangle {
                corners: [0, 1, 3, 5],
            },
            C::new(0.0, 0.0),
            C::new(1.0, 1.0),
        ),
        // More than 256 series before the first regular one: several
        // progress chunks.
        (&ngon, MapKind::Disk, C::new(-1.0, -1.0), C::new(1.0, 1.0)),
    ];
    for (poly, kind, lo, hi) in cases {
        let build = || {
            let map = ScMap::new(poly, kind, 1e-10).expect("maps");
            fingerprint(&map, lo, hi)
        };
        let one = on_threads(1, build);
        let four = on_threads(4, build);
        // From outside any pool: the constructor runs as a job of the
        // global pool.
        let global = build();
        assert!(one.len() > 100, "{kind}: {} values", one.len());
        assert!(one == four, "{kind}: one thread and four differ");
        assert!(
            one == global,
            "{kind}: one thread and the global pool differ"
        );
    }
}
