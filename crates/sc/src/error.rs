//! Errors of the Schwarz–Christoffel maps.

use thiserror::Error;

use super::kind::MapKind;

/// Why a polygon cannot be mapped.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PolygonError {
    #[error("a polygon needs at least 3 vertices, got {n}")]
    TooFewVertices { n: usize },
    #[error("vertex {i} is not finite")]
    NonFinite { i: usize },
    /// A coordinate so large that products of coordinates overflow.
    #[error("vertex {i} is too far from the origin (beyond 1e150) to compute with")]
    TooLarge { i: usize },
    #[error("vertices {i} and {j} coincide")]
    RepeatedVertex { i: usize, j: usize },
    /// Interior angle 0 or 2 pi (a spike).
    #[error("vertex {i} has interior angle 0 or 360 degrees (a spike); the polygon is degenerate")]
    Degenerate { i: usize },
    /// Interior angle 180 degrees: the vertex is redundant.
    #[error("vertex {i} has interior angle 180 degrees; remove this vertex")]
    CollinearAt { i: usize },
    #[error("edges {edge_a} and {edge_b} intersect; the polygon must be simple")]
    SelfIntersection { edge_a: usize, edge_b: usize },
    #[error("strip ends ({}, {}): {reason}", ends.0, ends.1)]
    BadEnds {
        ends: (usize, usize),
        reason: &'static str,
    },
    #[error("rectangle corners {corners:?}: {reason}")]
    BadCorners {
        corners: [usize; 4],
        reason: &'static str,
    },
}

/// Why a map could not be built or evaluated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ScError {
    #[error("invalid polygon: {0}")]
    Polygon(#[from] PolygonError),
    /// Prevertices too close to tell apart in double precision, or |f'| spans
    /// too many orders of magnitude; `suggestion` is a map of another kind
    /// that may avoid it (never the kind that crowded). Displayed as, e.g.,
    /// `…; use a strip with ends at vertices 0 and 6 instead`.
    #[error(
        "severe crowding: prevertex spacing {min_spacing:.3e}, |f'| spans {derivative_span:.3e}; the map would be inaccurate{}",
        suggestion_tail(suggestion)
    )]
    Crowding {
        min_spacing: f64,
        derivative_span: f64,
        suggestion: Option<MapKind>,
    },
    #[error("parameter problem not solved: residual {residual:.3e} after {iterations} iterations")]
    NotConverged { residual: f64, iterations: usize },
    /// The parameter problem ran past `Options::time_limit`.
    #[error(
        "parameter problem abandoned after {seconds:.1} s (the time limit): residual {residual:.3e} after {iterations} iterations"
    )]
    TimeLimit {
        seconds: f64,
        residual: f64,
        iterations: usize,
    },
    /// The point is outside the polygon.
    #[error("point lies outside the polygon")]
    Outside,
}

/// The optional "use … instead" tail of a crowding message.
fn suggestion_tail(suggestion: &Option<MapKind>) -> String {
    match suggestion {
        Some(s) => format!("; use {s} instead"),
        None => String::new(),
    }
}
