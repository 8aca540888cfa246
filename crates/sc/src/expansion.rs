//! Fast evaluation of f and f' by precomputed local power series, found
//! through a quadtree over the virtual domain.
//!
//! Around prevertex k: f = z_k + v^alpha_k sum a_m v^m, v = phi (w - w_k),
//! phi rotating the domain into Re v >= 0. Around a regular point c:
//! f = f(c) + sum a_m (w-c)^(m+1). Strip ends: series in sigma = e^(-+pi w).
//! Each series is the exponential of the summed log-series of the factors of
//! F', so it converges out to the nearest singularity; it is used within
//! 1/RATIO of that radius.

use num_complex::Complex64 as C;
use rayon::prelude::*;
use std::f64::consts::{FRAC_PI_2, LN_2, PI};

use super::complex::{cln, nrm};
use super::integrand::{Integrand, Node, Shape, Side, log_sinh_side};
use super::options::{Options, Progress};

const TERMS: usize = 26;
const RATIO: f64 = 3.5;
/// Fewest terms of a regular series (see `regular_terms`).
const MIN_TERMS: usize = 8;
/// Strip roots whose centre's image is integrated from a prevertex; those in
/// between continue from the root before.
const ROOT_ANCHOR: usize = 8;
/// Most tail terms of a far sinh factor (|Re A| >= 3: ceil(39 / 4)).
const TAIL_TERMS: usize = 10;
/// Series between two `Progress::Series` reports.
const REPORT_EVERY: usize = 256;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Prevertex { alpha: f64, phi: C },
    Regular,
    EndPlus { alpha: f64, x0: f64 },
    EndMinus { alpha: f64, x0: f64 },
}

/// A series: its kind, centre and constant; its `terms` f coefficients
/// and then as many f' coefficients start at `at` in the evaluator's one
/// coefficient array (one allocation for all, not two per series).
#[derive(Debug, Clone)]
struct Series {
    kind: Kind,
    c: C,
    z0: C,
    at: usize,
    terms: usize,
}

/// A series with its coefficients, for evaluation.
#[derive(Clone, Copy)]
struct View<'a> {
    kind: Kind,
    c: C,
    z0: C,
    /// f coefficients.
    a: &'a [C],
    /// f' coefficients.
    e: &'a [C],
}

impl Series {
    #[inline]
    fn view<'a>(&self, coef: &'a [C]) -> View<'a> {
        let (a, e) = coef[self.at..self.at + 2 * self.terms].split_at(self.terms);
        View {
            kind: self.kind,
            c: self.c,
            z0: self.z0,
            a,
            e,
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum QNode {
    Leaf(u32),
    Empty,
    Split(u32),
}

#[derive(Debug, Clone)]
pub struct Evaluator {
    series: Vec<Series>,
    /// Every series' coefficients (see `Series`).
    coef: Vec<C>,
    nodes: Vec<QNode>,
    /// Roots: boxes of side `root_size` starting at `origin`, along x.
    origin: C,
    root_size: f64,
    roots: usize,
    /// Strip: end series indices and where they take over.
    ends: Option<(usize, usize, f64, f64)>,
}

/// Taylor coefficients of log(p(x)) for p(0) = 1.
fn log_series(p: &[C], out: &mut [C]) {
    out[0] = C::new(0.0, 0.0);
    for m in 1..p.len() {
        let mut s = p[m];
        for i in 1..m {
            s -= out[i] * p[m - i] * (i as f64 / m as f64);
        }
        out[m] = s;
    }
}

/// Taylor coefficients of exp(l(x)).
fn exp_series(l: &[C], out: &mut [C]) {
    out[0] = l[0].exp();
    for m in 1..l.len() {
        // sum_(i=1..m) l_i out_(m-i) i, over slices (no bounds checks), in
        // the order and roundings of the plain loop.
        let s: C = l[1..=m]
            .iter()
            .zip(out[..m].iter().rev())
            .zip(1..=m)
            .map(|((a, b), i)| a * b * i as f64)
            .fold(C::new(0.0, 0.0), |s, t| s + t);
        out[m] = s / m as f64;
    }
}

struct Builder<'a> {
    ig: &'a Integrand,
    logc: C,
    /// log(sinh x / x) series in x.
    lsinhc: &'a [C],
    p: Vec<C>,
    /// Strip / rectangle: per sign of Re A, sum over far factors of
    /// b q^k / k (k = 1..=TAIL_TERMS).
    tails: [[C; TAIL_TERMS]; 2],
}

