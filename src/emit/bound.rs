//! A frame's brightest pixel (`white max`) without sampling every pixel: branch
//! and bound on tiles. Each tile gets a guaranteed upper bound of its pixels'
//! intensities (interval bounds, [`crate::eval::Interval`], on the very `f64`
//! operations `emit::rows` does per pixel), and tiles are sampled exactly, the
//! highest bound first, only while a bound exceeds the brightest pixel found so
//! far. The maximum is then the full raster's, bit for bit (`tests/white_bound.rs`
//! compares them on the examples' frames and on adversarial fields).

use super::calibrate::is_valid;
use super::rows::{Locals, intensity_row};
use crate::eval::Interval;
use crate::ir::MetricKind;
use crate::place::{FieldModel, Layer};
use crate::resolve::program::{Field, Footprint};

/// Pixels on a side of a tile.
const TILE: usize = 32;

/// The brightest lit pixel (finite and positive intensity) of the model at the
/// frame's pixel centres, 0 when none is lit: what `white max` folds from the
/// full raster, the same bits. `None` where the bound does not apply (regions,
/// a fade, a background that is not positive and finite): sample the frame.
pub fn brightest(field: &Field, model: &FieldModel) -> Option<f64> {
    brightest_counted(field, model).map(|(v, _)| v)
}

/// Whether [`brightest`] applies: no regions, no fade, a positive and finite
/// background.
pub fn applies(model: &FieldModel) -> bool {
    let b = model.background;
    model.regions.is_empty() && model.fading_from.is_none() && b > 0.0 && b.is_finite()
}

/// [`brightest`], with the number of tiles sampled and of tiles in all.
pub fn brightest_counted(field: &Field, model: &FieldModel) -> Option<(f64, (usize, usize))> {
    if !applies(model) {
        return None;
    }
    let b = model.background;
    let (w, h) = (field.width_px as usize, field.height_px as usize);
    let grid = field.pixel_grid();
    // The pixel centres as `emit::rows` computes them.
    let xs: Vec<f64> = (0..w).map(|i| grid.centre(i, 0).re).collect();
    let ys: Vec<f64> = (0..h).map(|j| grid.centre(0, j).im).collect();
    let mut tiles = Vec::new();
    for j0 in (0..h).step_by(TILE) {
        let j1 = (j0 + TILE).min(h);
        let by = span(&ys[j0..j1]);
        for i0 in (0..w).step_by(TILE) {
            let i1 = (i0 + TILE).min(w);
            let n = index_bound(&model.layers, span(&xs[i0..i1]), by);
            // `I = b / n` is lit only for `n > 0`; rounding is monotone, so no
            // pixel's `b / n` exceeds `b / n.lo` (NaN pixels are not lit).
            let most = if n.lo > 0.0 { b / n.lo } else { f64::INFINITY };
            tiles.push((most, i0..i1, j0..j1));
        }
    }
    let all = tiles.len();
    // Highest bound first (ties in raster order: the sort is stable).
    tiles.sort_by(|a, c| c.0.total_cmp(&a.0));
    let mut best = 0.0f64;
    let mut sampled = 0;
    let mut out = vec![0.0; TILE];
    let mut loc = Locals::new(TILE);
    for (most, cols, rows) in tiles {
        // No pixel of this tile or any later one can be brighter.
        if most <= best {
            break;
        }
        sampled += 1;
        let out = &mut out[..cols.len()];
        for j in rows {
            intensity_row(model, &xs[cols.clone()], ys[j], out, &mut loc);
            for &v in out.iter() {
                if is_valid(v) && v > 0.0 {
                    best = best.max(v);
                }
            }
        }
    }
    Some((best, (sampled, all)))
}

/// The smallest interval holding `vs`.
fn span(vs: &[f64]) -> Interval {
    let lo = vs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = vs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if lo <= hi {
        Interval::new(lo, hi)
    } else {
        Interval::ENTIRE
    }
}

/// Bounds on `layer::index_product` (as `emit::rows` computes it) over the
/// pixel centres with `x` in `bx`, `y` in `by`.
pub fn index_bound(layers: &[Layer], bx: Interval, by: Interval) -> Interval {
    let mut n = Interval::point(1.0);
    for l in layers {
        n = n * factor_bound(l, bx, by);
    }
    n
}

/// `x * x` of every `x` in the interval (monotone in `|x|`).
fn square(x: Interval) -> Interval {
    let a = x.abs();
    a * a
}

/// Bounds on one layer's factor over the box, 1 included where a pixel may lie
/// outside its footprint: `emit::rows::layer_row`'s operations on intervals.
fn factor_bound(l: &Layer, bx: Interval, by: Interval) -> Interval {
    let p = Interval::point;
    let (cos, sin) = l.rotation();
    let inv = 1.0 / l.size;
    let [cx, cy] = l.centre;
    let dy = by - p(cy);
    let (dy_sin, dy_cos) = (dy * p(sin), dy * p(cos));
    let dx = bx - p(cx);
    let x = (dx * p(cos) + dy_sin) * p(inv);
    let y = (dy_cos - dx * p(sin)) * p(inv);
    let r2 = square(x) + square(y);
    // `if r2 > 0 { sqrt(r2) } else { 0 }`: a NaN `r2` gives 0.
    let root = |v: f64| if v > 0.0 { v.sqrt() } else { 0.0 };
    let mut r = Interval::new(if r2.nan { 0.0 } else { root(r2.lo) }, root(r2.hi));
    let mut y = y;
    let phi = if l.uses_phi() { y.atan2(x) } else { p(0.0) };
    // Where the footprint holds (the factor applies) and whether it may not.
    let partial = match l.footprint {
        Footprint::Whole => false,
        Footprint::Disk(c) => {
            // Covered pixels have `r < c`.
            if r.lo >= c {
                return p(1.0);
            }
            r.hi = r.hi.min(c);
            true
        }
        Footprint::Band(c) => {
            // Covered pixels have `|y| < c` (a NaN `y` is not covered).
            if y.abs().lo >= c {
                return p(1.0);
            }
            y = Interval::new(y.lo.max(-c), y.hi.min(c));
            true
        }
    };
    let v = l.tape.bound(&[r, x, y, phi]);
    let f = match l.kind {
        MetricKind::Index => v,
        MetricKind::Intensity => p(1.0) / v,
    };
    if partial { f.hull(p(1.0)) } else { f }
}
