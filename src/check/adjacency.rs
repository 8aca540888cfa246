//! The paper's rule for joining metrics: the intensity must be continuous across
//! every footprint boundary. A lens rim meets the background (or a touching lens)
//! with the same value, and footprints do not overlap unless told to compose.

use serde::Serialize;

use crate::diagnostic::{Code, Diagnostic};
use crate::place::{FieldModel, Layer};
use crate::resolve::program::{Field, Footprint};
use crate::source::Span;

/// Largest relative jump in intensity accepted at a joint.
pub const TOLERANCE: f64 = 1e-6;
/// Rim samples per lens.
const SAMPLES: usize = 720;

/// One joint between two metrics and the largest relative intensity jump along it.
#[derive(Clone, Debug, Serialize, PartialEq, schemars::JsonSchema)]
pub struct Joint {
    pub a: String,
    pub b: String,
    pub max_mismatch: f64,
}

/// Relative difference of two intensities (`n` is what the rim factor divides by).
pub(super) fn mismatch(n_a: f64, n_b: f64) -> f64 {
    let (ia, ib) = (1.0 / n_a, 1.0 / n_b);
    if !(ia.is_finite() && ib.is_finite()) {
        return f64::INFINITY;
    }
    (ia - ib).abs() / ia.abs().max(ib.abs())
}

/// A lens's joint with the background, recorded with its worst rim mismatch
/// (`NaN`: none could be computed, infinite); over the tolerance, the error,
/// labelled with the index `at` just inside the rim (the caller says where the
/// background comes from).
pub(super) fn rim_joint(
    joints: &mut Vec<Joint>,
    (name, span): (&str, Span),
    worst: f64,
    at: f64,
    background: f64,
) -> Option<Diagnostic> {
    let worst = if worst.is_nan() { f64::INFINITY } else { worst };
    joints.push(Joint {
        a: name.to_string(),
        b: "background".into(),
        max_mismatch: worst,
    });
    (worst > TOLERANCE).then(|| {
        Diagnostic::error(
            Code::RimMismatch,
            format!("lens `{name}` does not meet the background at its rim"),
        )
        .label(
            span,
            format!(
                "intensity {} just inside the rim (index {})",
                fmt(background / at),
                fmt(at)
            ),
        )
    })
}

/// Lenses `a` and `b` overlapping by `depth_um` without `compose`.
pub(super) fn overlap((a, sa): (&str, Span), (b, sb): (&str, Span), depth_um: f64) -> Diagnostic {
    Diagnostic::error(Code::Overlap, format!("lenses `{a}` and `{b}` overlap"))
        .label(sb, format!("its rim reaches {depth_um:.1} um into `{a}`"))
        .secondary(sa, "this lens")
        .help("move them apart, or add `compose` to one of them to multiply their indices where they overlap")
}

/// Lenses `a` and `b` touching, with rim factors `na` and `nb` at the touching
/// point: the joint recorded; the error if their intensities differ there.
pub(super) fn touch(
    joints: &mut Vec<Joint>,
    (a, sa): (&str, Span),
    (b, sb): (&str, Span),
    na: f64,
    nb: f64,
    background: f64,
) -> Option<Diagnostic> {
    let m = mismatch(na, nb);
    joints.push(Joint {
        a: a.to_string(),
        b: b.to_string(),
        max_mismatch: m,
    });
    (m > TOLERANCE).then(|| {
        Diagnostic::error(
            Code::TouchMismatch,
            format!("lenses `{a}` and `{b}` touch with different intensities"),
        )
        .label(
            sa,
            format!("intensity {} at the joint", fmt(background / na)),
        )
        .secondary(
            sb,
            format!("intensity {} at the joint", fmt(background / nb)),
        )
        .help("joined metrics must share the same value along their common boundary")
    })
}

/// The index factor of a layer on its own rim, at polar angle `t` (lens frame).
fn rim_factor(l: &Layer, rho: f64, t: f64) -> f64 {
    let (x, y) = (rho * t.cos(), rho * t.sin());
    l.factor(&[rho, x, y, y.atan2(x)])
}

