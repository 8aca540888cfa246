//! Dormand–Prince 5(4) with FSAL, dense output and event location.
//!
//! The tableau is Dormand & Prince (1980); the continuous extension is the
//! 4th-order one of Hairer–Nørsett–Wanner (vol. I, II.6, "contd5"), stored per
//! accepted step as five coefficient vectors so that sampling costs O(N).
//! Local extrapolation: the 5th-order solution is propagated, the embedded
//! 4th-order one only estimates the error. Integration runs forward only
//! (`t_end >= t0`).

use std::sync::Arc;

use super::controller::PiController;
use super::events::{Direction, Event, EventHit, LIPSCHITZ_DEPTH, brent, crossed};

// Nodes.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
// Coupling coefficients.
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// 5th-order weights = last row (FSAL: stage 7 is f at the new point).
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error weights b5 - b4.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Bogacki–Shampine 3(2) (1989): nodes 1/2, 3/4, 1 (FSAL); weights of the 3rd-order
// solution, and its minus the 2nd-order one's.
const BS_B1: f64 = 2.0 / 9.0;
const BS_B2: f64 = 1.0 / 3.0;
const BS_B3: f64 = 4.0 / 9.0;
const BS_E1: f64 = -5.0 / 72.0;
const BS_E2: f64 = 1.0 / 12.0;
const BS_E3: f64 = 1.0 / 9.0;
const BS_E4: f64 = -1.0 / 8.0;
// Dense output (Hairer's contd5 coefficients).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// A bound on the next step from where the integration is: `bound(t, y, f(t, y))`,
/// applied before each attempt like [`Options::max_step`]. For right-hand sides with
/// known kinks (a piecewise polynomial, e.g. an interpolated image), a step can end
/// where the next kink is predicted rather than straddle it. It only shortens steps:
/// the error control still accepts or rejects each one, so a mispredicted kink costs
/// rejections, never accuracy.
#[derive(Clone)]
pub struct StepBound(pub Arc<BoundFn>);

/// `(t, y, f(t, y)) -> ` the longest next step.
pub type BoundFn = dyn Fn(f64, &[f64], &[f64]) -> f64 + Send + Sync;

impl std::fmt::Debug for StepBound {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("StepBound(..)")
    }
}

/// The Runge–Kutta pair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Method {
    /// Dormand–Prince 5(4), 6 evaluations a step, 4th-order dense output.
    #[default]
    DormandPrince54,
    /// Bogacki–Shampine 3(2), 3 evaluations a step, cubic Hermite dense output
    /// (3rd order): cheaper per step where steps are short anyway (a right-hand side
    /// with many kinks, each a step end).
    BogackiShampine32,
}

/// Integrator settings. `Default` gives rtol 1e-8, atol 1e-10.
#[derive(Clone, Debug)]
pub struct Options {
    pub rtol: f64,
    pub atol: f64,
    /// First step; `None` selects it (Hairer's algorithm, one extra evaluation).
    pub h0: Option<f64>,
    pub max_step: f64,
    /// Attempted steps (accepted + rejected) before giving up.
    pub max_steps: usize,
    pub safety: f64,
    pub facmin: f64,
    pub facmax: f64,
    /// PI controller gain on the previous error; 0 gives a plain I controller.
    pub beta: f64,
    /// Controller off: every step has this size (last one shortened) and is
    /// accepted regardless of the error estimate. For convergence tests.
    pub fixed_step: Option<f64>,
    /// Keep the dense output of every step (needed by `Solution::sample`).
    /// Events are located either way.
    pub dense: bool,
    /// Event roots are refined to `event_tol * max(|t|, h)` in t.
    pub event_tol: f64,
    /// A bound on each step from its start ([`StepBound`]); `None`: none.
    pub step_bound: Option<StepBound>,
    pub method: Method,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            rtol: 1e-8,
            atol: 1e-10,
            h0: None,
            max_step: f64::INFINITY,
            max_steps: 100_000,
            safety: 0.9,
            facmin: 0.2,
            facmax: 10.0,
            beta: 0.04,
            fixed_step: None,
            dense: true,
            event_tol: 1e-12,
            step_bound: None,
            method: Method::DormandPrince54,
        }
    }
}

/// Why the integration stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Reached `t_end`.
    Finished,
    /// A terminal event fired (index into the event slice).
    Terminated(usize),
    MaxSteps,
    /// The step size fell below the resolution of t (singularity, NaN field).
    StepTooSmall,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Right-hand-side evaluations.
    pub nfev: usize,
    pub naccept: usize,
    pub nreject: usize,
}

/// Dense output on one accepted step `[t0, t0 + h]`.
#[derive(Clone, Copy, Debug)]
pub struct Segment<const N: usize> {
    pub t0: f64,
    pub h: f64,
    c: [[f64; N]; 5],
}

impl<const N: usize> Segment<N> {
    /// Interpolated state at `t` (4th order; exact at both ends up to rounding).
    pub fn eval(&self, t: f64) -> [f64; N] {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let c = &self.c;
        std::array::from_fn(|i| {
            c[0][i] + s * (c[1][i] + s1 * (c[2][i] + s * (c[3][i] + s1 * c[4][i])))
        })
    }

    /// The interpolant's coefficients `c`: at `s = (t - t0) / h` it is
    /// `c0 + s (c1 + (1 - s) (c2 + s (c3 + (1 - s) c4)))`, component by component
    /// (for bounds on a step's reach; [`Segment::eval`] evaluates it).
    pub fn coefficients(&self) -> &[[f64; N]; 5] {
        &self.c
    }

    /// The first `M` components of [`Segment::eval`] (a position out of a longer
    /// state), the same bits, without computing the rest.
    pub fn eval_head<const M: usize>(&self, t: f64) -> [f64; M] {
        const { assert!(M <= N) };
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let c = &self.c;
        std::array::from_fn(|i| {
            c[0][i] + s * (c[1][i] + s1 * (c[2][i] + s * (c[3][i] + s1 * c[4][i])))
        })
    }
}

