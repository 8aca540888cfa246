//! A metric body compiled to a flat stack program, with its parameters bound.
//! Walking a tape is several times faster than walking the expression tree.

use super::fold::bind_at;
use super::ops::{binary, call};
use super::scalar::Scalar;
use crate::ir::{BinOp, Builtin, Code, Local};

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Op {
    Const(f64),
    Local(Local),
    Neg,
    Bin(BinOp),
    PowI(i32),
    Call(Builtin),
}

/// Deepest stack a tape may use without touching the heap.
const STACK: usize = 32;

/// A stack deep enough for most metrics (`2 / (1 + r^2)` needs 3).
const SHALLOW: usize = 6;

#[derive(Clone, Debug)]
pub struct Tape {
    pub(super) ops: Vec<Op>,
    pub(super) depth: usize,
}

impl Tape {
    /// Compile `code` with parameter values bound (constants are folded).
    pub fn compile(code: &Code, params: &[f64]) -> Tape {
        Tape::compile_at(code, params, None)
    }

    /// `compile`, with the time `t` bound too when given (a body that reads `t`).
    pub fn compile_at(code: &Code, params: &[f64], t: Option<f64>) -> Tape {
        let mut ops = Vec::new();
        emit(&bind_at(code, params, t), &mut ops);
        let mut depth = 0usize;
        let mut max = 0usize;
        for op in &ops {
            match op {
                Op::Const(_) | Op::Local(_) => depth += 1,
                Op::Neg | Op::PowI(_) => {}
                Op::Bin(_) => depth -= 1,
                Op::Call(f) => depth -= f.arity() - 1,
            }
            max = max.max(depth);
        }
        Tape { ops, depth: max }
    }

    /// The value at lens-local coordinates `[r, x, y, phi]`.
    pub fn eval<S: Scalar + Default>(&self, locals: &[S; 4]) -> S {
        self.eval_at(locals)
    }

    /// The value at volume lens-local coordinates `[r, x, y, phi, z]` (`r` the 3D
    /// radius).
    pub fn eval_3d<S: Scalar + Default>(&self, locals: &[S; 5]) -> S {
        self.eval_at(locals)
    }

    /// Run the tape on a stack no deeper than it needs (a shallow one is cheap to
    /// set up, and this runs once per pixel and layer); a tape that only reads a
    /// coordinate (`intensity r`) is that coordinate, as running it would give.
    fn eval_at<S: Scalar + Default, const N: usize>(&self, locals: &[S; N]) -> S {
        if let [Op::Local(l)] = self.ops.as_slice() {
            return locals
                .get(*l as usize)
                .copied()
                .unwrap_or(S::constant(f64::NAN));
        }
        if self.depth <= SHALLOW {
            let mut stack = [S::default(); SHALLOW];
            self.run(locals, &mut stack)
        } else if self.depth <= STACK {
            let mut stack = [S::default(); STACK];
            self.run(locals, &mut stack)
        } else {
            let mut stack = vec![S::default(); self.depth];
            self.run(locals, &mut stack)
        }
    }

    /// Whether the tape reads a lens-local coordinate (so callers can skip `atan2`).
    pub fn uses(&self, l: Local) -> bool {
        self.ops.contains(&Op::Local(l))
    }

    /// Whether the tape can run on [`super::lanes::Lanes4`]: it never branches on
    /// a value (no comparison, `min`, `max` or `clamp`), as
    /// [`super::lanes::lanewise`] says of its body.
    pub fn lanewise(&self) -> bool {
        self.ops.iter().all(|op| match op {
            Op::Bin(b) => matches!(
                b,
                BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Pow
            ),
            Op::Call(f) => !matches!(f, Builtin::Min | Builtin::Max | Builtin::Clamp),
            Op::Const(_) | Op::Local(_) | Op::Neg | Op::PowI(_) => true,
        })
    }

    /// Whether two tapes are the same program, constants bit for bit (so they give
    /// the same bits at every point; `0.0` and `-0.0` differ).
    pub fn same(&self, other: &Tape) -> bool {
        self.ops.len() == other.ops.len()
            && self.ops.iter().zip(&other.ops).all(|(a, b)| match (a, b) {
                (Op::Const(x), Op::Const(y)) => x.to_bits() == y.to_bits(),
                _ => a == b,
            })
    }

    /// The coordinate the body is, when it is one alone (`intensity r`): its
    /// value at a point is that coordinate's, as [`Tape::eval`] gives it.
    pub fn coordinate(&self) -> Option<Local> {
        match self.ops.as_slice() {
            [Op::Local(l)] => Some(*l),
            _ => None,
        }
    }

    /// True when the body does not depend on the point (a uniform metric).
    pub fn constant_value(&self) -> Option<f64> {
        match self.ops.as_slice() {
            [Op::Const(v)] => Some(*v),
            _ => None,
        }
    }

    fn run<S: Scalar, const N: usize>(&self, locals: &[S; N], stack: &mut [S]) -> S {
        let mut top = 0usize;
        for op in &self.ops {
            match *op {
                Op::Const(v) => {
                    stack[top] = S::constant(v);
                    top += 1;
                }
                Op::Local(l) => {
                    // `Z` (index 4) never reaches a 2D tape: resolve refuses such
                    // a metric in a field; `T` is bound when placed. NaN rather
                    // than a panic if either did.
                    stack[top] = locals
                        .get(l as usize)
                        .copied()
                        .unwrap_or(S::constant(f64::NAN));
                    top += 1;
                }
                Op::Neg => stack[top - 1] = -stack[top - 1],
                Op::PowI(n) => stack[top - 1] = stack[top - 1].powi(n),
                Op::Bin(op) => {
                    top -= 1;
                    let (a, b) = (stack[top - 1], stack[top]);
                    stack[top - 1] = binary(op, a, b);
                }
                Op::Call(f) => {
                    let n = f.arity();
                    top -= n - 1;
                    let args = &stack[top - 1..top - 1 + n];
                    stack[top - 1] = call(f, args);
                }
            }
        }
        stack[0]
    }
}

fn emit(code: &Code, ops: &mut Vec<Op>) {
    match code {
        Code::Const(v) => ops.push(Op::Const(*v)),
        Code::Local(l) => ops.push(Op::Local(*l)),
        Code::Param(_) => ops.push(Op::Const(f64::NAN)),
        Code::Neg(a) => {
            emit(a, ops);
            ops.push(Op::Neg);
        }
        // Small integer powers (`r^2`) are exact and fast as repeated products.
        Code::Bin(BinOp::Pow, a, b) if matches!(**b, Code::Const(e) if e.fract() == 0.0 && e.abs() <= 64.0) =>
        {
            let Code::Const(e) = **b else { unreachable!() };
            emit(a, ops);
            ops.push(Op::PowI(e as i32));
        }
        Code::Bin(op, a, b) => {
            emit(a, ops);
            emit(b, ops);
            ops.push(Op::Bin(*op));
        }
        Code::Call(f, args) => {
            for a in args {
                emit(a, ops);
            }
            ops.push(Op::Call(*f));
        }
    }
}
