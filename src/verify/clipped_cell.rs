//! A square photovoltaic cell that reaches beyond a region's walls.
//!
//! Beyond every region the projector shows `outside` light (white), so a motor's
//! drive is the cell's mean light: the part of the square inside the regions sees
//! the field, the rest sees `outside`. Reading the field at four fixed nodes would
//! make the drive jump as each node crosses a wall, and a robot near a wall would
//! slide along it on that jump (thousands of tiny steps). Here the square is cut by
//! the polygons exactly and integrated by an iterated Gauss rule, so the drive is
//! continuous in the robot's pose:
//!
//! - In the cell's frame (`a` along the heading, `b` across, both in `[-h, h]`) the
//!   `a` range is split at every polygon vertex inside the square and every
//!   crossing of a polygon side with the square's sides `b = +-h`. Between those
//!   breaks each cross-section `{a} x [-h, h]` meets the polygons in intervals whose
//!   ends are linear in `a`.
//! - Each slab gets the 2-point Gauss rule in `a`; at each node the inside intervals
//!   (even-odd crossings of the polygon sides, clipped to `[-h, h]`) get the 2-point
//!   rule in `b`, and the remaining length sees `outside`.
//!
//! The area inside is exact for straight walls; a field of degree 2 is averaged
//! exactly over the clipped part; a cell wholly inside (one slab, full intervals)
//! is the 2 x 2 Gauss–Legendre rule of [`super::scene::patch_nodes`]. The drive is
//! continuous as walls move through the cell, except when a polygon vertex enters
//! it (a slab splits in two): there it changes by the difference of two quadrature
//! errors of the smooth field, of order `s^4` times its fourth derivatives.

/// Half the spacing of the 2-point Gauss–Legendre nodes on `[-1, 1]`: `1/sqrt 3`.
const GAUSS: f64 = 0.577_350_269_189_625_8;

/// Mean over the square of side `side` centred on `p`, its sides along and across
/// `heading`, of the light `inside(q)` within the polygons and `outside` beyond
/// them. `inside` is only asked at points strictly within some polygon's
/// cross-section (the polygons must be simple and disjoint).
pub fn clipped_square_mean(
    polygons: &[&[[f64; 2]]],
    outside: f64,
    p: [f64; 2],
    side: f64,
    heading: f64,
    mut inside: impl FnMut([f64; 2]) -> f64,
) -> f64 {
    let h = 0.5 * side;
    let (sin, cos) = heading.sin_cos();
    let local = |v: [f64; 2]| {
        let (dx, dy) = (v[0] - p[0], v[1] - p[1]);
        [dx * cos + dy * sin, -dx * sin + dy * cos]
    };
    let world = |a: f64, b: f64| [p[0] + a * cos - b * sin, p[1] + a * sin + b * cos];
    let polys: Vec<Vec<[f64; 2]>> = polygons
        .iter()
        .map(|poly| poly.iter().map(|&v| local(v)).collect())
        .collect();

    // Breaks of the `a` range: where a cross-section's intervals stop being linear.
    let mut breaks = vec![-h, h];
    for poly in &polys {
        for (k, &v0) in poly.iter().enumerate() {
            let v1 = poly[(k + 1) % poly.len()];
            if v0[0].abs() < h && v0[1].abs() < h {
                breaks.push(v0[0]);
            }
            for edge_b in [-h, h] {
                if (v0[1] < edge_b) != (v1[1] < edge_b) {
                    let a = v0[0] + (edge_b - v0[1]) * (v1[0] - v0[0]) / (v1[1] - v0[1]);
                    if a.abs() < h {
                        breaks.push(a);
                    }
                }
            }
        }
    }
    breaks.sort_by(f64::total_cmp);

    let mut sum = 0.0;
    let mut crossings = Vec::new();
    for slab in breaks.windows(2) {
        let w = slab[1] - slab[0];
        if w <= 0.0 {
            continue;
        }
        let mid = 0.5 * (slab[0] + slab[1]);
        for a in [mid - 0.5 * w * GAUSS, mid + 0.5 * w * GAUSS] {
            let mut line = 0.0;
            let mut covered = 0.0;
            for poly in &polys {
                crossings.clear();
                for (k, &v0) in poly.iter().enumerate() {
                    let v1 = poly[(k + 1) % poly.len()];
                    if (v0[0] <= a) != (v1[0] <= a) {
                        crossings.push(v0[1] + (a - v0[0]) * (v1[1] - v0[1]) / (v1[0] - v0[0]));
                    }
                }
                crossings.sort_by(f64::total_cmp);
                for pair in crossings.chunks_exact(2) {
                    let (lo, hi) = (pair[0].max(-h), pair[1].min(h));
                    if hi <= lo {
                        continue;
                    }
                    let (len, c) = (hi - lo, 0.5 * (lo + hi));
                    let f = inside(world(a, c - 0.5 * len * GAUSS))
                        + inside(world(a, c + 0.5 * len * GAUSS));
                    line += 0.5 * len * f;
                    covered += len;
                }
            }
            let beyond = 2.0 * h - covered;
            if beyond > 0.0 {
                line += beyond * outside;
            }
            sum += 0.5 * w * line;
        }
    }
    sum / (4.0 * h * h)
}

