//! The SC integrand F' (f' = C F') for the disk, the strip and the
//! rectangle, compound Gauss–Jacobi quadrature of it between prevertices,
//! and what the virtual domain itself decides (clamping into it, the branch
//! of a rectangle prevertex's own factor).

use num_complex::Complex64 as C;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, LN_2, PI};

use super::complex::{cln, expm1, nrm};
use super::quadrature::Rule;

const RHO_SAFETY: f64 = 1.0;

/// Strip: beyond this |Re(t - w_j)| the factor sinh(pi (t - w_j)/2) is an
/// exponential to double precision (|Re A| > 20, where `log_sinh` drops
/// e^(-2|A|) < 4e-18), so its logarithm is linear in t.
const FAR: f64 = 40.0 / PI;

/// Strip: the prevertices sorted by Re w, with prefix sums over that order
/// of beta_j, beta_j w_j and beta_j times the branch constant of `log_sinh`.
/// The factors farther than `FAR` on either side of a node then add up in
/// O(1) (two binary searches and a few sums), and only the nearby ones are
/// evaluated: each quadrature node costs O(nearby prevertices), not O(n).
#[derive(Debug, Clone, Default)]
struct Window {
    /// Prevertex indices by ascending Re w (identity for other shapes).
    order: Vec<usize>,
    /// Position of each prevertex in `order`.
    pos: Vec<usize>,
    /// Re w in that order.
    xs: Vec<f64>,
    sum_b: Vec<f64>,
    sum_bw: Vec<C>,
    sum_br: Vec<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// F'(t) = prod (1 - t/w_j)^beta_j, w_j on the unit circle.
    Disk,
    /// F'(t) = exp(a t) prod sinh(pi (t - w_j)/2)^beta_j, w_j on Im = 0 or 1,
    /// a = (pi/2)(alpha_minus - alpha_plus) for the end vertices' angles.
    Strip { alpha_minus: f64, alpha_plus: f64 },
    /// Rectangle 0 < Re t < len, 0 < Im t < 1: F'(t) = exp(lin t) prod over
    /// the prevertices and their reflection images p of
    /// sinh(pi (t - p)/2)^beta_owner (see `rectangle.rs`).
    Rect { len: f64 },
}

/// Which boundary line of the strip / rectangle a singular point p lies
/// on; it fixes the branch of log sinh(pi (t - p)/2) that is continuous in
/// the domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Im p = 0.
    Bottom,
    /// Im p = 1.
    Top,
    /// Re p <= 0 (not on Im = 0 or 1).
    Left,
    /// Re p >= len.
    Right,
}

/// A reflection image of prevertex `owner` (rectangle maps).
#[derive(Debug, Clone, Copy)]
pub struct Image {
    pub p: C,
    pub owner: usize,
    pub side: Side,
}

/// Where a quadrature node lies: t = w_base + off (accurate offsets near
/// crowded prevertices), or absolute when base is None.
#[derive(Debug, Clone, Copy)]
pub struct Node {
    pub t: C,
    pub base: Option<usize>,
    pub off: C,
    pub weight: C,
}

#[derive(Debug, Clone)]
pub struct Integrand {
    pub shape: Shape,
    pub w: Vec<C>,
    pub beta: Vec<f64>,
    /// Strip: prevertex on Im w = 1.
    pub top: Vec<bool>,
    /// dif[b * n + j] = w_b - w_j, computed from spacings (not by subtraction).
    pub dif: Vec<C>,
    /// Distance from each prevertex to the nearest other singularity.
    pub rho: Vec<f64>,
    window: Window,
    /// Strip: index of beta_j among the distinct exponents `group_beta`
    /// (empty when there are more than GROUPS): on the boundary lines
    /// every factor is real up to a linear part, and the factors of one
    /// exponent share one logarithm.
    group: Vec<usize>,
    group_beta: Vec<f64>,
    rules: Vec<Rule>,
    legendre: Rule,
    /// Strip: rules for the ends (-inf, +inf) in the variable sigma = exp(-pi |t|).
    end_rules: Vec<Rule>,
    /// Strip: the ends' tails start at Re t = left and Re t = right.
    pub left: f64,
    pub right: f64,
    /// Rectangle: branch family of each prevertex's own factor.
    pub side: Vec<Side>,
    /// Rectangle: rotation taking the domain near prevertex k into Re v >= 0.
    pub phi: Vec<C>,
    /// Rectangle: reflection images near the domain.
    pub images: Vec<Image>,
    /// img_dif[b * images.len() + i] = w_b - p_i.
    pub img_dif: Vec<C>,
    /// Rectangle: exp(lin t) collects the far images (exactly linear there).
    pub lin: f64,
    /// Bernstein ellipse of the piece rule: 1/a^2, 1/b^2, and 2/b (a
    /// parallel line of singularities at distance d allows pieces 2d/b).
    ell_ia2: f64,
    ell_ib2: f64,
    ell_par: f64,
}

