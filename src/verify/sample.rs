//! `samples N`: every start of a verify block drawn N times from its population
//! (`vary`, `noise`), each sample simulated like a nominal robot and judged at once;
//! only its outcome is kept (and, for the first few per start, its path for the
//! picture).
//!
//! Sample `j` of the block's robot `i` has its own random stream, derived from the
//! block's stream root (program text, field, block), `--seed`, `i` and `j`: what a
//! sample does depends on nothing else, so results do not depend on the thread
//! count, and a partition (`--partition K/N`, the samples whose ordinal `i N + j`
//! is `K - 1` modulo `N`) draws exactly the samples the whole run draws.

use rayon::prelude::*;
use serde::Serialize;

use super::collision::{self, Track};
use super::expect;
use super::image_field::ImageField;
use super::measure;
use super::noise::{self, Kicks};
use super::rng::{Rng, derive};
use super::run::{self, robot_model};
use super::scene::{Scene, Tracked};
use super::simulate::{Outcome, Pose, Trajectory, simulate};
use super::tabulated::{Table, Tabulated};
use super::variation::{Draw, apply};
use crate::place::FieldModel;
use crate::projector::Calibration;
use crate::resolve::program::{self as prog, ExpectKind, Field, Judged};

/// Samples per start whose paths are kept for the paths picture.
pub const DRAWN_PER_START: usize = 12;

/// What one sample did on one field.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleResult {
    pub outcome: Outcome,
    pub t_end: f64,
    /// Whether each expectation of the block holds for it.
    pub holds: Vec<bool>,
    /// It ran out of time before it moved a body width (`run::did_not_move`).
    pub still: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// The nominal robot it was drawn around (`RobotRun::id`).
    pub robot: usize,
    /// Its index among that robot's samples.
    pub index: usize,
    pub field: SampleResult,
    /// `None` when no expectation of the block is judged on the image.
    pub image: Option<SampleResult>,
}

/// A sample's paths, kept for the picture.
#[derive(Clone, Debug)]
pub struct Drawn {
    pub robot: usize,
    pub field: Trajectory,
    pub image: Option<Trajectory>,
}

/// One verify block's samples.
#[derive(Clone, Debug, Default)]
pub struct Sampled {
    /// The block's index in `Field::verifies`.
    pub block: usize,
    /// Samples per start (the whole run's, not this partition's share).
    pub per_start: usize,
    pub samples: Vec<Sample>,
    pub drawn: Vec<Drawn>,
    /// Whether the samples ran on the image too (some expectation is judged there).
    pub on_image: bool,
}

/// Whether sample `ordinal` (of a block) belongs to partition `[k, n]`.
pub fn in_partition(ordinal: u64, partition: Option<[u64; 2]>) -> bool {
    partition.is_none_or(|[k, n]| ordinal % n.max(1) == k - 1)
}

/// Draw and simulate the samples of block `block` (of this partition); `first_id`
/// is the id of the block's first nominal robot; `tick` is called per sample.
/// Regions of the analytic field are read through `table` when given (the field's,
/// [`super::tabulated::wanted`]), as the nominal robots read them.
#[allow(clippy::too_many_arguments)]
pub fn run_samples(
    field: &Field,
    model: &FieldModel,
    table: Option<&Table>,
    image: &ImageField,
    cal: &Calibration,
    v: &prog::Verify,
    block: usize,
    first_id: usize,
    tick: &(dyn Fn() + Sync),
) -> Sampled {
    let each = |_: &SampleResult, _: Option<&SampleResult>| tick();
    run_samples_observed(field, model, table, image, cal, v, block, first_id, &each)
}

