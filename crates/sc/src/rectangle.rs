//! Rectangle map: virtual domain 0 < Re u < L, 0 < Im u < 1.
//!
//! The SC formula. Reflecting the rectangle in its sides tiles the plane, so
//! f' extends with singularities at the orbit of every prevertex under the
//! reflection group. Modulo the period 2i (which sinh(pi t/2) carries itself,
//! up to sign) the orbit of u_k is {q + 2 L m : q in Q_k, m in Z} with
//! Q_k = {u_k, -conj u_k} on the bottom/top sides, {u_k, conj u_k} on the
//! vertical sides and {u_k} at a corner. Then
//!   f'(u) = C prod_k prod_{p in orbit(u_k)} sinh(pi (u - p)/2)^gamma_k,
//! gamma_k = alpha_k - 1, or 2 alpha_k - 1 at a corner (whose own angle is
//! pi/2). Each factor has constant argument on Im u = 0 and Im u = 1 and the
//! orbit is symmetric about Re u = 0; symmetry about Re u = L holds up to a
//! factor exp(-pi u |Q_k| gamma_k) per prevertex, and sum_k |Q_k| gamma_k =
//! 2 sum (alpha - 1) + 4 = 0. So a truncation symmetric about Re u = 0 (|m| <= M,
//! and -M-1 <= m <= M for orbits at odd multiples of L) is exact to
//! exp(-pi (2 L M - L)) (we take 2 L M - L >= 14). Images farther than 12
//! from the rectangle are exactly linear in log (to 4e-17) and are folded
//! into exp(lin u); the others are kept as sinh factors.
//!
//! The parameter problem is solved through the polygon's strip map g (ends
//! at corners 0 and 2, prevertices w_k). The rectangle's own strip map h
//! (ends at its corners 0 and L + i, prevertices at g's prevertices of
//! corners 1 and 3) is then explicit: its side ratio gives L, and the
//! rectangle prevertices are u_k = h(w_k), since f = g o h^-1.

use num_complex::Complex64 as C;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

use super::error::{PolygonError, ScError};
use super::forward::Forward;
use super::integrand::{Image, Integrand, Node, Shape, Side};
use super::options::Options;
use super::polygon::{Polygon, validate_polygon};
use super::solve::{SolveReport, Watch};
use super::strip::{Layout, side_nodes, solve_strip, strip_integrand};

pub fn check_corners(poly: &Polygon, corners: [usize; 4]) -> Result<(), ScError> {
    let n = poly.len();
    if corners.iter().any(|&c| c >= n) {
        return Err(PolygonError::BadCorners {
            corners,
            reason: "index out of range",
        }
        .into());
    }
    for i in 0..4 {
        for j in i + 1..4 {
            if corners[i] == corners[j] {
                return Err(PolygonError::BadCorners {
                    corners,
                    reason: "repeated corner",
                }
                .into());
            }
        }
    }
    // Cyclic order: the offsets from corners[0] must increase.
    let off: Vec<usize> = corners.iter().map(|&c| (c + n - corners[0]) % n).collect();
    if !(off[1] < off[2] && off[2] < off[3]) {
        return Err(PolygonError::BadCorners {
            corners,
            reason: "corners not in cyclic order",
        }
        .into());
    }
    Ok(())
}

/// Internal (CCW) corner indices going to 0, L, L + i, i. For clockwise input
/// the user's corners 1 and 3 swap roles (conformal maps keep orientation).
pub fn internal_corners(poly: &Polygon, corners: [usize; 4]) -> [usize; 4] {
    let c = corners.map(|u| poly.internal_index(u));
    if poly.reversed {
        [c[0], c[3], c[2], c[1]]
    } else {
        c
    }
}

pub struct RectData {
    pub integrand: Integrand,
    pub logc: C,
    pub report: SolveReport,
    /// Internal coordinates a u + b of the user's rectangle, when rotated.
    pub to_int: Option<(C, C)>,
}

