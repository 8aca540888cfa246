//! The choice of virtual domain.

use std::fmt;

/// Which virtual domain (see the crate docs for the normalisations).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapKind {
    Disk,
    /// User vertex `ends.0` at Re w = -inf, `ends.1` at Re w = +inf.
    Strip {
        ends: (usize, usize),
    },
    /// User vertices in cyclic order (see crate docs).
    Rectangle {
        corners: [usize; 4],
    },
}

impl MapKind {
    /// The virtual domain's name: `disk`, `strip` or `rectangle`.
    pub fn name(self) -> &'static str {
        match self {
            MapKind::Disk => "disk",
            MapKind::Strip { .. } => "strip",
            MapKind::Rectangle { .. } => "rectangle",
        }
    }
}

/// In words, with user vertex indices: `the disk`, `a strip with ends at
/// vertices 0 and 6`, `a rectangle with corners at vertices 0, 1, 3 and 5`.
impl fmt::Display for MapKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            MapKind::Disk => write!(f, "the disk"),
            MapKind::Strip { ends: (a, b) } => {
                write!(f, "a strip with ends at vertices {a} and {b}")
            }
            MapKind::Rectangle {
                corners: [a, b, c, d],
            } => {
                write!(
                    f,
                    "a rectangle with corners at vertices {a}, {b}, {c} and {d}"
                )
            }
        }
    }
}
