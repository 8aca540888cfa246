//! A run of step curves reduced to few drawing pieces: consecutive steps whose
//! control points all lie within a tolerance of one segment are drawn as that
//! segment (a cubic lies in the hull of its control points, so the whole curve is
//! within the tolerance of it); a step that bends more is kept as its cubic. Robots
//! record steps a few pixels long or less, and stroking each as a cubic is what a
//! picture's time would go to.

use super::step_curve::Cubic;

/// A drawing instruction, in the coordinates of the curves given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    Move([f64; 2]),
    Line([f64; 2]),
    Cubic([f64; 2], [f64; 2], [f64; 2]),
}

/// Points seen from an anchor: the directions a segment from the anchor may take
/// to pass within `tol` of all of them (between the unit vectors `lo` and `hi`,
/// counter-clockwise, never wider than a half-turn), and how far they reach.
#[derive(Clone, Copy)]
struct Cone {
    anchor: [f64; 2],
    /// `None` until a point farther than 0.9 `tol` is added.
    bounds: Option<([f64; 2], [f64; 2])>,
    /// A point was more than a quarter-turn off the cone: nothing fits.
    empty: bool,
    reach2: f64,
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl Cone {
    fn new(anchor: [f64; 2]) -> Cone {
        Cone {
            anchor,
            bounds: None,
            empty: false,
            reach2: 0.0,
        }
    }

    /// Narrow the cone to pass within 0.9 `tol` of `q`: the directions within
    /// `asin(0.9 tol / d)` of the direction to `q`, at distance `d`.
    fn add(&mut self, q: [f64; 2], tol: f64) {
        let v = [q[0] - self.anchor[0], q[1] - self.anchor[1]];
        let d2 = dot(v, v);
        self.reach2 = self.reach2.max(d2);
        let r = 0.9 * tol;
        if d2 <= r * r || self.empty {
            return;
        }
        let d = d2.sqrt();
        let (s, c) = (r / d, (1.0 - r * r / d2).sqrt());
        let w = [v[0] / d, v[1] / d];
        // `w` turned clockwise and counter-clockwise by the half-angle.
        let lo = [c * w[0] + s * w[1], c * w[1] - s * w[0]];
        let hi = [c * w[0] - s * w[1], c * w[1] + s * w[0]];
        match &mut self.bounds {
            None => self.bounds = Some((lo, hi)),
            Some((l, h)) => {
                // Directions are compared by cross products, valid within a half-turn.
                if dot(w, [l[0] + h[0], l[1] + h[1]]) <= 0.0 {
                    self.empty = true;
                    return;
                }
                if cross(*l, lo) > 0.0 {
                    *l = lo;
                }
                if cross(hi, *h) > 0.0 {
                    *h = hi;
                }
                if cross(*l, *h) < 0.0 {
                    self.empty = true;
                }
            }
        }
    }

    /// Whether the segment from the anchor to `e` passes within `tol` of every
    /// point added: its direction is inside the cone (each point is then within
    /// 0.9 `tol` of the ray) and no point reaches more than 0.4 `tol` past its end
    /// (so within `sqrt(0.81 + 0.16) tol` of the end itself).
    fn fits(&self, e: [f64; 2], tol: f64) -> bool {
        if self.empty {
            return false;
        }
        let v = [e[0] - self.anchor[0], e[1] - self.anchor[1]];
        let d = dot(v, v).sqrt();
        if self.reach2.sqrt() > d + 0.4 * tol {
            return false;
        }
        match self.bounds {
            None => true,
            // A direction inside: counter-clockwise of `lo` and clockwise of `hi`.
            Some((l, h)) => d > 0.0 && cross(l, v) >= 0.0 && cross(v, h) >= 0.0,
        }
    }
}

/// The pieces that draw `curves` (one per step, `None` for a break) to within `tol`.
pub fn pieces(curves: impl IntoIterator<Item = Option<Cubic>>, tol: f64) -> Vec<Piece> {
    let mut out = Vec::new();
    // The segment being grown: its cone from the anchor and its current end.
    let mut run: Option<(Cone, [f64; 2])> = None;
    let flush = |out: &mut Vec<Piece>, run: &mut Option<(Cone, [f64; 2])>| {
        if let Some((c, e)) = run.take()
            && e != c.anchor
        {
            out.push(Piece::Line(e));
        }
    };
    let mut open = false;
    for c in curves {
        let Some(c) = c else {
            flush(&mut out, &mut run);
            open = false;
            continue;
        };
        if !open {
            out.push(Piece::Move(c[0]));
            open = true;
        }
        let (mut cone, _) = run.unwrap_or((Cone::new(c[0]), c[0]));
        let mut grown = cone;
        for &q in &c[1..] {
            grown.add(q, tol);
        }
        if grown.fits(c[3], tol) {
            run = Some((grown, c[3]));
            continue;
        }
        // End the segment before this step and start again at its start.
        flush(&mut out, &mut run);
        cone = Cone::new(c[0]);
        for &q in &c[1..] {
            cone.add(q, tol);
        }
        if cone.fits(c[3], tol) {
            run = Some((cone, c[3]));
        } else {
            out.push(Piece::Cubic(c[1], c[2], c[3]));
        }
    }
    flush(&mut out, &mut run);
    out
}

#[cfg(test)]
mod tests {
    use super::super::step_curve::{self, point};
    use super::*;
    use crate::geometry::Pose;

