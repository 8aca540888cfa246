//! A volume composed: every placed metric a factor of the index (1 outside its
//! footprint, a ball for a lens), `I = background / (n₁ n₂ …)` as in 2D.

use crate::eval::lanes::{Lanes4, lanewise};
use crate::eval::{Dual3, Scalar, Tape};
use crate::ir::MetricKind;
use crate::resolve::program::{Footprint, Local, Program};
use crate::resolve::volume::{Placed3, Vec3, Volume};

/// One metric placed in a volume: its tape and the map to lens-local coordinates.
#[derive(Clone, Debug)]
pub struct Layer3 {
    pub name: String,
    pub tape: Tape,
    pub kind: MetricKind,
    pub centre: Vec3,
    pub size: f64,
    /// Rows: local x, y, z axes in the volume.
    pub frame: [Vec3; 3],
    pub footprint: Footprint,
    pub is_lens: bool,
    pub compose: bool,
    pub span: crate::source::Span,
    uses_phi: bool,
    /// `1 / size`, once.
    inv_size: f64,
    /// The body never branches on a value: four points may share one walk.
    lanewise: bool,
}

impl Layer3 {
    pub fn new(program: &Program, p: &Placed3) -> Layer3 {
        let metric = &program.metrics[p.metric];
        let tape = Tape::compile(&metric.body, &p.args);
        Layer3 {
            name: p.name.clone().unwrap_or_else(|| p.text.clone()),
            uses_phi: tape.uses(Local::Phi),
            lanewise: lanewise(&metric.body),
            inv_size: 1.0 / p.size,
            tape,
            kind: metric.kind,
            centre: p.centre,
            size: p.size,
            frame: p.frame,
            footprint: p.footprint,
            is_lens: p.is_lens,
            compose: p.compose,
            span: p.span,
        }
    }

    /// The index factor from lens-local coordinates, ignoring the footprint.
    #[inline]
    pub fn factor<S: Scalar + Default>(&self, loc: &[S; 5]) -> S {
        let v = self.tape.eval_3d(loc);
        match self.kind {
            MetricKind::Index => v,
            MetricKind::Intensity => S::constant(1.0) / v,
        }
    }

    /// Half-extent of the footprint in µm (`None`: unbounded).
    pub fn reach(&self) -> Option<f64> {
        match self.footprint {
            Footprint::Disk(c) => Some(c * self.size),
            _ => None,
        }
    }

    /// Lens-local `[r, x, y, phi, z]` of a volume point, in units of the size;
    /// `r` is the 3D radius.
    #[inline]
    pub fn locals<S: Scalar>(&self, p: [S; 3]) -> [S; 5] {
        let inv = S::constant(self.inv_size);
        let d: [S; 3] = std::array::from_fn(|i| p[i] - S::constant(self.centre[i]));
        let along = |a: Vec3| {
            (d[0] * S::constant(a[0]) + d[1] * S::constant(a[1]) + d[2] * S::constant(a[2])) * inv
        };
        let (x, y, z) = (
            along(self.frame[0]),
            along(self.frame[1]),
            along(self.frame[2]),
        );
        let r2 = x * x + y * y + z * z;
        // At the centre the gradient of r is undefined; 0 keeps symmetric metrics exact.
        let r = S::select(r2.value() > 0.0, r2.sqrt(), S::constant(0.0));
        let phi = if self.uses_phi {
            y.atan2(x)
        } else {
            S::constant(0.0)
        };
        [r, x, y, phi, z]
    }

    /// Whether the footprint may reach the line along x at `(y, z)` (false: no
    /// point of it is inside, to a margin far above rounding).
    pub fn reaches_row(&self, y: f64, z: f64) -> bool {
        let Some(reach) = self.reach() else {
            return true;
        };
        let (dy, dz) = (y - self.centre[1], z - self.centre[2]);
        dy * dy + dz * dz <= reach * reach * (1.0 + 1e-9)
    }

    /// Whether lens-local coordinates lie inside the footprint.
    #[inline]
    fn inside<S: Scalar>(&self, loc: &[S; 5]) -> bool {
        match self.footprint {
            Footprint::Whole => true,
            Footprint::Disk(c) => loc[0].value() < c,
            Footprint::Band(c) => loc[2].value().abs() < c,
        }
    }

