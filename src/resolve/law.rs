//! `law METRIC: …`: the exact behaviour a metric promises, so that reports can
//! compare it with the simulated robots without the compiler knowing any lens.

use super::Resolver;
use super::expr::{Env, Lowering, TimeScope};
use super::program::{Footprint, Law, LawKind, Metric};
use crate::diagnostic::{Code, Diagnostic};
use crate::ir::Local;
use crate::parse::ast;
use crate::units::Dim;

const TIME_HELP: &str = "times in a law are plain numbers in units of R / k: the metric's radius (or scale) over the robot's speed calibration";

impl Resolver<'_> {
    pub(super) fn resolve_law(&mut self, m: usize, l: &ast::LawDef) {
        let Some(metric) = self.metric_in_scope(m, &l.metric) else {
            return;
        };
        let lets = self.lets(m);
        let params = self.program.metrics[metric].params.clone();
        let env = Env {
            lets: &lets,
            locals: false,
            params: &params,
            pixel_um: None,
            time: TimeScope::None,
        };
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let mut value = |e: &ast::Expr, want: Dim, what: &str, help: &str| {
            let (code, ty) = low.lower(&env, e)?;
            if ty.boolean || ty.dim != want {
                let found = if ty.boolean {
                    "a comparison".to_string()
                } else {
                    ty.dim.describe()
                };
                low.diags.push(
                    Diagnostic::error(
                        Code::LawDimension,
                        format!("{what} must be {}, found {found}", want.describe()),
                    )
                    .label(e.span, found)
                    .help(help.to_string()),
                );
                return None;
            }
            Some(code)
        };
        let kind = match &l.kind {
            ast::LawKind::Returns(e) => {
                value(e, Dim::NONE, "the return time of a law", TIME_HELP).map(LawKind::Returns)
            }
            ast::LawKind::Period(e) => {
                value(e, Dim::NONE, "the period of a law", TIME_HELP).map(LawKind::Period)
            }
            ast::LawKind::Turns(e) => value(
                e,
                Dim::ANGLE,
                "the turn of a law",
                "a turn is an angle: `turns theta`, `turns 90 deg`",
            )
            .map(LawKind::Turns),
            ast::LawKind::Converges => Some(LawKind::Converges),
            ast::LawKind::PeriodAcross(axis) => profile_axis(&self.program.metrics[metric], axis)
                .map_err(|d| low.diags.push(d))
                .ok(),
        };
        let Some(kind) = kind else {
            return;
        };
        self.program.metrics[metric].laws.push(Law {
            kind,
            text: l.text.clone(),
            span: l.span,
        });
    }
}

/// The law of a `period across` law, if the metric is a profile along its axis:
/// a body of that coordinate alone, and no rim but a band along the other axis;
/// for `rho` (the distance from the local z axis) a body of `x` and `y` alone and
/// no rim.
fn profile_axis(m: &Metric, axis: &ast::Ident) -> Result<LawKind, Diagnostic> {
    let (law, others) = match axis.name.as_str() {
        "x" => (
            LawKind::PeriodAcross(Local::X),
            vec![("r", Local::R), ("y", Local::Y), ("phi", Local::Phi)],
        ),
        "rho" => (
            LawKind::PeriodAcrossAxis,
            vec![("r", Local::R), ("phi", Local::Phi), ("z", Local::Z)],
        ),
        _ => (
            LawKind::PeriodAcross(Local::Y),
            vec![("r", Local::R), ("x", Local::X), ("phi", Local::Phi)],
        ),
    };
    let local = match law {
        LawKind::PeriodAcross(l) => Some(l),
        _ => None,
    };
    let uses: Vec<&str> = others
        .iter()
        .filter(|(_, l)| m.body.uses_local(*l))
        .map(|(n, _)| *n)
        .collect();
    let rim = match m.footprint {
        Footprint::Whole => None,
        Footprint::Band(_) if local == Some(Local::Y) => None,
        Footprint::Band(_) => Some("a rim across `x` (a band in `y`)"),
        Footprint::Disk(_) => Some("a round rim (`within r < …`)"),
    };
    let why = match (uses.as_slice(), rim) {
        ([], None) => return Ok(law),
        ([], Some(rim)) => format!("`{}` has {rim}", m.name),
        (uses, _) => format!(
            "`{}` depends on {}",
            m.name,
            uses.iter()
                .map(|u| format!("`{u}`"))
                .collect::<Vec<_>>()
                .join(" and ")
        ),
    };
    let (what, example) = match local {
        Some(_) => (format!("`{}`", axis.name), format!("{}^2", axis.name)),
        None => (
            "the distance from the local z axis (`x` and `y`)".to_string(),
            "(x^2 + y^2)".to_string(),
        ),
    };
    Err(Diagnostic::error(
        Code::LawProfile,
        format!(
            "a `period across {}` law needs a metric of {what} alone",
            axis.name
        ),
    )
    .label(axis.span, why)
    .help(format!(
        "the exact period is computed from the index along `{}`, which must be all the \
         field varies with (e.g. `metric m(A) = index 1 - A * {example} / 2`); state another \
         metric's period as `period T`",
        axis.name
    )))
}
