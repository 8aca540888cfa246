//! Stage 6, verify: simulate robots through a field and judge the `expect` clauses.
//!
//! The integrator (Dormand–Prince 5(4), dense output, events) and the robot models
//! are written here: no crate offers events on the dense interpolant.

pub mod controller;
pub mod dopri;
pub mod events;
pub mod field;
pub mod robot;
pub mod simulate;

#[cfg(test)]
mod fixtures;
#[cfg(test)]
mod lens_ray;
#[cfg(test)]
mod physics_tests;
