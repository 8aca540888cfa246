//! Steps that end at the slices' kinks. The trilinear light of the slices
//! (`VoxelField`) is only C⁰ across the planes of voxel centres (its gradient
//! jumps there), so a finite robot's drive has a kink wherever one of its sensors
//! crosses such a plane (the point robot's drive, the gradient, jumps there); Dormand–Prince straddling one rejects and
//! shrinks steps. The bound ends each step just past the next crossing, predicted
//! from the sensors' positions and velocities at the step's start, as the 2D
//! image's robots do (`verify::image_field::kink_bound`). It only shortens steps
//! (`ode::dopri::StepBound`): a crossing predicted wrongly (the path curves) costs
//! rejections, not accuracy.

use std::sync::Arc;

use ode::dopri::{Method, Options, StepBound};

use super::robot::{Kind3, Model3, across};
use super::voxels::lattice;
use crate::resolve::volume::{Vec3, Volume};
use crate::verify::image_field::next_line;

/// The tolerance of the slices' finite robots, stepping from kink to kink with
/// Bogacki–Shampine 3(2), as the 2D image's point motors do
/// (`verify::run::KINKED_IMAGE_RTOL`).
pub const SLICES_RTOL: f64 = 1e-6;

/// The options of `model`'s robots on `vol`'s slices, from the field's `opts`:
/// for the finite model, steps ending at the kinks ([`kink_bound`]),
/// Bogacki–Shampine 3(2) at [`SLICES_RTOL`]; the point robot's are the field's at
/// [`GEODESIC_SLICES_RTOL`]. On fisheye3d's robots (`cargo bench --bench volumes
/// -- 100 128 --fisheye-only --slices-steps`, bench/README.md) they end within
/// 0.002 µm of a tight reference (the bound with Dormand–Prince at rtol 1e-12),
/// where Dormand–Prince at 1e-8 without the bound ended within 0.017 µm, at a
/// third of its evaluations (2730 against 9390 a robot, 9 rejected steps
/// against 724).
pub fn image_options(vol: &Volume, model: &Model3, opts: &Options) -> Options {
    match model.kind {
        Kind3::Finite { .. } => Options {
            rtol: SLICES_RTOL,
            atol: SLICES_RTOL,
            method: Method::BogackiShampine32,
            step_bound: Some(kink_bound(vol, model)),
            ..opts.clone()
        },
        Kind3::Geodesic => Options {
            rtol: GEODESIC_SLICES_RTOL,
            atol: GEODESIC_SLICES_RTOL,
            ..opts.clone()
        },
    }
}

/// The point robot's tolerance on the slices, on Dormand–Prince without the bound
/// (as before it). Its drive, the interpolant's gradient, jumps at the planes
/// (not only kinks): a robot running along one (channel3d's meridional robots, on
/// the plane of centres y = 0) chatters across it, and there the bound (with
/// Dormand–Prince at 1e-8) took over a million evaluations a robot.
pub const GEODESIC_SLICES_RTOL: f64 = 1e-8;

/// The bound for `model`'s robots on `vol`'s slices.
pub fn kink_bound(vol: &Volume, model: &Model3) -> StepBound {
    let (origin, voxel) = lattice(vol);
    let delta = match model.kind {
        Kind3::Geodesic => None,
        Kind3::Finite { delta } => Some(delta),
    };
    StepBound(Arc::new(move |_t, y, f| {
        let v3 = |a: &[f64], i: usize| Vec3::new(a[i], a[i + 1], a[i + 2]);
        let (p, chi, e) = (v3(y, 0), v3(y, 3), v3(y, 6));
        let (dp, dchi, de) = (v3(f, 0), v3(f, 3), v3(f, 6));
        let mut tau = f64::INFINITY;
        let mut probe = |q: Vec3, w: Vec3| {
            for a in 0..3 {
                // Continuous voxel coordinate (centres on whole numbers); its sign
                // does not matter for the planes' spacing.
                let u = (q[a] - origin[a]) / voxel;
                tau = tau.min(next_line(u, w[a] / voxel));
            }
        };
        match delta {
            None => probe(p, dp),
            Some(d) => {
                // The sensors at p ± d e1, p ± d e2 (`Model3::rhs`'s body axes); the
                // carried axis `e` stays unit and across the heading, so e1' = e'
                // and e2' = c' × e1 + c × e1'.
                let len = chi.norm();
                let c = chi / len;
                let e1 = across(e, c);
                let e2 = c.cross(&e1);
                let de2 = (dchi / len).cross(&e1) + c.cross(&de);
                for s in [d, -d] {
                    probe(p + e1 * s, dp + de * s);
                    probe(p + e2 * s, dp + de2 * s);
                }
            }
        }
        tau
    }))
}
