//! One `field` through the back half of the pipeline: place → check → emit → verify →
//! report ([`build_field`]), or only place → check ([`check_field`], for `stmc check`).
//! Everything is computed in memory first; files are written only when it all worked.

pub mod files;
pub mod timed;
pub mod volume;

use std::borrow::Cow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::check::adjacency::{self, Joint};
use crate::diagnostic::{Code, Diagnostic};
use crate::emit::{Images, Raster, calibrate};
use crate::place::FieldModel;
use crate::png::{Pixels, encode};
use crate::report::{Report, markdown};
use crate::resolve::program::{Field, Program};
use crate::source::Span;
use crate::verify::{self, Verification};

/// A built field, ready to write.
pub struct Built {
    pub name: String,
    pub model: FieldModel,
    pub raster: Raster,
    /// Each region's virtual coordinates per pixel (`None` outside it).
    pub virtual_coords: Vec<Vec<Option<num_complex::Complex64>>>,
    pub images: Images,
    pub joints: Vec<Joint>,
    pub verification: Verification,
    pub report: Report,
    /// Warnings worth showing with the program's text.
    pub warnings: Vec<Diagnostic>,
    /// Wall-clock time per stage: never part of a report, which must be the same
    /// bytes on every run (`--timings` prints these).
    pub timings: Timings,
    /// A field that varies in time: its frames (then `raster` and `images` are the
    /// first frame's, with the sequence's calibration and the worst frame's stats).
    pub sequence: Option<timed::Sequence>,
}

/// Seconds spent in each stage of one field's build.
#[derive(Clone, Debug, Default)]
pub struct Timings {
    /// Composing the field, including each region's parameter problem.
    pub place: f64,
    /// Each region's parameter problem, by name.
    pub maps: Vec<(String, f64)>,
    pub check: f64,
    /// Sampling pixel centres and quantising.
    pub emit: f64,
    pub verify: f64,
}

impl Timings {
    /// One line for stderr.
    pub fn line(&self, field: &str) -> String {
        let ms = |s: f64| format!("{:.1} ms", s * 1e3);
        let mut out = format!("timings {field}: place {} (", ms(self.place));
        let maps: Vec<String> = self
            .maps
            .iter()
            .map(|(n, s)| format!("map {n} {}", ms(*s)))
            .collect();
        out.push_str(&maps.join(", "));
        out.push_str(&format!(
            "), check {}, emit {}, verify {}",
            ms(self.check),
            ms(self.emit),
            ms(self.verify)
        ));
        out.replace(" ()", "")
    }

    /// [`Timings::line`] with the output stages after it.
    pub fn line_with(&self, field: &str, out: &OutputTimings) -> String {
        let ms = |s: f64| format!("{:.1} ms", s * 1e3);
        format!(
            "{}, picture {}, encode {}, write {}",
            self.line(field),
            ms(out.picture),
            ms(out.encode),
            ms(out.write)
        )
    }
}

/// Seconds spent producing the outputs: drawing `NAME.paths.png`, encoding the
/// rest, writing them (with `--emit map`, also encoding the maps).
#[derive(Clone, Debug, Default)]
pub struct OutputTimings {
    pub picture: f64,
    pub encode: f64,
    pub write: f64,
}

/// The front of the back half, without emitting or simulating: place the field
/// (solving each region's conformal map), then check it (rims meet the background
/// and each other, lenses do not overlap, robots and targets lie inside regions).
/// Returns the errors that would stop [`build_field`]; when it would go on, the
/// warnings of the check stage that the build reports (lenses the frame cuts,
/// [`crate::check::frame::partly_outside`]). This is what `stmc check` runs for
/// each field.
pub fn check_field(program: &Program, field: &Field) -> Vec<Diagnostic> {
    check_field_observed(program, field, &|_, _| {})
}

/// [`check_field`], with map-solve progress as in [`build_field_observed`].
pub fn check_field_observed(
    program: &Program,
    field: &Field,
    maps: &(dyn Fn(&str, sc::Progress) + Sync),
) -> Vec<Diagnostic> {
    if let Some(d) = cost_check(field) {
        return vec![d];
    }
    if field.timeline.is_some() {
        return timed::check_only(program, field, maps);
    }
    match place_and_check(program, field, &mut Timings::default(), maps) {
        // The check stage's warnings, as `build` reports them with its image.
        Ok((_, _, field)) => crate::check::frame::partly_outside(&field),
        Err(errors) => errors,
    }
}

