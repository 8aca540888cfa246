//! The resolved form of a `volume`: a 3D field (docs/language.md, "Volumes").
//! Quantities are in internal units (µm, rad, s), like [`super::program::Field`].

use super::program::{Footprint, Judged, Model, Noise, Quantifier, RobotSpec, Variation};
use crate::source::Span;

/// A 3D vector (µm for points, unitless for directions): every volume's
/// positions, headings and axes.
pub type Vec3 = nalgebra::Vector3<f64>;

/// Most voxels a volume may hold (512³).
pub const MAX_VOXELS: u64 = 512 * 512 * 512;

#[derive(Clone, Debug)]
pub struct Volume {
    pub name: String,
    /// Edge of one cubic voxel, µm.
    pub voxel_um: f64,
    /// Voxels along x, y, z.
    pub size_vox: [u32; 3],
    /// `[[x0, x1], [y0, y1], [z0, z1]]`, µm.
    pub extent_um: [[f64; 2]; 3],
    /// The robot: `speed` and `width` (the finite model's sensor offset is half of it).
    pub robot: RobotSpec,
    pub background: f64,
    pub placements: Vec<Placed3>,
    pub verifies: Vec<Verify3>,
    pub span: Span,
}

/// One metric placed in a volume.
#[derive(Clone, Debug)]
pub struct Placed3 {
    pub name: Option<String>,
    pub is_lens: bool,
    pub metric: usize,
    pub args: Vec<f64>,
    pub text: String,
    pub centre: Vec3,
    /// Radius (lens) or scale, µm.
    pub size: f64,
    /// The lens-local axes in the volume: rows are local x, y, z (orthonormal,
    /// right-handed; local z is `axis`, local x turned by `rotate` about it).
    pub frame: [Vec3; 3],
    pub compose: bool,
    pub footprint: Footprint,
    pub span: Span,
}

/// A robot's start: position (µm) and unit heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start3 {
    pub pos: Vec3,
    pub heading: Vec3,
}

impl Start3 {
    /// The unit heading at azimuth `a` (from +x in the xy-plane) and elevation `b`.
    pub fn direction(a: f64, b: f64) -> Vec3 {
        let (sa, ca) = a.sin_cos();
        let (sb, cb) = b.sin_cos();
        Vec3::new(cb * ca, cb * sa, sb)
    }
}

#[derive(Clone, Debug)]
pub struct RobotGroup3 {
    pub starts: Vec<Start3>,
    pub duration_s: f64,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExpectKind3 {
    /// Comes within `within_um` of the target.
    Arrive { within_um: f64, target: Vec3 },
    /// The angle between start and end headings is `angle` (≥ 0) within `tol`.
    Turned { angle: f64, tol: f64 },
    /// Comes back within `tol_um` of its start, after going away.
    Returns { tol_um: f64 },
    /// Its heading oscillates with period `period_s ± tol_s`.
    Period { period_s: f64, tol_s: f64 },
    /// Crosses a face of the box.
    LeavesVolume,
}

#[derive(Clone, Debug)]
pub struct Expect3 {
    pub text: String,
    /// Judge on the analytic field only, on the emitted slices only, or (default)
    /// on both, as in a field.
    pub on: Judged,
    pub quantifier: Quantifier,
    pub kind: ExpectKind3,
    /// `with confidence C` (0 < C < 1), in a block with `samples`.
    pub confidence: Option<f64>,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Verify3 {
    pub name: Option<String>,
    pub model: Model,
    pub groups: Vec<RobotGroup3>,
    pub expects: Vec<Expect3>,
    /// The population, as a field's (`vary`, `noise`: the volume's robot's,
    /// overridden by the block's); drawn only with `samples`.
    pub variation: Variation,
    pub noise: Noise,
    /// `samples N`: each start drawn N times.
    pub samples: Option<usize>,
    /// The root of the block's random streams (program tokens, volume, block).
    pub stream: u64,
    /// `--seed N`.
    pub seed: u64,
    /// `--partition K/N`: this run draws the samples whose ordinal (start, then
    /// sample) is `K - 1` modulo `N`, as a field's block (`verify::sample::shares`).
    pub partition: Option<[u64; 2]>,
    pub span: Span,
}
