//! 3D robot models: right-hand sides for the state `[p (3), chi (3), e (3)]`.
//!
//! The geodesic model is the paper's (supplement, "Extending Results to 3D"):
//! `dp/dt = k I chi`, `dchi/dt = -k [grad I - (grad I . chi) chi]`. We integrate
//! `chi` as a free 3-vector and evaluate the right-hand side on `chi / |chi|`:
//! then `dchi/dt` is perpendicular to `chi`, so the exact flow keeps `|chi|`,
//! and whatever the integrator's rounding does to `|chi|` never reaches the
//! trajectory (the right-hand side depends on the direction only). No projection
//! step interrupts Dormand–Prince's error control or dense output.
//!
//! The finite model is our extension, not the paper's: four sensors at
//! `p ± delta e1`, `p ± delta e2`, with `e1, e2` body axes perpendicular to `chi`;
//! the robot moves at `k` times their mean light and turns by their central
//! differences, `dchi/dt = -k sum_a (I(p + delta e_a) - I(p - delta e_a)) / (2 delta) e_a`.
//! The body axis `e1` (the state's last three components) is carried by
//! parallel transport, `de1/dt = -(e1 . dchi/dt) chi`, so the body does not roll.
//! Its turning differs from the geodesic's by O(delta²) (the central difference's
//! error), which `tests/physics3d.rs` measures. `delta` is half the robot's width,
//! as the 2D finite model's motors are.

use super::scene::{Reads3, Scene3};
use crate::resolve::volume::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind3 {
    Geodesic,
    /// Sensors at `± delta` (µm) along two body axes.
    Finite {
        delta: f64,
    },
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model3 {
    pub kind: Kind3,
    /// Speed calibration, µm/s per unit intensity.
    pub k: f64,
    /// A sampled robot's motor mismatch `(e, d)` (`vary turn bias`): it veers
    /// towards `-e1` at `e k I / (2 d)` (`d` half its width), so a robot started
    /// level turns clockwise seen from +z, as a field's robot veers right.
    pub turn_bias: Option<(f64, f64)>,
}

/// A unit vector perpendicular to `chi` (unit): the start of the body axis `e1`.
#[inline]
pub fn perpendicular(chi: Vec3) -> Vec3 {
    let seed = if chi.z.abs() < 0.9 {
        Vec3::z()
    } else {
        Vec3::x()
    };
    seed.cross(&chi).normalize()
}

/// `e` made perpendicular to the unit `c`, unit: the body axis `e1`.
#[inline]
pub fn across(e: Vec3, c: Vec3) -> Vec3 {
    (e - c * e.dot(&c)).normalize()
}

/// The position, heading and body axis of a state `[p, chi, e1]`.
#[inline]
pub fn parts(y: &[f64; 9]) -> (Vec3, Vec3, Vec3) {
    (
        Vec3::new(y[0], y[1], y[2]),
        Vec3::new(y[3], y[4], y[5]),
        Vec3::new(y[6], y[7], y[8]),
    )
}

impl Model3 {
    pub fn geodesic(k: f64) -> Model3 {
        Model3 {
            kind: Kind3::Geodesic,
            k,
            turn_bias: None,
        }
    }

    pub fn finite(k: f64, delta: f64) -> Model3 {
        Model3 {
            kind: Kind3::Finite { delta },
            k,
            turn_bias: None,
        }
    }

    /// The state of a robot at `p` heading `chi` (unit).
    pub fn state(p: Vec3, chi: Vec3) -> [f64; 9] {
        let e = perpendicular(chi);
        [p[0], p[1], p[2], chi[0], chi[1], chi[2], e[0], e[1], e[2]]
    }

    /// `(speed, dchi/dt)` at position `p` with unit heading `c` and body axis `e`.
    fn drive<R: Reads3>(&self, f: &mut R, p: Vec3, c: Vec3, e: Vec3) -> (f64, Vec3) {
        match self.kind {
            Kind3::Geodesic => {
                let (i, g) = f.intensity_grad(p);
                (self.k * i, (g - c * g.dot(&c)) * -self.k)
            }
            Kind3::Finite { delta } => {
                // Body axes: `e` made perpendicular to `c`, and `c x e`.
                let e1 = across(e, c);
                let e2 = c.cross(&e1);
                let at = |a: Vec3, s: f64| p + a * (s * delta);
                let [a1, b1, a2, b2] =
                    f.intensity4([at(e1, 1.0), at(e1, -1.0), at(e2, 1.0), at(e2, -1.0)]);
                let (d1, d2) = ((a1 - b1) / (2.0 * delta), (a2 - b2) / (2.0 * delta));
                (
                    self.k * 0.25 * (a1 + b1 + a2 + b2),
                    (e1 * d1 + e2 * d2) * -self.k,
                )
            }
        }
    }

    /// Right-hand side of `[p, chi, e1]`.
    pub fn rhs<S: Scene3 + ?Sized>(&self, f: &S, y: &[f64; 9]) -> [f64; 9] {
        self.rhs_reading(&mut &*f, y)
    }

    /// [`Model3::rhs`] reading through `f` (a robot's own reader of the slices).
    pub fn rhs_reading<R: Reads3>(&self, f: &mut R, y: &[f64; 9]) -> [f64; 9] {
        let (p, c, e) = parts(y);
        let c = c.normalize();
        let (v, mut dc) = self.drive(f, p, c, e);
        if let Some((bias, d)) = self.turn_bias {
            dc -= across(e, c) * (bias * v / (2.0 * d));
        }
        // Parallel transport of the body axis along the turning heading.
        let de = e.dot(&dc);
        [
            v * c[0],
            v * c[1],
            v * c[2],
            dc[0],
            dc[1],
            dc[2],
            -de * c[0],
            -de * c[1],
            -de * c[2],
        ]
    }
}