impl<'a> Builder<'a> {
    fn new(ig: &'a Integrand, logc: C, lsinhc: &'a [C]) -> Builder<'a> {
        Builder {
            ig,
            logc,
            lsinhc,
            p: vec![C::new(0.0, 0.0); TERMS],
            tails: [[C::new(0.0, 0.0); TAIL_TERMS]; 2],
        }
    }

    /// Log-series (in tau = w - c) of log(C F'(w)) without the own factor
    /// k, to `terms` terms.
    fn log_series_at(&mut self, c: C, own: Option<usize>, terms: usize) -> Vec<C> {
        let ig = self.ig;
        let n = ig.n();
        let mut l = vec![C::new(0.0, 0.0); terms];
        l[0] = self.logc;
        match ig.shape {
            Shape::Disk => {
                // Power sums sum_j beta_j d_j^-m, divided by m once at the end.
                let mut acc = [C::new(0.0, 0.0); TERMS];
                for j in 0..n {
                    if Some(j) == own {
                        continue;
                    }
                    let d = match own {
                        Some(k) => ig.d(j, k),
                        None => ig.w[j] - c,
                    };
                    // log(1 - c/w_j) - sum (tau/d)^m / m
                    l[0] += ig.beta[j] * cln(d * ig.w[j].conj());
                    let r = d.inv();
                    let mut pw = C::new(ig.beta[j], 0.0);
                    for am in acc.iter_mut().take(terms).skip(1) {
                        pw *= r;
                        *am += pw;
                    }
                }
                for (m, lm) in l.iter_mut().enumerate().skip(1) {
                    *lm -= acc[m] / m as f64;
                }
            }
            Shape::Strip { .. } => {
                let a = ig.a();
                l[0] += a * c;
                l[1] += a;
                // Factors beyond |Re A| = 20: log sinh is linear there.
                let (near, far_log, far_coth) = ig.split_far(c);
                l[0] += far_log;
                l[1] += far_coth * FRAC_PI_2;
                for &j in near {
                    if Some(j) == own {
                        continue;
                    }
                    let d = match own {
                        Some(k) => -ig.d(j, k),
                        None => c - ig.w[j],
                    };
                    let side = if ig.top[j] { Side::Top } else { Side::Bottom };
                    self.add_sinh(&mut l, d, side, ig.beta[j]);
                }
                self.flush_tails(&mut l);
                if let Some(k) = own {
                    // log sinh(pi tau/2) = ln(pi/2) + ln tau + log(sinh x / x).
                    let branch = if ig.top[k] { -FRAC_PI_2 } else { FRAC_PI_2 };
                    l[0] += ig.beta[k] * C::new((PI / 2.0).ln(), branch);
                    let mut s = 1.0;
                    for m in 1..terms {
                        s *= FRAC_PI_2;
                        l[m] += ig.beta[k] * self.lsinhc[m] * s;
                    }
                }
            }
            Shape::Rect { .. } => {
                l[0] += ig.lin * c;
                l[1] += ig.lin;
                for j in 0..n {
                    if Some(j) == own {
                        continue;
                    }
                    let d = match own {
                        Some(k) => -ig.d(j, k),
                        None => c - ig.w[j],
                    };
                    self.add_sinh(&mut l, d, ig.side[j], ig.beta[j]);
                }
                let ni = ig.images.len();
                for (i, im) in ig.images.iter().enumerate() {
                    let d = match own {
                        Some(k) => ig.img_dif[k * ni + i],
                        None => c - im.p,
                    };
                    self.add_sinh(&mut l, d, im.side, ig.beta[im.owner]);
                }
                self.flush_tails(&mut l);
                if let Some(k) = own {
                    let th = ig.own_branch(k);
                    l[0] += ig.beta[k] * C::new((PI / 2.0).ln(), th);
                    let mut s = 1.0;
                    for m in 1..terms {
                        s *= FRAC_PI_2;
                        l[m] += ig.beta[k] * self.lsinhc[m] * s;
                    }
                }
            }
        }
        l
    }

    /// Add b * log sinh(pi (d + tau)/2) as a series in tau.
    fn add_sinh(&mut self, l: &mut [C], d: C, side: Side, b: f64) {
        let big_a = d * FRAC_PI_2;
        let (ls, coth) = log_sinh_side(big_a, side);
        l[0] += b * ls;
        if big_a.re.abs() > 20.0 {
            l[1] += b * coth * FRAC_PI_2;
            return;
        }
        if big_a.re.abs() >= 3.0 {
            // log sinh(A + B) = +-(A + B) - ln 2 + log(1 - q e^(-+2B)) + const,
            // q = e^(-+2A): the tail is -sum_k q^k e^(-+2kB) / k, whose B^m
            // coefficient is -sum_k q^k (-+2k)^m / (k m!); term k is below
            // (|q| e^2)^k, so K terms reach 1e-17. The sums over factors of
            // b q^k / k are collected per sign and expanded in `flush_tails`.
            let sg = big_a.re.signum();
            let q = (big_a * (-2.0 * sg)).exp();
            l[1] += b * sg * FRAC_PI_2;
            let kk = (39.0 / (2.0 * big_a.re.abs() - 2.0)).ceil() as usize;
            let tails = &mut self.tails[usize::from(sg > 0.0)];
            let mut qk = C::new(1.0, 0.0);
            for (k, t) in tails.iter_mut().enumerate().take(kk) {
                qk *= q;
                *t += qk * (b / (k + 1) as f64);
            }
            return;
        }
        // d/dB log sinh(A + B) = coth(A + B) =: sum c_m B^m, and c' = 1 - c^2:
        // (m+1) c_(m+1) = [m = 0] - sum_(i+j=m) c_i c_j.
        let terms = l.len();
        let c = &mut self.p;
        c[0] = coth;
        for m in 0..terms.saturating_sub(2) {
            // sum_(i < m/2) c_i c_(m-i) over slices, in the plain loop's order.
            let h = m.div_ceil(2);
            let mut s = c[..h]
                .iter()
                .zip(c[m + 1 - h..=m].iter().rev())
                .fold(C::new(0.0, 0.0), |s, (a, b)| s + a * b);
            s *= 2.0;
            if m % 2 == 0 {
                s += c[m / 2] * c[m / 2];
            }
            let one = if m == 0 { 1.0 } else { 0.0 };
            c[m + 1] = (C::new(one, 0.0) - s) / (m + 1) as f64;
        }
        let mut sc = b;
        for m in 1..terms {
            sc *= FRAC_PI_2;
            l[m] += c[m - 1] * (sc / m as f64);
        }
    }

    /// Add the collected tails of far sinh factors (see `add_sinh`) and
    /// clear them.
    fn flush_tails(&mut self, l: &mut [C]) {
        for (side, tails) in self.tails.iter_mut().enumerate() {
            let sg = if side == 1 { 1.0 } else { -1.0 };
            for (k, t) in tails.iter_mut().enumerate() {
                if *t == C::new(0.0, 0.0) {
                    continue;
                }
                // (-+ 2k (pi/2))^m / m! = (-+ pi k)^m / m!
                let x = -sg * PI * (k + 1) as f64;
                let mut f = -1.0;
                for (m, lm) in l.iter_mut().enumerate().skip(1) {
                    f *= x / m as f64;
                    *lm += *t * f;
                }
                *t = C::new(0.0, 0.0);
            }
        }
    }

    fn prevertex(&mut self, k: usize, z: C, out: &mut [C]) -> Series {
        let ig = self.ig;
        let phi = match ig.shape {
            Shape::Disk => -ig.w[k].conj(),
            Shape::Strip { .. } => {
                if ig.top[k] {
                    C::new(0.0, 1.0)
                } else {
                    C::new(0.0, -1.0)
                }
            }
            Shape::Rect { .. } => ig.phi[k],
        };
        let mut l = self.log_series_at(ig.w[k], Some(k), TERMS);
        let pinv = phi.inv();
        let mut s = C::new(1.0, 0.0);
        for lm in l.iter_mut().skip(1) {
            s *= pinv;
            *lm *= s;
        }
        let (a, e) = out.split_at_mut(TERMS);
        exp_series(&l, e);
        let alpha = ig.beta[k] + 1.0;
        for (m, (am, em)) in a.iter_mut().zip(e.iter()).enumerate() {
            *am = em * pinv / (m as f64 + alpha);
        }
        Series {
            kind: Kind::Prevertex { alpha, phi },
            c: ig.w[k],
            z0: z,
            at: 0,
            terms: TERMS,
        }
    }

    fn regular(&mut self, c: C, z: C, terms: usize, out: &mut [C]) -> Series {
        let l = self.log_series_at(c, None, terms);
        let (a, e) = out.split_at_mut(terms);
        exp_series(&l, e);
        for (m, (am, em)) in a.iter_mut().zip(e.iter()).enumerate() {
            *am = em / (m as f64 + 1.0);
        }
        Series {
            kind: Kind::Regular,
            c,
            z0: z,
            at: 0,
            terms,
        }
    }

    fn end(&mut self, plus: bool, z: C, out: &mut [C]) -> Series {
        let ig = self.ig;
        let (am, ap) = match ig.shape {
            Shape::Strip {
                alpha_minus,
                alpha_plus,
            } => (alpha_minus, alpha_plus),
            _ => unreachable!(),
        };
        let x0 = if plus { ig.right } else { ig.left };
        let mut l = vec![C::new(0.0, 0.0); TERMS];
        l[0] = self.logc
            + if plus {
                C::new(-PI * ap * x0, 0.0)
            } else {
                C::new(PI * am * x0, 0.0)
            };
        for j in 0..ig.n() {
            let wj = ig.w[j];
            let b = ig.beta[j];
            let q = if plus {
                l[0] -= b * (wj * FRAC_PI_2 + LN_2);
                (-(C::new(x0, 0.0) - wj) * PI).exp()
            } else {
                let br = if ig.top[j] { -PI } else { PI };
                l[0] += b * (wj * FRAC_PI_2 - LN_2 + C::new(0.0, br));
                ((C::new(x0, 0.0) - wj) * PI).exp()
            };
            let mut pw = C::new(1.0, 0.0);
            for (m, lm) in l.iter_mut().enumerate().skip(1) {
                pw *= q;
                *lm -= b * pw / m as f64;
            }
        }
        let (a, e) = out.split_at_mut(TERMS);
        exp_series(&l, e);
        let alpha = if plus { ap } else { am };
        let sgn = if plus { -1.0 / PI } else { 1.0 / PI };
        for (m, (am, em)) in a.iter_mut().zip(e.iter()).enumerate() {
            *am = em * sgn / (m as f64 + alpha);
        }
        Series {
            kind: if plus {
                Kind::EndPlus { alpha, x0 }
            } else {
                Kind::EndMinus { alpha, x0 }
            },
            c: C::new(x0, 0.5),
            z0: z,
            at: 0,
            terms: TERMS,
        }
    }
}

