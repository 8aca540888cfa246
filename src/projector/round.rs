//! Rounding a gray level to an integer without a libm call.

/// `x.round()` (half away from zero) for the levels of one pixel, without a libm
/// call: for `0 < x < 2^32` the integer part is exact and so is `x - t`.
/// Anything else (zeros, whose sign `f64::round` keeps, and NaN) takes
/// `f64::round`.
#[inline]
pub fn round(x: f64) -> f64 {
    if x > 0.0 && x < 4_294_967_296.0 {
        let t = f64::from(x as u32);
        // Without a branch: the fraction is as likely above a half as below.
        t + f64::from(u8::from(x - t >= 0.5))
    } else {
        x.round()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every half level of both depths and its neighbours, and the values
    /// outside the fast path, round as `f64::round` does.
    #[test]
    fn the_fast_round_is_f64_round() {
        let mut xs = vec![
            0.0,
            -0.0,
            -0.5,
            0.49999999999999994,
            1e-300,
            4_294_967_295.5,
            4_294_967_296.0,
            1e20,
            f64::NAN,
            f64::INFINITY,
        ];
        for g in 0..=65536u32 {
            let h = f64::from(g) + 0.5;
            xs.extend([f64::from(g), h, h.next_down(), h.next_up()]);
        }
        for x in xs {
            assert_eq!(round(x).to_bits(), x.round().to_bits(), "{x:e}");
        }
    }
}
