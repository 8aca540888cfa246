//! [`Lanes4`]: four plain numbers evaluated together, so one walk of a tape
//! serves four points (a 3D finite robot's four sensors). Every lane gets the
//! very operations an `f64` walk would do, in the same order: the results are
//! bit-identical to four separate walks.
//!
//! A tape's comparisons and `min`/`max`/`clamp` branch on one value
//! ([`Scalar::value`]), which four lanes do not have: only bodies without them
//! ([`lanewise`]) may run on lanes.

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::scalar::Scalar;
use crate::ir::{BinOp, Builtin, Code};

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Lanes4(pub [f64; 4]);

impl Lanes4 {
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Lanes4 {
        let a = self.0;
        Lanes4([f(a[0]), f(a[1]), f(a[2]), f(a[3])])
    }

    #[inline(always)]
    fn zip(self, o: Lanes4, f: impl Fn(f64, f64) -> f64) -> Lanes4 {
        let (a, b) = (self.0, o.0);
        Lanes4([f(a[0], b[0]), f(a[1], b[1]), f(a[2], b[2]), f(a[3], b[3])])
    }
}

/// Whether `code` can run on [`Lanes4`]: it never branches on a value.
pub fn lanewise(code: &Code) -> bool {
    match code {
        Code::Const(_) | Code::Local(_) | Code::Param(_) => true,
        Code::Neg(a) => lanewise(a),
        Code::Bin(op, a, b) => {
            matches!(
                op,
                BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div | BinOp::Pow
            ) && lanewise(a)
                && lanewise(b)
        }
        Code::Call(f, args) => {
            !matches!(f, Builtin::Min | Builtin::Max | Builtin::Clamp) && args.iter().all(lanewise)
        }
    }
}

/// `x^n` as `f64::powi` computes it (compiler-rt's `__powidf2`: square and
/// multiply, the reciprocal last for `n < 0`), bit for bit, without a call.
#[inline]
fn powi(mut a: f64, n: i32) -> f64 {
    let recip = n < 0;
    let mut b = n.unsigned_abs();
    let mut r = 1.0;
    loop {
        if b & 1 != 0 {
            r *= a;
        }
        b /= 2;
        if b == 0 {
            break;
        }
        a *= a;
    }
    if recip { 1.0 / r } else { r }
}

impl Add for Lanes4 {
    type Output = Lanes4;
    #[inline(always)]
    fn add(self, o: Lanes4) -> Lanes4 {
        let (a, b) = (self.0, o.0);
        Lanes4([a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]])
    }
}

impl Sub for Lanes4 {
    type Output = Lanes4;
    #[inline(always)]
    fn sub(self, o: Lanes4) -> Lanes4 {
        let (a, b) = (self.0, o.0);
        Lanes4([a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]])
    }
}

impl Mul for Lanes4 {
    type Output = Lanes4;
    #[inline(always)]
    fn mul(self, o: Lanes4) -> Lanes4 {
        let (a, b) = (self.0, o.0);
        Lanes4([a[0] * b[0], a[1] * b[1], a[2] * b[2], a[3] * b[3]])
    }
}

impl Div for Lanes4 {
    type Output = Lanes4;
    #[inline(always)]
    fn div(self, o: Lanes4) -> Lanes4 {
        let (a, b) = (self.0, o.0);
        Lanes4([a[0] / b[0], a[1] / b[1], a[2] / b[2], a[3] / b[3]])
    }
}

impl Neg for Lanes4 {
    type Output = Lanes4;
    #[inline(always)]
    fn neg(self) -> Lanes4 {
        let a = self.0;
        Lanes4([-a[0], -a[1], -a[2], -a[3]])
    }
}

