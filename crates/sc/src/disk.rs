//! Disk map |w| < 1: the parameter problem.
//!
//! f'(w) = C prod_k (1 - w/w_k)^(alpha_k - 1), prevertex of (internal) vertex
//! 0 fixed at w = 1, and f(0) = a chosen interior point (the conformal centre).

use num_complex::Complex64 as C;
use std::f64::consts::{PI, TAU};

use super::error::ScError;
use super::integrand::{Ends, Integrand, Node, Shape};
use super::polygon::Polygon;
use super::solve::{SolveReport, System, Watch, iteration_cap, levenberg_marquardt};

#[derive(Debug, Clone)]
pub struct DiskData {
    pub integrand: Integrand,
    pub logc: C,
    pub report: SolveReport,
}

/// Prevertices e^{i theta_k} and accurate differences from the angle gaps.
pub fn disk_prevertices(gaps: &[f64]) -> (Vec<C>, Vec<C>) {
    let n = gaps.len();
    let mut theta = vec![0.0; n];
    for k in 1..n {
        theta[k] = theta[k - 1] + gaps[k - 1];
    }
    let w: Vec<C> = theta.iter().map(|&t| C::from_polar(1.0, t)).collect();
    let mut dif = vec![C::new(0.0, 0.0); n * n];
    for j in 0..n {
        let mut acc = 0.0;
        for i in j + 1..n {
            acc += gaps[i - 1];
            // w_i - w_j = 2i sin(d/2) e^{i (theta_i + theta_j)/2}, d = theta_i - theta_j.
            let v = C::new(0.0, 2.0 * (0.5 * acc).sin())
                * C::from_polar(1.0, 0.5 * (theta[i] + theta[j]));
            dif[i * n + j] = v;
            dif[j * n + i] = -v;
        }
    }
    (w, dif)
}

fn gaps_from(y: &[f64]) -> Vec<f64> {
    let e: Vec<f64> = y.iter().map(|v| v.exp()).collect();
    let s = 1.0 + e.iter().sum::<f64>();
    let mut g: Vec<f64> = e.iter().map(|v| TAU * v / s).collect();
    g.push(TAU / s);
    g
}

/// An interior point well away from the boundary: the centroid if it is
/// central enough, else the grid point of largest clearance.
pub fn conformal_centre(poly: &Polygon) -> C {
    let n = poly.len();
    let mut cx = C::new(0.0, 0.0);
    let mut a = 0.0;
    for k in 0..n {
        let (p, q) = poly.side(k);
        let cr = p.re * q.im - q.re * p.im;
        cx += (p + q) * cr;
        a += cr;
    }
    let centroid = cx / (3.0 * a);
    let (mut lo, mut hi) = (poly.vertices[0], poly.vertices[0]);
    for v in &poly.vertices {
        lo = C::new(lo.re.min(v.re), lo.im.min(v.im));
        hi = C::new(hi.re.max(v.re), hi.im.max(v.im));
    }
    let mut best = (centroid, -1.0);
    let m = 48;
    for i in 0..m {
        for j in 0..m {
            let z = C::new(
                lo.re + (hi.re - lo.re) * (i as f64 + 0.5) / m as f64,
                lo.im + (hi.im - lo.im) * (j as f64 + 0.5) / m as f64,
            );
            if poly.contains(z) {
                let d = poly.boundary_distance(z);
                if d > best.1 {
                    best = (z, d);
                }
            }
        }
    }
    if poly.contains(centroid) && poly.boundary_distance(centroid) >= 0.5 * best.1 {
        centroid
    } else {
        best.0
    }
}

struct Problem<'a> {
    poly: &'a Polygon,
    ig: Integrand,
    centre: C,
    sides: Vec<usize>,
    reference: usize,
    nodes: Vec<Node>,
    g: Vec<C>,
    ints: Vec<C>,
    derivs: Vec<Vec<C>>,
    cint: C,
    cder: Vec<C>,
}

