//! Robots in a volume: the 3D models of the paper's supplement (and our finite
//! extension), their simulation on the `ode` integrator, on the analytic field
//! and on the slices as emitted, and the judging of a volume's `verify` blocks.

pub mod cost;
pub mod judge;
pub mod kinks;
pub mod laws;
pub mod measure;
pub mod population;
pub mod robot;
pub mod sample;
pub mod scene;
pub mod sensitivity;
pub mod simulate;
pub mod voxels;

pub use judge::{VolumeBlock, VolumeRobot, run_volume};
pub use robot::Model3;
pub use scene::Scene3;
pub use simulate::{Outcome3, Trajectory3, simulate3};
pub use voxels::VoxelField;