/// log sinh(u) on the branch continuous in the strip for a prevertex on the
/// bottom (arg in [0, pi]) or top (arg in [-pi, 0]) side; also coth(u).
/// The constant of `log_sinh` left of a prevertex on the bottom (pi) or
/// top (-pi) side.
#[inline]
fn branch(top: bool) -> f64 {
    if top { -PI } else { PI }
}

#[inline]
pub fn log_sinh(u: C, top: bool) -> (C, C) {
    let branch = branch(top);
    if u.im == 0.0 || u.im.abs() == FRAC_PI_2 {
        return log_sinh_line(u, branch);
    }
    if u.re >= 0.0 {
        if u.re > 20.0 {
            return (u - LN_2, C::new(1.0, 0.0));
        }
        let em = expm1(-2.0 * u); // e^{-2u} - 1
        let one_minus = -em;
        let coth = (2.0 + em) / one_minus;
        (u - LN_2 + cln(one_minus), coth)
    } else {
        if u.re < -20.0 {
            return (-u - LN_2 + C::new(0.0, branch), C::new(-1.0, 0.0));
        }
        let em = expm1(2.0 * u);
        let one_minus = -em;
        let coth = -(2.0 + em) / one_minus;
        (-u - LN_2 + cln(one_minus) + C::new(0.0, branch), coth)
    }
}

/// `log_sinh` for Im u = 0 or +-pi/2 (a point of the strip's boundary and a
/// prevertex on the same or the other side: every quadrature node of the
/// parameter problem), in real arithmetic. The same formulas as the complex
/// path: sinh(a +- i pi/2) = +-i cosh a, and coth is then tanh a.
#[inline]
fn log_sinh_line(u: C, branch: f64) -> (C, C) {
    let (lin, y, coth) = line_parts(u, branch);
    (lin + y.ln(), C::new(coth, 0.0))
}

/// `log_sinh_line` as (lin, y, coth) with log sinh u = lin + ln y, y in
/// (0, 2] (so that the logarithms of several factors can be taken at once).
#[inline]
fn line_parts(u: C, branch: f64) -> (C, f64, f64) {
    let a = u.re;
    let (lin, lin_im, arg, sign) = if a >= 0.0 {
        (a, u.im, -2.0 * a, 1.0)
    } else {
        (-a, -u.im + branch, 2.0 * a, -1.0)
    };
    if a.abs() > 20.0 {
        return (C::new(lin - LN_2, lin_im), 1.0, sign);
    }
    // em = e^arg - 1 with e^arg = e^(-2|a|).
    let em = arg.exp_m1();
    if u.im == 0.0 {
        // 1 - e^(-2|a|), coth a = +-(1 + e^(-2|a|)) / (1 - e^(-2|a|)).
        (C::new(lin - LN_2, lin_im), -em, sign * (2.0 + em) / -em)
    } else {
        // 1 + e^(-2|a|), tanh a = +-(1 - e^(-2|a|)) / (1 + e^(-2|a|)).
        (
            C::new(lin - LN_2, lin_im),
            2.0 + em,
            sign * -em / (2.0 + em),
        )
    }
}

/// Most distinct exponents beta whose factors on the boundary lines share
/// one logarithm per quadrature node (see `Integrand::group`).
const GROUPS: usize = 8;

/// Products of the y of `line_parts` per exponent group, folded into a
/// logarithm before they could underflow.
struct GroupLogs {
    prod: [f64; GROUPS],
    sum: f64,
}

impl GroupLogs {
    #[inline]
    fn new() -> GroupLogs {
        GroupLogs {
            prod: [1.0; GROUPS],
            sum: 0.0,
        }
    }

    #[inline]
    fn mul(&mut self, gi: usize, y: f64, beta: f64) {
        let p = self.prod[gi] * y;
        if p < 1e-200 {
            self.sum += beta * p.ln();
            self.prod[gi] = 1.0;
        } else {
            self.prod[gi] = p;
        }
    }