/// Place and check one field, timing both; with the field whose virtual `arrive`
/// targets are carried into the frame (`place::targets`), which the later stages use.
fn place_and_check<'a>(
    program: &Program,
    field: &'a Field,
    timings: &mut Timings,
    maps: &(dyn Fn(&str, sc::Progress) + Sync),
) -> Result<(FieldModel, Vec<Joint>, Cow<'a, Field>), Vec<Diagnostic>> {
    let clock = Instant::now();
    let model = FieldModel::observed(program, field, maps)?;
    let field = crate::place::targets::mapped(field, &model);
    timings.place = clock.elapsed().as_secs_f64();
    timings.maps = model
        .regions
        .iter()
        .map(|r| (r.name.clone(), r.map.accuracy().solve_seconds))
        .collect();
    let clock = Instant::now();
    let (joints, mut errors) = adjacency::check(&field, &model);
    errors.extend(crate::check::regions::check(&field, &model));
    timings.check = clock.elapsed().as_secs_f64();
    if errors.is_empty() {
        Ok((model, joints, field))
    } else {
        Err(errors)
    }
}

/// Build one field. `Err` holds the errors that stop it (e.g. a rim mismatch).
/// `tick` is called once per simulated robot.
pub fn build_field(
    program: &Program,
    field: &Field,
    tick: &(dyn Fn() + Sync),
) -> Result<Built, Vec<Diagnostic>> {
    build_field_observed(program, field, tick, &|_| tick(), &|_, _| {})
}

/// [`build_field_observed`], with a sequence's encoded frames spooled in the
/// folder `out` as they are made (`files::Spool`): where its outputs will be
/// written, so staging them there moves no bytes. [`build_field_observed`]
/// spools in the system's temporary folder.
pub fn build_field_beside(
    program: &Program,
    field: &Field,
    tick: &(dyn Fn() + Sync),
    samples: &(dyn Fn(bool) + Sync),
    maps: &(dyn Fn(&str, sc::Progress) + Sync),
    out: &Path,
) -> Result<Built, Vec<Diagnostic>> {
    build_field_as(
        program,
        field,
        (tick, samples, maps),
        timed::Outputs::Spooled(out),
    )
}

/// [`build_field_observed`] for a caller that writes none of a sequence's
/// frames (`stmc test`): they are not encoded and no preview is made
/// (`timed::Outputs::Unwritten`), the same verification and report; writing
/// such a sequence fails. A static field builds as by [`build_field_observed`].
pub fn build_field_unwritten(
    program: &Program,
    field: &Field,
    tick: &(dyn Fn() + Sync),
    samples: &(dyn Fn(bool) + Sync),
    maps: &(dyn Fn(&str, sc::Progress) + Sync),
) -> Result<Built, Vec<Diagnostic>> {
    build_field_as(
        program,
        field,
        (tick, samples, maps),
        timed::Outputs::Unwritten,
    )
}

/// [`build_field`], with `tick` once per nominal robot, `samples` once per sample
/// (with whether it met its block's expectations, `verify::ticks::sample_ok`), and
/// `maps` told (region name, report) how each region's conformal map solve goes,
/// for progress on long parameter problems.
pub fn build_field_observed(
    program: &Program,
    field: &Field,
    tick: &(dyn Fn() + Sync),
    samples: &(dyn Fn(bool) + Sync),
    maps: &(dyn Fn(&str, sc::Progress) + Sync),
) -> Result<Built, Vec<Diagnostic>> {
    let tmp = std::env::temp_dir();
    build_field_as(
        program,
        field,
        (tick, samples, maps),
        timed::Outputs::Spooled(&tmp),
    )
}

/// What a build tells its caller as it goes: robots, samples, map solves.
type Observers<'a> = (
    &'a (dyn Fn() + Sync),
    &'a (dyn Fn(bool) + Sync),
    &'a (dyn Fn(&str, sc::Progress) + Sync),
);

