//! A volume's robot populations: a field's draws (`verify::variation`) with the
//! third dimension added, and rotational diffusion on the sphere.
//!
//! A sample draws the field's seven standard normals (`Draw`, in their order),
//! then two more: the start's z and the heading's tilt. So a spread of 0 gives
//! the nominal value exactly, and changing one spread moves no other draw.
//!
//! The heading of a volume's robot is a unit vector: a `vary heading SD` turns it
//! along a great circle by the tangent vector `SD (z_h e1 + z_t e2)`, with `e1`
//! the start's body axis (for a level start the direction of increasing azimuth,
//! so `z_h` turns it as a field's heading spread does) and `e2 = chi × e1` (up,
//! for a level start). Rotational noise is the same turn by a kick of
//! `N(0, 2 D_r h)` on each tangent axis: a geodesic random walk, whose heading
//! does Brownian motion on the sphere, `<chi(t) . chi(0)> = exp(-2 D_r t)` (to a
//! relative `sigma² / 6` of the exponent, `sigma <= 0.05` the kick's standard
//! deviation; docs/physics.md, "Volumes").

use super::robot::{Kind3, Model3, across, parts, perpendicular};
use crate::resolve::program::Variation;
use crate::resolve::volume::{Start3, Vec3};
use crate::verify::rng::Rng;
use crate::verify::variation::{Draw, factor};

/// The standard normals of one sample in a volume, in draw order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Draw3 {
    /// A field's seven (its `x`, `y` are the start's x and y).
    pub plane: Draw,
    /// The start's z.
    pub z: f64,
    /// The heading's tilt (along `e2`).
    pub tilt: f64,
}

impl Draw3 {
    pub fn new(rng: &mut Rng) -> Draw3 {
        let plane = Draw::new(rng);
        Draw3 {
            plane,
            z: rng.normal(),
            tilt: rng.normal(),
        }
    }
}

/// Rotate `v` about the unit axis `k` by `angle` (Rodrigues).
fn rotate(v: Vec3, k: Vec3, angle: f64) -> Vec3 {
    let (s, c) = angle.sin_cos();
    v * c + k.cross(&v) * s + k * k.dot(&v) * (1.0 - c)
}

/// Turn the unit heading `c` along the great circle of the tangent vector
/// `a e1 + b e2` (`e1`, `e2` orthonormal, perpendicular to `c`) by its length;
/// `carry` (a vector perpendicular to `c`, the body axis) turns with it. A turn
/// of zero returns both unchanged, to the bit.
pub fn turn(c: Vec3, e1: Vec3, e2: Vec3, a: f64, b: f64, carry: Vec3) -> (Vec3, Vec3) {
    let angle = a.hypot(b);
    if angle == 0.0 {
        return (c, carry);
    }
    let u = (e1 * a + e2 * b) / angle;
    let axis = c.cross(&u).normalize();
    (
        rotate(c, axis, angle).normalize(),
        rotate(carry, axis, angle),
    )
}

/// The robot and start of one sample. `half_width_um` is half the volume's robot
/// width: the geodesic (point) model turns from a motor mismatch as a robot of
/// that width would.
pub fn apply3(
    v: &Variation,
    d: &Draw3,
    nominal: &Model3,
    start: Start3,
    half_width_um: f64,
) -> (Model3, Start3) {
    let mut m = *nominal;
    m.k *= factor(v.speed, d.plane.speed);
    let width = factor(v.width, d.plane.width);
    if let Kind3::Finite { delta } = &mut m.kind {
        *delta *= width;
    }
    let bias = v.turn_bias.unwrap_or(0.0) * d.plane.turn_bias;
    if bias != 0.0 {
        m.turn_bias = Some((bias, half_width_um * width));
    }
    let s = v.start.unwrap_or(0.0);
    let p = start.pos;
    let pos = p + Vec3::new(d.plane.x, d.plane.y, d.z) * s;
    let h = v.heading.unwrap_or(0.0);
    let heading = if h * d.plane.heading == 0.0 && h * d.tilt == 0.0 {
        start.heading
    } else {
        let c = start.heading.normalize();
        let e1 = perpendicular(c);
        turn(c, e1, c.cross(&e1), h * d.plane.heading, h * d.tilt, e1).0
    };
    (m, Start3 { pos, heading })
}