impl View<'_> {
    #[inline]
    fn eval(&self, w: C) -> (C, C) {
        match self.kind {
            Kind::Prevertex { alpha, phi } => {
                let v = (w - self.c) * phi;
                let (sf, sd) = horner2(self.a, self.e, v);
                if v == C::new(0.0, 0.0) {
                    return (
                        self.z0,
                        if (alpha - 1.0).abs() < 1e-14 {
                            self.e[0]
                        } else if alpha < 1.0 {
                            C::new(f64::INFINITY, 0.0)
                        } else {
                            C::new(0.0, 0.0)
                        },
                    );
                }
                let lv = cln(v);
                let pa = (lv * alpha).exp();
                (self.z0 + pa * sf, pa / v * sd)
            }
            Kind::Regular => {
                let t = w - self.c;
                let (sf, sd) = horner2(self.a, self.e, t);
                (self.z0 + t * sf, sd)
            }
            Kind::EndPlus { alpha, x0 } | Kind::EndMinus { alpha, x0 } => {
                let s = if matches!(self.kind, Kind::EndPlus { .. }) {
                    -PI
                } else {
                    PI
                };
                let arg = (w - x0) * s;
                let sigma = arg.exp();
                let pa = (arg * alpha).exp();
                let (sf, sd) = horner2(self.a, self.e, sigma);
                (self.z0 + pa * sf, pa * sd)
            }
        }
    }
}

impl View<'_> {
    /// `(f, f', f'')`: [`View::eval`] and the derivative of its `f'` series.
    fn eval2(&self, w: C) -> (C, C, C) {
        match self.kind {
            Kind::Prevertex { alpha, phi } => {
                let v = (w - self.c) * phi;
                if v == C::new(0.0, 0.0) {
                    let (f, d) = self.eval(w);
                    return (f, d, C::new(f64::NAN, f64::NAN));
                }
                let (sf, sd, sdd) = horner3(self.a, self.e, v);
                let pa = (cln(v) * alpha).exp();
                let d = pa / v * sd;
                // f' = v^(alpha-1) S(v): f'' = phi v^(alpha-2) ((alpha-1) S + v S').
                let dd = phi * pa / (v * v) * (sd * (alpha - 1.0) + v * sdd);
                (self.z0 + pa * sf, d, dd)
            }
            Kind::Regular => {
                let t = w - self.c;
                let (sf, sd, sdd) = horner3(self.a, self.e, t);
                (self.z0 + t * sf, sd, sdd)
            }
            Kind::EndPlus { alpha, x0 } | Kind::EndMinus { alpha, x0 } => {
                let s = if matches!(self.kind, Kind::EndPlus { .. }) {
                    -PI
                } else {
                    PI
                };
                let arg = (w - x0) * s;
                let sigma = arg.exp();
                let pa = (arg * alpha).exp();
                let (sf, sd, sdd) = horner3(self.a, self.e, sigma);
                // f' = e^(alpha arg) S(sigma), sigma = e^arg, arg' = s.
                (
                    self.z0 + pa * sf,
                    pa * sd,
                    pa * (sd * alpha + sigma * sdd) * s,
                )
            }
        }
    }
}

/// `horner2` and the derivative of the second polynomial.
#[inline]
fn horner3(a: &[C], e: &[C], x: C) -> (C, C, C) {
    let n = e.len();
    let mut sa = a[a.len() - 1];
    let mut se = e[n - 1];
    let mut sd = C::new(0.0, 0.0);
    for m in (0..n - 1).rev() {
        sd = sd * x + se;
        se = se * x + e[m];
    }
    for m in (0..a.len() - 1).rev() {
        sa = sa * x + a[m];
    }
    (sa, se, sd)
}

