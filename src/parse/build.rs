//! From pest pairs to the syntax tree.

use pest::iterators::Pair;
use pest::pratt_parser::{Assoc, Op, PrattParser};

use super::ast::*;
use super::{Rule, span_of, tokens};
use crate::diagnostic::{Code, Diagnostic};
use crate::source::{FileId, Span};
use crate::units::Unit;

/// Deepest expression tree we accept (long operator chains nest on one side).
const MAX_EXPR_DEPTH: usize = 256;

pub(crate) struct Builder<'d> {
    file: FileId,
    base: usize,
    diags: &'d mut Vec<Diagnostic>,
}

/// Precedence, lowest first: comparisons, `+ -`, `* /`, unary minus, `^` (right).
static PRATT: std::sync::LazyLock<PrattParser<Rule>> = std::sync::LazyLock::new(|| {
    PrattParser::new()
        .op(Op::infix(Rule::lt, Assoc::Left)
            | Op::infix(Rule::le, Assoc::Left)
            | Op::infix(Rule::gt, Assoc::Left)
            | Op::infix(Rule::ge, Assoc::Left)
            | Op::infix(Rule::eq, Assoc::Left)
            | Op::infix(Rule::ne, Assoc::Left))
        .op(Op::infix(Rule::add, Assoc::Left) | Op::infix(Rule::sub, Assoc::Left))
        .op(Op::infix(Rule::mul, Assoc::Left) | Op::infix(Rule::div, Assoc::Left))
        .op(Op::prefix(Rule::neg))
        .op(Op::infix(Rule::pow, Assoc::Right))
});

type P<'i> = Pair<'i, Rule>;

