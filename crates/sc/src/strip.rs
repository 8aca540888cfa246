//! Strip map 0 < Im w < 1: the parameter problem.
//!
//! f'(w) = C exp((pi/2)(alpha_- - alpha_+) w) prod_k sinh(pi (w - w_k)/2)^(alpha_k - 1)
//! (D&T 4.1 with the ends' angles alpha_-, alpha_+ at Re w = -inf, +inf;
//! derived from zeta = exp(pi w) and the half-plane formula).

use num_complex::Complex64 as C;
use rayon::prelude::*;

use super::error::ScError;
use super::integrand::{Ends, Integrand, Node, Shape};
use super::polygon::Polygon;
use super::solve::{SolveReport, System, Watch, iteration_cap, levenberg_marquardt};

/// A solved (or given) strip map.
#[derive(Debug, Clone)]
pub struct StripData {
    pub integrand: Integrand,
    pub logc: C,
    /// Internal polygon vertex of each prevertex.
    pub pv_vertex: Vec<usize>,
    pub report: SolveReport,
    /// log F' at the nodes of each strip side (by position; empty for the
    /// two sides at e+, which the solver does not integrate) at the final
    /// prevertices, when the solver's last evaluation kept them: the map's
    /// accuracy check then sums the same terms again with the constant.
    pub side_logs: Option<Vec<Vec<C>>>,
}

/// Strip positions: ord[i] is the internal vertex at position i, ord[0] = e-.
pub struct Layout {
    pub n: usize,
    pub ord: Vec<usize>,
    /// Position of e+.
    pub p: usize,
    pub nb: usize,
    pub nt: usize,
}

impl Layout {
    pub fn new(n: usize, e_minus: usize, e_plus: usize) -> Layout {
        let ord: Vec<usize> = (0..n).map(|i| (e_minus + i) % n).collect();
        let p = (e_plus + n - e_minus) % n;
        Layout {
            n,
            ord,
            p,
            nb: p - 1,
            nt: n - p - 1,
        }
    }

    /// Prevertex index of strip position i (not an end).
    pub fn pv(&self, i: usize) -> usize {
        if i < self.p { i - 1 } else { i - 2 }
    }

    /// Prevertex positions and accurate differences from bottom spacings
    /// (ascending), top spacings (ascending x) and the top offset.
    pub fn prevertices(&self, sb: &[f64], st: &[f64], offset: f64) -> (Vec<C>, Vec<C>) {
        let (nb, nt) = (self.nb, self.nt);
        let m = nb + nt;
        let mut xb = vec![0.0; nb];
        for k in 1..nb {
            xb[k] = xb[k - 1] + sb[k - 1];
        }
        // Top in ascending x; polygon order is descending.
        let mut xt = vec![offset; nt];
        for k in 1..nt {
            xt[k] = xt[k - 1] + st[k - 1];
        }
        let mut w = vec![C::new(0.0, 0.0); m];
        for k in 0..nb {
            w[k] = C::new(xb[k], 0.0);
        }
        for q in 0..nt {
            w[nb + q] = C::new(xt[nt - 1 - q], 1.0);
        }
        let mut dif = vec![C::new(0.0, 0.0); m * m];
        for i in 0..m {
            for j in 0..m {
                dif[i * m + j] = w[i] - w[j];
            }
        }
        // Same-side differences by summing spacings.
        for j in 0..nb {
            let mut acc = 0.0;
            for i in j + 1..nb {
                acc += sb[i - 1];
                dif[i * m + j] = C::new(acc, 0.0);
                dif[j * m + i] = C::new(-acc, 0.0);
            }
        }
        for a in 0..nt {
            let mut acc = 0.0;
            for b in a + 1..nt {
                acc += st[b - 1];
                // ascending index a < b  ->  prevertex nb + nt-1-a, nb + nt-1-b
                let (ia, ib) = (nb + nt - 1 - a, nb + nt - 1 - b);
                dif[ib * m + ia] = C::new(acc, 0.0);
                dif[ia * m + ib] = C::new(-acc, 0.0);
            }
        }
        (w, dif)
    }
}

