//! A field that varies in time (`Field::timeline`) through the back half: the
//! base model placed once at `t = 0` (each region's map solved once), every frame
//! of `Timeline::frames` checked as a static field is, each distinct image
//! rendered twice at most (once for the white when the policy needs it, once to
//! quantise and encode, so no sequence of full rasters is ever held), one
//! calibration for all, then the timed verification, which reads the images
//! back from the spool beyond the first few ([`spooled`]), so no sequence of
//! 8-bit images is held either.

mod spooled;

use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;

use super::files::Spool;
use super::{Built, Timings, map_report, stats_warnings};
use crate::check::adjacency::{self, Joint};
use crate::diagnostic::Diagnostic;
use crate::emit::sequence::{
    Distinct, Frame, FramesIndex, SharedIndex, sequence_white, worst_stats,
};
use crate::emit::{Images, Raster, calibrate, preview};
use crate::place::FieldModel;
use crate::png::{Pixels, encode_fast};
use crate::projector::Calibration;
use crate::report::Report;
use crate::resolve::program::{Field, Program, White};
use crate::resolve::time::{FrameSpec, Timeline};
use crate::units::show;
use crate::verify::timed::{Frames, verify_timed};
use spooled::{HELD_GRAY8, Spooled, held_count};

/// The frames of a built sequence, encoded, ready to write.
pub struct Sequence {
    pub specs: Vec<FrameSpec>,
    pub distinct: Distinct,
    /// Per distinct image (`Distinct::first` order): the 8-bit and 16-bit PNGs,
    /// spooled as they were made.
    pub frames: Encoded,
    pub index: FramesIndex,
    /// `NAME.apng`.
    pub preview: Vec<u8>,
}

/// A sequence's encoded images, each written into a spool (`files::Spool`) as
/// soon as it is made: memory holds the frames in flight, not the sequence.
pub struct Encoded {
    pub spool: Spool,
    /// Per distinct image: the spooled names of its 8-bit and 16-bit PNG.
    pub names: Vec<(String, String)>,
}

impl Encoded {
    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Image `k`'s 8-bit PNG, read back (empty if the spool failed: see
    /// `Spool::check`).
    pub fn png8(&self, k: usize) -> Vec<u8> {
        std::fs::read(self.spool.path(&self.names[k].0)).unwrap_or_default()
    }

    /// Image `k`'s 16-bit PNG, read back.
    pub fn png16(&self, k: usize) -> Vec<u8> {
        std::fs::read(self.spool.path(&self.names[k].1)).unwrap_or_default()
    }
}

/// What checking every frame found: the models to render (one per distinct
/// image), the joints (worst over frames), the warnings.
pub struct Checked {
    pub specs: Vec<FrameSpec>,
    pub distinct: Distinct,
    pub models: Vec<FieldModel>,
    pub joints: Vec<Joint>,
    pub warnings: Vec<Diagnostic>,
}

/// Where in time a diagnostic holds: "in phase `b` at t = 612 s" (or "at t = …"
/// for a field without phases), appended to its message, with the phase's span as
/// a secondary label.
fn in_time(d: Diagnostic, tl: &Timeline, phase: Option<usize>, t: f64) -> Diagnostic {
    let when = match phase {
        Some(k) => format!("in phase `{}` at t = {} s", tl.phases[k].name, show(t)),
        None => format!("at t = {} s", show(t)),
    };
    let mut d = d;
    d.message = format!("{} ({when})", d.message);
    match phase {
        Some(k) => d.secondary(
            tl.phases[k].span,
            format!("phase `{}`, at t = {} s", tl.phases[k].name, show(t)),
        ),
        None => d,
    }
}

/// One diagnostic per problem: a lens that overlaps another in every frame is one
/// error, named at its first frame.
fn first_of_each(all: Vec<(Diagnostic, Option<usize>, f64)>, tl: &Timeline) -> Vec<Diagnostic> {
    let mut seen: Vec<(
        Option<crate::diagnostic::Code>,
        String,
        Option<crate::source::Span>,
    )> = Vec::new();
    let mut out = Vec::new();
    for (d, phase, t) in all {
        let key = (d.code, d.message.clone(), d.primary_span());
        if seen.contains(&key) {
            continue;
        }
        seen.push(key);
        out.push(in_time(d, tl, phase, t));
    }
    out
}

