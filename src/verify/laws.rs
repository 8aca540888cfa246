//! The laws table: what metrics promise (`law` items in `.stm`, docs/physics.md §4)
//! compared with the simulated robots. A law applies only where the field is that
//! metric alone (or, for `turns`, only lenses that promise a turn). Bouguer's
//! invariant is checked for any radially symmetric metric alone. Nothing here names
//! a lens.

use serde::Serialize;

use super::measure;
use super::profile_period;
use super::run::RobotRun;
use super::simulate::Outcome;
use crate::eval::fold;
use crate::ir::{Code, Local};
use crate::place::FieldModel;
use crate::projector::Calibration;
use crate::resolve::program::{
    ExpectKind, Field, Footprint, LawKind, Metric, Placed, Program, Verify,
};

#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct Law {
    pub law: String,
    pub robot: usize,
    pub predicted: f64,
    pub simulated: f64,
    pub rel_err: f64,
}

impl Law {
    /// A row: what the law predicts for a robot, what it did, their relative error.
    pub fn new(law: &str, robot: usize, predicted: f64, simulated: f64) -> Law {
        Law {
            law: law.to_string(),
            robot,
            predicted,
            simulated,
            rel_err: (simulated - predicted).abs() / predicted.abs().max(1e-300),
        }
    }
}

/// How far a row may depart from its law before the build warns: well above what
/// finite-width robots and the integrator give in the examples (at most 3 %),
/// far below a law that does not hold (a wrong `converges` is off by 100 %).
pub const BROKEN: f64 = 0.1;

/// A stated law that robots break: its rows, and how many are off by more than
/// [`BROKEN`], the worst relative error (NaN if a row's is).
pub struct Broken {
    pub law: String,
    pub rows: usize,
    pub off: usize,
    pub worst: f64,
}

/// The laws of `law` items (not Bouguer's invariant, which no program states and
/// which is near zero for robots aimed at the centre) that some robot breaks, in
/// the table's order.
pub fn broken(laws: &[Law]) -> Vec<Broken> {
    let mut out: Vec<Broken> = Vec::new();
    for l in laws.iter().filter(|l| !l.law.contains("Bouguer")) {
        let i = match out.iter().position(|b| b.law == l.law) {
            Some(i) => i,
            None => {
                out.push(Broken {
                    law: l.law.clone(),
                    rows: 0,
                    off: 0,
                    worst: 0.0,
                });
                out.len() - 1
            }
        };
        let b = &mut out[i];
        b.rows += 1;
        // NaN is off too, and the worst (`f64::max` would drop it).
        if l.rel_err.is_nan() || l.rel_err > BROKEN {
            b.off += 1;
            if b.worst.is_nan() || l.rel_err.is_nan() {
                b.worst = f64::NAN;
            } else {
                b.worst = b.worst.max(l.rel_err);
            }
        }
    }
    out.retain(|b| b.off > 0);
    out
}

/// Bouguer's invariant `n(r) r sin(psi)` about `c` at a pose.
fn bouguer(model: &FieldModel, c: [f64; 2], x: f64, y: f64, heading: f64) -> f64 {
    let n = model.index([x, y]);
    n * ((x - c[0]) * heading.sin() - (y - c[1]) * heading.cos())
}

