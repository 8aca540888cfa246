//! A 64-bit fingerprint (FNV-1a over the bits) of everything seven maps
//! compute, from the 40-vertex maze (in units and in mm) to a 300-gon:
//! prevertices, accuracy figures, f, f' and f'' over a grid of the virtual
//! domain and some inverses; each map built by `ScMap::new` and by
//! `ScMap::with_progress`; then the inverse over a pixel grid on the polygon's
//! bounding box (continuation, as a raster is sampled). A change meant to keep the maps' bits must keep
//! every line: `cargo run --release -p sc --example fingerprint`, before and
//! after (and with `RAYON_NUM_THREADS=1` and `4`).

#[path = "../tests/common/polygons.rs"]
mod polygons;

use sc::{Complex64 as C, Grid, MapKind, ScMap};

/// FNV-1a over the bits of complex values.
struct Fnv(u64);

impl Fnv {
    fn push(&mut self, z: C) {
        for v in [z.re.to_bits(), z.im.to_bits()] {
            for b in v.to_le_bytes() {
                self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
}

fn fingerprint(map: &ScMap, lo: C, hi: C) -> u64 {
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    for &w in map.prevertices() {
        h.push(w);
    }
    let a = map.accuracy();
    for v in [
        a.side_residual,
        a.boundary_error,
        a.min_spacing,
        a.derivative_span,
    ] {
        h.push(C::new(v, a.iterations as f64));
    }
    for i in 0..300 {
        for j in 0..40 {
            let w = lo
                + C::new(
                    (hi.re - lo.re) * (i as f64 + 0.37) / 300.0,
                    (hi.im - lo.im) * (j as f64 + 0.41) / 40.0,
                );
            if map.virtual_contains(w) {
                let (z, d, dd) = map.forward_with_derivatives(w);
                h.push(z);
                h.push(d);
                h.push(dd);
                if i % 10 == 0 && j % 6 == 0 {
                    h.push(map.inverse(z).expect("an image inverts"));
                }
            }
        }
    }
    h.0
}

/// The inverse by continuation over a 240-pixel-wide grid on the polygon's
/// bounding box, in bands of 16 rows (as `emit::raster` samples a frame).
fn grid_fingerprint(map: &ScMap, poly: &[C]) -> u64 {
    let (mut lo, mut hi) = (poly[0], poly[0]);
    for z in poly {
        lo = C::new(lo.re.min(z.re), lo.im.min(z.im));
        hi = C::new(hi.re.max(z.re), hi.im.max(z.im));
    }
    let width = 240;
    let pixel = (hi.re - lo.re) / width as f64;
    let height = ((hi.im - lo.im) / pixel).ceil() as usize;
    let grid = Grid {
        x0: lo.re,
        y1: hi.im,
        pixel,
        width,
        height,
    };
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    for j0 in (0..height).step_by(16) {
        for w in map.inverse_grid_rows(&grid, j0..(j0 + 16).min(height)) {
            h.push(w.unwrap_or(C::new(f64::NAN, 0.0)));
        }
    }
    h.0
}

fn main() {
    let (maze, nr) = polygons::serpentine(19, 9.0);
    let maze_mm: Vec<C> = maze.iter().map(|z| z * 1000.0).collect();
    let (long, nl) = polygons::serpentine(27, 9.0);
    let lshape = polygons::lshape();
    let ngon: Vec<C> = (0..300)
        .map(|k| C::from_polar(1.5, std::f64::consts::TAU * k as f64 / 300.0))
        .collect();
    let strip = |ends| MapKind::Strip { ends };
    let cases = [
        (&maze, strip((0, nr)), C::new(-25.0, 0.0), C::new(60.0, 1.0)),
        (
            &maze_mm,
            strip((0, nr)),
            C::new(-25.0, 0.0),
            C::new(60.0, 1.0),
        ),
        (&long, strip((0, nl)), C::new(-25.0, 0.0), C::new(80.0, 1.0)),
        (&lshape, MapKind::Disk, C::new(-1.0, -1.0), C::new(1.0, 1.0)),
        (&lshape, strip((0, 3)), C::new(-5.0, 0.0), C::new(5.0, 1.0)),
        (
            &lshape,
            MapKind::Rectangle {
                corners: [0, 1, 3, 5],
            },
            C::new(0.0, 0.0),
            C::new(1.0, 1.0),
        ),
        (&ngon, MapKind::Disk, C::new(-1.0, -1.0), C::new(1.0, 1.0)),
    ];
    for (poly, kind, lo, hi) in cases {
        let map = ScMap::new(poly, kind, 1e-10).expect("maps");
        let with = ScMap::with_progress(poly, kind, 1e-10, &|_| {}).expect("maps");
        println!(
            "{} vertices, {kind}: {:016x} {:016x}, grid {:016x}",
            poly.len(),
            fingerprint(&map, lo, hi),
            fingerprint(&with, lo, hi),
            grid_fingerprint(&map, poly)
        );
    }
}