/// One field; a sequence's frames made as `outputs` says (a static field has
/// none).
fn build_field_as(
    program: &Program,
    field: &Field,
    (tick, samples, maps): Observers,
    outputs: timed::Outputs,
) -> Result<Built, Vec<Diagnostic>> {
    if let Some(d) = cost_check(field) {
        return Err(vec![d]);
    }
    if field.timeline.is_some() {
        return timed::build(program, field, tick, samples, maps, outputs);
    }
    let mut timings = Timings::default();
    let (mut model, joints, field) = place_and_check(program, field, &mut timings, maps)?;
    let field: &Field = &field;
    let clock = Instant::now();
    let (mut raster, inside, virtual_coords) = crate::emit::raster::sample_model(field, &model);
    let cal = calibrate(
        &field.projector,
        &Raster {
            values: raster
                .values
                .iter()
                .zip(&inside)
                .map(|(&v, &i)| if i { v } else { f64::NAN })
                .collect(),
            ..raster.clone()
        },
    );
    // Outside every region the projector shows white: walls that robots turn away from.
    for (v, &i) in raster.values.iter_mut().zip(&inside) {
        if !i {
            *v = cal.white;
        }
    }
    model.outside = cal.white;
    let images = Images::new(&raster, &inside, cal, field.projector.dither);
    let warnings = image_warnings(field, &images);
    timings.emit = clock.elapsed().as_secs_f64();
    let clock = Instant::now();
    let verification = verify::verify_observed(
        program,
        field,
        &model,
        &images.gray8,
        &images.calibration,
        tick,
        samples,
    );
    timings.verify = clock.elapsed().as_secs_f64();
    let mut warnings = warnings;
    warnings.extend(integration_warnings(field, &verification));
    warnings.extend(law_warnings(field.span, "field", &verification.laws));
    let report = Report::new(
        field,
        images.stats.clone(),
        model.regions.iter().map(map_report).collect(),
        joints.clone(),
        &verification,
        warnings.iter().map(|d| d.message.clone()).collect(),
    );
    Ok(Built {
        name: field.name.clone(),
        model,
        raster,
        virtual_coords,
        images,
        joints,
        verification,
        report,
        warnings,
        timings,
        sequence: None,
    })
}

/// Refuse up front a field whose robots would cost out of proportion.
fn cost_check(field: &Field) -> Option<Diagnostic> {
    let c = verify::run::cost(field);
    if c.within_budget() {
        return None;
    }
    let span = field
        .verifies
        .iter()
        .flat_map(|v| &v.groups)
        .max_by(|a, b| {
            (a.starts.len() as f64 * a.duration_s)
                .total_cmp(&(b.starts.len() as f64 * b.duration_s))
        })
        .map_or(field.span, |g| g.span);
    let sampled = field.verifies.iter().any(|v| v.samples.is_some());
    Some(cost_diagnostic(&c, "field", &field.name, span, sampled))
}

/// `stm::verify::cost` for the robots of `kind` (`field` or `volume`) `name`,
/// `span` its most costly robots.
pub(crate) fn cost_diagnostic(
    c: &verify::run::Cost,
    kind: &str,
    name: &str,
    span: Span,
    sampled: bool,
) -> Diagnostic {
    Diagnostic::error(
        Code::VerifyTooCostly,
        format!(
            "simulating the {} robots of {kind} `{name}` would take about {:.1e} integration steps (~{:.0} min of CPU) and {:.0} MB of memory",
            c.robots,
            c.steps,
            c.cpu_seconds() / 60.0,
            c.bytes / 1e6
        ),
    )
    .label(span, "the most costly robots")
    .help(if sampled {
        format!(
            "the budget is {:.0e} steps and {:.0} MB per {kind}, samples included: draw fewer samples, start fewer robots or give them less time (`for T`); a large sweep can be split over jobs with `stmc test --partition K/N`",
            verify::run::STEP_BUDGET,
            verify::run::MEMORY_BUDGET / 1e6,
        )
    } else {
        format!(
            "the budget is {:.0e} steps and {:.0} MB per {kind}: start fewer robots or give them less time (`for T`)",
            verify::run::STEP_BUDGET,
            verify::run::MEMORY_BUDGET / 1e6
        )
    })
}

