//! Sharded sweeps: a run of `stmc test --partition K/N` writes a partial report,
//! the report of its share of the samples plus a `partition` section with every
//! sample's outcome; `stmc merge` combines the N partial reports into the report
//! the unsharded run writes, byte for byte. Everything but the samples (images,
//! nominal robots, laws) is the same in every part, so the merge takes part 1's and
//! recomputes only what the samples decide: the expectations of sampled blocks and
//! each sampled entry's `samples` and `arrival_s`. The checks that parts are one
//! run's (`check_set`) serve a volume's parts too (`volume_partial.rs`); `merge`
//! takes either.

use serde::{Deserialize, Serialize};

use super::json::Json;
use super::samples::entry_stats;
use crate::resolve::program::{Field, Judged, Quantifier};
use crate::verify::Verification;
use crate::verify::expect::sample_verdict;
use crate::verify::run::outcome_name;
use crate::verify::sample::{Sample, SampleResult, Sampled, has_arrival, tally};
use crate::verify::simulate::Outcome;

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Partition {
    pub k: u64,
    pub n: u64,
    pub blocks: Vec<PartialBlock>,
    /// The Markdown report around its expectations section
    /// (`markdown::frame`), the same in every part: the merge renders the
    /// merged expectations between the two.
    #[serde(default)]
    pub markdown: [String; 2],
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PartialBlock {
    pub block: usize,
    /// The block's stream root (program text, field, block) and `--seed`: parts
    /// of one sweep agree on both.
    pub stream: u64,
    pub seed: u64,
    pub per_start: usize,
    pub on_image: bool,
    /// Ids of the block's nominal robots: `[first, end)`.
    pub robots: [usize; 2],
    /// Whether the entries get `arrival_s`.
    pub arrival: bool,
    pub expectations: Vec<PartialExpect>,
    pub samples: Vec<PartialSample>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PartialExpect {
    /// Index into the report's `expectations`.
    pub index: usize,
    pub text: String,
    /// `all`, `none`, `count N`, `fraction F`, `at-most-count N`, `at-most-fraction F`.
    pub quantifier: String,
    pub confidence: Option<f64>,
    /// `both`, `field` or `image`.
    pub on: String,
}

impl PartialExpect {
    /// Expectation `index` of the report, as a part records it.
    pub fn new(
        index: usize,
        text: &str,
        quantifier: Quantifier,
        confidence: Option<f64>,
        on: Judged,
    ) -> Self {
        PartialExpect {
            index,
            text: text.to_owned(),
            quantifier: quantifier_text(quantifier),
            confidence,
            on: judged_text(on).into(),
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PartialSample {
    pub robot: usize,
    pub index: usize,
    pub field: PartialResult,
    pub image: Option<PartialResult>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PartialResult {
    pub outcome: String,
    pub t_end: f64,
    /// One `1` or `0` per expectation of the block.
    pub holds: String,
    /// It ran out of time before it moved a body width.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub still: bool,
}

pub(super) fn quantifier_text(q: Quantifier) -> String {
    match q {
        Quantifier::All => "all".into(),
        Quantifier::None => "none".into(),
        Quantifier::AtLeastCount(n) => format!("count {n}"),
        Quantifier::AtLeastFraction(f) => format!("fraction {f}"),
        Quantifier::AtMostCount(n) => format!("at-most-count {n}"),
        Quantifier::AtMostFraction(f) => format!("at-most-fraction {f}"),
    }
}

pub(super) fn quantifier_of(s: &str) -> Option<Quantifier> {
    Some(match s.split_once(' ') {
        None if s == "all" => Quantifier::All,
        None if s == "none" => Quantifier::None,
        Some(("count", n)) => Quantifier::AtLeastCount(n.parse().ok()?),
        Some(("fraction", f)) => Quantifier::AtLeastFraction(f.parse().ok()?),
        Some(("at-most-count", n)) => Quantifier::AtMostCount(n.parse().ok()?),
        Some(("at-most-fraction", f)) => Quantifier::AtMostFraction(f.parse().ok()?),
        _ => return None,
    })
}

pub(super) fn judged_text(j: Judged) -> &'static str {
    match j {
        Judged::Both => "both",
        Judged::Field => "field",
        Judged::Image => "image",
    }
}

pub(super) fn judged_of(s: &str) -> Option<Judged> {
    Some(match s {
        "both" => Judged::Both,
        "field" => Judged::Field,
        "image" => Judged::Image,
        _ => return None,
    })
}

fn result_of(r: &SampleResult) -> PartialResult {
    PartialResult {
        outcome: outcome_name(r.outcome).to_string(),
        t_end: r.t_end,
        holds: r.holds.iter().map(|&h| if h { '1' } else { '0' }).collect(),
        still: r.still,
    }
}

fn outcome_of(name: &str) -> Option<Outcome> {
    Some(match name {
        "arrived" => Outcome::Arrived,
        "wall" => Outcome::Wall,
        "left_frame" => Outcome::LeftFrame,
        "exited" => Outcome::Exited,
        "stalled" => Outcome::Stalled,
        "timeout" => Outcome::Timeout,
        // Which way it failed does not enter any statistic.
        "integrator_failed" => Outcome::Failed(ode::dopri::Status::MaxSteps),
        _ => return None,
    })
}

fn sample_result(r: &PartialResult) -> Option<SampleResult> {
    Some(SampleResult {
        outcome: outcome_of(&r.outcome)?,
        t_end: r.t_end,
        holds: r.holds.chars().map(|c| c == '1').collect(),
        still: r.still,
    })
}

/// The `partition` section of a partial report; `None` for an unsharded run.
pub fn section(field: &Field, v: &Verification) -> Option<Partition> {
    let [k, n] = field.verifies.first()?.partition?;
    let mut first_expect = Vec::new();
    let mut e = 0;
    for b in &field.verifies {
        first_expect.push(e);
        e += b.expects.len();
    }
    let blocks = v
        .sampled
        .iter()
        .map(|s| {
            let b = &field.verifies[s.block];
            let ids = v.blocks.get(s.block).cloned().unwrap_or(0..0);
            PartialBlock {
                block: s.block,
                stream: b.stream,
                seed: b.seed,
                per_start: s.per_start,
                on_image: s.on_image,
                robots: [ids.start, ids.end],
                arrival: has_arrival(b),
                expectations: b
                    .expects
                    .iter()
                    .enumerate()
                    .map(|(i, x)| {
                        let index = first_expect[s.block] + i;
                        PartialExpect::new(index, &x.text, x.quantifier, x.confidence, x.on)
                    })
                    .collect(),
                samples: s
                    .samples
                    .iter()
                    .map(|x| PartialSample {
                        robot: x.robot,
                        index: x.index,
                        field: result_of(&x.field),
                        image: x.image.as_ref().map(result_of),
                    })
                    .collect(),
            }
        })
        .collect();
    Some(Partition {
        k,
        n,
        blocks,
        markdown: Default::default(),
    })
}

/// A merged report: its JSON and Markdown texts and every expectation (text,
/// passed, detail).
pub struct Merged {
    pub field: String,
    pub json: String,
    pub markdown: String,
    pub expectations: Vec<(String, bool, String)>,
}

/// One partial report as read: its name, its JSON, and its `partition` section's
/// part, number of parts and Markdown frame.
pub(super) struct Part<'a, P> {
    pub name: &'a str,
    pub json: Json,
    pub section: P,
    pub field: String,
}

/// What every partial report's section tells the checks.
pub(super) trait Section {
    fn k(&self) -> u64;
    fn n(&self) -> u64;
    fn markdown(&self) -> &[String; 2];
}

impl Section for Partition {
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

/// Whether a report is a volume's (`$schema` says so).
fn is_volume(j: &Json) -> bool {
    j.get("$schema").and_then(Json::as_str) == Some(super::volume::VOLUME_REPORT_SCHEMA)
}

/// Read the `partition` section of each report as a `P`.
pub(super) fn read<'a, P: serde::de::DeserializeOwned>(
    parsed: Vec<(&'a str, Json)>,
) -> Result<Vec<Part<'a, P>>, String> {
    parsed
        .into_iter()
        .map(|(name, j)| {
            let p = j
                .get("partition")
                .ok_or_else(|| format!("{name}: not a partial report (no `partition`; write one with `stmc test --partition K/N -o DIR`)"))?;
            let section: P = serde_json::from_str(&serde_json::to_string(p).expect("serialises"))
                .map_err(|e| format!("{name}: bad `partition` section: {e}"))?;
            let field = j
                .get("field")
                .and_then(Json::as_str)
                .unwrap_or_default()
                .to_string();
            Ok(Part {
                name,
                json: j,
                section,
                field,
            })
        })
        .collect()
}

/// Check that `parts` are the N distinct parts of one run of one field (or
/// volume): the same name and N, each K once, the same Markdown frame, and the
/// same JSON once `strip` has taken away what the samples decide. Returns part 1.
pub(super) fn check_set<'p, P: Section>(
    parts: &'p [Part<'_, P>],
    strip: impl Fn(&Json) -> Json,
) -> Result<&'p Part<'p, P>, String> {
    let Some(p0) = parts.first() else {
        return Err("no partial reports given".into());
    };
    let n = p0.section.n();
    let mut seen = vec![None; n as usize];
    for p in parts {
        let (k, name) = (p.section.k(), p.name);
        if p.field != p0.field {
            return Err(format!(
                "{name} is of field `{}`, the first of `{}`",
                p.field, p0.field
            ));
        }
        if p.section.n() != n {
            return Err(format!(
                "{name} is part {k}/{}, but {} is of {n} parts",
                p.section.n(),
                p0.name
            ));
        }
        if k == 0 || k > n {
            return Err(format!("{name}: part {k} of {n}"));
        }
        if let Some(other) = seen[(k - 1) as usize].replace(name) {
            return Err(format!("{other} and {name} are both part {k}/{n}"));
        }
    }
    if let Some(missing) = seen.iter().position(Option::is_none) {
        return Err(format!("part {}/{n} is missing", missing + 1));
    }
    if let Some(p) = parts
        .iter()
        .find(|p| p.section.markdown() != p0.section.markdown())
    {
        return Err(format!(
            "{} differs from {} in its Markdown report: were they built from the same program and seed?",
            p.name, p0.name
        ));
    }
    // Everything but the samples is the same in every part.
    let base = strip(&p0.json);
    for p in &parts[1..] {
        if strip(&p.json) != base {
            return Err(format!(
                "{} differs from {} in more than its samples: were they built from the same program and seed?",
                p.name, p0.name
            ));
        }
    }
    Ok(parts.iter().find(|p| p.section.k() == 1).expect("part 1"))
}

/// The expectations of a merged report: (text, passed, detail) each.
pub(super) fn verdicts(out: &Json) -> Vec<(String, bool, String)> {
    match out.get("expectations") {
        Some(Json::Arr(es)) => es
            .iter()
            .map(|e| {
                (
                    e.get("text")
                        .and_then(Json::as_str)
                        .unwrap_or_default()
                        .to_string(),
                    e.get("passed") == Some(&Json::Bool(true)),
                    e.get("detail")
                        .and_then(Json::as_str)
                        .unwrap_or_default()
                        .to_string(),
                )
            })
            .collect(),
        _ => Vec::new(),
    }
}

/// Merge the partial reports of one field or volume (`(name, text)` each, any
/// order).
pub fn merge(parts: &[(String, String)]) -> Result<Merged, String> {
    let mut parsed = Vec::new();
    for (name, text) in parts {
        let j: Json =
            serde_json::from_str(text).map_err(|e| format!("{name}: not a report: {e}"))?;
        parsed.push((name.as_str(), j));
    }
    let volumes = parsed.iter().filter(|(_, j)| is_volume(j)).count();
    if volumes == parsed.len() && volumes > 0 {
        return super::volume_partial::merge(read(parsed)?);
    }
    if volumes > 0 {
        let (v, _) = parsed.iter().find(|(_, j)| is_volume(j)).expect("one");
        let (f, _) = parsed.iter().find(|(_, j)| !is_volume(j)).expect("one");
        return Err(format!(
            "{v} is a volume's partial report and {f} a field's: merge the parts of one field at a time"
        ));
    }
    merge_field(read(parsed)?)
}

/// Merge the partial reports of one field.
fn merge_field(parsed: Vec<Part<'_, Partition>>) -> Result<Merged, String> {
    let strip = |j: &Json| {
        let mut j = j.clone();
        j.remove("partition");
        if let Some(Json::Arr(rs)) = j.get_mut("robots") {
            for r in rs {
                r.remove("samples");
                r.remove("arrival_s");
            }
        }
        j.remove("expectations");
        j
    };
    let first = check_set(&parsed, strip)?;
    let (p0, field0) = (&parsed[0].section, parsed[0].field.clone());
    let mut out = first.json.clone();
    out.remove("partition");
    for (bi, b0) in p0.blocks.iter().enumerate() {
        let mut samples: Vec<Sample> = Vec::new();
        for part in &parsed {
            let (name, p) = (part.name, &part.section);
            let b = p
                .blocks
                .get(bi)
                .filter(|b| b.block == b0.block)
                .ok_or_else(|| format!("{name} lacks block {}", b0.block))?;
            if (b.stream, b.seed) != (b0.stream, b0.seed) {
                return Err(format!(
                    "{name} and {} were drawn from different streams: another program text or `--seed`",
                    parsed[0].name
                ));
            }
            for s in &b.samples {
                let bad = || format!("{name}: bad sample record");
                samples.push(Sample {
                    robot: s.robot,
                    index: s.index,
                    field: sample_result(&s.field).ok_or_else(bad)?,
                    image: match &s.image {
                        Some(r) => Some(sample_result(r).ok_or_else(bad)?),
                        None => None,
                    },
                });
            }
        }
        samples.sort_by_key(|s| (s.robot, s.index));
        let sampled = Sampled {
            block: b0.block,
            per_start: b0.per_start,
            samples,
            drawn: Vec::new(),
            on_image: b0.on_image,
        };
        // The verdicts.
        for (k, e) in b0.expectations.iter().enumerate() {
            let (q, on) = match (quantifier_of(&e.quantifier), judged_of(&e.on)) {
                (Some(q), Some(on)) => (q, on),
                _ => return Err(format!("bad expectation record `{}`", e.text)),
            };
            let tallies = [
                tally(&sampled, k, false, None),
                tally(&sampled, k, true, None),
            ];
            let (passed, detail) = sample_verdict(q, e.confidence, on, tallies);
            let Some(Json::Arr(es)) = out.get_mut("expectations") else {
                return Err("a report without `expectations`".into());
            };
            let x = es.get_mut(e.index).ok_or("expectation missing")?;
            x.set("passed", Json::Bool(passed), None);
            x.set("detail", Json::Str(detail), None);
        }
        // Each sampled entry.
        let texts: Vec<String> = b0.expectations.iter().map(|e| e.text.clone()).collect();
        let Some(Json::Arr(rs)) = out.get_mut("robots") else {
            return Err("a report without `robots`".into());
        };
        for r in rs {
            let Some(id) = r.get("id").and_then(Json::as_u64).map(|i| i as usize) else {
                continue;
            };
            if !(b0.robots[0]..b0.robots[1]).contains(&id) {
                continue;
            }
            let on_image = r.get("on").and_then(Json::as_str) == Some("image");
            if let Some((stats, times)) = entry_stats(&texts, b0.arrival, &sampled, id, on_image) {
                if !stats.is_empty() {
                    r.set("samples", Json::of(&stats), Some("differs"));
                }
                match times {
                    Some(t) => r.set("arrival_s", Json::of(&t), Some("samples")),
                    None => {
                        r.remove("arrival_s");
                    }
                }
            }
        }
    }
    let expectations = verdicts(&out);
    let rows: Vec<(&str, bool, &str)> = expectations
        .iter()
        .map(|(t, p, d)| (t.as_str(), *p, d.as_str()))
        .collect();
    let [head, tail] = &p0.markdown;
    let markdown = format!("{head}{}{tail}", super::markdown::expectations(&rows));
    Ok(Merged {
        field: field0,
        json: out.pretty(),
        markdown,
        expectations,
    })
}
