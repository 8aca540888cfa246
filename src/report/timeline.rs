//! The report of a field that varies in time: its phases, and when each robot met
//! the stops of each `visit … then …` chain. Absent for a static field (whose
//! report is unchanged).

use schemars::JsonSchema;
use serde::Serialize;

use crate::resolve::program::{ExpectKind, Field};
use crate::verify::expect::chain;
use crate::verify::measure;
use crate::verify::simulate::Trajectory;
use crate::verify::visit::visit_times;

/// One phase, as it first plays.
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct PhaseReport {
    pub name: String,
    pub start_s: f64,
    /// Absent: until the end.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// The fade into it (0: a cut).
    pub fade_s: f64,
    /// It belongs to the repeating `cycle`.
    pub cycle: bool,
}

/// When a robot met each stop of one `visit` chain (`None`: not met).
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct VisitReport {
    pub expectation: String,
    pub at_s: Vec<Option<f64>>,
    /// The closest the robot came (µm) to the first stop it did not meet, after
    /// meeting the one before; absent when it met every stop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub missed_by_um: Option<f64>,
}

/// The field's phases; empty for a field without them.
pub fn phases(field: &Field) -> Vec<PhaseReport> {
    let Some(tl) = field.timeline.as_ref() else {
        return Vec::new();
    };
    tl.phases
        .iter()
        .enumerate()
        .map(|(k, p)| PhaseReport {
            name: p.name.clone(),
            start_s: p.start_s,
            duration_s: p.duration_s,
            fade_s: p.fade_in_s,
            cycle: tl.cycle_from.is_some_and(|c| k >= c),
        })
        .collect()
}

/// The visit times of a robot of block `block` on one trajectory.
pub fn visits(field: &Field, block: usize, t: &Trajectory) -> Vec<VisitReport> {
    let Some(v) = field.verifies.get(block) else {
        return Vec::new();
    };
    v.expects
        .iter()
        .filter_map(|e| match &e.kind {
            ExpectKind::Visit { stops } => {
                let stops = chain(stops);
                let at_s = visit_times(t, &stops);
                let missed_by_um = measure::missed_by(t, &stops, &at_s);
                Some(VisitReport {
                    expectation: e.text.clone(),
                    at_s,
                    missed_by_um,
                })
            }
            _ => None,
        })
        .collect()
}