/// Stated laws the simulated robots break (`stm::law::broken`): the law or the
/// design is wrong, or the robot model departs from the law's ideal robot.
pub(crate) fn law_warnings(span: Span, what: &str, laws: &[verify::Law]) -> Vec<Diagnostic> {
    verify::laws::broken(laws)
        .into_iter()
        .map(|b| {
            Diagnostic::warning(
                Code::LawBroken,
                format!(
                    "robots break the law `{}`: {} of {} rows off by more than {} % (up to {})",
                    b.law,
                    b.off,
                    b.rows,
                    verify::laws::BROKEN * 100.0,
                    if b.worst.is_nan() {
                        "not a number".into()
                    } else {
                        format!("{:.1} %", b.worst * 100.0)
                    }
                ),
            )
            .label(span, format!("the laws table of this {what}"))
            .help("the table compares robots on the analytic field with the metric's `law`; if the law is right, the design or the robot departs from it (finite-width robots differ from a law of rays as (width / R)^2: `model geodesic` tests the law itself)")
        })
        .collect()
}

/// A warning for each robot whose integration failed, naming it.
fn integration_warnings(field: &Field, v: &Verification) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for r in &v.robots {
        for on in [verify::On::Field, verify::On::Image] {
            let t = r.on(on);
            if let Some(why) = verify::run::failure_reason(t.outcome) {
                let span = field
                    .verifies
                    .iter()
                    .flat_map(|v| &v.groups)
                    .map(|g| g.span)
                    .nth(group_of(field, r.id))
                    .unwrap_or(field.span);
                out.push(
                    Diagnostic::warning(
                        Code::IntegrationFailed,
                        format!(
                            "robot {} on the {}: integration failed at t = {:.6} s of {} s: {why}",
                            r.id,
                            on.name(),
                            t.t_end,
                            r.duration_s
                        ),
                    )
                    .label(span, "this robot")
                    .help("its outcome is `integrator_failed` and every expectation judged on it fails; a shorter time limit (`for T`) may help"),
                );
            }
        }
    }
    out
}

/// Index of the robot statement (over all verify blocks) that started robot `id`.
fn group_of(field: &Field, id: usize) -> usize {
    let mut n = 0;
    for (k, g) in field.verifies.iter().flat_map(|v| &v.groups).enumerate() {
        n += g.starts.len();
        if id < n {
            return k;
        }
    }
    0
}

fn map_report(r: &crate::place::RegionModel) -> crate::report::MapReport {
    let a = r.map.accuracy();
    crate::report::MapReport {
        region: r.name.clone(),
        kind: r.map.kind().name().into(),
        vertices: r.polygon.len(),
        side_residual: a.side_residual,
        boundary_error: a.boundary_error,
        accuracy: a.side_residual.max(a.boundary_error),
        min_prevertex_spacing: a.min_spacing,
        derivative_span: a.derivative_span,
    }
}

/// What the projector cannot show, as warnings on the field; and lenses or regions
/// that the frame cuts (`check::frame::partly_outside`).
fn image_warnings(field: &Field, img: &Images) -> Vec<Diagnostic> {
    let mut out = crate::check::frame::partly_outside(field);
    out.extend(stats_warnings(field, img));
    out
}

