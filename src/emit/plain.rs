//! The quantise pass of an image without dithering, branch-free: every pixel
//! computes its transfer, both levels and its share of the stats, and selects
//! rather than skips where it is invalid, so the loop is a straight line (the
//! general pass in `Images::new` pushes, matches the response and tests the
//! flat field per pixel: 30 ns a pixel). The linear projector with no floor
//! (the default) has the identity for its level; the flat field's division is
//! by 1 without one, which the compiler drops. Bit for bit the general pass
//! (`plain_pass_is_the_general_pass`).

use crate::projector::{Calibration, Response};

/// What one pass gives: both images and the counts behind the stats.
pub struct Pass {
    pub gray8: Vec<u8>,
    pub gray16: Vec<u16>,
    pub min: f64,
    pub max: f64,
    pub clipped: usize,
    pub flat_clipped: usize,
    pub below: usize,
    pub dark: usize,
    pub invalid: usize,
}

/// Whether [`pass`] serves this response: one whose levels lie in `[0, 1]`.
pub fn applies(resp: &Response) -> bool {
    match resp {
        Response::Power { gamma, floor } => {
            *gamma > 0.0 && gamma.is_finite() && (0.0..1.0).contains(floor)
        }
        Response::Table(_) => true,
    }
}

/// Quantise `values` without dithering under `cal` (`inside`: the pixels within
/// regions, for the flat-field count).
pub fn pass(values: &[f64], inside: &[bool], cal: &Calibration) -> Pass {
    let resp = &cal.response;
    let floor = resp.floor();
    // `Response::level(q, 1)` for `gamma 1, floor 0` at `q` in `[0, 1]`:
    // `((q - 0) / 1).clamp(0, 1)`, to the power 1, times 1, is `q`.
    let linear = matches!(resp, Response::Power { gamma, floor: f }
        if *f == 0.0 && 1.0 / gamma == 1.0)
        && floor == 0.0;
    // A level is in `[0, 1]` (for `round_level`) for a power law of positive
    // gamma and a floor in `[0, 1)`, and for a table.
    debug_assert!(applies(resp));
    match (linear, cal.flat.as_deref()) {
        (true, None) => linear_uniform(values, cal.white),
        (true, Some(f)) => run(values, inside, cal.white, floor, |k| f[k], |x| x),
        (false, None) => run(
            values,
            inside,
            cal.white,
            floor,
            |_| 1.0,
            |x| resp.level(x, 1.0),
        ),
        (false, Some(f)) => run(
            values,
            inside,
            cal.white,
            floor,
            |k| f[k],
            |x| resp.level(x, 1.0),
        ),
    }
}

/// Pixels per step of the pass: each lane keeps its own extremes and counts,
/// so no step waits on the one before.
const LANES: usize = 4;

/// One pixel's images and stats: `(gray8, gray16, lit, flags)`, `lit` the
/// intensity if valid (else `None`), `flags` the counts it adds (bit 0
/// clipped, 1 flat-clipped, 2 below the floor, 3 dark, 4 invalid).
#[inline(always)]
fn pixel(
    i: f64,
    white: f64,
    floor: f64,
    flat: f64,
    inside: bool,
    level: &impl Fn(f64) -> f64,
) -> (u8, u16, bool, u32) {
    let tol = 1.0 + 1e-12;
    // `calibrate::is_valid`: an invalid pixel is black and counted invalid.
    let valid = i.is_finite() && i >= 0.0;
    let q = i / white;
    let t = q / flat;
    // Only a valid pixel's transfer is the general pass's; an invalid one gets
    // the floor's (a table's level is not defined at NaN).
    let level = level(if valid { t.clamp(floor, 1.0) } else { floor });
    let plain = round_level(255.0 * level);
    let g16 = if valid {
        round_level(65535.0 * level) as u16
    } else {
        0
    };
    // Light the projector cannot show is black, as `dither::quantise` has it.
    let g8 = if valid && t.is_finite() && t >= 0.0 {
        plain as u8
    } else {
        0
    };
    let masked = valid & inside & t.is_finite();
    let flags = u32::from(valid & (q > tol))
        | u32::from(masked & (q <= tol) & (t > tol)) << 1
        | u32::from(valid & (t < floor)) << 2
        | u32::from(valid & (i > 0.0) & (plain == 0.0) & (t >= floor)) << 3
        | u32::from(!valid) << 4;
    (g8, g16, valid, flags)
}

/// `calibrate::round` of a level times 255 or 65535, without a branch: for `x`
/// in `[0, 65535]` the integer part is exact by conversion. The two other
/// inputs a level gives: -0 (rounds to 0, as -0 does: both are gray 0 and
/// equal 0) and NaN, only where `t` is NaN (0 here, NaN there: gray 0 either
/// way, and a dark pixel needs `t >= floor`, false at NaN).
#[inline(always)]
fn round_level(x: f64) -> f64 {
    let t = f64::from(x as i32);
    t + f64::from(u8::from(x - t >= 0.5))
}

