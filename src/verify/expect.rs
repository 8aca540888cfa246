//! Judging `expect` clauses against the simulated robots of their block. An
//! expectation holds only if it holds on the analytic field and on the image.

use serde::Serialize;

use super::run::{On, RobotRun};
use super::simulate::{Outcome, Pose, Trajectory};
use super::{collision, measure, visit};
use crate::resolve::program::{Edge, Exit, Expect, ExpectKind, Field, Judged, Quantifier, Visit};
use crate::source::Span;

#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct ExpectResult {
    pub text: String,
    pub passed: bool,
    pub detail: String,
    #[serde(skip)]
    pub span: Option<Span>,
}

/// Whether one robot satisfies the clause, and what was measured (for the detail).
pub(crate) fn holds(
    kind: &ExpectKind,
    start: Pose,
    t: &Trajectory,
    field: &Field,
) -> (bool, Option<f64>) {
    match *kind {
        ExpectKind::Arrive {
            within_um,
            target,
            by_s: Some(by),
        } => {
            let at = arrival_time(t, target, within_um);
            (at.is_some_and(|a| a <= by * (1.0 + 1e-12)), at)
        }
        ExpectKind::Arrive {
            within_um, target, ..
        } => {
            let d = if t.outcome == Outcome::Arrived {
                within_um.min(measure::closest(t, target))
            } else {
                measure::closest(t, target)
            };
            (d <= within_um * (1.0 + 1e-9), Some(d))
        }
        ExpectKind::NoWallContact => (t.outcome != Outcome::Wall, t.min_clearance),
        ExpectKind::Turned { angle, tol } => {
            ((t.turned - angle).abs() <= tol, Some(t.turned.to_degrees()))
        }
        ExpectKind::Returns { tol_um } => {
            let away = measure::returns_away(tol_um, field.robot.width_um);
            let d = measure::return_distance(t, start, away);
            (d.is_some_and(|d| d <= tol_um), d)
        }
        ExpectKind::Period { period_s, tol_s } => {
            let p = measure::period(t);
            (p.is_some_and(|p| (p - period_s).abs() <= tol_s), p)
        }
        ExpectKind::LeavesFrame => (t.outcome == Outcome::LeftFrame, None),
        ExpectKind::LeavesBy(Exit::Edge(edge)) => (
            t.outcome == Outcome::LeftFrame && exit_edge(t, field) == edge,
            None,
        ),
        ExpectKind::LeavesBy(Exit::Region { region, exit }) => {
            let r = &field.regions[region];
            let sides: Vec<usize> = r.exits.iter().map(|x| x.side).collect();
            let through = crate::geometry::nearest_exit(&r.polygon, &sides, [t.end.x, t.end.y]);
            (t.outcome == Outcome::Exited && through == Some(exit), None)
        }
        ExpectKind::Visit { ref stops } => {
            let times = visit::visit_times(t, &chain(stops));
            let all = times.iter().all(Option::is_some);
            (all, times.last().copied().flatten())
        }
        // A judgement of robots together: `judge` over every pair of a block's
        // robots, `sample::judge_set` over a sample set's.
        ExpectKind::NoCollision { .. } => (true, None),
    }
}

/// How near a robot that never met a timed expectation came: for `arrive … by`,
/// its closest approach to the target; for `visit`, to the first stop it missed
/// (after meeting the one before). `None` for the other expectations, whose
/// measure already says it.
fn missed_by(kind: &ExpectKind, t: &Trajectory) -> Option<f64> {
    match *kind {
        ExpectKind::Arrive {
            target,
            by_s: Some(_),
            ..
        } => Some(measure::closest(t, target)),
        ExpectKind::Visit { ref stops } => {
            let stops = chain(stops);
            measure::missed_by(t, &stops, &visit::visit_times(t, &stops))
        }
        _ => None,
    }
}

/// A `visit … then …` chain as (point, distance) stops.
pub fn chain(stops: &[Visit]) -> Vec<visit::Stop> {
    stops.iter().map(|s| (s.point, s.within_um)).collect()
}

/// When a robot first came within `within_um` of `target`: its arrival event if it
/// arrived there, else the first entry found along its path.
pub fn arrival_time(t: &Trajectory, target: [f64; 2], within_um: f64) -> Option<f64> {
    if t.outcome == Outcome::Arrived {
        return Some(t.t_end);
    }
    visit::visit_times(t, &[(target, within_um)])[0]
}

