//! A volume's partial reports (`stmc test --partition K/N`) and their merge, as
//! a field's (`partial.rs`): a part is the volume's report computed on its share
//! of the samples plus a `partition` section with every sample's record; the merge
//! checks the parts are one run's, takes part 1's report and recomputes what the
//! samples decide (the expectations of sampled blocks, each sampled robot's
//! `samples` and `arrival_s` on the field and on `image`) with the functions the
//! whole run uses, so the JSON and Markdown are its bytes.
//!
//! A block without samples is judged on its nominal robots, the same in every
//! part (each part simulates them: the report, the laws and the samples' draws
//! need them): the merge takes part 1's verdicts, once.

use serde::{Deserialize, Serialize};

use super::json::Json;
use super::partial::{
    Merged, Part, PartialExpect, Section, check_set, judged_of, quantifier_of, verdicts,
};
use crate::resolve::volume::Volume;
use crate::verify::expect::sample_verdict;
use crate::verify::volume::VolumeBlock;
use crate::verify::volume::sample::{Outcome, Sample3, Sampled3};

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct VolumePartition {
    pub k: u64,
    pub n: u64,
    pub blocks: Vec<PartialBlock3>,
    /// The Markdown report around its expectations section
    /// (`VolumeReport::markdown_frame`), the same in every part.
    pub markdown: [String; 2],
}

