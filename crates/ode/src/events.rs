//! Event functions and their location on the dense interpolant.
//!
//! An event is a scalar `g(t, y)`. After every accepted step the integrator
//! compares the sign of `g` at both ends; on a crossing in the requested
//! direction the root is refined with Brent's method on `g(t, interpolant(t))`,
//! which costs no right-hand-side evaluations. Two crossings inside one step
//! cancel and go unseen (a robot grazing a target disk within one step):
//! `with_samples(m)` also checks `m` interior points of the interpolant per
//! step, and `max_step` bounds the step if a guarantee is needed.
//!
//! A guarantee without bounding the step: `with_lipschitz(i, l)` declares that
//! `|g(t2) - g(t1)| <= l |y_i(t2) - y_i(t1)|` (e.g. a distance to a wall, which
//! changes no faster than the path length `y_i`). Between two checked points
//! `ta < tb` where `g` has one sign, `g` cannot reach zero if
//! `|g(ta)| + |g(tb)| > l (y_i(tb) - y_i(ta))` (each end bounds it from its side);
//! otherwise the interval is bisected until that proves it, or a sign change is
//! found, or the interval is so short that `g` is within a `2^-LIPSCHITZ_DEPTH`
//! share of the step's `l (y_i(tb) - y_i(ta))` of zero, which counts as reaching it.

/// Which sign changes of `g` count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// `g` goes from negative to non-negative.
    Rising,
    /// `g` goes from positive to non-positive.
    Falling,
    Any,
}

/// `g(t, y)`, boxed so that events of different closures share a slice.
pub type EventFn<'a, const N: usize> = Box<dyn FnMut(f64, &[f64; N]) -> f64 + 'a>;

/// One event function with its filter; `terminal` stops the integration at the root.
pub struct Event<'a, const N: usize> {
    pub(super) g: EventFn<'a, N>,
    pub direction: Direction,
    pub terminal: bool,
    /// Interior points of each step where `g` is also checked (default 0).
    pub samples: usize,
    /// `(i, l)`: `g` is `l`-Lipschitz in the state's component `i`, a non-decreasing
    /// quantity such as a path length (see the module comment).
    pub lipschitz: Option<(usize, f64)>,
}

/// Bisections of a checked interval before a `g` that cannot be proven to stay
/// away from zero counts as reaching it.
pub const LIPSCHITZ_DEPTH: u32 = 40;

impl<'a, const N: usize> Event<'a, N> {
    pub fn new(
        g: impl FnMut(f64, &[f64; N]) -> f64 + 'a,
        direction: Direction,
        terminal: bool,
    ) -> Self {
        Event {
            g: Box::new(g),
            direction,
            terminal,
            samples: 0,
            lipschitz: None,
        }
    }

    /// Declare `g` `l`-Lipschitz in the (non-decreasing) state component `i`: no
    /// crossing inside a step can then go unseen, whatever the step's length.
    pub fn with_lipschitz(mut self, i: usize, l: f64) -> Self {
        self.lipschitz = Some((i, l));
        self
    }

    pub fn with_samples(mut self, samples: usize) -> Self {
        self.samples = samples;
        self
    }

    pub fn eval(&mut self, t: f64, y: &[f64; N]) -> f64 {
        (self.g)(t, y)
    }
}

/// A located event: index into the event slice, time and interpolated state.
#[derive(Clone, Copy, Debug)]
pub struct EventHit<const N: usize> {
    pub index: usize,
    pub t: f64,
    pub y: [f64; N],
}

/// Did `g` cross zero from `g0` (start of step) to `g1` (end) in `dir`?
/// A start exactly on zero does not count, so a root found at a step's end is
/// not reported again from the next step.
#[inline]
pub fn crossed(dir: Direction, g0: f64, g1: f64) -> bool {
    let rising = g0 < 0.0 && g1 >= 0.0;
    let falling = g0 > 0.0 && g1 <= 0.0;
    match dir {
        Direction::Rising => rising,
        Direction::Falling => falling,
        Direction::Any => rising || falling,
    }
}

/// Brent's method (inverse quadratic interpolation, secant, bisection) for a
/// root of `f` in `[a, b]`, given `fa = f(a)`, `fb = f(b)` of opposite signs
/// (or one of them zero). Returns a point within `tol` (plus rounding) of a
/// root, on the side where `f` has the sign of `fb`, i.e. at or just past the
/// crossing when `b` is the later end.
pub fn brent(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, fa: f64, fb: f64, tol: f64) -> f64 {
    if fb == 0.0 {
        return b;
    }
    if fa == 0.0 {
        return a;
    }
    let sign_b = fb.signum();
    // b: best estimate, c: bracket partner of b, a: previous b.
    let (mut a, mut b, mut c) = (a, b, a);
    let (mut fa, mut fb, mut fc) = (fa, fb, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            break;
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                // secant
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                // inverse quadratic
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * xm * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        fb = f(b);
    }
    // Report the bracket end on the far side of the crossing: a terminal event
    // then really has happened at the returned time.
    if fb == 0.0 || fb.signum() == sign_b {
        b
    } else {
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_roots_to_tolerance() {
        type Case = (fn(f64) -> f64, f64, f64, f64);
        let cases: [Case; 3] = [
            (|x| x.cos(), 1.0, 2.0, std::f64::consts::FRAC_PI_2),
            (|x| x * x * x - 2.0, 0.0, 3.0, 2f64.cbrt()),
            (|x| (x - 0.3).powi(5), 0.0, 1.0, 0.3),
        ];
        for (f, a, b, root) in cases {
            let mut n = 0;
            let x = brent(
                |x| {
                    n += 1;
                    f(x)
                },
                a,
                b,
                f(a),
                f(b),
                1e-13,
            );
            assert!((x - root).abs() < 2e-13, "root {x} vs {root}");
            // Brent's worst case is ~(log2 of range/tol)^2; flat roots come near it
            assert!(n < 150, "{n} evaluations");
            // returned point lies on b's side of the crossing
            assert!(f(x) == 0.0 || f(x).signum() == f(b).signum());
        }
    }

    #[test]
    fn crossing_filter() {
        assert!(crossed(Direction::Falling, 1.0, -1.0));
        assert!(crossed(Direction::Falling, 1.0, 0.0));
        assert!(!crossed(Direction::Falling, 0.0, -1.0));
        assert!(!crossed(Direction::Falling, -1.0, 1.0));
        assert!(crossed(Direction::Rising, -1.0, 1.0));
        assert!(crossed(Direction::Any, -1.0, 1.0));
        assert!(crossed(Direction::Any, 1.0, -1.0));
        assert!(!crossed(Direction::Any, 1.0, 2.0));
    }
}
