//! Joints in a volume, by the 2D rule (`adjacency.rs`): a lens's rim, a sphere,
//! meets the background with the same intensity; touching lenses agree where they
//! touch; overlapping ones must compose. Rims are sampled on a Fibonacci sphere.

use super::adjacency::{Joint, fmt, mismatch, overlap, rim_joint, touch};
use crate::diagnostic::Diagnostic;
use crate::place::volume::{Layer3, VolumeModel};
use crate::resolve::program::Footprint;
use crate::resolve::volume::{Vec3, Volume};

/// Rim samples per lens (about 1.6 degrees apart).
const SAMPLES: usize = 16_000;

/// The factor at lens-local unit direction `u` on a rim of `c` radii.
fn rim(l: &Layer3, c: f64, u: Vec3) -> f64 {
    let [x, y, z]: [f64; 3] = (u * c).into();
    l.factor(&[c, x, y, y.atan2(x), z])
}

/// `k`-th of `n` points spread evenly over the unit sphere.
fn fibonacci(k: usize, n: usize) -> Vec3 {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
    let s = (1.0 - z * z).sqrt();
    let t = golden * k as f64;
    Vec3::new(s * t.cos(), s * t.sin(), z)
}

pub fn check(v: &Volume, model: &VolumeModel) -> (Vec<Joint>, Vec<Diagnostic>) {
    let mut joints = Vec::new();
    let mut diags = Vec::new();
    let lenses: Vec<&Layer3> = model.layers.iter().filter(|l| l.is_lens).collect();
    for l in &lenses {
        let samples: Vec<f64> = match l.footprint {
            Footprint::Disk(c) => (0..SAMPLES)
                .map(|k| rim(l, c, fibonacci(k, SAMPLES)))
                .collect(),
            // A slab |y| < c: its two faces, over ten radii each way.
            Footprint::Band(c) => [c, -c]
                .iter()
                .flat_map(|&y| {
                    (0..120 * 120).map(move |k| {
                        let x = -10.0 + 20.0 * (k % 120) as f64 / 119.0;
                        let z = -10.0 + 20.0 * (k / 120) as f64 / 119.0;
                        (x, y, z)
                    })
                })
                .map(|(x, y, z)| l.factor(&[(x * x + y * y + z * z).sqrt(), x, y, y.atan2(x), z]))
                .collect(),
            Footprint::Whole => continue,
        };
        let (worst, at) =
            samples
                .iter()
                .map(|&n| (mismatch(n, 1.0), n))
                .fold((0.0f64, 1.0f64), |acc, m| {
                    if m.0 > acc.0 || m.0.is_nan() { m } else { acc }
                });
        if let Some(d) = rim_joint(&mut joints, (&l.name, l.span), worst, at, v.background) {
            diags.push(
                d.secondary(v.span, format!("background intensity {}", fmt(v.background)))
                    .help("a lens must reach index 1 at its rim, a sphere in a volume; fix the metric, or declare its footprint where it does (`within r < R`)"),
            );
        }
    }
    for (i, a) in lenses.iter().enumerate() {
        for b in &lenses[i + 1..] {
            let (Some(ra), Some(rb)) = (a.reach(), b.reach()) else {
                continue;
            };
            let dv = b.centre - a.centre;
            let d = dv.norm();
            let touch_tol = 1e-9 * (ra + rb);
            if d < ra + rb - touch_tol {
                if !(a.compose || b.compose) {
                    diags.push(overlap((&a.name, a.span), (&b.name, b.span), ra + rb - d));
                }
                continue;
            }
            if d <= ra + rb + touch_tol {
                // The touching point, on each rim, in each lens's own frame.
                let on = |l: &Layer3, dir: Vec3| {
                    let Footprint::Disk(c) = l.footprint else {
                        return 1.0;
                    };
                    let [ex, ey, ez] = l.frame;
                    rim(l, c, Vec3::new(ex.dot(&dir), ey.dot(&dir), ez.dot(&dir)))
                };
                let unit = dv / d;
                let (na, nb) = (on(a, unit), on(b, -unit));
                let (a, b) = ((&a.name[..], a.span), (&b.name[..], b.span));
                diags.extend(touch(&mut joints, a, b, na, nb, v.background));
            }
        }
    }
    (joints, diags)
}