#[inline]
fn horner2(a: &[C], e: &[C], x: C) -> (C, C) {
    let mut sa = a[a.len() - 1];
    let mut se = e[e.len() - 1];
    for m in (0..a.len() - 1).rev() {
        sa = sa * x + a[m];
        se = se * x + e[m];
    }
    (sa, se)
}

/// Terms of a regular series used out to 1/`ratio` of its radius of
/// convergence (`ratio` >= RATIO): as many as keep the truncation bound
/// ratio^-terms at RATIO^-TERMS (about 7e-15), the bound of a full series at
/// the largest allowed reach. Dyadic boxes are often well inside that reach,
/// and their series are then shorter (cheaper to build and to evaluate).
fn regular_terms(ratio: f64) -> usize {
    let t = (TERMS as f64 * RATIO.ln() / ratio.ln()).ceil();
    (t as usize).clamp(MIN_TERMS, TERMS)
}

/// Distance from c to the nearest singularity of F' (prevertices and, for
/// the strip, their images at +-2i).
fn singular_distance(ig: &Integrand, c: C) -> f64 {
    let mut r = f64::INFINITY;
    if let Shape::Strip { .. } = ig.shape {
        // Outwards from Re c in the sorted order, until the distance in Re
        // alone exceeds the nearest found (the same minimum, in O(log n)
        // plus the prevertices nearby).
        let (order, xs) = ig.by_re();
        let near = |j: usize| {
            let wj = ig.w[j];
            let img = if ig.top[j] {
                wj - C::new(0.0, 2.0)
            } else {
                wj + C::new(0.0, 2.0)
            };
            nrm(c - wj).min(nrm(c - img))
        };
        let p = xs.partition_point(|&x| x < c.re);
        let (mut lo, mut hi) = (p, p);
        loop {
            let dl = if lo > 0 {
                c.re - xs[lo - 1]
            } else {
                f64::INFINITY
            };
            let dh = if hi < xs.len() {
                xs[hi] - c.re
            } else {
                f64::INFINITY
            };
            if dl.min(dh) > r || dl.min(dh) == f64::INFINITY {
                return r;
            }
            if dl <= dh {
                lo -= 1;
                r = r.min(near(order[lo]));
            } else {
                r = r.min(near(order[hi]));
                hi += 1;
            }
        }
    }
    for (j, wj) in ig.w.iter().enumerate() {
        r = r.min(nrm(c - wj));
        if let Shape::Strip { .. } = ig.shape {
            let img = if ig.top[j] {
                wj - C::new(0.0, 2.0)
            } else {
                wj + C::new(0.0, 2.0)
            };
            r = r.min(nrm(c - img));
        }
    }
    if let Shape::Rect { .. } = ig.shape {
        for im in &ig.images {
            r = r.min(nrm(c - im.p));
        }
        // 2i-periodic images of the sides' singularities lie on Im = -1, 2 or beyond.
        r = r.min((2.0 - c.im).min(1.0 + c.im));
    }
    r
}

/// A series of the evaluator as planned by the tree walk, built later (on
/// any thread: its coefficients depend on nothing but this).
#[derive(Debug, Clone, Copy)]
enum Spec {
    Prevertex(usize),
    /// Strip end, +inf if true.
    End(bool),
    /// Centre and number of terms; the constant is set afterwards.
    Regular(C, usize),
}

/// A step of the images' pass after the series are built, in the order of
/// the tree walk: slots hold known images f(point).
#[derive(Debug, Clone, Copy)]
enum Step {
    /// Regular series `s` takes its constant from the known image (slot
    /// `z`) of a point `ca` of its box.
    Constant { s: usize, ca: C, z: usize },
    /// Slot `out` = f(c) from series `s` (its constant already set).
    FromSeries { s: usize, c: C, out: usize },
    /// Slot `out` = f(c) by quadrature from `a` (image in slot `z`).
    Integrate { a: C, z: usize, c: C, out: usize },
}

impl Builder<'_> {
    /// The series of `spec`, its coefficients written to `out` (of
    /// `2 spec.terms()`); `at` is left 0.
    fn build(&mut self, spec: Spec, z_pv: &[C], z_ends: [C; 2], out: &mut [C]) -> Series {
        match spec {
            Spec::Prevertex(k) => self.prevertex(k, z_pv[k], out),
            Spec::End(plus) => self.end(plus, z_ends[usize::from(plus)], out),
            Spec::Regular(c, terms) => self.regular(c, C::new(0.0, 0.0), terms, out),
        }
    }
}

impl Spec {
    fn terms(self) -> usize {
        match self {
            Spec::Prevertex(_) | Spec::End(_) => TERMS,
            Spec::Regular(_, t) => t,
        }
    }
}

/// Build the series of `specs` on rayon's threads (each alone, so the bits
/// do not depend on the threads), their coefficients appended to `coef`.
fn build_series(
    ig: &Integrand,
    logc: C,
    lsinhc: &[C],
    specs: &[Spec],
    (z_pv, z_ends): (&[C], [C; 2]),
    coef: &mut Vec<C>,
) -> Vec<Series> {
    let base = coef.len();
    let total: usize = specs.iter().map(|s| 2 * s.terms()).sum();
    coef.resize(base + total, C::new(0.0, 0.0));
    let mut outs: Vec<&mut [C]> = Vec::with_capacity(specs.len());
    let mut rest = &mut coef[base..];
    for s in specs {
        let (out, r) = rest.split_at_mut(2 * s.terms());
        outs.push(out);
        rest = r;
    }
    let mut series: Vec<Series> = specs
        .par_iter()
        .zip(outs)
        .map_init(
            || Builder::new(ig, logc, lsinhc),
            |b, (&spec, out)| b.build(spec, z_pv, z_ends, out),
        )
        .collect();
    let mut at = base;
    for s in series.iter_mut() {
        s.at = at;
        at += 2 * s.terms;
    }
    series
}