/// `no collision within D` on one field: for each robot, whether it stays clear of
/// every other robot of the block, and its closest approach to one.
fn collisions(
    runs: &[RobotRun],
    on: On,
    within_um: f64,
    field: &Field,
) -> Vec<(bool, Option<f64>)> {
    let duration = runs.iter().map(|r| r.duration_s).fold(0.0, f64::max);
    let dt = collision::track_dt(within_um, field.robot.speed_um_per_s, duration);
    let tracks: Vec<_> = runs.iter().map(|r| measure::track(r.on(on), dt)).collect();
    let tracks: Vec<&collision::Track> = tracks.iter().map(|k| k.as_ref()).collect();
    collision::approaches(&tracks, within_um)
        .into_iter()
        .map(|a| (a.clear(), a.nearest))
        .collect()
}

/// The frame edge nearest to where the robot stopped.
pub fn exit_edge(t: &Trajectory, field: &Field) -> Edge {
    let [x0, x1, y0, y1] = field.extent_um;
    let (x, y) = (t.end.x, t.end.y);
    [
        (x - x0, Edge::Left),
        (x1 - x, Edge::Right),
        (y1 - y, Edge::Top),
        (y - y0, Edge::Bottom),
    ]
    .into_iter()
    .min_by(|a, b| a.0.total_cmp(&b.0))
    .map_or(Edge::Left, |e| e.1)
}

fn quantified(q: Quantifier, passed: usize, total: usize) -> bool {
    match q {
        Quantifier::All => passed == total,
        Quantifier::None => passed == 0,
        Quantifier::AtLeastCount(n) => passed as u64 >= n,
        Quantifier::AtLeastFraction(f) => passed as f64 >= f * total as f64 - 1e-9,
        Quantifier::AtMostCount(n) => passed as u64 <= n,
        Quantifier::AtMostFraction(f) => passed as f64 <= f * total as f64 + 1e-9,
    }
}

fn unit_of(kind: &ExpectKind) -> &'static str {
    match kind {
        ExpectKind::Turned { .. } => "deg",
        ExpectKind::Period { .. } | ExpectKind::Visit { .. } => "s",
        ExpectKind::Arrive { by_s: Some(_), .. } => "s",
        _ => "um",
    }
}

pub fn judge(e: &Expect, runs: &[RobotRun], field: &Field) -> ExpectResult {
    let mut passed = true;
    let mut parts = Vec::new();
    for on in [On::Field, On::Image] {
        let results: Vec<(bool, Option<f64>)> = match e.kind {
            ExpectKind::NoCollision { within_um } => collisions(runs, on, within_um, field),
            _ => runs
                .iter()
                .map(|r| holds(&e.kind, r.start, r.on(on), field))
                .collect(),
        };
        let ok = results.iter().filter(|r| r.0).count();
        let here = quantified(e.quantifier, ok, runs.len());
        let judged = match e.on {
            Judged::Both => true,
            Judged::Field => on == On::Field,
            Judged::Image => on == On::Image,
        };
        if judged {
            passed &= here;
        }
        let values: Vec<f64> = results
            .iter()
            .filter_map(|r| r.1)
            .filter(|v| v.is_finite())
            .collect();
        // Robots that failed with nothing measured (never arrived, a stop never
        // visited): how near they came says whether the design is close.
        let misses: Vec<f64> = runs
            .iter()
            .zip(&results)
            .filter(|(_, r)| !r.0 && r.1.is_none())
            .filter_map(|(run, _)| missed_by(&e.kind, run.on(on)))
            .collect();
        let range = match (
            values.iter().copied().reduce(f64::min),
            values.iter().copied().reduce(f64::max),
        ) {
            (Some(a), Some(_)) if matches!(e.kind, ExpectKind::NoWallContact) => {
                format!(", min clearance {a:.1} um")
            }
            (Some(a), Some(_)) if matches!(e.kind, ExpectKind::NoCollision { .. }) => {
                format!(", closest approach {a:.1} um")
            }

            (Some(a), Some(b)) if (a - b).abs() < 1e-9 * a.abs().max(1.0) => {
                format!(", measured {a:.3} {}", unit_of(&e.kind))
            }
            (Some(a), Some(b)) => format!(", measured {a:.3} … {b:.3} {}", unit_of(&e.kind)),
            _ => String::new(),
        };
        let range = match (
            misses.iter().copied().reduce(f64::min),
            misses.iter().copied().reduce(f64::max),
        ) {
            (Some(a), Some(b)) => {
                let who = if values.is_empty() {
                    ""
                } else {
                    " the others'"
                };
                if (a - b).abs() < 1e-9 * a.abs().max(1.0) {
                    format!("{range},{who} closest approach {a:.1} um")
                } else {
                    format!("{range},{who} closest approach {a:.1} … {b:.1} um")
                }
            }
            _ => range,
        };
        let note = if judged { "" } else { " (not judged)" };
        parts.push(format!(
            "{ok}/{} robots on the {}{range}{note}",
            runs.len(),
            on.name()
        ));
    }
    ExpectResult {
        text: e.text.clone(),
        passed,
        detail: parts.join("; "),
        span: Some(e.span),
    }
}

