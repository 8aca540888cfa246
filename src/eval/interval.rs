//! [`Interval`]: bounds on what a tape computes in `f64` over a box of
//! coordinates, for finding a frame's brightest pixel without sampling every
//! pixel (`emit::bound`). Conservative for every operator: each value the plain
//! `f64` walk of the tape gives at a point of the box, unless NaN, lies within
//! the interval (`tests`: random tapes on random boxes).
//!
//! What is bounded is the floating-point computation, not the real function:
//! `+ - * /` and `sqrt` are correctly rounded, hence monotone, so their
//! endpoints computed in `f64` bound every point value exactly; libm's functions
//! (`exp`, `ln`, `pow`, ...) are within an ulp or so but not promised monotone,
//! so their endpoints are widened by a few ulps, and the deflection solve's
//! (a few ulps from the root) by 1e-12 relative. Where a bound would need care
//! it is not worth (`tan`, a power of a base that may be negative, a division by
//! an interval holding 0) the interval is every number.

use std::f64::consts::PI;

use super::tape::{Op, Tape};
use crate::ir::{BinOp, Builtin};

/// Every non-NaN value lies in `[lo, hi]` (either may be infinite); `nan`: a
/// value may be NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
    pub nan: bool,
}

/// Ulps by which a libm function's endpoints are widened (glibc's are within 1).
const LIBM_ULPS: u32 = 4;

/// Relative widening of the deflection lens's endpoints (its solve is within a
/// few ulps of the root, and the root is monotone in `r` and `theta`).
const DEFLECTION_REL: f64 = 1e-12;

impl Interval {
    /// Any number, or NaN.
    pub const ENTIRE: Interval = Interval {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
        nan: true,
    };

    /// The values `lo ..= hi` (no NaN), `lo <= hi`.
    pub fn new(lo: f64, hi: f64) -> Interval {
        debug_assert!(lo <= hi);
        Interval { lo, hi, nan: false }
    }

    /// The one value `v`.
    pub fn point(v: f64) -> Interval {
        if v.is_nan() {
            Interval::ENTIRE
        } else {
            Interval::new(v, v)
        }
    }

    /// Whether `v` is one of the values (NaN: if `nan`).
    pub fn contains(self, v: f64) -> bool {
        if v.is_nan() {
            self.nan
        } else {
            self.lo <= v && v <= self.hi
        }
    }

    /// The smallest interval holding both.
    pub fn hull(self, o: Interval) -> Interval {
        Interval {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
            nan: self.nan || o.nan,
        }
    }

    /// With NaN possible too.
    fn or_nan(self, nan: bool) -> Interval {
        Interval {
            nan: self.nan || nan,
            ..self
        }
    }

    /// The hull of endpoint values of a monotone (per argument) operation; any
    /// NaN among them (`inf - inf`, `0 * inf`) gives every number.
    fn of(vals: &[f64], nan: bool) -> Interval {
        if vals.iter().any(|v| v.is_nan()) {
            return Interval::ENTIRE;
        }
        let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Interval { lo, hi, nan }
    }

    /// Widened by `n` ulps each way (a libm function's endpoints).
    fn widen(self, n: u32) -> Interval {
        let (mut lo, mut hi) = (self.lo, self.hi);
        for _ in 0..n {
            lo = lo.next_down();
            hi = hi.next_up();
        }
        Interval { lo, hi, ..self }
    }
}

impl std::ops::Add for Interval {
    type Output = Interval;
    fn add(self, o: Interval) -> Interval {
        Interval::of(&[self.lo + o.lo, self.hi + o.hi], self.nan || o.nan)
    }
}

impl std::ops::Sub for Interval {
    type Output = Interval;
    fn sub(self, o: Interval) -> Interval {
        Interval::of(&[self.lo - o.hi, self.hi - o.lo], self.nan || o.nan)
    }
}

impl std::ops::Mul for Interval {
    type Output = Interval;
    fn mul(self, o: Interval) -> Interval {
        let (a, b) = (self, o);
        Interval::of(
            &[a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi],
            a.nan || b.nan,
        )
    }
}

impl std::ops::Div for Interval {
    type Output = Interval;
    fn div(self, o: Interval) -> Interval {
        let (a, b) = (self, o);
        if !(b.lo > 0.0 || b.hi < 0.0) {
            return Interval::ENTIRE;
        }
        Interval::of(
            &[a.lo / b.lo, a.lo / b.hi, a.hi / b.lo, a.hi / b.hi],
            a.nan || b.nan,
        )
    }
}

