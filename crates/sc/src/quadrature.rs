//! Gauss–Jacobi quadrature by Golub–Welsch (own implicit QL eigen-solver).

/// Nodes in (-1, 1) ascending, and weights for the weight (1-x)^a (1+x)^b.
#[derive(Debug, Clone)]
pub struct Rule {
    pub x: Vec<f64>,
    pub w: Vec<f64>,
    /// Weights with the left-end factor divided out: w_i / (1+x_i)^b / 2, so that
    /// integral over [s, s+h] of f = h * sum_i scaled_i * f(s + h (1+x_i)/2)
    /// when f ~ (t-s)^b near s (and a = 0).
    pub scaled: Vec<f64>,
}

impl Rule {
    pub fn jacobi(n: usize, a: f64, b: f64) -> Rule {
        let (x, w) = gauss_jacobi(n, a, b);
        let scaled = x
            .iter()
            .zip(&w)
            .map(|(&xi, &wi)| 0.5 * wi * (1.0 + xi).powf(-b) * (1.0 - xi).powf(-a))
            .collect();
        Rule { x, w, scaled }
    }
}

/// ln Gamma(x) for x > 0: recurrence up to x >= 20, then the Stirling series.
pub fn ln_gamma(mut x: f64) -> f64 {
    let mut shift = 0.0;
    while x < 20.0 {
        shift -= x.ln();
        x += 1.0;
    }
    let x2 = x * x;
    let series = 1.0 / (12.0 * x) - 1.0 / (360.0 * x * x2) + 1.0 / (1260.0 * x * x2 * x2)
        - 1.0 / (1680.0 * x * x2 * x2 * x2)
        + 1.0 / (1188.0 * x * x2 * x2 * x2 * x2);
    shift + (x - 0.5) * x.ln() - x + 0.5 * (2.0 * std::f64::consts::PI).ln() + series
}

/// Gauss–Jacobi nodes and weights on [-1, 1], weight (1-x)^a (1+x)^b, a, b > -1.
pub fn gauss_jacobi(n: usize, a: f64, b: f64) -> (Vec<f64>, Vec<f64>) {
    assert!(n >= 1 && a > -1.0 && b > -1.0);
    let ab = a + b;
    let mut d = vec![0.0; n];
    let mut e = vec![0.0; n];
    d[0] = (b - a) / (ab + 2.0);
    for (k, dk) in d.iter_mut().enumerate().skip(1) {
        let kf = k as f64;
        *dk = (b * b - a * a) / ((2.0 * kf + ab) * (2.0 * kf + ab + 2.0));
    }
    for k in 1..n {
        let kf = k as f64;
        let s = 2.0 * kf + ab;
        let beta = if k == 1 {
            4.0 * (1.0 + a) * (1.0 + b) / ((2.0 + ab).powi(2) * (3.0 + ab))
        } else {
            4.0 * kf * (kf + a) * (kf + b) * (kf + ab) / (s * s * (s + 1.0) * (s - 1.0))
        };
        e[k - 1] = beta.sqrt();
    }
    let mu0 = ((ab + 1.0) * std::f64::consts::LN_2 + ln_gamma(a + 1.0) + ln_gamma(b + 1.0)
        - ln_gamma(ab + 2.0))
    .exp();
    let mut z = vec![0.0; n];
    z[0] = 1.0;
    tridiagonal_ql(&mut d, &mut e, &mut z);
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&i, &j| d[i].total_cmp(&d[j]));
    let x = idx.iter().map(|&i| d[i]).collect();
    let w = idx.iter().map(|&i| mu0 * z[i] * z[i]).collect();
    (x, w)
}

/// Eigenvalues of the symmetric tridiagonal matrix (diagonal d, off-diagonal
/// e[i] joining i and i+1) by implicit QL with Wilkinson-type shifts; z holds
/// the first row of the eigenvector matrix (start with e_0).
fn tridiagonal_ql(d: &mut [f64], e: &mut [f64], z: &mut [f64]) {
    let n = d.len();
    if n > 0 {
        e[n - 1] = 0.0;
    }
    for l in 0..n {
        let mut iter = 0;
        loop {
            let mut m = l;
            while m + 1 < n {
                let dd = d[m].abs() + d[m + 1].abs();
                if e[m].abs() <= f64::EPSILON * dd {
                    break;
                }
                m += 1;
            }
            if m == l {
                break;
            }
            iter += 1;
            assert!(iter < 60, "QL did not converge");
            let mut g = (d[l + 1] - d[l]) / (2.0 * e[l]);
            let mut r = g.hypot(1.0);
            g = d[m] - d[l] + e[l] / (g + r.copysign(g));
            let (mut s, mut c, mut p) = (1.0, 1.0, 0.0);
            let mut deflated = false;
            for i in (l..m).rev() {
                let f = s * e[i];
                let b = c * e[i];
                r = f.hypot(g);
                e[i + 1] = r;
                if r == 0.0 {
                    d[i + 1] -= p;
                    e[m] = 0.0;
                    deflated = true;
                    break;
                }
                s = f / r;
                c = g / r;
                g = d[i + 1] - p;
                r = (d[i] - g) * s + 2.0 * c * b;
                p = s * r;
                d[i + 1] = g + p;
                g = c * r - b;
                let zf = z[i + 1];
                z[i + 1] = s * z[i] + c * zf;
                z[i] = c * z[i] - s * zf;
            }
            if deflated {
                continue;
            }
            d[l] -= p;
            e[l] = g;
            e[m] = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legendre_two_points() {
        let (x, w) = gauss_jacobi(2, 0.0, 0.0);
        assert!((x[1] - 1.0 / 3f64.sqrt()).abs() < 1e-15 && (x[0] + x[1]).abs() < 1e-15);
        assert!((w[0] - 1.0).abs() < 1e-14 && (w[1] - 1.0).abs() < 1e-14);
    }

    #[test]
    fn jacobi_integrates_polynomials_exactly() {
        // int_{-1}^{1} (1+x)^b x^2 dx with b = -0.5 via the substitution u = 1+x:
        // int_0^2 u^b (u-1)^2 du = 2^{b+3}/(b+3) - 2 * 2^{b+2}/(b+2) + 2^{b+1}/(b+1).
        for &b in &[-0.5, -0.75, 0.5, 0.3] {
            let (x, w) = gauss_jacobi(6, 0.0, b);
            let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x * x).sum();
            let exact = 2f64.powf(b + 3.0) / (b + 3.0) - 2.0 * 2f64.powf(b + 2.0) / (b + 2.0)
                + 2f64.powf(b + 1.0) / (b + 1.0);
            assert!((q - exact).abs() < 1e-13, "b={b}: {q} vs {exact}");
        }
    }

    #[test]
    fn gamma_values() {
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-14);
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-14);
    }
}
