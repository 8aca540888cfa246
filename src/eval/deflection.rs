//! Exact constant-deflection lens: the index `n(r)` that turns every ray
//! crossing the lens by the same angle `theta`.
//!
//! Defined implicitly by `ln n = (theta / pi) * acosh(1 / (n r))` for
//! `n >= 1`, `n r <= 1`. With `k = theta / pi` and `y = acosh(1 / (n r))`
//! (so `ln n = k y`) the equation becomes explicit in `r`:
//!
//! ```text
//! 1 / r = e^{k y} cosh y      i.e.   H(y) = k y + ln cosh y + ln r = 0.
//! ```
//!
//! `H` is increasing (`H' = k + tanh y >= k`) and convex (`H'' = sech^2 y`)
//! with `H(0) = ln r < 0`, so the root is unique and a bracketed Halley
//! iteration converges from explicit bounds. Working in `y` avoids the
//! infinite slope of `acosh` at the rim (`r -> 1`, `n -> 1`), where the
//! equation written in `n` is ill-conditioned.

use std::f64::consts::{LN_2, PI};

/// Index of the exact constant-deflection lens and its partial derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deflection {
    pub n: f64,
    pub dn_dtheta: f64,
    pub dn_dr: f64,
}

/// n and its partial derivatives (dn/dtheta, dn/dr), to full double precision.
///
/// `theta` is the deflection angle in radians, meaningful for a lens in
/// `(0, 2 pi]`; the equation is solved for any finite `theta >= 0`
/// (`theta = 0` gives `n = 1`, with the limit `dn/dtheta = acosh(1/r) / pi`).
/// `r` is the radius over the lens radius.
///
/// Outside the domain:
/// - `r >= 1` (outside the rim): `n = 1`, both derivatives 0. `n` is
///   continuous at the rim; `dn/dr` jumps from -1 (inside) to 0.
/// - `r <= 0` (the centre, where `n -> inf`): `n = +inf`,
///   `dn/dtheta = +inf`, `dn/dr = -inf` (for `theta = 0`: `n = 1`,
///   `dn/dr = 0`, `dn/dtheta = +inf`). Callers should clamp `r` to a tiny
///   positive value; every positive `r`, even subnormal, gives finite `n`.
/// - `theta` negative, infinite or NaN, or `r` NaN: all fields NaN.
pub fn deflection(theta: f64, r: f64) -> Deflection {
    if !(theta.is_finite() && theta >= 0.0) || r.is_nan() {
        return Deflection {
            n: f64::NAN,
            dn_dtheta: f64::NAN,
            dn_dr: f64::NAN,
        };
    }
    if r >= 1.0 {
        return Deflection {
            n: 1.0,
            dn_dtheta: 0.0,
            dn_dr: 0.0,
        };
    }
    if r <= 0.0 {
        let zero_theta = theta == 0.0;
        return Deflection {
            n: if zero_theta { 1.0 } else { f64::INFINITY },
            dn_dtheta: f64::INFINITY,
            dn_dr: if zero_theta { 0.0 } else { f64::NEG_INFINITY },
        };
    }
    let k = theta / PI;
    let (Root { y, tanh_y }, _) = solve(k, -r.ln());
    let n = (k * y).exp();
    // Implicit function theorem on H(y; k, r) = 0 with ln n = k y:
    //   dy/dr = -1 / (r H'),  dy/dk = -y / H',  H' = k + tanh y.
    let dh = k + tanh_y;
    Deflection {
        n,
        dn_dtheta: n * y * tanh_y / (dh * PI),
        dn_dr: -n * k / (r * dh),
    }
}

/// Root `y` of `k y + ln cosh y = eps`, with `tanh y` at that root.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Root {
    pub(crate) y: f64,
    pub(crate) tanh_y: f64,
}

/// `(ln cosh y, tanh y)` for `y >= 0`, both to full relative precision.
#[inline]
fn ln_cosh_tanh(y: f64) -> (f64, f64) {
    if y < 1.0 {
        // cosh y - 1 = m^2 / (2 (1 + m)) with m = e^y - 1: no cancellation
        // as y -> 0, which is where the rim values come from.
        // tanh y = (e^{2y} - 1) / (e^{2y} + 1); one shared division.
        let m = y.exp_m1();
        let e2m1 = m * (2.0 + m);
        let e2p1 = e2m1 + 2.0;
        let inv = 1.0 / (2.0 * (1.0 + m) * e2p1);
        ((m * m * e2p1 * inv).ln_1p(), 2.0 * (1.0 + m) * e2m1 * inv)
    } else {
        // ln cosh y = y - ln 2 + ln(1 + e^{-2y}); no overflow for large y.
        let e = (-2.0 * y).exp();
        (y - LN_2 + e.ln_1p(), (1.0 - e) / (1.0 + e))
    }
}

