//! What a progress display learns of a sampled block as it runs: whether each
//! finished sample met every expectation of its block, for a running success
//! fraction ("312/1000 samples · 94 % ok").

use super::sample::SampleResult;
use crate::resolve::program::{ExpectKind, Judged, Quantifier, Verify};
use crate::verify::simulate::Outcome;

/// A sample is ok when it does what each expectation of its block asks of one
/// robot, where that expectation is judged: the predicate holds for `all` and `at
/// least`, and does not for `none` and `at most` (a failed integration or a robot
/// that did not move counts against both, as in the verdicts). `no collision` is
/// left out: it is judged once the sample's whole set has run.
pub fn sample_ok(v: &Verify, field: &SampleResult, image: Option<&SampleResult>) -> bool {
    v.expects.iter().enumerate().all(|(k, e)| {
        if matches!(e.kind, ExpectKind::NoCollision { .. }) {
            return true;
        }
        let places = [
            (e.on != Judged::Image).then_some(field),
            (e.on != Judged::Field).then_some(image).flatten(),
        ];
        places.into_iter().flatten().all(|r| {
            let known = !matches!(r.outcome, Outcome::Failed(_)) && !r.still;
            let negative = matches!(
                e.quantifier,
                Quantifier::None | Quantifier::AtMostCount(_) | Quantifier::AtMostFraction(_)
            );
            known && r.holds.get(k).is_some_and(|&h| h != negative)
        })
    })
}
