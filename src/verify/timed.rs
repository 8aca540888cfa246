//! Verification of a field that varies in time (`Field::timeline`): robots see
//! the analytic field at their own time, and on the image the frame the projector
//! shows then (piecewise constant in time), stopping at every switch.
//!
//! A robot's run is cut into pieces at every switch ([`pieces`]): on the analytic
//! field at phase changes and fade ends, on the image at every frame change. Each
//! piece is integrated from the state the last one ended in ([`runner`]); inside a
//! piece the field is either fixed (a phase where nothing varies: one snapshot
//! shared by every robot) or followed continuously in `t` ([`live`]). Image robots
//! run frame by frame in lockstep, a bounded number of frames' `ImageField`s held
//! at once, so thousands of frames never sit in memory together; every robot's
//! path depends on nothing but its own start and stream, whatever the threads.

mod frames;
mod images;
mod live;
mod pieces;
mod runner;

pub use frames::render_frames;
pub use images::{FrameImages, Frames, Held};
pub use live::{Snap, snapshot};
pub use pieces::{Piece, pieces, schedule};
pub use runner::Runner;

use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use crate::eval::fold::value_at;
use crate::place::FieldModel;
use crate::projector::Calibration;
use crate::resolve::program::{self as prog, Field, Placed, Program};
use crate::resolve::time::Timeline;

use super::image_field::ImageField;
use super::robot::Model;
use super::run::{self, RobotRun, robot_model};
use super::sample::{self, Drawn, Sample, SampleResult, Sampled};
use super::scene::Tracked;
use super::simulate::{Pose, SimOptions, Trajectory};
use super::tabulated::{self, Table, Tabulated};
use super::{ExpectResult, Verification, measure};

/// Images' `ImageField`s held at once (built again when needed later): at most
/// this many, and no more than [`FIELDS_HELD_BYTES`] of them ([`fields_held`]).
const FRAMES_HELD: usize = 8;

/// Bytes of held `ImageField`s: 8 a pixel, 32 with the sensors' prefix tables
/// (two fields of 1280 x 800, or eight without sensors).
const FIELDS_HELD_BYTES: usize = 96 << 20;

/// How many images' fields are held: at least two (the frame shown and the
/// next), at most [`FRAMES_HELD`].
fn fields_held(field: &Field) -> usize {
    let px = field.width_px as usize * field.height_px as usize;
    let per = if field.robot.sensor.is_some() { 32 } else { 8 };
    (FIELDS_HELD_BYTES / (per * px).max(1)).clamp(2, FRAMES_HELD)
}

/// Robots advanced through the frames together (their runs are held until the
/// last frame: this bounds that memory).
const LOCKSTEP: usize = 256;

/// The first chunk of a block's robots, shorter: its runs size the buffers of
/// the rest ([`run_room`]).
const FIRST_LOCKSTEP: usize = 32;

/// `jobs` in the chunks advanced together: [`FIRST_LOCKSTEP`], then [`LOCKSTEP`]
/// each. (Every robot's run depends on its own start alone: the cut changes no
/// number.)
fn lockstep_chunks<T>(jobs: &[T]) -> impl Iterator<Item = &[T]> {
    let (first, rest) = jobs.split_at(FIRST_LOCKSTEP.min(jobs.len()));
    std::iter::once(first)
        .filter(|c| !c.is_empty())
        .chain(rest.chunks(LOCKSTEP))
}

/// Room for the steps of the next image runs, from the accepted steps of the last
/// ones: the 90th percentile, plus the start and a few held points. Most runs
/// then never regrow their vectors (each regrowth copies all they hold); one
/// robot that took far more steps than the others does not make every next one
/// reserve as much.
fn run_room(steps: impl Iterator<Item = usize>) -> usize {
    let mut s: Vec<usize> = steps.collect();
    if s.is_empty() {
        return 1;
    }
    let k = (s.len() * 9 / 10).min(s.len() - 1);
    let (_, q, _) = s.select_nth_unstable(k);
    *q + 8
}

