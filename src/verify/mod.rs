//! Stage 6, verify: simulate robots through a field and judge the `expect` clauses.
//!
//! The robot models and outcomes are written here; the integrator (Dormand–Prince
//! 5(4), dense output, events) is the `ode` crate in `crates/ode`.

pub mod expect;
pub mod image_field;
pub mod laws;
pub mod measure;
pub mod robot;
pub mod run;
pub mod scene;
pub mod simulate;

/// Non-lens fields for the unit tests here; the library's metrics are tested
/// compiled, in `tests/physics.rs`.
#[cfg(test)]
mod fixtures;

use crate::place::FieldModel;
use crate::projector::Calibration;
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
}

/// Run every verify block of a field on the analytic field and on its 8-bit image.
pub fn verify(
    program: &Program,
    field: &Field,
    model: &FieldModel,
    gray8: &[u8],
    cal: &Calibration,
    tick: &(dyn Fn() + Sync),
) -> Verification {
    let image = image_field::ImageField::new(field, gray8, cal);
    let mut out = Verification::default();
    for v in &field.verifies {
        let runs = run::run_block(field, model, &image, cal, v, out.robots.len(), tick);
        out.expectations
            .extend(v.expects.iter().map(|e| expect::judge(e, &runs, field)));
        out.laws
            .extend(laws::laws(program, field, model, cal, &runs));
        out.robots.extend(runs);
    }
    out
}

/// How many robots a field's verify blocks start (for a progress bar).
pub fn robot_count(field: &Field) -> usize {
    field
        .verifies
        .iter()
        .flat_map(|v| &v.groups)
        .map(|g| g.starts.len())
        .sum()
}
