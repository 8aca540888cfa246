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
}