/// f(c) from the known image za = f(a). A box centre outside the disk is
/// clamped radially onto the circle, and that point can be a prevertex:
/// every box centre on a diagonal (x = +-y) clamps to e^(i pi/4) times a
/// power of i, a prevertex of any regular n-gon with 8 | n (up to one
/// rounding, depending on how the vertices were computed). A
/// compound-Legendre segment starting or ending there meets the
/// singularity (t - w_k)^beta_k at its end point: the pieces shrink to the
/// rounding level, a node lands exactly on w_k, log 0 = -inf, and the inf
/// (or NaN) spreads through every box below, so the map failed its accuracy
/// check with residual inf. So a segment with an end near a prevertex
/// (closer than a quarter of its length) is replaced by the integral from
/// that prevertex, whose first piece is Gauss-Jacobi with the singularity
/// in its weight.
fn integrate(ig: &Integrand, z_pv: &[C], logc: C, nodes: &mut Vec<Node>, a: C, za: C, c: C) -> C {
    let near = |p: C| {
        let k = ig.nearest(p);
        (k, nrm(p - ig.w[k]))
    };
    let quarter = 0.25 * nrm(c - a);
    let (kc, dc) = near(c);
    let (ka, da) = near(a);
    let from = if dc < quarter {
        Some(kc)
    } else if da < quarter {
        Some(ka)
    } else {
        None
    };
    match from {
        Some(k) => z_pv[k] + ig.integral_from(k, c, logc, nodes),
        None => {
            nodes.clear();
            ig.nodes_segment(a, c, nodes);
            za + ig.sum(nodes, logc)
        }
    }
}

/// What the tree walk decided: the quadtree, every series' spec
/// (`specs` extended by the regular ones), the images pass's steps, where
/// each root's steps, series and slots start (`groups`), and how many slots
/// of known images the steps use (the roots' first, one per root).
struct Walk {
    tree: Vec<QNode>,
    specs: Vec<Spec>,
    steps: Vec<Step>,
    groups: Vec<(usize, usize, usize)>,
    slots: usize,
}

/// Pass 1 of `Evaluator::build`: the tree walk from the roots (centres
/// `centres`, unclamped and clamped, of side `root_size`), given each
/// prevertex series' radius of use.
fn walk_tree(
    ig: &Integrand,
    mut specs: Vec<Spec>,
    centres: &[(C, C)],
    radius: &[f64],
    root_size: f64,
) -> Walk {
    let n = ig.n();
    let roots = centres.len();
    let strip = matches!(ig.shape, Shape::Strip { .. });
    let mut tree = vec![QNode::Empty; roots];
    // Each box carries a nearby point with known image (its parent's
    // centre); a leaf's (or split box's) centre image is integrated from
    // there along a short segment, far cheaper than a path from a
    // prevertex. Known images live in slots (the roots' first).
    // Stack entries: node index, box centre, half side, depth, the
    // parent's box centre (unclamped), its clamped point and the slot of
    // its image.
    type Entry = (usize, C, f64, usize, C, C, usize);
    let mut nslots = roots;
    let mut steps: Vec<Step> = Vec::new();
    let mut stack: Vec<Entry> = centres
        .iter()
        .enumerate()
        .map(|(i, &(bc, c))| (i, bc, 0.5 * root_size, 0, bc, c, i))
        .collect();
    // The first prevertex (by index) whose series' disk holds the box of
    // centre bc and half-diagonal hd; for the strip only those within
    // the largest radius in Re can.
    let rmax = radius.iter().fold(0.0f64, |m, &r| m.max(r));
    let inside_prevertex_disk = |bc: C, hd: f64| -> Option<usize> {
        let holds = |k: usize| nrm(bc - ig.w[k]) + hd <= radius[k];
        if !strip {
            return (0..n).find(|&k| holds(k));
        }
        let (order, xs) = ig.by_re();
        let lo = xs.partition_point(|&x| x < bc.re - rmax);
        let hi = lo + xs[lo..].partition_point(|&x| x <= bc.re + rmax);
        order[lo..hi].iter().copied().filter(|&k| holds(k)).min()
    };
    let disk = matches!(ig.shape, Shape::Disk);
    // What a box becomes: nothing, a prevertex series' leaf, a regular
    // series at its clamped centre, or four boxes (at that point).
    enum Class {
        Empty,
        Prevertex(usize),
        Regular(C, usize),
        Split(C),
    }
    let classify = |bc: C, h: f64, depth: usize| -> Class {
        let hd = h * std::f64::consts::SQRT_2;
        if disk && bc.norm() - hd > 1.0 {
            return Class::Empty;
        }
        if let Shape::Rect { len } = ig.shape
            && bc.re - h > len
        {
            return Class::Empty;
        }
        if let Some(k) = inside_prevertex_disk(bc, hd) {
            return Class::Prevertex(k);
        }
        let c = ig.clamp_virtual(bc);
        let reach = nrm(bc - c) + hd;
        let sd = singular_distance(ig, c);
        if depth > 48 {
            Class::Regular(c, TERMS)
        } else if reach <= sd / RATIO {
            Class::Regular(c, regular_terms(sd / reach))
        } else {
            Class::Split(c)
        }
    };
    // A regular series at c whose constant comes from the known image
    // (slot z) of a point ca of its box (within its accurate disk:
    // |ca - c| <= half-diagonal, and clamping is 1-Lipschitz).
    let regular =
        |specs: &mut Vec<Spec>, steps: &mut Vec<Step>, (c, terms): (C, usize), ca: C, z: usize| {
            specs.push(Spec::Regular(c, terms));
            let s = specs.len() - 1;
            steps.push(Step::Constant { s, ca, z });
            s
        };
    // Pass 1: the tree walk. Each root's boxes are walked in one go, and
    // their steps, regular series and slots are contiguous: `groups`
    // holds where each root's start (steps, series, slots).
    let mut groups: Vec<(usize, usize, usize)> = Vec::with_capacity(roots + 1);
    while let Some((idx, bc, h, depth, pb, ca, za)) = stack.pop() {
        if depth == 0 {
            groups.push((steps.len(), specs.len(), nslots));
        }
        let c = match classify(bc, h, depth) {
            Class::Empty => {
                tree[idx] = QNode::Empty;
                continue;
            }
            Class::Prevertex(k) => {
                tree[idx] = QNode::Leaf(k as u32);
                continue;
            }
            Class::Regular(c, t) => {
                tree[idx] = QNode::Leaf(regular(&mut specs, &mut steps, (c, t), ca, za) as u32);
                continue;
            }
            Class::Split(c) => c,
        };
        // The child towards the parent's centre pb (a corner of this
        // box) has both pb and bc as corners: if it is a leaf, its
        // series carries f from ca to c, no quadrature needed.
        let toward = usize::from(pb.re >= bc.re) + 2 * usize::from(pb.im >= bc.im);
        let child = |q: usize| {
            let dx = if q & 1 == 1 { 0.5 * h } else { -0.5 * h };
            let dy = if q & 2 == 2 { 0.5 * h } else { -0.5 * h };
            bc + C::new(dx, dy)
        };
        let mut done = None;
        let zc = if pb == bc {
            za
        } else {
            nslots += 1;
            let out = nslots - 1;
            let step = match classify(child(toward), 0.5 * h, depth + 1) {
                Class::Prevertex(k) => {
                    done = Some(QNode::Leaf(k as u32));
                    Step::FromSeries { s: k, c, out }
                }
                Class::Regular(cq, t) => {
                    let s = regular(&mut specs, &mut steps, (cq, t), ca, za);
                    done = Some(QNode::Leaf(s as u32));
                    Step::FromSeries { s, c, out }
                }
                Class::Empty | Class::Split(_) => Step::Integrate {
                    a: ca,
                    z: za,
                    c,
                    out,
                },
            };
            steps.push(step);
            out
        };
        let first = tree.len();
        tree[idx] = QNode::Split(first as u32);
        for q in 0..4 {
            tree.push(QNode::Empty);
            match done {
                Some(node) if q == toward => tree[first + q] = node,
                _ => stack.push((first + q, child(q), 0.5 * h, depth + 1, bc, c, zc)),
            }
        }
    }
    Walk {
        tree,
        specs,
        steps,
        groups,
        slots: nslots,
    }
}

