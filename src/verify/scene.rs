//! The light field seen by robots, and analytic fields for tests and benchmarks.
//!
//! Lengths in µm. Intensity is dimensionless (projector units); a robot's
//! speed is `k * I`. Index `n = I_background / I`.

use std::cell::{Cell, RefCell};

use super::clipped_cell::{clipped_square_mean, wholly_inside};
use crate::place::{FieldModel, Hints, RegionModel};
use crate::resolve::program::{Sensor, SensorShape};

/// A static intensity field, as one robot senses it.
pub trait Scene {
    /// Show the field at time `t` (s) before the next lookups: a field that varies
    /// in time (`verify::timed`) moves its parts there. Static fields ignore it, so
    /// their robots compute exactly what they did before time existed.
    fn at_time(&self, _t: f64) {}
    fn intensity(&self, p: [f64; 2]) -> f64;
    /// Intensities at `c + o` and `c - o`: a robot's left and right motors.
    fn intensity_pair(&self, c: [f64; 2], o: [f64; 2]) -> (f64, f64) {
        (
            self.intensity([c[0] + o[0], c[1] + o[1]]),
            self.intensity([c[0] - o[0], c[1] - o[1]]),
        )
    }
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
    /// Mean intensity over a motor's photovoltaic cell centred on `p`, a square's
    /// sides along and across `heading`. By default a quadrature
    /// ([`patch_nodes`]); the image overrides it with exact box integrals, the
    /// analytic field with regions cuts a square cell at the walls
    /// ([`super::clipped_cell`]).
    fn patch_mean(&self, p: [f64; 2], sensor: Sensor, heading: f64) -> f64 {
        node_mean(|q| self.intensity(q), p, sensor, heading)
    }
    /// Whether every lookup since this was last asked (`Model::rhs_speed` asks
    /// after a right-hand side's) was a function of its arguments alone and left
    /// the scene as it was (no inverse-map hints that moved): asked again, it
    /// gives the same number, so a robot's speed need not be looked up twice.
    /// The image's always are; the table's when none fell back to the exact map.
    fn pure_lookups(&self) -> bool {
        false
    }
}

/// The four-node patch rule ([`patch_nodes`]) on the light `intensity`.
pub(crate) fn node_mean(
    intensity: impl FnMut([f64; 2]) -> f64,
    p: [f64; 2],
    sensor: Sensor,
    heading: f64,
) -> f64 {
    node_mean_turned(intensity, p, sensor, heading.sin_cos())
}

/// [`node_mean`] given the heading's `(sin, cos)` (the same bits).
pub(crate) fn node_mean_turned(
    mut intensity: impl FnMut([f64; 2]) -> f64,
    p: [f64; 2],
    sensor: Sensor,
    sin_cos: (f64, f64),
) -> f64 {
    let mut sum = 0.0;
    for q in patch_nodes_turned(p, sensor, sin_cos) {
        sum += intensity(q);
    }
    0.25 * sum
}

/// A motor's cell mean on the analytic field. A square cell that may reach beyond
/// a region's walls is cut there and sees `model.outside` beyond
/// ([`clipped_square_mean`]), so the drive stays continuous as the robot nears a
/// wall; any other cell is read at the four nodes.
pub fn field_patch_mean(
    model: &FieldModel,
    intensity: impl FnMut([f64; 2]) -> f64,
    p: [f64; 2],
    sensor: Sensor,
    heading: f64,
) -> f64 {
    let distance = |k: usize, p| crate::geometry::signed_distance(&model.regions[k].polygon, p);
    field_patch_mean_by(model, distance, intensity, p, sensor, heading)
}

/// [`field_patch_mean`] with region `k`'s signed distance at a point given by
/// `distance(k, p)` (the table's through its wall indices, the same bits).
pub(crate) fn field_patch_mean_by(
    model: &FieldModel,
    distance: impl Fn(usize, [f64; 2]) -> f64,
    mut intensity: impl FnMut([f64; 2]) -> f64,
    p: [f64; 2],
    sensor: Sensor,
    heading: f64,
) -> f64 {
    let near_wall = matches!(sensor.shape, SensorShape::Square)
        && !model.regions.is_empty()
        && !(0..model.regions.len()).any(|k| wholly_inside(distance(k, p), sensor.size_um));
    if !near_wall {
        return node_mean(intensity, p, sensor, heading);
    }
    let polygons: Vec<&[[f64; 2]]> = model.regions.iter().map(|r| r.polygon.as_slice()).collect();
    clipped_square_mean(
        &polygons,
        model.outside,
        p,
        sensor.size_um,
        heading,
        &mut intensity,
    )
}

