//! A field that varies in time as the projector plays it: which frames share an
//! image (rendered once), the one white that serves every frame, one frame's
//! raster and images, and the frame index written beside them
//! (`NAME.frames.json`).

use serde::{Deserialize, Serialize};

use super::calibrate::{calibrate_with, white_of};
use super::held_layers::HeldLayers;
use super::{Images, IntensityStats, Raster};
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
        Frame::sample_on(field, model, None, &HeldLayers::none())
    }

    /// [`Frame::sample`] with the regions' virtual coordinates per pixel given
    /// and the factors of layers that did not move read from `held`
    /// (`raster::sample_model_on`): the same bits.
    pub fn sample_on(
        field: &Field,
        model: &FieldModel,
        coords: Option<&[Vec<Option<num_complex::Complex64>>]>,
        held: &HeldLayers,
    ) -> Frame {
        let (raster, inside, virtual_coords) =
            super::raster::sample_model_on(field, model, coords, held);
        Frame {
            raster,
            inside,
            virtual_coords,
        }
    }

    /// A frame of a model without regions whose layers' index `n` at each pixel
    /// centre is `index` ([`SharedIndex`]): `background / n`, the last operation
    /// of `FieldModel::intensity` there, so the same bits as [`Frame::sample`].
    pub fn scaled(field: &Field, model: &FieldModel, index: &[f64]) -> Frame {
        debug_assert!(model.regions.is_empty() && model.fading_from.is_none());
        let b = model.background;
        Frame {
            raster: Raster {
                width: field.width_px as usize,
                height: field.height_px as usize,
                values: index.iter().map(|&n| b / n).collect(),
            },
            inside: vec![true; index.len()],
            virtual_coords: Vec::new(),
        }
    }

    /// The white a static build of this frame alone would choose (pixels outside
    /// every region left out), without copying the raster.
    pub fn white(&self, field: &Field) -> f64 {
        let lit = self
            .raster
            .values
            .iter()
            .zip(&self.inside)
            .map(|(&v, &i)| if i { v } else { f64::NAN });
        let w = white_of(&field.projector, lit);
        if w > 0.0 { w } else { 1.0 }
    }

    /// The calibration a static build of this frame alone would choose.
    pub fn calibration(&self, field: &Field) -> Calibration {
        calibrate_with(
            &field.projector,
            self.raster.width,
            self.raster.height,
            self.white(field),
        )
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

/// Images whose fields have the same layers, bit for bit (`Layer::same`), and no
/// regions or fade, differ only by their background, a factor of the whole field
/// (`I = background / n`): a pulse `background 1 + 0.5 sin(…)`. Their index `n`
/// is sampled once per group and each image is `background / n` per pixel
/// ([`Frame::scaled`]), the same bits as sampling it directly since that division
/// is the last operation either way. Only groups of two images or more are
/// shared, while their index rasters fit in `budget` bytes. Images sampled
/// directly read the factors of layers that recur unchanged between them from
/// [`HeldLayers`] (as many bytes again at most).
pub struct SharedIndex {
    /// Per image (`Distinct::first` order): its group, if shared.
    pub group_of: Vec<Option<usize>>,
    /// Per group: `n` at each pixel centre, row-major from the top.
    pub index: Vec<Vec<f64>>,
    /// Each region's virtual coordinates per pixel, when there are regions and
    /// more than one image: every frame is on the base model's maps, so the
    /// inverse over the pixels is the same for all (computed once, the same bits).
    pub coords: Option<Vec<Vec<Option<num_complex::Complex64>>>>,
    /// Factors of the layers that stay put between images sampled directly.
    pub held: HeldLayers,
}

/// How many of the latest groups an image is compared with: frames that share
/// their layers come in runs (a phase's frames), and a long sequence of frames
/// that all differ must not cost a comparison per pair.
const RECENT_GROUPS: usize = 16;

impl SharedIndex {
    pub fn of(field: &Field, models: &[FieldModel], budget: usize) -> SharedIndex {
        let alone = |m: &FieldModel| m.regions.is_empty() && m.fading_from.is_none();
        let same = |a: &FieldModel, b: &FieldModel| {
            a.layers.len() == b.layers.len()
                && a.layers.iter().zip(&b.layers).all(|(x, y)| x.same(y))
        };
        // Candidate groups: (representative image, members).
        let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
        for (k, m) in models.iter().enumerate() {
            if !alone(m) {
                continue;
            }
            let n = groups.len();
            match groups[n.saturating_sub(RECENT_GROUPS)..]
                .iter_mut()
                .rev()
                .find(|(r, _)| same(&models[*r], m))
            {
                Some((_, members)) => members.push(k),
                None => groups.push((k, vec![k])),
            }
        }
        let px = field.width_px as usize * field.height_px as usize;
        let per = px * std::mem::size_of::<f64>();
        let mut group_of = vec![None; models.len()];
        let mut index = Vec::new();
        for (r, members) in groups {
            if members.len() < 2 || (index.len() + 1) * per > budget {
                continue;
            }
            let m = &models[r];
            for &k in &members {
                group_of[k] = Some(index.len());
            }
            index.push(super::rows::index(field, m).values);
        }
        let coords = (models.len() > 1 && !models[0].regions.is_empty())
            .then(|| super::raster::region_coords(field, &models[0]));
        let sampled: Vec<&FieldModel> = models
            .iter()
            .zip(&group_of)
            .filter(|(m, g)| g.is_none() && m.regions.is_empty() && super::rows::applies(m))
            .map(|(m, _)| m)
            .collect();
        SharedIndex {
            group_of,
            index,
            coords,
            held: HeldLayers::of(field, &sampled, budget),
        }
    }

    /// Image `k`'s frame: scaled from its group's index, or sampled.
    pub fn frame(&self, field: &Field, models: &[FieldModel], k: usize) -> Frame {
        match self.group_of[k] {
            Some(g) => Frame::scaled(field, &models[k], &self.index[g]),
            None => Frame::sample_on(field, &models[k], self.coords.as_deref(), &self.held),
        }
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
        // What the projector replays past the end, as verification sees it
        // (`Timeline::replay`): a `for T` that cuts the cycle short loops the
        // shorter stretch.
        let loop_from = tl.replay().and_then(|(start, period_s)| {
            let f = specs
                .iter()
                .find(|s| s.start_s >= start - 1e-9 * start.max(1.0))?;
            Some(LoopStart {
                frame: f.index,
                start_s: f.start_s,
                period_s,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{BinOp, Code, Local};
    use crate::resolve::program::Program;
    use crate::resolve::time::Motion;
    use crate::resolve::{self, SearchPath};
    use crate::source::Sources;

    const FIELD: &str = "use lenses
field p {
  frame 64 x 40 px
  pixel 20 um
  rally at (0.2 mm, 0.1 mm)
  lens bend: turn 90 deg in lens at (-0.2 mm, 0) radius 0.3 mm
}
";

    /// `a + b t`.
    fn linear(a: f64, b: f64) -> Code {
        Code::Bin(
            BinOp::Add,
            Box::new(Code::Const(a)),
            Box::new(Code::Bin(
                BinOp::Mul,
                Box::new(Code::Const(b)),
                Box::new(Code::Local(Local::T)),
            )),
        )
    }

    /// The field over 10 s at 1 frame per s with a background `1 + 0.05 t`, and
    /// the model of each frame.
    fn pulse(moving_lens: bool) -> (Program, Field, Vec<FieldModel>) {
        let mut sources = Sources::new();
        let out = resolve::resolve_bytes(
            &mut sources,
            "p.stm",
            None,
            FIELD.into(),
            &SearchPath::default(),
        );
        assert!(!out.has_errors());
        let program = out.program;
        let mut field = program.fields[0].clone();
        if moving_lens {
            field.placements[1].motion = Motion {
                centre: Some([linear(-200.0, 3.0), Code::Const(0.0)]),
                ..Motion::default()
            };
        }
        field.timeline = Some(Timeline {
            background: Some(linear(1.0, 0.05)),
            phases: Vec::new(),
            cycle_from: None,
            frames_per_s: Some(1.0),
            frames_span: None,
            varies: true,
            horizon_s: 10.0,
        });
        let base = FieldModel::new(&program, &field.at(0.0).field).unwrap();
        let models: Vec<FieldModel> = field
            .timeline
            .as_ref()
            .unwrap()
            .frames()
            .iter()
            .map(|s| FieldModel::shown(&program, &field.at(s.sample_s), &base).unwrap())
            .collect();
        (program, field, models)
    }

    fn bits(f: &Frame) -> Vec<u64> {
        f.raster.values.iter().map(|v| v.to_bits()).collect()
    }

    /// A field modulated as a whole by its background: every frame is scaled
    /// from one shared index, and is the frame sampled directly, bit for bit.
    #[test]
    fn frames_differing_by_their_background_share_one_index_bit_for_bit() {
        let (_, field, models) = pulse(false);
        assert_eq!(models.len(), 10);
        assert!(models[0].background != models[9].background);
        let shared = SharedIndex::of(&field, &models, usize::MAX);
        assert_eq!(shared.index.len(), 1);
        assert!(shared.group_of.iter().all(|&g| g == Some(0)));
        for (k, m) in models.iter().enumerate() {
            let direct = Frame::sample(&field, m);
            let scaled = shared.frame(&field, &models, k);
            assert_eq!(bits(&scaled), bits(&direct), "frame {k}");
            assert_eq!(scaled.inside, direct.inside);
        }
        // Without room for the index, nothing is shared.
        let none = SharedIndex::of(&field, &models, 0);
        assert!(none.group_of.iter().all(Option::is_none));
    }

    /// A lens that moves changes the layers: no frame shares another's index.
    #[test]
    fn frames_whose_layers_move_share_nothing() {
        let (_, field, models) = pulse(true);
        let shared = SharedIndex::of(&field, &models, usize::MAX);
        assert!(shared.index.is_empty());
        assert!(shared.group_of.iter().all(Option::is_none));
    }
}
