//! The operators and builtins on any scalar: the one definition of what each means,
//! used by tapes (on `f64` and duals) and by constant folding.

use super::scalar::Scalar;
use crate::ir::{BinOp, Builtin};

/// One operator on numbers.
pub fn binary<S: Scalar>(op: BinOp, a: S, b: S) -> S {
    let truth = |c: bool| S::constant(f64::from(u8::from(c)));
    match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
        BinOp::Pow => a.powf(b),
        BinOp::Lt => truth(a.value() < b.value()),
        BinOp::Le => truth(a.value() <= b.value()),
        BinOp::Gt => truth(a.value() > b.value()),
        BinOp::Ge => truth(a.value() >= b.value()),
        BinOp::Eq => truth(a.value() == b.value()),
        BinOp::Ne => truth(a.value() != b.value()),
    }
}

/// One builtin on numbers.
pub fn call<S: Scalar>(f: Builtin, a: &[S]) -> S {
    match f {
        Builtin::Sqrt => a[0].sqrt(),
        Builtin::Exp => a[0].exp(),
        Builtin::Ln => a[0].ln(),
        Builtin::Pow => a[0].powf(a[1]),
        Builtin::Sin => a[0].sin(),
        Builtin::Cos => a[0].cos(),
        Builtin::Tan => a[0].tan(),
        Builtin::Atan2 => a[0].atan2(a[1]),
        Builtin::Acosh => a[0].acosh(),
        Builtin::Abs => a[0].abs(),
        Builtin::Min => S::select(a[0].value() <= a[1].value(), a[0], a[1]),
        Builtin::Max => S::select(a[0].value() >= a[1].value(), a[0], a[1]),
        Builtin::Clamp => {
            let lo = S::select(a[0].value() >= a[1].value(), a[0], a[1]);
            S::select(lo.value() <= a[2].value(), lo, a[2])
        }
        Builtin::Deflection => S::deflection(a[0], a[1]),
    }
}
