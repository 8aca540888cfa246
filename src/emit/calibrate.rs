//! From intensities to projector gray levels: choosing white, compensating the flat
//! field, quantising (with the chosen dithering), and what the images cover. The
//! transfer curve itself is `projector::Calibration`.

use std::sync::Arc;

use serde::Serialize;

use super::Raster;
use crate::projector::round::round;
use crate::projector::{Calibration, Dither, dither};
use crate::resolve::program::{Projector, White};

/// Choose white for a raster by the projector's policy, and lay the flat field (if
/// any) over the raster's frame.
pub fn calibrate(p: &Projector, r: &Raster) -> Calibration {
    calibrate_with(p, r.width, r.height, white_of(p, r.values.iter().copied()))
}

/// The calibration of a `width x height` frame whose white the policy chose as
/// `white` ([`white_of`]); 1 when nothing was lit.
pub fn calibrate_with(p: &Projector, width: usize, height: usize, white: f64) -> Calibration {
    Calibration {
        white: if white > 0.0 { white } else { 1.0 },
        response: p.response(),
        flat: p
            .flatfield
            .as_ref()
            .map(|(_, f)| Arc::new(f.resample(width, height))),
    }
}

/// The white the projector's policy picks from intensities (invalid and dark ones
/// ignored), 0 when none is lit. `white max` folds without collecting, so a
/// frame's white costs no copy of its raster.
pub fn white_of(p: &Projector, values: impl Iterator<Item = f64>) -> f64 {
    let lit = values.filter(|&v| is_valid(v) && v > 0.0);
    match p.white {
        White::Value(v) => v,
        White::Max => lit.fold(0.0, f64::max),
        White::Percentile(q) => {
            let mut valid: Vec<f64> = lit.collect();
            let k = ((valid.len().max(1) - 1) as f64 * q).round() as usize;
            if k >= valid.len() {
                return 0.0;
            }
            // The k-th in a total order is one value: selecting it is sorting's
            // answer without the sort (a frame's million pixels).
            *valid.select_nth_unstable_by(k, f64::total_cmp).1
        }
    }
}

/// Whether an intensity is light at all: finite and not negative. An infinite
/// intensity comes from an index of 0 (`I = background / n`), a negative or NaN
/// one from a negative or undefined index.
pub fn is_valid(i: f64) -> bool {
    i.is_finite() && i >= 0.0
}

/// What the emitted images cover, for the report.
#[derive(Clone, Debug, Serialize, PartialEq, schemars::JsonSchema)]
pub struct IntensityStats {
    /// Smallest and largest finite intensity at pixel centres (program units).
    pub min: f64,
    pub max: f64,
    /// Intensity shown as white.
    pub white: f64,
    /// Fraction of pixels brighter than white (clipped to 255).
    pub clipped_fraction: f64,
    /// With a flat field: the fraction of the frame, inside regions, that is not
    /// brighter than white but asks more light than the flat field lets through
    /// there (`q / flat > 1`), so gray 255 delivers less than the design.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flatfield_clipped_fraction: Option<f64>,
    /// Fraction dimmer than the projector's floor (shown at the floor).
    pub below_floor_fraction: f64,
    /// Fraction with positive intensity that rounds to gray 0 (robots stall there;
    /// dithering may still light some of them).
    pub dark_fraction: f64,
    /// Fraction where the index is not positive or not a number (shown black).
    pub invalid_fraction: f64,
    /// Distinct 8-bit gray levels in the image.
    pub gray_levels_used: usize,
}

pub struct Images {
    pub gray8: Vec<u8>,
    pub gray16: Vec<u16>,
    pub calibration: Calibration,
    pub stats: IntensityStats,
}