/// Install rectangle prevertices u (internal vertex order), their sides and
/// corner flags; builds the image list.
fn set_rect(ig: &mut Integrand, u: Vec<C>, corner: &[bool], side: Vec<Side>, len: f64) {
    let n = u.len();
    let mut dif = vec![C::new(0.0, 0.0); n * n];
    for i in 0..n {
        for j in 0..n {
            dif[i * n + j] = u[i] - u[j];
        }
    }
    ig.set_prevertices(u, dif);
    ig.phi = (0..n)
        .map(|k| {
            let w = ig.w[k];
            if corner[k] {
                let a = match (w.re > 0.5 * len, w.im > 0.5) {
                    (false, false) => -FRAC_PI_4,
                    (true, false) => -3.0 * FRAC_PI_4,
                    (true, true) => 3.0 * FRAC_PI_4,
                    (false, true) => FRAC_PI_4,
                };
                C::from_polar(1.0, a)
            } else {
                match side[k] {
                    Side::Bottom => C::new(0.0, -1.0),
                    Side::Top => C::new(0.0, 1.0),
                    Side::Left => C::new(1.0, 0.0),
                    Side::Right => C::new(-1.0, 0.0),
                }
            }
        })
        .collect();
    let mm = ((14.0 / len + 1.0) * 0.5).ceil().max(1.0) as i64;
    let far = 12.0;
    let mut images = Vec::new();
    let mut lin = 0.0;
    for j in 0..n {
        let w = ig.w[j];
        let qs: Vec<C> = if corner[j] {
            vec![w]
        } else if matches!(side[j], Side::Bottom | Side::Top) {
            vec![w, -w.conj()]
        } else {
            vec![w, w.conj()]
        };
        // The truncated orbit must be symmetric about Re u = 0: orbits at
        // odd multiples of L (right side, corners L and L + i) take one
        // more image on the left.
        let m0 = if qs.len() == 1 || !matches!(side[j], Side::Bottom | Side::Top) {
            if w.re > 0.5 * len { -mm - 1 } else { -mm }
        } else {
            -mm
        };
        for (qi, &q) in qs.iter().enumerate() {
            for m in m0..=mm {
                if qi == 0 && m == 0 {
                    continue;
                }
                let p = q + C::new(2.0 * len * m as f64, 0.0);
                if p.re < -far {
                    lin += ig.beta[j] * FRAC_PI_2;
                } else if p.re > len + far {
                    lin -= ig.beta[j] * FRAC_PI_2;
                } else {
                    let s = if p.im == 0.0 {
                        Side::Bottom
                    } else if p.im == 1.0 {
                        Side::Top
                    } else if p.re <= 0.5 * len {
                        Side::Left
                    } else {
                        Side::Right
                    };
                    images.push(Image {
                        p,
                        owner: j,
                        side: s,
                    });
                }
            }
        }
    }
    let ni = images.len();
    let mut img_dif = vec![C::new(0.0, 0.0); n * ni];
    for b in 0..n {
        for (i, im) in images.iter().enumerate() {
            img_dif[b * ni + i] = ig.w[b] - im.p;
            ig.rho[b] = ig.rho[b].min(img_dif[b * ni + i].norm());
        }
        ig.rho[b] = ig.rho[b].min(2.0);
    }
    ig.side = side;
    ig.images = images;
    ig.img_dif = img_dif;
    ig.lin = lin;
    ig.left = 0.0;
    ig.right = len;
}

