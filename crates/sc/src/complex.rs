//! Small complex helpers, tuned for the ranges the maps meet.

use num_complex::Complex64 as C;

/// e^z - 1 without cancellation for small z (one sincos, of im z / 2:
/// cos y - 1 = -2 sin^2(y/2), sin y = 2 sin(y/2) cos(y/2)).
#[inline]
pub fn expm1(z: C) -> C {
    let (sh, ch) = (0.5 * z.im).sin_cos();
    let ex = z.re.exp_m1();
    let cm1 = -2.0 * sh * sh;
    C::new(ex * (1.0 + cm1) + cm1, (ex + 1.0) * 2.0 * sh * ch)
}

/// |z| without hypot (no overflow or underflow in our ranges).
#[inline]
pub fn nrm(z: C) -> f64 {
    z.norm_sqr().sqrt()
}

/// Principal complex logarithm without hypot (|z| is neither huge nor
/// tiny here).
#[inline]
pub fn cln(z: C) -> C {
    C::new(0.5 * z.norm_sqr().ln(), atan2(z.im, z.re))
}

/// atan2(y, x) (Cephes' atan: reduction to |t| <= tan(pi/8) and a (4, 5)
/// rational approximation, within about 1 ulp of libm's), several times
/// faster than glibc's correctly rounded atan2 on the quadrature's hot path.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    if !(x.is_finite() && y.is_finite()) || (x == 0.0 && y == 0.0) {
        return y.atan2(x);
    }
    let (ax, ay) = (x.abs(), y.abs());
    // atan(ay / ax) in [0, pi/2], without forming huge ratios.
    let (t, base, extra) = if ay > 2.414_213_562_373_095 * ax {
        (-ax / ay, FRAC_PI_2, 6.123_233_995_736_766e-17)
    } else if ay > 0.66 * ax {
        ((ay - ax) / (ay + ax), FRAC_PI_4, 3.061_616_997_868_383e-17)
    } else {
        (ay / ax, 0.0, 0.0)
    };
    let z = t * t;
    let p = (((-8.750_608_600_031_904e-1 * z - 1.615_753_718_733_365e1) * z
        - 7.500_855_792_314_705e1)
        * z
        - 1.228_866_684_490_136e2)
        * z
        - 6.485_021_904_942_025e1;
    let q = ((((z + 2.485_846_490_142_306e1) * z + 1.650_270_098_316_988_5e2) * z
        + 4.328_810_604_912_903e2)
        * z
        + 4.853_903_996_359_137e2)
        * z
        + 1.945_506_571_482_614e2;
    let a = base + (t * (z * p / q) + extra + t);
    let a = if x < 0.0 { PI - a } else { a };
    if y < 0.0 || (y == 0.0 && y.is_sign_negative()) {
        -a
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atan2_matches_libm() {
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut worst = 0.0f64;
        for i in 0..200_000i32 {
            let scale = 10f64.powi(i % 13 - 6);
            let (y, x) = (next() * scale, next());
            let (a, b) = (atan2(y, x), y.atan2(x));
            worst = worst.max((a - b).abs() / b.abs().max(f64::MIN_POSITIVE));
        }
        assert!(worst < 4.5e-16, "worst relative error {worst:e}");
        for (y, x) in [
            (0.0, 1.0),
            (0.0, -1.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (-0.0, -1.0),
            (1.0, 1.0),
        ] {
            assert_eq!(atan2(y, x), f64::atan2(y, x), "({y}, {x})");
        }
    }
}
