//! Quantisation to 8-bit gray levels: plain rounding, error diffusion or an
//! ordered mask (`projector dither none | diffusion | ordered`).
//!
//! All three work on the light asked of each pixel, relative to gray 255
//! (`q / flat`, clamped to what the projector shows). Diffusion carries the error
//! in **linear light**, not in gray levels: a robot's speed is proportional to the
//! light, so it is the mean light over a patch that must match the design; under
//! a non-linear response, a mean of gray levels would not give the mean light.
//! Only pixels marked in `mask` (inside a region, with a valid intensity) give or
//! take error: outside pixels and invalid ones are rounded alone, so no error
//! leaks across a wall. Where some of a pixel's Floyd–Steinberg neighbours are
//! outside the mask (or the frame), its error goes to the others in proportion to
//! their weights; only a pixel with none left drops its error (at most half a
//! level). The ordered mask decides between the two levels around the light by the
//! fraction of the way, also in light, against an 8 x 8 Bayer threshold.

use super::response::Response;
use super::round::round;

/// How light between two gray levels is shown.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Dither {
    /// Round to the nearest level (the default).
    #[default]
    None,
    /// Serpentine Floyd–Steinberg error diffusion, in linear light.
    Diffusion,
    /// An 8 x 8 Bayer threshold mask, fixed to the frame.
    Ordered,
}

impl Dither {
    pub fn name(self) -> &'static str {
        match self {
            Dither::None => "none",
            Dither::Diffusion => "diffusion",
            Dither::Ordered => "ordered",
        }
    }

    pub fn from_name(s: &str) -> Option<Dither> {
        match s {
            "none" => Some(Dither::None),
            "diffusion" => Some(Dither::Diffusion),
            "ordered" => Some(Dither::Ordered),
            _ => None,
        }
    }
}

/// The 8 x 8 Bayer index matrix (0..64), built by the recursion
/// `M(2n) = [[4M, 4M + 2], [4M + 3, 4M + 1]]`.
pub fn bayer8() -> [[u8; 8]; 8] {
    let mut m = [[0u8; 8]; 8];
    let mut n = 1;
    while n < 8 {
        for j in 0..n {
            for i in 0..n {
                let v = 4 * m[j][i];
                m[j][i] = v;
                m[j][i + n] = v + 2;
                m[j + n][i] = v + 3;
                m[j + n][i + n] = v + 1;
            }
        }
        n *= 2;
    }
    m
}

/// Gray levels for the relative light `want` of each pixel (row-major,
/// `width x height`; non-finite or negative: black). See the module docs.
pub fn quantise(
    want: &[f64],
    mask: &[bool],
    width: usize,
    height: usize,
    response: &Response,
    dither: Dither,
) -> Vec<u8> {
    let lo = response.floor();
    let mut out: Vec<u8> = want
        .iter()
        .map(|&v| {
            if v.is_finite() && v >= 0.0 {
                round(response.level(v.clamp(lo, 1.0), 255.0)) as u8
            } else {
                0
            }
        })
        .collect();
    refine(&mut out, want, mask, width, height, response, dither);
    out
}

/// [`quantise`] for a caller that has already rounded every pixel plainly into
/// `out` (as [`quantise`] does first): dither the pixels marked in `mask` with
/// a valid `want`, in place; the others keep their level.
pub fn refine(
    out: &mut [u8],
    want: &[f64],
    mask: &[bool],
    width: usize,
    height: usize,
    response: &Response,
    dither: Dither,
) {
    let n = width * height;
    assert!(want.len() == n && mask.len() == n && out.len() == n);
    let inside = |k: usize| mask[k] && want[k].is_finite() && want[k] >= 0.0;
    match dither {
        Dither::None => {}
        Dither::Ordered => {
            let show = |v: f64| v.clamp(response.floor(), 1.0);
            let m = bayer8();
            for j in 0..height {
                for i in 0..width {
                    let k = j * width + i;
                    if !inside(k) {
                        continue;
                    }
                    let v = show(want[k]);
                    let g0 = (response.level(v, 255.0).floor() as usize).min(254);
                    let (a, b) = (
                        response.light(g0 as f64, 255.0),
                        response.light(g0 as f64 + 1.0, 255.0),
                    );
                    let frac = if b > a { (v - a) / (b - a) } else { 0.0 };
                    let t = (f64::from(m[j % 8][i % 8]) + 0.5) / 64.0;
                    out[k] = (g0 + usize::from(frac > t)) as u8;
                }
            }
        }
        Dither::Diffusion => {
            Diffusion::new(response, mask, want, width, height).run::<false>(out, want, &mut [])
        }
    }
}