/// Run every verify block of a time-varying field. `base` is the field's model at
/// `t = 0` with its maps solved and `outside` set to white (`FieldModel::shown`
/// builds the other times on its maps).
pub fn verify_timed(
    program: &Program,
    field: &Field,
    base: &FieldModel,
    frames: &Frames,
    tick: &(dyn Fn() + Sync),
    sample: &(dyn Fn(bool) + Sync),
) -> Verification {
    let Some(tl) = field.timeline.as_ref() else {
        // A static field: verified as always, on its one image.
        if frames.images.count() == 0 {
            return unverified(field, "no image");
        }
        return super::verify_observed(
            program,
            field,
            base,
            &frames.images.gray8(0),
            frames.cal,
            tick,
            sample,
        );
    };
    if !frames.complete() {
        let why = format!(
            "{} frames naming {} images, of {}",
            frames.specs.len(),
            frames.image_of.len(),
            frames.images.count()
        );
        return unverified(field, &why);
    }
    let end = field
        .verifies
        .iter()
        .flat_map(|v| &v.groups)
        .map(|g| g.duration_s)
        .fold(0.0, f64::max);
    let analytic = match TimedField::new(program, field, base, end) {
        Ok(a) => a,
        Err(why) => return unverified(field, &why),
    };
    let tables = analytic.tables();
    let t = Timed::new(field, tl, &analytic, &tables, frames, end);
    let mut out = Verification::default();
    let pooled = gradient_frames(&frames.image_of);
    out.gradient = super::gradient::gradient_error_frames(
        field,
        pooled.len(),
        |i| {
            let k = pooled[i];
            let m = FieldModel::shown(program, &field.at(frames.specs[k].sample_s), base).ok()?;
            let gray8 = frames.images.gray8(frames.image_of[k]);
            Some((m, ImageField::new(field, &gray8, frames.cal)))
        },
        frames.cal,
    );
    for (b, v) in field.verifies.iter().enumerate() {
        let first = out.robots.len();
        let runs = t.run_block(v, first, tick);
        out.blocks.push(first..first + runs.len());
        if v.samples.is_some() {
            let each = |f: &SampleResult, i: Option<&SampleResult>| {
                sample(super::ticks::sample_ok(v, f, i));
            };
            let s = t.run_samples(v, b, first, &each);
            out.expectations
                .extend(super::judge_block(v, Some(&s), &runs, field));
            out.sampled.push(s);
        } else {
            out.expectations
                .extend(super::judge_block(v, None, &runs, field));
        }
        out.robots.extend(runs);
    }
    out
}

/// The frames the gradient figure pools: up to `gradient::MAX_FRAMES` of the
/// distinct images (frames sharing an image count once: `image_of`, each frame's
/// image), evenly spread from the first to the last.
fn gradient_frames(image_of: &[usize]) -> Vec<usize> {
    let mut distinct: Vec<usize> = Vec::new();
    for (k, i) in image_of.iter().enumerate() {
        if !distinct.iter().any(|&d| image_of[d] == *i) {
            distinct.push(k);
        }
    }
    let (n, most) = (distinct.len(), super::gradient::MAX_FRAMES);
    if n <= most {
        return distinct;
    }
    let mut picked: Vec<usize> = (0..most)
        .map(|i| distinct[i * (n - 1) / (most - 1)])
        .collect();
    picked.dedup();
    picked
}

/// Every expectation failed, saying why nothing could be simulated.
fn unverified(field: &Field, why: &str) -> Verification {
    Verification {
        expectations: field
            .verifies
            .iter()
            .flat_map(|v| &v.expects)
            .map(|e| ExpectResult {
                text: e.text.clone(),
                passed: false,
                detail: format!("not verified: {why}"),
                span: Some(e.span),
            })
            .collect(),
        ..Default::default()
    }
}

/// Images' fields, built when first needed (each from its 8-bit image, asked of
/// the sequence's `FrameImages` then and dropped), a few held.
struct FrameCache<'a> {
    field: &'a Field,
    frames: &'a Frames<'a>,
    held: Mutex<Vec<(usize, Arc<ImageField>)>>,
    /// How many fields `held` keeps ([`fields_held`]).
    most: usize,
}

impl FrameCache<'_> {
    /// The field of the image frame `k` shows.
    fn get(&self, k: usize) -> Arc<ImageField> {
        let image = self.frames.image_of[k];
        let mut held = self.held.lock().expect("frame cache");
        if let Some(i) = held.iter().position(|h| h.0 == image) {
            let h = held.remove(i);
            held.push(h.clone());
            return h.1;
        }
        let img = Arc::new(ImageField::new(
            self.field,
            &self.frames.images.gray8(image),
            self.frames.cal,
        ));
        held.push((image, img.clone()));
        if held.len() > self.most {
            held.remove(0);
        }
        img
    }
}

/// The analytic side of a time-varying field: its phases' snapshots and pieces.
pub struct TimedField<'a> {
    field: &'a Field,
    /// The field with every phase's placements too: feature lengths for steps.
    union: Field,
    /// One snapshot per phase (index `phase + 1`; 0: the field without phases).
    snaps: Vec<Snap<'a>>,
    pieces: Vec<Piece>,
    /// Fastest a moving part moves, µm/s (its centre, or its rim turning).
    motion_speed: f64,
    /// How often a robot stalled inside a varying piece looks whether the light
    /// is back: 16 times a frame (`frames N per s`), else 16 times a second.
    scan_s: f64,
}