/// Place the base model at `t = 0` (maps solved once), with virtual `arrive`
/// targets carried into the frame.
pub fn place(
    program: &Program,
    field: &Field,
    maps: &(dyn Fn(&str, sc::Progress) + Sync),
) -> Result<(FieldModel, Field), Vec<Diagnostic>> {
    let base = FieldModel::observed(program, &field.at(0.0).field, maps)?;
    let mapped = crate::place::targets::mapped(field, &base).into_owned();
    Ok((base, mapped))
}

/// Check a time-varying field: at `t = 0` everything a static field's build checks
/// (where robots start, targets), and at every distinct frame what the projector
/// shows then (rims meet, lenses apart, lenses and regions in the frame, light).
/// A failure names the phase and time of the first frame it is found in.
pub fn check(
    program: &Program,
    field: &Field,
    base: &FieldModel,
) -> Result<Checked, Vec<Diagnostic>> {
    let tl = field.timeline.as_ref().expect("a field with a timeline");
    let at0 = field.at(0.0);
    let phase0 = tl.occurrence_at(0.0).phase;
    let (mut joints, mut errors0) = adjacency::check(&at0.field, base);
    errors0.extend(crate::check::regions::check(&at0.field, base));
    let mut found: Vec<(Diagnostic, Option<usize>, f64)> =
        errors0.into_iter().map(|d| (d, phase0, 0.0)).collect();
    let specs = tl.frames();
    let distinct = Distinct::of(field, tl, &specs);
    type One = (
        Result<FieldModel, Vec<Diagnostic>>,
        Vec<Joint>,
        Vec<Diagnostic>,
        Vec<Diagnostic>,
    );
    let per: Vec<One> = distinct
        .first
        .par_iter()
        .map(|&f| {
            let shown = field.at(specs[f].sample_s);
            let model = match FieldModel::shown(program, &shown, base) {
                Ok(m) => m,
                Err(e) => return (Err(e), Vec::new(), Vec::new(), Vec::new()),
            };
            let (mut j, mut e) = adjacency::check(&shown.field, &model);
            e.extend(crate::check::frame::check_shown(&shown.field, &model));
            let mut w = crate::check::frame::partly_outside(&shown.field);
            // During a fade the field faded from is still shown, at the time of the
            // frame (its moving parts moved on): it must hold as well.
            if let (Some((from, _)), Some((from_model, _))) =
                (&shown.fading_from, &model.fading_from)
            {
                let (jf, ef) = adjacency::check(from, from_model);
                j.extend(jf);
                e.extend(ef);
                e.extend(crate::check::frame::check_shown(from, from_model));
                w.extend(crate::check::frame::partly_outside(from));
            }
            (Ok(model), j, e, w)
        })
        .collect();
    let mut models = Vec::with_capacity(per.len());
    let mut warnings = Vec::new();
    for ((model, j, e, w), &f) in per.into_iter().zip(&distinct.first) {
        let (phase, t) = (specs[f].phase, specs[f].sample_s);
        match model {
            Ok(m) => models.push(m),
            Err(e) => found.extend(e.into_iter().map(|d| (d, phase, t))),
        }
        found.extend(e.into_iter().map(|d| (d, phase, t)));
        warnings.extend(w.into_iter().map(|d| (d, phase, t)));
        for j in j {
            match joints.iter_mut().find(|k| k.a == j.a && k.b == j.b) {
                Some(k) => k.max_mismatch = k.max_mismatch.max(j.max_mismatch),
                None => joints.push(j),
            }
        }
    }
    let errors = first_of_each(found, tl);
    if !errors.is_empty() {
        return Err(errors);
    }
    Ok(Checked {
        specs,
        distinct,
        models,
        joints,
        warnings: first_of_each(warnings, tl),
    })
}

/// The first image's 16-bit pixels, raster and virtual coordinates per region.
type First = (Vec<u16>, Raster, Vec<Vec<Option<num_complex::Complex64>>>);

/// One distinct image, rendered with the sequence's calibration (its PNGs
/// already spooled).
struct Rendered {
    /// The 8-bit image, kept for the first image and, when robots are verified
    /// on the images, for the first few ([`HELD_GRAY8`]; the rest are read back).
    gray8: Option<Vec<u8>>,
    /// The first image's 16-bit image and raster (for `Built`).
    first: Option<First>,
    small: Option<Vec<u8>>,
    stats: crate::emit::IntensityStats,
}

