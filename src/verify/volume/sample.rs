//! `samples N` in a volume: every start of a verify block drawn N times from its
//! population (`vary`, `noise`), each sample simulated like a nominal robot (on
//! the analytic field, and on the slices when an expectation is judged there) and
//! judged at once; only its outcome is kept.
//!
//! As in a field (`verify::sample`), sample `j` of the block's robot `i` has its
//! own random stream, from the block's stream root (program tokens, volume,
//! block), `--seed`, `i` and `j`: what a sample does depends on nothing else, so
//! results do not depend on the thread count, nor on which job of a
//! `--partition K/N` runs it (a field's rule, `verify::sample::shares`). The
//! verdicts are a field's (`expect::sample_verdict`: the quantifier counts
//! samples, `with confidence` asks the Wilson interval's lower bound to clear the
//! fraction).

use rayon::prelude::*;

use super::judge::{Setup, feature_length, holds, still};
use super::population::{Draw3, apply3};
use super::simulate::{Outcome3, Queries3, Trajectory3, simulate3_with};
use super::voxels::VoxelField;
use crate::place::volume::VolumeModel;
use crate::resolve::program::Judged;
use crate::resolve::volume::Vec3;
use crate::resolve::volume::{Expect3, Start3, Verify3, Volume};
use crate::verify::expect::{ExpectResult, sample_verdict};
use crate::verify::noise::{self, Kicks};
use crate::verify::rng::{Rng, derive};
use crate::verify::sample::{Arrival, DRAWN_PER_START, SampleStats, Tally, quantile, shares};

/// What one sample did on one field.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// Its integration failed.
    pub failed: bool,
    /// It never got a body width from its start.
    pub still: bool,
    /// Whether each expectation of the block holds for it.
    pub holds: Vec<bool>,
    /// When it arrived at the block's first target, if it did.
    pub arrived_s: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sample3 {
    /// The start it was drawn around (its place among the block's robots).
    pub start: usize,
    /// Its index among that start's samples.
    pub index: usize,
    pub field: Outcome,
    /// `None` when no expectation of the block is judged on the slices.
    pub image: Option<Outcome>,
}

/// A sample's path on the analytic field, kept for the paths picture (the
/// first [`DRAWN_PER_START`] of each start, as in a field).
#[derive(Clone, Debug, PartialEq)]
pub struct Drawn3 {
    pub start: usize,
    pub outcome: Outcome3,
    pub path: Vec<(f64, Vec3)>,
}

/// One block's samples.
#[derive(Clone, Debug, PartialEq)]
pub struct Sampled3 {
    /// Samples per start (the whole run's, not this partition's share).
    pub per_start: usize,
    pub on_image: bool,
    /// This partition's share (all of them in a whole run), in start order,
    /// then sample order.
    pub samples: Vec<Sample3>,
    /// In start order, then sample order.
    pub drawn: Vec<Drawn3>,
}

/// Sample `j` of start `i`: its robot, start and noise, from its own stream.
pub fn draw(
    vol: &Volume,
    v: &Verify3,
    su: &Setup,
    i: usize,
    j: usize,
) -> (super::robot::Model3, Start3, Option<Kicks>) {
    let (start0, duration) = su.jobs[i];
    let mut rng = Rng::new(derive(v.stream, &[v.seed, i as u64, j as u64]));
    let d = Draw3::new(&mut rng);
    let (robot, start) = apply3(
        &v.variation,
        &d,
        &su.model,
        start0,
        vol.robot.width_um / 2.0,
    );
    let (dr, dp) = (
        v.noise.rotation.unwrap_or(0.0),
        v.noise.position.unwrap_or(0.0),
    );
    let kicks = (dr > 0.0 || dp > 0.0).then(|| {
        let length = su.q.stop.map_or(feature_length(vol), |(_, within)| {
            feature_length(vol).min(within)
        });
        Kicks {
            rotation: dr,
            position: dp,
            interval: noise::interval(duration, length, dr, dp),
            seed: rng.next_u64(),
        }
    });
    (robot, start, kicks)
}

