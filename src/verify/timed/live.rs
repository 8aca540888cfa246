//! The analytic field at a robot's own time. Per phase one snapshot model is built
//! on the base model's solved maps (`FieldModel::shown`), with the list of what
//! moves in it; a robot in a phase where nothing varies reads the snapshot as it
//! is (shared by every robot, exactly the static field of that phase), and one in
//! a varying phase (or a fade) carries its own copy, which `Scene::at_time` brings
//! to the time asked: only moving layers are re-placed (`Layer::at`), the
//! background evaluated, regions with moving parts re-placed on their maps, the
//! fade's weight set. Exactly `FieldModel::shown(field.at(t))`, continuous in `t`.

use std::cell::{Cell, RefCell};

use crate::diagnostic::Diagnostic;
use crate::eval::fold::value_at;
use crate::ir::{Code, Local};
use crate::place::{FieldModel, Hints};
use crate::resolve::program::{Field, Placed, Program, Region, Sensor};
use crate::resolve::time::{Shown, placed_at};

use super::super::scene::{Scene, field_patch_mean};

/// One phase's field (or the whole field's, without phases), and what moves in it.
pub struct Snap<'a> {
    program: &'a Program,
    base: &'a FieldModel,
    /// The model at the phase's first start.
    pub model: FieldModel,
    /// Layers that move: index in `model.layers`, placement, whether its body (or
    /// its arguments) must be recompiled.
    movers: Vec<(usize, &'a Placed, bool)>,
    background: Option<&'a Code>,
    /// Regions rebuilt at each time: index, the region as written (placements
    /// cleared), and its placements during the phase.
    regions: Vec<(usize, Region, Vec<&'a Placed>)>,
    /// The field's timeline: what is shown at a time past the sequence's end.
    timeline: Option<&'a crate::resolve::time::Timeline>,
}

/// Whether a placement changes with time.
fn moves(program: &Program, p: &Placed) -> (bool, bool) {
    let tape = program.metrics[p.metric].body.uses_local(Local::T) || p.motion.args.is_some();
    (tape || !p.motion.is_static(), tape)
}

/// The field shown at `t` during phase `phase`, without fading
/// (`Field::static_at`), without its verify blocks, which a model does not need.
pub fn snapshot(field: &Field, phase: Option<usize>, t: f64) -> Field {
    let mut f = field.static_at(t, phase);
    f.verifies.clear();
    f
}

impl<'a> Snap<'a> {
    pub fn new(
        program: &'a Program,
        field: &'a Field,
        phase: Option<usize>,
        t: f64,
        base: &'a FieldModel,
    ) -> Result<Snap<'a>, Vec<Diagnostic>> {
        let shown = Shown {
            field: snapshot(field, phase, t),
            fading_from: None,
        };
        let model = FieldModel::shown(program, &shown, base)?;
        let tl = field.timeline.as_ref();
        let ph = tl.zip(phase).map(|(tl, k)| &tl.phases[k]);
        let placed: Vec<&Placed> = field
            .placements
            .iter()
            .chain(ph.into_iter().flat_map(|p| &p.placements))
            .collect();
        let movers = placed
            .iter()
            .enumerate()
            .filter_map(|(i, p)| {
                let (m, tape) = moves(program, p);
                m.then_some((i, *p, tape))
            })
            .collect();
        let background = tl.and_then(|tl| tl.background.as_ref());
        let mut regions = Vec::new();
        for (k, r) in field.regions.iter().enumerate() {
            let mut inside: Vec<&Placed> = r.placements.iter().collect();
            if let Some(ph) = ph
                && let Some(extra) = ph.region_placements.get(k)
            {
                inside.extend(extra);
            }
            // A region's light is its placements' over the field's background.
            if background.is_some() || inside.iter().any(|p| moves(program, p).0) {
                let bare = Region {
                    placements: Vec::new(),
                    ..r.clone()
                };
                regions.push((k, bare, inside));
            }
        }
        Ok(Snap {
            program,
            base,
            model,
            movers,
            background,
            regions,
            timeline: tl,
        })
    }

    /// Whether anything in it changes while the phase plays.
    pub fn varies(&self) -> bool {
        !self.movers.is_empty() || self.background.is_some() || !self.regions.is_empty()
    }

    /// Bring `m` (a copy of `self.model`) to time `t`; `false` if a region could not
    /// be placed then.
    fn update(&self, m: &mut FieldModel, t: f64) -> bool {
        // Past the sequence's end: what the projector plays then.
        let t = self.timeline.map_or(t, |tl| tl.shown_at(t));
        for &(i, p, tape) in &self.movers {
            m.layers[i].at(&self.program.metrics[p.metric], p, t, tape);
        }
        if let Some(b) = self.background {
            m.background = value_at(b, t);
        }
        let mut ok = true;
        for (k, bare, inside) in &self.regions {
            let region = Region {
                placements: inside.iter().map(|p| placed_at(p, t)).collect(),
                ..bare.clone()
            };
            match self.base.regions[*k].with_placements(
                &region,
                &self.program.metrics,
                m.background,
            ) {
                Ok(r) => m.regions[*k] = r,
                Err(_) => ok = false,
            }
        }
        ok
    }
}

