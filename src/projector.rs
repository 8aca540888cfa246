//! The projector as robots meet it: gray levels to light and back.
//!
//! Policy: intensity `white` shows as gray 255 (the brightest pixel by default;
//! scaling `I` only rescales time, so this is free). The projector gives light
//! `floor + (1 - floor) (g / 255)^gamma` of white, so a pixel of relative intensity
//! `q = I / white` gets `g = 255 ((q - floor) / (1 - floor))^(1 / gamma)`, rounded.
//! Brighter than white clips to 255, dimmer than the floor to 0. Pixels where the
//! index is not positive (or not a number) have no meaningful intensity: they are
//! shown black and counted as invalid.

/// The projector's transfer curve: gray level to light, and back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    pub white: f64,
    pub gamma: f64,
    pub floor: f64,
}

impl Calibration {
    /// Gray level in `0..=max` for an intensity (`max` 255 or 65535); no meaningful
    /// intensity (infinite from a zero index, NaN, negative) is black.
    pub fn gray(&self, i: f64, max: f64) -> f64 {
        if !i.is_finite() || i < 0.0 {
            return 0.0;
        }
        let q = (i / self.white).min(1.0);
        let lin = ((q - self.floor) / (1.0 - self.floor)).max(0.0);
        (max * lin.powf(1.0 / self.gamma)).round()
    }

    /// The intensity a robot sees on a pixel of gray level `g` out of `max`.
    pub fn intensity(&self, g: f64, max: f64) -> f64 {
        self.white * (self.floor + (1.0 - self.floor) * (g / max).powf(self.gamma))
    }
}
