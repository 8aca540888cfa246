//! Stage 3, place: metrics put where the program says, composed into one field.
//!
//! Composition rule: every placed metric is a factor of the index, equal to 1
//! outside its footprint; the field shows `I = background / (n₁ n₂ …)`. Lenses whose
//! rims are at `n = 1` therefore join the background and each other seamlessly.
//! Inside a region the same rule holds in its virtual domain, carried through the
//! conformal map (`region.rs`); outside every region the field is white.

mod layer;
pub mod region;
pub mod targets;
pub mod volume;

pub use layer::Layer;
pub use region::{Local, RegionModel};

use num_complex::Complex64 as C;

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
    /// During a fade between two phases (`resolve::time::Shown`): the field faded
    /// from and the weight `a` of this one, `I = (1 - a) I_from + a I_self`. Its
    /// regions are this field's (the same maps), so one set of hints serves both.
    pub fading_from: Option<(Box<FieldModel>, f64)>,
}

impl FieldModel {
    pub fn new(program: &Program, field: &Field) -> Result<FieldModel, Vec<Diagnostic>> {
        FieldModel::observed(program, field, &|_, _| {})
    }

    /// `new`, telling `progress` (region name, report) how each region's map solve goes.
    pub fn observed(
        program: &Program,
        field: &Field,
        progress: &dyn Fn(&str, sc::Progress),
    ) -> Result<FieldModel, Vec<Diagnostic>> {
        let layers = field
            .placements
            .iter()
            .map(|p| Layer::new(&program.metrics[p.metric], p))
            .collect();
        let mut regions = Vec::new();
        let mut errors = Vec::new();
        for r in &field.regions {
            let report = |p: sc::Progress| progress(&r.name, p);
            match RegionModel::new(r, &program.metrics, field.background, &report) {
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
            fading_from: None,
        })
    }

    /// The model of a field as shown at one time (`Field::at`), on the maps of
    /// `base` (the same field's model, maps solved once): only the placements are
    /// placed anew. `outside` is `base`'s.
    pub fn shown(
        program: &Program,
        shown: &crate::resolve::time::Shown,
        base: &FieldModel,
    ) -> Result<FieldModel, Vec<Diagnostic>> {
        let one = |field: &Field| -> Result<FieldModel, Vec<Diagnostic>> {
            let mut regions = Vec::new();
            let mut errors = Vec::new();
            for (r, b) in field.regions.iter().zip(&base.regions) {
                match b.with_placements(r, &program.metrics, field.background) {
                    Ok(m) => regions.push(m),
                    Err(e) => errors.extend(e),
                }
            }
            if !errors.is_empty() {
                return Err(errors);
            }
            Ok(FieldModel {
                background: field.background,
                layers: field
                    .placements
                    .iter()
                    .map(|p| Layer::new(&program.metrics[p.metric], p))
                    .collect(),
                regions,
                outside: base.outside,
                fading_from: None,
            })
        };
        let mut model = one(&shown.field)?;
        if let Some((from, a)) = &shown.fading_from {
            model.fading_from = Some((Box::new(one(from)?), *a));
        }
        Ok(model)
    }

    /// `(1 - a) from + a own` during a fade, else `own`.
    fn blend<T>(
        &self,
        own: T,
        from: impl FnOnce(&FieldModel) -> T,
        mix: impl Fn(T, T, f64) -> T,
    ) -> T {
        match &self.fading_from {
            Some((f, a)) => mix(from(f), own, *a),
            None => own,
        }
    }

    /// The region containing a point, if any.
    pub fn region_at(&self, p: [f64; 2]) -> Option<&RegionModel> {
        self.regions.iter().find(|r| r.contains(p))
    }

    /// Total index of the frame's placements: the product of every layer's factor.
    pub fn index<S: Scalar + Default>(&self, p: [S; 2]) -> S {
        layer::index_product(&self.layers, p)
    }

    /// The intensity robots see, `background / n` (or through a region's map).
    pub fn intensity(&self, p: [f64; 2]) -> f64 {
        self.intensity_near(p, &mut Hints::default())
    }

