//! Regular n-gons of radius 1.5 mm (µm units) mapped to the disk:
//! `cargo run --release -p sc --example regular -- 256 600 1000`.
use sc::{Complex64 as C, MapKind, ScMap};
use std::time::Instant;

fn main() {
    for a in std::env::args().skip(1) {
        let n: usize = a.parse().expect("n");
        let v: Vec<C> = (0..n)
            .map(|k| C::from_polar(1500.0, std::f64::consts::TAU * k as f64 / n as f64))
            .collect();
        let t = Instant::now();
        match ScMap::new(&v, MapKind::Disk, 1e-10) {
            Ok(m) => {
                let a = m.accuracy();
                println!(
                    "n={n}: {:.2}s (solve {:.2}s, {} it) side {:.1e} boundary {:.1e}",
                    t.elapsed().as_secs_f64(),
                    a.solve_seconds,
                    a.iterations,
                    a.side_residual,
                    a.boundary_error
                );
            }
            Err(e) => println!("n={n}: {:.2}s FAILED {e}", t.elapsed().as_secs_f64()),
        }
    }
}
