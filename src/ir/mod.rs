//! Shared vocabulary: the intermediate representation of expressions that the
//! parser, the resolver and the evaluator all speak. It imports nothing of theirs.

mod builtin;
mod code;
mod metric_kind;
mod op;

pub use builtin::Builtin;
pub use code::{Code, Local};
pub use metric_kind::MetricKind;
pub use op::BinOp;
