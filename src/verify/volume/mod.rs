//! Robots in a volume: the 3D models of the paper's supplement (and our finite
//! extension), their simulation on the `ode` integrator, and the judging of a
//! volume's `verify` blocks.

pub mod judge;
pub mod robot;
pub mod simulate;

pub use judge::{VolumeBlock, VolumeRobot, run_volume};
pub use robot::Model3;
pub use simulate::{Outcome3, Trajectory3, simulate3};
