//! `stmc build --sensitivity`: which varied quantity hurts each expectation of a
//! sampled block, and how much of it the design tolerates.
//!
//! For each quantity of the block's population (each `vary` spread and `noise`
//! constant that is not zero), the block's samples are run again with only that
//! quantity varied, at its given spread, over the same draws (every sample draws the
//! same normals whatever is varied, and its kicks from its own stream): the success
//! fraction with only it varied shows what it costs alone. Its **tolerance** is the
//! largest spread at which the expectation still holds (its quantifier and
//! confidence, on the fields it is judged on), with only that quantity varied: found
//! by doubling from the given spread (at most 16 times it) and then bisecting, over
//! the same draws, to 1/64 of the bracket. A fraction need not fall monotonically
//! with the spread on a finite sample; the bisection reports the edge it brackets.

use serde::Serialize;

use super::expect::sample_verdict;
use super::image_field::ImageField;
use super::sample::{Tally, run_samples, tally};
use super::tabulated::Table;
use crate::place::FieldModel;
use crate::projector::Calibration;
use crate::resolve::program::{Field, Judged, Noise, Quantifier, Variation, Verify};

/// The quantities, in the order of the report: name, unit of the spread as reported.
pub const QUANTITIES: [(&str, &str); 8] = [
    ("speed", "%"),
    ("width", "%"),
    ("sensor", "%"),
    ("heading", "deg"),
    ("start", "um"),
    ("turn bias", "%"),
    ("rotation noise", "rad^2/s"),
    ("position noise", "um^2/s"),
];

fn get(variation: &Variation, noise: &Noise, q: usize) -> Option<f64> {
    match q {
        0 => variation.speed,
        1 => variation.width,
        2 => variation.sensor,
        3 => variation.heading,
        4 => variation.start,
        5 => variation.turn_bias,
        6 => noise.rotation,
        _ => noise.position,
    }
}

/// The population with only quantity `q` varied, at `sigma` (internal units).
fn only(q: usize, sigma: f64) -> (Variation, Noise) {
    let (mut variation, mut noise) = (Variation::default(), Noise::default());
    let slot = match q {
        0 => &mut variation.speed,
        1 => &mut variation.width,
        2 => &mut variation.sensor,
        3 => &mut variation.heading,
        4 => &mut variation.start,
        5 => &mut variation.turn_bias,
        6 => &mut noise.rotation,
        _ => &mut noise.position,
    };
    *slot = Some(sigma);
    (variation, noise)
}