/// Solve `k y + ln cosh y = eps` for `y > 0`, given `k >= 0`, `eps > 0`;
/// also returns the number of evaluations used.
///
/// Halley's method inside a bracket that always holds the root; a step that
/// leaves the bracket is replaced by bisection, so convergence is
/// guaranteed within `MAX_ITER` evaluations.
pub(crate) fn solve(k: f64, eps: f64) -> (Root, u32) {
    // Bounds from min(y^2/2, y) >= ln cosh y >= max(y - ln 2, 0):
    // H(lo) <= 0 <= H(hi).
    let lo = (2.0 * eps / (k + (k * k + 2.0 * eps).sqrt())).max(eps / (1.0 + k));
    let mut hi = (eps + LN_2) / (1.0 + k);
    if k > 0.0 {
        hi = hi.min(eps / k);
    }
    // Start from the bound that is tight in its own regime: the quadratic
    // lower bound for small y, the linear upper bound for large y.
    let start = if lo < 1.0 { lo } else { hi };
    solve_from(k, eps, lo, hi, start)
}

/// The safeguarded iteration of [`solve`] from any start, within the
/// bracket `[lo, hi]`, which must hold the root (split out so tests can
/// force the bisection fallback).
fn solve_from(k: f64, eps: f64, mut lo: f64, mut hi: f64, start: f64) -> (Root, u32) {
    const MAX_ITER: u32 = 200;
    let mut y = start.clamp(lo, hi);
    for it in 0..MAX_ITER {
        let (lc, t) = ln_cosh_tanh(y);
        let h = k * y + lc - eps;
        if h < 0.0 {
            lo = y;
        } else if h > 0.0 {
            hi = y;
        } else {
            return (Root { y, tanh_y: t }, it + 1);
        }
        let d1 = k + t;
        let d2 = 1.0 - t * t;
        // Halley: (h / d1) / (1 - h d2 / (2 d1^2)), with one division.
        let step = 2.0 * h * d1 / (2.0 * d1 * d1 - h * d2);
        let next = y - step;
        if step.abs() <= 3e-6 * y {
            // Halley's error is cubic in the step (relative error below
            // (step/y)^3 / 4 < 1e-17), so `next` is final; the clamp only
            // matters at the last ulp. Move tanh to it by its Taylor series
            // (error O(step^3)) rather than another evaluation.
            let next = next.clamp(lo, hi);
            let s = next - y;
            let tanh_y = t + d2 * s - t * d2 * s * s;
            return (Root { y: next, tanh_y }, it + 1);
        }
        y = if next > lo && next < hi {
            next
        } else if hi > 4.0 * lo {
            // Geometric bisection: the bracket can span many decades.
            (lo * hi).sqrt()
        } else {
            0.5 * (lo + hi)
        };
        if hi - lo <= 2.0 * f64::EPSILON * hi || it + 1 == MAX_ITER {
            // Bracket exhausted (never seen: Halley exits within 3).
            let (_, t) = ln_cosh_tanh(y);
            return (Root { y, tanh_y: t }, it + 2);
        }
    }
    unreachable!("the loop returns by its last iteration")
}

#[cfg(test)]
mod tests {
    use super::*;

    const THETAS: [f64; 12] = [
        1e-3,
        0.01,
        0.1,
        PI / 4.0,
        1.0,
        PI / 2.0,
        2.0,
        PI,
        4.0,
        1.5 * PI,
        6.0,
        2.0 * PI,
    ];

    /// r values over (0, 1): the required extremes plus log- and
    /// linearly-spaced points.
    fn radii() -> Vec<f64> {
        let mut rs = vec![
            1e-300,
            1e-12,
            1e-6,
            0.5,
            0.9,
            0.999999,
            1.0 - 1e-9,
            1.0 - 1e-12,
            1.0 - f64::EPSILON,
        ];
        for i in 0..=120 {
            rs.push(10f64.powf(-12.0 + 12.0 * i as f64 / 121.0));
            rs.push(1.0 - 10f64.powf(-12.0 + 11.0 * i as f64 / 121.0));
        }
        for i in 1..100 {
            rs.push(i as f64 / 100.0);
        }
        rs
    }