/// One kick of a volume robot's state `[p, chi, e1]` (`noise::integrate_with`):
/// the heading turned on the sphere by `N(0, sr²)` along each of the body axes
/// `e1`, `chi × e1` (the body axis turning with it, so it stays perpendicular),
/// then each coordinate moved by `N(0, sp²)`.
pub fn kick3(y: &mut [f64; 9], sr: f64, sp: f64, rng: &mut Rng) {
    let (a, b) = (sr * rng.normal(), sr * rng.normal());
    let (_, c, e) = parts(y);
    let c = c.normalize();
    let e1 = across(e, c);
    let (c, e1) = turn(c, e1, c.cross(&e1), a, b, e1);
    if a != 0.0 || b != 0.0 {
        y[3..6].copy_from_slice(c.as_slice());
        y[6..9].copy_from_slice(e1.as_slice());
    }
    for q in y.iter_mut().take(3) {
        *q += sp * rng.normal();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::resolve::volume::Start3;
    use crate::verify::rng::derive;

    const START: Start3 = Start3 {
        pos: Vec3::new(10.0, -20.0, 5.0),
        heading: Vec3::new(0.6, 0.0, 0.8),
    };

    #[test]
    fn no_spread_is_the_nominal_robot_exactly() {
        let mut rng = Rng::new(3);
        let m = Model3::finite(2.0, 10.0);
        for _ in 0..200 {
            let d = Draw3::new(&mut rng);
            let zero = Variation {
                speed: Some(0.0),
                heading: Some(0.0),
                start: Some(0.0),
                ..Default::default()
            };
            assert_eq!(apply3(&zero, &d, &m, START, 10.0), (m, START));
            assert_eq!(
                apply3(&Variation::default(), &d, &m, START, 10.0),
                (m, START)
            );
        }
    }

    #[test]
    fn spreads_are_honoured_on_every_axis() {
        // n = 20000 draws: relative standard errors of a standard deviation
        // sqrt(1 / (2 n)) = 0.5 %, of the turned angle's mean square (SD² times a
        // chi-squared of 2 dof) 1 / sqrt(n) = 0.7 %, of the tilt's moment
        // sqrt(2 / n) = 1 %; bounds of 3 % (3 to 6 standard errors), so a spread
        // 5 % off fails each.
        let v = Variation {
            speed: Some(0.1),
            width: Some(0.2),
            heading: Some(0.05),
            start: Some(30.0),
            ..Default::default()
        };
        let nominal = Model3::finite(2.0, 10.0);
        let n = 20_000;
        let (mut k2, mut w2, mut p2, mut a2) = (0.0, 0.0, Vec3::zeros(), 0.0);
        let mut tilt = 0.0;
        for i in 0..n {
            let mut rng = Rng::new(derive(11, &[i]));
            let d = Draw3::new(&mut rng);
            let (m, s) = apply3(&v, &d, &nominal, START, 10.0);
            k2 += (m.k / 2.0 - 1.0).powi(2);
            let Kind3::Finite { delta } = m.kind else {
                unreachable!()
            };
            w2 += (delta / 10.0 - 1.0).powi(2);
            p2 += (s.pos - START.pos).map(|c| c * c);
            assert!((s.heading.norm_squared() - 1.0).abs() < 1e-15);
            let angle = s
                .heading
                .cross(&START.heading)
                .norm()
                .atan2(s.heading.dot(&START.heading));
            a2 += angle * angle;
            // The tilt draw moves the heading along e2 = chi x e1 (up, here).
            let e1 = perpendicular(START.heading);
            let e2 = START.heading.cross(&e1);
            tilt += s.heading.dot(&e2) * d.tilt;
        }
        let n = n as f64;
        let close = |got: f64, want: f64| (got / want - 1.0).abs() < 0.03;
        assert!(close((k2 / n).sqrt(), 0.1), "speed {}", (k2 / n).sqrt());
        assert!(close((w2 / n).sqrt(), 0.2), "width {}", (w2 / n).sqrt());
        for (j, p) in p2.iter().enumerate() {
            assert!(
                close((p / n).sqrt(), 30.0),
                "start axis {j}: {}",
                (p / n).sqrt()
            );
        }
        // The angle turned is |(z_h, z_t)| SD: its mean square 2 SD².
        assert!(close(a2 / n, 2.0 * 0.05 * 0.05), "heading {}", a2 / n);
        // E[sin(angle) (z_t / |z|) z_t] ~ SD E[z_t²] = SD.
        assert!(close(tilt / n, 0.05), "tilt {}", tilt / n);
    }

    #[test]
    fn a_kick_keeps_the_frame_orthonormal() {
        let mut rng = Rng::new(9);
        let mut y = Model3::state(Vec3::zeros(), Vec3::new(1.0, 2.0, -0.5).normalize());
        for _ in 0..10_000 {
            kick3(&mut y, 0.05, 0.0, &mut rng);
        }
        let (_, c, e) = parts(&y);
        assert!((c.norm_squared() - 1.0).abs() < 1e-12);
        assert!((e.norm_squared() - 1.0).abs() < 1e-12);
        assert!(c.dot(&e).abs() < 1e-12);
        assert_eq!([y[0], y[1], y[2]], [0.0; 3]);
    }
}
