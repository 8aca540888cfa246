//! Levenberg–Marquardt for small dense square (or over-determined) systems.

use std::time::Instant;

use nalgebra::{DMatrix, DVector, SVD};

use super::error::ScError;
use super::options::{Options, Progress};

/// The iteration cap of one solver pass for n vertices. Levenberg–Marquardt
/// reaches its quadratic regime in a handful of steps on solvable problems
/// (9 on a 40-vertex maze, 0 to 2 on regular polygons); a pass that needs
/// more than this is hopeless, and each iteration costs O(n^2) integrand
/// factors plus O(n^3) for the normal equations, so the cap grows only
/// like sqrt(n).
pub fn iteration_cap(n: usize) -> usize {
    30 + (3.0 * (n as f64).sqrt()) as usize
}

/// A pass also stops (unconverged) when its residual has not halved over
/// this many accepted iterations.
const STALL: usize = 20;

/// Progress reports and the time limit, shared by the passes of one
/// parameter problem.
pub struct Watch<'a> {
    pub options: Options<'a>,
    pub start: Instant,
    /// Iterations of the passes so far (reports count over all passes).
    pub done: usize,
}

impl<'a> Watch<'a> {
    pub fn new(options: Options<'a>) -> Watch<'a> {
        Watch {
            options,
            start: Instant::now(),
            done: 0,
        }
    }

    fn report(&self, iteration: usize, residual: f64) {
        self.options.report(Progress::Solve {
            iteration: self.done + iteration,
            residual,
        });
    }

    /// Err once past the time limit.
    fn check(&self, iteration: usize, residual: f64) -> Result<(), ScError> {
        let seconds = self.start.elapsed().as_secs_f64();
        match self.options.time_limit {
            Some(limit) if seconds > limit.as_secs_f64() => Err(ScError::TimeLimit {
                seconds,
                residual,
                iterations: self.done + iteration,
            }),
            _ => Ok(()),
        }
    }
}

#[derive(Debug, Clone)]
pub struct SolveReport {
    pub x: Vec<f64>,
    /// Max-norm of the residual at x.
    pub residual: f64,
    pub iterations: usize,
    pub converged: bool,
}

/// Residual and Jacobian (row-major m x n) at x; Err aborts the solve.
pub trait System {
    fn eval(&mut self, x: &[f64], r: &mut [f64], jac: &mut [f64]) -> Result<(), ScError>;

