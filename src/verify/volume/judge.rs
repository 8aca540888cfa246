//! A volume's verify blocks: every robot simulated (in parallel, results in
//! order) on the analytic field and on the slices as emitted, every expectation
//! judged on both (or on the one its `on field` / `on image` names). A robot whose integration failed, or that
//! never moved a body width, is an unknown outcome: it counts against `all` and
//! `at least`, and as doing it against `none` and `at most`.

use rayon::prelude::*;
use serde::Serialize;

use super::robot::Model3;
use super::sample;
use super::simulate::{Outcome3, Queries3, Trajectory3, simulate3_with};
use super::voxels::VoxelField;
use crate::place::volume::VolumeModel;
use crate::resolve::program::{Footprint, Judged, Model, Quantifier};
use crate::resolve::volume::{Expect3, ExpectKind3, Start3, Vec3, Verify3, Volume};
use crate::verify::expect::ExpectResult;
use crate::verify::measure::returns_away;
use crate::verify::run::On;
use crate::verify::sample::{Arrival, SampleStats};

// Points and headings of the report are JSON arrays `[x, y, z]` (not `Vec3`).
/// Where one robot ended, on one of the two fields.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct VolumeRun {
    /// End position, µm.
    pub end: [f64; 3],
    /// End heading (unit vector).
    pub end_heading: [f64; 3],
    /// Simulated time, s.
    pub t_end: f64,
    /// `timeout` (ran its time), `arrived`, `left volume`, or `failed: …`.
    pub outcome: String,
    /// Angle between start and end headings, degrees.
    pub turned_deg: f64,
    /// With `samples N`: each expectation over this start's samples here.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    #[schemars(default)]
    pub samples: Vec<SampleStats>,
    /// With `samples N` and `arrive`: when the samples that arrived did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arrival_s: Option<Arrival>,
    #[serde(skip)]
    pub path: Vec<(f64, Vec3)>,
}

/// One robot of a block, as the report shows it: its run on the analytic field
/// (`end` … `turned_deg`) and on the slices as emitted (`image`).
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct VolumeRobot {
    /// Start position, µm.
    pub start: [f64; 3],
    /// Start heading (unit vector).
    pub heading: [f64; 3],
    /// On the analytic field.
    #[serde(flatten)]
    pub field: VolumeRun,
    /// The same robot on the emitted 16-bit slices, read back trilinearly.
    pub image: VolumeRun,
    /// The outcomes on the field and on the image differ.
    pub differs: bool,
}

impl VolumeRobot {
    pub fn on(&self, on: On) -> &VolumeRun {
        match on {
            On::Field => &self.field,
            On::Image => &self.image,
        }
    }
}

#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct VolumeBlock {
    pub name: Option<String>,
    /// `geodesic` or `finite`.
    pub model: String,
    /// `samples N`: each start drawn N times; the expectations count samples.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub samples_per_start: Option<usize>,
    pub robots: Vec<VolumeRobot>,
    pub expectations: Vec<ExpectResult>,
    /// With `samples N`: every sample's outcome and the drawn paths (not in the
    /// report itself: its statistics are, per robot).
    #[serde(skip)]
    pub sampled: Option<sample::Sampled3>,
}

/// One robot simulated on both fields.
pub(super) struct Run3 {
    start: Start3,
    field: Trajectory3,
    image: Trajectory3,
}

impl Run3 {
    fn on(&self, on: On) -> &Trajectory3 {
        match on {
            On::Field => &self.field,
            On::Image => &self.image,
        }
    }
}

/// The angle between two unit vectors, robust near 0 and pi.
pub fn angle_between(a: Vec3, b: Vec3) -> f64 {
    a.cross(&b).norm().atan2(a.dot(&b))
}

