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
//!   so a robot that crossed several is not compared).
//!
//! `period` laws are not computed in a volume (no field of robots oscillating
//! about an axis has a closed form through its start there).

use super::judge::{VolumeBlock, VolumeRun};
use crate::eval::fold;
use crate::ir::{Code, Local};
use crate::place::volume::VolumeModel;
use crate::resolve::program::{Footprint, LawKind, Program};
use crate::resolve::volume::{ExpectKind3, Vec3, Volume};
use crate::verify::Law;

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
                    let label = format!(
                        "{}: returns after {} R / k (s)",
                        m.name,
                        law.text.strip_prefix("returns after ").unwrap_or(&law.text)
                    );
                    for run in &runs {
                        if let Some(t) = return_time(&run.field.path, run.start, 0.1 * r) {
                            out.push(Law::new(&label, run.id, predicted, t));
                        }
                    }
                }
                LawKind::Converges => converges_rows(&mut out, &m.name, vol, c, r, k, &runs),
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

/// `converges` about `c`: for blocks whose robots stop at the centre (their first
/// arrival target is `c`), the arrival time from `r(t) = r0 exp(-k t cos a0 / R)`
/// and whether each arrives.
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
        let stops_at_centre = vol.verifies[run.block]
            .expects
            .iter()
            .find_map(|e| match e.kind {
                ExpectKind3::Arrive { target, .. } => Some((target - c).norm() <= 1e-9 * r),
                _ => None,
            });
        if stops_at_centre != Some(true) {
            continue;
        }
        let to_c = c - run.start;
        let d0 = to_c.norm();
        let cos_a0 = run.heading.dot(&to_c) / (d0 * run.heading.norm());
        let arrived = run.field.outcome == "arrived";
        if cos_a0 > 1e-3 && arrived {
            let d1 = (Vec3::from(run.field.end) - c).norm();
            out.push(Law::new(
                &format!("{name}: r(t) = r0 exp(-k t cos a0), arrival time (s)"),
                run.id,
                r * (d0 / d1).ln() / (k * cos_a0),
                run.field.t_end,
            ));
        }
        let captured = f64::from(u8::from(cos_a0 > 0.0));
        let arrived = f64::from(u8::from(arrived));
        out.push(Law {
            law: format!("{name}: arrives iff |a0| < 90 deg (1 = arrives)"),
            robot: run.id,
            predicted: captured,
            simulated: arrived,
            rel_err: (captured - arrived).abs(),
        });
    }
}

/// Lenses that each promise a turn, alone: a robot that crossed exactly one and
/// left the volume turned by its angle.
fn turn_rows(out: &mut Vec<Law>, program: &Program, vol: &Volume, runs: &[Run]) {
    let turns: Option<Vec<(f64, Vec3, f64)>> = vol
        .placements
        .iter()
        .map(|p| {
            let turn = program.metrics[p.metric]
                .laws
                .iter()
                .find_map(|l| match &l.kind {
                    LawKind::Turns(code) => Some(fold::value(code, &[0.0; 4], &p.args)),
                    _ => None,
                })?;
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