    /// sum over groups of beta_g ln(product_g).
    #[inline]
    fn total(&self, betas: &[f64]) -> f64 {
        let mut s = self.sum;
        for (p, b) in self.prod.iter().zip(betas) {
            if *p != 1.0 {
                s += b * p.ln();
            }
        }
        s
    }
}

/// log sinh(u) on the branch continuous in the rectangle for a singular
/// point on the given side; also coth(u).
#[inline]
pub fn log_sinh_side(u: C, side: Side) -> (C, C) {
    match side {
        Side::Bottom => log_sinh(u, false),
        Side::Top => log_sinh(u, true),
        Side::Left => {
            // Re u >= 0 throughout the domain.
            if u.re > 20.0 {
                return (u - LN_2, C::new(1.0, 0.0));
            }
            let em = expm1(-2.0 * u);
            let one_minus = -em;
            (u - LN_2 + cln(one_minus), (2.0 + em) / one_minus)
        }
        Side::Right => {
            // Re u <= 0 throughout the domain (constant branch dropped).
            if u.re < -20.0 {
                return (-u - LN_2, C::new(-1.0, 0.0));
            }
            let em = expm1(2.0 * u);
            let one_minus = -em;
            (-u - LN_2 + cln(one_minus), -(2.0 + em) / one_minus)
        }
    }
}

impl Integrand {
    pub fn new(shape: Shape, beta: Vec<f64>, top: Vec<bool>, nq: usize) -> Integrand {
        let n = beta.len();
        let mut group_beta: Vec<f64> = Vec::new();
        let mut group = Vec::with_capacity(n);
        for &b in &beta {
            match group_beta.iter().position(|&g| g == b) {
                Some(i) => group.push(i),
                None => {
                    group.push(group_beta.len());
                    group_beta.push(b);
                }
            }
        }
        if group_beta.len() > GROUPS || !matches!(shape, Shape::Strip { .. }) {
            group.clear();
            group_beta.clear();
        }
        // One Gauss-Jacobi rule per distinct exponent (polygons repeat angles).
        let mut rules: Vec<Rule> = Vec::with_capacity(n);
        for (k, &b) in beta.iter().enumerate() {
            let rule = match beta[..k].iter().position(|&c| c == b) {
                Some(i) => rules[i].clone(),
                None => Rule::jacobi(nq, 0.0, b),
            };
            rules.push(rule);
        }
        let end_rules = match shape {
            Shape::Strip {
                alpha_minus,
                alpha_plus,
            } => vec![
                Rule::jacobi(nq, 0.0, alpha_minus - 1.0),
                Rule::jacobi(nq, 0.0, alpha_plus - 1.0),
            ],
            Shape::Disk | Shape::Rect { .. } => vec![],
        };
        // Ellipse parameter for an error ~ 10^-(nq+2) per Legendre piece.
        let rho_t = 10f64.powf((nq as f64 + 2.0) / (2.0 * nq as f64)) * RHO_SAFETY;
        let (ea, eb) = (0.5 * (rho_t + 1.0 / rho_t), 0.5 * (rho_t - 1.0 / rho_t));
        Integrand {
            shape,
            w: vec![C::new(0.0, 0.0); n],
            beta,
            top,
            dif: vec![C::new(0.0, 0.0); n * n],
            rho: vec![0.0; n],
            window: Window::default(),
            group,
            group_beta,
            rules,
            legendre: Rule::jacobi(nq, 0.0, 0.0),
            end_rules,
            left: 0.0,
            right: 0.0,
            side: Vec::new(),
            phi: Vec::new(),
            images: Vec::new(),
            img_dif: Vec::new(),
            lin: 0.0,
            ell_ia2: 1.0 / (ea * ea),
            ell_ib2: 1.0 / (eb * eb),
            ell_par: 2.0 / eb,
        }
    }

    pub fn n(&self) -> usize {
        self.w.len()
    }

    pub fn a(&self) -> f64 {
        match self.shape {
            Shape::Disk => 0.0,
            Shape::Strip {
                alpha_minus,
                alpha_plus,
            } => FRAC_PI_2 * (alpha_minus - alpha_plus),
            Shape::Rect { .. } => self.lin,
        }
    }

    #[inline]
    pub fn d(&self, b: usize, j: usize) -> C {
        self.dif[b * self.w.len() + j]
    }

