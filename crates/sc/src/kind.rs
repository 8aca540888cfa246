//! The choice of virtual domain.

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
