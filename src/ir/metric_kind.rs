//! What a metric body gives: a refractive index or an intensity.

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MetricKind {
    Index,
    Intensity,
}
