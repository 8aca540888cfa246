//! Stage 6, verify: simulate robots through a field and judge the `expect` clauses.
//!
//! The robot models and outcomes are written here; the integrator (Dormand–Prince
//! 5(4), dense output, events) is the `ode` crate in `crates/ode`.

pub mod clipped_cell;
pub mod collision;
pub mod expect;
pub mod gradient;
pub mod image_field;
pub mod laws;
pub mod measure;
pub mod noise;
pub mod profile_period;
pub mod rng;
pub mod robot;
pub mod run;
pub mod sample;
pub mod scene;
pub mod sensitivity;
pub mod simulate;
pub mod tabulated;
pub mod ticks;
pub mod timed;
#[doc(hidden)]
pub mod turn180_robots;
pub mod variation;
pub mod visit;
pub mod volume;
pub mod wilson;

/// Non-lens fields for the unit tests here; the library's metrics are tested
/// compiled, in `tests/physics.rs`.
#[cfg(test)]
mod fixtures;

use crate::place::FieldModel;
use crate::projector::Calibration;
use crate::resolve;
use crate::resolve::program::{Field, Program};
pub use expect::ExpectResult;
pub use laws::Law;
pub use run::{On, RobotRun};

/// Everything verification found for one field.
#[derive(Clone, Debug, Default)]
pub struct Verification {
    pub robots: Vec<RobotRun>,
    pub expectations: Vec<ExpectResult>,
    pub laws: Vec<Law>,
    /// How faithfully the image robots see the design's gradient.
    pub gradient: gradient::GradientError,
    /// The samples of blocks with `samples N`, block by block.
    pub sampled: Vec<sample::Sampled>,
    /// The ids of each block's nominal robots.
    pub blocks: Vec<std::ops::Range<usize>>,
}

/// Run every verify block of a field on the analytic field and on its 8-bit image.
/// `tick` is called once per finished robot or sample.
pub fn verify(
    program: &Program,
    field: &Field,
    model: &FieldModel,
    gray8: &[u8],
    cal: &Calibration,
    tick: &(dyn Fn() + Sync),
) -> Verification {
    verify_observed(program, field, model, gray8, cal, tick, &|_| tick())
}

/// [`verify`], calling `tick` per nominal robot and `sample` per sample, with
/// whether it met its block's expectations ([`ticks::sample_ok`]).
pub fn verify_observed(
    program: &Program,
    field: &Field,
    model: &FieldModel,
    gray8: &[u8],
    cal: &Calibration,
    tick: &(dyn Fn() + Sync),
    sample: &(dyn Fn(bool) + Sync),
) -> Verification {
    let image = image_field::ImageField::new(field, gray8, cal);
    // Many robots share one table of the regions' field, built as they reach it
    // (`tabulated.rs`); a few map their own points.
    let table = tabulated::wanted(field)
        .then(|| tabulated::Table::for_robots(model, field.pixel_grid(), tabulated::robots(field)));
    let mut out = Verification {
        gradient: gradient::gradient_error(field, model, &image, cal),
        ..Verification::default()
    };
    for (b, v) in field.verifies.iter().enumerate() {
        let runs = run::run_block_with(
            field,
            model,
            table.as_ref(),
            &image,
            cal,
            v,
            out.robots.len(),
            tick,
        );
        out.blocks
            .push(out.robots.len()..out.robots.len() + runs.len());
        if v.samples.is_some() {
            // Judged on the samples; the nominal robots are shown and reported.
            let each = |f: &sample::SampleResult, i: Option<&sample::SampleResult>| {
                sample(ticks::sample_ok(v, f, i));
            };
            let first = out.robots.len();
            let s = sample::run_samples_observed(
                field,
                model,
                table.as_ref(),
                &image,
                cal,
                v,
                b,
                first,
                &each,
            );
            out.expectations
                .extend(judge_block(v, Some(&s), &runs, field));
            out.sampled.push(s);
        } else {
            out.expectations.extend(judge_block(v, None, &runs, field));
        }
        out.laws
            .extend(laws::laws(program, field, model, cal, v, &runs));
        out.robots.extend(runs);
    }
    out
}

/// A block's expectations: on its samples when it has them (the nominal robots
/// shown beside), else on its robots, never passing on a robot that failed.
pub(crate) fn judge_block(
    v: &resolve::program::Verify,
    sampled: Option<&sample::Sampled>,
    runs: &[RobotRun],
    field: &Field,
) -> Vec<ExpectResult> {
    match sampled {
        Some(s) => v
            .expects
            .iter()
            .enumerate()
            .map(|(k, e)| expect::judge_samples(e, k, s))
            .collect(),
        None => v
            .expects
            .iter()
            .map(|e| not_on_failures(e, expect::judge(e, runs, field), runs, field.robot.width_um))
            .collect(),
    }
}

/// An expectation judged on a robot whose integration failed fails, whatever the
/// rest says: the path it would be judged on stops short. So does one judged on a
/// robot that ran out of time before it moved a body width: `no wall contact`,
/// `turned 0 within …` or `none leave frame` would hold for it at t = 0, which says
/// nothing about the design.
fn not_on_failures(
    e: &resolve::program::Expect,
    mut r: ExpectResult,
    runs: &[RobotRun],
    width_um: f64,
) -> ExpectResult {
    let mut why = Vec::new();
    let mut short = Vec::new();
    for on in [On::Field, On::Image] {
        let judged = match e.on {
            resolve::program::Judged::Both => true,
            resolve::program::Judged::Field => on == On::Field,
            resolve::program::Judged::Image => on == On::Image,
        };
        if !judged {
            continue;
        }
        for run in runs {
            let t = run.on(on);
            if let Some(reason) = run::failure_reason(t.outcome) {
                why.push(format!("robot {} on the {}: {reason}", run.id, on.name()));
            } else if run::did_not_move(t, width_um) {
                short.push(format!(
                    "robot {} on the {} moved {} um in its {} s",
                    run.id,
                    on.name(),
                    crate::units::show(t.path_length),
                    crate::units::show(t.t_end)
                ));
            }
        }
    }
    if !why.is_empty() {
        r.passed = false;
        r.detail = format!(
            "{}; fails: integration failed for {}",
            r.detail,
            why.join(", ")
        );
    }
    if !short.is_empty() {
        r.passed = false;
        r.detail = format!(
            "{}; fails: {}, less than its width ({} um) before its time limit: the verdict would hold at t = 0 (give it longer: `for T`)",
            r.detail,
            short.join(", "),
            crate::units::show(width_um)
        );
    }
    r
}

/// How many robots a field's verify blocks start, samples (of this partition)
/// included (for a progress bar).
/// The samples among [`robot_count`]: this partition's share, exactly (part K of
/// N runs the samples whose ordinal is K - 1 modulo N).
pub fn sample_count(field: &Field) -> usize {
    field
        .verifies
        .iter()
        .map(|v| {
            let starts: usize = v.groups.iter().map(|g| g.starts.len()).sum();
            let all = starts * v.samples.unwrap_or(0);
            match v.partition {
                Some([k, n]) if n > 0 => (all + n as usize - k as usize) / n as usize,
                _ => all,
            }
        })
        .sum()
}

pub fn robot_count(field: &Field) -> usize {
    field
        .verifies
        .iter()
        .map(|v| {
            let starts: usize = v.groups.iter().map(|g| g.starts.len()).sum();
            let n = v.partition.map_or(1, |p| p[1]);
            let samples = (starts * v.samples.unwrap_or(0)).div_ceil(n.max(1) as usize);
            starts + samples
        })
        .sum()
}
