//! Sampling a field at pixel centres. Row 0 is the top of the frame (physical y up).

use rayon::prelude::*;

use crate::resolve::program::Field;

/// Intensities at pixel centres, row-major from the top-left.
#[derive(Clone, Debug)]
pub struct Raster {
    pub width: usize,
    pub height: usize,
    pub values: Vec<f64>,
}

impl Raster {
    /// Sample `f` at every pixel centre of the field's frame, rows in parallel.
    pub fn sample(field: &Field, f: impl Fn([f64; 2]) -> f64 + Sync) -> Raster {
        let (w, h) = (field.width_px as usize, field.height_px as usize);
        let grid = field.pixel_grid();
        let mut values = vec![0.0; w * h];
        values.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
            for (i, v) in row.iter_mut().enumerate() {
                let c = grid.centre(i, j);
                *v = f([c.re, c.im]);
            }
        });
        Raster {
            width: w,
            height: h,
            values,
        }
    }
}

/// Rows per parallel task when inverting a map over the frame (continuation runs
/// along rows and down from the row above, so tasks are bands of rows).
const BAND: usize = 16;

/// The field sampled at pixel centres, through region maps when there are any.
/// Returns the raster, which pixels lie inside a region, and each region's
/// virtual coordinates per pixel (for `--emit map`).
pub fn sample_model(
    field: &Field,
    model: &crate::place::FieldModel,
) -> (Raster, Vec<bool>, Vec<Vec<Option<num_complex::Complex64>>>) {
    sample_model_on(field, model, None, &super::held_layers::HeldLayers::none())
}

/// Each region's virtual coordinate at every pixel centre (`None` outside it),
/// row-major from the top: the map's inverse over the pixel grid.
pub fn region_coords(
    field: &Field,
    model: &crate::place::FieldModel,
) -> Vec<Vec<Option<num_complex::Complex64>>> {
    model
        .regions
        .iter()
        .map(|region| coords_only(&inverse_over_pixels(field, region)))
        .collect()
}

/// A pixel's virtual coordinate and the map's derivative there.
type WithDerivative = Option<(num_complex::Complex64, num_complex::Complex64)>;

/// One region's map inverted at every pixel centre, in bands of rows on all
/// cores, with `f'(w)` (the bits of `map.derivative(w)`, mostly from Newton's
/// last evaluation: one evaluation of the map per pixel fewer).
fn inverse_over_pixels(field: &Field, region: &crate::place::RegionModel) -> Vec<WithDerivative> {
    let (w, h) = (field.width_px as usize, field.height_px as usize);
    let grid = field.pixel_grid();
    let mut out = vec![None; w * h];
    if w > 0 {
        out.par_chunks_mut(BAND * w)
            .enumerate()
            .for_each(|(b, band)| region.map.inverse_grid_rows_into(&grid, b * BAND, band));
    }
    out
}

/// The coordinates of [`inverse_over_pixels`] alone.
fn coords_only(v: &[WithDerivative]) -> Vec<Option<num_complex::Complex64>> {
    v.iter().map(|p| p.map(|(w, _)| w)).collect()
}

/// [`sample_model`] with each region's virtual coordinates given
/// ([`region_coords`] of a model on the same maps, as every frame of a sequence
/// is: the same bits as inverting them again), or `None` to invert them here.
/// Given coordinates are not returned again (the third value is then empty).
/// The factors of the layers `held` holds are read, not computed (`emit::rows`).
pub fn sample_model_on(
    field: &Field,
    model: &crate::place::FieldModel,
    coords: Option<&[Vec<Option<num_complex::Complex64>>]>,
    held: &super::held_layers::HeldLayers,
) -> (Raster, Vec<bool>, Vec<Vec<Option<num_complex::Complex64>>>) {
    if model.regions.is_empty() {
        // A row at a time on lanes, unless a field faded from has regions.
        let r = if super::rows::applies(model) {
            super::rows::intensity_with(field, model, held)
        } else {
            Raster::sample(field, |p| model.intensity(p))
        };
        let n = r.values.len();
        return (r, vec![true; n], Vec::new());
    }
    let (w, h) = (field.width_px as usize, field.height_px as usize);
    let mut values = vec![0.0; w * h];
    let mut inside = vec![false; w * h];
    let mut maps = Vec::new();
    for (k, region) in model.regions.iter().enumerate() {
        // During a fade (`FieldModel::fading_from`) the field faded from has this
        // region on the same map: the same `w`, two virtual fields, blended.
        let from = model
            .fading_from
            .as_ref()
            .and_then(|(f, a)| Some((f.regions.get(k)?, *a)));
        // Given coordinates are read in place; only computed ones are returned.
        // Computed ones come with f' (`intensity_with`: the bits of `intensity_at`).
        let put = |(v, ins): (&mut f64, &mut bool), wz: num_complex::Complex64, fp| {
            let own = match fp {
                Some(fp) => region.intensity_with(wz, fp),
                None => region.intensity_at(wz),
            };
            *v = match from {
                Some((f, a)) => (1.0 - a) * f.intensity_at(wz) + a * own,
                None => own,
            };
            *ins = true;
        };
        let pixels = values.par_iter_mut().zip(inside.par_iter_mut());
        match coords {
            Some(c) => pixels.zip(c[k].par_iter()).for_each(|(px, wz)| {
                if let Some(wz) = wz {
                    put(px, *wz, None);
                }
            }),
            None => {
                let computed = inverse_over_pixels(field, region);
                pixels.zip(computed.par_iter()).for_each(|(px, wd)| {
                    if let Some((wz, fp)) = wd {
                        put(px, *wz, Some(*fp));
                    }
                });
                maps.push(coords_only(&computed));
            }
        }
    }
    (
        Raster {
            width: w,
            height: h,
            values,
        },
        inside,
        maps,
    )
}