/// Integrator settings for the robots of a block. In uniform light the error
/// estimate is zero and steps grow without bound: a robot must not step over a
/// lens, nor over a target it could reach (a quarter of the smallest feature, or
/// the arrival distance, at the robot's full speed).
pub fn ode_options(vol: &Volume, v: &Verify3) -> ode::dopri::Options {
    let arrive = v.expects.iter().filter_map(|e| match e.kind {
        ExpectKind3::Arrive { within_um, .. } => Some(4.0 * within_um),
        _ => None,
    });
    let length = arrive.fold(feature_length(vol), f64::min);
    ode::dopri::Options {
        rtol: 1e-9,
        atol: 1e-9,
        max_steps: 1_000_000,
        max_step: 0.25 * length / vol.robot.speed_um_per_s.max(1e-300),
        ..Default::default()
    }
}

/// The smallest length of the volume: its shortest side, or its smallest lens
/// or scale.
pub fn feature_length(vol: &Volume) -> f64 {
    let side = vol
        .extent_um
        .iter()
        .map(|e| e[1] - e[0])
        .fold(f64::INFINITY, f64::min);
    vol.placements
        .iter()
        .map(|p| match p.footprint {
            Footprint::Disk(c) | Footprint::Band(c) => c * p.size,
            Footprint::Whole => p.size,
        })
        .fold(side, f64::min)
}

/// Simulate and judge every verify block of `vol`, each robot on the analytic
/// `field` and on `image` (the slices as emitted); `white` is the intensity that
/// drives a robot at its full `speed` (the brightest voxel centre).
pub fn run_volume(
    vol: &Volume,
    field: &VolumeModel,
    image: &VoxelField,
    white: f64,
) -> Vec<VolumeBlock> {
    let k = vol.robot.speed_um_per_s / white;
    vol.verifies
        .iter()
        .map(|v| run_block(vol, v, field, image, k))
        .collect()
}

/// What every robot of a block is simulated with: its model, integrator
/// settings, stop and what its expectations measure.
pub struct Setup {
    pub model: Model3,
    pub opts: ode::dopri::Options,
    pub image_opts: ode::dopri::Options,
    /// What the expectations ask of each run (it stops at the first `arrive`),
    /// as a sampled robot's: without its path.
    pub q: Queries3,
    /// Per expectation: its index among the targets and among the aways.
    pub index: Vec<(usize, usize)>,
    /// Every start of the block with its time limit, in order.
    pub jobs: Vec<(Start3, f64)>,
}

impl Setup {
    pub fn new(vol: &Volume, v: &Verify3, k: f64) -> Setup {
        let model = match v.model {
            Model::Geodesic => Model3::geodesic(k),
            Model::Finite => Model3::finite(k, 0.5 * vol.robot.width_um),
        };
        let targets = v
            .expects
            .iter()
            .filter_map(|e| match e.kind {
                ExpectKind3::Arrive { target, .. } => Some(target),
                _ => None,
            })
            .collect();
        let aways = v
            .expects
            .iter()
            .filter_map(|e| match e.kind {
                ExpectKind3::Returns { tol_um } => Some(returns_away(tol_um, vol.robot.width_um)),
                _ => None,
            })
            .collect();
        let (mut ti, mut ai) = (0, 0);
        let index = v
            .expects
            .iter()
            .map(|e| {
                let here = (ti, ai);
                match e.kind {
                    ExpectKind3::Arrive { .. } => ti += 1,
                    ExpectKind3::Returns { .. } => ai += 1,
                    _ => {}
                }
                here
            })
            .collect();
        let jobs = v
            .groups
            .iter()
            .flat_map(|g| g.starts.iter().map(move |s| (*s, g.duration_s)))
            .collect();
        let opts = ode_options(vol, v);
        let image_opts = super::kinks::image_options(vol, &model, &opts);
        // As in a field, a robot stops when it reaches the block's first target.
        let stop = v.expects.iter().find_map(|e| match e.kind {
            ExpectKind3::Arrive { within_um, target } => Some((target, within_um)),
            _ => None,
        });
        let period = v
            .expects
            .iter()
            .any(|e| matches!(e.kind, ExpectKind3::Period { .. }));
        Setup {
            model,
            opts,
            image_opts,
            // Sampled robots are judged; only the first few of each start are
            // drawn (`sample::run_samples3` keeps their field paths).
            q: Queries3 {
                stop,
                targets,
                aways,
                period,
                skip_path: true,
            },
            index,
            jobs,
        }
    }
}