/// Bytes of rasters the white pass may keep for the render pass, which then
/// quantises them without sampling them again (the first images, in order); the
/// rest are sampled twice. Images scaled from a shared index are cheap to remake
/// and never kept.
const HELD_RASTERS: usize = 256 << 20;

/// Why an unwritten sequence ([`Outputs::Unwritten`]) cannot be written.
const UNWRITTEN: &str = "the sequence was built for its verification alone: no frames were encoded";

/// Threads that write the spool (see `build`): each mostly waits on the disk.
const SPOOL_WRITERS: usize = 4;

/// Bytes of shared index rasters (`SharedIndex`) held through the build.
const SHARED_INDEX: usize = 256 << 20;

/// The white of the whole sequence, choosing each image's own by the policy and
/// combining them (`emit::sequence::sequence_white`); `white I` needs no pass.
/// Returns with it the frames kept for the render pass (see [`HELD_RASTERS`]);
/// under `white max` a frame the tile bound applies to (`emit::bound`) is not
/// sampled here, only its brightest tiles.
fn white(field: &Field, models: &[FieldModel], shared: &SharedIndex) -> (f64, Vec<Option<Frame>>) {
    if let White::Value(v) = field.projector.white {
        return (if v > 0.0 { v } else { 1.0 }, Vec::new());
    }
    let px = field.width_px as usize * field.height_px as usize;
    let per = px * (std::mem::size_of::<f64>() + 1);
    let bounded = |k: usize| {
        shared.group_of[k].is_none()
            && matches!(field.projector.white, White::Max)
            && crate::emit::bound::applies(&models[k])
    };
    let mut held = 0usize;
    let keep: Vec<bool> = (0..models.len())
        .map(|k| {
            let fits = !bounded(k) && shared.group_of[k].is_none() && held + per <= HELD_RASTERS;
            if fits {
                held += per;
            }
            fits
        })
        .collect();
    let (whites, frames): (Vec<f64>, Vec<Option<Frame>>) = (0..models.len())
        .into_par_iter()
        .map(|k| {
            // `white max` of a frame sampled directly: only the tiles that can
            // hold its brightest pixel are sampled (`emit::bound`, the same
            // bits), and the render pass samples the frame once.
            if bounded(k) {
                let m = crate::emit::bound::brightest(field, &models[k]).expect("it applies");
                return (if m > 0.0 { m } else { 1.0 }, None);
            }
            let mut frame = shared.frame(field, models, k);
            let w = frame.white(field);
            if k != 0 {
                // Only the first image's virtual coordinates go on (`Built`).
                frame.virtual_coords = Vec::new();
            }
            (w, keep[k].then_some(frame))
        })
        .unzip();
    (sequence_white(field, &whites), frames)
}

/// What a sequence's build makes beside its verification and report.
#[derive(Clone, Copy)]
pub enum Outputs<'a> {
    /// Every image's 8- and 16-bit PNG, spooled in this folder (where the
    /// outputs will go, so staging them there moves no bytes), and the preview.
    Spooled(&'a Path),
    /// Nothing that will be written (`stmc test`): no 16-bit PNG and no
    /// preview; an 8-bit image the verification cannot hold in memory is
    /// spooled in the temporary folder to be read back. The same verification
    /// and report; the sequence refuses to be written (`Encoded::spool`).
    Unwritten,
}

/// Build a time-varying field (see the module's comment), making `outputs`:
/// its encoded frames spooled in a folder (where the outputs will go, so
/// staging them there moves no bytes), or nothing that will be written.
pub fn build(
    program: &Program,
    field: &Field,
    tick: &(dyn Fn() + Sync),
    samples: &(dyn Fn(bool) + Sync),
    maps: &(dyn Fn(&str, sc::Progress) + Sync),
    outputs: Outputs,
) -> Result<Built, Vec<Diagnostic>> {
    build_holding(program, field, tick, samples, maps, outputs, HELD_GRAY8)
}