/// [`Response::level`] at 255 for the light of a pixel, by the cheapest way that
/// gives its bits (the diffusion's every pixel waits for the level before it).
#[derive(Clone, Copy)]
enum Level<'a> {
    /// `gamma 1, floor 0`: `255 ((q - 0) / (1 - 0)).clamp(0, 1)^1` is
    /// `255 q.clamp(0, 1)` exactly (no division on the chain).
    Linear,
    /// A table: the first level at least `q` searched from the last pixel's
    /// (neighbours' lights are close), then the same interpolation.
    Table(&'a [f64; 256]),
    /// Anything else: `Response::level` itself.
    General,
}

impl Level<'_> {
    fn of(response: &Response) -> Level<'_> {
        match response {
            Response::Power { gamma, floor } if *floor == 0.0 && 1.0 / gamma == 1.0 => {
                Level::Linear
            }
            Response::Table(t) => Level::Table(t),
            Response::Power { .. } => Level::General,
        }
    }
}

/// `Response::Table(t).level(q, 255.0)`, the first level at least `q` walked to
/// from `hint` (the last one found, kept there).
#[inline(always)]
fn table_level(t: &[f64; 256], q: f64, hint: &mut usize) -> f64 {
    if q <= t[0] {
        return 0.0;
    }
    if q >= t[255] {
        return 255.0;
    }
    // The first k with t[k] >= q (the table does not decrease, so it is
    // `partition_point`'s): in 1..=255, since t[0] < q < t[255].
    let mut k = (*hint).clamp(1, 255);
    while k < 255 && t[k] < q {
        k += 1;
    }
    while t[k - 1] >= q {
        k -= 1;
    }
    *hint = k;
    let x = (k - 1) as f64 + (q - t[k - 1]) / (t[k] - t[k - 1]);
    x / 255.0 * 255.0
}

/// Serpentine Floyd–Steinberg with the arithmetic of the plain loop it
/// replaced (`quantise_reference` in the tests), in the same order: the same
/// bits. The error lives in two padded rows (this one and the next), the light
/// of each level is a table, and a pixel whose four neighbours all take error
/// divides by 16 as a product by 1/16 (exact either way: a power of two).
struct Diffusion<'a> {
    response: &'a Response,
    /// How a light becomes a continuous level (the same bits as
    /// `response.level(v, 255)` by each way).
    level: Level<'a>,
    lo: f64,
    light: [f64; 256],
    width: usize,
    pad: Vec<bool>,
    /// Per padded row: whether all its pixels are inside (the row below the
    /// frame never is).
    full: Vec<bool>,
}