pub fn strip_integrand(poly: &Polygon, lay: &Layout, nq: usize) -> Integrand {
    let n = lay.n;
    let mut beta = Vec::new();
    let mut top = Vec::new();
    for i in 1..n {
        if i == lay.p {
            continue;
        }
        beta.push(poly.alpha[lay.ord[i]] - 1.0);
        top.push(i > lay.p);
    }
    let shape = Shape::Strip {
        alpha_minus: poly.alpha[lay.ord[0]],
        alpha_plus: poly.alpha[lay.ord[lay.p]],
    };
    Integrand::new(shape, beta, top, nq)
}

/// Nodes of strip side i (from position i to i+1).
pub fn side_nodes(ig: &Integrand, lay: &Layout, i: usize, out: &mut Vec<Node>) -> Ends {
    out.clear();
    let n = lay.n;
    let j = (i + 1) % n;
    if i == 0 {
        let k = lay.pv(1);
        ig.nodes_to_end(k, false, out);
        out.iter_mut().for_each(|nd| nd.weight = -nd.weight);
        Ends::One(k)
    } else if j == 0 {
        let k = lay.pv(i);
        ig.nodes_to_end(k, false, out);
        Ends::One(k)
    } else if j == lay.p {
        let k = lay.pv(i);
        ig.nodes_to_end(k, true, out);
        Ends::One(k)
    } else if i == lay.p {
        let k = lay.pv(j);
        ig.nodes_to_end(k, true, out);
        out.iter_mut().for_each(|nd| nd.weight = -nd.weight);
        Ends::One(k)
    } else {
        let (k1, k2) = (lay.pv(i), lay.pv(j));
        ig.nodes_between(k1, k2, out);
        Ends::Between(k1, k2)
    }
}

struct Problem<'a> {
    poly: &'a Polygon,
    lay: Layout,
    ig: Integrand,
    sides: Vec<usize>,
    reference: usize,
    ints: Vec<C>,
    derivs: Vec<Vec<C>>,
    /// log F' at each side's nodes from the last `residual`, and its y.
    logs: Vec<Vec<C>>,
    logs_at: Vec<f64>,
}

impl Problem<'_> {
    fn unpack(&self, y: &[f64]) -> (Vec<f64>, Vec<f64>, f64) {
        let nb = self.lay.nb;
        let sb: Vec<f64> = y[..nb - 1].iter().map(|v| v.exp()).collect();
        let st: Vec<f64> = y[nb - 1..y.len() - 1].iter().map(|v| v.exp()).collect();
        (sb, st, y[y.len() - 1])
    }
}

impl Problem<'_> {
    /// Install the prevertices of y; Err when they crowd.
    fn install(&mut self, y: &[f64]) -> Result<(), ScError> {
        let (sb, st, off) = self.unpack(y);
        let (w, dif) = self.lay.prevertices(&sb, &st, off);
        let range = w.iter().map(|v| v.re.abs()).fold(1.0, f64::max);
        let min_sp = sb.iter().chain(&st).fold(f64::INFINITY, |m, &v| m.min(v));
        if min_sp < 1e-13 * range {
            return Err(ScError::Crowding {
                min_spacing: min_sp,
                derivative_span: f64::INFINITY,
                suggestion: None,
            });
        }
        self.ig.set_prevertices(w, dif);
        Ok(())
    }

    /// Residual rows: log length ratios to the reference side (from `ints`).
    fn fill_residual(&self, r: &mut [f64]) {
        let iref = self.reference;
        let lref = self.poly.side_length(self.lay.ord[self.sides[iref]]);
        let mut row = 0;
        for s in 0..self.sides.len() {
            if s == iref {
                continue;
            }
            let len = self.poly.side_length(self.lay.ord[self.sides[s]]);
            r[row] = (self.ints[s].norm() / self.ints[iref].norm()).ln() - (len / lref).ln();
            row += 1;
        }
    }
}

