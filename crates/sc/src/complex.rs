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
    C::new(0.5 * z.norm_sqr().ln(), z.im.atan2(z.re))
}