/// Judge expectation `k` of a block with `samples` on all its samples: the
/// quantifier counts samples (`all`: every sample, `at least 90 %`: the fraction),
/// and `with confidence C` asks the Wilson interval at level C to lie above the
/// fraction. A sample whose integration failed counts against the expectation.
pub fn judge_samples(e: &Expect, k: usize, s: &super::sample::Sampled) -> ExpectResult {
    let tallies = [
        super::sample::tally(s, k, false, None),
        super::sample::tally(s, k, true, None),
    ];
    let (passed, detail) = sample_verdict(e.quantifier, e.confidence, e.on, tallies);
    ExpectResult {
        text: e.text.clone(),
        passed,
        detail,
        span: Some(e.span),
    }
}

/// Whether one tally meets the quantifier (and the confidence).
fn sample_holds(q: Quantifier, confidence: Option<f64>, t: super::sample::Tally) -> bool {
    // Failed integrations and robots that did not move are unknown outcomes:
    // against `none` and `at most` they count as doing it.
    let ok = t.succeeded;
    let unknown = t.failed + t.still;
    match q {
        Quantifier::All => ok == t.n,
        Quantifier::None => ok + unknown == 0,
        Quantifier::AtLeastCount(c) => ok >= c,
        Quantifier::AtMostCount(c) => ok + unknown <= c,
        Quantifier::AtMostFraction(f) => (ok + unknown) as f64 <= f * t.n as f64 + 1e-9,
        Quantifier::AtLeastFraction(f) => match confidence {
            None => ok as f64 >= f * t.n as f64 - 1e-9,
            Some(c) => t.n > 0 && super::wilson::interval(ok, t.n, c)[0] >= f,
        },
    }
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// The verdict and detail of an expectation over samples, from its tallies on the
/// field and the image (`None`: not simulated there). A pure function of counts, so
/// `stmc merge` recomputes it from the partial reports' counts.
pub fn sample_verdict(
    q: Quantifier,
    confidence: Option<f64>,
    on: Judged,
    tallies: [Option<super::sample::Tally>; 2],
) -> (bool, String) {
    let mut passed = true;
    let mut parts = Vec::new();
    for (t, place) in tallies.into_iter().zip([On::Field, On::Image]) {
        let Some(t) = t else { continue };
        let judged = match on {
            Judged::Both => true,
            Judged::Field => place == On::Field,
            Judged::Image => place == On::Image,
        };
        let here = sample_holds(q, confidence, t);
        if judged {
            passed &= here;
        }
        let mut part = format!("{}/{} samples on the {}", t.succeeded, t.n, place.name());
        if t.n > 0 {
            let ci = super::wilson::interval(t.succeeded, t.n, 0.95);
            part.push_str(&format!(
                " ({}, 95 % CI {} … {})",
                pct(t.succeeded as f64 / t.n as f64),
                pct(ci[0]),
                pct(ci[1])
            ));
            if let (Some(c), Quantifier::AtLeastFraction(f)) = (confidence, q) {
                let lo = super::wilson::interval(t.succeeded, t.n, c)[0];
                part.push_str(&format!(
                    ", lower bound at {} confidence {} {} {}",
                    pct(c),
                    pct(lo),
                    if lo >= f { ">=" } else { "<" },
                    pct(f)
                ));
            }
        }
        if t.failed > 0 {
            part.push_str(&format!(
                ", {} failed to integrate (counted against)",
                t.failed
            ));
        }
        if t.still > 0 {
            part.push_str(&format!(
                ", {} stopped at the time limit before moving a body width (counted against: the verdict would hold at t = 0)",
                t.still
            ));
        }
        if !judged {
            part.push_str(" (not judged)");
        }
        parts.push(part);
    }
    (passed, parts.join("; "))
}