impl System for Problem<'_> {
    /// The side integrals alone: `Integrand::sum` adds the same node values
    /// in the same order as `integral_derivs`, so the bits are `eval`'s.
    fn residual(&mut self, y: &[f64], r: &mut [f64]) -> Result<(), ScError> {
        self.install(y)?;
        let (ig, lay) = (&self.ig, &self.lay);
        self.sides
            .par_iter()
            .zip(self.ints.par_iter_mut())
            .zip(self.logs.par_iter_mut())
            .for_each_init(Vec::new, |nodes, ((&side, int), logs)| {
                side_nodes(ig, lay, side, nodes);
                *int = ig.sum_keeping_logs(nodes, C::new(0.0, 0.0), logs);
            });
        self.logs_at.clear();
        self.logs_at.extend_from_slice(y);
        self.fill_residual(r);
        Ok(())
    }

    fn eval(&mut self, y: &[f64], r: &mut [f64], jac: &mut [f64]) -> Result<(), ScError> {
        self.install(y)?;
        let (sb, st, _) = self.unpack(y);
        let m = self.ig.n();
        // The sides are independent integrals: one task per side (each with
        // its own buffers), so the results do not depend on the threads.
        let (ig, lay) = (&self.ig, &self.lay);
        self.sides
            .par_iter()
            .zip(self.ints.par_iter_mut())
            .zip(self.derivs.par_iter_mut())
            .for_each_init(
                || (Vec::new(), Vec::new()),
                |(nodes, g), ((&side, int), derivs)| {
                    let ends = side_nodes(ig, lay, side, nodes);
                    derivs.resize(m, C::new(0.0, 0.0));
                    *int = ig.integral_derivs(nodes, ends, g, derivs);
                },
            );
        let np = y.len();
        let (nb, nt) = (self.lay.nb, self.lay.nt);
        self.fill_residual(r);
        let iref = self.reference;
        let mut row = 0;
        let mut drdx = vec![0.0; m];
        for s in 0..self.sides.len() {
            if s == iref {
                continue;
            }
            for j in 0..m {
                drdx[j] = (self.derivs[s][j] / self.ints[s]).re
                    - (self.derivs[iref][j] / self.ints[iref]).re;
            }
            let jr = &mut jac[row * np..(row + 1) * np];
            // Bottom spacing l moves bottom prevertices l+1.. ; suffix sums.
            let mut acc = 0.0;
            for l in (0..nb.saturating_sub(1)).rev() {
                acc += drdx[l + 1];
                jr[l] = acc * sb[l];
            }
            // Top ascending index q is prevertex nb + nt-1-q.
            let mut acc = 0.0;
            for l in (0..nt.saturating_sub(1)).rev() {
                acc += drdx[nb + nt - 1 - (l + 1)];
                jr[nb - 1 + l] = acc * st[l];
            }
            jr[np - 1] = (0..nt).map(|q| drdx[nb + q]).sum();
            row += 1;
        }
        Ok(())
    }
}

/// Nodes per piece in the coarse phase (the piece rule keeps the
/// quadrature error near 1e-6 or below, ample for 1e-5).
const COARSE_NQ: usize = 4;

/// Nearest point to z on the polyline pts (arc-length positions s):
/// (distance, arc-length position). Segments whose nearest points are
/// within `tie` of the nearest distance count as ties, and their positions
/// are averaged: a bend's inner corner is equally near both legs of the
/// outer wall, and the average is the outer corner, level with it.
fn project(z: C, pts: &[C], s: &[f64], tie: f64) -> (f64, f64) {
    let near: Vec<(f64, f64)> = (1..pts.len())
        .map(|k| {
            let (a, b) = (pts[k - 1], pts[k]);
            let d = b - a;
            let t = (((z - a) * d.conj()).re / d.norm_sqr()).clamp(0.0, 1.0);
            ((z - (a + d * t)).norm(), s[k - 1] + t * (s[k] - s[k - 1]))
        })
        .collect();
    let best = near.iter().fold(f64::INFINITY, |m, p| m.min(p.0));
    let (sum, count) = near
        .iter()
        .filter(|p| p.0 <= best + tie)
        .fold((0.0, 0.0), |(s, c), p| (s + p.1, c + 1.0));
    (best, sum / count)
}