/// [`run_samples`], telling `tick` each sample's results (field, image) as it
/// finishes, for a progress bar's running success fraction.
#[allow(clippy::too_many_arguments)]
pub fn run_samples_observed(
    field: &Field,
    model: &FieldModel,
    table: Option<&Table>,
    image: &ImageField,
    cal: &Calibration,
    v: &prog::Verify,
    block: usize,
    first_id: usize,
    tick: &(dyn Fn(&SampleResult, Option<&SampleResult>) + Sync),
) -> Sampled {
    let per_start = v.samples.unwrap_or(0);
    let nominal = robot_model(field, cal, v.model);
    let starts = starts(v);
    let on_image = on_image(v);
    let queries = run::queries(field, v);
    let cell = field.pixel_um;
    let collide = collides(v);
    let mut out = Sampled {
        block,
        per_start,
        on_image,
        ..Default::default()
    };
    for group in groups(v, starts.len()) {
        let results: Vec<_> = group
            .par_iter()
            .map(|&(i, j)| {
                let (robot, start, opts) = draw(field, v, &nominal, &starts, i, j, &|d| {
                    run::options(field, v, d)
                });
                let keep = j < DRAWN_PER_START;
                let judge = |t: &Trajectory| judge_one(field, v, start, t);
                // Through the field's table when the nominal robots use it: the same
                // field, within its checked error (`tabulated.rs`).
                let mut on_field = match table {
                    Some(table) => simulate(&Tabulated::new(table, model), &robot, start, &opts),
                    None => simulate(&Tracked::new(model), &robot, start, &opts),
                };
                measure::compact(&mut on_field, start, &queries, cell);
                let field_result = judge(&on_field);
                let on_img = on_image.then(|| {
                    let io = run::image_options(field, &robot, &opts);
                    let mut t = simulate(image as &dyn Scene, &robot, start, &io);
                    measure::compact(&mut t, start, &queries, cell);
                    t
                });
                let image_result = on_img.as_ref().map(judge);
                tick(&field_result, image_result.as_ref());
                let tracks = collide.then(|| sample_tracks(field, v, &on_field, on_img.as_ref()));
                let id = first_id + i;
                (
                    Sample {
                        robot: id,
                        index: j,
                        field: field_result,
                        image: image_result,
                    },
                    keep.then(|| Drawn {
                        robot: id,
                        field: slim(on_field),
                        image: on_img.map(slim),
                    }),
                    tracks,
                )
            })
            .collect();
        let first = out.samples.len();
        let mut set = Vec::new();
        for (s, d, t) in results {
            out.samples.push(s);
            out.drawn.extend(d);
            set.extend(t);
        }
        if collide {
            judge_set(v, &mut out.samples[first..], &set);
        }
    }
    in_order(&mut out);
    out
}

/// Every start of a block with its time limit, in order.
pub(crate) fn starts(v: &prog::Verify) -> Vec<(Pose, f64)> {
    v.groups
        .iter()
        .flat_map(|g| g.starts.iter().map(move |s| (*s, g.duration_s)))
        .collect()
}

/// The (start, sample) pairs of this partition. A block with `no collision`
/// partitions whole sample sets (sample `j` of every start, [`groups`]), so each
/// part can judge its sets.
pub(crate) fn jobs(v: &prog::Verify, starts: usize) -> Vec<(usize, usize)> {
    shares(starts, v.samples.unwrap_or(0), collides(v), v.partition)
}

/// The (start, sample) pairs of `starts` starts of `per_start` samples each that
/// partition `partition` runs, in order: those whose ordinal (`i per_start + j`, or
/// with `by_set` the set `j`) is `K - 1` modulo `N`. The one rule for fields and
/// volumes.
pub fn shares(
    starts: usize,
    per_start: usize,
    by_set: bool,
    partition: Option<[u64; 2]>,
) -> Vec<(usize, usize)> {
    (0..starts)
        .flat_map(|i| (0..per_start).map(move |j| (i, j)))
        .filter(|&(i, j)| {
            let ordinal = if by_set { j } else { i * per_start + j };
            in_partition(ordinal as u64, partition)
        })
        .collect()
}

/// The jobs in the groups they are simulated in: all at once, or, in a block
/// with `no collision`, one sample set at a time. Set `j` (the `j`-th sample of
/// every start) is a block of robots on the field together, judged against each
/// other ([`judge_set`]) as soon as it is done, so only one set's tracks are held.
pub(crate) fn groups(v: &prog::Verify, starts: usize) -> Vec<Vec<(usize, usize)>> {
    let jobs = jobs(v, starts);
    if !collides(v) {
        return vec![jobs];
    }
    let mut sets = vec![Vec::new(); v.samples.unwrap_or(0)];
    for x in jobs {
        sets[x.1].push(x);
    }
    sets.retain(|g| !g.is_empty());
    sets
}

/// Whether the block has a `no collision` expectation (judged per sample set).
pub(crate) fn collides(v: &prog::Verify) -> bool {
    !collision_checks(v).is_empty()
}