/// Result of one integration.
#[derive(Clone, Debug)]
pub struct Solution<const N: usize> {
    /// Accepted step times, starting with `t0`, ending at `t_end` or at a terminal root
    /// (after [`Solution::take_steps`], the first and the last alone; `y` likewise).
    pub t: Vec<f64>,
    pub y: Vec<[f64; N]>,
    /// Dense output per accepted step (empty unless `Options::dense`).
    pub segments: Vec<Segment<N>>,
    /// Every event crossing, in time order (non-terminal ones too).
    pub events: Vec<EventHit<N>>,
    pub status: Status,
    pub stats: Stats,
}

impl<const N: usize> Solution<N> {
    pub fn t_last(&self) -> f64 {
        *self.t.last().unwrap()
    }

    pub fn y_last(&self) -> [f64; N] {
        *self.y.last().unwrap()
    }

    /// Continue this solution with `next`, an integration started where this one
    /// ended (`next.t[0] == self.t_last()`, e.g. restarted at a switch of the
    /// right-hand side): its steps, dense output, events and counts follow these,
    /// and its status becomes this one's.
    /// The step to continue with after this solution, when another integration
    /// picks up where it ended: the larger of its last two steps (the last may have
    /// been cut short to end on a given time), not a fresh starting step that would
    /// have to grow again. `None` before any step.
    pub fn next_step(&self) -> Option<f64> {
        self.next_step_from(0)
    }

    /// [`Solution::next_step`] of the steps from point `first` on (the last
    /// integration pushed [`integrate_onto`] this solution, started at point `first`).
    pub fn next_step_from(&self, first: usize) -> Option<f64> {
        let t = &self.t[first.min(self.t.len())..];
        let n = t.len();
        if n < 2 {
            return None;
        }
        let last = t[n - 1] - t[n - 2];
        let before = if n >= 3 { t[n - 2] - t[n - 3] } else { 0.0 };
        Some(last.max(before))
    }

    /// Move the step points out (for a caller that keeps them as its own, e.g. a
    /// path), leaving the first and the last: all that sampling the dense output
    /// reads besides the segments (`sample`, `t_last`, `y_last` answer as before).
    /// Segments, events, status and counts stay.
    pub fn take_steps(&mut self) -> (Vec<f64>, Vec<[f64; N]>) {
        fn ends<T: Copy>(v: &[T]) -> Vec<T> {
            match v {
                [] => Vec::new(),
                [a] => vec![*a],
                [a, .., b] => vec![*a, *b],
            }
        }
        let (t, y) = (ends(&self.t), ends(&self.y));
        (
            std::mem::replace(&mut self.t, t),
            std::mem::replace(&mut self.y, y),
        )
    }

    /// The state held where it is from the last time to `t` (something at rest
    /// until then): one more point and, with `dense`, a constant segment.
    pub fn hold(&mut self, t: f64, dense: bool) {
        let (t0, y) = (self.t_last(), *self.y.last().unwrap());
        if t <= t0 {
            return;
        }
        if dense {
            let mut c = [[0.0; N]; 5];
            c[0] = y;
            self.segments.push(Segment { t0, h: t - t0, c });
        }
        self.t.push(t);
        self.y.push(y);
    }

    pub fn append(&mut self, next: Solution<N>) {
        debug_assert!(next.t[0] == self.t_last(), "append: a gap in time");
        self.t.extend_from_slice(&next.t[1..]);
        self.y.extend_from_slice(&next.y[1..]);
        self.segments.extend(next.segments);
        self.events.extend(next.events);
        self.status = next.status;
        self.stats.nfev += next.stats.nfev;
        self.stats.naccept += next.stats.naccept;
        self.stats.nreject += next.stats.nreject;
    }

    /// State at time `t` from the dense output; `t` is clamped to the solved
    /// interval. Panics if the solution was computed with `dense: false`.
    pub fn sample(&self, t: f64) -> [f64; N] {
        let t = t.clamp(self.t[0], self.t_last());
        if self.segments.is_empty() {
            assert!(self.t.len() == 1, "Solution::sample needs Options::dense");
            return self.y[0];
        }
        let i = self
            .segments
            .partition_point(|s| s.t0 + s.h < t)
            .min(self.segments.len() - 1);
        self.segments[i].eval(t)
    }
}

/// Scaled RMS norm used by error control and step selection.
fn rms<const N: usize>(v: &[f64; N], sc: &[f64; N]) -> f64 {
    let s: f64 = v.iter().zip(sc).map(|(a, b)| (a / b) * (a / b)).sum();
    (s / N.max(1) as f64).sqrt()
}

/// Hairer's starting step: make an explicit Euler step's error about 1% of
/// the tolerance, then refine with the second-derivative estimate.
#[allow(clippy::too_many_arguments)]
fn initial_step<const N: usize, F: FnMut(f64, &[f64; N]) -> [f64; N]>(
    f: &mut F,
    t0: f64,
    y0: &[f64; N],
    f0: &[f64; N],
    opts: &Options,
    span: f64,
    nfev: &mut usize,
) -> f64 {
    let sc: [f64; N] = std::array::from_fn(|i| opts.atol + opts.rtol * y0[i].abs());
    let d0 = rms(y0, &sc);
    let d1 = rms(f0, &sc);
    let mut h0 = if d0 < 1e-10 || d1 < 1e-10 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h0 = h0.min(opts.max_step).min(span);
    let y1: [f64; N] = std::array::from_fn(|i| y0[i] + h0 * f0[i]);
    let f1 = f(t0 + h0, &y1);
    *nfev += 1;
    let df: [f64; N] = std::array::from_fn(|i| f1[i] - f0[i]);
    let d2 = rms(&df, &sc) / h0;
    let dm = d1.max(d2);
    let h1 = if dm <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / dm).powf(0.2)
    };
    (100.0 * h0).min(h1).min(opts.max_step).min(span)
}

