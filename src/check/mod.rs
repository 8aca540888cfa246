//! Stage 4, check: what a placed field must satisfy before it is worth emitting.

pub mod adjacency;
pub mod frame;
pub mod regions;
pub mod volume;