pub fn laws(
    program: &Program,
    field: &Field,
    model: &FieldModel,
    cal: &Calibration,
    v: &Verify,
    runs: &[RobotRun],
) -> Vec<Law> {
    let k = field.robot.speed_um_per_s / cal.white * field.background;
    let mut out = Vec::new();
    if !field.regions.is_empty() {
        return out;
    }
    let metric = |i: usize| &program.metrics[field.placements[i].metric];
    if let [only] = field.placements.as_slice() {
        let m = metric(0);
        let (c, r) = (only.centre, only.size);
        // Value of a law's expression with the placement's arguments.
        let value = |code: &Code| fold::value(code, &[0.0; 4], &only.args);
        for law in &m.laws {
            match &law.kind {
                LawKind::Converges => converges_rows(&mut out, &m.name, (c, r, k), v, runs),
                LawKind::Returns(code) => {
                    let predicted = value(code) * r / k;
                    let label = returns_label(&m.name, &law.text);
                    for run in runs {
                        let away = 0.1 * r;
                        if let Some(ts) = measure::return_time(&run.field, run.start, away) {
                            out.push(Law::new(&label, run.id, predicted, ts));
                        }
                    }
                }
                LawKind::Period(code) => {
                    let predicted = value(code) * r / k;
                    for run in runs {
                        if let Some(p) = measure::period(&run.field) {
                            out.push(Law::new(
                                &format!("{}: {} R / k (s)", m.name, law.text),
                                run.id,
                                predicted,
                                p,
                            ));
                        }
                    }
                }
                LawKind::PeriodAcross(axis) => {
                    let label = profile_label(&m.name, &law.text);
                    period_across_rows(&mut out, &label, *axis, only, model, k, runs)
                }
                // In a field `grin3` is radially symmetric: only rays through its
                // centre are meridional, and the volume's table times them.
                LawKind::PeriodAcrossAxis | LawKind::Turns(_) => {}
            }
        }
        // Any radially symmetric metric alone conserves Bouguer's invariant about its centre.
        let radial = [Local::X, Local::Y, Local::Phi]
            .iter()
            .all(|&l| !m.body.uses_local(l));
        if radial && !matches!(only.footprint, Footprint::Band(_)) {
            bouguer_rows(&mut out, model, c, runs);
        }
    }
    // Lenses that each promise a turn, alone: each one crossed turns a robot by it.
    let turns: Option<Vec<f64>> = (0..field.placements.len())
        .map(|i| {
            let p = &field.placements[i];
            let turn = turn_law(metric(i), &p.args)?;
            (p.is_lens && matches!(p.footprint, Footprint::Disk(_))).then_some(turn)
        })
        .collect();
    if let Some(turns) = turns.filter(|t| !t.is_empty()) {
        for run in runs {
            let crossed: f64 = field
                .placements
                .iter()
                .zip(&turns)
                .filter(|(p, _)| {
                    let Footprint::Disk(c) = p.footprint else {
                        return false;
                    };
                    let reach = c * p.size;
                    run.field
                        .path
                        .iter()
                        .any(|q| (q.x - p.centre[0]).hypot(q.y - p.centre[1]) < reach)
                })
                .map(|(_, t)| t)
                .sum();
            if crossed > 0.0 && run.field.outcome == Outcome::LeftFrame {
                out.push(Law::new(
                    "deflection: each lens crossed turns by its law's angle (deg)",
                    run.id,
                    crossed.to_degrees(),
                    run.field.turned.abs().to_degrees(),
                ));
            }
        }
    }
    out
}

/// `period across y`: each robot's simulated period against the exact one for its
/// amplitude, the quadrature of the field's own index along the placement's local
/// axis through the robot's start (`verify::profile_period`).
fn period_across_rows(
    out: &mut Vec<Law>,
    label: &str,
    axis: Local,
    only: &Placed,
    model: &FieldModel,
    k: f64,
    runs: &[RobotRun],
) {
    let (c, s) = (only.rotation.cos(), only.rotation.sin());
    // The local x and y axes in the frame; the profile varies along `across`.
    let (ex, ey) = ([c, s], [-s, c]);
    let (across, along) = if axis == Local::Y { (ey, ex) } else { (ex, ey) };
    for run in runs {
        let Some(simulated) = measure::period(&run.field) else {
            continue;
        };
        let p = run.start;
        let n = |d: f64| model.index([p.x + d * across[0], p.y + d * across[1]]);
        let cos = (p.heading.cos() * along[0] + p.heading.sin() * along[1]).abs();
        out.extend(profile_row(label, run.id, n, cos, k, only.size, simulated));
    }
}

/// A `period across` row: the exact period of a ray starting at `s = 0` of the
/// profile `n(s)` (the placed field's index along the line across the profile
/// through the start), heading at `acos(cos)` to the profile's level lines, so
/// that `beta = n(0) cos` is conserved; `None` where the ray does not turn.
pub(crate) fn profile_row(
    label: &str,
    robot: usize,
    n: impl Fn(f64) -> f64,
    cos: f64,
    k: f64,
    r: f64,
    simulated: f64,
) -> Option<Law> {
    let beta = n(0.0) * cos;
    // Brackets of R / 256 for the turning points, up to 64 R away.
    let predicted = profile_period::period(n, beta, k, r / 256.0, 64.0 * r)?;
    Some(Law::new(label, robot, predicted, simulated))
}

/// The label of a `period across` law's rows.
pub(crate) fn profile_label(metric: &str, text: &str) -> String {
    format!("{metric}: {text}, exact at each robot's amplitude (s)")
}

/// The label of a `returns after T` law's rows: `returns after 2 * pi` → `2 * pi`.
pub(crate) fn returns_label(metric: &str, text: &str) -> String {
    let after = text.strip_prefix("returns after ").unwrap_or(text);
    format!("{metric}: returns after {after} R / k (s)")
}

