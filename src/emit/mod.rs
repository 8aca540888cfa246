//! Stage 5, emit: the field sampled at pixel centres, calibrated for the projector,
//! written as 8-bit and 16-bit PNGs. Files are written atomically.

pub mod calibrate;
pub mod paths;
pub mod png;
pub mod raster;

pub use calibrate::{Calibration, Images, IntensityStats};
pub use raster::Raster;
