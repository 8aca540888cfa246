//! The forward map assembled from its parts: the integrand (prevertices and
//! angles), the constant log C, and the image of each prevertex. Where the
//! fast evaluator covers w it answers from its series; elsewhere (and before
//! it is built) f comes from quadrature and f' from the product formula.

use num_complex::Complex64 as C;

use super::expansion::{Evaluator, Hint};
use super::integrand::Integrand;
use super::options::Options;

#[derive(Debug, Clone)]
pub struct Forward {
    pub ig: Integrand,
    pub logc: C,
    /// Polygon vertex of each prevertex.
    pub z_pv: Vec<C>,
    /// Strip: images of the ends (-inf, +inf).
    pub z_ends: [C; 2],
    eval: Option<Evaluator>,
}

impl Forward {
    /// Without the fast evaluator (see `build_evaluator`).
    pub fn new(ig: Integrand, logc: C, z_pv: Vec<C>, z_ends: [C; 2]) -> Forward {
        Forward {
            ig,
            logc,
            z_pv,
            z_ends,
            eval: None,
        }
    }

    /// Precompute the local series of the fast evaluator (reporting
    /// `Progress::Series` to `options`).
    pub fn build_evaluator(&mut self, options: &Options) {
        let e = self.evaluator(options);
        self.set_evaluator(e);
    }

    /// The fast evaluator's series, built but not yet installed (so that
    /// other work may read this map meanwhile).
    pub fn evaluator(&self, options: &Options) -> Evaluator {
        Evaluator::build(&self.ig, self.logc, &self.z_pv, self.z_ends, options)
    }

    /// The installed fast evaluator, for the crate's unit tests.
    #[cfg(test)]
    pub fn installed(&self) -> Option<&Evaluator> {
        self.eval.as_ref()
    }

    /// Install the evaluator `evaluator` built.
    pub fn set_evaluator(&mut self, e: Evaluator) {
        self.eval = Some(e);
    }

    /// f by quadrature from the nearest prevertex (internal w).
    pub fn quadrature(&self, w: C) -> C {
        self.ig.forward_quadrature(&self.z_pv, w, self.logc)
    }

    /// f and f' at internal w (f' with respect to internal w).
    #[inline]
    pub fn eval_der(&self, w: C) -> (C, C) {
        match self.eval.as_ref().and_then(|e| e.eval(w)) {
            Some(v) => v,
            None => (self.quadrature(w), self.ig.fprime(w, self.logc)),
        }
    }

    /// [`Forward::eval_der`] for a run of nearby points (the same bits; see
    /// `expansion::Hint`).
    #[inline]
    pub fn eval_der_near(&self, w: C, hint: &mut Hint) -> (C, C) {
        match self.eval.as_ref().and_then(|e| e.eval_near(w, hint)) {
            Some(v) => v,
            None => (self.quadrature(w), self.ig.fprime(w, self.logc)),
        }
    }

    /// f, f' and f'' at internal w (without the evaluator's series, f'' by a central
    /// difference of the product formula).
    pub fn eval_der2(&self, w: C) -> (C, C, C) {
        match self.eval.as_ref().and_then(|e| e.eval2(w)) {
            Some(v) => v,
            None => {
                let h = 1e-6 * (1.0 + w.norm());
                let dd = (self.ig.fprime(w + h, self.logc) - self.ig.fprime(w - h, self.logc))
                    / (2.0 * h);
                (self.quadrature(w), self.ig.fprime(w, self.logc), dd)
            }
        }
    }

    /// f at internal w.
    #[inline]
    pub fn eval(&self, w: C) -> C {
        match self.eval.as_ref().and_then(|e| e.eval(w)) {
            Some((z, _)) => z,
            None => self.quadrature(w),
        }
    }

    /// f' at internal w.
    #[inline]
    pub fn der(&self, w: C) -> C {
        match self.eval.as_ref().and_then(|e| e.eval(w)) {
            Some((_, d)) => d,
            None => self.ig.fprime(w, self.logc),
        }
    }
}