impl<'a> TimedField<'a> {
    /// The field's snapshots on `base`'s maps, and its pieces over `[0, end_s)`.
    pub fn new(
        program: &'a Program,
        field: &'a Field,
        base: &'a FieldModel,
        end_s: f64,
    ) -> Result<TimedField<'a>, String> {
        let Some(tl) = field.timeline.as_ref() else {
            return Err("the field does not vary in time".into());
        };
        let err = |e: Vec<crate::diagnostic::Diagnostic>| {
            e.first()
                .map_or("the field could not be placed".into(), |d| {
                    d.message.clone()
                })
        };
        let mut snaps = vec![Snap::new(program, field, None, 0.0, base).map_err(err)?];
        for (k, p) in tl.phases.iter().enumerate() {
            snaps.push(Snap::new(program, field, Some(k), p.start_s, base).map_err(err)?);
        }
        let mut union = Field {
            verifies: Vec::new(),
            timeline: None,
            ..field.clone()
        };
        union
            .placements
            .extend(tl.phases.iter().flat_map(|p| p.placements.iter().cloned()));
        let motion_speed = union
            .placements
            .iter()
            .filter(|p| !p.motion.is_static())
            .map(|p| motion_speed(p, end_s.max(1e-9)))
            .fold(0.0, f64::max);
        Ok(TimedField {
            field,
            union,
            snaps,
            pieces: pieces(tl, end_s),
            motion_speed,
            scan_s: 1.0 / (16.0 * tl.frames_per_s.filter(|&r| r > 0.0).unwrap_or(1.0)),
        })
    }

    fn snap(&self, phase: Option<usize>) -> &Snap<'a> {
        &self.snaps[phase.map_or(0, |k| k + 1)]
    }

    /// Where the static path would read its regions through a table
    /// ([`tabulated::wanted`]: enough robots), one per fixed snapshot with regions
    /// (indexed as the snapshots), built lazily as robots reach it; a snapshot that
    /// varies inside is read on its maps, exactly.
    pub fn tables(&self) -> Vec<Option<Table<'_>>> {
        let wanted = tabulated::wanted(self.field);
        self.snaps
            .iter()
            .map(|s| {
                (wanted && !s.varies() && !s.model.regions.is_empty()).then(|| {
                    Table::for_robots(
                        &s.model,
                        self.field.pixel_grid(),
                        tabulated::robots(self.field),
                    )
                })
            })
            .collect()
    }

    /// The options of a block's robots: as for a static field (features of every
    /// phase), with steps short enough that no moving part sweeps across a robot
    /// unseen in uniform light.
    pub fn options(&self, v: &prog::Verify, duration: f64) -> SimOptions {
        let mut o = run::options(&self.union, v, duration);
        if self.motion_speed > 0.0 {
            let l = run::lens_length(&self.union);
            let speed = self.field.robot.speed_um_per_s.max(1e-300);
            o.ode.max_step = 0.25 * l / (speed + self.motion_speed);
        }
        o
    }

    /// One robot on the analytic field, piece by piece (up to the `end_s` given to
    /// [`TimedField::new`]).
    pub fn simulate(&self, robot: &Model, start: Pose, opts: &SimOptions) -> Trajectory {
        self.simulate_with(&[], robot, start, opts)
    }

    /// [`TimedField::simulate`], reading a fixed snapshot's regions through its
    /// table where `tables` (from [`TimedField::tables`]) has one.
    pub fn simulate_with(
        &self,
        tables: &[Option<Table<'_>>],
        robot: &Model,
        start: Pose,
        opts: &SimOptions,
    ) -> Trajectory {
        let mut r = Runner::new(start, opts);
        for p in &self.pieces {
            if r.done() || p.start_s >= opts.t_max {
                break;
            }
            let own = self.snap(p.phase);
            let from = p
                .fading_from
                .map(|(ph, start, fade)| (self.snap(ph), start, fade));
            let table = tables
                .get(p.phase.map_or(0, |k| k + 1))
                .and_then(Option::as_ref);
            if from.is_none() && !own.varies() {
                match table {
                    Some(t) => r.advance(&Tabulated::new(t, &own.model), robot, opts, p.end_s),
                    None => r.advance(&Tracked::new(&own.model), robot, opts, p.end_s),
                }
            } else {
                let live = live::Live::new(own, from, r.t);
                r.advance_watching(&live, robot, opts, p.end_s, Some(self.scan_s));
            }
        }
        r.finish(opts)
    }
}