/// [`build`], holding up to `held_gray8` bytes of 8-bit images for the
/// verification (at least the first image).
fn build_holding(
    program: &Program,
    field: &Field,
    tick: &(dyn Fn() + Sync),
    samples: &(dyn Fn(bool) + Sync),
    maps: &(dyn Fn(&str, sc::Progress) + Sync),
    outputs: Outputs,
    held_gray8: usize,
) -> Result<Built, Vec<Diagnostic>> {
    let tl = field.timeline.as_ref().expect("a field with a timeline");
    let mut timings = Timings::default();
    let clock = Instant::now();
    let (mut base, field) = place(program, field, maps)?;
    let field = &field;
    timings.place = clock.elapsed().as_secs_f64();
    timings.maps = base
        .regions
        .iter()
        .map(|r| (r.name.clone(), r.map.accuracy().solve_seconds))
        .collect();
    let clock = Instant::now();
    let Checked {
        specs,
        distinct,
        mut models,
        joints,
        warnings: frame_warnings,
    } = check(program, field, &base)?;
    timings.check = clock.elapsed().as_secs_f64();

    let clock = Instant::now();
    let (w, h) = (field.width_px as usize, field.height_px as usize);
    let shared = SharedIndex::of(field, &models, SHARED_INDEX);
    let (white, mut held) = white(field, &models, &shared);
    held.resize_with(models.len(), || None);
    let cal = Calibration {
        white,
        // The response and flat field over the frame; white is the sequence's.
        ..calibrate(
            &field.projector,
            &Raster {
                width: w,
                height: h,
                values: Vec::new(),
            },
        )
    };
    base.outside = cal.white;
    for m in &mut models {
        m.outside = cal.white;
    }
    let keep8 = if field.verifies.is_empty() {
        1
    } else {
        held_count(w, h, held_gray8)
    };
    let for_writing = matches!(outputs, Outputs::Spooled(_));
    let plan = if for_writing {
        preview::plan(&specs, &distinct.image_of, tl.horizon_s)
    } else {
        Vec::new()
    };
    // Unwritten, only the images the verification reads back are spooled.
    let spool = match outputs {
        Outputs::Spooled(near) => Spool::new(near),
        Outputs::Unwritten if !field.verifies.is_empty() && models.len() > keep8 => {
            Spool::new(&std::env::temp_dir())
        }
        Outputs::Unwritten => Spool::refused(UNWRITTEN),
    };
    let names: Vec<(String, String)> = (0..models.len())
        .map(|k| (format!("{k:05}.png"), format!("{k:05}.16.png")))
        .collect();
    // Spooled files are synced to disk as they are written: that waiting is
    // done by threads of their own (a disk takes several syncs at once), a few
    // frames behind, so the render threads never idle on the disk. A write no
    // such thread takes is done in place.
    let (put, written) = std::sync::mpsc::sync_channel::<(usize, Vec<u8>, Vec<u8>)>(4);
    let written = std::sync::Mutex::new(written);
    let rendered: Vec<Rendered> = std::thread::scope(|scope| {
        let (spool, names, written) = (&spool, &names, &written);
        let spooling = for_writing || (!field.verifies.is_empty() && models.len() > keep8);
        let writers: Vec<_> = (0..if spooling { SPOOL_WRITERS } else { 0 })
            .filter_map(|_| {
                std::thread::Builder::new()
                    .name("stmc-spool".into())
                    .spawn_scoped(scope, move || {
                        loop {
                            let next = written.lock().unwrap_or_else(|e| e.into_inner()).recv();
                            let Ok((k, png8, png16)) = next else { break };
                            spool.put(&names[k].0, &png8);
                            if for_writing {
                                spool.put(&names[k].1, &png16);
                            }
                        }
                    })
                    .ok()
            })
            .collect();
        let inline = writers.is_empty();
        let rendered = held
            .into_par_iter()
            .enumerate()
            .map(|(k, frame)| {
                let frame = frame.unwrap_or_else(|| shared.frame(field, &models, k));
                // Frames sampled on the shared coordinates do not carry them.
                let coords = (k == 0).then(|| {
                    shared
                        .coords
                        .clone()
                        .unwrap_or_else(|| frame.virtual_coords.clone())
                });
                let (raster, img) = frame.images(field, &cal);
                // Unwritten, an image is encoded only to be read back.
                let encode = for_writing || k >= keep8;
                if encode {
                    let (png8, png16) = rayon::join(
                        || encode_fast(w, h, Pixels::Gray8(&img.gray8)),
                        || {
                            if for_writing {
                                encode_fast(w, h, Pixels::Gray16(&img.gray16))
                            } else {
                                Vec::new()
                            }
                        },
                    );
                    let item = (k, png8, png16);
                    let left = if inline {
                        Some(item)
                    } else {
                        put.send(item).err().map(|e| e.0)
                    };
                    if let Some((k, png8, png16)) = left {
                        spool.put(&names[k].0, &png8);
                        if for_writing {
                            spool.put(&names[k].1, &png16);
                        }
                    }
                }
                Rendered {
                    small: plan
                        .iter()
                        .any(|&(i, _)| i == k)
                        .then(|| preview::downscale(&img.gray8, w, h)),
                    stats: img.stats,
                    first: coords.map(|c| (img.gray16, raster, c)),
                    gray8: (k < keep8).then_some(img.gray8),
                }
            })
            .collect();
        drop(put);
        for writer in writers {
            let _ = writer.join();
        }
        rendered
    });
    let stats = worst_stats(&rendered.iter().map(|r| r.stats.clone()).collect::<Vec<_>>())
        .expect("a sequence has a frame");
    let preview = if for_writing {
        preview::encode(w, h, &plan, &|i| {
            rendered[i].small.clone().unwrap_or_default()
        })
    } else {
        Vec::new()
    };
    timings.emit = clock.elapsed().as_secs_f64();

    let clock = Instant::now();
    // An image neither held nor readable from the spool is rendered again.
    let again = |k: usize| shared.frame(field, &models, k).images(field, &cal).1.gray8;
    let images = Spooled {
        held: rendered.iter().map(|r| r.gray8.as_deref()).collect(),
        spool: &spool,
        names: names.iter().map(|n| n.0.as_str()).collect(),
        width: w,
        height: h,
        again: &again,
    };
    // Nothing to verify: nothing read (and no gradient figure, as before).
    let verification = if field.verifies.is_empty() {
        crate::verify::Verification::default()
    } else {
        verify_timed(
            program,
            field,
            &base,
            &Frames {
                specs: &specs,
                image_of: distinct.image_of.clone(),
                images: &images,
                cal: &cal,
            },
            tick,
            samples,
        )
    };
    drop(images);
    timings.verify = clock.elapsed().as_secs_f64();
    // Unwritten, what was spooled was only for reading back: the sequence holds
    // a spool that refuses to be written.
    let (spool, names) = if for_writing {
        (spool, names)
    } else {
        (Spool::refused(UNWRITTEN), Vec::new())
    };

    let mut rendered = rendered;
    let (gray16, raster, virtual_coords) = rendered[0].first.take().expect("the first image");
    let images = Images {
        gray8: rendered[0].gray8.take().expect("the first image"),
        gray16,
        calibration: cal.clone(),
        stats,
    };
    let mut warnings = frame_warnings;
    warnings.extend(stats_warnings(field, &images).into_iter().map(|mut d| {
        d.message.push_str(" (the worst frame of the sequence)");
        d
    }));
    warnings.extend(super::integration_warnings(field, &verification));
    let report = Report::new(
        field,
        images.stats.clone(),
        base.regions.iter().map(map_report).collect(),
        joints.clone(),
        &verification,
        warnings.iter().map(|d| d.message.clone()).collect(),
    );
    Ok(Built {
        name: field.name.clone(),
        model: base,
        raster,
        virtual_coords,
        images,
        joints,
        verification,
        report,
        warnings,
        timings,
        sequence: Some(Sequence {
            index: FramesIndex::new(field, tl, &specs, cal.white),
            specs,
            distinct,
            frames: Encoded { spool, names },
            preview,
        }),
    })
}

