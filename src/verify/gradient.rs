//! How faithfully the image robots see the design's gradient, the quantity they
//! steer by: the report's `intensity.gradient_rms_error`, so that settings
//! (dithering, pixel size, blur) can be compared.
//!
//! At sample points `p`, the gradient of what an image robot's motor reads (the
//! emitted 8-bit image through the response and flat field, blurred, averaged over
//! its `sensor` cell with [`ImageField`]'s own reading code, the axis-aligned box of
//! `ImageField::patch_mean` at heading 0) is compared with the gradient of the
//! design's mean over the same box (4 x 4 Gauss–Legendre, exact to degree 7, so
//! that the figure measures the image and not a quadrature; a point without
//! `sensor`). The figure is `sqrt(mean |grad S_image - grad S_design|^2) / white`, in
//! **white per mm**; `gradient_rms` is `sqrt(mean |grad S_design|^2) / white` in the
//! same units, for scale. One gray level per pixel is `1000 / (255 p)` white per mm
//! (`p` the pixel in µm: 0.78 for 5 µm pixels), the scale of plain rounding's error
//! for point motors.
//!
//! Sample points: the corners shared by four pixel centres, every `s`-th in each
//! direction (`s` the smallest stride giving at most 4096 of them), kept where they
//! lie at least `sensor + 3 blur + 2 pixels` from the frame's edge and from every
//! wall (inside a region, for fields with regions) and where the design is light
//! and within what the projector shows (neither clipped, by white or by the flat
//! field, nor below its floor; checked at the point and, with a sensor, at the
//! patch's quadrature nodes). Walls, the frame edge and clipped parts are left out on
//! purpose: there the blur mixes in the white beyond the wall, or the image cannot
//! follow the design at all; the robots' verdicts and `clipped_fraction` show those,
//! and they would hide the quantisation this figure is for.
//!
//! The image gradient is a central difference of step a quarter pixel: exact for
//! point motors (the interpolant is bilinear within a cell, and the points are cell
//! centres), and for a patch exact except where the step crosses a pixel centre
//! line (the box mean is piecewise quadratic). The analytic one is exact (dual
//! numbers; through a region's map, `f''` by a tiny difference).

use rayon::prelude::*;

use super::image_field::ImageField;
use super::scene::Scene;
use crate::place::{FieldModel, Hints};
use crate::projector::Calibration;
use crate::resolve::program::{Field, Sensor, SensorShape};

/// Most sample points (over all the frames of a sequence).
const MAX_SAMPLES: usize = 4096;

/// Most frames of a sequence the figure pools (spread over its distinct images).
pub const MAX_FRAMES: usize = 8;

/// Gauss–Legendre nodes and weights on [-1, 1], exact to degree 7.
const GAUSS4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

/// Half the side of the axis-aligned box an image motor reads for a cell (as
/// `ImageField::patch_mean`: the square itself, a disk's equal-moment square).
fn image_box_half(s: Sensor) -> f64 {
    match s.shape {
        SensorShape::Square => 0.5 * s.size_um,
        SensorShape::Disk => 0.25 * 3f64.sqrt() * s.size_um,
    }
}

/// The figures of the module docs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GradientError {
    /// RMS error of the gradient, white per mm; `None` with no sample point.
    pub rms_error_per_mm: Option<f64>,
    /// RMS of the design's gradient, white per mm.
    pub rms_design_per_mm: Option<f64>,
    pub samples: usize,
    /// Frames pooled: 1 for a static field.
    pub frames: usize,
}

/// Squared errors, squared design gradients and points, summed.
#[derive(Clone, Copy, Default)]
struct Sums {
    err: f64,
    design: f64,
    n: usize,
}

pub fn gradient_error(
    field: &Field,
    model: &FieldModel,
    image: &ImageField,
    cal: &Calibration,
) -> GradientError {
    finish(sums(field, model, image, cal, MAX_SAMPLES), 1, cal.white)
}

/// The figure over a sequence: the points of `frames` frames pooled (each frame's
/// model and image made by `frame(i)`, one at a time, on a coarser stride so the
/// points number about as many as a static field's). A sequence's frames show
/// different light; one frame's figure (a dark first phase has none) would speak
/// for all.
pub fn gradient_error_frames(
    field: &Field,
    frames: usize,
    frame: impl Fn(usize) -> Option<(FieldModel, ImageField)>,
    cal: &Calibration,
) -> GradientError {
    let budget = (MAX_SAMPLES / frames.max(1)).max(1);
    let (mut all, mut pooled) = (Sums::default(), 0);
    for i in 0..frames {
        let Some((model, image)) = frame(i) else {
            continue;
        };
        let s = sums(field, &model, &image, cal, budget);
        all.err += s.err;
        all.design += s.design;
        all.n += s.n;
        pooled += 1;
    }
    finish(all, pooled, cal.white)
}