/// What a series is built from: the integrand, log C, the log(sinh x / x)
/// series, the prevertices' and the strip ends' images.
type SeriesInput<'a> = (&'a Integrand, C, &'a [C], &'a [C], [C; 2]);

/// Pass 2 of `Evaluator::build`: the regular series of `specs` after the
/// `series` built so far; with a progress callback in chunks between its
/// reports (`Progress::Series` every `REPORT_EVERY` series), else all in
/// one go.
fn regular_series(
    (ig, logc, lsinhc, z_pv, z_ends): SeriesInput,
    specs: &[Spec],
    series: &mut Vec<Series>,
    coef: &mut Vec<C>,
    options: &Options,
) {
    series.reserve(specs.len() - series.len());
    while series.len() < specs.len() {
        let start = series.len();
        let end = if options.progress.is_some() {
            ((start / REPORT_EVERY + 1) * REPORT_EVERY).min(specs.len())
        } else {
            specs.len()
        };
        let built = build_series(ig, logc, lsinhc, &specs[start..end], (z_pv, z_ends), coef);
        series.extend(built);
        if series.len().is_multiple_of(REPORT_EVERY) {
            options.report(Progress::Series {
                built: series.len(),
            });
        }
    }
}

/// The roots' centre images: runs of `run` roots, each run one task, its
/// first root by quadrature from the nearest prevertex and the others
/// chained along the short segment from the one before.
fn root_images(ig: &Integrand, z_pv: &[C], logc: C, centres: &[(C, C)], run: usize) -> Vec<C> {
    centres
        .par_chunks(run)
        .flat_map_iter(|chunk| {
            let mut nodes = Vec::new();
            let mut zs = Vec::with_capacity(chunk.len());
            for (i, &(_, c)) in chunk.iter().enumerate() {
                let z = match zs.last() {
                    Some(&zprev) => {
                        nodes.clear();
                        ig.nodes_segment(chunk[i - 1].1, c, &mut nodes);
                        zprev + ig.sum(&nodes, logc)
                    }
                    None => ig.forward_quadrature(z_pv, c, logc),
                };
                zs.push(z);
            }
            zs
        })
        .collect()
}