impl<'d> Builder<'d> {
    pub fn new(file: FileId, base: usize, diags: &'d mut Vec<Diagnostic>) -> Builder<'d> {
        Builder { file, base, diags }
    }

    /// The pair's span without the whitespace pest skips after an optional part.
    fn span(&self, p: &P) -> Span {
        let s = p.as_span();
        let trimmed = trim_trailing(p.as_str()).len();
        Span::new(
            self.file,
            self.base + s.start(),
            self.base + s.start() + trimmed,
        )
    }

    fn ident(&self, p: P) -> Ident {
        Ident {
            name: p.as_str().to_string(),
            span: self.span(&p),
        }
    }

    pub fn item(&mut self, top: P) -> Option<Item> {
        let p = children(top).next()?;
        let span = self.span(&p);
        Some(match p.as_rule() {
            Rule::use_stmt => {
                let t = children(p).next()?;
                let target = match t.as_rule() {
                    Rule::string => {
                        let inner = children(t.clone()).next()?;
                        UseTarget::Path {
                            path: inner.as_str().to_string(),
                            span: self.span(&t),
                        }
                    }
                    _ => UseTarget::Module(self.ident(t)),
                };
                Item::Use(Use { target, span })
            }
            Rule::let_stmt => {
                let mut it = children(p);
                let name = self.ident(it.next()?);
                let value = self.expr(it.next()?);
                Item::Let(Let { name, value, span })
            }
            Rule::metric_def => Item::Metric(self.metric(p, span)?),
            Rule::law_def => Item::Law(self.law(p, span)?),
            Rule::behaviour_def => Item::Behaviour(self.behaviour(p, span)?),
            Rule::field_def => Item::Field(self.field(p, span)?),
            Rule::volume_def => Item::Volume(self.field(p, span)?),
            _ => return None,
        })
    }

    fn metric(&mut self, p: P, span: Span) -> Option<MetricDef> {
        let mut it = children(p).peekable();
        let name = self.ident(it.next()?);
        let mut params = Vec::new();
        if it.peek().map(|p| p.as_rule()) == Some(Rule::params) {
            for param in children(it.next()?) {
                let mut pi = children(param);
                let name = self.ident(pi.next()?);
                let ty = pi.next().map(|t| self.ident(t));
                params.push(Param { name, ty });
            }
        }
        let kind = match it.next()?.as_str() {
            "index" => MetricKind::Index,
            _ => MetricKind::Intensity,
        };
        let body = self.expr(it.next()?);
        let footprint = it
            .next()
            .and_then(|f| children(f).next())
            .map(|e| self.expr(e));
        Some(MetricDef {
            name,
            params,
            kind,
            body,
            footprint,
            span,
        })
    }

    fn law(&mut self, p: P, span: Span) -> Option<LawDef> {
        let mut it = children(p);
        let metric = self.ident(it.next()?);
        let k = children(it.next()?).next()?;
        let text = tokens::join(&tokens::tokens(k.clone(), 0));
        let kind = match k.as_rule() {
            Rule::law_converges => LawKind::Converges,
            Rule::law_period
                if children(k.clone())
                    .last()
                    .is_some_and(|q| q.as_rule() == Rule::law_across) =>
            {
                let across = children(k).last()?;
                LawKind::PeriodAcross(self.ident(children(across).last()?))
            }
            rule => {
                let e = self.expr(children(k).last()?);
                match rule {
                    Rule::law_returns => LawKind::Returns(e),
                    Rule::law_period => LawKind::Period(e),
                    _ => LawKind::Turns(e),
                }
            }
        };
        Some(LawDef {
            metric,
            kind,
            text,
            span,
        })
    }

    fn behaviour(&mut self, p: P, span: Span) -> Option<BehaviourDef> {
        let mut it = children(p);
        let name = self.ident(it.next()?);
        let mut pattern = Vec::new();
        let mut target = None;
        for q in it {
            match q.as_rule() {
                Rule::pattern_word => pattern.push(PatternItem::Word(self.ident(q))),
                Rule::slot => {
                    let mut si = children(q);
                    let name = self.ident(si.next()?);
                    let ty = self.ident(si.next()?);
                    pattern.push(PatternItem::Slot { name, ty });
                }
                Rule::target => target = children(q).next(),
                _ => {}
            }
        }
        let t = target?;
        let (target, args) = match t.as_rule() {
            Rule::call => self.call_parts(t)?,
            _ => (self.ident(children(t).next()?), Vec::new()),
        };
        Some(BehaviourDef {
            name,
            pattern,
            target,
            args,
            span,
        })
    }

    fn call_parts(&mut self, p: P) -> Option<(Ident, Vec<Expr>)> {
        let mut it = children(p);
        let name = self.ident(it.next()?);
        let args = it.map(|a| self.expr(a)).collect();
        Some((name, args))
    }

    fn field(&mut self, p: P, span: Span) -> Option<FieldDecl> {
        let mut it = children(p);
        let name = self.ident(it.next()?);
        let mut stmts = Vec::new();
        for s in it {
            if let Some(st) = self.field_stmt(s) {
                stmts.push(st);
            }
        }
        Some(FieldDecl { name, stmts, span })
    }

    fn quantity(&mut self, p: P) -> Quantity {
        let span = self.span(&p);
        let mut it = children(p);
        let value = it.next().map_or(0.0, |n| parse_number(n.as_str()));
        let unit = it.next().map(|u| (unit_of(u.as_str()), self.span(&u)));
        Quantity { value, unit, span }
    }

    fn key_values<'i>(&mut self, opts: impl Iterator<Item = P<'i>>) -> Vec<KeyValue> {
        let mut out = Vec::new();
        for o in opts {
            let parts: Vec<P> = children(o).collect();
            let (k, q, v) = match parts.as_slice() {
                [k, v] => (k, None, v),
                [k, q, v] => (k, Some(q), v),
                _ => continue,
            };
            out.push(KeyValue {
                key: self.ident(k.clone()),
                qualifier: q.map(|q| self.ident(q.clone())),
                value: self.expr(v.clone()),
            });
        }
        out
    }