/// Whether the square cell centred on `p` (side `side`) surely lies inside a
/// polygon: its centre is farther from the boundary than the half diagonal.
pub fn wholly_inside(signed_distance: f64, side: f64) -> bool {
    signed_distance > side * std::f64::consts::FRAC_1_SQRT_2 * (1.0 + 1e-9)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `subject` clipped by the convex `clip` (counter-clockwise), Sutherland–Hodgman:
    /// an independent construction of the cell's inside part (its area and
    /// centroid are right for a concave subject too).
    fn clip(subject: &[[f64; 2]], clip: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let mut out = subject.to_vec();
        for k in 0..clip.len() {
            let (c0, c1) = (clip[k], clip[(k + 1) % clip.len()]);
            let side =
                |q: [f64; 2]| (c1[0] - c0[0]) * (q[1] - c0[1]) - (c1[1] - c0[1]) * (q[0] - c0[0]);
            let input = std::mem::take(&mut out);
            for (j, &q) in input.iter().enumerate() {
                let prev = input[(j + input.len() - 1) % input.len()];
                let (sq, sp) = (side(q), side(prev));
                if (sq >= 0.0) != (sp >= 0.0) {
                    let t = sp / (sp - sq);
                    out.push([
                        prev[0] + t * (q[0] - prev[0]),
                        prev[1] + t * (q[1] - prev[1]),
                    ]);
                }
                if sq >= 0.0 {
                    out.push(q);
                }
            }
        }
        out
    }

    /// Area and centroid (shoelace).
    fn area_centroid(poly: &[[f64; 2]]) -> (f64, [f64; 2]) {
        let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
        for (k, &p) in poly.iter().enumerate() {
            let q = poly[(k + 1) % poly.len()];
            let x = p[0] * q[1] - q[0] * p[1];
            a += 0.5 * x;
            cx += (p[0] + q[0]) * x / 6.0;
            cy += (p[1] + q[1]) * x / 6.0;
        }
        (a, [cx / a, cy / a])
    }

    fn square(p: [f64; 2], side: f64, heading: f64) -> Vec<[f64; 2]> {
        let (s, c) = heading.sin_cos();
        let h = 0.5 * side;
        [[h, h], [-h, h], [-h, -h], [h, -h]]
            .iter()
            .map(|&[a, b]| [p[0] + a * c - b * s, p[1] + a * s + b * c])
            .collect()
    }

    /// The exact mean for a linear field: the inside part averages to the field at
    /// its centroid.
    fn exact_linear(
        poly: &[[f64; 2]],
        out: f64,
        p: [f64; 2],
        side: f64,
        heading: f64,
        f: impl Fn([f64; 2]) -> f64,
    ) -> f64 {
        let part = clip(poly, &square(p, side, heading));
        let (a, c) = if part.len() >= 3 {
            area_centroid(&part)
        } else {
            (0.0, p)
        };
        (a * if a > 0.0 { f(c) } else { 0.0 } + (side * side - a) * out) / (side * side)
    }

    const OUT: f64 = 1.0;
    fn ramp(q: [f64; 2]) -> f64 {
        0.4 + 2e-3 * q[0] - 1.5e-3 * q[1]
    }

    // A wide box whose top wall (y = 0) is straight, and an L whose reflex corner
    // is at the origin.
    const BOX: [[f64; 2]; 4] = [
        [-500.0, -500.0],
        [500.0, -500.0],
        [500.0, 0.0],
        [-500.0, 0.0],
    ];
    const ELL: [[f64; 2]; 6] = [
        [-500.0, -500.0],
        [500.0, -500.0],
        [500.0, 0.0],
        [0.0, 0.0],
        [0.0, 500.0],
        [-500.0, 500.0],
    ];

    #[test]
    fn a_linear_field_averages_to_the_clipped_part_s_exact_mean() {
        let mut worst: f64 = 0.0;
        for poly in [&BOX[..], &ELL[..]] {
            for heading in [0.0, 0.3, 1.0, 2.2, -0.7] {
                for k in 0..81 {
                    let p = [3.0 - 0.5 * k as f64 * 0.37, 30.0 - 0.75 * k as f64];
                    let m = clipped_square_mean(&[poly], OUT, p, 40.0, heading, ramp);
                    let e = exact_linear(poly, OUT, p, 40.0, heading, ramp);
                    worst = worst.max((m - e).abs());
                }
            }
        }
        assert!(worst < 1e-13, "worst {worst:e}");
    }

    #[test]
    fn a_cell_wholly_inside_is_the_four_node_rule() {
        // a quadratic field, where the 2 x 2 rule and the exact square mean differ
        // from the point value: the same rule must come out.
        let f = |q: [f64; 2]| 1.0 + 1e-4 * q[0] * q[0] + 3e-5 * q[0] * q[1];
        let (p, heading) = ([-100.0, -200.0], 0.4);
        let m = clipped_square_mean(&[&BOX[..]], OUT, p, 40.0, heading, f);
        let h = 20.0 / 3f64.sqrt();
        let (s, c) = f64::sin_cos(heading);
        let nodes: f64 = [[h, h], [-h, h], [-h, -h], [h, -h]]
            .iter()
            .map(|&[a, b]| f([p[0] + a * c - b * s, p[1] + a * s + b * c]))
            .sum();
        assert!((m - 0.25 * nodes).abs() < 1e-14, "{m} vs {}", 0.25 * nodes);
    }

    #[test]
    fn the_drive_is_continuous_as_the_cell_crosses_a_wall() {
        // The cell slides across the straight wall and across the L's corner in steps
        // of 0.01 um: the mean's slope is at most (w contrast / side^2 + |grad I|)
        // per um, w <= sqrt 2 side the cell's width across the motion, so any jump of the four-node kind (a quarter of the contrast, 0.15
        // here) shows. At the poses where a four-node rule jumps (a node on the
        // wall), poses 1e-6 um apart differ by at most that slope times 1e-6.
        let slope = 2f64.sqrt() * (OUT - 0.3) / 40.0 + 3e-3;
        let f = |q: [f64; 2]| 0.4 + 2e-3 * q[0] - 1.5e-3 * q[1] + 1e-6 * q[0] * q[1];
        let node = 20.0 / 3f64.sqrt();
        for poly in [&BOX[..], &ELL[..]] {
            for heading in [0.0, 0.25, 1.3] {
                let at = |y: f64| clipped_square_mean(&[poly], OUT, [7.0, y], 40.0, heading, f);
                let mut prev = at(-40.0);
                for k in 1..=8000 {
                    let y = -40.0 + 0.01 * k as f64;
                    let m = at(y);
                    assert!(
                        (m - prev).abs() <= slope * 0.01 * 1.01,
                        "jump {:e} at y = {y}",
                        m - prev
                    );
                    prev = m;
                }
                for y in [-node, node, -20.0, 20.0, 0.0] {
                    let d = (at(y + 1e-6) - at(y)).abs();
                    assert!(d <= slope * 1e-6 * 1.01, "jump {d:e} at y = {y}");
                }
            }
        }
        // And the check can fail: four nodes read on the wall jump there.
        let nodes = |y: f64| {
            let inside = |q: [f64; 2]| if q[1] < 0.0 { f(q) } else { OUT };
            [[node, node], [-node, node], [-node, -node], [node, -node]]
                .iter()
                .map(|&[a, b]| inside([7.0 + a, y + b]))
                .sum::<f64>()
                / 4.0
        };
        assert!((nodes(-node + 1e-6) - nodes(-node - 1e-6)).abs() > 0.1);
    }
}
