//! Each recorded step of a robot drawn as the curve the robot drove, not the chord
//! between its ends: a cubic Bézier (a geometric Hermite curve) through the two
//! recorded positions, tangent there to the robot's headings, its velocity's
//! direction (a robot drives along its heading). The handles' length is the one
//! that makes the cubic a circular arc when the step turns at a constant rate
//! (`c / (3 cos²(φ/4))` for chord `c` and turn `φ`), so a step of steady curvature
//! is drawn to within 3e-4 of its radius at a quarter turn, and a straight step
//! stays straight. Chords cut inside every bend: in a corridor, across its walls.

use crate::geometry::Pose;

/// One step's cubic Bézier, control points in µm.
pub type Cubic = [[f64; 2]; 4];

/// The curve from `a` to `b`; `None` if either end is not a finite pose (a break
/// in a compacted path).
pub fn step(a: &Pose, b: &Pose) -> Option<Cubic> {
    step_with(a, a.heading.sin_cos(), b, b.heading.sin_cos())
}

/// [`step`] with each end's heading's `(sin, cos)` given.
fn step_with(a: &Pose, (sa, ca): (f64, f64), b: &Pose, (sb, cb): (f64, f64)) -> Option<Cubic> {
    let finite = |p: &Pose| p.x.is_finite() && p.y.is_finite() && p.heading.is_finite();
    if !finite(a) || !finite(b) {
        return None;
    }
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let chord = (dx * dx + dy * dy).sqrt();
    // The turn over the step is the angle between the end tangents (the short way
    // round); a step that turns more than two thirds of a half-turn is drawn with
    // the handles of that turn. cos²(φ/4) = (1 + cos(φ/2)) / 2 and
    // cos(φ/2) = sqrt((1 + cos φ) / 2), cos φ being the tangents' dot product.
    let cos_phi = (ca * cb + sa * sb).max(-0.5);
    let cos_half = (0.5 * (1.0 + cos_phi)).sqrt();
    let h = chord / (1.5 * (1.0 + cos_half));
    Some([
        [a.x, a.y],
        [a.x + h * ca, a.y + h * sa],
        [b.x - h * cb, b.y - h * sb],
        [b.x, b.y],
    ])
}

/// The point at parameter `t` in [0, 1].
pub fn point(c: &Cubic, t: f64) -> [f64; 2] {
    let s = 1.0 - t;
    let w = [s * s * s, 3.0 * s * s * t, 3.0 * s * t * t, t * t * t];
    let mut p = [0.0; 2];
    for (k, q) in c.iter().enumerate() {
        p[0] += w[k] * q[0];
        p[1] += w[k] * q[1];
    }
    p
}

/// The curves of consecutive poses: one per pair, `None` across a break.
pub fn curves<'a>(
    poses: impl IntoIterator<Item = Pose> + 'a,
) -> impl Iterator<Item = Option<Cubic>> + 'a {
    let mut prev: Option<(Pose, (f64, f64))> = None;
    poses.into_iter().filter_map(move |p| {
        let sc = p.heading.sin_cos();
        let out = prev.map(|(a, sa)| step_with(&a, sa, &p, sc));
        prev = Some((p, sc));
        out
    })
}

/// Poses with those closer than `min` to the last one kept left out, unless
/// the heading turned by more than 0.1 rad since (a robot turning on the spot
/// keeps its shape); the last pose before each break and the very last are kept.
pub fn thin(poses: impl IntoIterator<Item = Pose>, min: f64) -> impl Iterator<Item = Pose> {
    let mut poses = poses.into_iter().peekable();
    let mut kept: Option<Pose> = None;
    let min2 = min * min;
    std::iter::from_fn(move || {
        loop {
            let p = poses.next()?;
            let next_breaks = poses.peek().is_none_or(|n| !n.x.is_finite());
            let keep = match kept {
                Some(k) if k.x.is_finite() && p.x.is_finite() && !next_breaks => {
                    let (dx, dy) = (p.x - k.x, p.y - k.y);
                    dx * dx + dy * dy >= min2 || (p.heading - k.heading).abs() > 0.1
                }
                _ => true,
            };
            if keep {
                kept = Some(p);
                return Some(p);
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn on_circle(r: f64, a: f64) -> Pose {
        // Counter-clockwise round the origin: heading a + 90°.
        Pose {
            x: r * a.cos(),
            y: r * a.sin(),
            heading: a + PI / 2.0,
        }
    }

    #[test]
    fn a_steady_turn_is_drawn_on_its_circle_and_a_chord_is_not() {
        let r = 200.0;
        for deg in [5.0_f64, 30.0, 90.0] {
            let phi = deg.to_radians();
            let c = step(&on_circle(r, 0.0), &on_circle(r, phi)).unwrap();
            let worst = (0..=100)
                .map(|k| {
                    let p = point(&c, k as f64 / 100.0);
                    (p[0].hypot(p[1]) - r).abs()
                })
                .fold(0.0, f64::max);
            // The cubic's error on an arc of angle phi: about 2.7e-4 r at 90 deg,
            // falling as phi^6.
            let bound = 2.8e-4 * r * (phi / (PI / 2.0)).powi(6);
            assert!(worst <= bound, "{deg} deg: {worst} > {bound}");
            // The chord's sagitta, r (1 - cos(phi/2)), is far outside that.
            let sagitta = r * (1.0 - (phi / 2.0).cos());
            assert!(sagitta > 10.0 * bound.max(1e-9), "{deg} deg");
        }
    }

    #[test]
    fn straight_steps_stay_straight_and_breaks_break() {
        let a = Pose {
            x: 0.0,
            y: 0.0,
            heading: 0.3,
        };
        let b = Pose {
            x: 10.0 * 0.3_f64.cos(),
            y: 10.0 * 0.3_f64.sin(),
            heading: 0.3 + 2.0 * PI, // the same heading, unwrapped once
        };
        let c = step(&a, &b).unwrap();
        for k in 0..=10 {
            let p = point(&c, k as f64 / 10.0);
            // Distance from the line through a and b.
            let d = p[0] * 0.3_f64.sin() - p[1] * 0.3_f64.cos();
            assert!(d.abs() < 1e-12, "{d}");
        }
        let nan = Pose {
            x: f64::NAN,
            y: f64::NAN,
            heading: f64::NAN,
        };
        let got: Vec<_> = curves([a, b, nan, a, b]).map(|c| c.is_some()).collect();
        assert_eq!(got, [true, false, false, true]);
        // Thinning keeps the ends of each piece and the breaks.
        let near = Pose { x: 0.1, ..a };
        let turned = Pose {
            heading: 0.5,
            ..near
        };
        let kept: Vec<_> = thin([a, near, b, nan, a, near, turned, near], 1.0).collect();
        assert_eq!(kept.len(), 6, "{kept:?}");
        assert_eq!(kept[..2], [a, b]);
        assert!(kept[2].x.is_nan());
        assert_eq!(&kept[3..], [a, turned, near]);
    }
}
