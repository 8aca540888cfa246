//! A volume's laws table: what its metrics promise (`law` items, docs/physics.md
//! §4) against the robots simulated on the analytic field, as a field's
//! (`verify::laws`). The laws hold in a volume because a radially symmetric
//! index keeps `L = n r × chi` (the 3D Bouguer invariant, a vector): a ray stays
//! in the plane through the centre normal to `L`, where the 2D law applies.
//!
//! - any radially symmetric metric alone: `L` conserved (its magnitude shown;
//!   the error is the vector's, so a plane that tilts fails too);
//! - `returns after T`: back at the start after `T R / k`;
//! - `converges`: `r(t) = r0 exp(-k t cos a0 / R)` to the arrival, and arrival
//!   iff `a0 < 90°` (blocks whose robots stop at the centre);
//! - `turns theta`: lenses that each promise a turn, alone: a robot that crossed
//!   one and left the volume turned by it (turns in different planes do not add,
//!   so a robot that crossed several is not compared);
//! - `period across rho` (a channel about the placement's local z axis, e.g.
//!   `grin3`): a meridional robot (in a plane through the axis, so no angular
//!   momentum about it) sees the 1D profile `n(s)` across the axis in its plane,
//!   keeps `n cos θ` (θ from the axis) and oscillates with that profile's exact
//!   period (`verify::profile_period`), timed by its upward crossings of the axis.
//!
//! `period T` and `period across x | y` laws are not computed in a volume.

use super::judge::{VolumeBlock, VolumeRun};
use crate::eval::fold;
use crate::ir::{Code, Local};
use crate::place::volume::VolumeModel;
use crate::resolve::program::{Footprint, LawKind, Program};
use crate::resolve::volume::{ExpectKind3, Placed3, Vec3, Volume};
use crate::verify::Law;
use crate::verify::laws::{
    Converged, converges_robot, profile_label, profile_row, returns_label, turn_law, within_of,
};

/// One robot's field run, numbered as the report lists robots (blocks in order).
struct Run<'a> {
    id: usize,
    block: usize,
    start: Vec3,
    heading: Vec3,
    field: &'a VolumeRun,
}

/// The laws table of a volume whose blocks ran with `k` (µm/s per unit
/// intensity: the robot's speed over the slices' white).
pub fn laws(
    program: &Program,
    vol: &Volume,
    model: &VolumeModel,
    blocks: &[VolumeBlock],
    k: f64,
) -> Vec<Law> {
    let runs: Vec<Run> = blocks
        .iter()
        .enumerate()
        .flat_map(|(b, blk)| blk.robots.iter().map(move |r| (b, r)))
        .enumerate()
        .map(|(id, (block, r))| Run {
            id,
            block,
            start: r.start.into(),
            heading: r.heading.into(),
            field: &r.field,
        })
        .collect();
    // Lengths in units of R; intensity `background / n`, so robots' speed scale
    // is `k * background` where a metric gives its intensity in units of it.
    let k = k * vol.background;
    let mut out = Vec::new();
    let metric = |i: usize| &program.metrics[vol.placements[i].metric];
    if let [only] = vol.placements.as_slice() {
        let m = metric(0);
        let (c, r) = (only.centre, only.size);
        let value = |code: &Code| fold::value(code, &[0.0; 4], &only.args);
        for law in &m.laws {
            match &law.kind {
                LawKind::Returns(code) => {
                    let predicted = value(code) * r / k;
                    let label = returns_label(&m.name, &law.text);
                    for run in &runs {
                        if let Some(t) = return_time(&run.field.path, run.start, 0.1 * r) {
                            out.push(Law::new(&label, run.id, predicted, t));
                        }
                    }
                }
                LawKind::Converges => converges_rows(&mut out, &m.name, vol, c, r, k, &runs),
                LawKind::PeriodAcrossAxis => {
                    let label = profile_label(&m.name, &law.text);
                    axis_period_rows(&mut out, &label, only, model, k, &runs)
                }
                LawKind::Period(_) | LawKind::PeriodAcross(_) | LawKind::Turns(_) => {}
            }
        }
        let radial = [Local::X, Local::Y, Local::Phi, Local::Z]
            .iter()
            .all(|&l| !m.body.uses_local(l));
        if radial && !matches!(only.footprint, Footprint::Band(_)) {
            invariant_rows(&mut out, model, c, r, &runs);
        }
    }
    turn_rows(&mut out, program, vol, &runs);
    out
}

