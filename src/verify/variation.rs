//! One robot drawn from a population: the nominal robot and start, with each
//! varied quantity perturbed by a normal draw.
//!
//! Every draw takes the same seven standard normals in the same order, whatever is
//! varied, so a sample's draws do not move when a spread is changed (what
//! sensitivity and tolerance comparisons need), and a spread of 0 gives the
//! nominal value exactly (`x + 0 * z == x`): a sample of a population with no
//! variation and no noise is the nominal robot bit for bit.

use super::rng::Rng;
use super::robot::{Kind, Model};
use super::simulate::Pose;
use crate::resolve::program::Variation;

/// Factors of the positive quantities are clipped here: a normal draw with a
/// large spread can ask for a zero or negative speed, width or sensor.
pub const MIN_FACTOR: f64 = 0.1;

/// The standard normals of one sample, in draw order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Draw {
    pub speed: f64,
    pub width: f64,
    pub sensor: f64,
    pub heading: f64,
    pub x: f64,
    pub y: f64,
    pub turn_bias: f64,
}

impl Draw {
    pub fn new(rng: &mut Rng) -> Draw {
        Draw {
            speed: rng.normal(),
            width: rng.normal(),
            sensor: rng.normal(),
            heading: rng.normal(),
            x: rng.normal(),
            y: rng.normal(),
            turn_bias: rng.normal(),
        }
    }
}

/// The factor `1 + sigma z` of a positive quantity, clipped at [`MIN_FACTOR`].
pub(crate) fn factor(sigma: Option<f64>, z: f64) -> f64 {
    (1.0 + sigma.unwrap_or(0.0) * z).max(MIN_FACTOR)
}

/// The robot and start of one sample. `half_width_um` is half the field's robot
/// width: the geodesic (point) model turns from a motor mismatch as a robot of
/// that width would.
pub fn apply(
    v: &Variation,
    d: &Draw,
    nominal: &Model,
    start: Pose,
    half_width_um: f64,
) -> (Model, Pose) {
    let mut m = *nominal;
    m.k *= factor(v.speed, d.speed);
    let width = factor(v.width, d.width);
    if let Kind::FiniteWidth { half_width } = &mut m.kind {
        *half_width *= width;
    }
    if let Some(s) = &mut m.sensor {
        s.size_um *= factor(v.sensor, d.sensor);
    }
    let bias = v.turn_bias.unwrap_or(0.0) * d.turn_bias;
    if bias != 0.0 {
        m.turn_bias = Some((bias, half_width_um * width));
    }
    let start = Pose {
        x: start.x + v.start.unwrap_or(0.0) * d.x,
        y: start.y + v.start.unwrap_or(0.0) * d.y,
        heading: start.heading + v.heading.unwrap_or(0.0) * d.heading,
    };
    (m, start)
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::Uniform;
    use super::*;

    #[test]
    fn turn_bias_veers_right_at_the_stated_rate() {
        // Uniform I = 1.5, k = 2, half-width 10: e = 0.01 turns at -e k I / (2 d) = -0.0015 rad/s.
        let v = Variation {
            turn_bias: Some(0.01),
            ..Default::default()
        };
        let d = Draw {
            speed: 0.0,
            width: 0.0,
            sensor: 0.0,
            heading: 0.0,
            x: 0.0,
            y: 0.0,
            turn_bias: 1.0,
        };
        let start = Pose {
            x: 0.0,
            y: 0.0,
            heading: 0.3,
        };
        for m in [Model::finite(2.0, 10.0), Model::geodesic(2.0)] {
            let (b, s) = apply(&v, &d, &m, start, 10.0);
            assert_eq!(s, start);
            let r = b.rhs(&Uniform(1.5), &[0.0, 0.0, 0.3]);
            assert!((r[2] + 0.0015).abs() < 1e-15, "{m:?}: {}", r[2]);
            // the mean of the two motors is unchanged: speed k I
            assert!((r[0].hypot(r[1]) - 3.0).abs() < 1e-12);
        }
    }

    #[test]
    fn no_spread_is_the_nominal_robot_exactly_and_factors_stay_positive() {
        let mut rng = Rng::new(1);
        let nominal = Model::finite(2.0, 10.0);
        let start = Pose {
            x: 12.5,
            y: -3.0,
            heading: 1.0,
        };
        for _ in 0..100 {
            let d = Draw::new(&mut rng);
            let zero = Variation {
                speed: Some(0.0),
                heading: Some(0.0),
                ..Default::default()
            };
            assert_eq!(apply(&zero, &d, &nominal, start, 10.0), (nominal, start));
            assert_eq!(
                apply(&Variation::default(), &d, &nominal, start, 10.0),
                (nominal, start)
            );
        }
        // A spread of 100 %: a draw below -0.9 sd is clipped at 10 % of nominal.
        let wide = Variation {
            speed: Some(1.0),
            ..Default::default()
        };
        let d = Draw {
            speed: -3.0,
            ..Draw::new(&mut rng)
        };
        assert_eq!(
            apply(&wide, &d, &nominal, start, 10.0).0.k,
            2.0 * MIN_FACTOR
        );
        // sd 10 %, z = 1.5: 15 % faster
        let (m, _) = apply(
            &Variation {
                speed: Some(0.1),
                ..Default::default()
            },
            &Draw { speed: 1.5, ..d },
            &nominal,
            start,
            10.0,
        );
        assert!((m.k - 2.3).abs() < 1e-12);
    }
}