/// The turn (rad) a metric's `turns` law promises with these arguments.
pub(crate) fn turn_law(m: &Metric, args: &[f64]) -> Option<f64> {
    m.laws.iter().find_map(|l| match &l.kind {
        LawKind::Turns(code) => Some(fold::value(code, &[0.0; 4], args)),
        _ => None,
    })
}

/// How a robot's run ended, for a `converges` law: arrived at the centre (`d1`
/// from it, at `t_end`), ran to its time limit `t_max` without arriving, or
/// stopped for another reason (a wall, the frame, another target); `d_end` is
/// its last distance from the centre. A run whose integration gave up shows
/// nothing about the law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Converged {
    Arrived { d1: f64, t_end: f64 },
    RanOut { t_max: f64, d_end: f64 },
    Stopped { d_end: f64 },
    Failed,
}

/// The rows of a `converges` law for one robot that started `d0` from the
/// centre heading at `acos(cos_a0)` to it, in a block whose robots arrive within
/// `within` of the centre (`None`: the block has no target there): if it arrived,
/// its arrival time against `r(t) = r0 exp(-k t cos a0 / R)`; and whether it
/// arrived against `|a0| < 90°`, where the law decides it within the run. Heading
/// away (`r` only grows) it never arrives, however the run ended. Heading in, `r`
/// only shrinks: a robot that ended farther out than it started broke the law; one
/// that ran to its time limit without arriving breaks it only if the law has it
/// arrive by half that limit (the law's time is the geodesic's; a finite robot's
/// differs by O((width / R)²)); one that a wall or the frame stopped first, nearer
/// the centre, decides nothing; nor does one that did not arrive having started
/// heading in within 0.06° of the tangent (`0 < cos a0 < 1e-3`): there the law's
/// arrival time goes to infinity and `r` barely changes.
pub(crate) fn converges_robot(
    out: &mut Vec<Law>,
    name: &str,
    robot: usize,
    (r, k): (f64, f64),
    (d0, cos_a0, within): (f64, f64, Option<f64>),
    end: Converged,
) {
    if let Converged::Arrived { d1, t_end } = end
        && cos_a0 > 1e-3
    {
        out.push(Law::new(
            &format!("{name}: r(t) = r0 exp(-k t cos a0), arrival time (s)"),
            robot,
            r * (d0 / d1).ln() / (k * cos_a0),
            t_end,
        ));
    }
    let decided = match end {
        Converged::Failed => false,
        _ if cos_a0 <= 0.0 => true,
        Converged::Arrived { .. } => true,
        _ if cos_a0 < 1e-3 => false,
        Converged::Stopped { d_end } => d_end > d0,
        Converged::RanOut { t_max, d_end } => {
            d_end > d0
                || within.is_some_and(|w| r * (d0 / w).max(1.0).ln() / (k * cos_a0) <= 0.5 * t_max)
        }
    };
    if !decided {
        return;
    }
    let captured = f64::from(u8::from(cos_a0 > 0.0));
    let arrived = f64::from(u8::from(matches!(end, Converged::Arrived { .. })));
    out.push(Law {
        law: format!("{name}: arrives iff |a0| < 90 deg (1 = arrives)"),
        robot,
        predicted: captured,
        simulated: arrived,
        rel_err: (captured - arrived).abs(),
    });
}

/// A block's arrival distance at `c` for a `converges` law: its first `arrive`
/// target's, if that target is `c` (a robot stops at its first target only).
pub(crate) fn within_of<T>(
    targets: impl IntoIterator<Item = (T, f64)>,
    at_c: impl Fn(&T) -> bool,
) -> Option<f64> {
    let (t, within) = targets.into_iter().next()?;
    at_c(&t).then_some(within)
}

/// A metric that `converges`: `r(t) = r0 exp(-k t cos a0 / R)` for robots heading
/// within 90 degrees of the centre; the others never arrive.
fn converges_rows(
    out: &mut Vec<Law>,
    name: &str,
    (c, r, k): ([f64; 2], f64, f64),
    v: &Verify,
    runs: &[RobotRun],
) {
    let targets = v.expects.iter().filter_map(|e| match e.kind {
        ExpectKind::Arrive {
            within_um, target, ..
        } => Some((target, within_um)),
        _ => None,
    });
    let within = within_of(targets, |t| (t[0] - c[0]).hypot(t[1] - c[1]) <= 1e-9 * r);
    for run in runs {
        let t = &run.field;
        let d0 = (run.start.x - c[0]).hypot(run.start.y - c[1]);
        let to_p = (c[1] - run.start.y).atan2(c[0] - run.start.x);
        let cos_a0 = (run.start.heading - to_p).cos();
        let d_end = (t.end.x - c[0]).hypot(t.end.y - c[1]);
        let end = match t.outcome {
            Outcome::Arrived if within.is_some() => Converged::Arrived {
                d1: d_end,
                t_end: t.t_end,
            },
            Outcome::Timeout => Converged::RanOut {
                t_max: t.t_end,
                d_end,
            },
            Outcome::Failed(_) => Converged::Failed,
            _ => Converged::Stopped { d_end },
        };
        converges_robot(out, name, run.id, (r, k), (d0, cos_a0, within), end);
    }
}