    /// Intensity and its exact gradient (through a map: `f''` by a tiny difference).
    pub fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.intensity_grad_near(p, &mut Hints::default())
    }

    /// `intensity`, starting each region's inverse map from `hints` and updating them.
    pub fn intensity_near(&self, p: [f64; 2], hints: &mut Hints) -> f64 {
        let own = self.own_intensity_near(p, hints);
        self.blend(
            own,
            |f| f.own_intensity_near(p, hints),
            |a, b, w| (1.0 - w) * a + w * b,
        )
    }

    fn own_intensity_near(&self, p: [f64; 2], hints: &mut Hints) -> f64 {
        if self.regions.is_empty() {
            return self.background / self.index(p);
        }
        match self.virtual_point(p, hints) {
            Some((r, w)) => r.intensity_at(w),
            None => self.outside,
        }
    }

    /// `intensity_grad`, starting each region's inverse map from `hints`.
    pub fn intensity_grad_near(&self, p: [f64; 2], hints: &mut Hints) -> (f64, [f64; 2]) {
        let own = self.own_intensity_grad_near(p, hints);
        self.blend(
            own,
            |f| f.own_intensity_grad_near(p, hints),
            |(ia, ga), (ib, gb), w| {
                (
                    (1.0 - w) * ia + w * ib,
                    [(1.0 - w) * ga[0] + w * gb[0], (1.0 - w) * ga[1] + w * gb[1]],
                )
            },
        )
    }

    fn own_intensity_grad_near(&self, p: [f64; 2], hints: &mut Hints) -> (f64, [f64; 2]) {
        if self.regions.is_empty() {
            let n = self.index([Dual::new(p[0], [1.0, 0.0]), Dual::new(p[1], [0.0, 1.0])]);
            let i = Dual::constant(self.background) / n;
            return (i.v, i.d);
        }
        match self.virtual_point(p, hints) {
            Some((r, w)) => r.intensity_grad_at(w),
            None => (self.outside, [0.0; 2]),
        }
    }

    /// Intensities at a robot's two motors `c + o` and `c - o`. When its centre and
    /// both motors are in one region, only the centre is mapped and the motors are
    /// placed from it (`RegionModel::motor_pair`); else each motor is looked up.
    pub fn intensity_pair_near(&self, c: [f64; 2], o: [f64; 2], hints: &mut Hints) -> (f64, f64) {
        let own = self.own_intensity_pair_near(c, o, hints);
        self.blend(
            own,
            |f| f.own_intensity_pair_near(c, o, hints),
            |(la, ra), (lb, rb), w| ((1.0 - w) * la + w * lb, (1.0 - w) * ra + w * rb),
        )
    }

    fn own_intensity_pair_near(&self, c: [f64; 2], o: [f64; 2], hints: &mut Hints) -> (f64, f64) {
        let (a, b) = ([c[0] + o[0], c[1] + o[1]], [c[0] - o[0], c[1] - o[1]]);
        if let Some(k) = self.regions.iter().position(|r| r.contains(c)) {
            let r = &self.regions[k];
            if r.contains(a)
                && r.contains(b)
                && let Some(pair) = r.motor_pair(c, o, hints.local(k))
            {
                return pair;
            }
        }
        (
            self.own_intensity_near(a, hints),
            self.own_intensity_near(b, hints),
        )
    }

    /// The region containing `p` and `w(p)` in it.
    fn virtual_point(&self, p: [f64; 2], hints: &mut Hints) -> Option<(&RegionModel, C)> {
        let k = self.regions.iter().position(|r| r.contains(p))?;
        let r = &self.regions[k];
        let w = r.to_virtual(p, hints.get(k))?;
        hints.set(k, w);
        Some((r, w))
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
            .map(|r| crate::geometry::signed_distance(&r.polygon, p))
            .reduce(f64::max)
    }
}

/// The last virtual point found in each region along one path (one robot's): the
/// next lookup is close by, so one or two Newton steps from it find the new one.
/// Owned by the caller, so results never depend on other robots or threads.
#[derive(Clone, Debug, Default)]
pub struct Hints(Vec<Option<C>>, Vec<Option<Local>>);

impl Hints {
    fn get(&self, region: usize) -> Option<C> {
        self.0.get(region).copied().flatten()
    }

    fn set(&mut self, region: usize, w: C) {
        if self.0.len() <= region {
            self.0.resize(region + 1, None);
        }
        self.0[region] = Some(w);
    }

    /// The robot's centre state in a region (`RegionModel::motor_pair`).
    fn local(&mut self, region: usize) -> &mut Option<Local> {
        if self.1.len() <= region {
            self.1.resize(region + 1, None);
        }
        &mut self.1[region]
    }
}