    /// Install prevertices; `dif` must hold accurate differences.
    pub fn set_prevertices(&mut self, w: Vec<C>, dif: Vec<C>) {
        let n = w.len();
        self.w = w;
        self.dif = dif;
        for k in 0..n {
            let mut r = f64::INFINITY;
            for j in 0..n {
                if j != k {
                    r = r.min(nrm(self.dif[k * n + j]));
                }
            }
            if let Shape::Strip { .. } = self.shape {
                r = r.min(2.0);
            }
            self.rho[k] = r;
        }
        if n > 0 {
            let (lo, hi) = self
                .w
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), w| {
                    (lo.min(w.re), hi.max(w.re))
                });
            self.left = lo - 2.0;
            self.right = hi + 2.0;
        }
        self.set_window();
    }

    fn set_window(&mut self) {
        let n = self.w.len();
        let wd = &mut self.window;
        wd.order = (0..n).collect();
        if let Shape::Strip { .. } = self.shape {
            wd.order
                .sort_by(|&i, &j| self.w[i].re.total_cmp(&self.w[j].re));
        }
        wd.pos = vec![0; n];
        for (p, &j) in wd.order.iter().enumerate() {
            wd.pos[j] = p;
        }
        wd.xs = wd.order.iter().map(|&j| self.w[j].re).collect();
        wd.sum_b = vec![0.0; n + 1];
        wd.sum_bw = vec![C::new(0.0, 0.0); n + 1];
        wd.sum_br = vec![0.0; n + 1];
        for (p, &j) in wd.order.iter().enumerate() {
            let b = self.beta[j];
            wd.sum_b[p + 1] = wd.sum_b[p] + b;
            wd.sum_bw[p + 1] = wd.sum_bw[p] + self.w[j] * b;
            wd.sum_br[p + 1] = wd.sum_br[p] + b * if self.top[j] { -PI } else { PI };
        }
    }

    /// Strip: the prevertex indices by ascending Re w, and those Re w.
    pub fn by_re(&self) -> (&[usize], &[f64]) {
        debug_assert!(matches!(self.shape, Shape::Strip { .. }));
        (&self.window.order, &self.window.xs)
    }

    /// Strip: positions lo..hi (in `window.order`) of the prevertices within
    /// `FAR` of Re t; (0, n) for the other shapes.
    #[inline]
    fn near(&self, t: C) -> (usize, usize) {
        match self.shape {
            Shape::Strip { .. } => {
                let xs = &self.window.xs;
                let lo = xs.partition_point(|&x| x < t.re - FAR);
                let hi = lo + xs[lo..].partition_point(|&x| x <= t.re + FAR);
                (lo, hi)
            }
            Shape::Disk | Shape::Rect { .. } => (0, self.w.len()),
        }
    }

    /// Strip: the prevertices within `FAR` of Re t (any order), the sum of
    /// beta_j log sinh(pi (t - w_j)/2) over the others and the sum of their
    /// beta_j coth(pi (t - w_j)/2) (+-1 each).
    pub fn split_far(&self, t: C) -> (&[usize], C, f64) {
        let (lo, hi) = self.near(t);
        let wd = &self.window;
        let n = self.w.len();
        (
            &wd.order[lo..hi],
            self.far_sum(t, lo, hi),
            wd.sum_b[lo] - (wd.sum_b[n] - wd.sum_b[hi]),
        )
    }

    /// Strip: sum of beta_j log sinh(pi (t - w_j)/2) over the prevertices
    /// outside positions lo..hi: (A - ln 2) to the left (Re A > 20), and
    /// (-A - ln 2 + i branch) to the right, as `log_sinh` gives them.
    #[inline]
    fn far_sum(&self, t: C, lo: usize, hi: usize) -> C {
        let wd = &self.window;
        let n = self.w.len();
        let (bl, br) = (wd.sum_b[lo], wd.sum_b[n] - wd.sum_b[hi]);
        let (wl, wr) = (wd.sum_bw[lo], wd.sum_bw[n] - wd.sum_bw[hi]);
        (t * (bl - br) - wl + wr) * FRAC_PI_2
            + C::new(-LN_2 * (bl + br), wd.sum_br[n] - wd.sum_br[hi])
    }

    /// u_j = t - w_j.
    #[inline]
    fn u(&self, base: Option<usize>, t: C, off: C, j: usize) -> C {
        match base {
            Some(b) => self.dif[b * self.w.len() + j] + off,
            None => t - self.w[j],
        }
    }

    /// log F'(t).
    pub fn log_fp(&self, base: Option<usize>, t: C, off: C) -> C {
        let mut s = C::new(self.a() * t.re, self.a() * t.im);
        match self.shape {
            Shape::Disk => {
                for j in 0..self.w.len() {
                    let u = self.u(base, t, off, j);
                    s += self.beta[j] * cln(-u * self.w[j].conj());
                }
            }
            Shape::Strip { .. } => {
                let (lo, hi) = self.near(t);
                s += self.far_sum(t, lo, hi);
                let grouped = !self.group.is_empty();
                let mut logs = GroupLogs::new();
                for &j in &self.window.order[lo..hi] {
                    let a = self.u(base, t, off, j) * FRAC_PI_2;
                    if grouped && (a.im == 0.0 || a.im.abs() == FRAC_PI_2) {
                        let (lin, y, _) = line_parts(a, branch(self.top[j]));
                        s += self.beta[j] * lin;
                        logs.mul(self.group[j], y, self.beta[j]);
                    } else {
                        s += self.beta[j] * log_sinh(a, self.top[j]).0;
                    }
                }
                s += logs.total(&self.group_beta);
            }
            Shape::Rect { .. } => {
                for j in 0..self.w.len() {
                    let u = self.u(base, t, off, j);
                    s += self.beta[j] * log_sinh_side(u * FRAC_PI_2, self.side[j]).0;
                }
                let ni = self.images.len();
                for (i, im) in self.images.iter().enumerate() {
                    let u = match base {
                        Some(b) => self.img_dif[b * ni + i] + off,
                        None => t - im.p,
                    };
                    s += self.beta[im.owner] * log_sinh_side(u * FRAC_PI_2, im.side).0;
                }
            }
        }
        s
    }

    /// log F'(t), G_j = d/dt log(factor j) (without beta_j) for the
    /// prevertices at positions lo..hi of the window (the others, strip
    /// only, have G_j = +pi/2 to the left and -pi/2 to the right), sum_j
    /// beta_j G_j, and (lo, hi).
    pub fn log_fp_g(&self, base: Option<usize>, t: C, off: C, g: &mut [C]) -> (C, C, usize, usize) {
        let mut s = C::new(self.a() * t.re, self.a() * t.im);
        let mut bg = C::new(0.0, 0.0);
        let (lo, hi) = self.near(t);
        match self.shape {
            Shape::Disk => {
                for j in 0..self.w.len() {
                    let u = self.u(base, t, off, j);
                    s += self.beta[j] * cln(-u * self.w[j].conj());
                    g[j] = u.inv();
                    bg += self.beta[j] * g[j];
                }
            }
            Shape::Strip { .. } => {
                s += self.far_sum(t, lo, hi);
                let n = self.w.len();
                let wd = &self.window;
                bg += FRAC_PI_2 * (wd.sum_b[lo] - (wd.sum_b[n] - wd.sum_b[hi]));
                let grouped = !self.group.is_empty();
                let mut logs = GroupLogs::new();
                for &j in &wd.order[lo..hi] {
                    let a = self.u(base, t, off, j) * FRAC_PI_2;
                    if grouped && (a.im == 0.0 || a.im.abs() == FRAC_PI_2) {
                        let (lin, y, coth) = line_parts(a, branch(self.top[j]));
                        s += self.beta[j] * lin;
                        logs.mul(self.group[j], y, self.beta[j]);
                        g[j] = C::new(coth * FRAC_PI_2, 0.0);
                    } else {
                        let (l, coth) = log_sinh(a, self.top[j]);
                        s += self.beta[j] * l;
                        g[j] = coth * FRAC_PI_2;
                    }
                    bg += self.beta[j] * g[j];
                }
                s += logs.total(&self.group_beta);
            }
            Shape::Rect { .. } => unreachable!("rectangle maps are solved via the strip"),
        }
        (s, bg, lo, hi)
    }

    /// Longest Legendre piece [0, l] (rotated frame) keeping the singularity
    /// p outside the Bernstein ellipse of parameter `rho_t` (error ~
    /// rho_t^(-2 nq) per piece): ((2p/l - 1).re / a)^2 + ((2p/l).im / b)^2 >= 1,
    /// a quadratic in 1/l.
    #[inline]
    fn ellipse_limit(&self, p: C) -> f64 {
        let (ia2, ib2) = (self.ell_ia2, self.ell_ib2);
        let qa = 4.0 * (p.re * p.re * ia2 + p.im * p.im * ib2);
        let qb = 4.0 * p.re * ia2;
        let qc = ia2 - 1.0;
        let u = (qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        1.0 / u
    }

    /// Lower bound on the distance from t to the nearest singularity.
    fn image_bound(&self, t: C) -> f64 {
        match self.shape {
            Shape::Disk => f64::INFINITY,
            Shape::Strip { .. } | Shape::Rect { .. } => (2.0 - t.im).min(1.0 + t.im),
        }
    }

    /// Nodes for the integral from prevertex b to w_b + target (the end must
    /// not be a prevertex). First a Jacobi piece, then Legendre pieces no
    /// longer than the distance to any singularity behind, half of any ahead.
    pub fn nodes_from(&self, b: usize, target: C, sign: f64, out: &mut Vec<Node>) {
        let len = target.norm();
        if len == 0.0 {
            return;
        }
        let dir = target / len;
        let wb = self.w[b];
        let h1 = len.min(0.5 * self.rho[b]);
        let rule = &self.rules[b];
        let hh = dir * h1;
        for i in 0..rule.x.len() {
            let off = hh * (0.5 * (1.0 + rule.x[i]));
            out.push(Node {
                t: wb + off,
                base: Some(b),
                off,
                weight: hh * (sign * rule.scaled[i]),
            });
        }
        let mut s = h1;
        let mut pieces = 0;
        while s < len * (1.0 - 1e-14) && pieces < 400 {
            pieces += 1;
            let pos_off = dir * s;
            let pos = wb + pos_off;
            // Lines Im = -1 and Im = 2 carry the nearest 2i-images.
            let ib = self.image_bound(pos);
            let line = if dir.im.abs() < 1e-12 {
                ib * self.ell_par
            } else {
                0.5 * ib
            };
            let mut ell = (len - s).min(line);
            let n = self.w.len();
            for j in 0..n {
                // p = w_j - pos in the rotated frame.
                let p = -(self.dif[b * n + j] + pos_off) * dir.conj();
                ell = ell.min(self.ellipse_limit(p));
            }
            let ni = self.images.len();
            for i in 0..ni {
                let p = -(self.img_dif[b * ni + i] + pos_off) * dir.conj();
                ell = ell.min(self.ellipse_limit(p));
            }
            let hh = dir * ell;
            let leg = &self.legendre;
            for i in 0..leg.x.len() {
                let off = pos_off + hh * (0.5 * (1.0 + leg.x[i]));
                out.push(Node {
                    t: wb + off,
                    base: Some(b),
                    off,
                    weight: hh * (sign * 0.5 * leg.w[i]),
                });
            }
            s += ell;
        }
    }

    /// Nodes for the integral along the straight segment a -> b (neither end
    /// a prevertex; the segment inside the domain): compound Legendre with
    /// the piece rule of `nodes_from`, in absolute coordinates.
    pub fn nodes_segment(&self, a: C, b: C, out: &mut Vec<Node>) {
        let d = b - a;
        let len = nrm(d);
        if len == 0.0 {
            return;
        }
        let dir = d / len;
        let mut s = 0.0;
        let mut pieces = 0;
        while s < len * (1.0 - 1e-14) && pieces < 400 {
            pieces += 1;
            let pos = a + dir * s;
            let ib = self.image_bound(pos);
            let line = if dir.im.abs() < 1e-12 {
                ib * self.ell_par
            } else {
                0.5 * ib
            };
            let mut ell = (len - s).min(line);
            for wj in &self.w {
                ell = ell.min(self.ellipse_limit((wj - pos) * dir.conj()));
            }
            for im in &self.images {
                ell = ell.min(self.ellipse_limit((im.p - pos) * dir.conj()));
            }
            let hh = dir * ell;
            let leg = &self.legendre;
            for i in 0..leg.x.len() {
                out.push(Node {
                    t: pos + hh * (0.5 * (1.0 + leg.x[i])),
                    base: None,
                    off: C::new(0.0, 0.0),
                    weight: hh * (0.5 * leg.w[i]),
                });
            }
            s += ell;
        }
    }

    /// Nodes for the integral from prevertex k1 to prevertex k2 (split at the midpoint).
    pub fn nodes_between(&self, k1: usize, k2: usize, out: &mut Vec<Node>) {
        let d = self.d(k2, k1);
        self.nodes_from(k1, d * 0.5, 1.0, out);
        self.nodes_from(k2, -d * 0.5, -1.0, out);
    }

    /// Strip: nodes for the integral from prevertex k to the end (+inf if
    /// `plus`) along its side.
    pub fn nodes_to_end(&self, k: usize, plus: bool, out: &mut Vec<Node>) {
        let wk = self.w[k];
        let im = if self.top[k] { 1.0 } else { 0.0 };
        let x0 = if plus { self.right } else { self.left };
        self.nodes_from(k, C::new(x0 - wk.re, 0.0), 1.0, out);
        let rule = &self.end_rules[usize::from(plus)];
        for i in 0..rule.x.len() {
            let sigma = 0.5 * (1.0 + rule.x[i]);
            let dx = -sigma.ln() / PI;
            let (t, sign) = if plus {
                (C::new(x0 + dx, im), 1.0)
            } else {
                (C::new(x0 - dx, im), -1.0)
            };
            out.push(Node {
                t,
                base: None,
                off: C::new(0.0, 0.0),
                weight: C::new(sign * rule.scaled[i] / (PI * sigma), 0.0),
            });
        }
    }

    pub fn sum(&self, nodes: &[Node], logc: C) -> C {
        nodes
            .iter()
            .map(|nd| nd.weight * (self.log_fp(nd.base, nd.t, nd.off) + logc).exp())
            .sum()
    }

    /// `sum`, also keeping log F' at each node in `logs`.
    pub fn sum_keeping_logs(&self, nodes: &[Node], logc: C, logs: &mut Vec<C>) -> C {
        logs.clear();
        logs.extend(nodes.iter().map(|nd| self.log_fp(nd.base, nd.t, nd.off)));
        self.sum_logs(nodes, logs, logc)
    }

    /// `sum` from the nodes' log F' (as `sum_keeping_logs` kept them): the
    /// same terms added in the same order, so the same bits.
    pub fn sum_logs(&self, nodes: &[Node], logs: &[C], logc: C) -> C {
        nodes
            .iter()
            .zip(logs)
            .map(|(nd, &lf)| nd.weight * (lf + logc).exp())
            .sum()
    }

    /// The prevertex nearest to w (Euclidean).
    pub fn nearest(&self, w: C) -> usize {
        let mut best = 0;
        let mut bd = f64::INFINITY;
        for (j, wj) in self.w.iter().enumerate() {
            let d = (w - wj).norm_sqr();
            if d < bd {
                bd = d;
                best = j;
            }
        }
        best
    }

    /// C * integral from prevertex b to w.
    pub fn integral_from(&self, b: usize, w: C, logc: C, buf: &mut Vec<Node>) -> C {
        buf.clear();
        self.nodes_from(b, w - self.w[b], 1.0, buf);
        self.sum(buf, logc)
    }

    /// f'(w) = C F'(w) by the product formula.
    pub fn fprime(&self, w: C, logc: C) -> C {
        (self.log_fp(None, w, C::new(0.0, 0.0)) + logc).exp()
    }

    /// f(w) by quadrature from the nearest prevertex; `z_pv[k]` is the image
    /// of prevertex k.
    pub fn forward_quadrature(&self, z_pv: &[C], w: C, logc: C) -> C {
        let b = self.nearest(w);
        let mut buf = Vec::new();
        z_pv[b] + self.integral_from(b, w, logc, &mut buf)
    }

    /// The nearest point of the closed virtual domain.
    pub fn clamp_virtual(&self, w: C) -> C {
        match self.shape {
            Shape::Disk => {
                let r = w.norm();
                if r > 1.0 { w / r } else { w }
            }
            Shape::Strip { .. } => C::new(w.re, w.im.clamp(0.0, 1.0)),
            Shape::Rect { len } => C::new(w.re.clamp(0.0, len), w.im.clamp(0.0, 1.0)),
        }
    }

    /// Rectangle: branch constant theta of the own factor at prevertex k:
    /// near w_k, log sinh(pi tau / 2) (on the factor's branch) equals
    /// ln(pi/2) + ln v + i theta + O(tau^2), v = phi_k tau on the principal
    /// branch. theta is a multiple of pi/4 for our rotations; evaluate at a
    /// small inward tau.
    pub fn own_branch(&self, k: usize) -> f64 {
        let phi = self.phi[k];
        let eps = 1e-3;
        let big_a = C::new(eps, 0.0) / phi * FRAC_PI_2;
        let lm = log_sinh_side(big_a, self.side[k]).0;
        // log(sinh A / A) = A^2/6 - A^4/180 + ...
        let a2 = big_a * big_a;
        let corr = a2 / 6.0 - a2 * a2 / 180.0;
        let th = (lm - corr - C::new(FRAC_PI_2.ln() + eps.ln(), 0.0)).im;
        let q = FRAC_PI_4;
        q * (th / q).round()
    }
}

