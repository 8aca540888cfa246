//! The frames of a time-varying field as the emit stage draws them: each frame's
//! snapshot (`Field::at` its sample time) rasterised on the base model's maps, one
//! calibration for all (the largest white any frame would choose), quantised.
//! For tests and benchmarks of the simulation; `stmc build` writes its own.

use crate::emit::{Images, Raster, calibrate, raster::sample_model};
use crate::place::FieldModel;
use crate::projector::Calibration;
use crate::resolve::program::{Field, Program};
use crate::resolve::time::FrameSpec;

/// A sequence's frames: specs, each frame's 8-bit image, one calibration.
pub type Drawn = (Vec<FrameSpec>, Vec<Vec<u8>>, Calibration);

/// The frame specs, each frame's 8-bit image and the one calibration. `base` is the
/// field's model at `t = 0`; set its `outside` to the calibration's white after.
pub fn render_frames(
    program: &Program,
    field: &Field,
    base: &FieldModel,
) -> Result<Drawn, Vec<crate::diagnostic::Diagnostic>> {
    let specs = field
        .timeline
        .as_ref()
        .map_or_else(Vec::new, |tl| tl.frames());
    let mut rasters = Vec::with_capacity(specs.len());
    let mut cal: Option<Calibration> = None;
    for s in &specs {
        let shown = field.at(s.sample_s);
        let model = FieldModel::shown(program, &shown, base)?;
        let (raster, inside, _) = sample_model(&shown.field, &model);
        let masked = Raster {
            values: raster
                .values
                .iter()
                .zip(&inside)
                .map(|(&v, &i)| if i { v } else { f64::NAN })
                .collect(),
            ..raster.clone()
        };
        let c = calibrate(&field.projector, &masked);
        if cal.as_ref().is_none_or(|k| c.white > k.white) {
            cal = Some(c);
        }
        rasters.push((raster, inside));
    }
    let cal = cal.unwrap_or_else(|| calibrate(&field.projector, &Raster::sample(field, |_| 1.0)));
    let gray8 = rasters
        .into_iter()
        .map(|(mut raster, inside)| {
            for (v, &i) in raster.values.iter_mut().zip(&inside) {
                if !i {
                    *v = cal.white;
                }
            }
            Images::new(&raster, &inside, cal.clone(), field.projector.dither).gray8
        })
        .collect();
    Ok((specs, gray8, cal))
}