    fn field_stmt(&mut self, p: P) -> Option<FieldStmt> {
        let span = self.span(&p);
        Some(match p.as_rule() {
            Rule::frame_stmt => {
                let mut it = children(p);
                let w = self.quantity(it.next()?);
                let h = self.quantity(it.next()?);
                FieldStmt::Frame { w, h, span }
            }
            Rule::pixel_stmt => FieldStmt::Pixel {
                size: self.expr(children(p).next()?),
                span,
            },
            Rule::origin_stmt => {
                let o = children(p).next()?;
                let origin = match o.as_rule() {
                    Rule::point => Origin::Point(self.point(o)?),
                    _ => match o.as_str() {
                        "bottom left" => Origin::BottomLeft,
                        "top left" => Origin::TopLeft,
                        _ => Origin::Center,
                    },
                };
                FieldStmt::Origin { origin, span }
            }
            Rule::robot_stmt => {
                let (mut vary, mut noise) = (Vec::new(), Vec::new());
                let mut opts = Vec::new();
                for c in children(p) {
                    match c.as_rule() {
                        Rule::vary_clause => vary.extend(self.vary_items(c)),
                        Rule::noise_clause => noise.extend(self.noise_items(c)),
                        _ => opts.push(c),
                    }
                }
                FieldStmt::Robot {
                    opts: self.key_values(opts.into_iter()),
                    vary,
                    noise,
                    span,
                }
            }
            Rule::background_stmt => FieldStmt::Background {
                value: self.expr(children(p).next()?),
                span,
            },
            Rule::projector_stmt => {
                let mut opts = Vec::new();
                let mut white = None;
                let mut calibration = Vec::new();
                for o in children(p) {
                    let mut oi = children(o);
                    let first = oi.next()?;
                    if matches!(first.as_rule(), Rule::response_opt | Rule::flatfield_opt) {
                        let mut fi = children(first);
                        let key = self.ident(fi.next()?);
                        let s = fi.next()?;
                        let path = children(s.clone()).next()?.as_str().to_string();
                        let span = self.span(&s);
                        calibration.push(CalibrationOpt::File { key, path, span });
                    } else if first.as_rule() == Rule::dither_opt {
                        let mut fi = children(first);
                        let key = self.ident(fi.next()?);
                        let mode = self.ident(fi.next()?);
                        calibration.push(CalibrationOpt::Dither { key, mode });
                    } else if first.as_rule() == Rule::white_opt {
                        let wspan = self.span(&first);
                        let w = children(first).next()?;
                        let value = match w.as_rule() {
                            Rule::white_max => White::Max,
                            Rule::white_percentile => {
                                White::Percentile(self.expr(children(w).next()?))
                            }
                            _ => White::Value(self.expr(w)),
                        };
                        white = Some((value, wspan));
                    } else {
                        let key = self.ident(first);
                        let mut value = oi.next()?;
                        let mut qualifier = None;
                        if value.as_rule() == Rule::blur_fwhm {
                            qualifier = Some(self.ident(value));
                            value = oi.next()?;
                        }
                        let value = self.expr(value);
                        opts.push(KeyValue {
                            key,
                            qualifier,
                            value,
                        });
                    }
                }
                FieldStmt::Projector {
                    opts,
                    white,
                    calibration,
                    span,
                }
            }
            Rule::box_stmt => {
                let mut it = children(p);
                let a = self.quantity(it.next()?);
                let b = self.quantity(it.next()?);
                let c = self.quantity(it.next()?);
                FieldStmt::Box {
                    sides: [a, b, c],
                    span,
                }
            }
            Rule::voxel_stmt => FieldStmt::Voxel {
                size: self.expr(children(p).next()?),
                span,
            },
            Rule::lens_stmt | Rule::place_stmt => FieldStmt::Place(self.placement(p)?),
            Rule::phase_def => FieldStmt::Phase(self.phase(p, span)?),
            Rule::fade_stmt => FieldStmt::Fade {
                duration: self.expr(children(p).next()?),
                span,
            },
            Rule::cycle_def => FieldStmt::Cycle {
                items: children(p).filter_map(|q| self.field_stmt(q)).collect(),
                span,
            },
            Rule::frames_stmt => {
                let mut it = children(p);
                let rate = self.expr(it.next()?);
                let per = self.ident(it.next()?);
                let until = it
                    .next()
                    .and_then(|f| children(f).next())
                    .map(|e| self.expr(e));
                FieldStmt::Frames {
                    rate,
                    per,
                    until,
                    span,
                }
            }
            Rule::region_def => FieldStmt::Region(self.region(p, span)?),
            Rule::verify_def => FieldStmt::Verify(self.verify(p, span)?),
            _ => return None,
        })
    }