/// A fade into a phase: the snapshot faded from, the fade's start and length.
pub type Fade<'a> = (&'a Snap<'a>, f64, f64);

/// One robot's view of a phase that varies: its own model, brought to each time
/// asked, and its own map hints.
pub struct Live<'a> {
    own: &'a Snap<'a>,
    from: Option<Fade<'a>>,
    model: RefCell<FieldModel>,
    at: Cell<f64>,
    /// A region could not be placed at the time asked: the light is undefined
    /// (NaN), so the integrator fails the robot rather than guess.
    broken: Cell<bool>,
    hints: RefCell<Hints>,
}

impl<'a> Live<'a> {
    pub fn new(own: &'a Snap<'a>, from: Option<Fade<'a>>, t: f64) -> Live<'a> {
        let mut model = own.model.clone();
        if let Some((f, _, _)) = from {
            model.fading_from = Some((Box::new(f.model.clone()), 0.0));
        }
        let live = Live {
            own,
            from,
            model: RefCell::new(model),
            at: Cell::new(f64::NAN),
            broken: Cell::new(false),
            hints: RefCell::new(Hints::default()),
        };
        live.at_time(t);
        live
    }

    fn nan(&self) -> bool {
        self.broken.get()
    }
}

impl Scene for Live<'_> {
    fn at_time(&self, t: f64) {
        if self.at.get() == t {
            return;
        }
        self.at.set(t);
        let mut m = self.model.borrow_mut();
        let mut ok = self.own.update(&mut m, t);
        if let Some((f, start, fade)) = self.from
            && let Some((fm, a)) = m.fading_from.as_mut()
        {
            ok &= f.update(fm, t);
            *a = ((t - start) / fade).clamp(0.0, 1.0);
        }
        self.broken.set(!ok);
    }

    fn intensity(&self, p: [f64; 2]) -> f64 {
        if self.nan() {
            return f64::NAN;
        }
        self.model
            .borrow()
            .intensity_near(p, &mut self.hints.borrow_mut())
    }

    fn intensity_pair(&self, c: [f64; 2], o: [f64; 2]) -> (f64, f64) {
        if self.nan() {
            return (f64::NAN, f64::NAN);
        }
        self.model
            .borrow()
            .intensity_pair_near(c, o, &mut self.hints.borrow_mut())
    }

    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        if self.nan() {
            return (f64::NAN, [f64::NAN; 2]);
        }
        self.model
            .borrow()
            .intensity_grad_near(p, &mut self.hints.borrow_mut())
    }

    fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        self.own.model.clearance(p)
    }

    fn inside(&self, p: [f64; 2]) -> Option<f64> {
        self.own.model.inside(p)
    }

    fn patch_mean(&self, p: [f64; 2], sensor: Sensor, heading: f64) -> f64 {
        let m = self.model.borrow();
        field_patch_mean(&m, |q| self.intensity(q), p, sensor, heading)
    }
}
