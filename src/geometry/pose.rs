//! Where a robot is and which way it faces.

/// A position in µm in the frame and a heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    /// rad, counter-clockwise from +x; unwrapped along a trajectory.
    pub heading: f64,
}