    /// acosh(1 + d), accurate for small d (the rim) and large d (the centre).
    fn acosh_1p(d: f64) -> f64 {
        (d + d.sqrt() * (2.0 + d).sqrt()).ln_1p()
    }

    /// ln cosh y through sinh, a different formula from the solver's.
    fn ln_cosh_ref(y: f64) -> f64 {
        let s = (0.5 * y).sinh();
        (2.0 * s * s).ln_1p()
    }

    /// Residual of the defining equation in u = ln n:
    /// F(u) = u - k acosh(e^{-u} / r), with x - 1 = (e^{-u} - r) / r formed
    /// from expm1 and the exact 1 - r so the rim does not cancel.
    fn residual_u(k: f64, r: f64, u: f64) -> f64 {
        let xm1 = if r < 0.5 {
            // x is well above 1 here; e^{-u} may be tiny next to 1 - r.
            (-u).exp() / r - 1.0
        } else {
            ((-u).exp_m1() + (1.0 - r)) / r
        };
        assert!(xm1 >= -1e-15, "n r > 1: x - 1 = {xm1}");
        u - k * acosh_1p(xm1.max(0.0))
    }

    fn ln_n_internal(theta: f64, r: f64) -> f64 {
        let k = theta / PI;
        k * solve(k, -r.ln()).0.y
    }

    #[test]
    fn residual_small_on_grid() {
        let mut worst_f = 0f64;
        let mut worst_g = 0f64;
        for &theta in &THETAS {
            let k = theta / PI;
            for &r in &radii() {
                let d = deflection(theta, r);
                assert!(d.n.is_finite() && d.n >= 1.0, "n({theta}, {r}) = {}", d.n);
                // The equation in the solver's full-precision u = ln n.
                let f = residual_u(k, r, ln_n_internal(theta, r));
                assert!(f.abs() < 1e-12, "F residual {f:e} at theta={theta} r={r}");
                worst_f = worst_f.max(f.abs());
                // The equation in the r-scaled form on the returned n:
                // ln r + ln n + ln cosh(ln n / k) = 0. (In the u-form the
                // returned n is too coarse at the rim: F' ~ k^2 / ln n.)
                let u = d.n.ln();
                let g = r.ln() + u + ln_cosh_ref(u / k);
                assert!(g.abs() < 1e-12, "G residual {g:e} at theta={theta} r={r}");
                worst_g = worst_g.max(g.abs());
            }
        }
        println!("worst |F| = {worst_f:e}, worst |G| = {worst_g:e}");
    }

