//! A field without regions sampled a row of pixel centres at a time: what is
//! constant along a row (its height from each layer's centre, and that times
//! the rotation) is computed once, and each layer's body runs on [`Lanes4`],
//! four pixels per walk of its tape. Every pixel gets the very operations
//! `FieldModel::intensity` does at its centre, in the same order, so the bits
//! are the same (`tests/rows.rs`).

use rayon::prelude::*;

use super::Raster;
use super::held_layers::{Held, HeldLayers};
use crate::eval::lanes::Lanes4;
use crate::ir::{Local, MetricKind};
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
    intensity_with(field, model, &HeldLayers::none())
}

/// [`intensity`], with the factors of the layers `held` holds (those of an
/// earlier frame that did not move) read instead of computed: the same bits.
pub fn intensity_with(field: &Field, model: &FieldModel, held: &HeldLayers) -> Raster {
    debug_assert!(applies(model));
    let own = held.of_layers(&model.layers);
    let from_held = model
        .fading_from
        .as_ref()
        .map(|(f, _)| held.of_layers(&f.layers))
        .unwrap_or_default();
    rows(field, |j, xs, y, out, loc| {
        intensity_row_held(model, &own, j, xs, y, out, loc);
        if let Some((from, a)) = &model.fading_from {
            let mut was = vec![0.0; out.len()];
            intensity_row_held(from, &from_held, j, xs, y, &mut was, loc);
            // `FieldModel::blend`: `(1 - a) from + a own`.
            for (v, f) in out.iter_mut().zip(was) {
                *v = (1.0 - a) * f + a * *v;
            }
        }
    })
}

/// The layers' total index `n` (`model.index`) at every pixel centre.
pub fn index(field: &Field, model: &FieldModel) -> Raster {
    rows(field, |_, xs, y, out, loc| {
        index_row(&model.layers, &[], 0, xs, y, out, loc)
    })
}

/// A raster filled a row at a time by `row(j, xs, y, out, scratch)`, rows in
/// parallel, with the pixel centres' `x` (the same for every row) and the row's
/// `y`, as `sc::Grid::centre` computes them; the scratch is one per task, not
/// one per row.
fn rows(field: &Field, row: impl Fn(usize, &[f64], f64, &mut [f64], &mut Locals) + Sync) -> Raster {
    let (w, h) = (field.width_px as usize, field.height_px as usize);
    let grid = field.pixel_grid();
    let xs = row_xs(field);
    let mut values = vec![0.0; w * h];
    values.par_chunks_mut(w.max(1)).enumerate().for_each_init(
        || Locals::new(w),
        |loc, (j, out)| row(j, &xs, grid.centre(0, j).im, out, loc),
    );
    Raster {
        width: w,
        height: h,
        values,
    }
}

/// The pixel centres' `x`, as `sc::Grid::centre` computes them.
pub(super) fn row_xs(field: &Field) -> Vec<f64> {
    let grid = field.pixel_grid();
    (0..field.width_px as usize)
        .map(|i| grid.centre(i, 0).re)
        .collect()
}

/// `background / n` along a row of a model without regions.
pub(super) fn intensity_row(
    model: &FieldModel,
    xs: &[f64],
    y: f64,
    out: &mut [f64],
    loc: &mut Locals,
) {
    intensity_row_held(model, &[], 0, xs, y, out, loc);
}

/// [`intensity_row`] of row `j`, with the factors of the layers `held[i]` (of
/// `model.layers[i]`, the same layer) read instead of computed.
fn intensity_row_held(
    model: &FieldModel,
    held: &[Option<&Held>],
    j: usize,
    xs: &[f64],
    y: f64,
    out: &mut [f64],
    loc: &mut Locals,
) {
    index_row(&model.layers, held, j, xs, y, out, loc);
    let b = model.background;
    for v in out.iter_mut() {
        *v = b / *v;
    }
}

/// Lens-local coordinates and one layer's factors along a row's pixels.
pub(super) struct Locals {
    r: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    phi: Vec<f64>,
    on: Vec<bool>,
    f: Vec<f64>,
}

impl Locals {
    pub(super) fn new(w: usize) -> Locals {
        Locals {
            r: vec![0.0; w],
            x: vec![0.0; w],
            y: vec![0.0; w],
            phi: vec![0.0; w],
            on: vec![false; w],
            f: vec![0.0; w],
        }
    }

    /// A run's factors and coverage (from [`layer_factors`]), copied out.
    pub(super) fn run(&self, run: &Run) -> (Vec<f64>, Vec<bool>) {
        let m = run.len;
        let on = if run.all {
            vec![true; m]
        } else {
            self.on[..m].to_vec()
        };
        (self.f[..m].to_vec(), on)
    }
}

