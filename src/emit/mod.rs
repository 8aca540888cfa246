//! Stage 5, emit: the field sampled at pixel centres, calibrated for the projector,
//! quantised to 8-bit and 16-bit gray levels.

pub mod bound;
pub mod calibrate;
pub mod held_layers;
pub mod plain;
pub mod preview;
pub mod raster;
pub mod rows;
pub mod sequence;
pub mod slices;

pub use calibrate::{Images, IntensityStats, calibrate};
pub use raster::Raster;
