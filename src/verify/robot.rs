//! Robot models: the right-hand sides `d(x, y, theta)/dt`.
//!
//! Both models use the state `[x, y, theta]` (µm, µm, rad). For the geodesic
//! limit this replaces the unit heading `chi = (cos th, sin th)`: with
//! `dchi/dt = theta' chi_perp`, the law `dchi/dt = -k [grad I - (grad I . chi) chi]`
//! is exactly `theta' = -k grad I . chi_perp`. Three states instead of four,
//! `|chi| = 1` cannot drift, the heading comes out unwrapped (total turned
//! angle for free), and both models share the simulation and event code.
//! (3D will need `chi` itself; that is a different model.)

use std::cell::Cell;

use super::scene::Scene;
use crate::resolve::program::Sensor;

thread_local! {
    /// The heading whose sine and cosine this thread computed last, and them.
    static LAST_SIN_COS: Cell<(u64, f64, f64)> = const { Cell::new((0, 0.0, 1.0)) };
}

/// `theta.sin_cos()`, the same numbers, remembered for the last heading asked on
/// this thread: a step bound at a step's start (`image_field::kink_bound`) asks for
/// the heading the right-hand side has just been evaluated at (the last stage,
/// FSAL), and `sin_cos` was a twentieth of an image robot's instructions.
pub fn heading_sin_cos(theta: f64) -> (f64, f64) {
    LAST_SIN_COS.with(|c| {
        let (k, s, co) = c.get();
        if k == theta.to_bits() {
            return (s, co);
        }
        let (s, co) = theta.sin_cos();
        c.set((theta.to_bits(), s, co));
        (s, co)
    })
}

/// Which way robots turn. Only `AwayFromLight` reproduces the theory (rays in
/// `n = 1/I`); `TowardLight` exists for the test that shows the other sign
/// makes robots flee a rally point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TurnSign {
    #[default]
    AwayFromLight,
    TowardLight,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// Two motors at `p +- half_width * (-sin th, cos th)` (left = CCW side = `+`).
    FiniteWidth { half_width: f64 },
    /// `half_width -> 0`: null geodesics of `ds^2 = I^2 dt^2 - dx^2`.
    Geodesic,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model {
    pub kind: Kind,
    /// Speed calibration, µm/s per unit intensity.
    pub k: f64,
    /// Minimum turning radius (µm): `|theta'| <= speed / rho_min`.
    pub rho_min: Option<f64>,
    /// Motor saturation: each motor sees `min(I, i_sat)`.
    pub i_sat: Option<f64>,
    pub turn_sign: TurnSign,
    /// Each motor's photovoltaic cell: a finite-width robot's motor sees the mean
    /// light over it (centred on the motor, turning with the robot). The geodesic
    /// model is the point-robot limit and ignores it.
    pub sensor: Option<Sensor>,
    /// Motor mismatch `(e, d)`: the left motor drives `1 + e/2` times, the right
    /// `1 - e/2` times what it sees, so `e > 0` veers right (clockwise) in uniform
    /// light at `theta' = -e k I / (2 d)`. A finite robot uses its own half-width;
    /// the geodesic model adds that turn with `d`. `None`: matched motors.
    pub turn_bias: Option<(f64, f64)>,
}

impl Model {
    pub fn finite(k: f64, half_width: f64) -> Self {
        Model {
            kind: Kind::FiniteWidth { half_width },
            k,
            rho_min: None,
            i_sat: None,
            turn_sign: TurnSign::AwayFromLight,
            sensor: None,
            turn_bias: None,
        }
    }

    pub fn geodesic(k: f64) -> Self {
        Model {
            kind: Kind::Geodesic,
            ..Model::finite(k, 0.0)
        }
    }

    pub fn with_rho_min(mut self, rho_min: f64) -> Self {
        self.rho_min = Some(rho_min);
        self
    }

    pub fn with_saturation(mut self, i_sat: f64) -> Self {
        self.i_sat = Some(i_sat);
        self
    }