/// `L = n (p - c) × chi` at a pose.
fn invariant(model: &VolumeModel, c: Vec3, p: Vec3, chi: Vec3) -> Vec3 {
    let n = model.index(p.into());
    (p - c).cross(&chi) * n
}

fn invariant_rows(out: &mut Vec<Law>, model: &VolumeModel, c: Vec3, r: f64, runs: &[Run]) {
    for run in runs {
        let l0 = invariant(model, c, run.start, run.heading);
        let l1 = invariant(model, c, run.field.end.into(), run.field.end_heading.into());
        let m0 = l0.norm();
        // Through the centre, L is 0 and fixes no plane.
        if m0 > 1e-6 * r {
            out.push(Law {
                law: "3D Bouguer invariant n r × chi conserved (|L|, um; error of the vector)"
                    .into(),
                robot: run.id,
                predicted: m0,
                simulated: l1.norm(),
                rel_err: (l1 - l0).norm() / m0,
            });
        }
    }
}

/// The time of the first closest return to `start` on a kept path: after it
/// first goes farther than `away`, the least distance before it leaves `away`
/// again, refined by the parabola through that point and its neighbours (the
/// squared distance is quadratic in t near a pass).
pub fn return_time(path: &[(f64, Vec3)], start: Vec3, away: f64) -> Option<f64> {
    let d2: Vec<f64> = path
        .iter()
        .map(|(_, p)| (p - start).norm_squared())
        .collect();
    let a2 = away * away;
    let left = d2.iter().position(|&x| x > a2)?;
    let from = left + d2[left..].iter().position(|&x| x <= a2)?;
    let to = d2[from..]
        .iter()
        .position(|&x| x > a2)
        .map_or(d2.len(), |j| from + j);
    let best = (from..to).min_by(|&i, &j| d2[i].total_cmp(&d2[j]))?;
    let t = |i: usize| path[i].0;
    if best == 0 || best + 1 >= path.len() {
        return Some(t(best));
    }
    let (t0, t1, t2) = (t(best - 1), t(best), t(best + 1));
    let (y0, y1, y2) = (d2[best - 1], d2[best], d2[best + 1]);
    // Vertex of the parabola through three points (divided differences).
    let f01 = (y1 - y0) / (t1 - t0);
    let f12 = (y2 - y1) / (t2 - t1);
    let curv = (f12 - f01) / (t2 - t0);
    if curv <= 0.0 {
        return Some(t1);
    }
    let vertex = 0.5 * (t0 + t1) - 0.5 * f01 / curv;
    Some(vertex.clamp(t0, t2))
}

/// `converges` about `c`: the arrival time from `r(t) = r0 exp(-k t cos a0 / R)`
/// of robots that stop at the centre (their block's first arrival target is `c`),
/// and whether each arrives where the law decides it ([`converges_robot`]).
fn converges_rows(
    out: &mut Vec<Law>,
    name: &str,
    vol: &Volume,
    c: Vec3,
    r: f64,
    k: f64,
    runs: &[Run],
) {
    for run in runs {
        let targets = vol.verifies[run.block]
            .expects
            .iter()
            .filter_map(|e| match e.kind {
                ExpectKind3::Arrive { target, within_um } => Some((target, within_um)),
                _ => None,
            });
        let within = within_of(targets, |t| (t - c).norm() <= 1e-9 * r);
        let to_c = c - run.start;
        let d0 = to_c.norm();
        let cos_a0 = run.heading.dot(&to_c) / (d0 * run.heading.norm());
        let f = run.field;
        let d_end = (Vec3::from(f.end) - c).norm();
        let end = match f.outcome.as_str() {
            "arrived" if within.is_some() => Converged::Arrived {
                d1: d_end,
                t_end: f.t_end,
            },
            "timeout" => Converged::RanOut {
                t_max: f.t_end,
                d_end,
            },
            o if o.starts_with("failed") => Converged::Failed,
            _ => Converged::Stopped { d_end },
        };
        converges_robot(out, name, run.id, (r, k), (d0, cos_a0, within), end);
    }
}

