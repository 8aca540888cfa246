//! Regions: boundary polygon, conformal map kind, placements and exits.

use std::collections::HashMap;

use super::{Cx, EDGES};
use crate::diagnostic::{Code, Diagnostic};
use crate::parse::ast::{self, RegionStmt};
use crate::resolve::Resolver;
use crate::resolve::program::*;
use crate::source::Span;

impl Resolver<'_> {
    pub(super) fn region(
        &mut self,
        m: usize,
        cx: &Cx,
        r: &ast::RegionDef,
        lens_names: &mut HashMap<String, Span>,
    ) -> Option<Region> {
        let mut seen = HashMap::new();
        let mut polygon = None;
        let mut map = None;
        let mut placements = Vec::new();
        let mut exit_stmts = Vec::new();
        for s in &r.stmts {
            match s {
                RegionStmt::Boundary { points, unit, span } => {
                    self.once(&mut seen, "boundary", *span);
                    let mut verts = Vec::new();
                    let mut spans = Vec::new();
                    let mut ok = true;
                    // `(0,0) (6,0) (6,3) mm`: the unit after the last point is for all of them.
                    let unit = unit.or(points.last().and_then(|p| p.unit));
                    if unit.is_none()
                        && points
                            .iter()
                            .all(|p| p.unit.is_none() && !has_unit(&p.x) && !has_unit(&p.y))
                        && !points.is_empty()
                    {
                        self.diags.push(
                            Diagnostic::error(
                                Code::PolygonWithoutUnit,
                                "the polygon's vertices have no unit",
                            )
                            .label(*span, "no unit")
                            .help(
                                "write the unit after the last vertex, e.g. `(0,0) (6,0) (6,3) mm`",
                            ),
                        );
                        continue;
                    }
                    for p in points {
                        let mut p = p.clone();
                        if p.unit.is_none() {
                            p.unit = unit;
                        } else if let (Some((_, outer)), Some((_, inner))) = (unit, p.unit) {
                            if outer == inner {
                                // the last point's own unit, serving as the polygon's
                            } else {
                                self.diags.push(
                                    Diagnostic::error(
                                        Code::UnitGivenTwice,
                                        "the unit of a vertex is given twice",
                                    )
                                    .label(inner, "on the vertex")
                                    .secondary(outer, "for the whole polygon"),
                                );
                                ok = false;
                                continue;
                            }
                        }
                        match self.point(cx, &p, "a vertex") {
                            Some((x, y)) => {
                                verts.push([x, y]);
                                spans.push(p.span);
                            }
                            None => ok = false,
                        }
                    }
                    if ok && verts.len() < 3 {
                        self.diags.push(
                            Diagnostic::error(Code::TooFewVertices, format!("a polygon needs at least 3 vertices, this one has {}", verts.len()))
                                .label(*span, "too few vertices")
                                .help("list the corners in order: `boundary polygon (0,0) (6,0) (6,3) mm`"),
                        );
                        ok = false;
                    }
                    if ok {
                        polygon = Some((verts, spans, *span));
                    }
                }
                RegionStmt::Map { spec, span } => {
                    self.once(&mut seen, "map", *span);
                    map = Some((spec.clone(), *span));
                }
                RegionStmt::Place(p) => {
                    if let Some(pl) = self.placement(m, cx, p, true, lens_names) {
                        placements.push(pl);
                    }
                }
                RegionStmt::Exit { name, side, span } => {
                    exit_stmts.push((name.clone(), *side, *span))
                }
                // Resolved once the field's phases are known (`timeline`).
                RegionStmt::Phase(_) => {}
            }
        }
        let Some((polygon, vertex_spans, _)) = polygon else {
            if !seen.contains_key("boundary") {
                self.diags.push(
                    Diagnostic::error(
                        Code::NoBoundary,
                        format!("region `{}` has no boundary", r.name.name),
                    )
                    .label(r.name.span, "no `boundary polygon`")
                    .help("add `boundary polygon (x0, y0) (x1, y1) (x2, y2) mm`"),
                );
            }
            return None;
        };
        let n = polygon.len();
        let map = match map {
            None => MapKind::Disk,
            Some((ast::MapSpec::Disk, _)) => MapKind::Disk,
            Some((ast::MapSpec::Strip(ix), span)) => {
                let v = self.vertex_indices(&ix, 2, n, span, "a strip map needs 2 end vertices")?;
                MapKind::Strip { ends: (v[0], v[1]) }
            }
            Some((ast::MapSpec::Rectangle(ix), span)) => {
                let v = self.vertex_indices(
                    &ix,
                    4,
                    n,
                    span,
                    "a rectangle map needs 4 corner vertices",
                )?;
                MapKind::Rectangle {
                    corners: [v[0], v[1], v[2], v[3]],
                }
            }
        };
        Some(Region {
            name: r.name.name.clone(),
            polygon,
            vertex_spans,
            map,
            map_span: seen.get("map").copied(),
            exits: self.exits(&exit_stmts, n),
            placements,
            span: r.name.span,
        })
    }

    fn vertex_indices(
        &mut self,
        ix: &[(u64, Span)],
        want: usize,
        n: usize,
        span: Span,
        msg: &str,
    ) -> Option<Vec<usize>> {
        if ix.len() != want {
            self.diags.push(
                Diagnostic::error(Code::MapVertexCount, format!("{msg}, found {}", ix.len()))
                    .label(span, format!("{} given", ix.len())),
            );
            return None;
        }
        let mut out = Vec::new();
        let mut ok = true;
        for (i, &(v, s)) in ix.iter().enumerate() {
            if v >= n as u64 {
                self.diags.push(
                    Diagnostic::error(Code::NoSuchVertex, format!("the polygon has no vertex {v}"))
                        .label(s, "out of range")
                        .help(format!(
                            "vertices are numbered from 0 to {} in the order written",
                            n - 1
                        )),
                );
                ok = false;
            } else if let Some(&(_, prev)) = ix[..i].iter().find(|(w, _)| *w == v) {
                self.diags.push(
                    Diagnostic::error(Code::VertexNamedTwice, format!("vertex {v} is named twice"))
                        .label(s, "again")
                        .secondary(prev, "first")
                        .help("each end or corner must be a different vertex"),
                );
                ok = false;
            }
            out.push(v as usize);
        }
        ok.then_some(out)
    }

    /// A region's `exit NAME: side I` statements, checked against its `n` vertices.
    fn exits(&mut self, stmts: &[(ast::Ident, (u64, Span), Span)], n: usize) -> Vec<RegionExit> {
        let mut out: Vec<RegionExit> = Vec::new();
        for (name, (side, sspan), span) in stmts {
            if *side >= n as u64 {
                self.diags.push(
                    Diagnostic::error(Code::NoSuchSide, format!("the polygon has no side {side}"))
                        .label(*sspan, "out of range")
                        .help(format!(
                            "side I runs from vertex I to vertex I + 1; here I is 0 to {}",
                            n - 1
                        )),
                );
                continue;
            }
            if EDGES.iter().any(|(e, _)| *e == name.name) {
                self.diags.push(
                    Diagnostic::error(
                        Code::ExitNamedLikeEdge,
                        format!("exit `{}` has the name of a frame edge", name.name),
                    )
                    .label(name.span, "`leaves by` could not tell them apart")
                    .help("choose another name"),
                );
                continue;
            }
            if let Some(prev) = out
                .iter()
                .find(|x| x.name == name.name || x.side == *side as usize)
            {
                let what = if prev.name == name.name {
                    "name"
                } else {
                    "side"
                };
                self.diags.push(
                    Diagnostic::error(
                        Code::DuplicateExit,
                        format!("two exits with the same {what}"),
                    )
                    .label(*span, "second")
                    .secondary(prev.span, "first"),
                );
                continue;
            }
            out.push(RegionExit {
                name: name.name.clone(),
                side: *side as usize,
                span: *span,
            });
        }
        out
    }
}

fn has_unit(e: &ast::Expr) -> bool {
    match &e.kind {
        ast::ExprKind::Number { unit, .. } => unit.is_some(),
        ast::ExprKind::Neg(a) => has_unit(a),
        ast::ExprKind::Binary { lhs, rhs, .. } => has_unit(lhs) || has_unit(rhs),
        ast::ExprKind::Call { args, .. } => args.iter().any(has_unit),
        ast::ExprKind::Var(_) => true,
    }
}
