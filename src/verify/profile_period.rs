//! The exact period of a ray in a one-dimensional index profile `n(s)`, for a
//! `period across` law (docs/physics.md §4). Along the axis the profile does not vary
//! along, `β = n cos θ` is conserved (θ the heading from that axis), and a robot's
//! time is its optical path over `k`: `dt = n dℓ / k = n² ds / (k √(n² − β²))`. Out
//! and back between the turning points `s₋ < 0 < s₊` where `n = β`,
//!
//! ```text
//! T = (2 / k) ∫ n² / √(n² − β²) ds   over [s₋, s₊].
//! ```
//!
//! With `s = c + h sin φ` (`c`, `h` the midpoint and half-width of the turning points)
//! the inverse square roots at the turning points cancel against `ds = h cos φ dφ`;
//! over the whole circle, `T = (1 / k) ∫₀^{2π} n² h |cos φ| / √(n² − β²) dφ` has a
//! smooth periodic integrand, on which the midpoint rule converges geometrically.

use std::f64::consts::PI;

/// The period (s) of a ray starting at `s = 0` of the profile `n` with invariant
/// `beta`, at speed calibration `k` (µm/s, `s` in µm). The turning points are
/// bracketed in steps of `step` (a fraction of the profile's length scale, so that
/// no dip below `beta` is stepped over) up to `reach` either side, then bisected to
/// the last bit. `None` if the ray does not turn on both sides within `reach`, has no
/// width, or the quadrature has not converged (successive estimates within 1e-13, or
/// within 1e-10 at 2¹⁸ nodes, where a profile with a kink (a band's rim) converges
/// algebraically, or within 1e-10 before they stop agreeing better: the
/// profile's rounding).
pub fn period(n: impl Fn(f64) -> f64, beta: f64, k: f64, step: f64, reach: f64) -> Option<f64> {
    let hi = turning_point(&n, beta, 1.0, step, reach)?;
    let lo = turning_point(&n, beta, -1.0, step, reach)?;
    let (c, h) = (0.5 * (hi + lo), 0.5 * (hi - lo));
    if h.is_nan() || h <= 0.0 {
        return None;
    }
    let (mut last, mut change): (Option<f64>, f64) = (None, f64::INFINITY);
    // Multiples of 4 nodes: none falls on a turning point (φ = ±π/2).
    let mut nodes = 64;
    while nodes <= 1 << 18 {
        let mut sum = 0.0;
        for j in 0..nodes {
            let phi = 2.0 * PI * (j as f64 + 0.5) / nodes as f64;
            let v = n(c + h * phi.sin());
            // (n − β)(n + β): n − β is small near the turning points.
            let d = (v - beta) * (v + beta);
            if d.is_nan() || d <= 0.0 {
                return None;
            }
            sum += v * v * h * phi.cos().abs() / d.sqrt();
        }
        let t = sum * 2.0 * PI / nodes as f64 / k;
        if let Some(p) = last {
            let next = (t - p).abs() / t.abs();
            // Agreeing to 1e-10 and then less: the estimates have reached the
            // profile's rounding (a profile read off its axes, e.g. across a tilted
            // channel, is noisy at 1e-16, and the turning points amplify it).
            if next > change && change <= 1e-10 {
                return Some(p);
            }
            change = next;
        }

        if change <= 1e-13 {
            return Some(t);
        }
        last = Some(t);
        nodes *= 2;
    }
    last.filter(|_| change <= 1e-10)
}

