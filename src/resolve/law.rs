//! `law METRIC: …`: the exact behaviour a metric promises, so that reports can
//! compare it with the simulated robots without the compiler knowing any lens.

use super::Resolver;
use super::expr::{Env, Lowering};
use super::program::{Law, LawKind};
use crate::diagnostic::{Code, Diagnostic};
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
