//! Shared plane geometry: distances to a region's walls, one definition for every
//! stage. (The pixel grid is `Field::pixel_grid`, the frame's own.)

mod pose;
mod wall_index;
mod walls;

pub use pose::Pose;
pub use wall_index::WallIndex;
pub use walls::{nearest_exit, signed_distance, wall_clearance};