impl Section for VolumePartition {
    fn k(&self) -> u64 {
        self.k
    }
    fn n(&self) -> u64 {
        self.n
    }
    fn markdown(&self) -> &[String; 2] {
        &self.markdown
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PartialBlock3 {
    /// The block's index among the volume's `verify` blocks.
    pub block: usize,
    /// The block's stream root (program tokens, volume, block) and `--seed`: parts
    /// of one sweep agree on both.
    pub stream: u64,
    pub seed: u64,
    /// Starts (the block's robots) and samples per start: the whole run's.
    pub starts: usize,
    pub per_start: usize,
    pub on_image: bool,
    pub expectations: Vec<PartialExpect>,
    pub samples: Vec<PartialSample3>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PartialSample3 {
    pub start: usize,
    pub index: usize,
    pub field: PartialOutcome3,
    pub image: Option<PartialOutcome3>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PartialOutcome3 {
    /// One `1` or `0` per expectation of the block.
    pub holds: String,
    /// Its integration failed.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub failed: bool,
    /// It never got a body width from its start.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub still: bool,
    /// When it reached the block's first target, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arrived_s: Option<f64>,
}

fn record(o: &Outcome) -> PartialOutcome3 {
    PartialOutcome3 {
        holds: o.holds.iter().map(|&h| if h { '1' } else { '0' }).collect(),
        failed: o.failed,
        still: o.still,
        arrived_s: o.arrived_s,
    }
}

/// A record read back; `None` if its verdicts are not one per expectation.
fn outcome(r: &PartialOutcome3, expects: usize) -> Option<Outcome> {
    let holds: Vec<bool> = r.holds.chars().map(|c| c == '1').collect();
    let well_formed = holds.len() == expects && r.holds.chars().all(|c| c == '0' || c == '1');
    well_formed.then_some(Outcome {
        failed: r.failed,
        still: r.still,
        holds,
        arrived_s: r.arrived_s,
    })
}

/// The `partition` section of a volume's partial report; `None` for a whole run.
pub fn section(v: &Volume, blocks: &[VolumeBlock]) -> Option<VolumePartition> {
    let [k, n] = v.verifies.first()?.partition?;
    let mut first_expect = 0;
    let mut out = Vec::new();
    for (bi, (b, blk)) in v.verifies.iter().zip(blocks).enumerate() {
        let first = first_expect;
        first_expect += b.expects.len();
        let Some(s) = &blk.sampled else { continue };
        out.push(PartialBlock3 {
            block: bi,
            stream: b.stream,
            seed: b.seed,
            starts: blk.robots.len(),
            per_start: s.per_start,
            on_image: s.on_image,
            expectations: b
                .expects
                .iter()
                .enumerate()
                .map(|(i, x)| {
                    PartialExpect::new(first + i, &x.text, x.quantifier, x.confidence, x.on)
                })
                .collect(),
            samples: s
                .samples
                .iter()
                .map(|x| PartialSample3 {
                    start: x.start,
                    index: x.index,
                    field: record(&x.field),
                    image: x.image.as_ref().map(record),
                })
                .collect(),
        });
    }
    Some(VolumePartition {
        k,
        n,
        blocks: out,
        markdown: Default::default(),
    })
}

/// What the samples decide in a volume's report, taken away to compare parts.
fn strip(j: &Json) -> Json {
    let mut j = j.clone();
    j.remove("partition");
    j.remove("expectations");
    if let Some(Json::Arr(bs)) = j.get_mut("blocks") {
        for b in bs {
            b.remove("expectations");
            if let Some(Json::Arr(rs)) = b.get_mut("robots") {
                for r in rs {
                    r.remove("samples");
                    r.remove("arrival_s");
                    if let Some(image) = r.get_mut("image") {
                        image.remove("samples");
                        image.remove("arrival_s");
                    }
                }
            }
        }
    }
    j
}

/// Set one run's (a robot's field run, or its `image`) sample statistics where
/// the whole run's report has them: `samples` after `turned_deg`, `arrival_s`
/// after it; each absent when there is none.
fn set_stats(
    run: &mut Json,
    (stats, arrival): (
        Vec<crate::verify::sample::SampleStats>,
        Option<crate::verify::sample::Arrival>,
    ),
) {
    run.remove("samples");
    run.remove("arrival_s");
    if !stats.is_empty() {
        run.set("samples", Json::of(&stats), Some("turned_deg"));
    }
    if let Some(a) = arrival {
        let after = if stats.is_empty() {
            "turned_deg"
        } else {
            "samples"
        };
        run.set("arrival_s", Json::of(&a), Some(after));
    }
}

/// Merge the partial reports of one volume.
pub(super) fn merge(parts: Vec<Part<'_, VolumePartition>>) -> Result<Merged, String> {
    let first = check_set(&parts, strip)?;
    let p0 = &first.section;
    let mut out = first.json.clone();
    out.remove("partition");
    for (bi, b0) in p0.blocks.iter().enumerate() {
        let mut samples = Vec::new();
        for part in &parts {
            let name = part.name;
            let b = part
                .section
                .blocks
                .get(bi)
                .filter(|b| b.block == b0.block)
                .ok_or_else(|| format!("{name} lacks block {}", b0.block))?;
            if (b.stream, b.seed) != (b0.stream, b0.seed) {
                return Err(format!(
                    "{name} and {} were drawn from different streams: another program text or `--seed`",
                    first.name
                ));
            }
            for s in &b.samples {
                let bad = || format!("{name}: bad sample record");
                let n = b0.expectations.len();
                samples.push(Sample3 {
                    start: s.start,
                    index: s.index,
                    field: outcome(&s.field, n).ok_or_else(bad)?,
                    image: match &s.image {
                        Some(r) => Some(outcome(r, n).ok_or_else(bad)?),
                        None => None,
                    },
                });
            }
        }
        samples.sort_by_key(|s| (s.start, s.index));
        // Every sample of the block exactly once: the parts' shares add up.
        let whole = (0..b0.starts).flat_map(|i| (0..b0.per_start).map(move |j| (i, j)));
        if !samples.iter().map(|s| (s.start, s.index)).eq(whole) {
            return Err(format!(
                "the parts' samples of block {} are not its {} x {} samples, each once",
                b0.block, b0.starts, b0.per_start
            ));
        }
        let sampled = Sampled3 {
            per_start: b0.per_start,
            on_image: b0.on_image,
            samples,
            drawn: Vec::new(),
        };
        let block = match out.get_mut("blocks") {
            Some(Json::Arr(bs)) => bs.get_mut(b0.block),
            _ => None,
        }
        .ok_or("a report without its blocks")?;
        // The verdicts, in the block and in the report's list.
        let mut judged = Vec::new();
        for (k, e) in b0.expectations.iter().enumerate() {
            let (q, on) = match (quantifier_of(&e.quantifier), judged_of(&e.on)) {
                (Some(q), Some(on)) => (q, on),
                _ => return Err(format!("bad expectation record `{}`", e.text)),
            };
            let tallies = [sampled.tally(k, false, None), sampled.tally(k, true, None)];
            let (passed, detail) = sample_verdict(q, e.confidence, on, tallies);
            let Some(Json::Arr(es)) = block.get_mut("expectations") else {
                return Err("a block without `expectations`".into());
            };
            let x = es.get_mut(k).ok_or("expectation missing")?;
            x.set("passed", Json::Bool(passed), None);
            x.set("detail", Json::Str(detail.clone()), None);
            judged.push((e.index, passed, detail));
        }
        // Each start's statistics.
        let texts: Vec<String> = b0.expectations.iter().map(|e| e.text.clone()).collect();
        let Some(Json::Arr(rs)) = block.get_mut("robots") else {
            return Err("a block without `robots`".into());
        };
        if rs.len() != b0.starts {
            return Err(format!("block {} has another number of robots", b0.block));
        }
        for (i, r) in rs.iter_mut().enumerate() {
            set_stats(r, sampled.stats(&texts, i, false));
            let image = r.get_mut("image").ok_or("a robot without `image`")?;
            set_stats(image, sampled.stats(&texts, i, true));
        }
        let Some(Json::Arr(es)) = out.get_mut("expectations") else {
            return Err("a report without `expectations`".into());
        };
        for (index, passed, detail) in judged {
            let x = es.get_mut(index).ok_or("expectation missing")?;
            x.set("passed", Json::Bool(passed), None);
            x.set("detail", Json::Str(detail), None);
        }
    }
    let expectations = verdicts(&out);
    let rows: Vec<(&str, bool, &str)> = expectations
        .iter()
        .map(|(t, p, d)| (t.as_str(), *p, d.as_str()))
        .collect();
    let [head, tail] = &p0.markdown;
    let markdown = format!(
        "{head}{}{tail}",
        super::volume::expectations_markdown(&rows)
    );
    Ok(Merged {
        field: first.field.clone(),
        json: out.pretty(),
        markdown,
        expectations,
    })
}