/// The earliest sub-interval of `[a, b]` (each `(t, g, y_i)`, `g` of one sign at
/// both ends) where `g` of an `l`-Lipschitz event crosses in its direction, by
/// bisection where the Lipschitz bound does not rule a zero out; an interval too
/// short to decide (`LIPSCHITZ_DEPTH` halvings) with `g` on the side it leaves from
/// is returned as it is (the caller counts it as a hit).
fn lipschitz_search<const N: usize>(
    ev: &mut Event<'_, N>,
    seg: &Segment<N>,
    i: usize,
    l: f64,
    a: (f64, f64, f64),
    b: (f64, f64, f64),
) -> Option<(f64, f64, f64, f64)> {
    // Most intervals are decided at once (the bound rules a zero out): no stack for
    // them (its allocation cost more than the check, two events at every step).
    match lipschitz_verdict(ev.direction, l, a, b, 0) {
        Verdict::Bracket => return Some((a.0, b.0, a.1, b.1)),
        Verdict::None => return None,
        Verdict::Split => {}
    }
    // Depth-first, left half first: the first bracket found is the earliest.
    let mut stack = Vec::with_capacity(LIPSCHITZ_DEPTH as usize + 2);
    stack.push((a, b, 0u32));
    while let Some((a, b, depth)) = stack.pop() {
        match lipschitz_verdict(ev.direction, l, a, b, depth) {
            Verdict::Bracket => return Some((a.0, b.0, a.1, b.1)),
            Verdict::None => continue,
            Verdict::Split => {}
        }
        let tm = 0.5 * (a.0 + b.0);
        let ym = seg.eval(tm);
        let m = (tm, ev.eval(tm, &ym), ym[i]);
        stack.push((m, b, depth + 1));
        stack.push((a, m, depth + 1));
    }
    None
}

/// What [`lipschitz_search`] makes of one interval `[a, b]` (each `(t, g, y_i)`) at
/// bisection `depth`.
enum Verdict {
    /// It holds a crossing, or is too short to decide with `g` on the side it
    /// leaves from (a contact).
    Bracket,
    /// No crossing that counts can be in it.
    None,
    /// Undecided: bisect.
    Split,
}

// Inline: a call from `dopri` at every step and event (it is not generic, so
// without the hint it stays in this crate and is called across).
#[inline]
fn lipschitz_verdict(
    direction: Direction,
    l: f64,
    a: (f64, f64, f64),
    b: (f64, f64, f64),
    depth: u32,
) -> Verdict {
    if crossed(direction, a.1, b.1) {
        return Verdict::Bracket;
    }
    if (a.1 > 0.0) != (b.1 > 0.0) {
        // A crossing the event does not count (wrong direction).
        return Verdict::None;
    }
    if a.1.abs() + b.1.abs() > l * (b.2 - a.2).abs() {
        return Verdict::None;
    }
    let leaving = match direction {
        Direction::Falling => a.1 > 0.0,
        Direction::Rising => a.1 < 0.0,
        Direction::Any => true,
    };
    if depth >= LIPSCHITZ_DEPTH || b.0 - a.0 <= 4.0 * f64::EPSILON * b.0.abs() {
        return if leaving {
            Verdict::Bracket
        } else {
            Verdict::None
        };
    }
    Verdict::Split
}

