//! What a robot in a volume senses: the analytic field (`VolumeModel`) or the
//! slices as emitted (`VoxelField`), and how its right-hand side reads them
//! (`Reads3`).

use super::voxels::VoxelField;
use crate::place::volume::VolumeModel;
use crate::resolve::volume::Vec3;

/// A static intensity field in a box, as one robot senses it. Lengths in µm.
pub trait Scene3: Sync {
    fn intensity(&self, p: Vec3) -> f64;
    /// `intensity` at four points at once (a finite robot's sensors), bit for bit.
    fn intensity4(&self, p: [Vec3; 4]) -> [f64; 4] {
        p.map(|q| self.intensity(q))
    }
    /// Value and gradient (µm⁻¹).
    fn intensity_grad(&self, p: Vec3) -> (f64, Vec3);
    /// `[[x0, x1], [y0, y1], [z0, z1]]`, µm: a robot crossing a face has left.
    fn extent_um(&self) -> [[f64; 2]; 3];
    /// The slices, when this scene is them: a robot's run reads them through a
    /// [`VoxelReader`](super::voxels::VoxelReader) of its own.
    fn voxels(&self) -> Option<&VoxelField> {
        None
    }
}

/// What one robot's right-hand side reads: a scene as it is, or a reader that
/// remembers what it read (`VoxelReader`); the same numbers either way.
pub trait Reads3 {
    fn intensity4(&mut self, p: [Vec3; 4]) -> [f64; 4];
    fn intensity_grad(&mut self, p: Vec3) -> (f64, Vec3);
}

impl<S: Scene3 + ?Sized> Reads3 for &S {
    #[inline]
    fn intensity4(&mut self, p: [Vec3; 4]) -> [f64; 4] {
        Scene3::intensity4(*self, p)
    }

    #[inline]
    fn intensity_grad(&mut self, p: Vec3) -> (f64, Vec3) {
        Scene3::intensity_grad(*self, p)
    }
}

impl Scene3 for VolumeModel {
    fn intensity(&self, p: Vec3) -> f64 {
        VolumeModel::intensity(self, p)
    }

    fn intensity4(&self, p: [Vec3; 4]) -> [f64; 4] {
        VolumeModel::intensity4(self, p)
    }

    fn intensity_grad(&self, p: Vec3) -> (f64, Vec3) {
        VolumeModel::intensity_grad(self, p)
    }

    fn extent_um(&self) -> [[f64; 2]; 3] {
        self.extent_um
    }
}
