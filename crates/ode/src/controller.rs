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
    /// `(err_old, beta, err_old^beta)` as last computed: a step whose error fell
    /// below the floor `1e-4` (a step cut short by a bound, most of a kinked image
    /// robot's) leaves `err_old` at the floor, and `powf` is the controller's cost.
    pow_memo: (u64, u64, f64),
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
            pow_memo: (f64::NAN.to_bits(), f64::NAN.to_bits(), f64::NAN),
        }
    }

    /// The controller for an error estimate of order `q` (local error `O(h^(q+1))`).
    pub fn with_order(mut self, q: u32) -> Self {
        self.expo = 1.0 / f64::from(q + 1);
        self
    }

    /// Factor for the next step after an accepted step with error `err`.
    // (`#[inline]` here and below: the integrator is generic, compiled in its
    // caller's crate, and these were calls across to this one at every step.)
    #[inline]
    pub fn accept(&mut self, err: f64) -> f64 {
        let alpha = self.expo - 0.75 * self.beta;
        let mut fac = if err > 0.0 {
            self.safety * err.powf(-alpha) * self.err_old_pow()
        } else {
            self.facmax
        };
        fac = fac.clamp(self.facmin, self.facmax);
        // Right after a rejection, growing again invites another rejection.
        if self.last_rejected {
            fac = fac.min(1.0);
        }
        self.accepted(err);
        fac
    }

    /// What [`PiController::accept`] remembers of an accepted step, without its
    /// factor: for a caller that knows the factor cannot matter (it is at most
    /// `facmax`, and a longer step is taken anyway).
    #[inline]
    pub fn accepted(&mut self, err: f64) {
        self.err_old = err.max(1e-4);
        self.last_rejected = false;
    }

    /// `err_old^beta`, the same number `powf` gives, computed once per value.
    #[inline]
    fn err_old_pow(&mut self) -> f64 {
        let key = (self.err_old.to_bits(), self.beta.to_bits());
        if (self.pow_memo.0, self.pow_memo.1) != key {
            self.pow_memo = (key.0, key.1, self.err_old.powf(self.beta));
        }
        self.pow_memo.2
    }

    /// Factor (< 1) for retrying a rejected step with error `err` (may be NaN/inf).
    #[inline]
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

    #[test]
    fn memoised_power_is_powf_bit_for_bit() {
        // Errors below the floor repeat `err_old` (memo hits), a gain changed
        // while `err_old` repeats (the memo must not answer for the old gain).
        let errs: [f64; 11] = [0.5, 1e-6, 1e-7, 1e-5, 0.3, 1e-9, 1e-9, 0.0, 2e-4, 1e-4, 0.9];
        let mut c = PiController::new(0.9, 0.2, 10.0, 0.04).with_order(2);
        let mut err_old: f64 = 1e-4;
        for (k, &e) in errs.iter().enumerate() {
            if k == 3 {
                c.beta = 0.08;
            }
            let alpha = c.expo - 0.75 * c.beta;
            let want = if e > 0.0 {
                (c.safety * e.powf(-alpha) * err_old.powf(c.beta)).clamp(c.facmin, c.facmax)
            } else {
                c.facmax
            };
            assert_eq!(c.accept(e).to_bits(), want.to_bits(), "step {k}");
            err_old = e.max(1e-4);
        }
    }

    #[test]
    fn a_free_step_past_facmax_is_what_accept_would_give() {
        // The shortcut of `dopri` for a step cut short by a bound: where
        // `h * facmax <= h_free`, `max(h * accept(err), h_free)` is `h_free` and
        // `accepted` leaves the state `accept` leaves; checked over errors from 0 to 1,
        // steps and free steps over decades, after a rejection and not.
        let mut n = 0;
        for rejected in [false, true] {
            for e in -12..=0 {
                for m in [1.0, 3.7, 9.99] {
                    let err = if e == -12 { 0.0 } else { m * 10f64.powi(e) }.min(1.0);
                    for h in [1e-9, 0.37, 2.5e3] {
                        for ratio in [9.0, 10.0, 10.0 * (1.0 + f64::EPSILON), 11.0, 1e6] {
                            let hf = h * ratio;
                            let mut a = PiController::new(0.9, 0.2, 10.0, 0.04).with_order(2);
                            if rejected {
                                a.reject(2.0);
                            }
                            let mut b = a;
                            let full = (h * a.accept(err)).max(hf);
                            if h * b.facmax <= hf {
                                b.accepted(err);
                                n += 1;
                                assert_eq!(full.to_bits(), hf.to_bits(), "{err} {h} {ratio}");
                                assert_eq!(
                                    (a.err_old.to_bits(), a.last_rejected),
                                    (b.err_old.to_bits(), b.last_rejected)
                                );
                            }
                        }
                    }
                }
            }
        }
        assert!(n > 100, "{n} cases");
    }
}
