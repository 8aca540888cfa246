//! Verification of a field that varies in time (`Field::timeline`): robots see
//! the analytic field at their own time, and on the image the frame the projector
//! shows then (piecewise constant in time), stopping at every switch.

use crate::place::FieldModel;
use crate::projector::Calibration;
use crate::resolve::program::{Field, Program};
use crate::resolve::time::FrameSpec;

use super::{ExpectResult, Verification};

/// The frame sequence as the projector plays it.
pub struct Frames<'a> {
    pub specs: &'a [FrameSpec],
    /// Each frame's 8-bit image, in `specs` order; one grid and one calibration
    /// (white chosen over all frames) for all.
    pub gray8: Vec<&'a [u8]>,
    pub cal: &'a Calibration,
}

/// Run every verify block of a time-varying field. `base` is the field's model at
/// `t = 0` with its maps solved and `outside` set to white (`FieldModel::shown`
/// builds the other times on its maps).
pub fn verify_timed(
    _program: &Program,
    field: &Field,
    _base: &FieldModel,
    _frames: &Frames,
    _tick: &(dyn Fn() + Sync),
    _sample: &(dyn Fn(bool) + Sync),
) -> Verification {
    // Not simulated yet: every expectation fails, saying so, rather than pass.
    Verification {
        expectations: field
            .verifies
            .iter()
            .flat_map(|v| &v.expects)
            .map(|e| ExpectResult {
                text: e.text.clone(),
                passed: false,
                detail: "not verified: robots in a field that varies in time are not simulated yet"
                    .into(),
                span: Some(e.span),
            })
            .collect(),
        ..Default::default()
    }
}
