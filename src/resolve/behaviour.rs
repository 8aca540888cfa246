//! Placements: a behaviour phrase (`turn 90 deg in lens`) or a metric call
//! (`kim(90 deg)`) becomes a metric with argument values.

use super::expr::{Env, Lowering, Want};
use super::suggest::did_you_mean;
use super::{Def, Resolver, arity_error};
use crate::diagnostic::{Code, Diagnostic};
use crate::parse::ast::{PatternItem, Phrase, PhraseArg, PhraseItem, Placement};
use crate::units::Dim;

impl Resolver<'_> {
    /// The metric and argument values a placement stands for.
    pub(super) fn resolve_phrase(
        &mut self,
        m: usize,
        p: &Placement,
        pixel_um: Option<f64>,
    ) -> Option<(usize, Vec<f64>)> {
        let lets = self.lets(m);
        let env = Env {
            lets: &lets,
            locals: false,
            params: &[],
            pixel_um,
        };
        match &p.phrase {
            Phrase::Call { name, args } => {
                let metric = self.metric_in_scope(m, name)?;
                let params = self.program.metrics[metric].params.clone();
                if params.len() != args.len() {
                    self.diags.push(arity_error(
                        &self.program.metrics[metric],
                        args.len(),
                        p.phrase_span,
                    ));
                    return None;
                }
                let mut low = Lowering {
                    diags: &mut self.diags,
                };
                let mut values = Vec::new();
                for (a, (pname, pdim)) in args.iter().zip(&params) {
                    values.push(low.constant(&env, a, want_of(*pdim), &format!("`{pname}`")));
                }
                values
                    .into_iter()
                    .collect::<Option<Vec<f64>>>()
                    .map(|v| (metric, v))
            }
            Phrase::Words(items) => {
                let PhraseItem::Word(head) = &items[0] else {
                    return None;
                };
                let list = match self.modules[m].scope.get(&head.name) {
                    Some((Def::Behaviours(list), _)) => list.clone(),
                    Some((Def::Metric(i), _)) if items.len() == 1 => {
                        let i = *i;
                        if !self.program.metrics[i].params.is_empty() {
                            self.diags.push(arity_error(
                                &self.program.metrics[i],
                                0,
                                p.phrase_span,
                            ));
                            return None;
                        }
                        return Some((i, Vec::new()));
                    }
                    _ => {
                        let names: Vec<String> = self.modules[m]
                            .scope
                            .iter()
                            .filter(|(_, (d, _))| matches!(d, Def::Behaviours(_)))
                            .map(|(n, _)| n.clone())
                            .collect();
                        let mut d = Diagnostic::error(
                            Code::UnknownBehaviour,
                            format!("unknown behaviour `{}`", head.name),
                        )
                        .label(head.span, "no behaviour of this name");
                        // A lone word may also name a metric: suggest either.
                        let metrics: Vec<String> = self.modules[m]
                            .scope
                            .iter()
                            .filter(|(_, (d, _))| matches!(d, Def::Metric(_)))
                            .map(|(n, _)| n.clone())
                            .collect();
                        let candidates = names.iter().chain(&metrics).map(String::as_str);
                        d = match did_you_mean(&head.name, candidates) {
                            Some(h) => d.help(h),
                            None if names.is_empty() => {
                                d.help("no behaviours are defined: did you forget `use lenses`?")
                            }
                            None => {
                                let mut n = names.clone();
                                n.sort();
                                d.help(format!("the behaviours here are {}", n.join(", ")))
                            }
                        };
                        self.diags.push(d);
                        return None;
                    }
                };
                let rest = &items[1..];
                let Some(&b) = list
                    .iter()
                    .find(|&&b| matches(&self.behaviours[b].def.pattern, rest))
                else {
                    let forms: Vec<String> =
                        list.iter().map(|&b| form(&self.behaviours[b])).collect();
                    self.diags.push(
                        Diagnostic::error(
                            Code::NoMatchingForm,
                            format!("these words do not match any form of `{}`", head.name),
                        )
                        .label(p.phrase_span, "no matching form")
                        .secondary(self.behaviours[list[0]].def.name.span, "defined here")
                        .help(format!("write {}", forms.join(" or "))),
                    );
                    return None;
                };
                let slots = self.behaviours[b].slots.clone();
                let mut low = Lowering {
                    diags: &mut self.diags,
                };
                let mut values = Vec::new();
                let args = rest.iter().filter_map(|i| match i {
                    PhraseItem::Arg(a) => Some(a),
                    PhraseItem::Word(_) => None,
                });
                for (a, (sname, _, want)) in args.zip(&slots) {
                    match a {
                        PhraseArg::Expr(e) => {
                            values.push(low.constant(&env, e, *want, &format!("`{sname}`")))
                        }
                        PhraseArg::Point(pt) => {
                            low.diags.push(
                                Diagnostic::error(
                                    Code::NotAPoint,
                                    format!("`{sname}` is not a point"),
                                )
                                .label(pt.span, "a point here")
                                .help("a point is given with `at`"),
                            );
                            values.push(None);
                        }
                    }
                }
                let values: Vec<f64> = values.into_iter().collect::<Option<_>>()?;
                let beh = &self.behaviours[b];
                let metric = beh.metric;
                let out: Vec<f64> = beh
                    .args
                    .iter()
                    .map(|c| crate::eval::fold::value(c, &[0.0; 4], &values))
                    .collect();
                if let Some(bad) = out.iter().position(|v| !v.is_finite()) {
                    self.diags.push(
                        Diagnostic::error(
                            Code::BehaviourValueNotFinite,
                            "the behaviour gives its metric a value that is not finite",
                        )
                        .label(
                            p.phrase_span,
                            format!(
                                "argument {} of `{}` is {}",
                                bad + 1,
                                self.program.metrics[metric].name,
                                out[bad]
                            ),
                        )
                        .secondary(beh.def.span, "defined here"),
                    );
                    return None;
                }
                Some((metric, out))
            }
        }
    }
}

fn want_of(d: Dim) -> Want {
    if d.angle { Want::Angle } else { Want::Number }
}

fn matches(pattern: &[PatternItem], items: &[PhraseItem]) -> bool {
    pattern.len() == items.len()
        && pattern.iter().zip(items).all(|(p, i)| match (p, i) {
            (PatternItem::Word(a), PhraseItem::Word(b)) => a.name == b.name,
            (PatternItem::Slot { .. }, PhraseItem::Arg(_)) => true,
            _ => false,
        })
}

fn form(b: &super::Behaviour) -> String {
    let mut s = format!("`{}", b.def.name.name);
    for p in &b.def.pattern {
        match p {
            PatternItem::Word(w) => s += &format!(" {}", w.name),
            PatternItem::Slot { ty, .. } => s += &format!(" <{}>", ty.name),
        }
    }
    s + "`"
}