/// The four equally weighted nodes of the patch quadrature, exact for every
/// polynomial of degree 3 (in each coordinate on the square, in total on the disk).
///
/// - Square of side `s`: the 2 x 2 Gauss–Legendre rule, nodes at
///   `(+-s/(2 sqrt 3), +-s/(2 sqrt 3))` in the robot's frame (along, across the
///   heading). Error of the mean: `s^4/4320 (d^4 I/du^4 + d^4 I/dv^4)` at some point
///   of the patch, plus higher terms; `x^2` averages exactly to `x0^2 + s^2/12`.
/// - Disk of diameter `s`: four nodes on the circle of radius `s/(2 sqrt 2)`, at
///   `heading + k 90 deg`: the angular trapezoid is exact for harmonics up to 3 and
///   the one radial node (in `r^2`) for `1, r^2`, so degree 3 in total is exact and
///   `r^2` averages to `r0^2 + s^2/8`; the first error is quartic (`r^4` averages to
///   `s^4/64` instead of `s^4/48`).
pub fn patch_nodes(p: [f64; 2], sensor: Sensor, heading: f64) -> [[f64; 2]; 4] {
    patch_nodes_turned(p, sensor, heading.sin_cos())
}

/// [`patch_nodes`] given the heading's `(sin, cos)`.
#[inline]
pub fn patch_nodes_turned(p: [f64; 2], sensor: Sensor, (sin, cos): (f64, f64)) -> [[f64; 2]; 4] {
    let (a, b) = match sensor.shape {
        // (along, across) offsets of the node in the first quadrant
        SensorShape::Square => {
            let h = sensor.size_um / (2.0 * 3f64.sqrt());
            (h, h)
        }
        SensorShape::Disk => (sensor.size_um / (2.0 * 2f64.sqrt()), 0.0),
    };
    // Rotating (a, b) by 0, 90, 180, 270 deg in the robot's frame gives the four
    // nodes of either rule.
    let mut out = [[0.0; 2]; 4];
    let mut o = [a, b];
    for node in &mut out {
        *node = [
            p[0] + o[0] * cos - o[1] * sin,
            p[1] + o[0] * sin + o[1] * cos,
        ];
        o = [-o[1], o[0]];
    }
    out
}

impl Scene for FieldModel {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        FieldModel::intensity(self, p)
    }

    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        FieldModel::intensity_grad(self, p)
    }

    fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        FieldModel::clearance(self, p)
    }

    fn inside(&self, p: [f64; 2]) -> Option<f64> {
        FieldModel::inside(self, p)
    }

    fn patch_mean(&self, p: [f64; 2], sensor: Sensor, heading: f64) -> f64 {
        field_patch_mean(self, |q| FieldModel::intensity(self, q), p, sensor, heading)
    }
}

/// A motor pair asked for (centre and offset) and the intensities found.
type LastPair = ([f64; 4], (f64, f64));

/// One robot's view of the analytic field: it carries its own starting points for
/// the regions' inverse maps, so a robot's path is the same whatever ran before it.
/// Its motors are placed from its mapped centre (`FieldModel::intensity_pair_near`),
/// and the last pair is kept: the stall event asks again where the step ended.
pub struct Tracked<'a> {
    model: &'a FieldModel,
    hints: RefCell<Hints>,
    last_pair: Cell<Option<LastPair>>,
}

impl<'a> Tracked<'a> {
    pub fn new(model: &'a FieldModel) -> Tracked<'a> {
        Tracked {
            model,
            hints: RefCell::new(Hints::default()),
            last_pair: Cell::new(None),
        }
    }
}

impl Scene for Tracked<'_> {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        self.model.intensity_near(p, &mut self.hints.borrow_mut())
    }

    fn intensity_pair(&self, c: [f64; 2], o: [f64; 2]) -> (f64, f64) {
        let key = [c[0], c[1], o[0], o[1]];
        if let Some((k, v)) = self.last_pair.get()
            && k == key
        {
            return v;
        }
        let v = self
            .model
            .intensity_pair_near(c, o, &mut self.hints.borrow_mut());
        self.last_pair.set(Some((key, v)));
        v
    }

    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.model
            .intensity_grad_near(p, &mut self.hints.borrow_mut())
    }

    fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        self.model.clearance(p)
    }

    fn inside(&self, p: [f64; 2]) -> Option<f64> {
        self.model.inside(p)
    }

    fn patch_mean(&self, p: [f64; 2], sensor: Sensor, heading: f64) -> f64 {
        field_patch_mean(self.model, |q| self.intensity(q), p, sensor, heading)
    }
}

/// A region's virtual domain as a field of its own: the behaviour before the map.
/// Used to check conformal invariance (a physical path mapped back is a virtual path).
pub struct Virtual<'a>(pub &'a RegionModel);

impl Scene for Virtual<'_> {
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
