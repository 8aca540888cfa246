//! The report's sample statistics: per start and field, each expectation's
//! success fraction with its 95 % Wilson interval, and the arrival times.

use serde::Serialize;

use super::RobotEntry;
use crate::resolve::program::Field;
use crate::verify::Verification;
use crate::verify::sample::{Sampled, Tally, arrival_quantiles, has_arrival, tally};
use crate::verify::wilson;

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
            ci95: wilson::interval(t.succeeded, t.n, 0.95),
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

/// One entry's statistics: each expectation (by its text) over robot `id`'s
/// samples on the field or the image; `None` where the samples did not run.
pub fn entry_stats(
    texts: &[String],
    arrival: bool,
    s: &Sampled,
    id: usize,
    on_image: bool,
) -> Option<(Vec<SampleStats>, Option<Arrival>)> {
    let stats = texts
        .iter()
        .enumerate()
        .map(|(k, text)| tally(s, k, on_image, Some(id)).map(|t| SampleStats::new(text, t)))
        .collect::<Option<Vec<_>>>()?;
    let times = if arrival {
        arrival_quantiles(&s.samples, id, on_image).map(|q| Arrival {
            median: q[0],
            p10: q[1],
            p90: q[2],
        })
    } else {
        None
    };
    Some((stats, times))
}

/// Fill in `samples` and `arrival_s` of the entries whose robots were sampled.
pub fn attach(field: &Field, v: &Verification, robots: &mut [RobotEntry]) {
    for s in &v.sampled {
        let block = &field.verifies[s.block];
        let texts: Vec<String> = block.expects.iter().map(|e| e.text.clone()).collect();
        for e in robots.iter_mut() {
            // A partition may hold none of some robot's samples: look at ids.
            if !v.blocks.get(s.block).is_some_and(|r| r.contains(&e.id)) {
                continue;
            }
            if let Some((stats, times)) =
                entry_stats(&texts, has_arrival(block), s, e.id, e.on == "image")
            {
                e.samples = stats;
                e.arrival_s = times;
            }
        }
    }
}