    pub fn with_sensor(mut self, sensor: Sensor) -> Self {
        self.sensor = Some(sensor);
        self
    }

    pub fn with_turn_sign(mut self, s: TurnSign) -> Self {
        self.turn_sign = s;
        self
    }

    /// Half the motor separation; 0 for the geodesic (point) robot.
    pub fn half_width(&self) -> f64 {
        match self.kind {
            Kind::FiniteWidth { half_width } => half_width,
            Kind::Geodesic => 0.0,
        }
    }

    fn sat(&self, i: f64) -> f64 {
        self.i_sat.map_or(i, |s| i.min(s))
    }

    /// `(speed, theta')` before the turning-radius clamp.
    fn speed_turn<F: Scene + ?Sized>(&self, field: &F, s: &[f64; 3]) -> (f64, f64) {
        self.speed_turn_at(field, s, s[2].sin_cos())
    }

    /// [`Model::speed_turn`] with the heading's `(sin, cos)` given (the right-hand
    /// side needs them too: one `sin_cos` an evaluation, not two).
    fn speed_turn_at<F: Scene + ?Sized>(
        &self,
        field: &F,
        s: &[f64; 3],
        (sin, cos): (f64, f64),
    ) -> (f64, f64) {
        let perp = [-sin, cos];
        let (v, w) = match self.kind {
            Kind::FiniteWidth { half_width: d } => {
                let (il, ir) = match self.sensor {
                    None => field.intensity_pair([s[0], s[1]], [d * perp[0], d * perp[1]]),
                    // A saturated cell saturates as a whole: the clamp is on its mean.
                    Some(c) => {
                        let left = [s[0] + d * perp[0], s[1] + d * perp[1]];
                        let right = [s[0] - d * perp[0], s[1] - d * perp[1]];
                        (
                            field.patch_mean(left, c, s[2]),
                            field.patch_mean(right, c, s[2]),
                        )
                    }
                };
                let (mut il, mut ir) = (self.sat(il), self.sat(ir));
                if let Some((e, _)) = self.turn_bias {
                    (il, ir) = (il * (1.0 + 0.5 * e), ir * (1.0 - 0.5 * e));
                }
                (self.k * 0.5 * (il + ir), self.k * (ir - il) / (2.0 * d))
            }
            Kind::Geodesic => {
                let (i, g) = field.intensity_grad([s[0], s[1]]);
                let (v, w) = match self.i_sat {
                    // Saturated motor: no gradient seen.
                    Some(sat) if i > sat => (self.k * sat, 0.0),
                    _ => (self.k * i, -self.k * (g[0] * perp[0] + g[1] * perp[1])),
                };
                match self.turn_bias {
                    // The mismatch's turn, to first order in `e`, as a robot of half-width `d`.
                    Some((e, d)) => (v, w - e * v / (2.0 * d)),
                    None => (v, w),
                }
            }
        };
        let w = match self.turn_sign {
            TurnSign::AwayFromLight => w,
            TurnSign::TowardLight => -w,
        };
        (v, w)
    }

    /// Right-hand side `[x', y', theta']`.
    pub fn rhs<F: Scene + ?Sized>(&self, field: &F, s: &[f64; 3]) -> [f64; 3] {
        self.rhs_speed(field, s).0
    }