/// [`run`] for the default projector (`gamma 1`, no floor, no flat field),
/// with what is then constant folded by hand: `t = q` (so no flat-field
/// clipping, and `t < 0` never holds where valid: nothing below the floor),
/// the level is `q` clamped to `[0, 1]`, and gray 8 is the plain level where
/// `q` is finite. Chunks of [`CHUNK`] pixels, each step a loop over the chunk
/// with selects and no calls, so the compiler vectorises it. The stats assume
/// every pixel valid (an intensity is a lane's extreme as it is, NaN failing
/// both comparisons; `q > tol` and `dark` unmasked): with any invalid pixel
/// they are taken again in order ([`stats_in_order`]); the images mask the
/// level either way.
fn linear_uniform(values: &[f64], white: f64) -> Pass {
    let len = values.len();
    let mut gray8 = vec![0u8; len];
    let mut gray16 = vec![0u16; len];
    let mut acc = Lanes {
        lo: [f64::INFINITY; CHUNK],
        hi: [f64::NEG_INFINITY; CHUNK],
        clipped: [0; CHUNK],
        dark: [0; CHUNK],
        valid: [0; CHUNK],
    };
    let whole = len - len % CHUNK;
    for ((vs, g8), g16) in values[..whole]
        .chunks_exact(CHUNK)
        .zip(gray8[..whole].chunks_exact_mut(CHUNK))
        .zip(gray16[..whole].chunks_exact_mut(CHUNK))
    {
        linear_step(
            vs.try_into().expect("a chunk"),
            white,
            g8.try_into().expect("a chunk"),
            g16.try_into().expect("a chunk"),
            &mut acc,
        );
    }
    if whole < len {
        // The last pixels, padded with NaN (invalid: black, no stats, not
        // counted valid).
        let rest = len - whole;
        let mut vs = [f64::NAN; CHUNK];
        vs[..rest].copy_from_slice(&values[whole..]);
        let (mut g8, mut g16) = ([0u8; CHUNK], [0u16; CHUNK]);
        linear_step(&vs, white, &mut g8, &mut g16, &mut acc);
        gray8[whole..].copy_from_slice(&g8[..rest]);
        gray16[whole..].copy_from_slice(&g16[..rest]);
    }
    let Lanes {
        lo,
        hi,
        clipped,
        dark,
        valid,
    } = acc;
    let sum = |c: [u64; CHUNK]| c.iter().sum::<u64>() as usize;
    let invalid = len - sum(valid);
    let (min, max, clipped, dark) = if invalid == 0 {
        let (min, max) = settle(values, lo, hi);
        (min, max, sum(clipped), sum(dark))
    } else {
        stats_in_order(values, white)
    };
    Pass {
        gray8,
        gray16,
        min,
        max,
        clipped,
        flat_clipped: 0,
        below: 0,
        dark,
        invalid,
    }
}

/// [`linear_uniform`]'s extremes and counts per lane.
struct Lanes {
    lo: [f64; CHUNK],
    hi: [f64; CHUNK],
    clipped: [u64; CHUNK],
    dark: [u64; CHUNK],
    valid: [u64; CHUNK],
}

/// One chunk of [`linear_uniform`]: each step a loop over the chunk, every
/// choice a select, so the steps run on vector lanes.
#[inline(always)]
fn linear_step(
    vs: &[f64; CHUNK],
    white: f64,
    g8: &mut [u8; CHUNK],
    g16: &mut [u16; CHUNK],
    acc: &mut Lanes,
) {
    let tol = 1.0 + 1e-12;
    for j in 0..CHUNK {
        let i = vs[j];
        let q = i / white;
        // `is_valid`: `i - i` is 0 exactly where `i` is finite, NaN failing
        // both comparisons (written so, not as `i < inf`, which the compiler
        // turns into a test of the bits, one pixel at a time).
        #[allow(clippy::eq_op)] // `i - i` on purpose, as said
        let ok = (i >= 0.0) & (i - i == 0.0);
        // `q.clamp(0, 1)` where valid (`q` is not below -0 there), else 0: an
        // invalid pixel is gray 0 at both depths.
        let m = if q < 1.0 { q } else { 1.0 };
        let level = if ok { m } else { 0.0 };
        let x8 = 255.0 * level;
        g16[j] = round_half_up(65535.0 * level) as u16;
        // Light the projector cannot show (`q` infinite) is black.
        let keep = u32::from(q < f64::INFINITY).wrapping_neg();
        g8[j] = (round_half_up(x8) & keep) as u8;
        acc.lo[j] = if i < acc.lo[j] { i } else { acc.lo[j] };
        acc.hi[j] = if i > acc.hi[j] { i } else { acc.hi[j] };
        acc.clipped[j] += u64::from(q > tol);
        // The plain level is 0 exactly below a half.
        acc.dark[j] += u64::from((i > 0.0) & (x8 < 0.5));
        acc.valid[j] += u64::from(ok);
    }
}