pub fn solve_rect(
    poly: &Polygon,
    ic: [usize; 4],
    tol: f64,
    watch: &mut Watch,
) -> Result<RectData, ScError> {
    let n = poly.len();
    let s = solve_strip(poly, ic[0], ic[2], tol, watch)?;
    let sw = &s.integrand.w;
    let pos = |v: usize| s.pv_vertex.iter().position(|&x| x == v).unwrap();
    let (a, b) = (sw[pos(ic[1])].re, sw[pos(ic[3])].re);
    let d = b - a;
    let nq = ((-tol.log10()).ceil() as usize).max(4) + 1;
    // The rectangle's own strip map h: prevertices 0 (corner 1) and d + i
    // (corner 3); all angles pi/2, so the unit square serves for the angles.
    let sq = validate_polygon(&[
        C::new(0.0, 0.0),
        C::new(1.0, 0.0),
        C::new(1.0, 1.0),
        C::new(0.0, 1.0),
    ])?;
    let lay = Layout::new(4, 0, 2);
    let mut ih = strip_integrand(&sq, &lay, nq);
    let hw = vec![C::new(0.0, 0.0), C::new(d, 1.0)];
    let hdif = vec![
        C::new(0.0, 0.0),
        C::new(-d, -1.0),
        C::new(d, 1.0),
        C::new(0.0, 0.0),
    ];
    ih.set_prevertices(hw, hdif);
    let mut nodes: Vec<Node> = Vec::new();
    side_nodes(&ih, &lay, 0, &mut nodes);
    let i0 = ih.sum(&nodes, C::new(0.0, 0.0));
    side_nodes(&ih, &lay, 1, &mut nodes);
    let i1 = ih.sum(&nodes, C::new(0.0, 0.0));
    let len = (i0 / i1).norm();
    let hlogc = (C::new(0.0, 1.0) / i1).ln();
    let rect = validate_polygon(&[
        C::new(0.0, 0.0),
        C::new(len, 0.0),
        C::new(len, 1.0),
        C::new(0.0, 1.0),
    ])?;
    // h's prevertices are the vertices 1 and 3 of `rect`, its ends 0 and 2.
    let h_pv = [1, 3].map(|v| rect.vertices[v]).to_vec();
    let h_ends = [rect.vertices[0], rect.vertices[2]];
    let mut h = Forward::new(ih, hlogc, h_pv, h_ends);
    h.build_evaluator(&Options::default());
    // Rectangle prevertices in internal vertex order.
    let mut u = vec![C::new(0.0, 0.0); n];
    let mut corner = vec![false; n];
    let mut side = vec![Side::Bottom; n];
    let cpos = [
        C::new(0.0, 0.0),
        C::new(len, 0.0),
        C::new(len, 1.0),
        C::new(0.0, 1.0),
    ];
    let csides = [Side::Bottom, Side::Bottom, Side::Top, Side::Top];
    for v in 0..n {
        if let Some(c) = ic.iter().position(|&x| x == v) {
            u[v] = cpos[c];
            corner[v] = true;
            side[v] = csides[c];
            continue;
        }
        let i = pos(v);
        let w = sw[i];
        let hv = h.eval(w - a);
        let top = s.integrand.top[i];
        (u[v], side[v]) = match (top, w.re < if top { b } else { a }) {
            (false, true) => (C::new(hv.re.clamp(0.0, len), 0.0), Side::Bottom),
            (false, false) => (C::new(len, hv.im.clamp(0.0, 1.0)), Side::Right),
            (true, false) => (C::new(hv.re.clamp(0.0, len), 1.0), Side::Top),
            (true, true) => (C::new(0.0, hv.im.clamp(0.0, 1.0)), Side::Left),
        };
    }
    let gamma: Vec<f64> = (0..n)
        .map(|v| {
            if corner[v] {
                2.0 * poly.alpha[v] - 1.0
            } else {
                poly.alpha[v] - 1.0
            }
        })
        .collect();
    // A rectangle with L < 1 would need ~1/L reflection images per
    // prevertex: work in the rotated rectangle u' = -i (u - L) / L of length
    // 1/L instead (user corners 1, 2, 3, 0 at 0, 1/L, 1/L + i, i).
    let (len, to_int) = if len < 1.0 {
        let a = C::new(0.0, -1.0 / len);
        let b = C::new(0.0, 1.0);
        let l2 = 1.0 / len;
        for v in 0..n {
            let t = a * u[v] + b;
            (u[v], side[v]) = match side[v] {
                _ if corner[v] => {
                    let c = ic.iter().position(|&x| x == v).unwrap();
                    let cp = [
                        C::new(0.0, 1.0),
                        C::new(0.0, 0.0),
                        C::new(l2, 0.0),
                        C::new(l2, 1.0),
                    ];
                    let cs = [Side::Top, Side::Bottom, Side::Bottom, Side::Top];
                    (cp[c], cs[c])
                }
                Side::Bottom => (C::new(0.0, t.im.clamp(0.0, 1.0)), Side::Left),
                Side::Right => (C::new(t.re.clamp(0.0, l2), 0.0), Side::Bottom),
                Side::Top => (C::new(l2, t.im.clamp(0.0, 1.0)), Side::Right),
                Side::Left => (C::new(t.re.clamp(0.0, l2), 1.0), Side::Top),
            };
        }
        (l2, Some((a, b)))
    } else {
        (len, None)
    };
    let mut ig = Integrand::new(Shape::Rect { len }, gamma, vec![false; n], nq);
    set_rect(&mut ig, u, &corner, side, len);
    // The constant from the longest side.
    let k = (0..n)
        .max_by(|&x, &y| poly.side_length(x).total_cmp(&poly.side_length(y)))
        .unwrap_or(0);
    nodes.clear();
    ig.nodes_between(k, (k + 1) % n, &mut nodes);
    let ik = ig.sum(&nodes, C::new(0.0, 0.0));
    let (za, zb) = poly.side(k);
    let logc = ((zb - za) / ik).ln();
    Ok(RectData {
        integrand: ig,
        logc,
        report: s.report,
        to_int,
    })
}