/// The block's `no collision` expectations: (index, `D`).
fn collision_checks(v: &prog::Verify) -> Vec<(usize, f64)> {
    v.expects
        .iter()
        .enumerate()
        .filter_map(|(k, e)| match e.kind {
            ExpectKind::NoCollision { within_um } => Some((k, within_um)),
            _ => None,
        })
        .collect()
}

/// A sample's collision tracks on the field and, if it ran there, on the image
/// ([`judge_set`]).
pub(crate) type SampleTracks = (Vec<Track>, Option<Vec<Track>>);

/// What `no collision` needs of a sample's paths on the field and the image.
pub(crate) fn sample_tracks(
    field: &Field,
    v: &prog::Verify,
    on_field: &Trajectory,
    on_image: Option<&Trajectory>,
) -> SampleTracks {
    (
        tracks(field, v, on_field),
        on_image.map(|t| tracks(field, v, t)),
    )
}

/// What `no collision` needs of a sample's path, per check of the block: its
/// track on the block's grid (measured before compaction when it was).
fn tracks(field: &Field, v: &prog::Verify, t: &Trajectory) -> Vec<Track> {
    collision_checks(v)
        .into_iter()
        .map(|(_, within)| {
            let dt = collision::block_dt(field, v, within);
            measure::track(t, dt).into_owned()
        })
        .collect()
}

/// `no collision` on one sample set: each sample holds when it stays clear of
/// every other sample of the set on the same field (`tracks[i]`: sample `i`'s,
/// from [`sample_tracks`]).
pub(crate) fn judge_set(v: &prog::Verify, set: &mut [Sample], tracks: &[SampleTracks]) {
    for (c, (k, within)) in collision_checks(v).into_iter().enumerate() {
        let field: Vec<&Track> = tracks.iter().map(|t| &t.0[c]).collect();
        for (s, a) in set.iter_mut().zip(collision::approaches(&field, within)) {
            s.field.holds[k] = a.clear();
        }
        let image: Option<Vec<&Track>> =
            tracks.iter().map(|t| t.1.as_ref().map(|i| &i[c])).collect();
        if let Some(image) = image {
            for (s, a) in set.iter_mut().zip(collision::approaches(&image, within)) {
                if let Some(r) = s.image.as_mut() {
                    r.holds[k] = a.clear();
                }
            }
        }
    }
}

/// Samples (and kept paths) in the order of their starts and indices, whatever
/// order their groups ran in.
pub(crate) fn in_order(out: &mut Sampled) {
    out.samples.sort_by_key(|s| (s.robot, s.index));
    // Stable: a start's kept paths were made in the order of their indices.
    out.drawn.sort_by_key(|d| d.robot);
}

/// Whether the samples run on the image too (some expectation is judged there).
pub(crate) fn on_image(v: &prog::Verify) -> bool {
    v.expects.is_empty() || v.expects.iter().any(|e| e.on != Judged::Field)
}

/// Sample `j` of start `i`: its robot, start and options (`options` of its time
/// limit, with its noise), from its own random stream.
pub(crate) fn draw(
    field: &Field,
    v: &prog::Verify,
    nominal: &super::robot::Model,
    starts: &[(Pose, f64)],
    i: usize,
    j: usize,
    options: &dyn Fn(f64) -> super::simulate::SimOptions,
) -> (super::robot::Model, Pose, super::simulate::SimOptions) {
    let (start0, duration) = starts[i];
    let half_width = field.robot.width_um / 2.0;
    let length = run::feature_length(field);
    let mut rng = Rng::new(derive(v.stream, &[v.seed, i as u64, j as u64]));
    let draw = Draw::new(&mut rng);
    let (robot, start) = apply(&v.variation, &draw, nominal, start0, half_width);
    let mut opts = options(duration);
    let (dr, dp) = (
        v.noise.rotation.unwrap_or(0.0),
        v.noise.position.unwrap_or(0.0),
    );
    if dr > 0.0 || dp > 0.0 {
        let l = opts.target.map_or(length, |t| length.min(t.radius));
        opts.noise = Some(Kicks {
            rotation: dr,
            position: dp,
            interval: noise::interval(duration, l, dr, dp),
            seed: rng.next_u64(),
        });
    }
    (robot, start, opts)
}

/// What one sample did on one field.
pub(crate) fn judge_one(
    field: &Field,
    v: &prog::Verify,
    start: Pose,
    t: &Trajectory,
) -> SampleResult {
    SampleResult {
        outcome: t.outcome,
        t_end: t.t_end,
        holds: v
            .expects
            .iter()
            .map(|e| expect::holds(&e.kind, start, t, field).0)
            .collect(),
        still: super::run::did_not_move(t, field.robot.width_um),
    }
}