    /// [`Model::rhs`] and, where looking the speed up again would give the same
    /// number and leave the scene as it was, the speed: an event on the speed then
    /// reads it rather than looking the light up again. Point motors only: the
    /// geodesic robot's `speed` reads `intensity` and its `rhs` `intensity_grad`, and
    /// box sensors read the analytic field through its inverse maps' hints, which a
    /// second lookup moves (the later steps would change in their last bits); on a
    /// scene whose lookups move nothing ([`Scene::pure_lookups`], the image) they
    /// give the same number again.
    pub fn rhs_speed<F: Scene + ?Sized>(&self, field: &F, s: &[f64; 3]) -> ([f64; 3], Option<f64>) {
        let (sin, cos) = heading_sin_cos(s[2]);
        let (v, mut w) = self.speed_turn_at(field, s, (sin, cos));
        if let Some(rho) = self.rho_min {
            let wmax = v.abs() / rho;
            // NaN (no light where the robot is) must reach the integrator, which
            // then fails the robot: `clamp` would panic on it.
            w = if w.is_nan() || wmax.is_nan() {
                f64::NAN
            } else {
                w.clamp(-wmax, wmax)
            };
        }
        let same = matches!(self.kind, Kind::FiniteWidth { .. })
            && (self.sensor.is_none() || field.pure_lookups());
        ([v * cos, v * sin, w], same.then_some(v))
    }

    /// Forward speed `k (IL + IR)/2` (finite) or `k I` (geodesic), µm/s.
    pub fn speed<F: Scene + ?Sized>(&self, field: &F, s: &[f64; 3]) -> f64 {
        match self.kind {
            Kind::Geodesic => self.k * self.sat(field.intensity([s[0], s[1]])),
            Kind::FiniteWidth { .. } => self.speed_turn(field, s).0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::{LinearRamp, Uniform};
    use super::*;

    #[test]
    fn remembered_sines_are_sin_cos() {
        // The initial entry (heading 0), repeats, a new heading, back to an old one,
        // -0, NaN and huge headings: always `sin_cos`'s bits.
        for th in [0.0, 0.0, 1.3, 1.3, 0.0, -0.0, 1e300, f64::NAN, 2.5, 1.3] {
            let (a, b) = (heading_sin_cos(th), th.sin_cos());
            let same = |x: f64, y: f64| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan());
            assert!(same(a.0, b.0) && same(a.1, b.1), "{th}: {a:?} vs {b:?}");
        }
    }

    #[test]
    fn turns_away_from_light() {
        // Brighter to the north (+y), heading east: the left (CCW, north)
        // motor sees more light, so the robot turns right (clockwise).
        let f = LinearRamp {
            i0: 1.0,
            g: [0.0, 0.1],
        };
        for m in [Model::finite(2.0, 0.5), Model::geodesic(2.0)] {
            let d = m.rhs(&f, &[0.0, 0.0, 0.0]);
            assert!((d[0] - 2.0).abs() < 1e-12 && d[1].abs() < 1e-12);
            assert!((d[2] + 0.2).abs() < 1e-12, "{m:?}: {}", d[2]);
            let w = m
                .with_turn_sign(TurnSign::TowardLight)
                .rhs(&f, &[0.0, 0.0, 0.0])[2];
            assert!((w - 0.2).abs() < 1e-12);
        }
    }

    #[test]
    fn turning_radius_and_saturation() {
        let f = LinearRamp {
            i0: 1.0,
            g: [0.0, 0.1],
        };
        for m in [Model::finite(2.0, 0.5), Model::geodesic(2.0)] {
            let d = m.with_rho_min(20.0).rhs(&f, &[0.0, 0.0, 0.0]);
            // speed 2, so |theta'| <= 0.1 (unclamped 0.2)
            assert!((d[2] + 0.1).abs() < 1e-12);
            let d = m.with_saturation(0.8).rhs(&f, &[0.0, 3.0, 0.0]);
            assert!((d[0] - 1.6).abs() < 1e-12 && d[2] == 0.0, "{d:?}");
            assert!((m.with_saturation(0.8).speed(&f, &[0.0, 3.0, 0.0]) - 1.6).abs() < 1e-12);
        }
        let d =
            Model::finite(3.0, 1.0).rhs(&Uniform(2.0), &[1.0, 1.0, std::f64::consts::FRAC_PI_2]);
        assert!(d[0].abs() < 1e-12 && (d[1] - 6.0).abs() < 1e-12 && d[2] == 0.0);
    }
}