/// `period across rho` about `only`'s local z axis: each meridional robot's
/// period against the exact one of the profile across the axis in its plane.
fn axis_period_rows(
    out: &mut Vec<Law>,
    label: &str,
    only: &Placed3,
    model: &VolumeModel,
    k: f64,
    runs: &[Run],
) {
    let (c, a, r) = (only.centre, only.frame[2], only.size);
    for run in runs {
        let chi = run.heading.normalize();
        let d = run.start - c;
        let rho = d - a * d.dot(&a);
        // A skew ray (angular momentum about the axis) winds about it: another law.
        if rho.cross(&chi).dot(&a).abs() > 1e-9 * r {
            continue;
        }
        // Across the axis in the robot's plane: from the axis through the start,
        // or, on the axis, along the heading's part across it.
        let across = chi - a * chi.dot(&a);
        let u = if rho.norm() > 1e-9 * r {
            rho.normalize()
        } else if across.norm() > 1e-12 {
            across.normalize()
        } else {
            continue;
        };
        let Some(simulated) = crossing_period(&run.field.path, c, u) else {
            continue;
        };
        let n = |s: f64| model.index::<f64>((run.start + u * s).into());
        out.extend(profile_row(
            label,
            run.id,
            n,
            chi.dot(&a).abs(),
            k,
            r,
            simulated,
        ));
    }
}

/// The mean time between upward crossings of the axis through `c` (the path's
/// offset along `u`, across the axis, through 0), interpolated linearly between
/// kept points (the offset is straight there: the index is flat on the axis);
/// `None` with fewer than two crossings.
fn crossing_period(path: &[(f64, Vec3)], c: Vec3, u: Vec3) -> Option<f64> {
    let s = |i: usize| (path[i].1 - c).dot(&u);
    let ups: Vec<f64> = (1..path.len())
        .filter_map(|i| {
            let (a, b) = (s(i - 1), s(i));
            let (t0, t1) = (path[i - 1].0, path[i].0);
            (a < 0.0 && b >= 0.0).then(|| t0 + (t1 - t0) * (-a) / (b - a))
        })
        .collect();
    let (first, last) = (ups.first()?, ups.last()?);
    (ups.len() >= 2).then(|| (last - first) / (ups.len() - 1) as f64)
}

/// Lenses that each promise a turn, alone: a robot that crossed exactly one and
/// left the volume turned by its angle.
fn turn_rows(out: &mut Vec<Law>, program: &Program, vol: &Volume, runs: &[Run]) {
    let turns: Option<Vec<(f64, Vec3, f64)>> = vol
        .placements
        .iter()
        .map(|p| {
            let turn = turn_law(&program.metrics[p.metric], &p.args)?;
            match p.footprint {
                Footprint::Disk(c) if p.is_lens => Some((turn, p.centre, c * p.size)),
                _ => None,
            }
        })
        .collect();
    let Some(turns) = turns.filter(|t| !t.is_empty()) else {
        return;
    };
    for run in runs {
        let crossed: Vec<f64> = turns
            .iter()
            .filter(|(_, c, reach)| run.field.path.iter().any(|(_, q)| (q - c).norm() < *reach))
            .map(|(t, _, _)| *t)
            .collect();
        if let [turn] = crossed.as_slice()
            && run.field.outcome == "left volume"
        {
            out.push(Law::new(
                "deflection: a lens crossed turns by its law's angle (deg)",
                run.id,
                turn.to_degrees(),
                run.field.turned_deg,
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::return_time;
    use crate::resolve::volume::Vec3;

    /// A straight pass by the start at speed 3 µm/s, 0.5 µm off it, sampled
    /// unevenly: the parabola finds the time of closest approach exactly.
    #[test]
    fn a_return_time_is_the_closest_pass_between_samples() {
        let mut path = vec![(0.0, Vec3::zeros())];
        // Out to 30 µm, then back past the start (closest at t = 25 s).
        path.push((5.0, Vec3::new(30.0, 0.0, 0.0)));
        for i in 0..40 {
            let t = 15.0 + 0.37 * i as f64;
            path.push((t, Vec3::new(3.0 * (25.0 - t), 0.5, 0.0)));
        }
        let t = return_time(&path, Vec3::zeros(), 10.0).expect("returns");
        assert!((t - 25.0).abs() < 1e-9, "{t}");
        // Never farther than `away`: no return.
        assert_eq!(return_time(&path, Vec3::zeros(), 100.0), None);
    }
}