    fn placement(&mut self, p: P) -> Option<Placement> {
        let span = self.span(&p);
        let is_lens = p.as_rule() == Rule::lens_stmt;
        let mut it = children(p).peekable();
        let lens = if is_lens {
            Some(self.ident(it.next()?))
        } else {
            None
        };
        let ph = it.next()?;
        let phrase_span = self.span(&ph);
        let phrase_text = tokens::join(&tokens::tokens(ph.clone(), 0));
        let mut inner = children(ph).peekable();
        let phrase = if inner.peek().map(|f| f.as_rule()) == Some(Rule::call) {
            let (name, args) = self.call_parts(inner.next()?)?;
            Phrase::Call { name, args }
        } else {
            let mut items = Vec::new();
            for q in inner {
                match q.as_rule() {
                    Rule::phrase_word => items.push(PhraseItem::Word(self.ident(q))),
                    Rule::phrase_arg => {
                        let a = children(q).next()?;
                        let arg = match a.as_rule() {
                            Rule::point => PhraseArg::Point(self.point(a)?),
                            _ => PhraseArg::Expr(self.expr_primary(a)),
                        };
                        items.push(PhraseItem::Arg(arg));
                    }
                    _ => {}
                }
            }
            Phrase::Words(items)
        };
        let mut opts = Vec::new();
        for o in it {
            let ospan = self.span(&o);
            let opt = match o.as_rule() {
                Rule::at_opt => PlaceOpt::At(self.point(children(o).next()?)?),
                Rule::radius_opt => PlaceOpt::Radius(self.expr(children(o).next()?)),
                Rule::scale_opt => PlaceOpt::Scale(self.expr(children(o).next()?)),
                Rule::rotate_opt => PlaceOpt::Rotate(self.expr(children(o).next()?)),
                Rule::compose_opt => PlaceOpt::Compose,
                Rule::axis_opt => PlaceOpt::Axis(self.point(children(o).next()?)?),
                _ => continue,
            };
            opts.push((opt, ospan));
        }
        Some(Placement {
            lens,
            phrase,
            phrase_span,
            phrase_text,
            opts,
            span,
        })
    }

    /// `phase NAME [for D] { … }` (a field's or a region's).
    fn phase(&mut self, p: P, span: Span) -> Option<PhaseDef> {
        let mut it = children(p);
        let name = self.ident(it.next()?);
        let mut duration = None;
        let mut placements = Vec::new();
        for q in it {
            match q.as_rule() {
                Rule::phase_for => duration = children(q).next().map(|e| self.expr(e)),
                Rule::lens_stmt | Rule::place_stmt => placements.extend(self.placement(q)),
                _ => {}
            }
        }
        Some(PhaseDef {
            name,
            duration,
            placements,
            span,
        })
    }

    fn region(&mut self, p: P, span: Span) -> Option<RegionDef> {
        let mut it = children(p);
        let name = self.ident(it.next()?);
        let mut stmts = Vec::new();
        for s in it {
            let sspan = self.span(&s);
            match s.as_rule() {
                Rule::boundary_stmt => {
                    let mut points = Vec::new();
                    let mut unit = None;
                    for q in children(s) {
                        match q.as_rule() {
                            Rule::point => points.extend(self.point(q)),
                            Rule::unit => unit = Some((unit_of(q.as_str()), self.span(&q))),
                            _ => {}
                        }
                    }
                    stmts.push(RegionStmt::Boundary {
                        points,
                        unit,
                        span: sspan,
                    });
                }
                Rule::map_stmt => {
                    let m = children(s).next()?;
                    let indices = |b: &Self, m: P| -> Vec<(u64, Span)> {
                        children(m)
                            .flat_map(|l| children(l))
                            .map(|v| (v.as_str().parse().unwrap_or(u64::MAX), b.span(&v)))
                            .collect()
                    };
                    let spec = match m.as_rule() {
                        Rule::map_strip => MapSpec::Strip(indices(self, m)),
                        Rule::map_rectangle => MapSpec::Rectangle(indices(self, m)),
                        _ => MapSpec::Disk,
                    };
                    stmts.push(RegionStmt::Map { spec, span: sspan });
                }
                Rule::exit_stmt => {
                    let mut it = children(s);
                    let name = self.ident(it.next()?);
                    let side = self.count(&it.next()?);
                    stmts.push(RegionStmt::Exit {
                        name,
                        side,
                        span: sspan,
                    });
                }
                Rule::lens_stmt | Rule::place_stmt => {
                    stmts.push(RegionStmt::Place(self.placement(s)?));
                }
                Rule::region_phase => stmts.push(RegionStmt::Phase(self.phase(s, sspan)?)),
                _ => {}
            }
        }
        Some(RegionDef { name, stmts, span })
    }

    fn vary_items(&mut self, p: P) -> Vec<VaryItem> {
        let mut out = Vec::new();
        for item in children(p) {
            let span = self.span(&item);
            let mut it = children(item);
            let (Some(k), Some(v)) = (it.next(), it.next()) else {
                continue;
            };
            out.push(VaryItem {
                key: self.ident(k),
                value: self.expr(v),
                span,
            });
        }
        out
    }