impl std::ops::Neg for Interval {
    type Output = Interval;
    fn neg(self) -> Interval {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
            nan: self.nan,
        }
    }
}

impl Interval {
    pub fn abs(self) -> Interval {
        let (lo, hi) = if self.lo >= 0.0 {
            (self.lo, self.hi)
        } else if self.hi <= 0.0 {
            (-self.hi, -self.lo)
        } else {
            (0.0, (-self.lo).max(self.hi))
        };
        Interval { lo, hi, ..self }
    }

    /// `f64::powi` (square and multiply: `(-x)^n` is `±x^n` bit for bit, and on
    /// `x >= 0` a product of monotone roundings, so monotone in `|x|`).
    pub fn powi(self, n: i32) -> Interval {
        if n == 0 {
            // `powi(x, 0)` is 1 for every x, NaN included.
            return Interval::point(1.0);
        }
        let m = n.unsigned_abs() as i32;
        let p = |x: f64| x.powi(m);
        let up = if m % 2 == 0 {
            let a = self.abs();
            Interval::of(&[p(a.lo), p(a.hi)], self.nan)
        } else {
            Interval::of(&[p(self.lo), p(self.hi)], self.nan)
        };
        if n > 0 { up } else { Interval::point(1.0) / up }
    }

    pub fn sqrt(self) -> Interval {
        if self.hi < 0.0 {
            return Interval::ENTIRE;
        }
        // `sqrt(-0)` is -0, the value 0.
        Interval::of(&[self.lo.max(0.0).sqrt(), self.hi.sqrt()], self.nan).or_nan(self.lo < 0.0)
    }

    pub fn exp(self) -> Interval {
        let e = Interval::of(&[self.lo.exp(), self.hi.exp()], self.nan).widen(LIBM_ULPS);
        Interval {
            lo: e.lo.max(0.0),
            ..e
        }
    }

    pub fn ln(self) -> Interval {
        if self.hi < 0.0 {
            return Interval::ENTIRE;
        }
        Interval::of(&[self.lo.max(0.0).ln(), self.hi.ln()], self.nan)
            .widen(LIBM_ULPS)
            .or_nan(self.lo < 0.0)
    }

    /// `f64::powf`: on a positive base `e ln b`'s extremes are at the box's
    /// corners, so `b^e`'s are; otherwise every number. `pow(x, 0)` and
    /// `pow(1, y)` are 1 even for a NaN `x` or `y`.
    pub fn powf(self, e: Interval) -> Interval {
        if self.lo <= 0.0 {
            return Interval::ENTIRE;
        }
        let (b, e2) = (self, e);
        let r = Interval::of(
            &[
                b.lo.powf(e2.lo),
                b.lo.powf(e2.hi),
                b.hi.powf(e2.lo),
                b.hi.powf(e2.hi),
            ],
            b.nan || e2.nan,
        )
        .widen(LIBM_ULPS);
        let r = Interval {
            lo: r.lo.max(0.0),
            ..r
        };
        if b.nan || e2.nan {
            r.hull(Interval::point(1.0))
        } else {
            r
        }
    }

    /// `sin` or `cos`: within [-1, 1]; NaN only from an infinite or NaN argument.
    fn wave(self) -> Interval {
        Interval::new(-1.0, 1.0).or_nan(self.nan || self.lo.is_infinite() || self.hi.is_infinite())
    }

    pub fn atan2(self, x: Interval) -> Interval {
        Interval::new((-PI).next_down(), PI.next_up()).or_nan(self.nan || x.nan)
    }

    pub fn acosh(self) -> Interval {
        if self.hi < 1.0 {
            return Interval::ENTIRE;
        }
        let lo = self.lo.max(1.0);
        let r = Interval::of(&[lo.acosh(), self.hi.acosh()], self.nan).widen(LIBM_ULPS);
        Interval {
            lo: r.lo.max(0.0),
            ..r
        }
        .or_nan(self.lo < 1.0)
    }

    /// `deflection(theta, r).n` for `theta` in `[0, 8 pi]`: 1 for `r >= 1`, infinite for `r <= 0` (1 at
    /// `theta = 0`), else at least 1, decreasing in `r` and increasing in
    /// `theta` (`dn/dr < 0 <= dn/dtheta`); NaN for a negative or infinite
    /// `theta` or a NaN `r`.
    pub fn deflection(theta: Interval, r: Interval) -> Interval {
        // Lenses turn by at most 2 pi; beyond a few turns the bound is not
        // needed (and the solve's accuracy not checked there).
        if !(theta.lo >= 0.0 && theta.hi <= 8.0 * PI) || theta.nan {
            return Interval::ENTIRE;
        }
        let n = |t: f64, r: f64| super::deflection::deflection(t, r).n;
        let lo = (n(theta.lo, r.hi) * (1.0 - DEFLECTION_REL)).max(1.0);
        let hi = if r.lo <= 0.0 {
            f64::INFINITY
        } else {
            n(theta.hi, r.lo) * (1.0 + DEFLECTION_REL)
        };
        Interval {
            lo,
            hi: hi.max(lo),
            nan: r.nan,
        }
    }