/// A kept path needs its points only.
pub(crate) fn slim(mut t: Trajectory) -> Trajectory {
    t.solution = None;
    t
}

/// Successes of one expectation over samples on one field.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    pub n: u64,
    pub succeeded: u64,
    /// Samples whose integration failed: they count against the expectation.
    pub failed: u64,
    /// Samples that ran out of time before they moved a body width: they count
    /// against it too (their verdict would hold at t = 0).
    pub still: u64,
}

/// The tally of expectation `k` over a block's samples (those of robot `robot` if
/// given), on the field or the image; `None` if they did not run on the image.
pub fn tally(s: &Sampled, k: usize, on_image: bool, robot: Option<usize>) -> Option<Tally> {
    if on_image && !s.on_image {
        return None;
    }
    Tally::of(
        s.samples
            .iter()
            .filter(|s| robot.is_none_or(|r| s.robot == r))
            .map(|s| {
                let r = if on_image {
                    s.image.as_ref()?
                } else {
                    &s.field
                };
                Some((matches!(r.outcome, Outcome::Failed(_)), r.still, r.holds[k]))
            }),
    )
}

impl Tally {
    /// The tally of samples given as `(failed, still, holds)`; `None` if any is
    /// missing (did not run on that field).
    pub fn of(samples: impl Iterator<Item = Option<(bool, bool, bool)>>) -> Option<Tally> {
        let mut t = Tally::default();
        for s in samples {
            let (failed, still, holds) = s?;
            t.n += 1;
            if failed {
                t.failed += 1;
            } else if still {
                t.still += 1;
            } else if holds {
                t.succeeded += 1;
            }
        }
        Some(t)
    }
}

/// Arrival times of the samples that arrived: `[median, p10, p90]` (linear
/// interpolation between order statistics); `None` if none arrived.
pub fn arrival_quantiles(samples: &[Sample], robot: usize, on_image: bool) -> Option<[f64; 3]> {
    let mut t: Vec<f64> = samples
        .iter()
        .filter(|s| s.robot == robot)
        .filter_map(|s| {
            if on_image {
                s.image.as_ref()
            } else {
                Some(&s.field)
            }
        })
        .filter(|r| r.outcome == Outcome::Arrived)
        .map(|r| r.t_end)
        .collect();
    if t.is_empty() {
        return None;
    }
    t.sort_by(f64::total_cmp);
    Some([quantile(&t, 0.5), quantile(&t, 0.1), quantile(&t, 0.9)])
}

/// The `q` quantile of sorted values, interpolating linearly (Hyndman & Fan type 7).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * q;
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    match sorted.get(lo + 1) {
        Some(&b) => sorted[lo] + frac * (b - sorted[lo]),
        None => sorted[lo],
    }
}

/// Whether a block's `arrive` expectations can have arrival times.
pub fn has_arrival(v: &prog::Verify) -> bool {
    v.expects
        .iter()
        .any(|e| matches!(e.kind, ExpectKind::Arrive { .. }))
}

/// One expectation over one start's samples on one field.
#[derive(Clone, Debug, Serialize, PartialEq, schemars::JsonSchema)]
pub struct SampleStats {
    pub expectation: String,
    pub n: u64,
    pub succeeded: u64,
    /// `succeeded / n`; `null` for no samples (a partition's empty share).
    pub fraction: Option<f64>,
    pub ci95: [f64; 2],
    /// Samples whose integration failed (counted as not succeeding).
    #[serde(skip_serializing_if = "is_zero")]
    #[schemars(default)]
    pub failed: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

impl SampleStats {
    pub fn new(expectation: &str, t: Tally) -> SampleStats {
        SampleStats {
            expectation: expectation.to_string(),
            n: t.n,
            succeeded: t.succeeded,
            fraction: (t.n > 0).then(|| t.succeeded as f64 / t.n as f64),
            ci95: super::wilson::interval(t.succeeded, t.n, 0.95),
            failed: t.failed,
        }
    }
}

/// Arrival times of the samples that arrived, s.
#[derive(Clone, Debug, Serialize, PartialEq, schemars::JsonSchema)]
pub struct Arrival {
    pub median: f64,
    pub p10: f64,
    pub p90: f64,
}
