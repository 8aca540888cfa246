//! The one constant folder: evaluating resolved code on plain numbers, and
//! replacing every subexpression that no longer depends on the point by its value.

use super::ops::{binary, call};
use crate::ir::Code;

/// Value of `code` on plain numbers (locals as `[r, x, y, phi]`); a missing
/// parameter reads as NaN.
pub fn value(code: &Code, locals: &[f64; 4], params: &[f64]) -> f64 {
    match code {
        Code::Const(v) => *v,
        Code::Local(l) => locals[*l as usize],
        Code::Param(i) => params.get(*i as usize).copied().unwrap_or(f64::NAN),
        Code::Neg(a) => -value(a, locals, params),
        Code::Bin(op, a, b) => binary(*op, value(a, locals, params), value(b, locals, params)),
        Code::Call(f, args) => {
            let vals: Vec<f64> = args.iter().map(|a| value(a, locals, params)).collect();
            call(*f, &vals)
        }
    }
}

/// Fold one node whose operands are constants (keeps bodies small and constants exact).
pub fn fold(c: Code) -> Code {
    let all_const = match &c {
        Code::Neg(a) => matches!(**a, Code::Const(_)),
        Code::Bin(_, a, b) => matches!(**a, Code::Const(_)) && matches!(**b, Code::Const(_)),
        Code::Call(_, args) => args.iter().all(|a| matches!(a, Code::Const(_))),
        _ => false,
    };
    if all_const {
        Code::Const(value(&c, &[0.0; 4], &[]))
    } else {
        c
    }
}

/// Substitute parameter values and fold bottom-up what became constant.
pub fn bind(code: &Code, params: &[f64]) -> Code {
    match code {
        Code::Param(i) => Code::Const(params.get(*i as usize).copied().unwrap_or(f64::NAN)),
        Code::Const(_) | Code::Local(_) => code.clone(),
        Code::Neg(a) => fold(Code::Neg(Box::new(bind(a, params)))),
        Code::Bin(op, a, b) => fold(Code::Bin(
            *op,
            Box::new(bind(a, params)),
            Box::new(bind(b, params)),
        )),
        Code::Call(f, args) => fold(Code::Call(
            *f,
            args.iter().map(|a| bind(a, params)).collect(),
        )),
    }
}
