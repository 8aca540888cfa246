//! The report's sample statistics: per start and field, each expectation's
//! success fraction with its 95 % Wilson interval, and the arrival times.

use super::RobotEntry;
use crate::resolve::program::Field;
use crate::verify::Verification;
// The statistics are computed in `verify` (a volume's blocks carry them too).
pub use crate::verify::sample::{Arrival, SampleStats};
use crate::verify::sample::{Sampled, arrival_quantiles, has_arrival, tally};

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