fn run_block(
    vol: &Volume,
    v: &Verify3,
    field: &VolumeModel,
    image: &VoxelField,
    k: f64,
) -> VolumeBlock {
    let su = Setup::new(vol, v, k);
    let (model, opts, image_opts) = (&su.model, &su.opts, &su.image_opts);
    // The block's own robots are drawn (the paths picture) and their paths read
    // by the laws.
    let q = &Queries3 {
        skip_path: false,
        ..su.q.clone()
    };
    let runs: Vec<Run3> = su
        .jobs
        .par_iter()
        .map(|&(s, t)| Run3 {
            start: s,
            field: simulate3_with(model, field, s, t, opts, q, None),
            image: simulate3_with(model, image, s, t, image_opts, q, None),
        })
        .collect();
    let width = vol.robot.width_um;
    // With samples the expectations count samples; the nominal robots are
    // simulated and reported, not judged (as in a field).
    let sampled = v
        .samples
        .map(|n| sample::run_samples3(vol, v, &su, field, image, n));
    let expectations = v
        .expects
        .iter()
        .enumerate()
        .map(|(k, e)| match &sampled {
            Some(s) => sample::judge_samples3(e, k, s),
            None => judge(e, &runs, width, su.index[k].0, su.index[k].1),
        })
        .collect();
    let texts: Vec<String> = v.expects.iter().map(|e| e.text.clone()).collect();
    VolumeBlock {
        name: v.name.clone(),
        model: match v.model {
            Model::Geodesic => "geodesic".into(),
            Model::Finite => "finite".into(),
        },
        samples_per_start: v.samples,
        robots: runs
            .into_iter()
            .enumerate()
            .map(|(i, r)| {
                let differs = r.field.outcome != r.image.outcome;
                let mut field = report_run(r.start, r.field);
                let mut image = report_run(r.start, r.image);
                if let Some(s) = &sampled {
                    (field.samples, field.arrival_s) = s.stats(&texts, i, false);
                    (image.samples, image.arrival_s) = s.stats(&texts, i, true);
                }
                VolumeRobot {
                    start: r.start.pos.into(),
                    heading: r.start.heading.normalize().into(),
                    differs,
                    field,
                    image,
                }
            })
            .collect(),
        expectations,
        sampled,
    }
}

fn report_run(s: Start3, t: Trajectory3) -> VolumeRun {
    VolumeRun {
        end: t.end.pos.into(),
        end_heading: t.end.heading.into(),
        t_end: t.t_end,
        outcome: match t.outcome {
            Outcome3::Timeout => "timeout".into(),
            Outcome3::LeftVolume => "left volume".into(),
            Outcome3::Arrived => "arrived".into(),
            Outcome3::Failed(s) => format!("failed: {s:?}"),
        },
        turned_deg: angle_between(s.heading.normalize(), t.end.heading).to_degrees(),
        samples: Vec::new(),
        arrival_s: None,
        path: t.path,
    }
}

/// Whether a robot's outcome is unknown: its integration failed, or it never got
/// a body width from its start (the verdict would hold at t = 0).
fn unknown(t: &Trajectory3, width: f64) -> bool {
    matches!(t.outcome, Outcome3::Failed(_)) || still(t, width)
}

/// It never got a body width from its start.
pub(super) fn still(t: &Trajectory3, width: f64) -> bool {
    t.farthest.is_nan() || t.farthest < width
}

