//! From intensities to projector gray levels: choosing white, compensating the flat
//! field, quantising (with the chosen dithering), and what the images cover. The
//! transfer curve itself is `projector::Calibration`.

use std::sync::Arc;

use serde::Serialize;

use super::Raster;
use crate::projector::{Calibration, Dither, dither};
use crate::resolve::program::{Projector, White};

/// Choose white for a raster by the projector's policy, and lay the flat field (if
/// any) over the raster's frame.
pub fn calibrate(p: &Projector, r: &Raster) -> Calibration {
    let mut valid: Vec<f64> = r
        .values
        .iter()
        .copied()
        .filter(|&v| is_valid(v) && v > 0.0)
        .collect();
    let white = match p.white {
        White::Value(v) => v,
        White::Max => valid.iter().copied().fold(0.0, f64::max),
        White::Percentile(q) => {
            valid.sort_by(f64::total_cmp);
            valid
                .get(((valid.len().max(1) - 1) as f64 * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        }
    };
    Calibration {
        white: if white > 0.0 { white } else { 1.0 },
        response: p.response(),
        flat: p
            .flatfield
            .as_ref()
            .map(|(_, f)| Arc::new(f.resample(r.width, r.height))),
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

impl Images {
    /// Quantise a raster: `inside` marks the pixels within regions (all of them for
    /// a field without regions), the only ones dithering spreads error between.
    /// The 16-bit image, for analysis, is always plainly rounded.
    pub fn new(r: &Raster, inside: &[bool], cal: Calibration, dither: Dither) -> Images {
        let n = r.values.len().max(1) as f64;
        let resp = &cal.response;
        let floor = resp.floor();
        // The light asked of each pixel, relative to gray 255 there.
        let want: Vec<f64> = r
            .values
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                if is_valid(i) {
                    i / cal.white / cal.flat_at(k)
                } else {
                    f64::NAN
                }
            })
            .collect();
        let mask: Vec<bool> = inside
            .iter()
            .zip(&want)
            .map(|(&m, w)| m && w.is_finite())
            .collect();
        let gray8 = dither::quantise(&want, &mask, r.width, r.height, resp, dither);
        let mut gray16 = Vec::with_capacity(r.values.len());
        let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut clipped, mut flat_clipped, mut below, mut dark, mut invalid) =
            (0usize, 0usize, 0usize, 0usize, 0usize);
        let mut used = [false; 256];
        for (k, &i) in r.values.iter().enumerate() {
            used[gray8[k] as usize] = true;
            // `I = background / n`: a negative or NaN intensity is a negative or
            // undefined index, and an infinite one an index of 0. None of them is
            // light the projector can show: black, and counted invalid.
            if !is_valid(i) {
                gray16.push(0);
                invalid += 1;
                continue;
            }
            let t = want[k];
            // One transfer per pixel for both depths (`level` is linear in `max`,
            // bit for bit: `max * x`).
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
            calibration: cal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