/// [`linear_uniform`]'s extremes and clipped and dark counts pixel by pixel,
/// as the general pass takes them, for a raster with invalid pixels.
fn stats_in_order(values: &[f64], white: f64) -> (f64, f64, usize, usize) {
    let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut clipped, mut dark) = (0, 0);
    for &i in values {
        if i.is_finite() && i >= 0.0 {
            let q = i / white;
            min = min.min(i);
            max = max.max(i);
            clipped += usize::from(q > 1.0 + 1e-12);
            dark += usize::from(i > 0.0 && round_level(255.0 * q.clamp(0.0, 1.0)) == 0.0);
        }
    }
    (min, max, clipped, dark)
}

/// Pixels per step of [`linear_uniform`].
const CHUNK: usize = 4;

/// [`round_level`] as an integer, for `x` in `[0, 65535]` (or -0), without a
/// conversion (which saturates, and does not vectorise): `x + 2^52` rounds `x`
/// to the nearest integer, ties to even, in its low bits (the sum's unit is 1,
/// and 2^52's own mantissa bits are 0); less 2^52 again that integer (exactly),
/// whose difference from `x` is exact and a half only at a tie rounded down,
/// which a half up rounds up (`round_half_up_is_round_level`).
#[inline(always)]
fn round_half_up(x: f64) -> u32 {
    const SHIFT: f64 = 4_503_599_627_370_496.0;
    let y = x + SHIFT;
    let up = x - (y - SHIFT) == 0.5;
    (y.to_bits() as u32) + u32::from(up)
}

/// The extremes of the lanes' extremes: those of the pixels in order, as the
/// general pass folds them. Lanes fold in another order: the same value unless
/// it is a zero, whose sign the order may choose (-0 and +0 compare equal);
/// then the pixels are folded in order.
fn settle<const N: usize>(values: &[f64], lo: [f64; N], hi: [f64; N]) -> (f64, f64) {
    let (mut min, mut max) = (
        lo.iter().copied().fold(f64::INFINITY, f64::min),
        hi.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    if min == 0.0 || max == 0.0 {
        (min, max) = (f64::INFINITY, f64::NEG_INFINITY);
        for &i in values {
            if i.is_finite() && i >= 0.0 {
                min = min.min(i);
                max = max.max(i);
            }
        }
    }
    (min, max)
}

/// A lane's extremes with a valid pixel's intensity.
#[inline(always)]
fn extremes(lo: &mut f64, hi: &mut f64, i: f64, valid: bool) {
    let (l, h) = if valid {
        (i, i)
    } else {
        (f64::INFINITY, f64::NEG_INFINITY)
    };
    *lo = if l < *lo { l } else { *lo };
    *hi = if h > *hi { h } else { *hi };
}

/// A pixel's flags added to the counts.
#[inline(always)]
fn tally(counts: &mut [usize; 5], flags: u32) {
    for (bit, n) in counts.iter_mut().enumerate() {
        *n += ((flags >> bit) & 1) as usize;
    }
}

#[inline(always)]
fn run(
    values: &[f64],
    inside: &[bool],
    white: f64,
    floor: f64,
    flat: impl Fn(usize) -> f64,
    level: impl Fn(f64) -> f64,
) -> Pass {
    let len = values.len();
    let mut gray8 = vec![0u8; len];
    let mut gray16 = vec![0u16; len];
    // Per lane; the pixels' own values are never NaN, so a compare and select
    // is `f64::min` (`max`) but for the sign of a zero, settled below.
    let mut lo = [f64::INFINITY; LANES];
    let mut hi = [f64::NEG_INFINITY; LANES];
    let mut counts = [0usize; 5];
    let whole = len - len % LANES;
    for (c, (g8, g16)) in gray8[..whole]
        .chunks_exact_mut(LANES)
        .zip(gray16[..whole].chunks_exact_mut(LANES))
        .enumerate()
    {
        for j in 0..LANES {
            let k = c * LANES + j;
            let i = values[k];
            let (a, b, valid, flags) = pixel(i, white, floor, flat(k), inside[k], &level);
            (g8[j], g16[j]) = (a, b);
            extremes(&mut lo[j], &mut hi[j], i, valid);
            tally(&mut counts, flags);
        }
    }
    for k in whole..len {
        let i = values[k];
        let (a, b, valid, flags) = pixel(i, white, floor, flat(k), inside[k], &level);
        (gray8[k], gray16[k]) = (a, b);
        extremes(&mut lo[0], &mut hi[0], i, valid);
        tally(&mut counts, flags);
    }
    let (min, max) = settle(values, lo, hi);
    let [clipped, flat_clipped, below, dark, invalid] = counts;
    Pass {
        gray8,
        gray16,
        min,
        max,
        clipped,
        flat_clipped,
        below,
        dark,
        invalid,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every half level of both depths, its neighbours, the ends and -0.
    #[test]
    fn round_half_up_is_round_level() {
        let mut xs = vec![-0.0, 0.0, 255.0, 65535.0, f64::MIN_POSITIVE, 5e-324];
        for k in 0..65535u32 {
            let h = f64::from(k) + 0.5;
            xs.extend([h, h.next_down(), h.next_up(), f64::from(k).next_up()]);
            xs.push(f64::from(k + 1).next_down());
        }
        for x in xs {
            assert_eq!(f64::from(round_half_up(x)), round_level(x), "{x:e}");
        }
    }
}