/// Whether expectation `e` holds for one robot started at `s` whose run on one
/// field is `t` (`target`, `away`: the expectation's index among the block's
/// targets and aways), and what was measured.
pub(super) fn holds(
    e: &Expect3,
    s: &Start3,
    t: &Trajectory3,
    target: usize,
    away: usize,
) -> (bool, Option<f64>) {
    match e.kind {
        ExpectKind3::Arrive { within_um, .. } => {
            // The stop event lands on the arrival distance itself.
            let d = t.closest[target];
            let d = if t.outcome == Outcome3::Arrived && target == 0 {
                d.min(within_um)
            } else {
                d
            };
            (d <= within_um * (1.0 + 1e-9), Some(d))
        }
        ExpectKind3::Turned { angle, tol } => {
            let a = angle_between(s.heading.normalize(), t.end.heading);
            ((a - angle).abs() <= tol, Some(a.to_degrees()))
        }
        ExpectKind3::Returns { tol_um } => {
            let d = t.returns[away];
            (d.is_some_and(|d| d <= tol_um), d)
        }
        ExpectKind3::Period { period_s, tol_s } => {
            let p = t.period;
            (p.is_some_and(|p| (p - period_s).abs() <= tol_s), p)
        }
        ExpectKind3::LeavesVolume => (t.outcome == Outcome3::LeftVolume, None),
    }
}

/// Judge one expectation on the field and on the image; it passes when it holds
/// wherever it is judged (`on field`, `on image`, or by default both), as in a field.
fn judge(e: &Expect3, runs: &[Run3], width: f64, target: usize, away: usize) -> ExpectResult {
    let mut passed = true;
    let mut parts = Vec::new();
    for on in [On::Field, On::Image] {
        let (here, detail) = judge_on(e, runs, on, width, target, away);
        let judged = match e.on {
            Judged::Both => true,
            Judged::Field => on == On::Field,
            Judged::Image => on == On::Image,
        };
        if judged {
            passed &= here;
        }
        let note = if judged { "" } else { " (not judged)" };
        parts.push(format!("{detail}{note}"));
    }
    ExpectResult {
        text: e.text.clone(),
        passed,
        detail: parts.join("; "),
        span: Some(e.span),
    }
}

/// Whether the expectation holds on one field, and what was measured there.
fn judge_on(
    e: &Expect3,
    runs: &[Run3],
    on: On,
    width: f64,
    target: usize,
    away: usize,
) -> (bool, String) {
    let mut ok = 0usize;
    let mut unknowns = 0usize;
    let mut values = Vec::new();
    for r in runs {
        let (s, t) = (&r.start, r.on(on));
        if unknown(t, width) {
            unknowns += 1;
            continue;
        }
        let (holds, value) = holds(e, s, t, target, away);
        ok += usize::from(holds);
        values.extend(value.filter(|v| v.is_finite()));
    }
    let n = runs.len();
    let passed = match e.quantifier {
        Quantifier::All => ok == n,
        Quantifier::None => ok + unknowns == 0,
        Quantifier::AtLeastCount(c) => ok as u64 >= c,
        Quantifier::AtLeastFraction(f) => ok as f64 >= f * n as f64 - 1e-9,
        Quantifier::AtMostCount(c) => (ok + unknowns) as u64 <= c,
        Quantifier::AtMostFraction(f) => (ok + unknowns) as f64 <= f * n as f64 + 1e-9,
    };
    let unit = match e.kind {
        ExpectKind3::Turned { .. } => "deg",
        ExpectKind3::Period { .. } => "s",
        _ => "um",
    };
    let range = match (
        values.iter().copied().reduce(f64::min),
        values.iter().copied().reduce(f64::max),
    ) {
        (Some(a), Some(b)) if (a - b).abs() < 1e-9 * a.abs().max(1.0) => {
            format!(", measured {a:.3} {unit}")
        }
        (Some(a), Some(b)) => format!(", measured {a:.3} … {b:.3} {unit}"),
        _ => String::new(),
    };
    let unk = if unknowns > 0 {
        format!(", {unknowns} unknown (failed or did not move)")
    } else {
        String::new()
    };
    (
        passed,
        format!("{ok}/{n} robots on the {}{range}{unk}", on.name()),
    )
}
