//! stmc: a compiler for artificial spacetimes.
//!
//! The pipeline, one module per stage: [`parse`] → [`resolve`] → place → check →
//! emit → verify → report. Every stage returns diagnostics as data
//! ([`diagnostic::Diagnostic`]); only the binary renders them.

pub mod build;
pub mod check;
pub mod diagnostic;
pub mod emit;
pub mod eval;
pub mod format;
pub mod geometry;
pub mod ir;
pub mod lsp;
pub mod parse;
pub mod place;
pub mod png;
pub mod projector;
pub mod report;
pub mod resolve;
pub mod source;
pub mod units;
pub mod verify;
pub mod watch;
