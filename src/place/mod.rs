//! Stage 3, place: metrics put where the program says, composed into one field.
//!
//! Composition rule: every placed metric is a factor of the index, equal to 1
//! outside its footprint; the field shows `I = background / (n₁ n₂ …)`. Lenses whose
//! rims are at `n = 1` therefore join the background and each other seamlessly.

mod layer;

pub use layer::Layer;

use crate::eval::{Dual, Scalar};
use crate::resolve::program::{Field, Program};

/// The composed field of one `field` block, evaluated analytically.
#[derive(Clone, Debug)]
pub struct FieldModel {
    pub background: f64,
    pub layers: Vec<Layer>,
}

impl FieldModel {
    pub fn new(program: &Program, field: &Field) -> FieldModel {
        let layers = field
            .placements
            .iter()
            .map(|p| Layer::new(&program.metrics[p.metric], p))
            .collect();
        FieldModel {
            background: field.background,
            layers,
        }
    }

    /// Total index at a point: the product of every layer's factor.
    pub fn index<S: Scalar + Default>(&self, p: [S; 2]) -> S {
        let mut n = S::constant(1.0);
        for l in &self.layers {
            if let Some(f) = l.index(p) {
                n = n * f;
            }
        }
        n
    }

    /// The intensity robots see, `background / n`.
    pub fn intensity(&self, p: [f64; 2]) -> f64 {
        self.background / self.index(p)
    }

    /// Intensity and its exact gradient.
    pub fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let n = self.index([Dual::new(p[0], [1.0, 0.0]), Dual::new(p[1], [0.0, 1.0])]);
        let i = Dual::constant(self.background) / n;
        (i.v, i.d)
    }
}
