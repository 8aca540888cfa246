//! Non-lens fields for the unit tests of `src/verify` (uniform light, a ramp, walls).
//! The library's metrics live in `lib/*.stm` and are tested compiled, in
//! `tests/physics.rs`; the integrator's own tests live in `crates/ode`.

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

/// Any field around a round pillar (a wall that is a disk): clearance is the
/// distance to its rim.
#[derive(Clone, Copy, Debug)]
pub struct Pillar<F> {
    pub inner: F,
    pub centre: [f64; 2],
    pub radius: f64,
}

impl<F: Scene> Scene for Pillar<F> {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        self.inner.intensity(p)
    }
    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        self.inner.intensity_grad(p)
    }
    fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        Some((p[0] - self.centre[0]).hypot(p[1] - self.centre[1]) - self.radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_gradient_and_box_clearance_are_exact() {
        let f = LinearRamp {
            i0: 1.0,
            g: [0.5, -0.25],
        };
        assert_eq!(f.intensity([2.0, 4.0]), 1.0);
        assert_eq!(f.intensity_grad([2.0, 4.0]), (1.0, [0.5, -0.25]));
        assert_eq!(Uniform(3.0).intensity_grad([7.0, 1.0]), (3.0, [0.0, 0.0]));
        let bx = Boxed {
            inner: f,
            walls: [0.0, 10.0, 0.0, 4.0],
        };
        assert_eq!(bx.intensity([2.0, 4.0]), 1.0);
        assert_eq!(bx.clearance([5.0, 1.0]), Some(1.0));
        assert_eq!(bx.clearance([9.5, 3.0]), Some(0.5));
        assert_eq!(bx.clearance([11.0, 1.0]), Some(-1.0));
        assert_eq!(Uniform(1.0).clearance([0.0, 0.0]), None);
    }
}
