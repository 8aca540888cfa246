//! Factors of layers that stay put between the frames of a sequence (a lens that
//! does not move while a rally target does): computed once over the pixels their
//! footprint reaches and read by every frame whose layer is the same, bit for bit
//! (`Layer::same`), instead of being computed again. `emit::rows` multiplies them
//! into `n` in layer order as it does a computed factor, so the frames' bits are
//! those of sampling them directly (`tests/held_layers.rs`).

use rayon::prelude::*;

use super::rows::{Locals, layer_factors, row_xs};
use crate::place::{FieldModel, Layer};
use crate::resolve::program::Field;

/// One layer's factors at the pixel centres of each row its footprint reaches.
pub struct Held {
    layer: Layer,
    /// Per row: the first pixel of its run, and where the run's factors start
    /// in `f` and `on` (the run ends where the next row's starts).
    rows: Vec<(usize, usize)>,
    f: Vec<f64>,
    /// Whether the footprint holds at the pixel (the factor applies).
    on: Vec<bool>,
}

impl Held {
    /// `layer`'s factors over every row of the field's pixel grid.
    fn of(field: &Field, layer: &Layer) -> Held {
        let (w, h) = (field.width_px as usize, field.height_px as usize);
        let grid = field.pixel_grid();
        let xs = row_xs(field);
        let per_row: Vec<(usize, Vec<f64>, Vec<bool>)> = (0..h)
            .into_par_iter()
            .map_init(
                || Locals::new(w),
                |loc, j| match layer_factors(layer, &xs, grid.centre(0, j).im, loc) {
                    Some(run) => {
                        let (f, on) = loc.run(&run);
                        (run.lo, f, on)
                    }
                    None => (0, Vec::new(), Vec::new()),
                },
            )
            .collect();
        let mut held = Held {
            layer: layer.clone(),
            rows: Vec::with_capacity(h + 1),
            f: Vec::new(),
            on: Vec::new(),
        };
        for (lo, f, on) in per_row {
            held.rows.push((lo, held.f.len()));
            held.f.extend(f);
            held.on.extend(on);
        }
        held.rows.push((0, held.f.len()));
        held
    }

    /// Row `j`'s run: its first pixel, factors and coverage (`None`: the
    /// footprint holds nowhere on the row).
    pub(super) fn row(&self, j: usize) -> Option<(usize, &[f64], &[bool])> {
        let (lo, a) = *self.rows.get(j)?;
        let b = self.rows.get(j + 1)?.1;
        (b > a).then(|| (lo, &self.f[a..b], &self.on[a..b]))
    }

    fn bytes(&self) -> usize {
        self.f.len() * (std::mem::size_of::<f64>() + 1)
    }
}

/// The held layers of a sequence's frames.
pub struct HeldLayers {
    held: Vec<Held>,
}

impl HeldLayers {
    /// Nothing held: every factor computed.
    pub fn none() -> HeldLayers {
        HeldLayers { held: Vec::new() }
    }

    /// The layers of `models` (images in order) that recur unchanged from one
    /// image to the next, each held once, while their factors fit in `budget`
    /// bytes. Only models `emit::rows` samples count (no regions).
    pub fn of(field: &Field, models: &[&FieldModel], budget: usize) -> HeldLayers {
        let mut found: Vec<&Layer> = Vec::new();
        for pair in models.windows(2) {
            for l in &pair[1].layers {
                if pair[0].layers.iter().any(|p| p.same(l)) && !found.iter().any(|f| f.same(l)) {
                    found.push(l);
                }
            }
        }
        let mut held = Vec::new();
        let mut bytes = 0;
        for l in found {
            let h = Held::of(field, l);
            if bytes + h.bytes() > budget {
                continue;
            }
            bytes += h.bytes();
            held.push(h);
        }
        HeldLayers { held }
    }

    /// For each of `layers`, its held factors if it is a held layer.
    pub fn of_layers(&self, layers: &[Layer]) -> Vec<Option<&Held>> {
        layers
            .iter()
            .map(|l| self.held.iter().find(|h| h.layer.same(l)))
            .collect()
    }

    /// How many layers are held.
    pub fn len(&self) -> usize {
        self.held.len()
    }

    pub fn is_empty(&self) -> bool {
        self.held.is_empty()
    }
}
