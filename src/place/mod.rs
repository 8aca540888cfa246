//! Stage 3, place: metrics put where the program says, composed into one field.
//!
//! Composition rule: every placed metric is a factor of the index, equal to 1
//! outside its footprint; the field shows `I = background / (n₁ n₂ …)`. Lenses whose
//! rims are at `n = 1` therefore join the background and each other seamlessly.
//! Inside a region the same rule holds in its virtual domain, carried through the
//! conformal map (`region.rs`); outside every region the field is white.

mod layer;
pub mod region;
pub mod sc;

pub use layer::Layer;
pub use region::RegionModel;

use crate::diagnostic::Diagnostic;
use crate::eval::{Dual, Scalar};
use crate::resolve::program::{Field, Program};

/// The composed field of one `field` block, evaluated analytically.
#[derive(Clone, Debug)]
pub struct FieldModel {
    pub background: f64,
    pub layers: Vec<Layer>,
    /// Conformally mapped regions; with any, the field outside them is `outside`.
    pub regions: Vec<RegionModel>,
    /// Intensity outside every region: white, set once the image's white is known,
    /// so that a motor crossing a wall sees bright light and turns away.
    pub outside: f64,
}

impl FieldModel {
    pub fn new(program: &Program, field: &Field) -> Result<FieldModel, Vec<Diagnostic>> {
        let layers = field
            .placements
            .iter()
            .map(|p| Layer::new(&program.metrics[p.metric], p))
            .collect();
        let mut regions = Vec::new();
        let mut errors = Vec::new();
        for (i, r) in field.regions.iter().enumerate() {
            // Ids are unique per model so per-thread inverse caches never mix regions.
            let id = (std::ptr::from_ref(r) as usize).wrapping_add(i);
            match RegionModel::new(r, &program.metrics, field.background, id) {
                Ok(m) => regions.push(m),
                Err(e) => errors.extend(e),
            }
        }
        if !errors.is_empty() {
            return Err(errors);
        }
        Ok(FieldModel {
            background: field.background,
            layers,
            regions,
            outside: f64::INFINITY,
        })
    }

    /// The region containing a point, if any.
    pub fn region_at(&self, p: [f64; 2]) -> Option<&RegionModel> {
        self.regions.iter().find(|r| r.contains(p))
    }

    /// Total index of the frame's placements: the product of every layer's factor.
    pub fn index<S: Scalar + Default>(&self, p: [S; 2]) -> S {
        let mut n = S::constant(1.0);
        for l in &self.layers {
            if let Some(f) = l.index(p) {
                n = n * f;
            }
        }
        n
    }

    /// The intensity robots see, `background / n` (or through a region's map).
    pub fn intensity(&self, p: [f64; 2]) -> f64 {
        if self.regions.is_empty() {
            return self.background / self.index(p);
        }
        match self.region_at(p).map(|r| (r, r.to_virtual(p))) {
            Some((r, Some(w))) => r.intensity_at(w),
            _ => self.outside,
        }
    }

    /// Intensity and its exact gradient (through a map: `f''` by a tiny difference).
    pub fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        if self.regions.is_empty() {
            let n = self.index([Dual::new(p[0], [1.0, 0.0]), Dual::new(p[1], [0.0, 1.0])]);
            let i = Dual::constant(self.background) / n;
            return (i.v, i.d);
        }
        match self.region_at(p).map(|r| (r, r.to_virtual(p))) {
            Some((r, Some(w))) => r.intensity_grad_at(w),
            _ => (self.outside, [0.0; 2]),
        }
    }

    /// Distance to the nearest wall, positive inside a region (or beyond one of its
    /// exits); `None` without regions.
    pub fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        self.regions.iter().map(|r| r.clearance(p)).reduce(f64::max)
    }

    /// Distance to the boundary including exits, positive inside; `None` unless a
    /// region has an exit.
    pub fn inside(&self, p: [f64; 2]) -> Option<f64> {
        if self.regions.iter().all(|r| r.exits.is_empty()) {
            return None;
        }
        self.regions
            .iter()
            .map(|r| region::signed_distance(&r.polygon, p))
            .reduce(f64::max)
    }
}