/// `stmc check` of a time-varying field: place and check every frame (no raster).
pub fn check_only(
    program: &Program,
    field: &Field,
    maps: &(dyn Fn(&str, sc::Progress) + Sync),
) -> Vec<Diagnostic> {
    let (base, field) = match place(program, field, maps) {
        Ok(x) => x,
        Err(e) => return e,
    };
    match check(program, &field, &base) {
        Ok(c) => c.warnings,
        Err(e) => e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::resolve::{SearchPath, resolve_bytes};
    use crate::source::Sources;

    /// A moving rally in a cycle (frames that repeat an image, a phase that holds
    /// one), robots with sensors (box means), a sampled block.
    const MOVING: &str = "use lenses
field f {
  frame 160 x 100 px
  pixel 20 um
  robot width 20 um, speed 40 um/s, sensor 40 um
  frames 2 per s for 14 s
  cycle {
    phase a for 4 s {
      rally at (-1 mm + 100 um/s * t, 0)
    }
    phase b for 2 s {
      rally at (1 mm, 0.3 mm)
    }
  }
  verify {
    robots 3 from (-1.2 mm, -0.2 mm) to (-1.2 mm, 0.2 mm) heading 0 deg for 20 s
    expect all visit (0, 0) within 500 um
  }
  verify sampled {
    robot at (1.2 mm, -0.5 mm) heading 90 deg for 15 s
    vary heading 10 deg
    samples 6
    expect at least 50 % visit (1 mm, 0.3 mm) within 200 um
  }
}
";

    fn built(near: &Path, held: usize) -> Built {
        built_for(Outputs::Spooled(near), held)
    }

    fn built_for(outputs: Outputs, held: usize) -> Built {
        let out = resolve_bytes(
            &mut Sources::new(),
            "moving.stm",
            None,
            MOVING.into(),
            &SearchPath::default(),
        );
        assert!(!out.has_errors(), "{:?}", out.diagnostics);
        let field = &out.program.fields[0];
        build_holding(
            &out.program,
            field,
            &|| {},
            &|_| {},
            &|_, _| {},
            outputs,
            held,
        )
        .unwrap_or_else(|e| panic!("{e:?}"))
    }

    /// A sequence built to be verified alone, holding all its images or
    /// reading all but the first back: the report and first image of the
    /// written build, byte for byte, and a sequence that refuses to be written.
    #[test]
    fn an_unwritten_sequence_verifies_as_a_written_one() {
        let near =
            std::env::temp_dir().join(format!("stmc-timed-unwritten-{}", std::process::id()));
        let all = built(&near, usize::MAX);
        for held in [usize::MAX, 0] {
            let b = built_for(Outputs::Unwritten, held);
            assert_eq!(b.report.to_json(), all.report.to_json(), "held {held}");
            assert_eq!(b.images.gray8, all.images.gray8);
            assert_eq!(b.images.gray16, all.images.gray16);
            let seq = b.sequence.as_ref().unwrap();
            assert!(seq.frames.is_empty() && seq.preview.is_empty());
            let e = seq.frames.spool.check().unwrap_err();
            assert_eq!(e.reason, UNWRITTEN);
            let out = near.join(format!("unwritten-{held}"));
            let field = resolve_bytes(
                &mut Sources::new(),
                "moving.stm",
                None,
                MOVING.into(),
                &SearchPath::default(),
            )
            .program
            .fields
            .remove(0);
            assert!(b.write_timed(&field, &out, false).0.is_err());
            assert!(!out.join("f.report.json").exists());
        }
        let _ = std::fs::remove_dir_all(&near);
    }

    /// Robots read the same images whether the render pass held them, the spool
    /// gave them back, or (the spool failed) they were rendered again: the same
    /// report, byte for byte.
    #[test]
    fn verifying_from_the_spool_changes_no_byte() {
        let near = std::env::temp_dir().join(format!("stmc-timed-held-{}", std::process::id()));
        let all = built(&near, usize::MAX);
        let seq = all.sequence.as_ref().unwrap();
        assert!(seq.frames.len() > 4, "{} images", seq.frames.len());
        assert!(
            seq.specs.len() > seq.frames.len(),
            "some frames share an image"
        );
        assert!(all.verification.robots.iter().all(|r| r.image.steps > 0));
        let spooled = built(&near, 0);
        assert!(
            spooled
                .sequence
                .as_ref()
                .unwrap()
                .frames
                .spool
                .check()
                .is_ok()
        );
        // A spool in a folder that cannot be made: nothing reads back.
        let failed = built(Path::new("/dev/null/stmc-no-folder"), 0);
        assert!(
            failed
                .sequence
                .as_ref()
                .unwrap()
                .frames
                .spool
                .check()
                .is_err()
        );
        for other in [&spooled, &failed] {
            assert_eq!(other.report.to_json(), all.report.to_json());
            assert_eq!(other.images.gray8, all.images.gray8);
        }
        let _ = std::fs::remove_dir_all(&near);
    }
}