/// Distances to the opposite wall within this many corridor widths of
/// the nearest count as ties in `project`.
const TIE: f64 = 0.05;

/// Arc-length starting guess: x along each side proportional to the
/// distance along the polygon from e-, scaled by the corridor's mean width.
/// Where the opposite wall is within about a width, the position is
/// averaged with that of the nearest opposite point (so a bend's outer and
/// inner walls get the same conformal length, as in a corridor of even
/// width).
fn initial_guess(poly: &Polygon, lay: &Layout, corridor: bool) -> Vec<f64> {
    let n = lay.n;
    let v = |i: usize| poly.vertices[lay.ord[i % n]];
    let mut sbot = vec![0.0; lay.p + 1];
    for i in 1..=lay.p {
        sbot[i] = sbot[i - 1] + (v(i) - v(i - 1)).norm();
    }
    // Top measured from e- backwards: position n-1, n-2, ..., p.
    let mut stop = vec![0.0; n + 1];
    for i in (lay.p..n).rev() {
        stop[i] = stop[i + 1] + (v(i) - v(i + 1)).norm();
    }
    let (lb, lt) = (sbot[lay.p], stop[lay.p]);
    let width = poly.area / (0.5 * (lb + lt));
    let total = 0.5 * (lb + lt) / width;
    let bot_pts: Vec<C> = (0..=lay.p).map(v).collect();
    let top_pts: Vec<C> = (lay.p..=n).map(v).collect();
    let top_s: Vec<f64> = (lay.p..=n).map(|i| stop[i]).collect();
    let weight = |d: f64| {
        if corridor {
            0.5 * ((2.2 * width - d) / (0.6 * width)).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    // Only where the opposite point is about level (within 2 widths).
    let blend = |own: f64, opp: f64, wgt: f64| {
        let w = if (opp - own).abs() * total > 2.0 {
            0.0
        } else {
            wgt
        };
        total * ((1.0 - w) * own + w * opp)
    };
    let xb: Vec<f64> = (1..lay.p)
        .map(|i| {
            let (d, st) = project(v(i), &top_pts, &top_s, TIE * width);
            blend(sbot[i] / lb, st / lt, weight(d))
        })
        .collect();
    let xt: Vec<f64> = (lay.p + 1..n)
        .rev()
        .map(|i| {
            let (d, sb) = project(v(i), &bot_pts, &sbot, TIE * width);
            blend(stop[i] / lt, sb / lb, weight(d))
        })
        .collect();
    let mut y = Vec::new();
    for k in 1..xb.len() {
        y.push((xb[k] - xb[k - 1]).max(1e-3).ln());
    }
    for k in 1..xt.len() {
        y.push((xt[k] - xt[k - 1]).max(1e-3).ln());
    }
    y.push(xt[0] - xb[0]);
    y
}

pub fn solve_strip(
    poly: &Polygon,
    e_minus: usize,
    e_plus: usize,
    tol: f64,
    watch: &mut Watch,
) -> Result<StripData, ScError> {
    let n = poly.len();
    let lay = Layout::new(n, e_minus, e_plus);
    let sides: Vec<usize> = (0..n).filter(|&i| i + 1 != lay.p && i != lay.p).collect();
    let reference = (0..sides.len())
        .max_by(|&a, &b| {
            poly.side_length(lay.ord[sides[a]])
                .total_cmp(&poly.side_length(lay.ord[sides[b]]))
        })
        .unwrap_or(0);
    let y0 = initial_guess(poly, &lay, true);
    let np = n - 3;
    let nq = ((-tol.log10()).ceil() as usize).max(4) + 1;
    let ns = sides.len();
    let mut prob = Problem {
        poly,
        ig: strip_integrand(poly, &lay, COARSE_NQ.min(nq)),
        lay,
        sides,
        reference,
        ints: vec![C::new(0.0, 0.0); ns],
        derivs: vec![Vec::new(); ns],
        logs: vec![Vec::new(); ns],
        logs_at: Vec::new(),
    };
    let max_iter = iteration_cap(n);
    // Coarse solve with few nodes, then polish with the full rule.
    // The corridor-aware guess first, with a short budget; the plain
    // arc-length guess if that stalls.
    // A Gauss-Newton regime should be reached within ~10 iterations.
    let mut coarse = levenberg_marquardt(&mut prob, y0, np, 1e-5, 10, 3.0, watch)?;
    if !coarse.converged && coarse.residual < 1e-2 {
        let it = coarse.iterations;
        coarse = levenberg_marquardt(&mut prob, coarse.x, np, 1e-5, max_iter, 3.0, watch)?;
        coarse.iterations += it;
    }
    if !coarse.converged {
        let y1 = initial_guess(poly, &prob.lay, false);
        let it = coarse.iterations;
        coarse = levenberg_marquardt(&mut prob, y1, np, 1e-5, max_iter, 3.0, watch)?;
        coarse.iterations += it;
    }
    prob.ig = strip_integrand(poly, &prob.lay, nq);
    // Logs of the coarse rule's nodes are not the polished map's.
    prob.logs_at.clear();
    let mut report = levenberg_marquardt(&mut prob, coarse.x, np, tol * 0.1, max_iter, 3.0, watch)?;
    report.iterations += coarse.iterations;
    if !report.converged {
        return Err(ScError::NotConverged {
            residual: report.residual,
            iterations: report.iterations,
        });
    }
    // Final prevertices and the constant from the reference side.
    // The solver's last evaluation was at report.x: its integrals stand.
    let side = prob.sides[prob.reference];
    let (za, zb) = poly.side(prob.lay.ord[side]);
    let logc = ((zb - za) / prob.ints[prob.reference]).ln();
    let pv_vertex = (1..n)
        .filter(|&i| i != prob.lay.p)
        .map(|i| prob.lay.ord[i])
        .collect();
    // The logs stand if the last residual was at the final point
    // (`logs_at` was cleared when the polishing pass changed the rule).
    let side_logs = (prob.logs_at == report.x).then(|| {
        let mut by_pos = vec![Vec::new(); n];
        for (s, logs) in prob.sides.iter().zip(prob.logs) {
            by_pos[*s] = logs;
        }
        by_pos
    });
    Ok(StripData {
        integrand: prob.ig,
        logc,
        pv_vertex,
        report,
        side_logs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::options::Options;
    use crate::polygon::validate_polygon;

    /// The logs the solver hands to the accuracy check are those of the
    /// final map's side nodes: summed with the constant they give the same
    /// bits as integrating F' afresh.
    #[test]
    fn kept_side_logs_give_the_side_integrals_bits() {
        // A corridor with two bends (the maze's shape in small).
        let v = [
            (0.0, 0.0),
            (3.0, 0.0),
            (3.0, 3.0),
            (6.0, 3.0),
            (6.0, 4.0),
            (2.0, 4.0),
            (2.0, 1.0),
            (0.0, 1.0),
        ]
        .map(|(x, y)| C::new(x, y));
        let poly = validate_polygon(&v).unwrap();
        let (em, ep) = (poly.internal_index(0), poly.internal_index(4));
        let mut watch = Watch::new(Options::default());
        let s = solve_strip(&poly, em, ep, 1e-10, &mut watch).unwrap();
        let logs = s.side_logs.expect("the last evaluation was a residual");
        let lay = Layout::new(poly.len(), em, ep);
        let mut nodes = Vec::new();
        let mut kept = 0;
        for (i, l) in logs.iter().enumerate() {
            side_nodes(&s.integrand, &lay, i, &mut nodes);
            if l.is_empty() {
                continue;
            }
            assert_eq!(l.len(), nodes.len(), "side {i}");
            let afresh = s.integrand.sum(&nodes, s.logc);
            assert_eq!(s.integrand.sum_logs(&nodes, l, s.logc), afresh, "side {i}");
            kept += 1;
        }
        // Every side but the two at e+.
        assert_eq!(kept, poly.len() - 2);
    }
}
