//! Numeric evaluation of metrics.

pub mod deflection;