/// The light asked of each pixel relative to gray 255 there (`i / white / flat`,
/// NaN where the intensity is no light), as the dithering reads it.
fn asked(r: &Raster, cal: &Calibration) -> Vec<f64> {
    r.values
        .iter()
        .enumerate()
        .map(|(k, &i)| {
            if is_valid(i) {
                i / cal.white / cal.flat_at(k)
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// The pixels the dithering spreads error over: inside, with light asked.
fn dither_mask(inside: &[bool], want: &[f64]) -> Vec<bool> {
    inside
        .iter()
        .zip(want)
        .map(|(&m, w)| m && w.is_finite())
        .collect()
}

impl Images {
    /// Quantise a raster: `inside` marks the pixels within regions (all of them for
    /// a field without regions), the only ones dithering spreads error between.
    /// The 16-bit image, for analysis, is always plainly rounded. One pass gives
    /// the 16-bit level, the plain 8-bit level (the image itself without
    /// dithering) and the stats, with one transfer per pixel.
    pub fn new(r: &Raster, inside: &[bool], cal: Calibration, dither: Dither) -> Images {
        Images::quantise(r, inside, cal, dither, true)
    }

    /// [`Images::new`] through the branch-free [`super::plain::pass`] when
    /// `plain` (the same bits), else through the general pass. With dithering
    /// the plain pass's 8-bit image is what `dither::quantise` rounds first, so
    /// `dither::refine` dithers it in place.
    fn quantise(
        r: &Raster,
        inside: &[bool],
        cal: Calibration,
        dither: Dither,
        plain: bool,
    ) -> Images {
        if plain && super::plain::applies(&cal.response) {
            let mut p = super::plain::pass(&r.values, inside, &cal);
            if dither != Dither::None {
                let want = asked(r, &cal);
                let mask = dither_mask(inside, &want);
                dither::refine(
                    &mut p.gray8,
                    &want,
                    &mask,
                    r.width,
                    r.height,
                    &cal.response,
                    dither,
                );
            }
            return Images::of(
                p.gray8,
                p.gray16,
                [p.min, p.max],
                [p.clipped, p.flat_clipped, p.below, p.dark, p.invalid],
                cal,
            );
        }
        let len = r.values.len();
        let resp = &cal.response;
        let floor = resp.floor();
        let dithered = dither != Dither::None;
        // With dithering: the light asked of each pixel, relative to gray 255
        // there, for `dither::quantise`.
        let mut want: Vec<f64> = Vec::with_capacity(if dithered { len } else { 0 });
        let mut gray8 = vec![0u8; len];
        let mut gray16 = Vec::with_capacity(len);
        let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut clipped, mut flat_clipped, mut below, mut dark, mut invalid) =
            (0usize, 0usize, 0usize, 0usize, 0usize);
        for (k, &i) in r.values.iter().enumerate() {
            // `I = background / n`: a negative or NaN intensity is a negative or
            // undefined index, and an infinite one an index of 0. None of them is
            // light the projector can show: black, and counted invalid.
            if !is_valid(i) {
                if dithered {
                    want.push(f64::NAN);
                }
                gray16.push(0);
                invalid += 1;
                continue;
            }
            // `i / white / flat`, its first quotient being `q`.
            let q = i / cal.white;
            let t = q / cal.flat_at(k);
            if dithered {
                want.push(t);
            }
            // One transfer per pixel for both depths (`level` is linear in `max`,
            // bit for bit: `max * x`).
            let level = resp.level(t.clamp(floor, 1.0), 1.0);
            gray16.push(round(65535.0 * level) as u16);
            let plain = round(255.0 * level);
            // As `dither::quantise` rounds a pixel: light it cannot show is black.
            if !dithered && t.is_finite() && t >= 0.0 {
                gray8[k] = plain as u8;
            }
            min = min.min(i);
            max = max.max(i);
            clipped += usize::from(q > 1.0 + 1e-12);
            let masked = inside[k] && t.is_finite();
            flat_clipped += usize::from(masked && q <= 1.0 + 1e-12 && t > 1.0 + 1e-12);
            below += usize::from(t < floor);
            dark += usize::from(i > 0.0 && plain == 0.0 && t >= floor);
        }
        if dithered {
            let mask = dither_mask(inside, &want);
            gray8 = dither::quantise(&want, &mask, r.width, r.height, resp, dither);
        }
        Images::of(
            gray8,
            gray16,
            [min, max],
            [clipped, flat_clipped, below, dark, invalid],
            cal,
        )
    }

    /// The images with their stats from a pass's extremes and counts (clipped,
    /// flat-clipped, below the floor, dark, invalid).
    fn of(
        gray8: Vec<u8>,
        gray16: Vec<u16>,
        [min, max]: [f64; 2],
        [clipped, flat_clipped, below, dark, invalid]: [usize; 5],
        cal: Calibration,
    ) -> Images {
        let n = gray8.len().max(1) as f64;
        let mut used = [false; 256];
        for &g in &gray8 {
            used[g as usize] = true;
        }
        Images {
            gray8,
            gray16,
            stats: IntensityStats {
                min: if min.is_finite() { min } else { 0.0 },
                max: if max.is_finite() { max } else { 0.0 },
                white: cal.white,
                clipped_fraction: clipped as f64 / n,
                flatfield_clipped_fraction: cal.flat.is_some().then(|| flat_clipped as f64 / n),
                below_floor_fraction: below as f64 / n,
                dark_fraction: dark as f64 / n,
                invalid_fraction: invalid as f64 / n,
                gray_levels_used: used.iter().filter(|&&u| u).count(),
            },
            calibration: cal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::projector::Response;

    /// `Images::new` as it was before its passes were fused (quantise, then a
    /// second pass for the 16-bit level and the stats): the fused pass must give
    /// the same images and stats.
    fn two_passes(r: &Raster, inside: &[bool], cal: &Calibration, dither: Dither) -> Images {
        let n = r.values.len().max(1) as f64;
        let resp = &cal.response;
        let floor = resp.floor();
        let want = asked(r, cal);
        let mask = dither_mask(inside, &want);
        let gray8 = dither::quantise(&want, &mask, r.width, r.height, resp, dither);
        let mut gray16 = Vec::new();
        let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut clipped, mut flat_clipped, mut below, mut dark, mut invalid) =
            (0usize, 0usize, 0usize, 0usize, 0usize);
        let mut used = [false; 256];
        for (k, &i) in r.values.iter().enumerate() {
            used[gray8[k] as usize] = true;
            if !is_valid(i) {
                gray16.push(0);
                invalid += 1;
                continue;
            }
            let t = want[k];
            let level = resp.level(t.clamp(floor, 1.0), 1.0);
            gray16.push((65535.0 * level).round() as u16);
            min = min.min(i);
            max = max.max(i);
            let q = i / cal.white;
            clipped += usize::from(q > 1.0 + 1e-12);
            flat_clipped += usize::from(mask[k] && q <= 1.0 + 1e-12 && t > 1.0 + 1e-12);
            below += usize::from(t < floor);
            let plain = (255.0 * level).round();
            dark += usize::from(i > 0.0 && plain == 0.0 && t >= floor);
        }
        Images {
            gray8,
            gray16,
            stats: IntensityStats {
                min: if min.is_finite() { min } else { 0.0 },
                max: if max.is_finite() { max } else { 0.0 },
                white: cal.white,
                clipped_fraction: clipped as f64 / n,
                flatfield_clipped_fraction: cal.flat.is_some().then(|| flat_clipped as f64 / n),
                below_floor_fraction: below as f64 / n,
                dark_fraction: dark as f64 / n,
                invalid_fraction: invalid as f64 / n,
                gray_levels_used: used.iter().filter(|&&u| u).count(),
            },
            calibration: cal.clone(),
        }
    }

    /// One pass gives the images and stats of quantising first and measuring after,
    /// for each response (linear, a power law with a floor, a measured table), with
    /// and without a flat field, every dithering, on light that spans the floor,
    /// white and beyond, invalid pixels and pixels outside regions.
    #[test]
    fn one_pass_quantises_as_two_did() {
        let (w, h) = (61, 37);
        let values: Vec<f64> = (0..w * h)
            .map(|k| match k % 97 {
                0 => f64::NAN,
                1 => -0.5,
                2 => f64::INFINITY,
                3 => 0.0,
                _ => 1.3 * ((k as f64 * 0.7371).sin() * 0.5 + 0.5).powi(3),
            })
            .collect();
        let r = Raster {
            width: w,
            height: h,
            values,
        };
        let inside: Vec<bool> = (0..w * h).map(|k| k % 13 != 0).collect();
        let mut table = [0.0; 256];
        for (g, t) in table.iter_mut().enumerate() {
            // Flat at the dark end, as a measured curve may be.
            *t = (0.004f64).max((g as f64 / 255.0).powf(2.2));
        }
        let flat: Vec<f64> = (0..w * h)
            .map(|k| 0.7 + 0.3 * ((k % w) as f64 / w as f64))
            .collect();
        for response in [
            Response::Power {
                gamma: 1.0,
                floor: 0.0,
            },
            Response::Power {
                gamma: 2.2,
                floor: 0.02,
            },
            Response::Table(Arc::new(table)),
        ] {
            for flat in [None, Some(Arc::new(flat.clone()))] {
                for dither in [Dither::None, Dither::Diffusion, Dither::Ordered] {
                    let cal = Calibration {
                        white: 1.1,
                        response: response.clone(),
                        flat: flat.clone(),
                    };
                    let one = Images::new(&r, &inside, cal.clone(), dither);
                    let two = two_passes(&r, &inside, &cal, dither);
                    let what = format!("{response:?} flat {} {dither:?}", flat.is_some());
                    assert_eq!(one.gray8, two.gray8, "{what}");
                    assert_eq!(one.gray16, two.gray16, "{what}");
                    assert_eq!(one.stats, two.stats, "{what}");
                }
            }
        }
    }

    /// The branch-free pass, with each dithering after it, gives the general pass's images
    /// and stats, bit for bit: on each response, with and without a flat field
    /// (one that is 0 somewhere: `t` infinite or NaN there), at white levels that
    /// overflow `I / white`, on -0, subnormals, the clipping tolerance's
    /// neighbours, every 16-bit half level and invalid pixels, and on the valid ones alone.
    #[test]
    fn plain_pass_is_the_general_pass() {
        let mut values = vec![
            -0.0,
            0.0,
            5e-324,
            1e-310,
            f64::MAX,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -1e-300,
            1.0 + 1e-12,
            (1.0 + 1e-12f64).next_up(),
            (1.0 + 1e-12f64).next_down(),
            1.0,
            0.02,
            0.019999999999999997,
        ];
        for g in 0..=65535u32 {
            let h = (f64::from(g) + 0.5) / 65535.0;
            values.extend([h, h.next_down(), h.next_up()]);
        }
        values.extend((0..997).map(|k| 1.7 * ((k as f64 * 0.313).sin() * 0.5 + 0.5)));
        // Also with only valid pixels: the default projector's pass then takes
        // its stats on lanes (a length that is not a multiple of its chunk).
        let mut valid: Vec<f64> = values.iter().copied().filter(|&v| is_valid(v)).collect();
        valid.truncate(valid.len() / 4 * 4 - 1);
        for values in [values, valid] {
            let (w, h) = (values.len(), 1);
            let r = Raster {
                width: w,
                height: h,
                values,
            };
            let inside: Vec<bool> = (0..w).map(|k| k % 7 != 0).collect();
            let mut table = [0.0; 256];
            for (g, t) in table.iter_mut().enumerate() {
                *t = (0.004f64).max((g as f64 / 255.0).powf(2.2));
            }
            // A flat field with a 0 (only for the power laws: a table's level is
            // not defined at the NaN that `0 / 0` gives there, in either pass).
            let flat = |zero: bool| -> Vec<f64> {
                (0..w)
                    .map(|k| {
                        if zero && k % 11 == 1 {
                            0.0
                        } else {
                            0.6 + 0.4 * (k % 17) as f64 / 17.0
                        }
                    })
                    .collect()
            };
            for response in [
                Response::Power {
                    gamma: 1.0,
                    floor: 0.0,
                },
                Response::Power {
                    gamma: 1.0,
                    floor: 0.05,
                },
                Response::Power {
                    gamma: 2.2,
                    floor: 0.0,
                },
                Response::Table(Arc::new(table)),
            ] {
                let table = matches!(response, Response::Table(_));
                for flat in [None, Some(Arc::new(flat(!table)))] {
                    for (white, dither) in [1.0, 1.1, 0.7, 1e-300].into_iter().flat_map(|w| {
                        [Dither::None, Dither::Diffusion, Dither::Ordered].map(|d| (w, d))
                    }) {
                        let cal = Calibration {
                            white,
                            response: response.clone(),
                            flat: flat.clone(),
                        };
                        let fast = Images::quantise(&r, &inside, cal.clone(), dither, true);
                        let slow = Images::quantise(&r, &inside, cal, dither, false);
                        let what = format!(
                            "{response:?} flat {} white {white} {dither:?}",
                            flat.is_some()
                        );
                        assert_eq!(fast.gray8, slow.gray8, "{what}");
                        assert_eq!(fast.gray16, slow.gray16, "{what}");
                        assert_eq!(fast.stats, slow.stats, "{what}");
                        assert_eq!(
                            (fast.stats.min.to_bits(), fast.stats.max.to_bits()),
                            (slow.stats.min.to_bits(), slow.stats.max.to_bits()),
                            "{what}"
                        );
                    }
                }
            }
        }
    }

    fn raster(values: Vec<f64>) -> Raster {
        Raster {
            width: values.len(),
            height: 1,
            values,
        }
    }

    /// docs/physics.md §5: where the index is not positive the image is black and
    /// the pixel counts as invalid, also when the index is exactly 0 (I = +inf).
    #[test]
    fn a_zero_index_is_black_and_invalid_not_white() {
        let r = raster(vec![f64::INFINITY, 1.0, 0.5, f64::NAN, -1.0]);
        let p = Projector {
            gamma: 1.0,
            floor: 0.0,
            white: White::Max,
            blur_um: 0.0,
            response: None,
            flatfield: None,
            dither: Dither::None,
        };
        let cal = calibrate(&p, &r);
        assert_eq!(cal.white, 1.0);
        let img = Images::new(&r, &[true; 5], cal, Dither::None);
        assert_eq!(img.gray8, vec![0, 255, 128, 0, 0]);
        assert_eq!(img.gray16[0], 0);
        assert_eq!(img.stats.invalid_fraction, 3.0 / 5.0);
        assert_eq!(img.stats.clipped_fraction, 0.0);
        assert_eq!((img.stats.min, img.stats.max), (0.5, 1.0));
    }

    /// `white percentile` selects the value a full sort would put at its rank:
    /// the same bits, with the dark, invalid and repeated values of a real frame.
    #[test]
    fn the_percentile_white_is_the_sorted_one() {
        let mut x = 0x9e37_79b9_7f4a_7c15_u64;
        let mut values = Vec::new();
        for i in 0..5000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = (x >> 11) as f64 / (1u64 << 53) as f64 * 7.0;
            values.push(match i % 11 {
                0 => f64::NAN,
                1 => -v,
                2 => 0.0,
                3 => f64::INFINITY,
                4 => 3.5,
                _ => v,
            });
        }
        let sorted_white = |q: f64, vals: &[f64]| {
            let mut lit: Vec<f64> = vals
                .iter()
                .copied()
                .filter(|&v| is_valid(v) && v > 0.0)
                .collect();
            lit.sort_by(f64::total_cmp);
            lit.get(((lit.len().max(1) - 1) as f64 * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        for q in [0.0, 0.001, 0.5, 0.99, 0.995, 1.0] {
            let p = Projector {
                gamma: 1.0,
                floor: 0.0,
                white: White::Percentile(q),
                blur_um: 0.0,
                response: None,
                flatfield: None,
                dither: Dither::None,
            };
            for n in [0, 1, 2, 13, values.len()] {
                let got = white_of(&p, values[..n].iter().copied());
                assert_eq!(
                    got.to_bits(),
                    sorted_white(q, &values[..n]).to_bits(),
                    "q {q}, n {n}"
                );
            }
        }
    }
}
