//! Confidence intervals for a success fraction: the Wilson score interval, which
//! stays inside [0, 1] and is honest at 0 and n successes (unlike the normal
//! approximation, which collapses to a point there).

/// The two-sided interval at `confidence` (0.95 for 95 %) for `k` successes of
/// `n`: `(p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)`. `(0, 1)` for n = 0.
pub fn interval(k: u64, n: u64, confidence: f64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = z_two_sided(confidence);
    let (n, p) = (n as f64, k as f64 / n as f64);
    let z2 = z * z;
    let centre = p + z2 / (2.0 * n);
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    let d = 1.0 + z2 / n;
    [
        ((centre - half) / d).clamp(0.0, 1.0),
        ((centre + half) / d).clamp(0.0, 1.0),
    ]
}

/// `z` with `P(|Z| <= z) = confidence` for a standard normal `Z`.
pub fn z_two_sided(confidence: f64) -> f64 {
    normal_quantile(0.5 + 0.5 * confidence)
}

/// The standard normal quantile: Acklam's rational approximation (relative error
/// below 1.2e-9, far below what a confidence level needs).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_the_normal() {
        // Tabulated: 1.959963985 (95 %), 2.575829304 (99 %), 1.644853627 (90 %).
        for (c, z) in [
            (0.95, 1.959963985),
            (0.99, 2.575829304),
            (0.90, 1.644853627),
        ] {
            assert!((z_two_sided(c) - z).abs() < 2e-8, "{c}: {}", z_two_sided(c));
        }
        assert!((normal_quantile(0.5)).abs() < 1e-12);
        assert!((normal_quantile(1e-6) + 4.753424309).abs() < 1e-6);
    }

    #[test]
    fn wilson_against_known_values() {
        // From the closed form at z = 1.959964 (the usual table values: 95/100 gives 0.8882 … 0.9785).
        let close =
            |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 5e-5 && (a[1] - b[1]).abs() < 5e-5;
        let i = interval(0, 10, 0.95);
        assert!(close(i, [0.0, 0.277533]), "{i:?}");
        let i = interval(5, 10, 0.95);
        assert!(close(i, [0.236593, 0.763407]), "{i:?}");
        let i = interval(10, 10, 0.95);
        assert!(close(i, [0.722467, 1.0]), "{i:?}");
        let i = interval(95, 100, 0.95);
        assert!(close(i, [0.888250, 0.978456]), "{i:?}");
        assert_eq!(interval(0, 0, 0.95), [0.0, 1.0]);
        // Wider at higher confidence.
        let (a, b) = (interval(95, 100, 0.95), interval(95, 100, 0.99));
        assert!(b[0] < a[0] && b[1] > a[1]);
    }
}