    /// `min` as the tape takes it (`a` where `a <= b`, else `b`): one of the two,
    /// so their hull when either may be NaN.
    fn min(self, o: Interval) -> Interval {
        if self.nan || o.nan {
            return self.hull(o);
        }
        Interval::new(self.lo.min(o.lo), self.hi.min(o.hi))
    }

    fn max(self, o: Interval) -> Interval {
        if self.nan || o.nan {
            return self.hull(o);
        }
        Interval::new(self.lo.max(o.lo), self.hi.max(o.hi))
    }
}

/// A binary operator on intervals ([`super::ops::binary`]).
fn binary(op: BinOp, a: Interval, b: Interval) -> Interval {
    match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
        BinOp::Pow => a.powf(b),
        // A truth value, 0 or 1, whatever the operands.
        BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne => {
            Interval::new(0.0, 1.0)
        }
    }
}

/// A builtin on intervals ([`super::ops::call`]).
fn call(f: Builtin, a: &[Interval]) -> Interval {
    match f {
        Builtin::Sqrt => a[0].sqrt(),
        Builtin::Exp => a[0].exp(),
        Builtin::Ln => a[0].ln(),
        Builtin::Pow => a[0].powf(a[1]),
        Builtin::Sin | Builtin::Cos => a[0].wave(),
        Builtin::Tan => Interval::ENTIRE,
        Builtin::Atan2 => a[0].atan2(a[1]),
        Builtin::Acosh => a[0].acosh(),
        Builtin::Abs => a[0].abs(),
        Builtin::Min => a[0].min(a[1]),
        Builtin::Max => a[0].max(a[1]),
        Builtin::Clamp => a[0].max(a[1]).min(a[2]),
        Builtin::Deflection => Interval::deflection(a[0], a[1]),
    }
}