/// What the projector cannot show of an image, as warnings on the field.
fn stats_warnings(field: &Field, img: &Images) -> Vec<Diagnostic> {
    use crate::units::{percent, show};
    let s = &img.stats;
    let mut out = Vec::new();
    if s.invalid_fraction > 0.0 {
        out.push(
            Diagnostic::warning(Code::InvalidIndex, format!("the index is not positive over {} of the frame", percent(s.invalid_fraction)))
                .label(field.span, "shown black there")
                .help("a metric's index must stay positive wherever it applies: shrink its scale or limit it with `within`"),
        );
    }
    if s.clipped_fraction > 0.0 {
        out.push(
            Diagnostic::warning(
                Code::Clipped,
                format!(
                    "{} of the frame is brighter than white and clips",
                    percent(s.clipped_fraction)
                ),
            )
            .label(field.span, format!("white is intensity {}", show(s.white)))
            .help("robots there move slower and turn less than the design says"),
        );
    }
    if let Some(f) = s.flatfield_clipped_fraction.filter(|&f| f > 0.0) {
        let min = img
            .calibration
            .flat
            .as_ref()
            .map_or(1.0, |v| v.iter().copied().fold(f64::INFINITY, f64::min));
        out.push(
            Diagnostic::warning(
                Code::FlatfieldClipped,
                format!(
                    "{} of the frame asks more light than the flat field lets through and clips",
                    percent(f)
                ),
            )
            .label(field.span, format!("the flat field falls to {} of its maximum", percent(min)))
            .help(format!(
                "gray 255 there delivers less than the design; `projector white {}` (the brightest design intensity over the dimmest flat field) makes all of it deliverable, with robots that much slower",
                show(s.max / min)
            )),
        );
    }
    if s.below_floor_fraction > 0.0 {
        out.push(
            Diagnostic::warning(Code::BelowFloor, format!("{} of the frame is darker than the projector floor", percent(s.below_floor_fraction)))
                .label(field.span, format!("floor {} of white", show(img.calibration.response.floor())))
                .help("the projector shows these pixels at its floor; the design needs more contrast than it has"),
        );
    }
    if s.dark_fraction > 0.0 {
        out.push(
            Diagnostic::warning(Code::TooDark, format!("{} of the frame is lit but dimmer than one 8-bit gray level", percent(s.dark_fraction)))
                .label(field.span, "gray 0 there")
                .help("robots stall where the image is black; the design needs more than 8 bits of contrast"),
        );
    }
    out
}

impl Built {
    /// Output paths of a static field, in the order written (a field that varies
    /// in time writes its own set: `Built::write_with`).
    pub fn paths(&self, dir: &Path) -> [PathBuf; 5] {
        ["png", "16.png", "report.json", "report.md", "paths.png"]
            .map(|ext| dir.join(format!("{}.{ext}", self.name)))
    }

    /// All outputs, encoded, in the order of [`Built::paths`].
    /// `NAME.paths.png`: the robots and the drawn samples over the (first) image.
    fn paths_picture(&self, field: &Field) -> Vec<u8> {
        crate::report::paths::picture_sampled(
            field,
            &self.images.gray8,
            &self.verification.robots,
            &self
                .verification
                .sampled
                .iter()
                .flat_map(|s| &s.drawn)
                .map(|d| &d.field)
                .collect::<Vec<_>>(),
        )
    }

    pub fn encode(&self, field: &Field) -> [Vec<u8>; 5] {
        self.encode_timed(field).0
    }

    /// [`Built::encode`], with the time drawing the paths picture took and the
    /// time the rest took.
    pub fn encode_timed(&self, field: &Field) -> ([Vec<u8>; 5], OutputTimings) {
        let (w, h) = (self.raster.width, self.raster.height);
        let clock = Instant::now();
        let picture = self.paths_picture(field);
        let picture_s = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let rest = [
            encode(w, h, Pixels::Gray8(&self.images.gray8)),
            encode(w, h, Pixels::Gray16(&self.images.gray16)),
            self.report.to_json().into_bytes(),
            markdown::render(&self.report).into_bytes(),
        ];
        let encode_s = clock.elapsed().as_secs_f64();
        let [g8, g16, json, md] = rest;
        (
            [g8, g16, json, md, picture],
            OutputTimings {
                picture: picture_s,
                encode: encode_s,
                write: 0.0,
            },
        )
    }

    /// The five outputs as one set (no maps): see [`Built::write_with`].
    pub fn write(&self, field: &Field, dir: &Path) -> Result<Vec<PathBuf>, files::WriteError> {
        self.write_with(field, dir, false)
    }

    /// Encode everything (with `maps`, also each region's map, see
    /// [`Built::encode_maps`]), then write it all as one set: every file or none.
    pub fn write_with(
        &self,
        field: &Field,
        dir: &Path,
        maps: bool,
    ) -> Result<Vec<PathBuf>, files::WriteError> {
        self.write_timed(field, dir, maps).0
    }

