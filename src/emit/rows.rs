//! A field without regions sampled a row of pixel centres at a time: what is
//! constant along a row (its height from each layer's centre, and that times
//! the rotation) is computed once, and each layer's body runs on [`Lanes4`],
//! four pixels per walk of its tape. Every pixel gets the very operations
//! `FieldModel::intensity` does at its centre, in the same order, so the bits
//! are the same (`tests/rows.rs`).

use rayon::prelude::*;

use super::Raster;
use crate::eval::lanes::Lanes4;
use crate::place::{FieldModel, Layer};
use crate::resolve::program::{Field, Footprint};

/// Pixels per walk of a tape.
const LANES: usize = 4;

/// Whether [`intensity`] applies: no regions, here or in a field faded from.
pub fn applies(model: &FieldModel) -> bool {
    model.regions.is_empty()
        && model
            .fading_from
            .as_ref()
            .is_none_or(|(f, _)| f.regions.is_empty() && f.fading_from.is_none())
}

/// `model.intensity` at every pixel centre ([`applies`] must hold), rows in
/// parallel: `background / n`, blended with the field faded from during a fade.
pub fn intensity(field: &Field, model: &FieldModel) -> Raster {
    debug_assert!(applies(model));
    rows(field, |xs, y, out, loc| {
        intensity_row(model, xs, y, out, loc);
        if let Some((from, a)) = &model.fading_from {
            let mut was = vec![0.0; out.len()];
            intensity_row(from, xs, y, &mut was, loc);
            // `FieldModel::blend`: `(1 - a) from + a own`.
            for (v, f) in out.iter_mut().zip(was) {
                *v = (1.0 - a) * f + a * *v;
            }
        }
    })
}

/// The layers' total index `n` (`model.index`) at every pixel centre.
pub fn index(field: &Field, model: &FieldModel) -> Raster {
    rows(field, |xs, y, out, loc| {
        index_row(&model.layers, xs, y, out, loc)
    })
}

/// A raster filled a row at a time by `row(xs, y, out, scratch)`, rows in
/// parallel, with the pixel centres' `x` (the same for every row) and the row's
/// `y`, as `sc::Grid::centre` computes them; the scratch is one per task, not
/// one per row.
fn rows(field: &Field, row: impl Fn(&[f64], f64, &mut [f64], &mut Locals) + Sync) -> Raster {
    let (w, h) = (field.width_px as usize, field.height_px as usize);
    let grid = field.pixel_grid();
    let xs: Vec<f64> = (0..w).map(|i| grid.centre(i, 0).re).collect();
    let mut values = vec![0.0; w * h];
    values.par_chunks_mut(w.max(1)).enumerate().for_each_init(
        || Locals::new(w),
        |loc, (j, out)| row(&xs, grid.centre(0, j).im, out, loc),
    );
    Raster {
        width: w,
        height: h,
        values,
    }
}

/// `background / n` along a row of a model without regions.
pub(super) fn intensity_row(
    model: &FieldModel,
    xs: &[f64],
    y: f64,
    out: &mut [f64],
    loc: &mut Locals,
) {
    index_row(&model.layers, xs, y, out, loc);
    let b = model.background;
    for v in out.iter_mut() {
        *v = b / *v;
    }
}

/// Lens-local coordinates of a row's pixels, for one layer at a time.
pub(super) struct Locals {
    r: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    phi: Vec<f64>,
    on: Vec<bool>,
}

impl Locals {
    pub(super) fn new(w: usize) -> Locals {
        Locals {
            r: vec![0.0; w],
            x: vec![0.0; w],
            y: vec![0.0; w],
            phi: vec![0.0; w],
            on: vec![false; w],
        }
    }
}

/// `layer::index_product` at the points `(xs[i], y)`, into `n` (`loc`: scratch
/// for as many points).
fn index_row(layers: &[Layer], xs: &[f64], y: f64, n: &mut [f64], loc: &mut Locals) {
    n.fill(1.0);
    for l in layers {
        layer_row(l, xs, y, n, loc);
    }
}

/// One layer's factor multiplied into `n` where its footprint holds the point:
/// `Layer::index` (its cheap reject, `locals`, `covers`, `factor`) per pixel.
fn layer_row(l: &Layer, xs: &[f64], y: f64, n: &mut [f64], loc: &mut Locals) {
    let (cos, sin) = l.rotation();
    let inv = 1.0 / l.size;
    let [cx, cy] = l.centre;
    let dy = y - cy;
    // Constant along the row: `dy * sin` and `dy * cos` of `Layer::locals`.
    let (dy_sin, dy_cos) = (dy * sin, dy * cos);
    // The pixels a disk's cheap reject keeps: `|dx| < reach` is a run of the
    // row (`dx` grows along it); its test is repeated per pixel below, so the
    // run only saves work.
    // (Not `< reach`: a NaN passes the reject, as it does there.)
    let far = |x: f64, reach: f64| (x - cx).abs() >= reach;
    let near = |x: f64, reach: f64| !far(x, reach);
    let (lo, hi, reach) = match l.footprint {
        Footprint::Disk(c) => {
            let reach = c * l.size;
            if dy.abs() >= reach {
                return;
            }
            let Some(lo) = xs.iter().position(|&x| near(x, reach)) else {
                return;
            };
            let hi = xs
                .iter()
                .rposition(|&x| near(x, reach))
                .map_or(lo, |h| h + 1);
            (lo, hi, Some(reach))
        }
        _ => (0, xs.len(), None),
    };
    let (xs, n) = (&xs[lo..hi], &mut n[lo..hi]);
    let m = xs.len();
    let (rs, xl, yl, phis, on) = (
        &mut loc.r[..m],
        &mut loc.x[..m],
        &mut loc.y[..m],
        &mut loc.phi[..m],
        &mut loc.on[..m],
    );
    // `Layer::locals`, a straight loop over the run.
    for k in 0..m {
        let dx = xs[k] - cx;
        let x = (dx * cos + dy_sin) * inv;
        let y = (dy_cos - dx * sin) * inv;
        let r2 = x * x + y * y;
        rs[k] = if r2 > 0.0 { r2.sqrt() } else { 0.0 };
        xl[k] = x;
        yl[k] = y;
    }
    if l.uses_phi() {
        for k in 0..m {
            phis[k] = yl[k].atan2(xl[k]);
        }
    } else {
        phis.fill(0.0);
    }
    let mut any = false;
    for k in 0..m {
        on[k] = reach.is_none_or(|reach| near(xs[k], reach)) && l.covers(rs[k], yl[k]);
        any |= on[k];
    }
    if !any {
        return;
    }
    if !l.tape.lanewise() {
        for k in 0..m {
            if on[k] {
                n[k] *= l.factor(&[rs[k], xl[k], yl[k], phis[k]]);
            }
        }
        return;
    }
    let mut k0 = 0;
    while k0 < m {
        let k1 = (k0 + LANES).min(m);
        let Some(first) = on[k0..k1].iter().position(|&o| o).map(|f| k0 + f) else {
            k0 = k1;
            continue;
        };
        // Lanes outside the footprint (or past the run's end) take a covered
        // pixel's coordinates: they are dropped, and must not wander where the
        // body is undefined.
        let lane = |v: &[f64]| {
            Lanes4(std::array::from_fn(|j| {
                let k = k0 + j;
                v[if k < k1 && on[k] { k } else { first }]
            }))
        };
        let f = l.factor(&[lane(rs), lane(xl), lane(yl), lane(phis)]).0;
        for (j, k) in (k0..k1).enumerate() {
            if on[k] {
                n[k] *= f[j];
            }
        }
        k0 = k1;
    }
}
