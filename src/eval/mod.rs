//! Numeric evaluation of metrics: compiled tapes, on plain numbers for images and
//! on dual numbers for exact gradients.

pub mod deflection;
pub mod dual3;
pub mod fold;
pub mod interval;
pub mod lanes;
pub mod ops;
pub mod scalar;
pub mod tape;

pub use dual3::Dual3;
pub use interval::Interval;
pub use scalar::{Dual, Scalar};
pub use tape::Tape;