/// `layer::index_product` at the points `(xs[i], y)`, into `n` (`loc`: scratch
/// for as many points), each layer's factor multiplied in in layer order; those
/// of the layers in `held` (by position, row `j`) are read, not computed.
fn index_row(
    layers: &[Layer],
    held: &[Option<&Held>],
    j: usize,
    xs: &[f64],
    y: f64,
    n: &mut [f64],
    loc: &mut Locals,
) {
    n.fill(1.0);
    for (i, l) in layers.iter().enumerate() {
        match held.get(i).copied().flatten() {
            Some(h) => {
                if let Some((lo, f, on)) = h.row(j) {
                    multiply(&mut n[lo..lo + f.len()], f, Some(on));
                }
            }
            None => {
                if let Some(run) = layer_factors(l, xs, y, loc) {
                    let m = run.len;
                    let on = (!run.all).then_some(&loc.on[..m]);
                    multiply(&mut n[run.lo..run.lo + m], &loc.f[..m], on);
                }
            }
        }
    }
}

/// `n[k] *= f[k]` where the footprint holds (`on[k]`; everywhere without `on`),
/// as `index_product` multiplies a factor in: a select, so the loop is straight.
#[inline]
fn multiply(n: &mut [f64], f: &[f64], on: Option<&[bool]>) {
    match on {
        None => {
            for (n, &f) in n.iter_mut().zip(f) {
                *n *= f;
            }
        }
        Some(on) => {
            for ((n, &f), &o) in n.iter_mut().zip(f).zip(on) {
                *n = if o { *n * f } else { *n };
            }
        }
    }
}

/// The pixels of a row a layer's factors were computed for: `len` pixels from
/// `lo`, each covered where `Locals::on` says (all of them when `all`).
pub(super) struct Run {
    pub(super) lo: usize,
    pub(super) len: usize,
    pub(super) all: bool,
}

/// One layer's factors along the row `(xs[i], y)`, into `loc.f` (and where its
/// footprint holds, `loc.on`; factors of pixels outside it are unspecified):
/// `Layer::index` (its cheap reject, `locals`, `covers`, `factor`) per pixel.
/// `None` when the footprint holds nowhere on the row.
pub(super) fn layer_factors(l: &Layer, xs: &[f64], y: f64, loc: &mut Locals) -> Option<Run> {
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
                return None;
            }
            let lo = xs.iter().position(|&x| near(x, reach))?;
            let hi = xs
                .iter()
                .rposition(|&x| near(x, reach))
                .map_or(lo, |h| h + 1);
            (lo, hi, Some(reach))
        }
        _ => (0, xs.len(), None),
    };
    let xs = &xs[lo..hi];
    let m = xs.len();
    let (rs, xl, yl, phis, on, f) = (
        &mut loc.r[..m],
        &mut loc.x[..m],
        &mut loc.y[..m],
        &mut loc.phi[..m],
        &mut loc.on[..m],
        &mut loc.f[..m],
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
    // A whole-field footprint covers every pixel (`Layer::covers`).
    let all = matches!(l.footprint, Footprint::Whole);
    if !all {
        let mut any = false;
        for k in 0..m {
            on[k] = reach.is_none_or(|reach| near(xs[k], reach)) && l.covers(rs[k], yl[k]);
            any |= on[k];
        }
        if !any {
            return None;
        }
    }
    let covered = |k: usize| all || on[k];
    if let Some(c) = l.tape.coordinate() {
        // A body that is one coordinate is that coordinate (`Tape::eval`).
        let v: Option<&[f64]> = match c {
            Local::R => Some(rs),
            Local::X => Some(xl),
            Local::Y => Some(yl),
            Local::Phi => Some(phis),
            Local::Z | Local::T => None,
        };
        let at = |k: usize| v.map_or(f64::NAN, |v| v[k]);
        match l.kind {
            MetricKind::Index => (0..m).for_each(|k| f[k] = at(k)),
            MetricKind::Intensity => (0..m).for_each(|k| f[k] = 1.0 / at(k)),
        }
    } else if !l.tape.lanewise() {
        for k in 0..m {
            if covered(k) {
                f[k] = l.factor(&[rs[k], xl[k], yl[k], phis[k]]);
            }
        }
    } else {
        let mut k0 = 0;
        while k0 < m {
            let k1 = (k0 + LANES).min(m);
            let Some(first) = (k0..k1).find(|&k| covered(k)) else {
                k0 = k1;
                continue;
            };
            // Lanes outside the footprint (or past the run's end) take a covered
            // pixel's coordinates: they are dropped, and must not wander where the
            // body is undefined.
            let lane = |v: &[f64]| {
                Lanes4(std::array::from_fn(|j| {
                    let k = k0 + j;
                    v[if k < k1 && covered(k) { k } else { first }]
                }))
            };
            let fs = l.factor(&[lane(rs), lane(xl), lane(yl), lane(phis)]).0;
            f[k0..k1].copy_from_slice(&fs[..k1 - k0]);
            k0 = k1;
        }
    }
    Some(Run { lo, len: m, all })
}