pub fn check(field: &Field, model: &FieldModel) -> (Vec<Joint>, Vec<Diagnostic>) {
    let mut joints = Vec::new();
    let mut diags = Vec::new();
    let lenses: Vec<&Layer> = model.layers.iter().filter(|l| l.is_lens).collect();
    for l in &lenses {
        let (worst, at) = match l.footprint {
            Footprint::Disk(c) => (0..SAMPLES)
                .map(|k| {
                    let t = std::f64::consts::TAU * k as f64 / SAMPLES as f64;
                    let n = rim_factor(l, c, t);
                    (mismatch(n, 1.0), n)
                })
                .fold((0.0f64, 1.0f64), |acc, m| {
                    if m.0 > acc.0 || m.0.is_nan() { m } else { acc }
                }),
            Footprint::Band(c) => [c, -c]
                .iter()
                .flat_map(|&y| {
                    (0..SAMPLES).map(move |k| {
                        let x = -10.0 + 20.0 * k as f64 / SAMPLES as f64;
                        (x, y)
                    })
                })
                .map(|(x, y)| {
                    let n = l.factor(&[(x * x + y * y).sqrt(), x, y, y.atan2(x)]);
                    (mismatch(n, 1.0), n)
                })
                .fold((0.0f64, 1.0f64), |acc, m| {
                    if m.0 > acc.0 || m.0.is_nan() { m } else { acc }
                }),
            Footprint::Whole => continue,
        };
        if let Some(d) = rim_joint(&mut joints, (&l.name, l.span), worst, at, field.background) {
            let bg = field.background;
            let d = match field.background_span {
                Some(s) => d.secondary(s, format!("background intensity {}", fmt(bg))),
                None => d.secondary(
                    field.span,
                    format!("background intensity {} (the default)", fmt(bg)),
                ),
            };
            diags.push(d.help("a lens must reach index 1 at its rim; fix the metric, or declare its footprint where it does (`within r < R`)"));
        }
    }
    // Pairs: touching lenses must agree where they touch; overlapping ones must compose.
    for (i, a) in lenses.iter().enumerate() {
        for b in &lenses[i + 1..] {
            let (Some(ra), Some(rb)) = (a.reach(), b.reach()) else {
                continue;
            };
            let d =
                ((a.centre[0] - b.centre[0]).powi(2) + (a.centre[1] - b.centre[1]).powi(2)).sqrt();
            let touch_tol = 1e-9 * (ra + rb);
            if d < ra + rb - touch_tol {
                if !(a.compose || b.compose) {
                    diags.push(overlap((&a.name, a.span), (&b.name, b.span), ra + rb - d));
                }
                continue;
            }
            if d <= ra + rb + touch_tol {
                // The touching point, in each lens's own frame.
                let t_ab = (b.centre[1] - a.centre[1]).atan2(b.centre[0] - a.centre[0]);
                let na = rim_at(a, t_ab);
                let nb = rim_at(b, t_ab + std::f64::consts::PI);
                let (a, b) = ((&a.name[..], a.span), (&b.name[..], b.span));
                diags.extend(touch(&mut joints, a, b, na, nb, field.background));
            }
        }
    }
    (joints, diags)
}

/// Rim factor of a disk lens in the frame direction `t` (accounting for its rotation).
fn rim_at(l: &Layer, t: f64) -> f64 {
    let Footprint::Disk(c) = l.footprint else {
        return 1.0;
    };
    let p = [
        l.centre[0] + c * l.size * t.cos(),
        l.centre[1] + c * l.size * t.sin(),
    ];
    let loc = l.locals(p);
    // On the rim exactly, whatever rounding says about r < c.
    l.factor(&[c, loc[1], loc[2], loc[3]])
}

pub(super) fn fmt(v: f64) -> String {
    if v.is_finite() {
        format!("{}", (v * 1e6).round() / 1e6)
    } else {
        format!("{v}")
    }
}
