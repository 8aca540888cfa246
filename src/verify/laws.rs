//! Exact laws of the standard library's metrics (PHYSICS.md section 4), compared
//! with the simulated robots. A law applies only where the field is that metric
//! alone (or, for turning lenses, only such lenses).

use serde::Serialize;

use super::measure;
use super::run::RobotRun;
use super::simulate::Outcome;
use crate::place::FieldModel;
use crate::projector::Calibration;
use crate::resolve::program::{Field, Footprint, Program};

#[derive(Clone, Debug, Serialize)]
pub struct Law {
    pub law: String,
    pub robot: usize,
    pub predicted: f64,
    pub simulated: f64,
    pub rel_err: f64,
}

fn row(law: &str, robot: usize, predicted: f64, simulated: f64) -> Law {
    Law {
        law: law.to_string(),
        robot,
        predicted,
        simulated,
        rel_err: (simulated - predicted).abs() / predicted.abs().max(1e-300),
    }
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
    runs: &[RobotRun],
) -> Vec<Law> {
    let k = field.robot.speed_um_per_s / cal.white * field.background;
    let mut out = Vec::new();
    let name = |i: usize| program.metrics[field.placements[i].metric].name.as_str();
    if !field.regions.is_empty() {
        return out;
    }
    if let [only] = field.placements.as_slice() {
        let (c, r) = (only.centre, only.size);
        match name(0) {
            "proportional" => {
                for run in runs {
                    let t = &run.field;
                    let d0 = (run.start.x - c[0]).hypot(run.start.y - c[1]);
                    let to_p = (c[1] - run.start.y).atan2(c[0] - run.start.x);
                    let cos_a0 = (run.start.heading - to_p).cos();
                    if cos_a0 > 1e-3 && t.outcome == Outcome::Arrived {
                        let d1 = (t.end.x - c[0]).hypot(t.end.y - c[1]);
                        out.push(row(
                            "rally: r(t) = r0 exp(-k t cos a0), arrival time (s)",
                            run.id,
                            r * (d0 / d1).ln() / (k * cos_a0),
                            t.t_end,
                        ));
                    }
                    let captured = f64::from(u8::from(cos_a0 > 0.0));
                    let arrived = f64::from(u8::from(t.outcome == Outcome::Arrived));
                    out.push(Law {
                        law: "rally: arrives iff |a0| < 90 deg (1 = arrives)".into(),
                        robot: run.id,
                        predicted: captured,
                        simulated: arrived,
                        rel_err: (captured - arrived).abs(),
                    });
                }
                bouguer_rows(&mut out, model, c, runs);
            }
            "fisheye" => {
                for run in runs {
                    let away = 0.1 * r;
                    if let Some(ts) = measure::return_time(&run.field, run.start, away) {
                        out.push(row(
                            "fisheye: returns after 2 pi R / k (s)",
                            run.id,
                            std::f64::consts::TAU * r / k,
                            ts,
                        ));
                    }
                }
                bouguer_rows(&mut out, model, c, runs);
            }
            "grin" => {
                let a = only.args[0];
                for run in runs {
                    if let Some(p) = measure::period(&run.field) {
                        out.push(row(
                            "grin: paraxial period 2 pi R / (sqrt(A) k) (s)",
                            run.id,
                            std::f64::consts::TAU * r / (a.sqrt() * k),
                            p,
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    // Exact deflection lenses alone: each one crossed turns a robot by its theta.
    let lenses: Vec<usize> = (0..field.placements.len()).collect();
    if !lenses.is_empty()
        && lenses
            .iter()
            .all(|&i| name(i) == "eaton" && field.placements[i].is_lens)
    {
        for run in runs {
            let crossed: f64 = lenses
                .iter()
                .filter(|&&i| {
                    let p = &field.placements[i];
                    let reach = match p.footprint {
                        Footprint::Disk(c) => c * p.size,
                        _ => return false,
                    };
                    run.field
                        .path
                        .iter()
                        .any(|q| (q.x - p.centre[0]).hypot(q.y - p.centre[1]) < reach)
                })
                .map(|&i| field.placements[i].args[0])
                .sum();
            if crossed > 0.0 && run.field.outcome == Outcome::LeftFrame {
                out.push(row(
                    "deflection: each exact lens crossed turns by theta (deg)",
                    run.id,
                    crossed.to_degrees(),
                    run.field.turned.abs().to_degrees(),
                ));
            }
        }
    }
    out
}

fn bouguer_rows(out: &mut Vec<Law>, model: &FieldModel, c: [f64; 2], runs: &[RobotRun]) {
    for run in runs {
        let t = &run.field;
        let l0 = bouguer(model, c, run.start.x, run.start.y, run.start.heading);
        let l1 = bouguer(model, c, t.end.x, t.end.y, t.end.heading);
        if l0.abs() > 1e-9 {
            out.push(row(
                "Bouguer invariant n(r) r sin(psi) (um)",
                run.id,
                l0,
                l1,
            ));
        }
    }
}
