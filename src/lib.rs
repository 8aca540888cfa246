//! stmc: a compiler for artificial spacetimes.
//!
//! The pipeline, one module per stage: [`parse`] → [`resolve`] → place → check →
//! emit → verify → report. Every stage returns diagnostics as data
//! ([`diagnostic::Diagnostic`]); only the binary renders them.

pub mod diagnostic;
pub mod eval;
pub mod parse;
pub mod resolve;
pub mod source;
pub mod units;
