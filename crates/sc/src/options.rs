//! How `ScMap::with_options` reports progress and when it gives up.

use std::fmt;
use std::time::Duration;

/// A report from `ScMap::with_options` (or `with_progress`) while it works.
/// The callback is called from the constructing thread, often enough for a
/// spinner (at least once per solver iteration, every few hundred series of
/// the evaluator) and without any knowledge of terminals.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Progress {
    /// The parameter problem: `iteration` solver iterations so far (over all
    /// passes), and the max-norm `residual` of the side-length equations
    /// (logarithms of length ratios) after the latest one.
    Solve { iteration: usize, residual: f64 },
    /// Building the series of the fast evaluator: `built` series so far.
    Series { built: usize },
    /// Measuring the map's accuracy (the last stage).
    Check,
}

/// Options of `ScMap::with_options`. `Options::default()` is what
/// `ScMap::new` uses: no progress reports, no time limit.
#[derive(Clone, Copy, Default)]
pub struct Options<'a> {
    /// Called with each `Progress` report.
    pub progress: Option<&'a dyn Fn(Progress)>,
    /// Give up the parameter problem once it has taken this long, with
    /// `ScError::TimeLimit`. None by default, so that whether a map builds
    /// never depends on the machine; the solver's iteration cap (which grows
    /// like the square root of the vertex count) bounds hopeless solves
    /// anyway.
    pub time_limit: Option<Duration>,
}

impl Options<'_> {
    pub(crate) fn report(&self, p: Progress) {
        if let Some(f) = self.progress {
            f(p);
        }
    }
}

impl fmt::Debug for Options<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Options")
            .field("progress", &self.progress.map(|_| "Fn(Progress)"))
            .field("time_limit", &self.time_limit)
            .finish()
    }
}