impl System for Problem<'_> {
    fn eval(&mut self, y: &[f64], r: &mut [f64], jac: &mut [f64]) -> Result<(), ScError> {
        let n = self.poly.len();
        let gaps = gaps_from(y);
        let min_gap = gaps.iter().fold(f64::INFINITY, |m, &v| m.min(v));
        if min_gap < 1e-14 * TAU {
            return Err(ScError::Crowding {
                min_spacing: min_gap / TAU,
                derivative_span: f64::INFINITY,
                suggestion: None,
            });
        }
        let (w, dif) = disk_prevertices(&gaps);
        self.ig.set_prevertices(w, dif);
        for (s, &k) in self.sides.iter().enumerate() {
            self.nodes.clear();
            self.ig.nodes_between(k, (k + 1) % n, &mut self.nodes);
            self.derivs[s].resize(n, C::new(0.0, 0.0));
            self.ints[s] = self.ig.integral_derivs(
                &self.nodes,
                Ends::Between(k, (k + 1) % n),
                &mut self.g,
                &mut self.derivs[s],
            );
        }
        self.nodes.clear();
        self.ig.nodes_from(0, -self.ig.w[0], 1.0, &mut self.nodes);
        self.cder.resize(n, C::new(0.0, 0.0));
        self.cint = self
            .ig
            .integral_derivs(&self.nodes, Ends::One(0), &mut self.g, &mut self.cder);
        // d/dtheta_j = i w_j d/dw_j; theta_k depends on y_l as
        // [l < k] g_l - g_l theta_k / (2 pi).
        let mut theta = vec![0.0; n];
        for k in 1..n {
            theta[k] = theta[k - 1] + gaps[k - 1];
        }
        let np = y.len();
        let to_params = |dth: &[f64], jr: &mut [f64]| {
            let mut suffix = 0.0;
            let weighted: f64 = (0..n).map(|k| dth[k] * theta[k]).sum();
            for l in (0..np).rev() {
                suffix += dth[l + 1];
                jr[l] = gaps[l] * suffix - gaps[l] * weighted / TAU;
            }
        };
        let iref = self.reference;
        let (zr0, zr1) = self.poly.side(self.sides[iref]);
        let lref = (zr1 - zr0).norm();
        let mut row = 0;
        let mut dth = vec![0.0; n];
        let wv = self.ig.w.clone();
        for s in 0..self.sides.len() {
            if s == iref {
                continue;
            }
            let len = self.poly.side_length(self.sides[s]);
            r[row] = (self.ints[s].norm() / self.ints[iref].norm()).ln() - (len / lref).ln();
            for j in 0..n {
                let dj = C::new(0.0, 1.0) * wv[j];
                dth[j] = (dj * self.derivs[s][j] / self.ints[s]).re
                    - (dj * self.derivs[iref][j] / self.ints[iref]).re;
            }
            to_params(&dth, &mut jac[row * np..(row + 1) * np]);
            row += 1;
        }
        // Centre: log(A / I_ref) = log((c - z_0) / (z_ref1 - z_ref0)).
        let z0 = self.poly.vertices[0];
        let lhs = (self.cint / self.ints[iref]).ln();
        let rhs = ((self.centre - z0) / (zr1 - zr0)).ln();
        let mut dif = lhs - rhs;
        dif.im = (dif.im + PI).rem_euclid(TAU) - PI;
        r[row] = dif.re;
        r[row + 1] = dif.im;
        let mut dre = vec![0.0; n];
        for j in 0..n {
            let dj = C::new(0.0, 1.0) * wv[j];
            let d = dj * self.cder[j] / self.cint - dj * self.derivs[iref][j] / self.ints[iref];
            dre[j] = d.re;
            dth[j] = d.im;
        }
        to_params(&dre, &mut jac[row * np..(row + 1) * np]);
        to_params(&dth, &mut jac[(row + 1) * np..(row + 2) * np]);
        Ok(())
    }
}

pub fn solve_disk(poly: &Polygon, tol: f64, watch: &mut Watch) -> Result<DiskData, ScError> {
    let n = poly.len();
    let centre = conformal_centre(poly);
    let beta: Vec<f64> = poly.alpha.iter().map(|a| a - 1.0).collect();
    let nq = ((-tol.log10()).ceil() as usize).max(4) + 1;
    // Omit the two sides at vertex n-1 (adjacent, so never parallel).
    let sides: Vec<usize> = (0..n - 2).collect();
    let reference = (0..sides.len())
        .max_by(|&a, &b| poly.side_length(a).total_cmp(&poly.side_length(b)))
        .unwrap_or(0);
    // Gaps proportional to side lengths.
    let lens: Vec<f64> = (0..n).map(|k| poly.side_length(k)).collect();
    let y0: Vec<f64> = (0..n - 1).map(|k| (lens[k] / lens[n - 1]).ln()).collect();
    let ns = sides.len();
    let mut prob = Problem {
        poly,
        ig: Integrand::new(Shape::Disk, beta.clone(), vec![false; n], 6.min(nq)),
        centre,
        sides,
        reference,
        nodes: Vec::new(),
        g: Vec::new(),
        ints: vec![C::new(0.0, 0.0); ns],
        derivs: vec![Vec::new(); ns],
        cint: C::new(0.0, 0.0),
        cder: Vec::new(),
    };
    let np = n - 1;
    let max_iter = iteration_cap(n);
    let coarse = levenberg_marquardt(&mut prob, y0, np, 1e-5, max_iter, 3.0, watch)?;
    prob.ig = Integrand::new(Shape::Disk, beta, vec![false; n], nq);
    let mut report = levenberg_marquardt(&mut prob, coarse.x, np, tol * 0.1, max_iter, 3.0, watch)?;
    report.iterations += coarse.iterations;
    if !report.converged {
        return Err(ScError::NotConverged {
            residual: report.residual,
            iterations: report.iterations,
        });
    }
    // The solver's last evaluation was at report.x: its integrals stand.
    let (za, zb) = poly.side(prob.sides[prob.reference]);
    let logc = ((zb - za) / prob.ints[prob.reference]).ln();
    Ok(DiskData {
        integrand: prob.ig,
        logc,
        report,
    })
}