/// Everything the robots of a time-varying field share.
struct Timed<'a> {
    field: &'a Field,
    analytic: &'a TimedField<'a>,
    tables: &'a [Option<Table<'a>>],
    cal: &'a Calibration,
    schedule: Vec<(f64, f64, usize)>,
    cache: FrameCache<'a>,
}

impl<'a> Timed<'a> {
    fn new(
        field: &'a Field,
        tl: &'a Timeline,
        analytic: &'a TimedField<'a>,
        tables: &'a [Option<Table<'a>>],
        frames: &'a Frames<'a>,
        end: f64,
    ) -> Timed<'a> {
        Timed {
            field,
            analytic,
            tables,
            cal: frames.cal,
            schedule: schedule(tl, frames.specs, end),
            cache: FrameCache {
                field,
                frames,
                held: Mutex::new(Vec::new()),
                most: fields_held(field),
            },
        }
    }

    fn options(&self, v: &prog::Verify, duration: f64) -> SimOptions {
        self.analytic.options(v, duration)
    }

    fn run_field(&self, robot: &Model, start: Pose, opts: &SimOptions) -> Trajectory {
        self.analytic.simulate_with(self.tables, robot, start, opts)
    }

    /// Robots on the image: all of `jobs` through each frame in turn.
    fn run_images(&self, jobs: &mut [(Runner, Model, SimOptions)]) {
        for &(_, b, k) in &self.schedule {
            if !jobs
                .iter()
                .any(|(r, _, o)| !r.done() && r.t < b && r.t < o.t_max)
            {
                if jobs.iter().all(|(r, _, o)| r.done() || r.t >= o.t_max) {
                    break;
                }
                continue;
            }
            let img = self.cache.get(k);
            // On the image itself, not `dyn Scene`: its lookups inline into the run.
            let img: &ImageField = &img;
            jobs.par_iter_mut().for_each(|(r, m, o)| {
                if !r.done() && r.t < b {
                    r.advance(img, m, o, b);
                }
            });
        }
    }

    fn run_block(
        &self,
        v: &prog::Verify,
        first_id: usize,
        tick: &(dyn Fn() + Sync),
    ) -> Vec<RobotRun> {
        let robot = robot_model(self.field, self.cal, v.model);
        let jobs = sample::starts(v);
        let queries = run::queries(self.field, v);
        let cell = self.field.pixel_um;
        let mut out = Vec::with_capacity(jobs.len());
        // Room for each image run's steps, from the robots before it (none for the
        // first few, a short first chunk: `lockstep_chunks`).
        let mut room = 1;
        let mut done = 0;
        for chunk in lockstep_chunks(&jobs) {
            let fields: Vec<Trajectory> = chunk
                .par_iter()
                .map(|&(start, duration)| {
                    let o = self.options(v, duration);
                    let mut t = self.run_field(&robot, start, &o);
                    measure::measure_visits(&mut t, &queries);
                    measure::compact(&mut t, start, &queries, cell);
                    t
                })
                .collect();
            let mut imgs: Vec<(Runner, Model, SimOptions)> = chunk
                .iter()
                .map(|&(start, duration)| {
                    let o = run::image_options(self.field, &robot, &self.options(v, duration));
                    (Runner::with_capacity(start, &o, room), robot, o)
                })
                .collect();
            self.run_images(&mut imgs);
            // Finished and measured in parallel: judging then only reads.
            let images: Vec<Trajectory> = imgs
                .into_par_iter()
                .zip(chunk)
                .map(|((r, _, o), &(start, _))| {
                    let mut image = r.finish(&o);
                    measure::measure_visits(&mut image, &queries);
                    measure::compact(&mut image, start, &queries, cell);
                    image
                })
                .collect();
            room = run_room(images.iter().map(|t| t.steps));
            for (i, ((f, image), &(start, duration))) in
                fields.into_iter().zip(images).zip(chunk).enumerate()
            {
                tick();
                out.push(RobotRun {
                    id: first_id + done + i,
                    start,
                    duration_s: duration,
                    field: f,
                    image,
                });
            }
            done += chunk.len();
        }
        out
    }

    fn run_samples(
        &self,
        v: &prog::Verify,
        block: usize,
        first_id: usize,
        tick: &(dyn Fn(&SampleResult, Option<&SampleResult>) + Sync),
    ) -> Sampled {
        let nominal = robot_model(self.field, self.cal, v.model);
        let starts = sample::starts(v);
        let on_image = sample::on_image(v);
        let queries = run::queries(self.field, v);
        let cell = self.field.pixel_um;
        let mut out = Sampled {
            block,
            per_start: v.samples.unwrap_or(0),
            on_image,
            ..Default::default()
        };
        let collide = sample::collides(v);
        // Room for the image runs' steps, from the chunk before (`run_room`).
        let mut room = 1;
        for group in sample::groups(v, starts.len()) {
            let first = out.samples.len();
            let mut set = Vec::new();
            for chunk in group.chunks(LOCKSTEP) {
                let drawn: Vec<(Model, Pose, SimOptions)> = chunk
                    .iter()
                    .map(|&(i, j)| {
                        sample::draw(self.field, v, &nominal, &starts, i, j, &|d| {
                            self.options(v, d)
                        })
                    })
                    .collect();
                let fields: Vec<Trajectory> = drawn
                    .par_iter()
                    .map(|(robot, start, o)| {
                        let mut t = self.run_field(robot, *start, o);
                        measure::compact(&mut t, *start, &queries, cell);
                        t
                    })
                    .collect();
                let mut imgs: Vec<(Runner, Model, SimOptions)> = if on_image {
                    drawn
                        .iter()
                        .map(|(robot, start, o)| {
                            let o = run::image_options(self.field, robot, o);
                            (Runner::with_capacity(*start, &o, room), *robot, o)
                        })
                        .collect()
                } else {
                    Vec::new()
                };
                self.run_images(&mut imgs);
                // Finished, compacted and judged in parallel, as the static samples
                // are (`sample::run_samples_observed`); kept in the chunk's order.
                let imgs: Vec<Option<(Runner, Model, SimOptions)>> = if on_image {
                    imgs.into_iter().map(Some).collect()
                } else {
                    chunk.iter().map(|_| None).collect()
                };
                let judged: Vec<_> = fields
                    .into_par_iter()
                    .zip(imgs)
                    .zip(&drawn)
                    .zip(chunk)
                    .map(|(((f, img), (_, start, _)), &(i, j))| {
                        let image = img.map(|(r, _, o)| {
                            let mut t = r.finish(&o);
                            measure::compact(&mut t, *start, &queries, cell);
                            t
                        });
                        let steps = image.as_ref().map(|t| t.steps);
                        let fr = sample::judge_one(self.field, v, *start, &f);
                        let ir = image
                            .as_ref()
                            .map(|t| sample::judge_one(self.field, v, *start, t));
                        tick(&fr, ir.as_ref());
                        let tracks = collide
                            .then(|| sample::sample_tracks(self.field, v, &f, image.as_ref()));
                        let id = first_id + i;
                        let kept = (j < sample::DRAWN_PER_START).then(|| Drawn {
                            robot: id,
                            field: sample::slim(f),
                            image: image.map(sample::slim),
                        });
                        let s = Sample {
                            robot: id,
                            index: j,
                            field: fr,
                            image: ir,
                        };
                        (s, kept, tracks, steps)
                    })
                    .collect();
                if on_image {
                    room = run_room(judged.iter().filter_map(|x| x.3));
                }
                for (s, kept, tracks, _) in judged {
                    out.samples.push(s);
                    out.drawn.extend(kept);
                    set.extend(tracks);
                }
            }
            if collide {
                sample::judge_set(v, &mut out.samples[first..], &set);
            }
        }
        sample::in_order(&mut out);
        out
    }
}

/// The fastest a moving placement's centre moves (or its rim turns), µm/s,
/// estimated from its motion at 1024 times over `[0, end]` (in whole-frame µm).
fn motion_speed(p: &Placed, end: f64) -> f64 {
    let n = 1024;
    let reach = match p.footprint {
        prog::Footprint::Disk(c) | prog::Footprint::Band(c) => c * p.size,
        prog::Footprint::Whole => p.size,
    };
    let at = |t: f64| {
        let c = p
            .motion
            .centre
            .as_ref()
            .map_or(p.centre, |[x, y]| [value_at(x, t), value_at(y, t)]);
        let r = p
            .motion
            .rotation
            .as_ref()
            .map_or(p.rotation, |r| value_at(r, t));
        (c, r)
    };
    let mut fastest: f64 = 0.0;
    let (mut c0, mut r0) = at(0.0);
    for k in 1..=n {
        let t = end * k as f64 / n as f64;
        let (c, r) = at(t);
        let dt = end / n as f64;
        let v = (c[0] - c0[0]).hypot(c[1] - c0[1]) / dt + (r - r0).abs() * reach / dt;
        if v.is_finite() {
            fastest = fastest.max(v);
        }
        (c0, r0) = (c, r);
    }
    fastest
}