    /// The early Halley exit keeps full precision: compare y (and n) with
    /// a 200-step bisection on k y + ln cosh y = -ln r, whose sign changes
    /// within a few ulp of the true root.
    #[test]
    fn matches_bisection_to_ulps() {
        let (mut worst_y, mut worst_n) = (0f64, 0f64);
        for &theta in &THETAS {
            let k = theta / PI;
            for &r in &radii() {
                let eps = -r.ln();
                let (mut lo, mut hi) = (0.0f64, 2.0 * (eps + 1.0));
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if k * mid + ln_cosh_ref(mid) < eps {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let y_ref = 0.5 * (lo + hi);
                let y = solve(k, eps).0.y;
                let n_ref = (k * y_ref).exp();
                worst_y = worst_y.max(((y - y_ref) / y_ref).abs());
                // exp turns an ulp of ln n into ln n ulps of n.
                let cond = n_ref.ln().max(1.0);
                worst_n = worst_n.max(((deflection(theta, r).n - n_ref) / n_ref).abs() / cond);
            }
        }
        println!("worst relative error: y {worst_y:e}, n / max(1, ln n) {worst_n:e}");
        assert!(worst_y < 1e-14 && worst_n < 1e-14);
    }

    #[test]
    fn converges_from_bad_starts() {
        // Far starts and a loose bracket make Halley leave the bracket, so
        // the bisection fallback runs; it must reach the same root.
        for &theta in &THETAS {
            let k = theta / PI;
            for eps in [1e-12, 1e-3, 0.7, 30.0, 690.0] {
                let (good, _) = solve(k, eps);
                for start in [1e-300, 1e-9, 0.5 * good.y, 3.0 * good.y, 1e3, 1e300] {
                    let (root, evals) = solve_from(k, eps, 1e-300, 1e300, start);
                    assert!(evals < 200, "theta={theta} eps={eps} start={start}");
                    let e = ((root.y - good.y) / good.y).abs();
                    assert!(e < 1e-15, "theta={theta} eps={eps} start={start}: {e:e}");
                    assert!(((root.tanh_y - good.tanh_y) / good.tanh_y).abs() < 1e-14);
                }
            }
        }
    }

    #[test]
    fn iterations_bounded() {
        let mut worst = 0;
        for &theta in &THETAS {
            for &r in &radii() {
                worst = worst.max(solve(theta / PI, -r.ln()).1);
            }
        }
        println!("max evaluations {worst}");
        assert!(worst <= 4, "{worst} evaluations");
    }

    #[test]
    fn eaton_at_pi() {
        for &r in &radii() {
            let n = deflection(PI, r).n;
            let eaton = (2.0 / r - 1.0).sqrt();
            assert!(
                ((n - eaton) / eaton).abs() < 1e-13,
                "r={r}: {n} vs Eaton {eaton}"
            );
        }
    }

    #[test]
    fn quartic_at_half_pi() {
        // n^2 = x + sqrt(x^2 - 1), x = 1/(n r), squares to n^4 - 2 n^2 x + 1
        // = 0, i.e. r = 2 n / (1 + n^4) (n^2 >= x holds for n >= 1). That
        // form is well conditioned at the rim, where sqrt(x^2 - 1) is not.
        let r_of = |n: f64| 2.0 / (1.0 / n + n.powi(3));
        for &r in &radii() {
            let n = deflection(PI / 2.0, r).n;
            // The unsquared identity itself, where it is well conditioned.
            if r < 0.99 {
                let x = 1.0 / (n * r);
                let rhs = x + (x - 1.0).sqrt() * (x + 1.0).sqrt();
                assert!(((n * n - rhs) / rhs).abs() < 1e-12, "r={r}");
            }
            // Independent root by bisection: r_of decreases for n >= 1.
            let (mut lo, mut hi) = (1.0f64, 2.0f64);
            while r_of(hi) > r {
                hi *= 2.0;
            }
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if r_of(mid) > r {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let n_ref = 0.5 * (lo + hi);
            assert!(((n - n_ref) / n_ref).abs() < 1e-13, "r={r}: {n} vs {n_ref}");
        }
    }

    /// Central difference with one Richardson step (error O(h^4)). The step
    /// is rounded to a power of two so that x +- h are exact: near r = 1 a
    /// rounded x + h would misstate the step by ulp / h.
    fn diff(f: impl Fn(f64) -> f64, x: f64, h: f64) -> f64 {
        let h = h.log2().floor().exp2();
        let d = |h: f64| (f(x + h) - f(x - h)) / (2.0 * h);
        (4.0 * d(0.5 * h) - d(h)) / 3.0
    }

    #[test]
    fn derivatives_match_differences() {
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        let mut worst = 0f64;
        let mut skipped = 0;
        let mut checked_n = 0;
        let mut series = 0;
        for &theta in &THETAS {
            let k = theta / PI;
            for &r in &radii() {
                // Below 1e-200 only overflow of dn/dr is left to see; within
                // 1e-13 of the rim no step fits between r and 1 in f64.
                if !(1e-200..1.0 - 1e-13).contains(&r) {
                    continue;
                }
                let d = deflection(theta, r);
                let eps = -r.ln();
                // ln n varies on the scale of r (centre) and of
                // max(1 - r, k^2) near the rim.
                let hr = (1e-3 * r * eps.max(k * k).min(1.0)).min(0.25 * (1.0 - r));
                let ht = 1e-3 * theta;
                // d ln n / dr and d ln n / dtheta: ln n from the solver keeps
                // full relative precision where n - 1 does not.
                let fr = diff(|x| ln_n_internal(theta, x), r, hr);
                let ft = diff(|x| ln_n_internal(x, r), theta, ht);
                let er = rel(d.dn_dr / d.n, fr);
                assert!(
                    er < 1e-7,
                    "dn/dr theta={theta} r={r}: {} vs {fr}",
                    d.dn_dr / d.n
                );
                // At the rim ln n ~ eps hardly depends on theta, so the
                // quotient drowns in its own rounding eps |ln n| / (h |d/dth|).
                // There (eps < 1e-3 k^2) use the series of k y + ln cosh y
                // = eps instead: ln n = eps - eps^2/(2k^2) + eps^3/(2k^4)
                // + eps^4 (1/(12 k^4) - 5/(8 k^6)) + ..., differentiated in k.
                let et = if eps < 1e-3 * k * k {
                    series += 1;
                    let q = eps / (k * k);
                    let du_dk =
                        eps * q / k * (1.0 - 2.0 * q + 3.75 * q * q - eps * eps / (3.0 * k * k));
                    rel(d.dn_dtheta / d.n, du_dk / PI)
                } else if f64::EPSILON * d.n.ln() / (ht * ft.abs()) < 1e-8 {
                    rel(d.dn_dtheta / d.n, ft)
                } else {
                    skipped += 1;
                    0.0
                };
                assert!(
                    et < 1e-7,
                    "dn/dth theta={theta} r={r}: {}",
                    d.dn_dtheta / d.n
                );
                worst = worst.max(et);
                worst = worst.max(er);
                // The public n itself, where its quotients resolve 1e-9.
                let gr = diff(|x| deflection(theta, x).n, r, hr);
                if f64::EPSILON * d.n / (hr * gr.abs()) < 1e-9 {
                    let e = rel(d.dn_dr, gr);
                    assert!(
                        e < 1e-7,
                        "n: dn/dr theta={theta} r={r}: {} vs {gr}",
                        d.dn_dr
                    );
                    checked_n += 1;
                }
                let gt = diff(|x| deflection(x, r).n, theta, ht);
                if f64::EPSILON * d.n / (ht * gt.abs()) < 1e-9 {
                    let e = rel(d.dn_dtheta, gt);
                    assert!(
                        e < 1e-7,
                        "n: dn/dth theta={theta} r={r}: {} vs {gt}",
                        d.dn_dtheta
                    );
                    checked_n += 1;
                }
            }
        }
        println!(
            "worst relative derivative error {worst:e}; dn/dtheta by series at {series} \
             points, unchecked at {skipped}; {checked_n} direct-n checks"
        );
        assert_eq!(skipped, 0);
    }

    #[test]
    fn monotone_and_continuous_at_rim() {
        for &theta in &THETAS {
            let mut prev = f64::INFINITY;
            for i in 1..=10_000 {
                let r = i as f64 / 10_000.0;
                let n = deflection(theta, r).n;
                assert!(n < prev || (n == 1.0 && prev == 1.0), "theta={theta} r={r}");
                assert!(n > 1.0 || r == 1.0);
                prev = n;
            }
            assert_eq!(deflection(theta, 1.0).n, 1.0);
            assert_eq!(deflection(theta, 1.5).n, 1.0);
            // Inside the rim 0 < n - 1 <= (1 - r), and dn/dr -> -1 once
            // 1 - r << (theta/pi)^2 (before that ln n ~ theta/pi sqrt(2(1-r))).
            let k2 = (theta / PI).powi(2);
            for delta in [1e-6, 1e-9, 1e-12, 1e-15] {
                let r = 1.0 - delta;
                let d = deflection(theta, r);
                // (1 - r is exact; n - 1 is within an ulp of 1.)
                assert!(d.n > 1.0 && d.n - 1.0 <= 1.01 * (1.0 - r) + f64::EPSILON);
                if delta < 1e-4 * k2 {
                    assert!((d.dn_dr + 1.0).abs() < 1e-3, "theta={theta}: {}", d.dn_dr);
                }
            }
        }
    }

    #[test]
    fn domain_edges() {
        let d = deflection(1.0, 0.0);
        assert_eq!(
            (d.n, d.dn_dtheta, d.dn_dr),
            (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY)
        );
        assert_eq!(deflection(1.0, -1.0).n, f64::INFINITY);
        assert_eq!(
            deflection(1.0, 2.0),
            Deflection {
                n: 1.0,
                dn_dtheta: 0.0,
                dn_dr: 0.0
            }
        );
        assert!(deflection(-1.0, 0.5).n.is_nan());
        assert!(deflection(f64::NAN, 0.5).n.is_nan());
        assert!(deflection(1.0, f64::NAN).n.is_nan());
        // theta = 0: no lens, with the limiting dn/dtheta = acosh(1/r)/pi.
        let d = deflection(0.0, 0.5);
        assert_eq!(d.n, 1.0);
        assert!((d.dn_dtheta - 2f64.acosh() / PI).abs() < 1e-15);
        // Extreme but valid inputs stay finite.
        for theta in [0.0, 1e-300, 1e-3, 2.0 * PI] {
            for r in [f64::MIN_POSITIVE, 5e-324, 1.0 - f64::EPSILON / 2.0] {
                let d = deflection(theta, r);
                assert!(
                    d.n.is_finite() && d.n >= 1.0 && !d.dn_dtheta.is_nan() && !d.dn_dr.is_nan()
                );
            }
        }
    }

    /// Deflection angle (radians, magnitude) of a ray with impact parameter
    /// b through the radially symmetric lens n(r) (n = 1 for r >= 1), from
    /// the Bouguer invariant n r sin(angle) = b: the ray sweeps
    /// Phi = int_{r_min}^inf b dr / (r sqrt(n^2 r^2 - b^2)) between its
    /// turning point and infinity, and turns by |2 Phi - pi|.
    fn ray_deflection(n: impl Fn(f64) -> f64, b: f64) -> f64 {
        // Turning point n(r_min) r_min = b (n r increases with r).
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if n(mid) * mid < b {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let rm = 0.5 * (lo + hi);
        // r = rm + (1 - rm) t^2 removes the 1/sqrt(r - rm) endpoint
        // singularity; the integrand is then smooth on [0, 1].
        let w = 1.0 - rm;
        let f = |t: f64| {
            if t == 0.0 {
                // Limit t / sqrt(n^2 r^2 - b^2) -> 1 / sqrt(w d(n^2 r^2)/dr).
                let h = 1e-7 * w;
                let q = |r: f64| (n(r) * r).powi(2);
                let slope = (q(rm + h) - q(rm)) / h;
                return 2.0 * w * b / (rm * (w * slope).sqrt());
            }
            let r = rm + w * t * t;
            let nr = n(r) * r;
            2.0 * w * t * b / (r * ((nr - b) * (nr + b)).sqrt())
        };
        // Composite Simpson on t.
        let m = 4000;
        let h = 1.0 / m as f64;
        let mut sum = f(0.0) + f(1.0);
        for i in 1..m {
            sum += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        // Outside the rim: int_1^inf b dr / (r sqrt(r^2 - b^2)) = asin b.
        let phi = sum * h / 3.0 + b.asin();
        (2.0 * phi - PI).abs()
    }

    #[test]
    fn rays_turn_by_theta() {
        for deg in [45.0f64, 90.0, 180.0, 270.0, 360.0] {
            let theta = deg.to_radians();
            let mut worst = 0f64;
            for i in 1..=9 {
                let b = i as f64 / 10.0;
                let chi = ray_deflection(|r| deflection(theta, r).n, b).to_degrees();
                assert!((chi - deg).abs() < 0.01, "theta {deg}, b {b}: {chi}");
                worst = worst.max((chi - deg).abs());
            }
            println!(
                "exact {deg} deg: worst |deflection - theta| = {worst:.2e} deg over b = 0.1..0.9"
            );
        }
    }

    /// Kim 2012's approximation to the same lens.
    fn kim(theta: f64, r: f64) -> f64 {
        if r >= 1.0 {
            1.0
        } else {
            (2.0 / r - 1.0).powf(theta / (theta + PI))
        }
    }

    #[test]
    fn kim_approximation_misses_at_90() {
        let expect = [
            (0.1, 91.7),
            (0.3, 92.8),
            (0.5, 91.7),
            (0.7, 87.2),
            (0.9, 70.8),
        ];
        for (b, want) in expect {
            let chi = ray_deflection(|r| kim(PI / 2.0, r), b).to_degrees();
            println!("Kim 90 deg, b = {b}: {chi:.4} deg");
            assert!((chi - want).abs() < 0.1, "b {b}: {chi} vs {want}");
        }
        // At 180 deg it is the Eaton lens, hence exact.
        let chi = ray_deflection(|r| kim(PI, r), 0.5).to_degrees();
        assert!((chi - 180.0).abs() < 0.01);
    }
}