/// A spread in the unit it is reported in.
fn shown(q: usize, sigma: f64) -> f64 {
    match QUANTITIES[q].1 {
        "%" => 100.0 * sigma,
        "deg" => sigma.to_degrees(),
        _ => sigma,
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct QuantityRow {
    pub quantity: &'static str,
    pub unit: &'static str,
    /// The spread given, in `unit`.
    pub given: f64,
    /// Success fraction with only this quantity varied (the lowest over the fields
    /// the expectation is judged on; for `none` and `at most`, of samples the clause
    /// fails for).
    pub fraction_alone: f64,
    /// The largest spread (in `unit`) at which the expectation still holds with only
    /// this quantity varied; `null` if it fails even at a spread of 0.
    pub tolerance: Option<f64>,
    /// The tolerance reached the search's end (16 times the given spread): at least this.
    pub tolerance_at_least: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct ExpectSensitivity {
    pub expectation: String,
    /// The full population's fraction (lowest over the judged fields).
    pub fraction: f64,
    /// The quantity that alone loses the most samples (`None`: none loses any).
    pub hurts_most: Option<&'static str>,
    pub quantities: Vec<QuantityRow>,
}

/// Everything `--sensitivity` found for one field, block by block.
#[derive(Clone, Debug, Serialize)]
pub struct Sensitivity {
    pub field: String,
    pub blocks: Vec<BlockSensitivity>,
}

#[derive(Clone, Debug, Serialize)]
pub struct BlockSensitivity {
    pub block: usize,
    pub name: Option<String>,
    pub samples: usize,
    pub expectations: Vec<ExpectSensitivity>,
}

/// What the analysis needs of one expectation: its text, quantifier, confidence
/// and where it is judged.
pub(crate) struct Judging {
    pub text: String,
    pub quantifier: Quantifier,
    pub confidence: Option<f64>,
    pub on: Judged,
}

impl Judging {
    pub fn new(text: &str, quantifier: Quantifier, confidence: Option<f64>, on: Judged) -> Self {
        Judging {
            text: text.to_owned(),
            quantifier,
            confidence,
            on,
        }
    }
}

/// Each expectation's tallies on the field and the image (`None` where the
/// samples did not run) over a block's samples drawn from one population.
pub(crate) type Tallies = Vec<[Option<Tally>; 2]>;

/// (holds, lowest judged fraction) of expectation `e` with tallies `tallies`.
fn judge(e: &Judging, tallies: [Option<Tally>; 2]) -> (bool, f64) {
    let (holds, _) = sample_verdict(e.quantifier, e.confidence, e.on, tallies);
    let judged = |image: bool| match e.on {
        Judged::Both => true,
        Judged::Field => !image,
        Judged::Image => image,
    };
    let fraction = tallies
        .iter()
        .zip([false, true])
        .filter(|(_, image)| judged(*image))
        .filter_map(|(t, _)| *t)
        .map(|t| {
            let f = if t.n == 0 {
                1.0
            } else {
                t.succeeded as f64 / t.n as f64
            };
            // `none`: a sample succeeds when the clause does not hold for it.
            if matches!(
                e.quantifier,
                Quantifier::None | Quantifier::AtMostCount(_) | Quantifier::AtMostFraction(_)
            ) {
                1.0 - f
            } else {
                f
            }
        })
        .fold(1.0, f64::min);
    (holds, fraction)
}

/// One sampled block's analysis, field or volume alike: `run` draws and judges
/// the block's samples from a population (the same draws whatever it is).
pub(crate) fn analyse_block(
    variation: &Variation,
    noise: &Noise,
    expects: &[Judging],
    run: &dyn Fn(Variation, Noise) -> Tallies,
) -> Vec<ExpectSensitivity> {
    let full = run(*variation, *noise);
    let mut rows: Vec<Vec<QuantityRow>> = vec![Vec::new(); expects.len()];
    for (q, &(quantity, unit)) in QUANTITIES.iter().enumerate() {
        let Some(sigma) = get(variation, noise, q).filter(|&s| s > 0.0) else {
            continue;
        };
        let with = |s: f64| {
            let (v, n) = only(q, s);
            run(v, n)
        };
        let alone = with(sigma);
        for (k, row) in rows.iter_mut().enumerate() {
            let e = &expects[k];
            let (holds, fraction_alone) = judge(e, alone[k]);
            let holds_at = |s: f64| judge(e, with(s)[k]).0;
            // Bracket [lo holds, hi fails].
            let (mut lo, mut hi, mut at_least) = (0.0, sigma, false);
            if holds {
                lo = sigma;
                hi = 2.0 * sigma;
                while holds_at(hi) {
                    lo = hi;
                    if hi >= 16.0 * sigma {
                        at_least = true;
                        break;
                    }
                    hi *= 2.0;
                }
            } else if !holds_at(0.0) {
                row.push(QuantityRow {
                    quantity,
                    unit,
                    given: shown(q, sigma),
                    fraction_alone,
                    tolerance: None,
                    tolerance_at_least: false,
                });
                continue;
            }
            if !at_least {
                let width = hi - lo;
                while hi - lo > width / 64.0 {
                    let mid = 0.5 * (lo + hi);
                    if holds_at(mid) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
            }
            row.push(QuantityRow {
                quantity,
                unit,
                given: shown(q, sigma),
                fraction_alone,
                tolerance: Some(shown(q, lo)),
                tolerance_at_least: at_least,
            });
        }
    }
    expects
        .iter()
        .enumerate()
        .zip(rows)
        .map(|((k, e), quantities)| ExpectSensitivity {
            expectation: e.text.clone(),
            fraction: judge(e, full[k]).1,
            hurts_most: hurts_most(&quantities),
            quantities,
        })
        .collect()
}

/// The quantity that alone loses the most samples (the first of those with the
/// lowest success fraction), and none when no quantity alone loses any.
fn hurts_most(rows: &[QuantityRow]) -> Option<&'static str> {
    rows.iter()
        .min_by(|a, b| a.fraction_alone.total_cmp(&b.fraction_alone))
        .filter(|r| r.fraction_alone < 1.0)
        .map(|r| r.quantity)
}

/// Analyse every sampled block of a field.
pub fn analyse(field: &Field, model: &FieldModel, gray8: &[u8], cal: &Calibration) -> Sensitivity {
    let image = ImageField::new(field, gray8, cal);
    // The table the build's samples read (one for every run below: its tiles are
    // the same whoever builds them).
    let table = super::tabulated::wanted(field)
        .then(|| Table::for_robots(model, field.pixel_grid(), super::tabulated::robots(field)));
    let mut blocks = Vec::new();
    for (b, v) in field.verifies.iter().enumerate() {
        if v.samples.is_none() {
            continue;
        }
        let t = table.as_ref();
        let run = |variation: Variation, noise: Noise| {
            let w = Verify {
                variation,
                noise,
                ..v.clone()
            };
            let s = run_samples(field, model, t, &image, cal, &w, b, 0, &|| {});
            (0..v.expects.len())
                .map(|k| [tally(&s, k, false, None), tally(&s, k, true, None)])
                .collect()
        };
        let expects: Vec<Judging> = v
            .expects
            .iter()
            .map(|e| Judging::new(&e.text, e.quantifier, e.confidence, e.on))
            .collect();
        blocks.push(BlockSensitivity {
            block: b,
            name: v.name.clone(),
            samples: v.samples.unwrap_or(0),
            expectations: analyse_block(&v.variation, &v.noise, &expects, &run),
        });
    }
    Sensitivity {
        field: field.name.clone(),
        blocks,
    }
}

impl Sensitivity {
    /// A table for people.
    pub fn table(&self) -> String {
        let mut s = String::new();
        for b in &self.blocks {
            for e in &b.expectations {
                s += &format!(
                    "{}: verify {}: `{}`: {:.1} % of {} samples per start; hurts most: {}\n",
                    self.field,
                    b.name.as_deref().unwrap_or("(unnamed)"),
                    e.expectation,
                    100.0 * e.fraction,
                    b.samples,
                    e.hurts_most.unwrap_or("-")
                );
                for r in &e.quantities {
                    let tol = match r.tolerance {
                        None => "fails even without spread".to_string(),
                        Some(t) => format!(
                            "tolerance {}{} {}",
                            if r.tolerance_at_least { ">= " } else { "" },
                            crate::units::show(t),
                            r.unit
                        ),
                    };
                    s += &format!(
                        "  {:<15} {} {}: {:.1} % alone; {tol}\n",
                        r.quantity,
                        crate::units::show(r.given),
                        r.unit,
                        100.0 * r.fraction_alone
                    );
                }
            }
        }
        s
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("serialises") + "\n"
    }
}
