//! From intensities to projector gray levels: choosing white, quantising, and
//! what the images cover. The transfer curve itself is `projector::Calibration`.

use serde::Serialize;

use super::Raster;
use crate::projector::Calibration;
use crate::resolve::program::{Projector, White};

/// Choose white for a raster by the projector's policy.
pub fn calibrate(p: &Projector, r: &Raster) -> Calibration {
    let mut valid: Vec<f64> = r
        .values
        .iter()
        .copied()
        .filter(|v| v.is_finite() && *v > 0.0)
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
        gamma: p.gamma,
        floor: p.floor,
    }
}

/// What the emitted images cover, for the report.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct IntensityStats {
    /// Smallest and largest finite intensity at pixel centres (program units).
    pub min: f64,
    pub max: f64,
    /// Intensity shown as white.
    pub white: f64,
    /// Fraction of pixels brighter than white (clipped to 255).
    pub clipped_fraction: f64,
    /// Fraction dimmer than the projector's floor (shown at the floor).
    pub below_floor_fraction: f64,
    /// Fraction with positive intensity that rounds to gray 0 (robots stall there).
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
    pub fn new(r: &Raster, cal: Calibration) -> Images {
        let n = r.values.len().max(1) as f64;
        let mut gray8 = Vec::with_capacity(r.values.len());
        let mut gray16 = Vec::with_capacity(r.values.len());
        let (mut min, mut max) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut clipped, mut below, mut dark, mut invalid) = (0usize, 0usize, 0usize, 0usize);
        let mut used = [false; 256];
        for &i in &r.values {
            let g8 = cal.gray(i, 255.0) as u8;
            gray8.push(g8);
            gray16.push(cal.gray(i, 65535.0) as u16);
            used[g8 as usize] = true;
            if i.is_nan() || i < 0.0 {
                invalid += 1;
                continue;
            }
            if i.is_finite() {
                min = min.min(i);
                max = max.max(i);
            }
            let q = i / cal.white;
            clipped += usize::from(q > 1.0 + 1e-12);
            below += usize::from(q < cal.floor);
            dark += usize::from(i > 0.0 && g8 == 0 && q >= cal.floor);
        }
        Images {
            gray8,
            gray16,
            calibration: cal,
            stats: IntensityStats {
                min: if min.is_finite() { min } else { 0.0 },
                max: if max.is_finite() { max } else { 0.0 },
                white: cal.white,
                clipped_fraction: clipped as f64 / n,
                below_floor_fraction: below as f64 / n,
                dark_fraction: dark as f64 / n,
                invalid_fraction: invalid as f64 / n,
                gray_levels_used: used.iter().filter(|&&u| u).count(),
            },
        }
    }
}