    /// The index factor at a volume point, `None` outside the footprint.
    pub fn index<S: Scalar + Default>(&self, p: [S; 3]) -> Option<S> {
        let loc = self.locals(p);
        if !self.inside(&loc) {
            return None;
        }
        Some(self.factor(&loc))
    }

    /// `index` at four points, bit for bit, multiplied into `n` where inside:
    /// one walk of the tape on lanes when the body allows it, else one per point.
    #[inline]
    fn index4_into(&self, p: &[Vec3; 4], n: &mut [f64; 4]) {
        let mut loc = [[0.0; 5]; 4];
        let mut inside = [false; 4];
        let mut first = None;
        for j in 0..4 {
            loc[j] = self.locals(p[j].into());
            inside[j] = self.inside(&loc[j]);
            if inside[j] && first.is_none() {
                first = Some(j);
            }
        }
        let Some(first) = first else { return };
        if !self.lanewise {
            for j in 0..4 {
                if inside[j] {
                    n[j] *= self.factor(&loc[j]);
                }
            }
            return;
        }
        // Points outside take an inside point's coordinates: their lane is
        // dropped, and must not wander where the body is undefined.
        for j in 0..4 {
            if !inside[j] {
                loc[j] = loc[first];
            }
        }
        let lanes: [Lanes4; 5] =
            std::array::from_fn(|i| Lanes4([loc[0][i], loc[1][i], loc[2][i], loc[3][i]]));
        let f = self.factor(&lanes).0;
        for j in 0..4 {
            if inside[j] {
                n[j] *= f[j];
            }
        }
    }
}

/// The composed field of one `volume`, evaluated analytically.
#[derive(Clone, Debug)]
pub struct VolumeModel {
    pub background: f64,
    pub layers: Vec<Layer3>,
    /// `[[x0, x1], [y0, y1], [z0, z1]]`, µm.
    pub extent_um: [[f64; 2]; 3],
}

impl VolumeModel {
    pub fn new(program: &Program, v: &Volume) -> VolumeModel {
        VolumeModel {
            background: v.background,
            layers: v
                .placements
                .iter()
                .map(|p| Layer3::new(program, p))
                .collect(),
            extent_um: v.extent_um,
        }
    }

    /// Total index: the product of every layer's factor.
    pub fn index<S: Scalar + Default>(&self, p: [S; 3]) -> S {
        let mut n = S::constant(1.0);
        for l in &self.layers {
            if let Some(f) = l.index(p) {
                n = n * f;
            }
        }
        n
    }

    /// `intensity` where only `layers` (indices) may reach `p`: the same bits
    /// when the others' footprints do not hold it.
    pub fn intensity_among(&self, p: Vec3, layers: &[usize]) -> f64 {
        let mut n = 1.0;
        for &i in layers {
            if let Some(f) = self.layers[i].index(p.into()) {
                n *= f;
            }
        }
        self.background / n
    }

    /// The intensity robots see, `background / n`.
    pub fn intensity(&self, p: Vec3) -> f64 {
        self.background / self.index(p.into())
    }

    /// `intensity` at four points (a finite robot's sensors), bit for bit.
    pub fn intensity4(&self, p: [Vec3; 4]) -> [f64; 4] {
        let mut n = [1.0f64; 4];
        for l in &self.layers {
            l.index4_into(&p, &mut n);
        }
        let b = self.background;
        [b / n[0], b / n[1], b / n[2], b / n[3]]
    }

    /// The intensity and its exact gradient (µm⁻¹).
    pub fn intensity_grad(&self, p: Vec3) -> (f64, Vec3) {
        let x: [Dual3; 3] = std::array::from_fn(|i| {
            let mut d = [0.0; 3];
            d[i] = 1.0;
            Dual3::new(p[i], d)
        });
        let i = Dual3::constant(self.background) / self.index(x);
        (i.v, i.d.into())
    }

    /// Whether a point lies inside the box.
    pub fn contains(&self, p: Vec3) -> bool {
        (0..3).all(|i| p[i] >= self.extent_um[i][0] && p[i] <= self.extent_um[i][1])
    }
}
