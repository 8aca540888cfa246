//! Errors of the SC module.

use std::fmt;

use super::map::MapKind;

/// Why a polygon cannot be mapped.
#[derive(Debug, Clone, PartialEq)]
pub enum PolygonError {
    TooFewVertices {
        n: usize,
    },
    NonFinite {
        i: usize,
    },
    RepeatedVertex {
        i: usize,
        j: usize,
    },
    /// Interior angle 0 or 2 pi (a spike).
    Degenerate {
        i: usize,
    },
    /// Interior angle 180 degrees: the vertex is redundant.
    CollinearAt {
        i: usize,
    },
    SelfIntersection {
        edge_a: usize,
        edge_b: usize,
    },
    BadEnds {
        ends: (usize, usize),
        reason: &'static str,
    },
    BadCorners {
        corners: [usize; 4],
        reason: &'static str,
    },
}

impl fmt::Display for PolygonError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PolygonError::TooFewVertices { n } => {
                write!(f, "a polygon needs at least 3 vertices, got {n}")
            }
            PolygonError::NonFinite { i } => write!(f, "vertex {i} is not finite"),
            PolygonError::RepeatedVertex { i, j } => {
                write!(f, "vertices {i} and {j} coincide")
            }
            PolygonError::Degenerate { i } => write!(
                f,
                "vertex {i} has interior angle 0 or 360 degrees (a spike); the polygon is degenerate"
            ),
            PolygonError::CollinearAt { i } => write!(
                f,
                "vertex {i} has interior angle 180 degrees; remove this vertex"
            ),
            PolygonError::SelfIntersection { edge_a, edge_b } => write!(
                f,
                "edges {edge_a} and {edge_b} intersect; the polygon must be simple"
            ),
            PolygonError::BadEnds { ends, reason } => {
                write!(f, "strip ends ({}, {}): {reason}", ends.0, ends.1)
            }
            PolygonError::BadCorners { corners, reason } => {
                write!(f, "rectangle corners {corners:?}: {reason}")
            }
        }
    }
}

impl std::error::Error for PolygonError {}

/// Why a map could not be built or evaluated.
#[derive(Debug, Clone, PartialEq)]
pub enum ScError {
    Polygon(PolygonError),
    /// Prevertices too close to tell apart in double precision, or |f'| spans
    /// too many orders of magnitude; `suggestion` is a map type that avoids it.
    Crowding {
        min_spacing: f64,
        derivative_span: f64,
        suggestion: Option<MapKind>,
    },
    NotConverged {
        residual: f64,
        iterations: usize,
    },
    /// The point is outside the polygon.
    Outside,
}

impl fmt::Display for ScError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScError::Polygon(e) => write!(f, "invalid polygon: {e}"),
            ScError::Crowding {
                min_spacing,
                derivative_span,
                suggestion,
            } => {
                write!(
                    f,
                    "severe crowding: prevertex spacing {min_spacing:.3e}, |f'| spans {derivative_span:.3e}; the map would be inaccurate"
                )?;
                if let Some(s) = suggestion {
                    write!(f, "; use {s:?} instead")?;
                }
                Ok(())
            }
            ScError::NotConverged {
                residual,
                iterations,
            } => write!(
                f,
                "parameter problem not solved: residual {residual:.3e} after {iterations} iterations"
            ),
            ScError::Outside => write!(f, "point lies outside the polygon"),
        }
    }
}

impl std::error::Error for ScError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ScError::Polygon(e) => Some(e),
            _ => None,
        }
    }
}

impl From<PolygonError> for ScError {
    fn from(e: PolygonError) -> Self {
        ScError::Polygon(e)
    }
}
