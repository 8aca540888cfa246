//! The light field seen by robots, and analytic fields for tests and benchmarks.
//!
//! Lengths in µm. Intensity is dimensionless (projector units); a robot's
//! speed is `k * I`. Index `n = I_background / I`.

/// A static intensity field.
pub trait Field: Sync {
    fn intensity(&self, p: [f64; 2]) -> f64;
    /// Value and exact gradient.
    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]);
    /// Distance from `p` to the nearest wall (region boundary), negative
    /// outside; `None` if the field has no walls.
    fn clearance(&self, _p: [f64; 2]) -> Option<f64> {
        None
    }
    /// Distance from `p` to the boundary of its region including open sides (exits),
    /// positive inside; `None` if no region has an exit. A robot whose centre
    /// crosses zero here, but not a wall, has left through an exit.
    fn inside(&self, _p: [f64; 2]) -> Option<f64> {
        None
    }
}

impl Field for crate::place::FieldModel {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        crate::place::FieldModel::intensity(self, p)
    }

    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        crate::place::FieldModel::intensity_grad(self, p)
    }

    fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        crate::place::FieldModel::clearance(self, p)
    }

    fn inside(&self, p: [f64; 2]) -> Option<f64> {
        crate::place::FieldModel::inside(self, p)
    }
}

/// A region's virtual domain as a field of its own: the behaviour before the map.
/// Used to check conformal invariance (a physical path mapped back is a virtual path).
pub struct Virtual<'a>(pub &'a crate::place::RegionModel);

impl Field for Virtual<'_> {
    fn intensity(&self, w: [f64; 2]) -> f64 {
        self.0.virtual_intensity(w)
    }

    fn intensity_grad(&self, w: [f64; 2]) -> (f64, [f64; 2]) {
        use crate::eval::Dual;
        let i = self
            .0
            .virtual_intensity([Dual::new(w[0], [1.0, 0.0]), Dual::new(w[1], [0.0, 1.0])]);
        (i.v, i.d)
    }
}
