//! Analytic fields for the integrator's own tests (the product's metrics live in lib/*.stm).

use super::scene::Scene;

/// Constant intensity.
#[derive(Clone, Copy, Debug)]
pub struct Uniform(pub f64);

impl Scene for Uniform {
    fn intensity(&self, _p: [f64; 2]) -> f64 {
        self.0
    }
    fn intensity_grad(&self, _p: [f64; 2]) -> (f64, [f64; 2]) {
        (self.0, [0.0, 0.0])
    }
}

/// `I = i0 + g . p` (may go to zero: a stall test).
#[derive(Clone, Copy, Debug)]
pub struct LinearRamp {
    pub i0: f64,
    pub g: [f64; 2],
}

impl Scene for LinearRamp {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        self.i0 + self.g[0] * p[0] + self.g[1] * p[1]
    }
    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        (self.intensity(p), self.g)
    }
}

/// Rally point: `I = gain * |p - target|` (whole-field metric).
#[derive(Clone, Copy, Debug)]
pub struct Rally {
    pub target: [f64; 2],
    pub gain: f64,
}

impl Scene for Rally {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        self.gain * (p[0] - self.target[0]).hypot(p[1] - self.target[1])
    }
    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let d = [p[0] - self.target[0], p[1] - self.target[1]];
        let r = d[0].hypot(d[1]);
        if r == 0.0 {
            return (0.0, [0.0, 0.0]);
        }
        (self.gain * r, [self.gain * d[0] / r, self.gain * d[1] / r])
    }
}

/// Maxwell fisheye, untruncated: `n = 2 / (1 + r^2)`, `r = |p - c| / radius`,
/// i.e. `I = i0 (1 + r^2) / 2`.
#[derive(Clone, Copy, Debug)]
pub struct Fisheye {
    pub center: [f64; 2],
    pub radius: f64,
    pub i0: f64,
}

impl Fisheye {
    pub fn index(&self, p: [f64; 2]) -> f64 {
        self.i0 / self.intensity(p)
    }
}

impl Scene for Fisheye {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        let (dx, dy) = (p[0] - self.center[0], p[1] - self.center[1]);
        let r2 = (dx * dx + dy * dy) / (self.radius * self.radius);
        self.i0 * 0.5 * (1.0 + r2)
    }
    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let (dx, dy) = (p[0] - self.center[0], p[1] - self.center[1]);
        let s = self.i0 / (self.radius * self.radius);
        (self.intensity(p), [s * dx, s * dy])
    }
}

/// GRIN channel along the x axis: `n = 1 - a s^2 / 2`, `s = (y - axis_y) / radius`,
/// `I = i0 / n`. Valid for `|s| < sqrt(2 / a)`.
#[derive(Clone, Copy, Debug)]
pub struct Grin {
    pub axis_y: f64,
    pub radius: f64,
    pub a: f64,
    pub i0: f64,
}

impl Scene for Grin {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        let s = (p[1] - self.axis_y) / self.radius;
        self.i0 / (1.0 - 0.5 * self.a * s * s)
    }
    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let s = (p[1] - self.axis_y) / self.radius;
        let n = 1.0 - 0.5 * self.a * s * s;
        let dn_dy = -self.a * s / self.radius;
        (self.i0 / n, [0.0, -self.i0 * dn_dy / (n * n)])
    }
}

/// Smooth bump: `I = i0 (1 + amp exp(-|p - c|^2 / (2 sigma^2)))`. All
/// derivatives non-zero: a good field for convergence-order tests.
#[derive(Clone, Copy, Debug)]
pub struct GaussianBump {
    pub center: [f64; 2],
    pub sigma: f64,
    pub amp: f64,
    pub i0: f64,
}

impl Scene for GaussianBump {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        self.intensity_grad(p).0
    }
    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let (dx, dy) = (p[0] - self.center[0], p[1] - self.center[1]);
        let s2 = self.sigma * self.sigma;
        let e = self.amp * (-(dx * dx + dy * dy) / (2.0 * s2)).exp();
        (
            self.i0 * (1.0 + e),
            [-self.i0 * e * dx / s2, -self.i0 * e * dy / s2],
        )
    }
}

/// Radially symmetric lens with a rim: `n = profile(r)` for `r < 1`, `n = 1`
/// outside, `r = |p - c| / radius`; `I = i0 / n`. `profile` returns
/// `(n, dn/dr)` with r in units of the radius.
#[derive(Clone, Copy, Debug)]
pub struct RadialLens<P> {
    pub center: [f64; 2],
    pub radius: f64,
    pub i0: f64,
    pub profile: P,
}

impl<P: Fn(f64) -> (f64, f64) + Sync> RadialLens<P> {
    /// `(I, grad I)` if `p` is inside the rim.
    fn inside(&self, p: [f64; 2]) -> Option<(f64, [f64; 2])> {
        let (dx, dy) = (p[0] - self.center[0], p[1] - self.center[1]);
        let d = dx.hypot(dy);
        let r = d / self.radius;
        if r >= 1.0 {
            return None;
        }
        let (n, dn) = (self.profile)(r);
        let i = self.i0 / n;
        if d == 0.0 {
            return Some((i, [0.0, 0.0]));
        }
        // dI/dd = -i0 n' / (n^2 R), along the unit radial vector
        let s = -self.i0 * dn / (n * n * self.radius * d);
        Some((i, [s * dx, s * dy]))
    }
}