    fn noise_items(&mut self, p: P) -> Vec<NoiseItem> {
        let mut out = Vec::new();
        for item in children(p) {
            let span = self.span(&item);
            let mut it = children(item);
            let (Some(k), Some(v), Some(u)) = (it.next(), it.next(), it.next()) else {
                continue;
            };
            out.push(NoiseItem {
                key: self.ident(k),
                value: parse_number(v.as_str()),
                value_span: self.span(&v),
                unit: self.ident(u),
                span,
            });
        }
        out
    }

    fn count(&self, p: &P) -> (u64, Span) {
        (p.as_str().parse().unwrap_or(u64::MAX), self.span(p))
    }

    fn verify(&mut self, p: P, span: Span) -> Option<VerifyDef> {
        let mut name = None;
        let mut stmts = Vec::new();
        for s in children(p) {
            let sspan = self.span(&s);
            match s.as_rule() {
                Rule::ident => name = Some(self.ident(s)),
                Rule::robot_one | Rule::robots_stmt => {
                    let many = s.as_rule() == Rule::robots_stmt;
                    let mut it = children(s);
                    let count = if many {
                        Some(self.count(&it.next()?))
                    } else {
                        None
                    };
                    let l = it.next()?;
                    let layout = match l.as_rule() {
                        Rule::layout_line => {
                            let mut li = children(l);
                            Layout::Line(self.point(li.next()?)?, self.point(li.next()?)?)
                        }
                        Rule::layout_grid => {
                            let mut li = children(l);
                            let nx = self.count(&li.next()?);
                            let ny = self.count(&li.next()?);
                            let mut next = li.next()?;
                            let nz = if next.as_rule() == Rule::integer {
                                let nz = self.count(&next);
                                next = li.next()?;
                                Some(nz)
                            } else {
                                None
                            };
                            let from = self.point(next)?;
                            let to = self.point(li.next()?)?;
                            Layout::Grid {
                                nx,
                                ny,
                                nz,
                                from,
                                to,
                            }
                        }
                        _ => Layout::At(self.point(children(l).next()?)?),
                    };
                    let mut clauses = Vec::new();
                    for c in it {
                        let cspan = self.span(&c);
                        let rule = c.as_rule();
                        let e = self.expr(children(c).next()?);
                        let clause = match rule {
                            Rule::heading_opt => RobotClause::Heading(e),
                            Rule::elevation_opt => RobotClause::Elevation(e),
                            Rule::spread_opt => RobotClause::Spread(e),
                            _ => RobotClause::For(e),
                        };
                        clauses.push((clause, cspan));
                    }
                    stmts.push(VerifyStmt::Robots(RobotSet {
                        count,
                        layout,
                        clauses,
                        span: sspan,
                    }));
                }
                Rule::model_stmt => {
                    let name = self.ident(children(s).next()?);
                    stmts.push(VerifyStmt::Model { name, span: sspan });
                }
                Rule::vary_clause => stmts.push(VerifyStmt::Vary {
                    items: self.vary_items(s),
                    span: sspan,
                }),
                Rule::noise_clause => stmts.push(VerifyStmt::Noise {
                    items: self.noise_items(s),
                    span: sspan,
                }),
                Rule::samples_stmt => stmts.push(VerifyStmt::Samples {
                    count: self.count(&children(s).next()?),
                    span: sspan,
                }),
                Rule::expect_stmt => {
                    let text = tokens::join(&tokens::tokens(s.clone(), 0));
                    let mut it = children(s).peekable();
                    let on = if it.peek().map(|q| q.as_rule()) == Some(Rule::on_clause) {
                        let q = it.next()?;
                        let qspan = self.span(&q);
                        let t = children(q).next()?;
                        Some((t.as_str().to_string(), qspan))
                    } else {
                        None
                    };
                    let quantifier = if it.peek().map(|q| q.as_rule()) == Some(Rule::quantifier) {
                        let q = it.next()?;
                        let qspan = self.span(&q);
                        let inner = children(q).next()?;
                        let quant = match inner.as_rule() {
                            Rule::q_all => Quantifier::All,
                            Rule::q_none => Quantifier::None,
                            Rule::q_at_most => {
                                Quantifier::AtMost(self.expr(children(inner).next()?))
                            }
                            _ => Quantifier::AtLeast(self.expr(children(inner).next()?)),
                        };
                        Some((quant, qspan))
                    } else {
                        None
                    };
                    let e = it.next()?;
                    let confidence = it.next().and_then(|c| {
                        let cspan = self.span(&c);
                        Some((self.expr(children(c).next()?), cspan))
                    });
                    let rule = e.as_rule();
                    let mut ei = children(e);
                    let what = match rule {
                        Rule::e_arrive => {
                            let mut within = None;
                            let mut of = None;
                            let mut by = None;
                            for a in ei {
                                match a.as_rule() {
                                    Rule::point => of = self.point(a),
                                    Rule::arrive_by => {
                                        by = children(a).last().map(|e| self.expr(e))
                                    }
                                    _ => within = Some(self.expr(a)),
                                }
                            }
                            Expectation::Arrive { within, of, by }
                        }
                        Rule::e_no_wall => Expectation::NoWallContact,
                        Rule::e_no_collision => Expectation::NoCollision {
                            within: self.expr(ei.next()?),
                        },
                        Rule::e_visit => {
                            let mut stops = Vec::new();
                            for v in ei {
                                let vspan = self.span(&v);
                                let mut vi = children(v);
                                let point = self.point(vi.next()?)?;
                                let within = self.expr(vi.next()?);
                                stops.push(VisitStop {
                                    point,
                                    within,
                                    span: vspan,
                                });
                            }
                            Expectation::Visit(stops)
                        }
                        Rule::e_turned => Expectation::Turned {
                            angle: self.expr(ei.next()?),
                            tol: self.expr(ei.next()?),
                        },
                        Rule::e_returns => Expectation::Returns {
                            tol: self.expr(ei.next()?),
                        },
                        Rule::e_period => Expectation::Period {
                            period: self.expr(ei.next()?),
                            tol: self.expr(ei.next()?),
                        },
                        _ => {
                            let l = ei.next()?;
                            if l.as_rule() == Rule::leaves_frame && l.as_str() == "volume" {
                                Expectation::LeavesVolume
                            } else if l.as_rule() == Rule::leaves_frame {
                                Expectation::LeavesFrame
                            } else {
                                Expectation::LeavesBy(self.ident(children(l).next()?))
                            }
                        }
                    };
                    stmts.push(VerifyStmt::Expect(Expect {
                        on,
                        quantifier,
                        what,
                        text,
                        confidence,
                        span: sspan,
                    }));
                }
                _ => {}
            }
        }
        Some(VerifyDef { name, stmts, span })
    }

