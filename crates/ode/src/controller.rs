//! PI step-size controller (Gustafsson; as in Hairer–Nørsett–Wanner, vol. I, II.4).
//!
//! New step `h_new = h * fac`, with
//! `fac = safety * err^-(alpha) * err_old^beta`, `alpha = 1/(q+1) - 0.75 beta`
//! (`q` the order of the error estimate: 4 for Dormand–Prince, 2 for
//! Bogacki–Shampine),
//! clamped to `[facmin, facmax]`. `err` is the scaled RMS error estimate of the
//! step (accept iff `err <= 1`). The `err_old^beta` term damps the step-size
//! oscillation that a plain I controller shows on mildly stiff stretches.

#[derive(Clone, Copy, Debug)]
pub struct PiController {
    pub safety: f64,
    pub facmin: f64,
    pub facmax: f64,
    pub beta: f64,
    /// `1/(q+1)`: the error's exponent in the step (`1/5` unless [`PiController::with_order`]).
    pub expo: f64,
    err_old: f64,
    last_rejected: bool,
}

impl PiController {
    pub fn new(safety: f64, facmin: f64, facmax: f64, beta: f64) -> Self {
        PiController {
            safety,
            facmin,
            facmax,
            beta,
            expo: 0.2,
            err_old: 1e-4,
            last_rejected: false,
        }
    }

    /// The controller for an error estimate of order `q` (local error `O(h^(q+1))`).
    pub fn with_order(mut self, q: u32) -> Self {
        self.expo = 1.0 / f64::from(q + 1);
        self
    }

    /// Factor for the next step after an accepted step with error `err`.
    pub fn accept(&mut self, err: f64) -> f64 {
        let alpha = self.expo - 0.75 * self.beta;
        let mut fac = if err > 0.0 {
            self.safety * err.powf(-alpha) * self.err_old.powf(self.beta)
        } else {
            self.facmax
        };
        fac = fac.clamp(self.facmin, self.facmax);
        // Right after a rejection, growing again invites another rejection.
        if self.last_rejected {
            fac = fac.min(1.0);
        }
        self.err_old = err.max(1e-4);
        self.last_rejected = false;
        fac
    }

    /// Factor (< 1) for retrying a rejected step with error `err` (may be NaN/inf).
    pub fn reject(&mut self, err: f64) -> f64 {
        self.last_rejected = true;
        if err.is_finite() {
            // Plain I control here: the PI term is meaningless across a rejection.
            (self.safety * err.powf(-self.expo)).clamp(self.facmin, 1.0)
        } else {
            self.facmin
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_are_clamped_and_no_growth_after_reject() {
        let mut c = PiController::new(0.9, 0.2, 10.0, 0.04);
        assert_eq!(c.accept(0.0), 10.0);
        assert!(c.accept(1e-30) <= 10.0);
        let r = c.reject(1e6);
        assert_eq!(r, 0.2);
        assert!(c.accept(1e-8) <= 1.0);
        assert!(c.accept(1e-8) > 1.0);
        assert_eq!(c.reject(f64::NAN), 0.2);
    }
}