impl<P: Fn(f64) -> (f64, f64) + Sync> Scene for RadialLens<P> {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        self.inside(p).map_or(self.i0, |v| v.0)
    }
    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.inside(p).unwrap_or((self.i0, [0.0, 0.0]))
    }
}

/// Luneburg profile `n = sqrt(2 - r^2)`: focuses parallel rays on the rim.
pub fn luneburg(r: f64) -> (f64, f64) {
    let n = (2.0 - r * r).sqrt();
    (n, -r / n)
}

/// Eaton profile `n = sqrt(2/r - 1)`: retro-reflector (180 degrees).
pub fn eaton(r: f64) -> (f64, f64) {
    let n = (2.0 / r - 1.0).sqrt();
    (n, -1.0 / (r * r * n))
}

/// Several non-overlapping lenses in a common background `i0` (their rims
/// join at `n = 1`, so the intensity is continuous).
#[derive(Clone, Debug)]
pub struct LensArray<P> {
    pub lenses: Vec<RadialLens<P>>,
    pub i0: f64,
}

impl<P: Fn(f64) -> (f64, f64) + Sync> Scene for LensArray<P> {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        self.intensity_grad(p).0
    }
    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.lenses
            .iter()
            .find_map(|l| l.inside(p))
            .unwrap_or((self.i0, [0.0, 0.0]))
    }
}

/// Any field inside an axis-aligned box of walls.
#[derive(Clone, Copy, Debug)]
pub struct Boxed<F> {
    pub inner: F,
    /// `[x0, x1, y0, y1]`
    pub walls: [f64; 4],
}

impl<F: Scene> Scene for Boxed<F> {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        self.inner.intensity(p)
    }
    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.inner.intensity_grad(p)
    }
    fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        let [x0, x1, y0, y1] = self.walls;
        Some((p[0] - x0).min(x1 - p[0]).min(p[1] - y0).min(y1 - p[1]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central-difference check of every analytic gradient.
    fn check_grad(f: &dyn Scene, pts: &[[f64; 2]], scale: f64) {
        for &p in pts {
            let (v, g) = f.intensity_grad(p);
            assert!((v - f.intensity(p)).abs() <= 1e-14 * v.abs().max(1.0));
            let h = 1e-5 * scale;
            for k in 0..2 {
                let mut a = p;
                let mut b = p;
                a[k] += h;
                b[k] -= h;
                let fd = (f.intensity(a) - f.intensity(b)) / (2.0 * h);
                let tol = 1e-7 * (g[k].abs() + v.abs() / scale);
                assert!(
                    (fd - g[k]).abs() < tol,
                    "grad {k} at {p:?}: {} vs fd {fd}",
                    g[k]
                );
            }
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let pts = [[3.0, 4.0], [-7.0, 2.5], [10.0, -11.0], [0.3, 0.2]];
        check_grad(
            &Rally {
                target: [1.0, -2.0],
                gain: 0.7,
            },
            &pts,
            10.0,
        );
        let fe = Fisheye {
            center: [1.0, 1.0],
            radius: 5.0,
            i0: 2.0,
        };
        check_grad(&fe, &pts, 5.0);
        check_grad(
            &Grin {
                axis_y: 1.0,
                radius: 20.0,
                a: 1.0,
                i0: 1.0,
            },
            &pts,
            20.0,
        );
        let gb = GaussianBump {
            center: [2.0, 1.0],
            sigma: 4.0,
            amp: 0.5,
            i0: 1.5,
        };
        check_grad(&gb, &pts, 4.0);
        let lens = RadialLens {
            center: [1.0, 2.0],
            radius: 12.0,
            i0: 1.0,
            profile: luneburg,
        };
        check_grad(&lens, &pts, 12.0);
        let eat = RadialLens {
            center: [1.0, 2.0],
            radius: 12.0,
            i0: 1.0,
            profile: eaton,
        };
        check_grad(&eat, &pts, 12.0);
        assert!((fe.index([1.0, 1.0]) - 2.0).abs() < 1e-15);
    }

    #[test]
    fn lens_rims_are_continuous() {
        let lens = RadialLens {
            center: [0.0, 0.0],
            radius: 2.0,
            i0: 3.0,
            profile: luneburg,
        };
        let a = lens.intensity([2.0 - 1e-12, 0.0]);
        let b = lens.intensity([2.0 + 1e-12, 0.0]);
        assert!((a - b).abs() < 1e-10 && (b - 3.0).abs() < 1e-15);
        let arr = LensArray {
            lenses: vec![lens],
            i0: 3.0,
        };
        assert_eq!(arr.intensity([5.0, 0.0]), 3.0);
        assert!((arr.intensity([0.0, 0.0]) - 3.0 / 2f64.sqrt()).abs() < 1e-15);
        let bx = Boxed {
            inner: Uniform(1.0),
            walls: [0.0, 10.0, 0.0, 4.0],
        };
        assert_eq!(bx.clearance([5.0, 1.0]), Some(1.0));
        assert_eq!(bx.clearance([11.0, 1.0]), Some(-1.0));
    }
}