/// Integrate `y' = f(t, y)` from `(t0, y0)` to `t_end`, locating `events`.
pub fn integrate<const N: usize, F>(
    f: F,
    t0: f64,
    y0: [f64; N],
    t_end: f64,
    opts: &Options,
    events: &mut [Event<'_, N>],
) -> Solution<N>
where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
{
    let mut sol = Solution {
        t: vec![t0],
        y: vec![y0],
        segments: Vec::new(),
        events: Vec::new(),
        status: Status::Finished,
        stats: Stats::default(),
    };
    integrate_onto(f, &mut sol, t_end, opts, events);
    sol
}

/// [`integrate`] from where `sol` ends (`sol.t_last()`, `sol.y_last()`), its steps,
/// dense output and events pushed onto `sol`'s own (no copy of a separate solution,
/// as [`Solution::append`] makes), its counts added to `sol`'s and its status
/// replacing it: the same numbers as `sol.append(integrate(..))`. `opts.max_steps`
/// counts this integration's steps alone.
pub fn integrate_onto<const N: usize, F>(
    mut f: F,
    sol: &mut Solution<N>,
    t_end: f64,
    opts: &Options,
    events: &mut [Event<'_, N>],
) where
    F: FnMut(f64, &[f64; N]) -> [f64; N],
{
    let (t0, y0) = (sol.t_last(), sol.y_last());
    assert!(t_end >= t0, "integrate runs forward only");
    sol.status = Status::Finished;
    if t_end == t0 {
        return;
    }
    let mut stats = Stats::default();
    let mut nfev = 0;
    let mut k1 = f(t0, &y0);
    nfev += 1;
    let mut g_prev: Vec<f64> = events.iter_mut().map(|e| e.eval(t0, &y0)).collect();
    let mut h = match (opts.fixed_step, opts.h0) {
        (Some(h), _) | (None, Some(h)) => h,
        (None, None) => initial_step(&mut f, t0, &y0, &k1, opts, t_end - t0, &mut nfev),
    };
    let mut ctl = PiController::new(opts.safety, opts.facmin, opts.facmax, opts.beta);
    if opts.method == Method::BogackiShampine32 {
        ctl = ctl.with_order(2);
    }
    let (mut t, mut y) = (t0, y0);
    let mut hits: Vec<EventHit<N>> = Vec::new();

    loop {
        if t >= t_end {
            sol.status = Status::Finished;
            break;
        }
        if stats.naccept + stats.nreject >= opts.max_steps {
            sol.status = Status::MaxSteps;
            break;
        }
        h = h.min(opts.max_step);
        // The controller's own choice, kept across a step the bound cut short: the
        // short step's small error says nothing about the step after it.
        let mut h_free = None;
        if let (Some(b), None) = (&opts.step_bound, opts.fixed_step) {
            let hb = (b.0)(t, &y, &k1);
            if hb < h {
                h_free = Some(h);
                h = hb;
            }
        }
        // Stretch by up to 1% rather than leave a sliver of a last step.
        let last = t + 1.01 * h >= t_end;
        if last {
            h = t_end - t;
        }
        if h <= 4.0 * f64::EPSILON * t.abs().max(1e-300) || !h.is_finite() {
            sol.status = Status::StepTooSmall;
            break;
        }

        let t_new = if last { t_end } else { t + h };
        // The new state, f there (the next step's first stage), the error estimate and
        // the dense output's last coefficient (0: cubic Hermite).
        let (y_new, k7, err_vec, d4) = match opts.method {
            Method::DormandPrince54 => {
                let y2: [f64; N] = std::array::from_fn(|i| y[i] + h * (A21 * k1[i]));
                let k2 = f(t + C2 * h, &y2);
                let y3: [f64; N] = std::array::from_fn(|i| y[i] + h * (A31 * k1[i] + A32 * k2[i]));
                let k3 = f(t + C3 * h, &y3);
                let y4: [f64; N] =
                    std::array::from_fn(|i| y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]));
                let k4 = f(t + C4 * h, &y4);
                let y5: [f64; N] = std::array::from_fn(|i| {
                    y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])
                });
                let k5 = f(t + C5 * h, &y5);
                let y6: [f64; N] = std::array::from_fn(|i| {
                    y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i])
                });
                let k6 = f(t_new, &y6);
                let y_new: [f64; N] = std::array::from_fn(|i| {
                    y[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i])
                });
                let k7 = f(t_new, &y_new);
                nfev += 6;

                let err_vec: [f64; N] = std::array::from_fn(|i| {
                    h * (E1 * k1[i]
                        + E3 * k3[i]
                        + E4 * k4[i]
                        + E5 * k5[i]
                        + E6 * k6[i]
                        + E7 * k7[i])
                });
                let d4: [f64; N] = std::array::from_fn(|i| {
                    h * (D1 * k1[i]
                        + D3 * k3[i]
                        + D4 * k4[i]
                        + D5 * k5[i]
                        + D6 * k6[i]
                        + D7 * k7[i])
                });
                (y_new, k7, err_vec, d4)
            }
            Method::BogackiShampine32 => {
                let y2: [f64; N] = std::array::from_fn(|i| y[i] + h * (0.5 * k1[i]));
                let k2 = f(t + 0.5 * h, &y2);
                let y3: [f64; N] = std::array::from_fn(|i| y[i] + h * (0.75 * k2[i]));
                let k3 = f(t + 0.75 * h, &y3);
                let y_new: [f64; N] = std::array::from_fn(|i| {
                    y[i] + h * (BS_B1 * k1[i] + BS_B2 * k2[i] + BS_B3 * k3[i])
                });
                let k4 = f(t_new, &y_new);
                nfev += 3;
                let err_vec: [f64; N] = std::array::from_fn(|i| {
                    h * (BS_E1 * k1[i] + BS_E2 * k2[i] + BS_E3 * k3[i] + BS_E4 * k4[i])
                });
                (y_new, k4, err_vec, [0.0; N])
            }
        };
        let sc: [f64; N] =
            std::array::from_fn(|i| opts.atol + opts.rtol * y[i].abs().max(y_new[i].abs()));
        let mut err = rms(&err_vec, &sc);
        if y_new.iter().chain(k7.iter()).any(|v| !v.is_finite()) {
            err = f64::NAN;
        }

        let accept = match opts.fixed_step {
            Some(_) => true,
            None => err <= 1.0,
        };
        if !accept {
            stats.nreject += 1;
            h *= ctl.reject(err);
            continue;
        }
        stats.naccept += 1;

        let seg = Segment {
            t0: t,
            h,
            c: {
                let mut c = [[0.0; N]; 5];
                for i in 0..N {
                    let dy = y_new[i] - y[i];
                    let bspl = h * k1[i] - dy;
                    c[0][i] = y[i];
                    c[1][i] = dy;
                    c[2][i] = bspl;
                    c[3][i] = dy - h * k7[i] - bspl;
                    c[4][i] = d4[i];
                }
                c
            },
        };

        // Events: sign change between the ends of the step, root on the interpolant.
        hits.clear();
        let tol = opts.event_tol * t_new.abs().max(h);
        for (idx, ev) in events.iter_mut().enumerate() {
            let g1 = ev.eval(t_new, &y_new);
            let (mut ta, mut ga) = (t, g_prev[idx]);
            g_prev[idx] = g1;
            let m = ev.samples + 1;
            for j in 1..=m {
                let (tb, gb) = if j == m {
                    (t_new, g1)
                } else {
                    let tb = t + h * j as f64 / m as f64;
                    (tb, ev.eval(tb, &seg.eval(tb)))
                };
                let mut bracket = crossed(ev.direction, ga, gb).then_some((ta, tb, ga, gb));
                if let Some((i, l)) = ev.lipschitz
                    && bracket.is_none()
                    && (ga > 0.0) == (gb > 0.0)
                {
                    let ya = if ta == t { y[i] } else { seg.eval(ta)[i] };
                    let yb = if tb == t_new {
                        y_new[i]
                    } else {
                        seg.eval(tb)[i]
                    };
                    bracket = lipschitz_search(ev, &seg, i, l, (ta, ga, ya), (tb, gb, yb));
                }
                if let Some((ta, tb, ga, gb)) = bracket {
                    let tr = if crossed(ev.direction, ga, gb) {
                        brent(|s| ev.eval(s, &seg.eval(s)), ta, tb, ga, gb, tol)
                    } else {
                        // Within rounding of zero and not provably off it: contact.
                        tb
                    };
                    hits.push(EventHit {
                        index: idx,
                        t: tr,
                        y: if tr == t_new { y_new } else { seg.eval(tr) },
                    });
                    if ev.terminal {
                        break;
                    }
                }
                (ta, ga) = (tb, gb);
            }
        }
        let mut stop = None;
        if !hits.is_empty() {
            hits.sort_by(|a, b| a.t.total_cmp(&b.t));
            for hit in &hits {
                sol.events.push(*hit);
                if events[hit.index].terminal {
                    stop = Some(*hit);
                    break;
                }
            }
        }
        if opts.dense {
            sol.segments.push(seg);
        }
        if let Some(hit) = stop {
            sol.t.push(hit.t);
            sol.y.push(hit.y);
            sol.status = Status::Terminated(hit.index);
            break;
        }
        sol.t.push(t_new);
        sol.y.push(y_new);
        t = t_new;
        y = y_new;
        k1 = k7;
        if opts.fixed_step.is_none() {
            h = match h_free {
                // The controller's factor is at most `facmax` (and `h * fac` rounds
                // no higher than `h * facmax`): the free step is the longer, and the
                // factor's two powers need not be computed.
                Some(hf) if h * ctl.facmax <= hf => {
                    ctl.accepted(err);
                    hf
                }
                Some(hf) => (h * ctl.accept(err)).max(hf),
                None => h * ctl.accept(err),
            };
        }
    }
    sol.stats.nfev += nfev;
    sol.stats.naccept += stats.naccept;
    sol.stats.nreject += stats.nreject;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::Direction;
    use std::f64::consts::PI;

    fn osc(_t: f64, y: &[f64; 2]) -> [f64; 2] {
        [y[1], -y[0]]
    }

    fn slope(xs: &[f64], ys: &[f64]) -> f64 {
        // least-squares slope of log y against log x
        let lx: Vec<f64> = xs.iter().map(|x| x.ln()).collect();
        let ly: Vec<f64> = ys.iter().map(|y| y.ln()).collect();
        let n = lx.len() as f64;
        let mx = lx.iter().sum::<f64>() / n;
        let my = ly.iter().sum::<f64>() / n;
        let num: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
        let den: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
        num / den
    }

    #[test]
    fn the_head_of_a_segment_is_its_first_components_to_the_bit() {
        let o = Options::default();
        let sol = integrate(osc, 0.0, [1.0, 0.0], 2.0 * PI, &o, &mut []);
        let mut points = 0;
        for seg in &sol.segments {
            for j in 0..=16 {
                let t = seg.t0 + seg.h * j as f64 / 16.0;
                let (all, head) = (seg.eval(t), seg.eval_head::<1>(t));
                assert_eq!(head[0].to_bits(), all[0].to_bits(), "t = {t}");
                points += 1;
            }
        }
        assert!(points > 100, "{points} points");
    }

    #[test]
    fn appended_pieces_sample_as_one_solution() {
        // y' = y on [0, 1] and [1, 2], restarted at 1: the joined dense output
        // follows e^t across the joint, and counts add up.
        let f = |_t: f64, y: &[f64; 1]| [y[0]];
        let o = Options {
            rtol: 1e-11,
            atol: 1e-13,
            ..Default::default()
        };
        let mut a = integrate(f, 0.0, [1.0], 1.0, &o, &mut []);
        let b = integrate(f, 1.0, a.y_last(), 2.0, &o, &mut []);
        let (na, nb) = (a.t.len(), b.t.len());
        let nfev = a.stats.nfev + b.stats.nfev;
        a.append(b);
        assert_eq!(a.t.len(), na + nb - 1);
        assert_eq!(a.segments.len(), a.t.len() - 1);
        assert_eq!(a.stats.nfev, nfev);
        assert_eq!(a.t_last(), 2.0);
        for k in 0..=40 {
            let t = 2.0 * k as f64 / 40.0;
            let e = (a.sample(t)[0] - t.exp()).abs() / t.exp();
            assert!(e < 1e-9, "t = {t}: relative error {e}");
        }
    }

    #[test]
    fn integrating_onto_a_solution_is_appending_bit_for_bit() {
        // A terminal event in the second piece, both methods: the solution pushed
        // onto is the appended one, every number, status and count alike.
        for method in [Method::DormandPrince54, Method::BogackiShampine32] {
            let o = Options {
                method,
                ..Default::default()
            };
            let g = |_t: f64, y: &[f64; 2]| y[0] + 0.5;
            let mut appended = integrate(osc, 0.0, [1.0, 0.0], 1.5, &o, &mut []);
            let mut onto = appended.clone();
            let mut ev = [Event::new(g, Direction::Falling, true)];
            let b = integrate(osc, 1.5, appended.y_last(), 9.0, &o, &mut ev);
            let h = b.next_step();
            appended.append(b);
            let first = onto.t.len() - 1;
            let mut ev = [Event::new(g, Direction::Falling, true)];
            integrate_onto(osc, &mut onto, 9.0, &o, &mut ev);
            assert_eq!(onto.status, Status::Terminated(0), "{method:?}");
            assert_eq!(onto.next_step_from(first), h);
            assert_eq!((onto.status, onto.stats), (appended.status, appended.stats));
            assert_eq!((&onto.t, &onto.y), (&appended.t, &appended.y));
            assert_eq!(onto.segments.len(), appended.segments.len());
            for (a, b) in onto.segments.iter().zip(&appended.segments) {
                assert_eq!((a.t0, a.h, a.c), (b.t0, b.h, b.c));
            }
            let hits = |s: &Solution<2>| s.events.iter().map(|e| (e.t, e.y)).collect::<Vec<_>>();
            assert_eq!(hits(&onto), hits(&appended));
        }
    }

    #[test]
    fn taken_steps_leave_the_ends_sampling_reads() {
        // The steps moved out are the solution's; what is left samples, and
        // answers `t_last`/`y_last`, bit for bit as the whole solution did.
        let o = Options::default();
        let whole = integrate(osc, 0.0, [1.0, 0.0], 7.5, &o, &mut []);
        let mut taken = whole.clone();
        let (t, y) = taken.take_steps();
        assert_eq!((&t, &y), (&whole.t, &whole.y));
        assert_eq!(taken.t, vec![whole.t[0], whole.t_last()]);
        assert_eq!(taken.y, vec![whole.y[0], whole.y_last()]);
        for k in -2..=80 {
            let s = 7.5 * k as f64 / 77.0;
            assert_eq!(taken.sample(s), whole.sample(s), "t = {s}");
        }
        assert_eq!((taken.t_last(), taken.y_last()), (7.5, whole.y_last()));
        let mut one = integrate(osc, 0.0, [1.0, 0.0], 0.0, &o, &mut []);
        let (t, _) = one.take_steps();
        assert_eq!(
            (t, one.t.len(), one.sample(3.0)),
            (vec![0.0], 1, [1.0, 0.0])
        );
    }

    #[test]
    fn fixed_step_global_error_is_fifth_order() {
        let hs = [0.2, 0.1, 0.05, 0.025];
        let errs: Vec<f64> = hs
            .iter()
            .map(|&h| {
                let o = Options {
                    fixed_step: Some(h),
                    ..Default::default()
                };
                let s = integrate(osc, 0.0, [1.0, 0.0], 10.0, &o, &mut []);
                assert_eq!(s.stats.naccept, (10.0 / h).round() as usize);
                let y = s.y_last();
                ((y[0] - 10f64.cos()).powi(2) + (y[1] + 10f64.sin()).powi(2)).sqrt()
            })
            .collect();
        let p = slope(&hs, &errs);
        eprintln!("fixed-step order {p:.3}, errors {errs:?}");
        assert!((4.8..5.2).contains(&p), "order {p}, errors {errs:?}");
    }

    #[test]
    fn dense_output_is_fourth_order_locally() {
        // Interpolation error at step midpoints of one step from the exact
        // start value: local error O(h^5) for a 4th-order interpolant (a cubic
        // Hermite, i.e. wrong D coefficients, would give O(h^4)).
        let hs = [0.4, 0.2, 0.1, 0.05];
        let errs: Vec<f64> = hs
            .iter()
            .map(|&h| {
                let o = Options {
                    fixed_step: Some(h),
                    ..Default::default()
                };
                let s = integrate(osc, 0.0, [1.0, 0.0], h, &o, &mut []);
                let tm = 0.37 * h;
                let y = s.sample(tm);
                ((y[0] - tm.cos()).powi(2) + (y[1] + tm.sin()).powi(2)).sqrt()
            })
            .collect();
        let p = slope(&hs, &errs);
        eprintln!("dense local order {p:.3}, errors {errs:?}");
        assert!((4.7..5.5).contains(&p), "local order {p}, errors {errs:?}");
    }

    #[test]
    fn adaptive_error_follows_tolerance() {
        // y' = -y and the oscillator: global error within a modest factor of
        // the tolerance, and shrinking proportionally with it.
        let tols = [1e-4, 1e-6, 1e-8, 1e-10];
        let mut errs = Vec::new();
        for &tol in &tols {
            let o = Options {
                rtol: tol,
                atol: tol,
                ..Default::default()
            };
            let s = integrate(|_, y: &[f64; 1]| [-y[0]], 0.0, [1.0], 5.0, &o, &mut []);
            let e1 = (s.y_last()[0] - (-5f64).exp()).abs();
            let s = integrate(osc, 0.0, [1.0, 0.0], 20.0, &o, &mut []);
            let y = s.y_last();
            let e2 = (y[0] - 20f64.cos()).abs().max((y[1] + 20f64.sin()).abs());
            assert!(e1 < 10.0 * tol && e2 < 100.0 * tol, "tol {tol}: {e1} {e2}");
            errs.push(e2);
        }
        let p = slope(&tols, &errs);
        eprintln!("error vs tol slope {p:.3}, errors {errs:?}");
        assert!(
            (0.7..1.2).contains(&p),
            "tolerance proportionality {p} {errs:?}"
        );
    }

    #[test]
    fn kepler_orbit_closes() {
        // Eccentricity 0.6, period 2 pi: after one period back at the start.
        let e: f64 = 0.6;
        let y0 = [1.0 - e, 0.0, 0.0, ((1.0 + e) / (1.0 - e)).sqrt()];
        let f = |_t: f64, y: &[f64; 4]| {
            let r3 = (y[0] * y[0] + y[1] * y[1]).powf(1.5);
            [y[2], y[3], -y[0] / r3, -y[1] / r3]
        };
        let mut prev = f64::INFINITY;
        for tol in [1e-6, 1e-8, 1e-10, 1e-12] {
            let o = Options {
                rtol: tol,
                atol: tol * 1e-2,
                ..Default::default()
            };
            let s = integrate(f, 0.0, y0, 2.0 * PI, &o, &mut []);
            let y = s.y_last();
            let err = (0..4).map(|i| (y[i] - y0[i]).abs()).fold(0.0, f64::max);
            assert!(err < 2000.0 * tol, "tol {tol}: {err}");
            assert!(err < prev);
            prev = err;
            // the dense output agrees with the steps it interpolates
            for w in s.t.windows(2) {
                let tm = w[1];
                let ys = s.sample(tm);
                let i = s.t.iter().position(|&x| x == tm).unwrap();
                assert!((0..4).all(|k| (ys[k] - s.y[i][k]).abs() < 1e-12));
            }
        }
    }

    #[test]
    fn events_located_on_interpolant() {
        // y = cos t crosses zero at pi/2 + j pi: falling at even j, rising at odd.
        let o = Options {
            rtol: 1e-12,
            atol: 1e-12,
            ..Default::default()
        };
        let mut evs = [
            Event::new(|_, y: &[f64; 2]| y[0], Direction::Any, false),
            Event::new(|_, y: &[f64; 2]| y[0], Direction::Rising, false),
        ];
        let s = integrate(osc, 0.0, [1.0, 0.0], 20.0, &o, &mut evs);
        let any: Vec<f64> = s
            .events
            .iter()
            .filter(|h| h.index == 0)
            .map(|h| h.t)
            .collect();
        let rising: Vec<f64> = s
            .events
            .iter()
            .filter(|h| h.index == 1)
            .map(|h| h.t)
            .collect();
        assert_eq!(any.len(), 6);
        assert_eq!(rising.len(), 3);
        for (j, t) in any.iter().enumerate() {
            let exact = PI / 2.0 + j as f64 * PI;
            assert!((t - exact).abs() < 1e-10, "{t} vs {exact}");
        }
        for (j, t) in rising.iter().enumerate() {
            let exact = 1.5 * PI + 2.0 * j as f64 * PI;
            assert!((t - exact).abs() < 1e-10, "{t} vs {exact}");
        }
        assert_eq!(s.status, Status::Finished);
    }

    #[test]
    fn terminal_event_stops_at_root() {
        // Falling body thrown up: z = v0 t - g t^2/2 (+ z0); lands at the root.
        let (z0, v0, g) = (2.0, 3.0, 9.81);
        let f = |_t: f64, y: &[f64; 2]| [y[1], -g];
        let mut evs = [Event::new(|_, y: &[f64; 2]| y[0], Direction::Falling, true)];
        let o = Options {
            max_step: 0.05,
            ..Default::default()
        };
        let s = integrate(f, 0.0, [z0, v0], 100.0, &o, &mut evs);
        let exact = (v0 + (v0 * v0 + 2.0 * g * z0).sqrt()) / g;
        assert_eq!(s.status, Status::Terminated(0));
        assert!((s.t_last() - exact).abs() < 1e-10 * exact);
        assert!(s.y_last()[0].abs() < 1e-9);
        assert!((s.y_last()[1] - (v0 - g * exact)).abs() < 1e-9);
        assert_eq!(s.sample(1e9)[0], s.y_last()[0]);

        // and a transcendental one: x' = 1, event sin(x) - 0.5 (falling at 5 pi/6)
        let mut evs = [Event::new(
            |_, y: &[f64; 1]| y[0].sin() - 0.5,
            Direction::Falling,
            true,
        )];
        let s = integrate(
            |_, _: &[f64; 1]| [1.0],
            1.0,
            [1.0],
            10.0,
            &Options::default(),
            &mut evs,
        );
        assert!(
            (s.t_last() - (5.0 * PI / 6.0)).abs() < 1e-11,
            "{}",
            s.t_last()
        );
    }

    #[test]
    fn interior_samples_catch_a_dip_within_one_step() {
        // x' = 1 over one step [0, 10]; g = (x - 5)^2 - 1/4 dips below 0 on [4.5, 5.5].
        let o = Options {
            fixed_step: Some(10.0),
            ..Default::default()
        };
        let g = |_: f64, y: &[f64; 1]| (y[0] - 5.0).powi(2) - 0.25;
        let mut evs = [Event::new(g, Direction::Falling, true)];
        let s = integrate(|_, _: &[f64; 1]| [1.0], 0.0, [0.0], 10.0, &o, &mut evs);
        assert_eq!(s.status, Status::Finished);
        let mut evs = [Event::new(g, Direction::Falling, true).with_samples(9)];
        let s = integrate(|_, _: &[f64; 1]| [1.0], 0.0, [0.0], 10.0, &o, &mut evs);
        assert_eq!(s.status, Status::Terminated(0));
        assert!((s.t_last() - 4.5).abs() < 1e-11);
    }

    #[test]
    fn lipschitz_events_catch_a_graze_inside_any_step() {
        // x' = 1 over one step [0, 10]; g = |x - 5| - 1/4 is 1-Lipschitz in x and
        // dips below 0 on [4.75, 5.25] only: both ends and no samples see g > 0.
        let o = Options {
            fixed_step: Some(10.0),
            ..Default::default()
        };
        let g = |_: f64, y: &[f64; 1]| (y[0] - 5.0).abs() - 0.25;
        let mut evs = [Event::new(g, Direction::Falling, true).with_lipschitz(0, 1.0)];
        let s = integrate(|_, _: &[f64; 1]| [1.0], 0.0, [0.0], 10.0, &o, &mut evs);
        assert_eq!(s.status, Status::Terminated(0));
        assert!((s.t_last() - 4.75).abs() < 1e-11, "{}", s.t_last());
        // A touch exactly at the minimum (g = |x - 5| - 0 never below 0, zero at
        // x = 5): a contact found by bisection, within rounding of t = 5.
        let g = |_: f64, y: &[f64; 1]| (y[0] - 5.0).abs();
        let mut evs = [Event::new(g, Direction::Falling, true).with_lipschitz(0, 1.0)];
        let s = integrate(|_, _: &[f64; 1]| [1.0], 0.0, [0.0], 10.0, &o, &mut evs);
        assert_eq!(s.status, Status::Terminated(0));
        assert!((s.t_last() - 5.0).abs() < 1e-9, "{}", s.t_last());
        // Missing by a micro-unit: no contact (the bound proves it after bisecting).
        let g = |_: f64, y: &[f64; 1]| (y[0] - 5.0).abs() + 1e-6;
        let mut evs = [Event::new(g, Direction::Falling, true).with_lipschitz(0, 1.0)];
        let s = integrate(|_, _: &[f64; 1]| [1.0], 0.0, [0.0], 10.0, &o, &mut evs);
        assert_eq!(s.status, Status::Finished);
        // Two grazes: the earlier one is reported.
        let g = |_: f64, y: &[f64; 1]| ((y[0] - 3.0).abs() - 0.1).min((y[0] - 7.0).abs() - 0.1);
        let mut evs = [Event::new(g, Direction::Falling, true).with_lipschitz(0, 1.0)];
        let s = integrate(|_, _: &[f64; 1]| [1.0], 0.0, [0.0], 10.0, &o, &mut evs);
        assert!((s.t_last() - 2.9).abs() < 1e-11, "{}", s.t_last());
    }

    #[test]
    fn bogacki_shampine_is_third_order_at_three_evaluations_a_step() {
        let hs = [0.2, 0.1, 0.05, 0.025];
        let errs: Vec<f64> = hs
            .iter()
            .map(|&h| {
                let o = Options {
                    fixed_step: Some(h),
                    method: Method::BogackiShampine32,
                    ..Default::default()
                };
                let s = integrate(osc, 0.0, [1.0, 0.0], 10.0, &o, &mut []);
                let n = (10.0 / h).round() as usize;
                assert_eq!((s.stats.naccept, s.stats.nfev), (n, 3 * n + 1));
                // the cubic Hermite dense output meets the steps
                let tm = s.t[3];
                assert!((s.sample(tm)[0] - s.y[3][0]).abs() < 1e-14);
                let y = s.y_last();
                ((y[0] - 10f64.cos()).powi(2) + (y[1] + 10f64.sin()).powi(2)).sqrt()
            })
            .collect();
        let p = slope(&hs, &errs);
        assert!((2.8..3.2).contains(&p), "order {p}, errors {errs:?}");
        // Adaptive: the error follows the tolerance.
        for tol in [1e-4, 1e-6, 1e-8] {
            let o = Options {
                rtol: tol,
                atol: tol,
                method: Method::BogackiShampine32,
                ..Default::default()
            };
            let s = integrate(osc, 0.0, [1.0, 0.0], 20.0, &o, &mut []);
            let y = s.y_last();
            let e = (y[0] - 20f64.cos()).abs().max((y[1] + 20f64.sin()).abs());
            assert!(e < 100.0 * tol && e > 1e-3 * tol, "tol {tol}: {e}");
        }
    }

    #[test]
    fn steps_end_at_the_bound_and_do_not_straddle_kinks() {
        // y' = distance from t to the nearest multiple of 0.1: kinks every 0.05, a
        // quadratic between them (integrated exactly by either pair), 0.025 over [0, 1].
        let f = |t: f64, _: &[f64; 1]| [(t - 0.1 * (t / 0.1).round()).abs()];
        let next_kink = |t: f64, _: &[f64], _: &[f64]| {
            let b = ((t / 0.05 + 1e-9).floor() + 1.0) * 0.05 - t;
            b + 1e-12
        };
        for method in [Method::DormandPrince54, Method::BogackiShampine32] {
            let plain = Options {
                rtol: 1e-6,
                atol: 1e-12,
                h0: Some(1.0),
                method,
                ..Default::default()
            };
            let bounded = Options {
                step_bound: Some(StepBound(Arc::new(next_kink))),
                ..plain.clone()
            };
            let a = integrate(f, 0.0, [0.0], 1.0, &plain, &mut []);
            let b = integrate(f, 0.0, [0.0], 1.0, &bounded, &mut []);
            let (ea, eb) = ((a.y_last()[0] - 0.025).abs(), (b.y_last()[0] - 0.025).abs());
            // One step per piece, none rejected, exact to rounding.
            assert_eq!((b.stats.naccept, b.stats.nreject), (20, 0), "{method:?}");
            assert!(eb < 1e-13, "{method:?}: {eb}");
            eprintln!(
                "{method:?}: error {ea:e} in {:?} without the bound, {eb:e} with",
                a.stats
            );
            // Without the bound, steps straddle kinks: rejections, and an error.
            assert!(
                a.stats.nreject > 0 && ea > 1e3 * eb.max(1e-18),
                "{method:?}: {ea} {:?}",
                a.stats
            );
        }
    }

    #[test]
    fn step_limits_and_failures() {
        let o = Options {
            max_step: 0.01,
            ..Default::default()
        };
        let s = integrate(osc, 0.0, [1.0, 0.0], 1.0, &o, &mut []);
        assert!(s.t.windows(2).all(|w| w[1] - w[0] <= 0.01 + 1e-15));
        let o = Options {
            max_steps: 10,
            max_step: 0.01,
            ..Default::default()
        };
        assert_eq!(
            integrate(osc, 0.0, [1.0, 0.0], 1.0, &o, &mut []).status,
            Status::MaxSteps
        );
        // blow-up y' = y^2 from 1: singular at t = 1
        let s = integrate(
            |_, y: &[f64; 1]| [y[0] * y[0]],
            0.0,
            [1.0],
            2.0,
            &Options::default(),
            &mut [],
        );
        assert!(matches!(s.status, Status::StepTooSmall | Status::MaxSteps));
        // (the numerical blow-up time drifts with the tolerance)
        assert!(s.t_last() < 1.0 + 1e-6);
    }
}
