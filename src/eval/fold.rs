//! The one constant folder: evaluating resolved code on plain numbers, and
//! replacing every subexpression that no longer depends on the point by its value.

use super::ops::{binary, call};
use crate::ir::{Code, Local};

/// Value of `code` on plain numbers (locals as `[r, x, y, phi, z, t]`, as many as
/// given); a missing local or parameter reads as NaN.
pub fn value(code: &Code, locals: &[f64], params: &[f64]) -> f64 {
    match code {
        Code::Const(v) => *v,
        Code::Local(l) => locals.get(*l as usize).copied().unwrap_or(f64::NAN),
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
    bind_at(code, params, None)
}

/// `bind`, and with `t` given, the time `Local::T` too (a metric body that reads
/// `t`, placed as shown at that time).
pub fn bind_at(code: &Code, params: &[f64], t: Option<f64>) -> Code {
    match code {
        Code::Param(i) => Code::Const(params.get(*i as usize).copied().unwrap_or(f64::NAN)),
        Code::Local(Local::T) => match t {
            Some(t) => Code::Const(t),
            None => code.clone(),
        },
        Code::Const(_) | Code::Local(_) => code.clone(),
        Code::Neg(a) => fold(Code::Neg(Box::new(bind_at(a, params, t)))),
        Code::Bin(op, a, b) => fold(Code::Bin(
            *op,
            Box::new(bind_at(a, params, t)),
            Box::new(bind_at(b, params, t)),
        )),
        Code::Call(f, args) => fold(Code::Call(
            *f,
            args.iter().map(|a| bind_at(a, params, t)).collect(),
        )),
    }
}

/// Value at time `t` of a field-level code that may read `t` (and nothing else local).
pub fn value_at(code: &Code, t: f64) -> f64 {
    let mut locals = [f64::NAN; 6];
    locals[Local::T as usize] = t;
    value(code, &locals, &[])
}