impl<'a> Diffusion<'a> {
    fn new(
        response: &'a Response,
        mask: &[bool],
        want: &[f64],
        width: usize,
        height: usize,
    ) -> Diffusion<'a> {
        // The inside map (marked, with a valid light) padded by a column each
        // side and a row below, all outside: a neighbour needs no test of the
        // frame.
        let pw = width + 2;
        let mut pad = vec![false; pw * (height + 1)];
        // Per padded row, whether all its pixels are inside (the row below the
        // frame never is), found as the map is made.
        let mut full = vec![false; height + 1];
        if width > 0 {
            let rows = mask.chunks_exact(width).zip(want.chunks_exact(width));
            for ((p, (m, w)), f) in pad.chunks_exact_mut(pw).zip(rows).zip(&mut full) {
                let mut all = true;
                for ((p, &m), &w) in p[1..=width].iter_mut().zip(m).zip(w) {
                    *p = m && w.is_finite() && w >= 0.0;
                    all &= *p;
                }
                *f = all;
            }
        }
        Diffusion {
            response,
            level: Level::of(response),
            lo: response.floor(),
            light: std::array::from_fn(|g| response.light(g as f64, 255.0)),
            width,
            pad,
            full,
        }
    }

    /// Diffuse over the frame; with `TRACE`, `arrived` (one per pixel) gets the
    /// error each inside pixel received, for the tests.
    fn run<const TRACE: bool>(&self, out: &mut [u8], want: &[f64], arrived: &mut [f64]) {
        match self.level {
            Level::Linear => {
                self.run_with::<TRACE>(out, want, arrived, |q| 255.0 * q.clamp(0.0, 1.0))
            }
            Level::Table(t) => {
                let mut hint = 128;
                self.run_with::<TRACE>(out, want, arrived, |q| table_level(t, q, &mut hint))
            }
            Level::General => {
                self.run_with::<TRACE>(out, want, arrived, |q| self.response.level(q, 255.0))
            }
        }
    }

    /// [`Diffusion::run`] with `level` for `response.level(_, 255)`.
    fn run_with<const TRACE: bool>(
        &self,
        out: &mut [u8],
        want: &[f64],
        arrived: &mut [f64],
        mut level: impl FnMut(f64) -> f64,
    ) {
        let pw = self.width + 2;
        let height = self.pad.len() / pw - 1;
        let (mut here, mut below) = (vec![0.0f64; pw], vec![0.0f64; pw]);
        for j in 0..height {
            let rows = (j * self.width, j * pw);
            let (h, b) = (&mut here[..], &mut below[..]);
            if j % 2 == 0 {
                self.row::<true, TRACE>(out, want, rows, (h, b), arrived, &mut level);
            } else {
                self.row::<false, TRACE>(out, want, rows, (h, b), arrived, &mut level);
            }
            std::mem::swap(&mut here, &mut below);
            below.fill(0.0);
        }
    }

    /// One row, left to right when `FORWARD`: `k0` and `p0` its first pixel in
    /// the image and in the padded map. Where this row and the next are inside
    /// throughout ([`Diffusion::full`]), every pixel but the two at the ends has
    /// all four neighbours inside: those take [`Diffusion::interior`], the same
    /// arithmetic without the tests.
    #[inline(always)]
    fn row<const FORWARD: bool, const TRACE: bool>(
        &self,
        out: &mut [u8],
        want: &[f64],
        (k0, p0): (usize, usize),
        (here, below): (&mut [f64], &mut [f64]),
        arrived: &mut [f64],
        level: &mut impl FnMut(f64) -> f64,
    ) {
        let w = self.width;
        let pw = w + 2;
        let (pin, pnext) = (&self.pad[p0..p0 + pw], &self.pad[p0 + pw..p0 + 2 * pw]);
        let (out, want) = (&mut out[k0..k0 + w], &want[k0..k0 + w]);
        let j = p0 / pw;
        // The error the next pixel along the row holds, when this one just gave
        // it its share: kept in a register, not read back from `here` (the
        // same value; the row's every pixel waits for it).
        let mut carried: Option<f64> = None;
        let rows = (pin, pnext);
        let mut any =
            |step: usize, carried: &mut Option<f64>, out: &mut [u8], below: &mut [f64]| {
                let arrived = &mut *arrived;
                self.pixel::<FORWARD, TRACE>(
                    step,
                    rows,
                    (out, want),
                    (here, below),
                    arrived,
                    k0,
                    carried,
                    level,
                )
            };
        if w < 3 || !self.full[j] || !self.full[j + 1] {
            for step in 0..w {
                any(step, &mut carried, out, below);
            }
            return;
        }
        any(0, &mut carried, out, below);
        let last = w - 1;
        // (The first pixel handed on its share: the fallback, the general
        // one's, is not taken.)
        let second = if FORWARD { 2 } else { w - 1 };
        let mut carry = carried.take().unwrap_or(here[second]);
        for step in 1..last {
            let i = if FORWARD { step } else { last - step };
            carry = self
                .interior::<FORWARD, TRACE>(i, carry, out, want, here, below, arrived, k0, level);
        }
        carried = Some(carry);
        self.pixel::<FORWARD, TRACE>(
            last,
            rows,
            (out, want),
            (here, below),
            arrived,
            k0,
            &mut carried,
            level,
        );
    }

    /// Pixel `i` of a row (padded column `i + 1`) whose four neighbours all
    /// take error: `err` arrived, the error the next pixel holds returned.
    /// The arithmetic of [`Diffusion::pixel`] with `total == 16`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn interior<const FORWARD: bool, const TRACE: bool>(
        &self,
        i: usize,
        err: f64,
        out: &mut [u8],
        want: &[f64],
        here: &[f64],
        below: &mut [f64],
        arrived: &mut [f64],
        k0: usize,
        level: &mut impl FnMut(f64) -> f64,
    ) -> f64 {
        let c = i + 1;
        let (ahead, behind) = if FORWARD {
            (c + 1, c - 1)
        } else {
            (c - 1, c + 1)
        };
        if TRACE {
            arrived[k0 + i] = err;
        }
        let v = (want[i] + err).clamp(self.lo, 1.0);
        let g = round(level(v)) as u8;
        out[i] = g;
        let e = v - self.light[usize::from(g)];
        below[behind] += e * 3.0 * 0.0625;
        below[c] += e * 5.0 * 0.0625;
        below[ahead] += e * 1.0 * 0.0625;
        here[ahead] + e * 7.0 * 0.0625
    }

    /// Pixel `step` along a row, whatever its neighbours: `carried` the error
    /// the last pixel handed it (if it did), replaced by what this one hands on.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn pixel<const FORWARD: bool, const TRACE: bool>(
        &self,
        step: usize,
        (pin, pnext): (&[bool], &[bool]),
        (out, want): (&mut [u8], &[f64]),
        (here, below): (&[f64], &mut [f64]),
        arrived: &mut [f64],
        k0: usize,
        carried: &mut Option<f64>,
        level: &mut impl FnMut(f64) -> f64,
    ) {
        let w = self.width;
        let i = if FORWARD { step } else { w - 1 - step };
        // Padded column, and the one ahead and behind.
        let c = i + 1;
        let (ahead, behind) = if FORWARD {
            (c + 1, c - 1)
        } else {
            (c - 1, c + 1)
        };
        let held = carried.take();
        if !pin[c] {
            return;
        }
        let err = held.unwrap_or(here[c]);
        if TRACE {
            arrived[k0 + i] = err;
        }
        let v = (want[i] + err).clamp(self.lo, 1.0);
        let g = round(level(v)) as u8;
        out[i] = g;
        let e = v - self.light[usize::from(g)];
        // Floyd–Steinberg: 7 ahead, 3 behind below, 5 below, 1 ahead below.
        let (a, bb, b, ba) = (pin[ahead], pnext[behind], pnext[c], pnext[ahead]);
        let total = f64::from(7 * u8::from(a) + 3 * u8::from(bb) + 5 * u8::from(b) + u8::from(ba));
        let share = |wt: f64| {
            if total == 16.0 {
                e * wt * 0.0625
            } else {
                e * wt / total
            }
        };
        if a {
            // (`here[ahead]` is not read again: the next pixel takes this.)
            *carried = Some(here[ahead] + share(7.0));
        }
        if bb {
            below[behind] += share(3.0);
        }
        if b {
            below[c] += share(5.0);
        }
        if ba {
            below[ahead] += share(1.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `quantise` as it was before its diffusion loop was made tight (closures,
    /// bounds tests and libm's round per pixel): the reference, bit for bit.
    /// Also the error each pixel received (0 where it took none).
    fn quantise_reference(
        want: &[f64],
        mask: &[bool],
        width: usize,
        height: usize,
        response: &Response,
        dither: Dither,
    ) -> (Vec<u8>, Vec<f64>) {
        let lo = response.floor();
        let show = |v: f64| v.clamp(lo, 1.0);
        let round = |v: f64| response.level(show(v), 255.0).round() as u8;
        let mut out: Vec<u8> = want
            .iter()
            .map(|&v| {
                if v.is_finite() && v >= 0.0 {
                    round(v)
                } else {
                    0
                }
            })
            .collect();
        let inside = |k: usize| mask[k] && want[k].is_finite() && want[k] >= 0.0;
        let mut err = vec![0.0f64; want.len()];
        match dither {
            Dither::None => {}
            Dither::Ordered => {
                let m = bayer8();
                for j in 0..height {
                    for i in 0..width {
                        let k = j * width + i;
                        if !inside(k) {
                            continue;
                        }
                        let v = show(want[k]);
                        let g0 = (response.level(v, 255.0).floor() as usize).min(254);
                        let (a, b) = (
                            response.light(g0 as f64, 255.0),
                            response.light(g0 as f64 + 1.0, 255.0),
                        );
                        let frac = if b > a { (v - a) / (b - a) } else { 0.0 };
                        let t = (f64::from(m[j % 8][i % 8]) + 0.5) / 64.0;
                        out[k] = (g0 + usize::from(frac > t)) as u8;
                    }
                }
            }
            Dither::Diffusion => {
                err = vec![0.0f64; want.len()];
                for j in 0..height {
                    let forward = j % 2 == 0;
                    for step in 0..width {
                        let i = if forward { step } else { width - 1 - step };
                        let k = j * width + i;
                        if !inside(k) {
                            continue;
                        }
                        let v = show(want[k] + err[k]);
                        let g = round(v);
                        out[k] = g;
                        let e = v - response.light(f64::from(g), 255.0);
                        // Floyd–Steinberg: 7 ahead, 3 behind below, 5 below, 1 ahead below.
                        let dir: isize = if forward { 1 } else { -1 };
                        let mut targets = [(0usize, 0.0f64); 4];
                        let mut n = 0;
                        let mut total = 0.0;
                        for (di, dj, w) in
                            [(dir, 0, 7.0), (-dir, 1, 3.0), (0, 1, 5.0), (dir, 1, 1.0)]
                        {
                            let (ni, nj) = (i as isize + di, j + dj);
                            if ni < 0 || ni >= width as isize || nj >= height {
                                continue;
                            }
                            let nk = nj * width + ni as usize;
                            if inside(nk) {
                                targets[n] = (nk, w);
                                n += 1;
                                total += w;
                            }
                        }
                        for &(nk, w) in &targets[..n] {
                            err[nk] += e * w / total;
                        }
                    }
                }
            }
        }
        (out, err)
    }

    fn mean_light(g: &[u8], r: &Response) -> f64 {
        g.iter().map(|&g| r.light(f64::from(g), 255.0)).sum::<f64>() / g.len() as f64
    }

    /// The tight loops give the reference's levels on every pixel: for each
    /// response (linear, a power law with a floor, a measured table with a flat
    /// stretch), frames from one pixel to odd sizes both ways, light that spans
    /// black, the floor, white and beyond, invalid pixels (NaN, infinite,
    /// negative) and a mask with holes, walls and lone pixels; and `refine` over
    /// plainly rounded levels is `quantise`.
    #[test]
    fn tight_loops_are_the_reference_bit_for_bit() {
        let mut table = [0.0; 256];
        for (g, t) in table.iter_mut().enumerate() {
            *t = (0.004f64).max((g as f64 / 255.0).powf(2.2));
        }
        let responses = [
            Response::Power {
                gamma: 1.0,
                floor: 0.0,
            },
            Response::Power {
                gamma: 2.2,
                floor: 0.02,
            },
            Response::Power {
                gamma: 0.8,
                floor: 0.0,
            },
            Response::Table(std::sync::Arc::new(table)),
        ];
        let mut compared = 0usize;
        let mut full_rows = 0usize;
        let sizes = [
            (1, 1),
            (1, 9),
            (9, 1),
            (2, 2),
            (3, 4),
            (4, 3),
            (37, 23),
            (64, 48),
            (5, 31),
        ];
        for ((w, h), holes) in sizes.into_iter().flat_map(|s| [(s, true), (s, false)]) {
            let n = w * h;
            let smooth = |k: usize| ((k as f64 * 0.7371).sin() * 0.5 + 0.5).powi(2) * 1.05;
            let (want, mask): (Vec<f64>, Vec<bool>) = if holes {
                // Holes, a wall down column 3 and lone pixels.
                (0..n)
                    .map(|k| {
                        let v = match k % 53 {
                            0 => f64::NAN,
                            1 => -0.25,
                            2 => f64::INFINITY,
                            3 => 0.0,
                            4 => 1.7,
                            5 => 0.01,
                            _ => smooth(k),
                        };
                        (v, k % 11 != 0 && k % w != 3)
                    })
                    .unzip()
            } else {
                // Inside but for one pixel of every fifth row and a dark
                // pixel: whole rows (the interior path) beside rows that are not.
                (0..n)
                    .map(|k| {
                        let v = if k % 41 == 7 { 1.7 } else { smooth(k) };
                        (v, !(k / w % 5 == 2 && k % w == w / 2) && k != 13)
                    })
                    .unzip()
            };
            let d = Diffusion::new(&responses[0], &mask, &want, w, h);
            full_rows += (0..h)
                .filter(|&j| w >= 3 && d.full[j] && d.full[j + 1])
                .count();
            for r in &responses {
                for d in [Dither::None, Dither::Diffusion, Dither::Ordered] {
                    let fast = quantise(&want, &mask, w, h, r, d);
                    let (reference, err) = quantise_reference(&want, &mask, w, h, r, d);
                    assert_eq!(fast, reference, "{w}x{h} {r:?} {d:?}");
                    if d == Dither::Diffusion {
                        // The levels hide most of a change in the error's last
                        // bits: the error each pixel received, bit for bit too.
                        let inside = |k: usize| mask[k] && want[k].is_finite() && want[k] >= 0.0;
                        let mut out = vec![0; n];
                        let mut arrived = vec![0.0; n];
                        Diffusion::new(r, &mask, &want, w, h).run::<true>(
                            &mut out,
                            &want,
                            &mut arrived,
                        );
                        let bits = |e: &[f64]| e.iter().map(|e| e.to_bits()).collect::<Vec<_>>();
                        assert_eq!(bits(&arrived), bits(&err), "{w}x{h} {r:?} errors");
                        let inside_levels = |g: &[u8]| {
                            (0..n)
                                .filter(|&k| inside(k))
                                .map(|k| g[k])
                                .collect::<Vec<_>>()
                        };
                        assert_eq!(inside_levels(&out), inside_levels(&fast));
                    }
                    let mut plain = quantise(&want, &mask, w, h, r, Dither::None);
                    refine(&mut plain, &want, &mask, w, h, r, d);
                    assert_eq!(plain, reference, "{w}x{h} {r:?} {d:?} refine");
                    compared += n;
                }
            }
        }
        assert!(compared > 30_000);
        // The interior path ran on many rows.
        assert!(full_rows > 50, "{full_rows} rows");
    }

    #[test]
    fn bayer_is_a_permutation_with_the_classic_corner() {
        let m = bayer8();
        let mut seen = [false; 64];
        for row in m {
            for v in row {
                seen[v as usize] = true;
            }
        }
        assert!(seen.iter().all(|&s| s));
        assert_eq!(m[0][..4], [0, 32, 8, 40]);
        assert_eq!(m[1][..2], [48, 16]);
    }

    /// The mean light of a dithered constant field is the input: diffusion within
    /// 1/(255 sqrt N) (in fact within half a level over N, only the last pixel's
    /// error is dropped); ordered, on whole 8 x 8 tiles, within 1/128 of a level.
    #[test]
    fn dithered_constant_fields_keep_their_mean_light() {
        let (w, h) = (64, 48);
        let n = (w * h) as f64;
        for r in [
            Response::Power {
                gamma: 1.0,
                floor: 0.0,
            },
            Response::Power {
                gamma: 2.2,
                floor: 0.02,
            },
        ] {
            for q in [0.1234, 0.5, 0.50196, 0.9, 0.031] {
                let want = vec![q; w * h];
                let mask = vec![true; w * h];
                let plain = quantise(&want, &mask, w, h, &r, Dither::None);
                let d = quantise(&want, &mask, w, h, &r, Dither::Diffusion);
                let o = quantise(&want, &mask, w, h, &r, Dither::Ordered);
                // The step between the two levels around q, in light.
                let g0 = r.level(q, 255.0).floor();
                let step = r.light(g0 + 1.0, 255.0) - r.light(g0, 255.0);
                let md = (mean_light(&d, &r) - q).abs();
                // 1/(255 sqrt N) of white: one level over sqrt N.
                assert!(md <= step / n.sqrt(), "{r:?} {q}: {md}");
                assert!(md <= 0.5 * step / n + 1e-15, "{r:?} {q}: {md}");
                let mo = (mean_light(&o, &r) - q).abs();
                assert!(mo <= step / 128.0 + 1e-15, "{r:?} {q}: {mo}");
                // Plain rounding is off by up to half a level: dithering is needed.
                let mp = (mean_light(&plain, &r) - q).abs();
                if q == 0.1234 {
                    assert!(mp > 50.0 * md.max(1e-12), "{mp} vs {md}");
                }
            }
        }
    }

    #[test]
    fn no_error_crosses_the_mask() {
        // Left half inside at 0.5 + 1/3 level, right half outside at 0.9: the right
        // half is rounded alone, the left half keeps its mean.
        let (w, h) = (16, 16);
        let r = Response::Power {
            gamma: 1.0,
            floor: 0.0,
        };
        let q = (128.0 + 1.0 / 3.0) / 255.0;
        let want: Vec<f64> = (0..w * h)
            .map(|k| if k % w < 8 { q } else { 0.9 })
            .collect();
        let mask: Vec<bool> = (0..w * h).map(|k| k % w < 8).collect();
        let g = quantise(&want, &mask, w, h, &r, Dither::Diffusion);
        let right: Vec<u8> = (0..w * h).filter(|k| k % w >= 8).map(|k| g[k]).collect();
        assert!(right.iter().all(|&v| v == 230), "{right:?}");
        let left: Vec<u8> = (0..w * h).filter(|k| k % w < 8).map(|k| g[k]).collect();
        assert!((mean_light(&left, &r) - q).abs() <= 0.5 / 255.0 / 128.0 + 1e-15);
    }

    #[test]
    fn dithering_is_deterministic() {
        let (w, h) = (37, 23);
        let r = Response::Power {
            gamma: 2.2,
            floor: 0.0,
        };
        let want: Vec<f64> = (0..w * h).map(|k| (k as f64 * 0.37).sin().abs()).collect();
        let mask = vec![true; w * h];
        for d in [Dither::Diffusion, Dither::Ordered] {
            assert_eq!(
                quantise(&want, &mask, w, h, &r, d),
                quantise(&want, &mask, w, h, &r, d)
            );
        }
    }
}