impl Evaluator {
    /// Series for the map f = z_pv[k] + C integral of F' from w_k, with
    /// ig = F', logc = log C and (strip) the ends' images `z_ends`; reports
    /// `Progress::Series` every `REPORT_EVERY` series.
    ///
    /// Three passes: the tree walk decides every box (and integrates the
    /// roots' centre images), the series are built in parallel (rayon; each
    /// alone, so the bits do not depend on the threads), and the images
    /// pass sets the regular series' constants and the split boxes' centre
    /// images in the walk's order.
    pub fn build(
        ig: &Integrand,
        logc: C,
        z_pv: &[C],
        z_ends: [C; 2],
        options: &Options,
    ) -> Evaluator {
        let mut p = vec![C::new(0.0, 0.0); TERMS];
        let mut q = vec![C::new(0.0, 0.0); TERMS];
        // sinh x / x = sum x^(2m) / (2m+1)!
        let mut fact = 1.0;
        for (m, pm) in p.iter_mut().enumerate() {
            fact *= (m + 1) as f64;
            *pm = if m % 2 == 0 {
                C::new(1.0 / fact, 0.0)
            } else {
                C::new(0.0, 0.0)
            };
        }
        log_series(&p, &mut q);
        let lsinhc = q;
        let n = ig.n();
        let mut specs: Vec<Spec> = (0..n).map(Spec::Prevertex).collect();
        let radius: Vec<f64> = (0..n)
            .map(|k| {
                let mut r = f64::INFINITY;
                for j in 0..n {
                    if j != k {
                        r = r.min(nrm(ig.d(k, j)));
                    }
                }
                if !matches!(ig.shape, Shape::Disk) {
                    r = r.min(ig.rho[k]);
                }
                if let Shape::Strip { .. } = ig.shape {
                    r = r.min(2.0);
                }
                r / RATIO
            })
            .collect();
        let (origin, root_size, roots, ends) = match ig.shape {
            Shape::Disk => (C::new(-1.0, -1.0), 2.0, 1, None),
            Shape::Strip { .. } => {
                let lo = ig.left + 2.0 - 0.5;
                let hi = ig.right - 2.0 + 0.5;
                let roots = (hi - lo).ceil().max(1.0) as usize;
                let ip = specs.len();
                specs.push(Spec::End(true));
                specs.push(Spec::End(false));
                (
                    C::new(lo, 0.0),
                    1.0,
                    roots,
                    Some((ip, ip + 1, lo, lo + roots as f64)),
                )
            }
            // Unit roots; the last one may reach a hair beyond (eval clamps).
            Shape::Rect { len } => (
                C::new(0.0, 0.0),
                1.0,
                (len - 1e-9).ceil().max(1.0) as usize,
                None,
            ),
        };
        // The strip's root centres lie on Im w = 1/2, at least 1/2 from every
        // prevertex: each is reached from the one before along that line (a
        // short segment of a few Legendre pieces), and every ROOT_ANCHOR-th by
        // quadrature from its nearest prevertex, which bounds the drift.
        let strip = matches!(ig.shape, Shape::Strip { .. });
        // Runs of roots chained from their first (one run per root
        // elsewhere) are independent: one task each.
        let run = if strip { ROOT_ANCHOR } else { 1 };
        let centres: Vec<(C, C)> = (0..roots)
            .map(|i| {
                let bc = origin + C::new(root_size * (i as f64 + 0.5), 0.5 * root_size);
                (bc, ig.clamp_virtual(bc))
            })
            .collect();
        // The tree walk (serial) needs neither the roots' images nor any
        // series, only where they will be: it runs on this thread while
        // another builds the series known before the walk (prevertices,
        // strip ends); the regular series follow. The roots' images are
        // needed only by pass 3: they are integrated beside all that (and
        // without a progress callback, beside the regular series too). Each
        // piece computes alone, so the bits do not depend on the threads.
        let head = specs.clone();
        let mut coef = Vec::new();
        let first = |coef: &mut Vec<C>| {
            rayon::join(
                || walk_tree(ig, specs, &centres, &radius, root_size),
                || build_series(ig, logc, &lsinhc, &head, (z_pv, z_ends), coef),
            )
        };
        let roots_images = || root_images(ig, z_pv, logc, &centres, run);
        let ((walk, mut series), slots) = if options.progress.is_none() {
            rayon::join(
                || {
                    let (walk, mut series) = first(&mut coef);
                    let quiet = Options::default();
                    let input = (ig, logc, lsinhc.as_slice(), z_pv, z_ends);
                    regular_series(input, &walk.specs, &mut series, &mut coef, &quiet);
                    (walk, series)
                },
                roots_images,
            )
        } else {
            let ((walk, mut series), slots) = rayon::join(|| first(&mut coef), roots_images);
            let input = (ig, logc, lsinhc.as_slice(), z_pv, z_ends);
            regular_series(input, &walk.specs, &mut series, &mut coef, options);
            ((walk, series), slots)
        };
        let Walk {
            tree,
            specs,
            steps,
            mut groups,
            slots: nslots,
        } = walk;
        groups.push((steps.len(), specs.len(), nslots));
        // Pass 3: constants and centre images, one task per root: a root's
        // steps read only its own slots and series, the root's image and
        // the prevertex series. The regular series' constants are still 0
        // here (so eval gives t S(t) alone): each task keeps its own, adds
        // them where the walk had them, and they are stored afterwards.
        let done: Vec<Vec<C>> = groups
            .par_windows(2)
            .map_init(Vec::new, |nodes, g| {
                let ((st0, se0, sl0), (st1, se1, sl1)) = (g[0], g[1]);
                let mut z0 = vec![C::new(0.0, 0.0); se1 - se0];
                let mut own = vec![C::new(0.0, 0.0); sl1 - sl0];
                let slot = |own: &[C], z: usize| if z >= sl0 { own[z - sl0] } else { slots[z] };
                for step in &steps[st0..st1] {
                    match *step {
                        Step::Constant { s, ca, z } => {
                            z0[s - se0] = slot(&own, z) - series[s].view(&coef).eval(ca).0;
                        }
                        Step::FromSeries { s, c, out } => {
                            let f = series[s].view(&coef).eval(c).0;
                            own[out - sl0] = if s >= se0 { z0[s - se0] + f } else { f };
                        }
                        Step::Integrate { a, z, c, out } => {
                            own[out - sl0] = integrate(ig, z_pv, logc, nodes, a, slot(&own, z), c);
                        }
                    }
                }
                z0
            })
            .collect();
        for (g, z0) in groups.iter().zip(done) {
            for (ser, z) in series[g.1..].iter_mut().zip(z0) {
                ser.z0 = z;
            }
        }
        Evaluator {
            coef,
            series,
            nodes: tree,
            origin,
            root_size,
            roots,
            ends,
        }
    }

    /// (f(w), f'(w), f''(w)), or None outside the covered region.
    pub fn eval2(&self, w: C) -> Option<(C, C, C)> {
        self.series_at(w)
            .map(|s| self.series[s].view(&self.coef).eval2(w))
    }

    /// (f(w), f'(w)), or None outside the covered region.
    #[inline]
    pub fn eval(&self, w: C) -> Option<(C, C)> {
        self.series_at(w)
            .map(|s| self.series[s].view(&self.coef).eval(w))
    }

    /// [`Evaluator::eval`] for a run of nearby points: `hint` remembers the
    /// last point's leaf, and a point in the same leaf skips the tree's
    /// descent. The same series, so the same bits as `eval`.
    #[inline]
    pub fn eval_near(&self, w: C, hint: &mut Hint) -> Option<(C, C)> {
        self.series_near(w, hint)
            .map(|s| self.series[s].view(&self.coef).eval(w))
    }

    /// The series that covers `w`.
    #[inline]
    fn series_at(&self, w: C) -> Option<usize> {
        self.series_near(w, &mut Hint::default())
    }

    /// [`Evaluator::series_at`] through `hint` (see [`Hint`]), which it
    /// updates to `w`'s leaf.
    #[inline]
    fn series_near(&self, w: C, hint: &mut Hint) -> Option<usize> {
        if let Some((ip, im, lo, hi)) = self.ends {
            if w.re >= hi {
                return Some(ip);
            }
            if w.re <= lo {
                return Some(im);
            }
        }
        let rel = (w - self.origin) / self.root_size;
        if rel.im < 0.0 || rel.im > 1.0 || rel.re < 0.0 {
            return None;
        }
        let mut i = rel.re as usize;
        if i >= self.roots {
            if rel.re > self.roots as f64 + 1e-9 {
                return None;
            }
            i = self.roots - 1;
        }
        if let Some(s) = hint.leaf(i, w) {
            return Some(s);
        }
        let mut node = self.nodes[i];
        let mut bc = self.origin + C::new(self.root_size * (i as f64 + 0.5), 0.5 * self.root_size);
        let mut h = 0.5 * self.root_size;
        let mut bounds = Bounds::ALL;
        loop {
            match node {
                QNode::Leaf(s) => {
                    *hint = Hint {
                        cached: Some((i, s as usize, bounds)),
                    };
                    return Some(s as usize);
                }
                QNode::Empty => return None,
                QNode::Split(first) => {
                    let qx = usize::from(w.re >= bc.re);
                    let qy = usize::from(w.im >= bc.im);
                    bounds.narrow(bc, qx == 1, qy == 1);
                    h *= 0.5;
                    bc += C::new(if qx == 1 { h } else { -h }, if qy == 1 { h } else { -h });
                    node = self.nodes[first as usize + qx + 2 * qy];
                }
            }
        }
    }
}

