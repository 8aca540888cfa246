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

/// Physical centre of pixel (i, j): `(x0 + (i + 0.5) p, y1 - (j + 0.5) p)`.
pub fn pixel_centre(field: &Field, i: usize, j: usize) -> [f64; 2] {
    let [x0, _, _, y1] = field.extent_um;
    let p = field.pixel_um;
    [x0 + (i as f64 + 0.5) * p, y1 - (j as f64 + 0.5) * p]
}

impl Raster {
    /// Sample `f` at every pixel centre of the field's frame, rows in parallel.
    pub fn sample(field: &Field, f: impl Fn([f64; 2]) -> f64 + Sync) -> Raster {
        let (w, h) = (field.width_px as usize, field.height_px as usize);
        let mut values = vec![0.0; w * h];
        values.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
            for (i, v) in row.iter_mut().enumerate() {
                *v = f(pixel_centre(field, i, j));
            }
        });
        Raster {
            width: w,
            height: h,
            values,
        }
    }
}