/// Draw, simulate and judge the `per_start` samples of every start of block `v`
/// (those of its partition, `--partition K/N`: the rule of a field's block,
/// `verify::sample::shares`).
pub fn run_samples3(
    vol: &Volume,
    v: &Verify3,
    su: &Setup,
    field: &VolumeModel,
    image: &VoxelField,
    per_start: usize,
) -> Sampled3 {
    let on_image = v.expects.is_empty() || v.expects.iter().any(|e| e.on != Judged::Field);
    // A volume has no `no collision`: samples are shared out one by one.
    let jobs = shares(su.jobs.len(), per_start, false, v.partition);
    let width = vol.robot.width_um;
    // The first samples of each start are drawn: they keep their paths.
    let drawn_q = Queries3 {
        skip_path: false,
        ..su.q.clone()
    };
    let results: Vec<(Sample3, Option<Drawn3>)> = jobs
        .par_iter()
        .map(|&(i, j)| {
            let (robot, start, kicks) = draw(vol, v, su, i, j);
            let t_max = su.jobs[i].1;
            let judge = |t: &Trajectory3| Outcome {
                failed: matches!(t.outcome, Outcome3::Failed(_)),
                still: still(t, width),
                holds: v
                    .expects
                    .iter()
                    .zip(&su.index)
                    .map(|(e, &(ti, ai))| holds(e, &start, t, ti, ai).0)
                    .collect(),
                arrived_s: (t.outcome == Outcome3::Arrived).then_some(t.t_end),
            };
            let k = kicks.as_ref();
            let q = if j < DRAWN_PER_START { &drawn_q } else { &su.q };
            let on_field = simulate3_with(&robot, field, start, t_max, &su.opts, q, k);
            let on_img = on_image
                .then(|| simulate3_with(&robot, image, start, t_max, &su.image_opts, &su.q, k));
            let sample = Sample3 {
                start: i,
                index: j,
                field: judge(&on_field),
                image: on_img.as_ref().map(judge),
            };
            let drawn = (j < DRAWN_PER_START).then_some(Drawn3 {
                start: i,
                outcome: on_field.outcome,
                path: on_field.path,
            });
            (sample, drawn)
        })
        .collect();
    let (samples, drawn): (Vec<_>, Vec<_>) = results.into_iter().unzip();
    Sampled3 {
        per_start,
        on_image,
        samples,
        drawn: drawn.into_iter().flatten().collect(),
    }
}

impl Sampled3 {
    /// The tally of expectation `k` over the samples (of start `start` if given),
    /// on the field or the slices; `None` if they did not run on the slices.
    pub fn tally(&self, k: usize, on_image: bool, start: Option<usize>) -> Option<Tally> {
        if on_image && !self.on_image {
            return None;
        }
        Tally::of(
            self.samples
                .iter()
                .filter(|s| start.is_none_or(|i| s.start == i))
                .map(|s| {
                    let r = if on_image {
                        s.image.as_ref()?
                    } else {
                        &s.field
                    };
                    Some((r.failed, r.still, r.holds[k]))
                }),
        )
    }

    /// Start `start`'s statistics on the field or the slices, as a field's report
    /// has them: each expectation (by its text) and the arrival times.
    pub fn stats(
        &self,
        texts: &[String],
        start: usize,
        on_image: bool,
    ) -> (Vec<SampleStats>, Option<Arrival>) {
        let Some(stats) = (0..texts.len())
            .map(|k| {
                self.tally(k, on_image, Some(start))
                    .map(|t| SampleStats::new(&texts[k], t))
            })
            .collect::<Option<Vec<_>>>()
        else {
            return (Vec::new(), None);
        };
        let mut t: Vec<f64> = self
            .samples
            .iter()
            .filter(|s| s.start == start)
            .filter_map(|s| {
                if on_image {
                    s.image.as_ref()
                } else {
                    Some(&s.field)
                }
            })
            .filter_map(|r| r.arrived_s)
            .collect();
        t.sort_by(f64::total_cmp);
        let arrival = (!t.is_empty()).then(|| Arrival {
            median: quantile(&t, 0.5),
            p10: quantile(&t, 0.1),
            p90: quantile(&t, 0.9),
        });
        (stats, arrival)
    }
}

/// Judge expectation `k` of a block with samples, on all its samples, as a
/// field's block with samples is judged.
pub fn judge_samples3(e: &Expect3, k: usize, s: &Sampled3) -> ExpectResult {
    let tallies = [s.tally(k, false, None), s.tally(k, true, None)];
    let (passed, detail) = sample_verdict(e.quantifier, e.confidence, e.on, tallies);
    ExpectResult {
        text: e.text.clone(),
        passed,
        detail,
        span: Some(e.span),
    }
}
