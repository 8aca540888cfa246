#![doc = include_str!("../README.md")]
// Index loops mirror the formulas (several arrays share one index).
#![allow(clippy::needless_range_loop)]

// Layers, from the lowest: kind, error, options, complex, polygon, quadrature, solve,
// integrand, disk, strip, expansion, forward, rectangle, inverse, map. A
// module imports only modules before it (enforced by tests/layering.rs).
mod complex;
mod disk;
mod error;
mod expansion;
mod forward;
mod integrand;
mod inverse;
mod kind;
mod map;
mod options;
mod polygon;
mod quadrature;
mod rectangle;
mod solve;
mod strip;

pub use error::{PolygonError, ScError};
pub use inverse::Grid;
pub use kind::MapKind;
pub use map::{Accuracy, ScMap};
pub use num_complex::Complex64;
pub use options::{Options, Progress};
pub use polygon::{
    Polygon, crossing_inside, crossing_inside_by, segment_distance, segment_distance_sqr,
    validate_polygon,
};