/// The first `s` in direction `dir` (±1) where `n(s)` drops below `beta`: the last
/// point with `n ≥ beta` (so the quadrature's nodes, inside, see `n > beta`).
fn turning_point(
    n: &impl Fn(f64) -> f64,
    beta: f64,
    dir: f64,
    step: f64,
    reach: f64,
) -> Option<f64> {
    let mut inside = 0.0;
    loop {
        let next = inside + step;
        if next > reach {
            return None;
        }
        // A profile that stops being a number turns the ray too.
        let v = n(dir * next);
        if v.is_nan() || v < beta {
            let (mut a, mut b) = (inside, next);
            loop {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    return Some(dir * a);
                }
                if n(dir * m) >= beta {
                    a = m;
                } else {
                    b = m;
                }
            }
        }
        inside = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_medium_has_the_closed_form_period() {
        // n² = 1 − a² s² (an exact harmonic medium in n²): n² / √(n² − β²) integrates
        // in closed form, T = (2 / k) [π (1 + β²) / (2 a)] over the turning points
        // ±√(1 − β²) / a. (For β → 1 this is the paraxial 2π / (a k).)
        let (a, k) = (2e-3, 10.0);
        for beta in [0.99, 0.9, 0.5, 0.1] {
            let want = PI * (1.0 + beta * beta) / (a * k);
            let got = period(|s| (1.0 - a * a * s * s).max(0.0).sqrt(), beta, k, 2.0, 1e5).unwrap();
            assert!(
                (got / want - 1.0).abs() < 1e-12,
                "beta {beta}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn a_start_off_the_profile_s_centre_finds_both_turning_points() {
        // The same medium centred at s0: a ray starting at s = 0 has its turning
        // points at s0 ± √(1 − β²) / a, unevenly either side.
        let (a, k, s0) = (2e-3, 10.0, 150.0);
        for beta in [0.9, 0.6] {
            let want = PI * (1.0 + beta * beta) / (a * k);
            let n = |s: f64| (1.0 - a * a * (s - s0) * (s - s0)).max(0.0).sqrt();
            // β must not exceed n at the start.
            assert!(n(0.0) >= beta);
            let got = period(n, beta, k, 2.0, 1e5).unwrap();
            assert!(
                (got / want - 1.0).abs() < 1e-12,
                "beta {beta}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn an_asymmetric_profile_uses_both_turning_points() {
        // Two harmonic halves of different widths: each half period is the
        // symmetric period of its side over two.
        let (a1, a2, k, beta) = (1e-3, 3e-3, 1.0, 0.8);
        let n = |s: f64| {
            let a = if s > 0.0 { a1 } else { a2 };
            (1.0 - a * a * s * s).max(0.0).sqrt()
        };
        let half = |a: f64| PI * (1.0 + beta * beta) / (2.0 * a * k);
        let got = period(n, beta, k, 1.0, 1e5).unwrap();
        let want = half(a1) + half(a2);
        // A kink in n at s = 0: the midpoint rule converges algebraically there.
        assert!((got / want - 1.0).abs() < 1e-9, "{got} vs {want}");
    }

    /// Complete elliptic integrals `K(m)` and `E(m)` (parameter `m = k²`), by the
    /// arithmetic-geometric mean: `K = π / (2 M)`, `E = K (1 − Σ 2ⁿ⁻¹ cₙ²)`.
    fn elliptic_ke(m: f64) -> (f64, f64) {
        let (mut a, mut b, mut c) = (1.0f64, (1.0 - m).sqrt(), m.sqrt());
        let (mut sum, mut w) = (0.5 * c * c, 0.5);
        // Quadratic convergence; a and b may end an ulp apart, so stop on c's size.
        while c > 1e-15 * a {
            (a, b, c) = (0.5 * (a + b), (a * b).sqrt(), 0.5 * (a - b));
            w *= 2.0;
            sum += w * c * c;
        }
        let k = PI / (2.0 * a);
        (k, k * (1.0 - sum))
    }

    #[test]
    fn a_grin_channel_has_its_elliptic_period() {
        // n = 1 − a s² (`grin3` across its axis, a = A / 2): n ∓ β = a (s±² − s²)
        // with s₋² = (1 − β) / a, s₊² = (1 + β) / a; s = s₋ sin φ turns the period
        // into T = 4 / (k √(a (1 + β))) ∫₀^{π/2} (1 − q sin²φ)² / √(1 − m sin²φ) dφ,
        // q = 1 − β, m = q / (1 + β), whose three terms are K, (K − E) / m and
        // ((2 + m) K − 2 (1 + m) E) / (3 m²). Paraxially (β → 1) 2π / (k √A).
        let k = 7.0;
        for (big_a, beta) in [(1.0, 0.95), (1.0, 0.9), (0.3, 0.8), (2.0, 0.6)] {
            let a: f64 = big_a / 2.0;
            let (q, m) = (1.0 - beta, (1.0 - beta) / (1.0 + beta));
            let (ke, ee) = elliptic_ke(m);
            let i1 = (ke - ee) / m;
            let i2 = ((2.0 + m) * ke - 2.0 * (1.0 + m) * ee) / (3.0 * m * m);
            let want = 4.0 / (k * (a * (1.0 + beta)).sqrt()) * (ke - 2.0 * q * i1 + q * q * i2);
            let got = period(|s| 1.0 - a * s * s, beta, k, 1.0 / 256.0, 64.0).unwrap();
            assert!(
                (got / want - 1.0).abs() < 1e-11,
                "A {big_a}, beta {beta}: {got} vs {want}"
            );
        }
        // The paraxial limit, as a check of the closed form itself.
        let (ke, _) = elliptic_ke(0.0);
        assert!((ke - PI / 2.0).abs() < 1e-15);
    }

    #[test]
    fn a_ray_that_does_not_turn_has_no_period() {
        assert_eq!(period(|s: f64| 1.0 + s * s, 0.5, 1.0, 0.1, 100.0), None);
        assert_eq!(period(|s: f64| 1.0 - s, 0.5, 1.0, 0.1, 100.0), None);
    }
}