fn finish(s: Sums, frames: usize, white: f64) -> GradientError {
    // Intensity per µm over white, to white per mm.
    let per_mm = |v: f64| (s.n > 0).then(|| (v / s.n as f64).sqrt() / white * 1e3);
    GradientError {
        rms_error_per_mm: per_mm(s.err),
        rms_design_per_mm: per_mm(s.design),
        samples: s.n,
        frames,
    }
}

fn sums(
    field: &Field,
    model: &FieldModel,
    image: &ImageField,
    cal: &Calibration,
    max_samples: usize,
) -> Sums {
    let white = cal.white;
    let floor = cal.response.floor();
    let (w, h) = (field.width_px as usize, field.height_px as usize);
    if w < 2 || h < 2 {
        return Sums::default();
    }
    let grid = field.pixel_grid();
    let p = field.pixel_um;
    let sensor = field.robot.sensor;
    let margin = sensor.map_or(0.0, |s| s.size_um) + 3.0 * field.projector.blur_um + 2.0 * p;
    let cells = (w - 1) * (h - 1);
    let stride = ((cells as f64 / max_samples as f64).sqrt().ceil() as usize).max(1);
    let [x0, x1, y0, y1] = field.extent_um;
    let regions = !model.regions.is_empty();
    let seen = |q: [f64; 2]| match sensor {
        Some(s) => image.patch_mean(q, s, 0.0),
        None => image.intensity(q),
    };
    let d = 0.25 * p;
    let rows: Vec<usize> = (0..h - 1).step_by(stride).collect();
    let sums: Vec<(f64, f64, usize)> = rows
        .par_iter()
        .map(|&j| {
            let mut hints = Hints::default();
            let (mut err, mut design, mut n) = (0.0, 0.0, 0usize);
            for i in (0..w - 1).step_by(stride) {
                let c = grid.centre(i, j);
                let q = [c.re + 0.5 * p, c.im - 0.5 * p];
                if q[0] - x0 < margin
                    || x1 - q[0] < margin
                    || q[1] - y0 < margin
                    || y1 - q[1] < margin
                {
                    continue;
                }
                if regions && !model.clearance(q).is_some_and(|c| c >= margin) {
                    continue;
                }
                // The light asked of the nearest pixel, relative to gray 255 there.
                let shown = |v: f64, at: [f64; 2]| {
                    let (fx, fy) = grid.locate(sc::Complex64::new(at[0], at[1]));
                    let (pi, pj) = (
                        fx.round().clamp(0.0, (w - 1) as f64),
                        fy.round().clamp(0.0, (h - 1) as f64),
                    );
                    let t = v / (white * cal.flat_at(pj as usize * w + pi as usize));
                    v > 0.0 && (floor..=1.0).contains(&t)
                };
                let (v, mut g) = model.intensity_grad_near(q, &mut hints);
                if !(v.is_finite() && shown(v, q)) {
                    continue;
                }
                if let Some(s) = sensor {
                    let half = image_box_half(s);
                    g = [0.0; 2];
                    let mut ok = true;
                    for (a, wa) in GAUSS4 {
                        for (b, wb) in GAUSS4 {
                            let node = [q[0] + a * half, q[1] + b * half];
                            let (vn, gn) = model.intensity_grad_near(node, &mut hints);
                            ok &= vn.is_finite() && shown(vn, node);
                            let wt = 0.25 * wa * wb;
                            g = [g[0] + wt * gn[0], g[1] + wt * gn[1]];
                        }
                    }
                    if !ok {
                        continue;
                    }
                }
                if !(g[0].is_finite() && g[1].is_finite()) {
                    continue;
                }
                let gi = [
                    (seen([q[0] + d, q[1]]) - seen([q[0] - d, q[1]])) / (2.0 * d),
                    (seen([q[0], q[1] + d]) - seen([q[0], q[1] - d])) / (2.0 * d),
                ];
                err += (gi[0] - g[0]).powi(2) + (gi[1] - g[1]).powi(2);
                design += g[0] * g[0] + g[1] * g[1];
                n += 1;
            }
            (err, design, n)
        })
        .collect();
    let mut all = Sums::default();
    for (err, design, n) in sums {
        all.err += err;
        all.design += design;
        all.n += n;
    }
    all
}
