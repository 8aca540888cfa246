//! A field that varies in time as the projector plays it: which frames share an
//! image (rendered once), the one white that serves every frame, one frame's
//! raster and images, and the frame index written beside them
//! (`NAME.frames.json`).

use serde::{Deserialize, Serialize};

use super::{Images, IntensityStats, Raster, calibrate};
use crate::place::FieldModel;
use crate::projector::Calibration;
use crate::resolve::program::{Field, White};
use crate::resolve::time::{FrameSpec, Timeline};

/// Which image each frame shows: `image_of[frame]` indexes `first`, and `first[k]`
/// is the first frame showing image `k` (its `sample_s` is the time rendered).
/// Frames share an image when they are identical by construction: frames of a
/// phase that does not vary, outside its fade (every occurrence of it, e.g. a
/// cycle's phase repeated), or the single frame of a field that does not vary. Frames of a
/// varying phase, or whose field-level parts move, each get their own.
#[derive(Clone, Debug, PartialEq)]
pub struct Distinct {
    pub image_of: Vec<usize>,
    pub first: Vec<usize>,
}

impl Distinct {
    pub fn of(field: &Field, tl: &Timeline, specs: &[FrameSpec]) -> Distinct {
        // Field-level parts that move or a background that varies make every frame
        // differ, whatever the phase says.
        let moving =
            |ps: &[crate::resolve::program::Placed]| ps.iter().any(|p| !p.motion.is_static());
        let field_varies = tl.background.is_some()
            || moving(&field.placements)
            || field.regions.iter().any(|r| moving(&r.placements));
        let mut image_of = Vec::with_capacity(specs.len());
        let mut first: Vec<usize> = Vec::new();
        // Image of each non-varying phase (by index; `None`: no phases).
        let mut of_phase: Vec<(Option<usize>, usize)> = Vec::new();
        let occurrences = tl.occurrences(tl.horizon_s);
        let mut i = 0;
        for s in specs {
            while i + 1 < occurrences.len() && occurrences[i + 1].start_s <= s.start_s {
                i += 1;
            }
            let varies = field_varies
                || match s.phase {
                    Some(k) => tl.phases[k].varies,
                    None => tl.varies,
                }
                || tl.in_fade(i, &occurrences[i], s.sample_s);
            let shared = (!varies)
                .then(|| {
                    of_phase
                        .iter()
                        .find(|(p, _)| *p == s.phase)
                        .map(|&(_, i)| i)
                })
                .flatten();
            match shared {
                Some(i) => image_of.push(i),
                None => {
                    let i = first.len();
                    first.push(s.index);
                    if !varies {
                        of_phase.push((s.phase, i));
                    }
                    image_of.push(i);
                }
            }
        }
        Distinct { image_of, first }
    }
}

/// A frame's raster as `stmc build` samples a static field: pixel centres through
/// the model (blending a fade), pixels outside every region marked. The white for
/// outside pixels is set by [`Frame::images`].
pub struct Frame {
    pub raster: Raster,
    pub inside: Vec<bool>,
    pub virtual_coords: Vec<Vec<Option<num_complex::Complex64>>>,
}

impl Frame {
    pub fn sample(field: &Field, model: &FieldModel) -> Frame {
        let (raster, inside, virtual_coords) = super::raster::sample_model(field, model);
        Frame {
            raster,
            inside,
            virtual_coords,
        }
    }

    /// The raster with pixels outside every region left out (NaN), as white is
    /// chosen from it.
    fn lit(&self) -> Raster {
        Raster {
            values: self
                .raster
                .values
                .iter()
                .zip(&self.inside)
                .map(|(&v, &i)| if i { v } else { f64::NAN })
                .collect(),
            ..self.raster.clone()
        }
    }

    /// The calibration a static build of this frame alone would choose.
    pub fn calibration(&self, field: &Field) -> Calibration {
        calibrate(&field.projector, &self.lit())
    }

    /// Quantise with the sequence's calibration `cal`, pixels outside every region
    /// shown white, exactly as a static build does with that white.
    pub fn images(mut self, field: &Field, cal: &Calibration) -> (Raster, Images) {
        for (v, &i) in self.raster.values.iter_mut().zip(&self.inside) {
            if !i {
                *v = cal.white;
            }
        }
        let img = Images::new(
            &self.raster,
            &self.inside,
            cal.clone(),
            field.projector.dither,
        );
        (self.raster, img)
    }
}

