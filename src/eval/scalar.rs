//! Numbers the evaluator runs on: plain `f64` for images, [`Dual`] for gradients.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A value with its exact gradient in the two physical coordinates (forward mode).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dual {
    pub v: f64,
    pub d: [f64; 2],
}

impl Dual {
    pub fn constant(v: f64) -> Dual {
        Dual { v, d: [0.0; 2] }
    }

    pub fn new(v: f64, d: [f64; 2]) -> Dual {
        Dual { v, d }
    }

    /// Chain rule: `f(self)` with `f'(self.v) = slope`.
    fn chain(self, v: f64, slope: f64) -> Dual {
        Dual {
            v,
            d: [slope * self.d[0], slope * self.d[1]],
        }
    }
}

/// What the tape needs of a number.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    fn constant(v: f64) -> Self;
    fn value(self) -> f64;
    fn powi(self, n: i32) -> Self;
    fn powf(self, e: Self) -> Self;
    fn sqrt(self) -> Self;
    fn exp(self) -> Self;
    fn ln(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn tan(self) -> Self;
    fn atan2(self, x: Self) -> Self;
    fn acosh(self) -> Self;
    fn abs(self) -> Self;
    /// The exact constant-deflection lens index `deflection(theta, r)`.
    fn deflection(theta: Self, r: Self) -> Self;
    /// `a` where the condition holds on values, else `b` (min, max, clamp, comparisons).
    fn select(cond: bool, a: Self, b: Self) -> Self {
        if cond { a } else { b }
    }
}

impl Scalar for f64 {
    fn constant(v: f64) -> f64 {
        v
    }
    fn value(self) -> f64 {
        self
    }
    fn powi(self, n: i32) -> f64 {
        f64::powi(self, n)
    }
    fn powf(self, e: f64) -> f64 {
        f64::powf(self, e)
    }
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    fn exp(self) -> f64 {
        f64::exp(self)
    }
    fn ln(self) -> f64 {
        f64::ln(self)
    }
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    fn cos(self) -> f64 {
        f64::cos(self)
    }
    fn tan(self) -> f64 {
        f64::tan(self)
    }
    fn atan2(self, x: f64) -> f64 {
        f64::atan2(self, x)
    }
    fn acosh(self) -> f64 {
        f64::acosh(self)
    }
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    fn deflection(theta: f64, r: f64) -> f64 {
        super::deflection::deflection(theta, r).n
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.v + o.v, [self.d[0] + o.d[0], self.d[1] + o.d[1]])
    }
}

impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.v - o.v, [self.d[0] - o.d[0], self.d[1] - o.d[1]])
    }
}

impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual::new(
            self.v * o.v,
            [
                self.d[0] * o.v + self.v * o.d[0],
                self.d[1] * o.v + self.v * o.d[1],
            ],
        )
    }
}

impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        let q = self.v / o.v;
        Dual::new(
            q,
            [
                (self.d[0] - q * o.d[0]) / o.v,
                (self.d[1] - q * o.d[1]) / o.v,
            ],
        )
    }
}

impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual::new(-self.v, [-self.d[0], -self.d[1]])
    }
}

impl Scalar for Dual {
    fn constant(v: f64) -> Dual {
        Dual::constant(v)
    }
    fn value(self) -> f64 {
        self.v
    }
    fn powi(self, n: i32) -> Dual {
        let v = self.v.powi(n);
        let slope = if n == 0 {
            0.0
        } else {
            f64::from(n) * self.v.powi(n - 1)
        };
        self.chain(v, slope)
    }
    fn powf(self, e: Dual) -> Dual {
        let v = self.v.powf(e.v);
        let da = if e.v == 0.0 {
            0.0
        } else {
            e.v * self.v.powf(e.v - 1.0)
        };
        // The ln term only when the exponent varies: a constant exponent allows a < 0.
        let de = if e.d == [0.0; 2] {
            0.0
        } else {
            v * self.v.ln()
        };
        Dual::new(
            v,
            [da * self.d[0] + de * e.d[0], da * self.d[1] + de * e.d[1]],
        )
    }
    fn sqrt(self) -> Dual {
        let v = self.v.sqrt();
        self.chain(v, 0.5 / v)
    }
    fn exp(self) -> Dual {
        let v = self.v.exp();
        self.chain(v, v)
    }
    fn ln(self) -> Dual {
        self.chain(self.v.ln(), 1.0 / self.v)
    }
    fn sin(self) -> Dual {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Dual {
        self.chain(self.v.cos(), -self.v.sin())
    }
    fn tan(self) -> Dual {
        let t = self.v.tan();
        self.chain(t, 1.0 + t * t)
    }
    fn atan2(self, x: Dual) -> Dual {
        let r2 = self.v * self.v + x.v * x.v;
        let (gy, gx) = (x.v / r2, -self.v / r2);
        Dual::new(
            self.v.atan2(x.v),
            [gy * self.d[0] + gx * x.d[0], gy * self.d[1] + gx * x.d[1]],
        )
    }
    fn acosh(self) -> Dual {
        self.chain(self.v.acosh(), 1.0 / (self.v * self.v - 1.0).sqrt())
    }
    fn abs(self) -> Dual {
        if self.v < 0.0 { -self } else { self }
    }
    fn deflection(theta: Dual, r: Dual) -> Dual {
        let s = super::deflection::deflection(theta.v, r.v);
        let (a, b) = (s.dn_dtheta, s.dn_dr);
        // Constant arguments contribute nothing, even where a partial is infinite.
        let part = |p: f64, d: f64| if d == 0.0 { 0.0 } else { p * d };
        Dual::new(
            s.n,
            [
                part(a, theta.d[0]) + part(b, r.d[0]),
                part(a, theta.d[1]) + part(b, r.d[1]),
            ],
        )
    }
}