fn bouguer_rows(out: &mut Vec<Law>, model: &FieldModel, c: [f64; 2], runs: &[RobotRun]) {
    for run in runs {
        let t = &run.field;
        let l0 = bouguer(model, c, run.start.x, run.start.y, run.start.heading);
        let l1 = bouguer(model, c, t.end.x, t.end.y, t.end.heading);
        if l0.abs() > 1e-9 {
            out.push(Law::new(
                "Bouguer invariant n(r) r sin(psi) (um)",
                run.id,
                l0,
                l1,
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rows `converges_robot` makes for a robot 1000 um from the centre of
    /// a rally (R = 1000 um, k = 1), arriving within 50 um.
    fn converges(cos_a0: f64, end: Converged) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        converges_robot(
            &mut out,
            "m",
            0,
            (1000.0, 1.0),
            (1000.0, cos_a0, Some(50.0)),
            end,
        );
        out.iter()
            .filter(|l| l.law.contains("arrives iff"))
            .map(|l| (l.predicted, l.simulated))
            .collect()
    }

    /// Which runs decide "arrives iff": heading away always; heading in, an
    /// arrival, a run that ended farther out, or one that ran out of time the
    /// law gives it enough of; never a failed integration, nor a heading-in
    /// tangent run that did not arrive.
    #[test]
    fn only_runs_that_decide_the_converges_law_make_a_row() {
        // The law's arrival time from 1000 um to 50 um at cos a0 = 0.5: 5991 s.
        let ran_out = |t_max| Converged::RanOut {
            t_max,
            d_end: 900.0,
        };
        assert_eq!(
            converges(-0.5, Converged::Stopped { d_end: 2000.0 }),
            [(0.0, 0.0)]
        );
        assert_eq!(converges(-1e-9, ran_out(100.0)), [(0.0, 0.0)]);
        assert_eq!(
            converges(
                0.5,
                Converged::Arrived {
                    d1: 50.0,
                    t_end: 5991.0
                }
            ),
            [(1.0, 1.0)]
        );
        assert_eq!(
            converges(0.5, Converged::Stopped { d_end: 1100.0 }),
            [(1.0, 0.0)]
        );
        assert_eq!(converges(0.5, ran_out(12_000.0)), [(1.0, 0.0)]);
        assert!(converges(0.5, ran_out(11_000.0)).is_empty());
        assert!(converges(0.5, Converged::Stopped { d_end: 900.0 }).is_empty());
        assert!(converges(1e-4, ran_out(1e9)).is_empty());
        assert!(converges(0.5, Converged::Failed).is_empty());
        assert!(converges(-0.5, Converged::Failed).is_empty());
    }

    /// Rows more than 10 % off count, per law in the table's order; Bouguer's do
    /// not; a NaN row is off and makes the worst NaN, whatever its neighbours.
    #[test]
    fn broken_laws_count_their_rows_and_keep_a_nan() {
        let rows = [
            Law::new("a: returns", 0, 10.0, 10.5),
            Law::new("a: returns", 1, 10.0, 13.0),
            Law::new("Bouguer invariant n(r) r sin(psi) (um)", 0, 1.0, 5.0),
            Law::new("b: turns", 0, 90.0, 90.1),
            Law::new("c: period", 0, 2.0, f64::NAN),
            Law::new("c: period", 1, 2.0, 4.0),
        ];
        let b = broken(&rows);
        assert_eq!(b.len(), 2);
        assert_eq!(
            (b[0].law.as_str(), b[0].rows, b[0].off),
            ("a: returns", 2, 1)
        );
        assert!((b[0].worst - 0.3).abs() < 1e-12);
        assert_eq!(
            (b[1].law.as_str(), b[1].rows, b[1].off),
            ("c: period", 2, 2)
        );
        assert!(b[1].worst.is_nan());
    }
}