impl Tape {
    /// Bounds on [`Tape::eval`]'s `f64` value over every point of the box
    /// `locals` (`[r, x, y, phi]`, each an interval).
    pub fn bound(&self, locals: &[Interval; 4]) -> Interval {
        let mut stack: Vec<Interval> = Vec::with_capacity(self.depth.max(1));
        for op in &self.ops {
            match *op {
                Op::Const(v) => stack.push(Interval::point(v)),
                Op::Local(l) => {
                    stack.push(locals.get(l as usize).copied().unwrap_or(Interval::ENTIRE))
                }
                Op::Neg => {
                    let a = stack.pop().expect("a compiled tape");
                    stack.push(-a);
                }
                Op::PowI(n) => {
                    let a = stack.pop().expect("a compiled tape");
                    stack.push(a.powi(n));
                }
                Op::Bin(op) => {
                    let b = stack.pop().expect("a compiled tape");
                    let a = stack.pop().expect("a compiled tape");
                    stack.push(binary(op, a, b));
                }
                Op::Call(f) => {
                    let at = stack.len() - f.arity();
                    let v = call(f, &stack[at..]);
                    stack.truncate(at);
                    stack.push(v);
                }
            }
        }
        stack.pop().unwrap_or(Interval::ENTIRE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{Code, Local};

    /// A small deterministic generator (xorshift), so failures reproduce.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        fn unit(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }
        /// A number of varied size and sign, with the occasional special one.
        fn number(&mut self) -> f64 {
            match self.below(12) {
                0 => 0.0,
                1 => -0.0,
                2 => 1.0,
                3 => [0.5, 2.0, PI, 1e-300, 1e300, -1.0][self.below(6)],
                _ => {
                    let m = self.unit() * 4.0 - 2.0;
                    m * 10f64.powi(self.below(7) as i32 - 3)
                }
            }
        }
    }

    /// A random expression of the lens-local coordinates, `depth` deep.
    fn code(g: &mut Rng, depth: u32) -> Code {
        let leaf = |g: &mut Rng| match g.below(3) {
            0 => Code::Const(g.number()),
            _ => Code::Local([Local::R, Local::X, Local::Y, Local::Phi][g.below(4)]),
        };
        if depth == 0 || g.below(5) == 0 {
            return leaf(g);
        }
        let sub = |g: &mut Rng| Box::new(code(g, depth - 1));
        match g.below(4) {
            0 => Code::Neg(sub(g)),
            1 => {
                let ops = [
                    BinOp::Add,
                    BinOp::Sub,
                    BinOp::Mul,
                    BinOp::Div,
                    BinOp::Pow,
                    BinOp::Lt,
                    BinOp::Ge,
                    BinOp::Eq,
                ];
                let op = ops[g.below(ops.len())];
                let a = sub(g);
                // Small integer powers compile to `PowI`.
                let b = if op == BinOp::Pow && g.below(2) == 0 {
                    Box::new(Code::Const(g.below(9) as f64 - 4.0))
                } else {
                    sub(g)
                };
                Code::Bin(op, a, b)
            }
            _ => {
                let (_, f) = Builtin::ALL[g.below(Builtin::ALL.len())];
                let args = (0..f.arity())
                    .map(|k| {
                        // `deflection`'s angle: mostly a sensible one.
                        if f == Builtin::Deflection && k == 0 && g.below(4) != 0 {
                            Code::Const(g.unit() * 2.0 * PI)
                        } else {
                            code(g, depth - 1)
                        }
                    })
                    .collect();
                Code::Call(f, args)
            }
        }
    }

    /// A random box of coordinates: each a point, a narrow or a wide interval.
    fn boxed(g: &mut Rng) -> [(f64, f64); 4] {
        std::array::from_fn(|_| {
            let a = g.number();
            let w = match g.below(4) {
                0 => 0.0,
                1 => a.abs() * 1e-6,
                _ => g.unit() * 10f64.powi(g.below(5) as i32 - 2),
            };
            (a, a + w)
        })
    }

    /// Points of a box: its corners and random points within.
    fn points(g: &mut Rng, b: &[(f64, f64); 4]) -> Vec<[f64; 4]> {
        let mut ps: Vec<[f64; 4]> = (0..16)
            .map(|m| std::array::from_fn(|i| if m >> i & 1 == 0 { b[i].0 } else { b[i].1 }))
            .collect();
        for _ in 0..48 {
            ps.push(std::array::from_fn(|i| {
                let (lo, hi) = b[i];
                (lo + g.unit() * (hi - lo)).clamp(lo, hi)
            }));
        }
        ps
    }

    #[test]
    fn every_point_value_lies_within_the_bound() {
        let mut g = Rng(0x9e37_79b9_7f4a_7c15);
        let (mut checked, mut finite) = (0usize, 0usize);
        for _ in 0..4000 {
            let c = code(&mut g, 4);
            let tape = Tape::compile(&c, &[]);
            let b = boxed(&mut g);
            let bound = tape.bound(&b.map(|(lo, hi)| Interval::new(lo, hi)));
            for p in points(&mut g, &b) {
                let v: f64 = tape.eval(&p);
                assert!(
                    bound.contains(v),
                    "{c:?} at {p:?} (box {b:?}) = {v:e}, not within {bound:?}"
                );
                checked += 1;
                finite +=
                    usize::from(v.is_finite() && bound.hi.is_finite() && bound.lo.is_finite());
            }
        }
        // The test must bound something, not only say "every number".
        assert!(
            finite > checked / 10,
            "{finite} of {checked} finitely bounded"
        );
    }

    #[test]
    fn the_lenses_bounds_are_tight_enough_to_prune() {
        // `deflection(pi/2, r)` over r in [0.5, 0.6]: between its end values.
        let t = Tape::compile(
            &Code::Call(
                Builtin::Deflection,
                vec![Code::Const(PI / 2.0), Code::Local(Local::R)],
            ),
            &[],
        );
        let all = Interval::new(-1.0, 1.0);
        let b = t.bound(&[Interval::new(0.5, 0.6), all, all, all]);
        let n = |r: f64| super::super::deflection::deflection(PI / 2.0, r).n;
        assert!(b.lo <= n(0.6) && b.lo > n(0.6) * (1.0 - 1e-11), "{b:?}");
        assert!(b.hi >= n(0.5) && b.hi < n(0.5) * (1.0 + 1e-11), "{b:?}");
        assert!(!b.nan);
        // The rally's `1 / r` over r in [2, 4]: [0.25, 0.5] exactly.
        let one = Interval::point(1.0);
        assert_eq!(one / Interval::new(2.0, 4.0), Interval::new(0.25, 0.5));
    }
}
