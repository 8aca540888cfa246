//! [`Dual3`]: a value with its exact gradient in the three coordinates of a
//! volume (forward mode), the 3D twin of [`super::Dual`].

use std::ops::{Add, Div, Mul, Neg, Sub};

use super::scalar::Scalar;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dual3 {
    pub v: f64,
    pub d: [f64; 3],
}

impl Dual3 {
    pub fn new(v: f64, d: [f64; 3]) -> Dual3 {
        Dual3 { v, d }
    }

    /// `f(self)` with `f'(self.v) = slope`.
    fn chain(self, v: f64, slope: f64) -> Dual3 {
        Dual3::new(v, self.d.map(|d| slope * d))
    }

    /// `a * self.d + b * o.d`, componentwise.
    fn mix(a: f64, s: [f64; 3], b: f64, o: [f64; 3]) -> [f64; 3] {
        [
            a * s[0] + b * o[0],
            a * s[1] + b * o[1],
            a * s[2] + b * o[2],
        ]
    }
}

impl Add for Dual3 {
    type Output = Dual3;
    fn add(self, o: Dual3) -> Dual3 {
        Dual3::new(self.v + o.v, Dual3::mix(1.0, self.d, 1.0, o.d))
    }
}

impl Sub for Dual3 {
    type Output = Dual3;
    fn sub(self, o: Dual3) -> Dual3 {
        Dual3::new(self.v - o.v, Dual3::mix(1.0, self.d, -1.0, o.d))
    }
}

impl Mul for Dual3 {
    type Output = Dual3;
    fn mul(self, o: Dual3) -> Dual3 {
        Dual3::new(self.v * o.v, Dual3::mix(o.v, self.d, self.v, o.d))
    }
}

impl Div for Dual3 {
    type Output = Dual3;
    fn div(self, o: Dual3) -> Dual3 {
        let q = self.v / o.v;
        Dual3::new(q, Dual3::mix(1.0 / o.v, self.d, -q / o.v, o.d))
    }
}

impl Neg for Dual3 {
    type Output = Dual3;
    fn neg(self) -> Dual3 {
        Dual3::new(-self.v, self.d.map(|d| -d))
    }
}

impl Scalar for Dual3 {
    fn constant(v: f64) -> Dual3 {
        Dual3::new(v, [0.0; 3])
    }
    fn value(self) -> f64 {
        self.v
    }
    fn powi(self, n: i32) -> Dual3 {
        let v = self.v.powi(n);
        let slope = if n == 0 {
            0.0
        } else {
            f64::from(n) * self.v.powi(n - 1)
        };
        self.chain(v, slope)
    }
    fn powf(self, e: Dual3) -> Dual3 {
        let v = self.v.powf(e.v);
        let da = if e.v == 0.0 {
            0.0
        } else {
            e.v * self.v.powf(e.v - 1.0)
        };
        // The ln term only when the exponent varies: a constant exponent allows a < 0.
        let de = if e.d == [0.0; 3] {
            0.0
        } else {
            v * self.v.ln()
        };
        Dual3::new(v, Dual3::mix(da, self.d, de, e.d))
    }
    fn sqrt(self) -> Dual3 {
        let v = self.v.sqrt();
        self.chain(v, 0.5 / v)
    }
    fn exp(self) -> Dual3 {
        let v = self.v.exp();
        self.chain(v, v)
    }
    fn ln(self) -> Dual3 {
        self.chain(self.v.ln(), 1.0 / self.v)
    }
    fn sin(self) -> Dual3 {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn cos(self) -> Dual3 {
        self.chain(self.v.cos(), -self.v.sin())
    }
    fn tan(self) -> Dual3 {
        let t = self.v.tan();
        self.chain(t, 1.0 + t * t)
    }
    fn atan2(self, x: Dual3) -> Dual3 {
        let r2 = self.v * self.v + x.v * x.v;
        let (gy, gx) = (x.v / r2, -self.v / r2);
        Dual3::new(self.v.atan2(x.v), Dual3::mix(gy, self.d, gx, x.d))
    }
    fn acosh(self) -> Dual3 {
        self.chain(self.v.acosh(), 1.0 / (self.v * self.v - 1.0).sqrt())
    }
    fn abs(self) -> Dual3 {
        if self.v < 0.0 { -self } else { self }
    }
    fn deflection(theta: Dual3, r: Dual3) -> Dual3 {
        let s = super::deflection::deflection(theta.v, r.v);
        let (a, b) = (s.dn_dtheta, s.dn_dr);
        // Constant arguments contribute nothing, even where a partial is infinite.
        let part = |p: f64, d: f64| if d == 0.0 { 0.0 } else { p * d };
        Dual3::new(
            s.n,
            std::array::from_fn(|i| part(a, theta.d[i]) + part(b, r.d[i])),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_of_a_product_and_a_root() {
        // f = sqrt(x^2 + y^2 + z^2) * z at (1, 2, 2): f = 6, grad = (2/3, 4/3, 3 + 4/3).
        let x = Dual3::new(1.0, [1.0, 0.0, 0.0]);
        let y = Dual3::new(2.0, [0.0, 1.0, 0.0]);
        let z = Dual3::new(2.0, [0.0, 0.0, 1.0]);
        let f = (x * x + y * y + z * z).sqrt() * z;
        assert!((f.v - 6.0).abs() < 1e-15);
        let want = [2.0 / 3.0, 4.0 / 3.0, 3.0 + 4.0 / 3.0];
        for (got, want) in f.d.iter().zip(want) {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
    }
}