/// Which prevertices an integral's end points are.
#[derive(Debug, Clone, Copy)]
pub enum Ends {
    /// From prevertex k1 to prevertex k2.
    Between(usize, usize),
    /// From prevertex b to a point that does not move with the prevertices
    /// (a strip end, or the disk's centre).
    One(usize),
}

impl Integrand {
    /// I = integral of F' over the nodes, and d[j] = dI/dw_j (complex
    /// derivative in the prevertex w_j). End-point derivatives use the
    /// moving-interval formula and the translation (strip) or rotation (disk)
    /// invariance.
    pub fn integral_derivs(&self, nodes: &[Node], ends: Ends, g: &mut Vec<C>, d: &mut [C]) -> C {
        let n = self.n();
        g.resize(n, C::new(0.0, 0.0));
        d.iter_mut().for_each(|v| *v = C::new(0.0, 0.0));
        let disk = matches!(self.shape, Shape::Disk);
        let a = self.a();
        let mut total = C::new(0.0, 0.0);
        let mut bsum = C::new(0.0, 0.0);
        let wd = &self.window;
        // Far prevertices (strip) have G_j = +-pi/2: each node adds a
        // constant to a prefix (left of the window) or a suffix (right) of
        // the sorted order, collected here and summed after the loop.
        let mut add_left = vec![C::new(0.0, 0.0); n + 1];
        let mut add_right = vec![C::new(0.0, 0.0); n + 1];
        // d[j] accumulates sum fv G_j (times t on the disk); the factor
        // -beta_j (conj w_j) is applied once after the loop, and the end
        // prevertices' entries are overwritten there.
        for nd in nodes {
            let (lf, bg, lo, hi) = self.log_fp_g(nd.base, nd.t, nd.off, g);
            let fv = nd.weight * lf.exp();
            total += fv;
            let ft = if disk { fv * nd.t } else { fv };
            for &j in &wd.order[lo..hi] {
                d[j] += ft * g[j];
            }
            add_left[lo] += ft * FRAC_PI_2;
            add_right[hi] -= ft * FRAC_PI_2;
            if let Ends::Between(k1, k2) = ends {
                // t - w_k1 and w_k2 - t from accurate offsets.
                let (tk1, k2t) = match nd.base {
                    Some(b) if b == k1 => (nd.off, self.d(k2, k1) - nd.off),
                    Some(b) if b == k2 => (self.d(k2, k1) + nd.off, -nd.off),
                    _ => (nd.t - self.w[k1], self.w[k2] - nd.t),
                };
                let p1 = wd.pos[k1];
                let g1 = if p1 < lo {
                    C::new(FRAC_PI_2, 0.0)
                } else if p1 >= hi {
                    C::new(-FRAC_PI_2, 0.0)
                } else {
                    g[k1]
                };
                let s_other = bg - self.beta[k1] * g1;
                let bk = if disk {
                    -1.0 - self.beta[k1] * self.w[k2] * self.w[k1].conj() + k2t * s_other
                } else {
                    -1.0 + k2t * (a + s_other) - tk1 * self.beta[k1] * g1
                };
                bsum += fv * bk;
            }
        }
        let (mut left, mut right) = (C::new(0.0, 0.0), C::new(0.0, 0.0));
        for p in (0..n).rev() {
            left += add_left[p + 1];
            d[wd.order[p]] += left;
        }
        for p in 0..n {
            right += add_right[p];
            d[wd.order[p]] += right;
        }
        for j in 0..n {
            d[j] *= if disk {
                -self.beta[j] * self.w[j].conj()
            } else {
                C::new(-self.beta[j], 0.0)
            };
        }
        match ends {
            Ends::Between(k1, k2) => {
                d[k1] = bsum / self.d(k2, k1);
                if disk {
                    let mut s = C::new(0.0, 0.0);
                    for j in 0..n {
                        if j != k2 {
                            s += self.w[j] * d[j];
                        }
                    }
                    d[k2] = (total - s) / self.w[k2];
                } else {
                    let s: C = (0..n).filter(|&j| j != k2).map(|j| d[j]).sum();
                    d[k2] = a * total - s;
                }
            }
            Ends::One(b) => {
                if disk {
                    let mut s = C::new(0.0, 0.0);
                    for j in 0..n {
                        if j != b {
                            s += self.w[j] * d[j];
                        }
                    }
                    d[b] = (total - s) / self.w[b];
                } else {
                    let s: C = (0..n).filter(|&j| j != b).map(|j| d[j]).sum();
                    d[b] = a * total - s;
                }
            }
        }
        total
    }
}
