//! Placements: a behaviour phrase (`turn 90 deg in lens`) or a metric call
//! (`kim(90 deg)`) becomes a metric with argument values.

use super::expr::{Env, Lowering, TimeScope, Want};
use super::suggest::did_you_mean;
use super::{Def, Resolver, arity_error};
use crate::diagnostic::{Code, Diagnostic};
use crate::eval::fold::{fold, value_at};
use crate::ir;
use crate::parse::ast::{PatternItem, Phrase, PhraseArg, PhraseItem, Placement};
use crate::units::Dim;

impl Resolver<'_> {
    /// The metric and argument values a placement stands for: each a code over
    /// `t` (`Code::Const` when it does not vary; always so outside a field).
    pub(super) fn resolve_phrase(
        &mut self,
        m: usize,
        p: &Placement,
        pixel_um: Option<f64>,
        time: TimeScope,
    ) -> Option<(usize, Vec<ir::Code>)> {
        let lets = self.lets(m);
        let env = Env {
            lets: &lets,
            locals: false,
            params: &[],
            pixel_um,
            time,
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
                    values.push(low.varying(&env, a, want_of(*pdim), &format!("`{pname}`")));
                }
                values
                    .into_iter()
                    .collect::<Option<Vec<ir::Code>>>()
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
                    Some((Def::Metric(i), _)) => {
                        // A metric's name with a behaviour's words after it.
                        let i = *i;
                        let mut users: Vec<String> = self
                            .behaviours
                            .iter()
                            .filter(|b| b.metric == i)
                            .map(form)
                            .collect();
                        users.sort();
                        users.dedup();
                        let metric = &self.program.metrics[i];
                        let alone = if metric.params.is_empty() {
                            format!("`{}`", head.name)
                        } else {
                            format!("`{}(…)`", head.name)
                        };
                        let help = if users.is_empty() {
                            format!("place the metric by its name alone: {alone} at …")
                        } else {
                            format!(
                                "place the metric by its name alone ({alone} at …), or write a behaviour built on it: {}",
                                users.join(", ")
                            )
                        };
                        self.diags.push(
                            Diagnostic::error(
                                Code::UnknownBehaviour,
                                format!("`{}` is a metric, not a behaviour", head.name),
                            )
                            .label(head.span, "a metric, followed by words")
                            .help(help),
                        );
                        return None;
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
                        let candidates = names
                            .iter()
                            .chain(&metrics)
                            .map(String::as_str)
                            .filter(|c| *c != head.name);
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
                            values.push(low.varying(&env, e, *want, &format!("`{sname}`")))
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
                let values: Vec<ir::Code> = values.into_iter().collect::<Option<_>>()?;
                let beh = &self.behaviours[b];
                let metric = beh.metric;
                let codes: Vec<ir::Code> =
                    beh.args.iter().map(|c| substitute(c, &values)).collect();
                // Checked at t = 0, like every value that may vary.
                let out: Vec<f64> = codes.iter().map(|c| value_at(c, 0.0)).collect();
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
                Some((metric, codes))
            }
        }
    }
}

/// `code` with each slot `Param(i)` replaced by `slots[i]`, folded where constant.
fn substitute(code: &ir::Code, slots: &[ir::Code]) -> ir::Code {
    use ir::Code as C;
    match code {
        C::Param(i) => slots
            .get(*i as usize)
            .cloned()
            .unwrap_or(C::Const(f64::NAN)),
        C::Const(_) | C::Local(_) => code.clone(),
        C::Neg(a) => fold(C::Neg(Box::new(substitute(a, slots)))),
        C::Bin(op, a, b) => fold(C::Bin(
            *op,
            Box::new(substitute(a, slots)),
            Box::new(substitute(b, slots)),
        )),
        C::Call(f, args) => fold(C::Call(
            *f,
            args.iter().map(|a| substitute(a, slots)).collect(),
        )),
    }
}

/// What a metric parameter of dimension `d` wants.
pub(super) fn want_of(d: Dim) -> Want {
    if d.angle {
        Want::Angle
    } else if d == Dim::TIME {
        Want::Time
    } else {
        Want::Number
    }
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