/// The one white of a sequence from each image's own choice under the projector's
/// policy: `white max` is the brightest pixel of any frame (the max of the
/// frames' maxima); `white N %` is the largest of the frames' own percentiles, so
/// no frame clips more than that percentile of its pixels and a dimmer frame
/// (e.g. a pulse's low) stays as dim on the image as it is in the design;
/// `white I` is `I`. Every frame is then quantised with it, so frames compare and
/// the time-rescaling law holds on the images.
pub fn sequence_white(field: &Field, per_frame: &[f64]) -> f64 {
    match field.projector.white {
        White::Value(v) => v,
        White::Max | White::Percentile(_) => per_frame.iter().copied().fold(0.0, f64::max),
    }
}

/// What the images of a sequence cover, for the report: the worst frame on each
/// count (the smallest minimum, the largest maximum and fractions, the most gray
/// levels).
pub fn worst_stats(all: &[IntensityStats]) -> Option<IntensityStats> {
    let mut it = all.iter();
    let mut out = it.next()?.clone();
    for s in it {
        out.min = out.min.min(s.min);
        out.max = out.max.max(s.max);
        out.clipped_fraction = out.clipped_fraction.max(s.clipped_fraction);
        out.flatfield_clipped_fraction =
            match (out.flatfield_clipped_fraction, s.flatfield_clipped_fraction) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
        out.below_floor_fraction = out.below_floor_fraction.max(s.below_floor_fraction);
        out.dark_fraction = out.dark_fraction.max(s.dark_fraction);
        out.invalid_fraction = out.invalid_fraction.max(s.invalid_fraction);
        out.gray_levels_used = out.gray_levels_used.max(s.gray_levels_used);
    }
    Some(out)
}

/// `NAME.frames.json`: the frames in playing order, as the projector's software
/// needs them. Times in seconds since the field started.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FramesIndex {
    pub field: String,
    pub width_px: u32,
    pub height_px: u32,
    pub pixel_um: f64,
    /// The intensity every frame shows as gray 255 (one calibration).
    pub white: f64,
    /// `frames N per s`, if given.
    pub frames_per_s: Option<f64>,
    /// Length of the sequence, s (`Timeline::horizon_s`).
    pub duration_s: f64,
    /// With a `cycle`: where the sequence loops back to after its last frame.
    pub loop_from: Option<LoopStart>,
    pub frames: Vec<FrameEntry>,
}

/// Where a cycling sequence starts again: after the last frame, play on from this
/// frame (its `start_s` plus whole periods).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoopStart {
    pub frame: usize,
    pub start_s: f64,
    pub period_s: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameEntry {
    pub index: usize,
    /// The 8-bit image, relative to `NAME.frames/`.
    pub file: String,
    /// The 16-bit image beside it.
    pub file16: String,
    pub start_s: f64,
    /// `null`: shown until the end (an open last phase that does not vary).
    pub duration_s: Option<f64>,
    /// The phase playing; `null` for a field without phases.
    pub phase: Option<String>,
}

/// A frame's file names in `NAME.frames/`.
pub fn frame_files(index: usize) -> (String, String) {
    (format!("{index:04}.png"), format!("{index:04}.16.png"))
}

impl FramesIndex {
    pub fn new(field: &Field, tl: &Timeline, specs: &[FrameSpec], white: f64) -> FramesIndex {
        let loop_from = tl.loop_start_s().and_then(|start| {
            let f = specs
                .iter()
                .find(|s| s.start_s >= start - 1e-9 * start.max(1.0))?;
            Some(LoopStart {
                frame: f.index,
                start_s: f.start_s,
                period_s: tl.cycle_period()?,
            })
        });
        FramesIndex {
            field: field.name.clone(),
            width_px: field.width_px,
            height_px: field.height_px,
            pixel_um: field.pixel_um,
            white,
            frames_per_s: tl.frames_per_s,
            duration_s: tl.horizon_s,
            loop_from,
            frames: specs
                .iter()
                .map(|s| {
                    let (file, file16) = frame_files(s.index);
                    FrameEntry {
                        index: s.index,
                        file,
                        file16,
                        start_s: s.start_s,
                        duration_s: s.duration_s,
                        phase: s.phase.map(|k| tl.phases[k].name.clone()),
                    }
                })
                .collect(),
        }
    }

    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("frame index serialises");
        s.push('\n');
        s
    }
}
