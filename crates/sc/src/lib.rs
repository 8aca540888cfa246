//! Schwarz–Christoffel conformal maps f: virtual domain -> polygon.
//!
//! Virtual domains and normalisations:
//! - `MapKind::Disk`: the unit disk |w| < 1. The prevertex of user vertex 0
//!   is w = 1 and f(0) is the polygon's "conformal centre": its centroid when
//!   that is well inside, else the sample point farthest from the boundary.
//! - `MapKind::Strip { ends }`: the strip 0 < Im w < 1. User vertex `ends.0`
//!   is at Re w = -inf, `ends.1` at +inf. Vertices that follow `ends.0` in
//!   counter-clockwise order lie on Im w = 0, the others on Im w = 1; the
//!   first prevertex after `ends.0` (CCW) is at w = 0.
//! - `MapKind::Rectangle { corners }`: the rectangle 0 < Re w < L,
//!   0 < Im w < 1 (`ScMap::rectangle_length` gives L, the polygon's conformal
//!   modulus for these corners). For counter-clockwise input, user vertex
//!   `corners[0]` is at w = 0, `corners[1]` at L, `corners[2]` at L + i and
//!   `corners[3]` at i. The corners must be listed in the order of the
//!   vertex list; for clockwise input (conformal maps keep orientation)
//!   `corners[1]` and `corners[3]` trade places: 0, i, L + i, L. Vertices
//!   between corners[0] and corners[1] lie on Im w = 0, and so on round the
//!   rectangle. Solved through the strip map with ends corners[0] and
//!   corners[2] (see `rectangle.rs`). When L < 1 the map works internally
//!   in the rotated rectangle of length 1/L; this is invisible in the API
//!   (all w are in the user's rectangle) except for one rounding (~1e-16)
//!   in w on the way in.
//!
//! Vertices may be given in either winding; they are stored counter-clockwise
//! (user vertex 0 stays internal vertex 0) and user indices are translated.

// Index loops mirror the formulas (several arrays share one index).
#![allow(clippy::needless_range_loop)]

// Layers, from the lowest: kind, error, complex, polygon, quadrature, solve,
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
pub use polygon::{Polygon, crossing_inside, segment_distance, validate_polygon};