impl Scalar for Lanes4 {
    #[inline(always)]
    fn constant(v: f64) -> Lanes4 {
        Lanes4([v; 4])
    }
    /// The first lane: only a body that is [`lanewise`] runs on lanes, and it
    /// never asks.
    fn value(self) -> f64 {
        self.0[0]
    }
    #[inline(always)]
    fn powi(self, n: i32) -> Lanes4 {
        self.map(|a| powi(a, n))
    }
    fn powf(self, e: Lanes4) -> Lanes4 {
        self.zip(e, f64::powf)
    }
    #[inline(always)]
    fn sqrt(self) -> Lanes4 {
        self.map(f64::sqrt)
    }
    fn exp(self) -> Lanes4 {
        self.map(f64::exp)
    }
    fn ln(self) -> Lanes4 {
        self.map(f64::ln)
    }
    fn sin(self) -> Lanes4 {
        self.map(f64::sin)
    }
    fn cos(self) -> Lanes4 {
        self.map(f64::cos)
    }
    fn tan(self) -> Lanes4 {
        self.map(f64::tan)
    }
    fn atan2(self, x: Lanes4) -> Lanes4 {
        self.zip(x, f64::atan2)
    }
    fn acosh(self) -> Lanes4 {
        self.map(f64::acosh)
    }
    #[inline(always)]
    fn abs(self) -> Lanes4 {
        self.map(f64::abs)
    }
    fn deflection(theta: Lanes4, r: Lanes4) -> Lanes4 {
        theta.zip(r, <f64 as Scalar>::deflection)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::Tape;
    use crate::ir::Local as L;

    #[test]
    fn powi_is_f64_powi_bit_for_bit() {
        let xs = [
            0.0,
            -0.0,
            1.0,
            -1.5,
            0.3,
            7.77e-3,
            1.0 / 3.0,
            123.456,
            1e150,
            -2.5e-160,
        ];
        for &x in &xs {
            for n in -9..=9 {
                let (a, b) = (powi(x, n), x.powi(std::hint::black_box(n)));
                assert!(a.to_bits() == b.to_bits(), "{x}^{n}: {a} vs {b}");
            }
        }
    }

    fn tape(code: &Code) -> Tape {
        Tape::compile(code, &[])
    }

    #[test]
    fn a_tape_on_lanes_is_four_walks_bit_for_bit() {
        use Code::*;
        let r = || Box::new(Local(L::R));
        // 2 / (1 + r^2) and sqrt(2 - r^2) * exp(x) + atan2(y, z)^1.5
        let fisheye = Bin(
            BinOp::Div,
            Box::new(Const(2.0)),
            Box::new(Bin(
                BinOp::Add,
                Box::new(Const(1.0)),
                Box::new(Bin(BinOp::Pow, r(), Box::new(Const(2.0)))),
            )),
        );
        let mixed = Bin(
            BinOp::Add,
            Box::new(Bin(
                BinOp::Mul,
                Box::new(Call(
                    Builtin::Sqrt,
                    vec![Bin(
                        BinOp::Sub,
                        Box::new(Const(2.0)),
                        Box::new(Bin(BinOp::Mul, r(), r())),
                    )],
                )),
                Box::new(Call(Builtin::Exp, vec![Local(L::X)])),
            )),
            Box::new(Bin(
                BinOp::Pow,
                Box::new(Call(
                    Builtin::Atan2,
                    vec![Local(L::Y), Call(Builtin::Abs, vec![Local(L::Z)])],
                )),
                Box::new(Const(1.5)),
            )),
        );
        for code in [fisheye, mixed] {
            assert!(lanewise(&code));
            let t = tape(&code);
            let pts: [[f64; 5]; 4] = [
                [0.3, 0.1, 0.2, 0.0, 0.4],
                [0.9, -0.5, 0.7, 0.0, -0.1],
                [0.0, 0.0, 0.0, 0.0, 0.0],
                [1.2, 0.8, -0.9, 0.0, 0.25],
            ];
            let lanes: [Lanes4; 5] = std::array::from_fn(|i| Lanes4(pts.map(|p| p[i])));
            let got = t.eval_3d(&lanes);
            for (j, p) in pts.iter().enumerate() {
                let want: f64 = t.eval_3d(p);
                assert!(got.0[j].to_bits() == want.to_bits(), "lane {j}");
            }
        }
    }

    #[test]
    fn branching_bodies_are_not_lanewise() {
        use Code::*;
        let r = || Local(L::R);
        assert!(!lanewise(&Call(Builtin::Min, vec![r(), Const(1.0)])));
        assert!(!lanewise(&Bin(
            BinOp::Lt,
            Box::new(r()),
            Box::new(Const(1.0))
        )));
        assert!(!lanewise(&Neg(Box::new(Call(
            Builtin::Clamp,
            vec![r(), Const(0.0), Const(1.0)]
        )))));
    }
}