/// The points of a root box that the tree's descent sends to one leaf,
/// exactly: each split sends `w` right iff `w.re >= c.re` (up iff `w.im >=
/// c.im`) for its centre `c`, so the leaf's points are those with `x0 <=
/// w.re < x1` and `y0 <= w.im < y1`, the bounds being the centres of the
/// splits passed (infinite where none bounds a side).
#[derive(Debug, Clone, Copy)]
struct Bounds {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Bounds {
    const ALL: Bounds = Bounds {
        x0: f64::NEG_INFINITY,
        x1: f64::INFINITY,
        y0: f64::NEG_INFINITY,
        y1: f64::INFINITY,
    };

    /// The split at centre `c` sent the point right (`right`) and up (`up`).
    #[inline]
    fn narrow(&mut self, c: C, right: bool, up: bool) {
        // max / min: the conjunction of the splits' tests whatever the
        // roundings of deep centres.
        if right {
            self.x0 = self.x0.max(c.re);
        } else {
            self.x1 = self.x1.min(c.re);
        }
        if up {
            self.y0 = self.y0.max(c.im);
        } else {
            self.y1 = self.y1.min(c.im);
        }
    }

    #[inline]
    fn holds(&self, w: C) -> bool {
        self.x0 <= w.re && w.re < self.x1 && self.y0 <= w.im && w.im < self.y1
    }
}

/// The leaf of the last point looked up (`Evaluator::eval_near`): its root,
/// its series and its [`Bounds`]. A point in that root within those bounds
/// would be sent to the same leaf by the descent, so it is not descended.
/// Neighbouring pixels of a grid inverse mostly share leaves.
#[derive(Debug, Clone, Copy, Default)]
pub struct Hint {
    cached: Option<(usize, usize, Bounds)>,
}

impl Hint {
    /// The cached leaf's series.
    #[cfg(test)]
    fn leaf_for_tests(&self) -> Option<usize> {
        self.cached.map(|(_, s, _)| s)
    }

    /// The series of `w` in root `root`, if the cached leaf holds it.
    #[inline]
    fn leaf(&self, root: usize, w: C) -> Option<usize> {
        match self.cached {
            Some((r, s, b)) if r == root && b.holds(w) => Some(s),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{MapKind, ScMap};

    /// Every split's centre in the tree (where the descent's tests flip).
    fn split_centres(e: &Evaluator) -> Vec<C> {
        let mut out = Vec::new();
        let mut stack: Vec<(QNode, C, f64)> = (0..e.roots)
            .map(|i| {
                let bc = e.origin + C::new(e.root_size * (i as f64 + 0.5), 0.5 * e.root_size);
                (e.nodes[i], bc, 0.5 * e.root_size)
            })
            .collect();
        while let Some((node, bc, h)) = stack.pop() {
            if let QNode::Split(first) = node {
                out.push(bc);
                let h = 0.5 * h;
                for q in 0..4 {
                    let (qx, qy) = (q & 1 == 1, q & 2 == 2);
                    let c = bc + C::new(if qx { h } else { -h }, if qy { h } else { -h });
                    stack.push((e.nodes[first as usize + q], c, h));
                }
            }
        }
        out
    }

    /// A hinted lookup picks the series the descent picks, at and beside
    /// every split line (the point just below a centre, then the centre,
    /// with the hint of the one before: a hint that took a leaf's upper
    /// bound as inside, or missed a bound, picks another leaf there), and
    /// over a row-major walk of the virtual domain; so `eval_near` is
    /// `eval`, bit for bit.
    #[test]
    fn hinted_lookups_pick_the_descents_series() {
        let l = [
            (0.0, 0.0),
            (2.0, 0.0),
            (2.0, 1.0),
            (1.0, 1.0),
            (1.0, 2.0),
            (0.0, 2.0),
        ]
        .map(|(x, y)| C::new(x, y));
        let maps = [
            ScMap::new(&l, MapKind::Disk, 1e-10).unwrap(),
            ScMap::new(&l, MapKind::Strip { ends: (0, 3) }, 1e-10).unwrap(),
            ScMap::new(
                &l,
                MapKind::Rectangle {
                    corners: [0, 1, 3, 5],
                },
                1e-10,
            )
            .unwrap(),
        ];
        let mut checked = 0;
        let mut hits = 0;
        for map in &maps {
            let e = map.forward_map().installed().expect("evaluator built");
            let mut hint = Hint::default();
            let mut check = |w: C, hint: &mut Hint| {
                let before = hint.leaf_for_tests();
                let s = e.series_near(w, hint);
                assert_eq!(s, e.series_at(w), "series at {w}");
                let fresh = e
                    .eval(w)
                    .map(|(f, d)| [f.re, f.im, d.re, d.im].map(f64::to_bits));
                let near = e.eval_near(w, hint);
                let near = near.map(|(f, d)| [f.re, f.im, d.re, d.im].map(f64::to_bits));
                assert_eq!(near, fresh, "bits at {w}");
                checked += 1;
                hits += usize::from(before.is_some() && before == s);
            };
            let centres = split_centres(e);
            assert!(centres.len() > 10, "{} splits", centres.len());
            for c in centres {
                let (xd, yd) = (c.re.next_down(), c.im.next_down());
                for w in [
                    C::new(xd, yd),
                    C::new(c.re, yd),
                    C::new(xd, c.im),
                    c,
                    C::new(xd, yd),
                ] {
                    check(w, &mut hint);
                }
                for w in [
                    C::new(c.re, yd),
                    C::new(xd, yd),
                    C::new(xd, c.im),
                    C::new(xd, yd),
                ] {
                    check(w, &mut hint);
                }
            }
            let (x0, y0) = (e.origin.re - 0.3, e.origin.im - 0.1);
            let (x1, y1) = (
                x0 + e.roots as f64 * e.root_size + 0.6,
                y0 + e.root_size + 0.2,
            );
            for j in 0..=97 {
                for i in 0..=211 {
                    let w = C::new(
                        x0 + (x1 - x0) * i as f64 / 211.0,
                        y0 + (y1 - y0) * j as f64 / 97.0,
                    );
                    check(w, &mut hint);
                }
            }
        }
        assert!(
            checked > 60_000 && hits > checked / 4,
            "{hits} hits of {checked}"
        );
    }
}