    fn point(&mut self, p: P) -> Option<Point> {
        let span = self.span(&p);
        let mut is_virtual = false;
        let mut coords = Vec::new();
        let mut unit = None;
        for q in children(p) {
            match q.as_rule() {
                Rule::virtual_kw => is_virtual = true,
                Rule::expr => coords.push(self.expr(q)),
                Rule::unit => unit = Some((unit_of(q.as_str()), self.span(&q))),
                _ => {}
            }
        }
        let z = (coords.len() == 3)
            .then(|| coords.pop())
            .flatten()
            .map(Box::new);
        let y = coords.pop()?;
        let x = coords.pop()?;
        Some(Point {
            x,
            y,
            z,
            unit,
            is_virtual,
            span,
        })
    }

    /// An `expr` pair, through the Pratt parser.
    pub fn expr(&mut self, p: P) -> Expr {
        let span = self.span(&p);
        let (e, depth) = self.pratt_expr(p);
        if depth > MAX_EXPR_DEPTH {
            self.diags.push(
                Diagnostic::error(Code::ExprTooDeep, "expression is too deeply nested")
                    .label(
                        span,
                        format!("more than {MAX_EXPR_DEPTH} operations nest here"),
                    )
                    .help("split it into `let` definitions"),
            );
            return Expr {
                kind: ExprKind::Number {
                    value: 0.0,
                    unit: None,
                },
                span,
            };
        }
        e
    }