    /// The residual alone, the same bits as `eval`'s (for a step expected
    /// to converge, where the Jacobian is not needed); by default `eval`.
    fn residual(&mut self, x: &[f64], r: &mut [f64]) -> Result<(), ScError> {
        let mut jac = vec![0.0; r.len() * x.len()];
        self.eval(x, r, &mut jac)
    }
}

/// A step from a residual below this times sqrt(tol) is expected to
/// converge (Newton squares the residual near the solution): its residual
/// is evaluated first without the Jacobian, which is computed only if it
/// did not converge after all.
const QUICK: f64 = 0.1;

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Singular values (and R's diagonal) below this fraction of the largest
/// count as zero: the Gauss-Newton step then comes from the truncated SVD.
const RANK_TOL: f64 = 1e-13;

/// The linear least-squares problems of one iteration: min |J s + r|^2 +
/// lambda |D s|^2, D the Jacobian's column norms (Marquardt's scaling). J is
/// factored once (QR of J D^-1); each damping then factors only the small
/// augmented triangle [R; sqrt(lambda) I]. Never forms J^T J, so the
/// condition number is that of J, not its square.
struct Steps {
    n: usize,
    /// Column norms of J (the scaling D).
    scale: Vec<f64>,
    /// R of the scaled J (n x n, zero rows below m) and the first n
    /// entries of Q^T (-r).
    r: (DMatrix<f64>, DVector<f64>),
    /// Gauss-Newton step (in scaled unknowns), from QR or truncated SVD;
    /// None for a non-finite Jacobian (every step then fails).
    gn: Option<DVector<f64>>,
}

impl Steps {
    fn new(jac: &[f64], res: &[f64], m: usize, n: usize) -> Steps {
        let scale: Vec<f64> = (0..n)
            .map(|i| {
                let s: f64 = (0..m).map(|k| jac[k * n + i] * jac[k * n + i]).sum();
                s.sqrt().max(1e-150)
            })
            .collect();
        let js = DMatrix::from_fn(m, n, |k, i| jac[k * n + i] / scale[i]);
        let minus_r = DVector::from_iterator(m, res.iter().map(|v| -v));
        // |J s + r|^2 = |R s - Q^T (-r)|^2 + const. Householder QR exists
        // whatever the rank; [R; sqrt(lambda) I] has full rank for lambda > 0.
        let qr = js.clone().qr();
        let mut qtr = minus_r.clone();
        qr.q_tr_mul(&mut qtr);
        let k = n.min(m);
        let mut rr = DMatrix::zeros(n, n);
        rr.rows_mut(0, k).copy_from(&qr.r().rows(0, k));
        let mut q = DVector::zeros(n);
        q.rows_mut(0, k).copy_from(&qtr.rows(0, k));
        let dmax = (0..n).fold(0.0f64, |a, i| a.max(rr[(i, i)].abs()));
        let full_rank =
            m >= n && dmax.is_finite() && (0..n).all(|i| rr[(i, i)].abs() > RANK_TOL * dmax);
        let finite = js.iter().all(|v| v.is_finite()) && minus_r.iter().all(|v| v.is_finite());
        let gn = if !finite {
            None
        } else if let Some(g) = full_rank
            .then(|| rr.solve_upper_triangular(&q))
            .flatten()
            .filter(|g| g.iter().all(|v| v.is_finite()))
        {
            Some(g)
        } else {
            // Rank-deficient: the minimum-norm step of the truncated SVD
            // (bounded sweeps; None if they do not converge).
            SVD::try_new(js, true, true, f64::EPSILON, 100 * (n + m)).and_then(|svd| {
                let smax = svd.singular_values.iter().fold(0.0f64, |a, &v| a.max(v));
                svd.solve(&minus_r, RANK_TOL * smax)
                    .ok()
                    .filter(|g| g.iter().all(|v| v.is_finite()))
            })
        };
        Steps {
            n,
            scale,
            r: (rr, q),
            gn,
        }
    }

    /// The step for damping lambda (unscaled unknowns), None if it failed.
    fn step(&self, lambda: f64) -> Option<Vec<f64>> {
        let n = self.n;
        let gn = self.gn.as_ref()?;
        let s = if lambda == 0.0 {
            gn.clone()
        } else {
            let (rr, qtr) = &self.r;
            let mut a = DMatrix::zeros(2 * n, n);
            a.rows_mut(0, n).copy_from(rr);
            let sl = lambda.sqrt();
            for i in 0..n {
                a[(n + i, i)] = sl;
            }
            let mut b = DVector::zeros(2 * n);
            b.rows_mut(0, n).copy_from(qtr);
            let qr = a.qr();
            qr.q_tr_mul(&mut b);
            qr.r().solve_upper_triangular(&b.rows(0, n).into_owned())?
        };
        let out: Vec<f64> = (0..n).map(|i| s[i] / self.scale[i]).collect();
        out.iter().all(|v| v.is_finite()).then_some(out)
    }
}

/// First damping after a rejected (shortened) Gauss-Newton step, relative
/// to the squared column norms of the Jacobian.
const LAMBDA0: f64 = 1e-4;

/// Minimise |r(x)|^2 from x0 until max|r| < tol. On convergence the last
/// call of `sys.eval` or `sys.residual` was at the returned x (callers may
/// reuse the state both leave).
/// Steps are capped at `max_step` in every component (the unknowns are
/// logarithms). The pass's iterations are added to `watch.done`; every
/// accepted step is reported to it, and every evaluation first checks its
/// time limit.
pub fn levenberg_marquardt(
    sys: &mut dyn System,
    x0: Vec<f64>,
    m: usize,
    tol: f64,
    max_iter: usize,
    max_step: f64,
    watch: &mut Watch,
) -> Result<SolveReport, ScError> {
    let report = lm_pass(sys, x0, m, tol, max_iter, max_step, watch);
    if let Ok(r) = &report {
        watch.done += r.iterations;
    }
    report
}

fn lm_pass(
    sys: &mut dyn System,
    x0: Vec<f64>,
    m: usize,
    tol: f64,
    max_iter: usize,
    max_step: f64,
    watch: &Watch,
) -> Result<SolveReport, ScError> {
    let n = x0.len();
    let mut x = x0;
    let mut r = vec![0.0; m];
    let mut jac = vec![0.0; m * n];
    watch.check(0, f64::INFINITY)?;
    sys.eval(&x, &mut r, &mut jac)?;
    watch.report(0, max_abs(&r));
    let mut history = vec![max_abs(&r)];
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let mut lambda = 0.0;
    let mut nu = 2.0;
    let (mut xn, mut rn, mut jn) = (vec![0.0; n], vec![0.0; m], vec![0.0; m * n]);
    let mut iter = 0;
    while iter < max_iter {
        if max_abs(&r) < tol {
            return Ok(SolveReport {
                x,
                residual: max_abs(&r),
                iterations: iter,
                converged: true,
            });
        }
        iter += 1;
        let steps = Steps::new(&jac, &r, m, n);
        let mut accepted = false;
        // A rejected Gauss-Newton step is first shortened (the residuals are
        // exponentially sensitive, so overshoot along a good direction is
        // the common failure), then damped.
        let mut shrink = 1.0;
        for _ in 0..30 {
            let Some(mut step) = steps.step(lambda) else {
                lambda = (lambda * 10.0).max(1e-8);
                continue;
            };
            let smax = max_abs(&step);
            let s = shrink
                * if smax > max_step {
                    max_step / smax
                } else {
                    1.0
                };
            step.iter_mut().for_each(|v| *v *= s);
            // Predicted reduction of the linear model.
            let mut pred = 0.0;
            for k in 0..m {
                let mut jd = 0.0;
                for i in 0..n {
                    jd += jac[k * n + i] * step[i];
                }
                pred += r[k] * r[k] - (r[k] + jd) * (r[k] + jd);
            }
            for i in 0..n {
                xn[i] = x[i] + step[i];
            }
            watch.check(iter, max_abs(&r))?;
            let quick = max_abs(&r) < QUICK * tol.sqrt();
            let mut ok = if quick {
                sys.residual(&xn, &mut rn)
            } else {
                sys.eval(&xn, &mut rn, &mut jn)
            };
            let mut cn: f64 = rn.iter().map(|v| v * v).sum();
            if quick && ok.is_ok() && cn.is_finite() && cn < cost && max_abs(&rn) >= tol {
                ok = sys.eval(&xn, &mut rn, &mut jn);
                cn = rn.iter().map(|v| v * v).sum();
            }
            if let Err(e @ ScError::Crowding { .. }) = ok {
                return Err(e);
            }
            if ok.is_ok() && cn.is_finite() && cn < cost {
                let rho = if pred > 0.0 { (cost - cn) / pred } else { 0.0 };
                std::mem::swap(&mut x, &mut xn);
                std::mem::swap(&mut r, &mut rn);
                std::mem::swap(&mut jac, &mut jn);
                cost = cn;
                lambda *= (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3));
                if rho > 0.75 {
                    lambda = 0.0;
                }
                if lambda < 1e-12 {
                    lambda = 0.0;
                }
                nu = 2.0;
                accepted = true;
                break;
            }
            if lambda == 0.0 && shrink > 0.3 {
                shrink *= 0.5;
            } else {
                shrink = 1.0;
                lambda = if lambda == 0.0 { LAMBDA0 } else { lambda * nu };
                nu *= 2.0;
            }
        }
        if !accepted {
            break;
        }
        let res = max_abs(&r);
        watch.report(iter, res);
        history.push(res);
        if history.len() > STALL && res > 0.5 * history[history.len() - 1 - STALL] {
            break;
        }
    }
    let res = max_abs(&r);
    Ok(SolveReport {
        x,
        residual: res,
        iterations: iter,
        converged: res < tol,
    })
}
