//! Resolved expressions: what a metric body or a folded constant is after
//! names are bound and units converted. `eval` runs them.

use super::{BinOp, Builtin};

/// Lens-local coordinates a metric body may use, in units of the lens radius (scale).
/// `Z` exists only in volumes (a 2D field refuses a metric that reads it), where
/// `R` is the 3D radius. `T` is time in seconds since the field started: the one
/// local of field-level expressions (`background`, a moving centre), and bound to
/// the time shown when a metric body that reads it is placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Local {
    R,
    X,
    Y,
    Phi,
    Z,
    T,
}

/// A typed, resolved expression. `Param(i)` is the i-th metric parameter (or
/// behaviour slot, while a behaviour's arguments are being evaluated).
#[derive(Clone, Debug, PartialEq)]
pub enum Code {
    Const(f64),
    Local(Local),
    Param(u16),
    Neg(Box<Code>),
    Bin(BinOp, Box<Code>, Box<Code>),
    Call(Builtin, Vec<Code>),
}

impl Code {
    /// Whether the expression reads this lens-local coordinate.
    pub fn uses_local(&self, l: Local) -> bool {
        match self {
            Code::Local(m) => *m == l,
            Code::Const(_) | Code::Param(_) => false,
            Code::Neg(a) => a.uses_local(l),
            Code::Bin(_, a, b) => a.uses_local(l) || b.uses_local(l),
            Code::Call(_, args) => args.iter().any(|a| a.uses_local(l)),
        }
    }

    pub fn uses_locals(&self) -> bool {
        match self {
            Code::Local(_) => true,
            Code::Const(_) | Code::Param(_) => false,
            Code::Neg(a) => a.uses_locals(),
            Code::Bin(_, a, b) => a.uses_locals() || b.uses_locals(),
            Code::Call(_, args) => args.iter().any(Code::uses_locals),
        }
    }
}