    /// Distance from `p` to the segment `a`–`b`.
    fn to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
        let (vx, vy) = (b[0] - a[0], b[1] - a[1]);
        let l2 = vx * vx + vy * vy;
        let t = if l2 > 0.0 {
            (((p[0] - a[0]) * vx + (p[1] - a[1]) * vy) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p[0] - a[0] - t * vx).hypot(p[1] - a[1] - t * vy)
    }

    /// Every point of every curve is within `tol` of what the pieces draw.
    fn check(curves: &[Option<Cubic>], tol: f64) -> Vec<Piece> {
        let ps = pieces(curves.iter().copied(), tol);
        // The drawn outline as sampled polylines.
        let mut drawn: Vec<Vec<[f64; 2]>> = Vec::new();
        let mut at = [0.0; 2];
        for p in &ps {
            match *p {
                Piece::Move(a) => {
                    drawn.push(vec![a]);
                    at = a;
                }
                Piece::Line(b) => {
                    drawn.last_mut().unwrap().push(b);
                    at = b;
                }
                Piece::Cubic(b, c, d) => {
                    let cu = [at, b, c, d];
                    for k in 1..=64 {
                        drawn.last_mut().unwrap().push(point(&cu, k as f64 / 64.0));
                    }
                    at = d;
                }
            }
        }
        for c in curves.iter().flatten() {
            for k in 0..=32 {
                let q = point(c, k as f64 / 32.0);
                let d = drawn
                    .iter()
                    .flat_map(|l| l.windows(2).map(|w| to_segment(q, w[0], w[1])))
                    .fold(f64::INFINITY, f64::min);
                // Cubics kept as cubics are resampled at 64 points: 1e-3 slack.
                assert!(d <= tol + 1e-3, "{q:?} is {d} from the drawing");
            }
        }
        ps
    }

    fn spiral(n: usize, dt: f64) -> Vec<Pose> {
        // A tightening spiral: r = 100 - t, heading along the path.
        (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                let r = 100.0 - t;
                let (x, y) = (r * t.cos() / 10.0, r * t.sin() / 10.0);
                // Heading from the exact derivative.
                let (dx, dy) = (
                    (-t.cos() - r * t.sin()) / 10.0,
                    (-t.sin() + r * t.cos()) / 10.0,
                );
                Pose {
                    x: x * 10.0,
                    y: y * 10.0,
                    heading: dy.atan2(dx),
                }
            })
            .collect()
    }

    #[test]
    fn short_steps_merge_into_few_pieces_within_the_tolerance() {
        let poses = spiral(2000, 0.005);
        let curves: Vec<_> = step_curve::curves(poses).collect();
        let ps = check(&curves, 0.15);
        assert!(
            ps.len() < curves.len() / 4,
            "{} pieces for {} steps",
            ps.len(),
            curves.len()
        );
    }

    #[test]
    fn long_bent_steps_stay_cubics_and_breaks_move() {
        let mut poses = spiral(40, 0.3);
        poses.insert(
            20,
            Pose {
                x: f64::NAN,
                y: f64::NAN,
                heading: f64::NAN,
            },
        );
        let curves: Vec<_> = step_curve::curves(poses).collect();
        let ps = check(&curves, 0.15);
        assert_eq!(ps.iter().filter(|p| matches!(p, Piece::Move(_))).count(), 2);
        assert!(ps.iter().filter(|p| matches!(p, Piece::Cubic(..))).count() > 30);
    }
}
