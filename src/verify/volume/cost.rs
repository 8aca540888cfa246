//! What simulating a volume's robots is expected to cost, estimated from their
//! count, samples and time limits before anything is simulated, against a
//! field's budgets (`verify::run::STEP_BUDGET`, `MEMORY_BUDGET`).

use super::judge::ode_options;
use crate::resolve::volume::Volume;
use crate::verify::run::Cost;

/// Bytes a finished run holds besides its path (its record, closest approaches).
const PER_RUN: f64 = 1024.0;

/// The cost of `vol`'s robots: every nominal robot and every sample (of this
/// partition) runs on the field and on the slices, each at least its time limit
/// over the longest step allowed (`judge::ode_options`), at most the step limit;
/// the nominal robots keep their paths (a point per 2000th of the box's longest
/// side), a sample its outcome.
pub fn cost(vol: &Volume) -> Cost {
    let mut c = Cost {
        robots: 0,
        steps: 0.0,
        bytes: 0.0,
    };
    let longest = vol
        .extent_um
        .iter()
        .map(|e| e[1] - e[0])
        .fold(0.0, f64::max);
    for v in &vol.verifies {
        let opts = ode_options(vol, v);
        for g in &v.groups {
            let steps = (g.duration_s / opts.max_step)
                .ceil()
                .clamp(1.0, opts.max_steps as f64);
            let n = g.starts.len() as f64;
            // `--partition K/N`: this job's share of the samples, as in a field.
            let n_parts = v.partition.map_or(1, |p| p[1]).max(1) as f64;
            let share = v.samples.unwrap_or(0) as f64 / n_parts;
            c.robots += g.starts.len() + (n * share).ceil() as usize;
            c.steps += 2.0 * n * (1.0 + share) * steps;
            // Points of a path: as many as it moved 2000ths of the box, at most
            // the interpolated points of its steps (32 bytes each).
            let travel = vol.robot.speed_um_per_s * g.duration_s;
            let points = (travel / (longest / 2000.0)).min(32.0 * steps) + 1.0;
            c.bytes += 2.0 * n * (points * 32.0 + PER_RUN);
            c.bytes += 2.0 * n * share * (64.0 + v.expects.len() as f64);
        }
    }
    c
}
