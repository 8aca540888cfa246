//! One placed metric: its compiled body and the map from frame to lens coordinates.

use crate::eval::{Scalar, Tape};
use crate::ir::MetricKind;
use crate::resolve::program::{Footprint, Local, Metric, Placed};
use crate::source::Span;

#[derive(Clone, Debug)]
pub struct Layer {
    /// `a` for `lens a:`, else the phrase (`rally`).
    pub name: String,
    pub tape: Tape,
    pub kind: MetricKind,
    pub centre: [f64; 2],
    /// Radius (lens) or scale, µm.
    pub size: f64,
    cos: f64,
    sin: f64,
    pub footprint: Footprint,
    pub compose: bool,
    pub is_lens: bool,
    uses_phi: bool,
    pub span: Span,
}

impl Layer {
    pub fn new(metric: &Metric, p: &Placed) -> Layer {
        let tape = Tape::compile_at(&metric.body, &p.args, Some(p.at_s));
        Layer {
            name: p.name.clone().unwrap_or_else(|| p.text.clone()),
            uses_phi: tape.uses(Local::Phi),
            tape,
            kind: metric.kind,
            centre: p.centre,
            size: p.size,
            cos: p.rotation.cos(),
            sin: p.rotation.sin(),
            footprint: p.footprint,
            compose: p.compose,
            is_lens: p.is_lens,
            span: p.span,
        }
    }

    /// Re-place this layer (of `p`, a placement that moves or whose body reads
    /// `t`) as shown at time `t`: equal to `Layer::new` of `time::placed_at(p, t)`,
    /// but only a moving centre, rotation or size is updated in place; moving
    /// arguments or a body that reads `t` (`tape_moves`) recompile the body.
    pub fn at(&mut self, metric: &Metric, p: &Placed, t: f64, tape_moves: bool) {
        use crate::eval::fold::value_at;
        if tape_moves || p.motion.args.is_some() {
            *self = Layer::new(metric, &crate::resolve::time::placed_at(p, t));
            return;
        }
        if let Some([cx, cy]) = &p.motion.centre {
            self.centre = [value_at(cx, t), value_at(cy, t)];
        }
        if let Some(r) = &p.motion.rotation {
            let r = value_at(r, t);
            (self.cos, self.sin) = (r.cos(), r.sin());
        }
        if let Some(s) = &p.motion.size {
            self.size = value_at(s, t);
        }
    }

    /// Whether two layers give the same factor, bit for bit, at every frame point:
    /// the same tape and kind, placed identically (every number compared by its
    /// bits), the same footprint. Frames whose layers are all the same differ at
    /// most by their background (`emit::sequence::SharedIndex`).
    pub fn same(&self, o: &Layer) -> bool {
        let bits = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        let foot = match (self.footprint, o.footprint) {
            (Footprint::Whole, Footprint::Whole) => true,
            (Footprint::Disk(a), Footprint::Disk(b)) | (Footprint::Band(a), Footprint::Band(b)) => {
                a.to_bits() == b.to_bits()
            }
            _ => false,
        };
        self.tape.same(&o.tape)
            && self.kind == o.kind
            && bits(
                &[
                    self.centre[0],
                    self.centre[1],
                    self.size,
                    self.cos,
                    self.sin,
                ],
                &[o.centre[0], o.centre[1], o.size, o.cos, o.sin],
            )
            && foot
            && self.uses_phi == o.uses_phi
    }

    /// `(cos, sin)` of the placement's rotation, as [`Layer::locals`] uses them
    /// (for `emit::rows`, which evaluates a row of pixels on lanes).
    pub fn rotation(&self) -> (f64, f64) {
        (self.cos, self.sin)
    }

    /// Whether [`Layer::locals`] computes `phi` (the body reads it).
    pub fn uses_phi(&self) -> bool {
        self.uses_phi
    }

    /// Lens-local `[r, x, y, phi]` of a frame point, in units of the size.
    pub fn locals<S: Scalar>(&self, p: [S; 2]) -> [S; 4] {
        let inv = 1.0 / self.size;
        let dx = p[0] - S::constant(self.centre[0]);
        let dy = p[1] - S::constant(self.centre[1]);
        let x = (dx * S::constant(self.cos) + dy * S::constant(self.sin)) * S::constant(inv);
        let y = (dy * S::constant(self.cos) - dx * S::constant(self.sin)) * S::constant(inv);
        let r2 = x * x + y * y;
        // At the centre the gradient of r is undefined; 0 keeps symmetric metrics exact.
        let r = S::select(r2.value() > 0.0, r2.sqrt(), S::constant(0.0));
        let phi = if self.uses_phi {
            y.atan2(x)
        } else {
            S::constant(0.0)
        };
        [r, x, y, phi]
    }

    /// Whether lens-local coordinates lie inside the footprint.
    pub fn covers(&self, r: f64, y: f64) -> bool {
        match self.footprint {
            Footprint::Whole => true,
            Footprint::Disk(c) => r < c,
            Footprint::Band(c) => y.abs() < c,
        }
    }

    /// The index factor at a frame point, `None` outside the footprint.
    pub fn index<S: Scalar + Default>(&self, p: [S; 2]) -> Option<S> {
        if let Footprint::Disk(c) = self.footprint {
            // Cheap reject before any square root.
            let reach = c * self.size;
            let (dx, dy) = (p[0].value() - self.centre[0], p[1].value() - self.centre[1]);
            if dx.abs() >= reach || dy.abs() >= reach {
                return None;
            }
        }
        let loc = self.locals(p);
        if !self.covers(loc[0].value(), loc[2].value()) {
            return None;
        }
        Some(self.factor(&loc))
    }

    /// The index factor from lens-local coordinates, ignoring the footprint.
    pub fn factor<S: Scalar + Default>(&self, loc: &[S; 4]) -> S {
        let v = self.tape.eval(loc);
        match self.kind {
            MetricKind::Index => v,
            MetricKind::Intensity => S::constant(1.0) / v,
        }
    }

    /// Half-extent of the footprint in µm, for bounding boxes (`None`: unbounded).
    pub fn reach(&self) -> Option<f64> {
        match self.footprint {
            Footprint::Disk(c) => Some(c * self.size),
            _ => None,
        }
    }
}

/// The composition rule: the total index is the product of every layer's factor
/// (each 1 outside its footprint).
pub fn index_product<S: Scalar + Default>(layers: &[Layer], p: [S; 2]) -> S {
    let mut n = S::constant(1.0);
    for l in layers {
        if let Some(f) = l.index(p) {
            n = n * f;
        }
    }
    n
}