    fn pratt_expr(&mut self, p: P) -> (Expr, usize) {
        let file = self.file;
        let base = self.base;
        PRATT
            .map_primary(|q| self.expr_primary_depth(q))
            .map_prefix(move |op, (rhs, d): (Expr, usize)| {
                let span = span_of(file, base, op.as_span()).to(rhs.span);
                (
                    Expr {
                        kind: ExprKind::Neg(Box::new(rhs)),
                        span,
                    },
                    d + 1,
                )
            })
            .map_infix(|(lhs, dl): (Expr, usize), op, (rhs, dr): (Expr, usize)| {
                let op = match op.as_rule() {
                    Rule::add => BinOp::Add,
                    Rule::sub => BinOp::Sub,
                    Rule::mul => BinOp::Mul,
                    Rule::div => BinOp::Div,
                    Rule::pow => BinOp::Pow,
                    Rule::lt => BinOp::Lt,
                    Rule::le => BinOp::Le,
                    Rule::gt => BinOp::Gt,
                    Rule::ge => BinOp::Ge,
                    Rule::eq => BinOp::Eq,
                    _ => BinOp::Ne,
                };
                let span = lhs.span.to(rhs.span);
                let depth = dl.max(dr) + 1;
                if depth > MAX_EXPR_DEPTH {
                    // Keep the tree shallow; `expr` reports the problem once.
                    return (lhs, depth);
                }
                (
                    Expr {
                        kind: ExprKind::Binary {
                            op,
                            lhs: Box::new(lhs),
                            rhs: Box::new(rhs),
                        },
                        span,
                    },
                    depth,
                )
            })
            .parse(children(p))
    }

    /// A primary (call, quantity, var, paren) outside of the Pratt loop.
    pub fn expr_primary(&mut self, p: P) -> Expr {
        let (e, depth) = self.expr_primary_depth(p);
        if depth > MAX_EXPR_DEPTH {
            return Expr {
                kind: ExprKind::Number {
                    value: 0.0,
                    unit: None,
                },
                span: e.span,
            };
        }
        e
    }

    fn expr_primary_depth(&mut self, p: P) -> (Expr, usize) {
        let span = self.span(&p);
        match p.as_rule() {
            Rule::quantity => {
                let q = self.quantity(p);
                (
                    Expr {
                        kind: ExprKind::Number {
                            value: q.value,
                            unit: q.unit,
                        },
                        span,
                    },
                    1,
                )
            }
            Rule::var => {
                let id = children(p).next().map(|i| self.ident(i));
                let id = id.unwrap_or(Ident {
                    name: String::new(),
                    span,
                });
                (
                    Expr {
                        kind: ExprKind::Var(id),
                        span,
                    },
                    1,
                )
            }
            Rule::call => {
                let mut it = children(p);
                let name = it.next().map(|n| self.ident(n)).unwrap_or(Ident {
                    name: String::new(),
                    span,
                });
                let mut depth = 1;
                let mut args = Vec::new();
                for a in it {
                    let (e, d) = self.pratt_expr(a);
                    depth = depth.max(d + 1);
                    args.push(e);
                }
                (
                    Expr {
                        kind: ExprKind::Call { name, args },
                        span,
                    },
                    depth,
                )
            }
            Rule::paren => match children(p).next() {
                Some(inner) => {
                    let (mut e, d) = self.pratt_expr(inner);
                    e.span = span;
                    (e, d)
                }
                None => (zero(span), 1),
            },
            Rule::expr => self.pratt_expr(p),
            _ => (zero(span), 1),
        }
    }
}

fn zero(span: Span) -> Expr {
    Expr {
        kind: ExprKind::Number {
            value: 0.0,
            unit: None,
        },
        span,
    }
}

/// Literal text to f64. Overflow gives infinity, which resolve reports with the span.
fn parse_number(text: &str) -> f64 {
    text.parse().unwrap_or(f64::NAN)
}

fn unit_of(text: &str) -> Unit {
    Unit::parse(text).unwrap_or(Unit::Um)
}

/// The children of a pair, without keyword pairs (`kw_*`): they carry nothing the builder needs.
fn children(p: P<'_>) -> impl Iterator<Item = P<'_>> {
    p.into_inner().filter(|q| !is_keyword(q.as_rule()))
}

fn is_keyword(r: Rule) -> bool {
    format!("{r:?}").starts_with("kw_")
}

/// A pair's text without the whitespace and comments pest skipped after its last token.
fn trim_trailing(text: &str) -> &str {
    let mut t = text.trim_end();
    loop {
        let line_start = t.rfind('\n').map_or(0, |i| i + 1);
        // A `#` after the last newline, outside a quoted path, starts a comment.
        let last = &t[line_start..];
        let cut = last
            .find('#')
            .filter(|&i| last[..i].matches('"').count().is_multiple_of(2));
        match cut {
            Some(i) if line_start + i > 0 => t = t[..line_start + i].trim_end(),
            _ => return t,
        }
    }
}
