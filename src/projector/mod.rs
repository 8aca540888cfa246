//! The projector as robots meet it: gray levels to light and back, over the frame.
//!
//! Policy: intensity `white` is the light of gray 255 where the projector is
//! brightest (the brightest pixel by default; scaling `I` only rescales time, so
//! this is free). The projector gives relative light `L(g)` for gray `g`
//! ([`Response`]: `floor + (1 - floor) (g / 255)^gamma`, or a measured table), times
//! the flat field `F(pixel)` (1 without one, [`FlatField`]). So a pixel of relative
//! intensity `q = I / white` is asked for `q / F` and gets the gray level whose light
//! that is ([`Response::level`]), rounded or dithered ([`Dither`]). Brighter than the
//! projector shows there clips to 255, dimmer than the floor to 0. Pixels where the
//! index is not positive (or not a number) have no meaningful intensity: they are
//! shown black and counted as invalid.

pub mod dither;
pub mod flatfield;
pub mod response;
pub mod round;

use std::sync::Arc;

pub use dither::Dither;
pub use flatfield::FlatField;
pub use response::Response;

/// The projector's transfer from gray levels to the light on the sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    pub white: f64,
    pub response: Response,
    /// The flat field at each frame pixel (row-major from the top), `None`: uniform.
    pub flat: Option<Arc<Vec<f64>>>,
}

impl Calibration {
    /// A uniform projector with the power-law response.
    pub fn power(white: f64, gamma: f64, floor: f64) -> Calibration {
        Calibration {
            white,
            response: Response::Power { gamma, floor },
            flat: None,
        }
    }

    /// The flat field at pixel `k` (1 where uniform).
    pub fn flat_at(&self, k: usize) -> f64 {
        self.flat.as_ref().map_or(1.0, |f| f[k])
    }

    /// The intensity a gray level `g` out of `max` gives where the projector is
    /// brightest (or everywhere, without a flat field).
    pub fn intensity(&self, g: f64, max: f64) -> f64 {
        self.white * self.response.light(g, max)
    }

    /// The intensity the sample receives at pixel `k` showing gray `g` out of `max`.
    pub fn delivered(&self, k: usize, g: f64, max: f64) -> f64 {
        self.intensity(g, max) * self.flat_at(k)
    }
}
