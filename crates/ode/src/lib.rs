#![doc = include_str!("../README.md")]
//!
//! An explicit Runge–Kutta integrator for non-stiff systems: Dormand–Prince 5(4)
//! with FSAL, 4th-order dense output, PI step-size control, and events located
//! on the dense interpolant (Brent's method), so a trajectory stops exactly where
//! a user-defined function of the state crosses zero.
//!
//! Written here rather than taken from a crate because events on the dense
//! output, with the step controller tuned for long robot paths, are what the
//! compiler needs and no crate offers.

pub mod controller;
pub mod dopri;
pub mod events;

pub use dopri::{Options, Solution, Status, integrate};
pub use events::{Direction, Event, EventHit};