    /// [`Built::write_with`], with what each part took (`--timings`).
    pub fn write_timed(
        &self,
        field: &Field,
        dir: &Path,
        maps: bool,
    ) -> (Result<Vec<PathBuf>, files::WriteError>, OutputTimings) {
        if let Some(seq) = &self.sequence {
            return self.write_sequence(field, seq, dir, maps);
        }
        let (files, mut timings) = self.encode_timed(field);
        let mut set: Vec<(String, Vec<u8>)> = self
            .paths(Path::new(""))
            .into_iter()
            .map(|p| p.to_string_lossy().into_owned())
            .zip(files)
            .collect();
        let clock = Instant::now();
        if maps {
            set.extend(self.encode_maps());
        }
        let name = &self.name;
        let stale = [".frames", ".frames.json", ".apng"].map(|e| format!("{name}{e}"));
        let written = files::write_set(dir, &set)
            .and_then(|w| files::remove_replaced(dir, &stale).map(|()| w));
        timings.write = clock.elapsed().as_secs_f64();
        (written, timings)
    }

    /// A time-varying field's outputs as one set: `NAME.frames/` (each frame's
    /// 8-bit and 16-bit PNG), `NAME.frames.json`, `NAME.apng`, and the report and
    /// paths picture as for a static field (on the first frame). No `NAME.png`:
    /// a sequence has no one image to stand for it.
    fn write_sequence(
        &self,
        field: &Field,
        seq: &timed::Sequence,
        dir: &Path,
        maps: bool,
    ) -> (Result<Vec<PathBuf>, files::WriteError>, OutputTimings) {
        let clock = Instant::now();
        let picture = self.paths_picture(field);
        let picture_s = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let name = &self.name;
        let mut set: Vec<(String, Vec<u8>)> = vec![
            (
                format!("{name}.frames.json"),
                seq.index.to_json().into_bytes(),
            ),
            (format!("{name}.apng"), seq.preview.clone()),
            (
                format!("{name}.report.json"),
                self.report.to_json().into_bytes(),
            ),
            (
                format!("{name}.report.md"),
                markdown::render(&self.report).into_bytes(),
            ),
            (format!("{name}.paths.png"), picture),
        ];
        if maps {
            set.extend(self.encode_maps());
        }
        let spool = &seq.frames.spool;
        if let Err(e) = spool.check() {
            return (Err(e), OutputTimings::default());
        }
        let mut frames: files::FileRefs = Vec::with_capacity(2 * seq.specs.len());
        for (e, &i) in seq.index.frames.iter().zip(&seq.distinct.image_of) {
            let (n8, n16) = &seq.frames.names[i];
            frames.push((e.file.clone(), files::Content::Spooled(spool, n8)));
            frames.push((e.file16.clone(), files::Content::Spooled(spool, n16)));
        }
        let encode_s = clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let stale = [".png", ".16.png"].map(|e| format!("{name}{e}"));
        let written =
            files::write_set_with_folder_refs(dir, &set, &[(format!("{name}.frames"), frames)])
                .and_then(|w| files::remove_replaced(dir, &stale).map(|()| w));
        (
            written,
            OutputTimings {
                picture: picture_s,
                encode: encode_s,
                write: clock.elapsed().as_secs_f64(),
            },
        )
    }

    /// `--emit map`: each region's virtual coordinates per pixel, as
    /// `NAME.REGION.map.f32`: little-endian float32 pairs `(u, v)` for each pixel,
    /// row-major from the top-left like the images, NaN outside the region.
    pub fn encode_maps(&self) -> Vec<(String, Vec<u8>)> {
        let mut out = Vec::new();
        for (r, ws) in self.model.regions.iter().zip(&self.virtual_coords) {
            let mut bytes = Vec::with_capacity(ws.len() * 8);
            for w in ws {
                let (u, v) = w.map_or((f32::NAN, f32::NAN), |w| (w.re as f32, w.im as f32));
                bytes.extend_from_slice(&u.to_le_bytes());
                bytes.extend_from_slice(&v.to_le_bytes());
            }
            out.push((format!("{}.{}.map.f32", self.name, r.name), bytes));
        }
        out
    }
}
