//! One placement: a behaviour or metric with its centre, size, rotation and footprint.

use std::collections::HashMap;

use super::{Cx, positive};
use crate::diagnostic::{Code, Diagnostic};
use crate::eval::fold::value_at;
use crate::ir;
use crate::parse::ast::{self, PlaceOpt};
use crate::resolve::Resolver;
use crate::resolve::expr::{Lowering, Want};
use crate::resolve::program::*;
use crate::resolve::time::Motion;
use crate::source::Span;

impl Resolver<'_> {
    pub(super) fn placement(
        &mut self,
        m: usize,
        cx: &Cx,
        p: &ast::Placement,
        in_region: bool,
        lens_names: &mut HashMap<String, Span>,
    ) -> Option<Placed> {
        if let Some(name) = &p.lens
            && let Some(prev) = lens_names.insert(name.name.clone(), name.span)
        {
            self.diags.push(
                Diagnostic::error(
                    Code::DuplicateLens,
                    format!("lens `{}` is placed twice", name.name),
                )
                .label(name.span, "second lens of this name")
                .secondary(prev, "first placed here")
                .help("give each lens its own name"),
            );
        }
        let resolved = self.resolve_phrase(m, p, cx.pixel_um, cx.time);
        let mut seen = HashMap::new();
        let mut at: Option<([ir::Code; 2], bool)> = None;
        let mut size: Option<ir::Code> = None;
        let mut rotation = ir::Code::Const(0.0);
        let mut compose = false;
        let size_want = if in_region {
            Want::Number
        } else {
            Want::Length
        };
        for (opt, span) in &p.opts {
            let key = match opt {
                PlaceOpt::At(_) => "at",
                PlaceOpt::Radius(_) => "radius",
                PlaceOpt::Scale(_) => "scale",
                PlaceOpt::Rotate(_) => "rotate",
                PlaceOpt::Compose => "compose",
                PlaceOpt::Axis(_) => "axis",
            };
            self.once(&mut seen, key, *span);
            match opt {
                PlaceOpt::At(pt) => {
                    let is_virtual = pt.is_virtual && in_region;
                    at = self.centre(cx, pt, is_virtual).map(|c| (c, is_virtual));
                }
                PlaceOpt::Radius(e) | PlaceOpt::Scale(e) => {
                    if (key == "radius") != p.lens.is_some() {
                        let (msg, help) = if key == "radius" {
                            (
                                "only a lens has a radius",
                                "write `scale` for a whole-field behaviour, or place it with `lens NAME:`",
                            )
                        } else {
                            ("a lens has a radius, not a scale", "write `radius`")
                        };
                        self.diags.push(
                            Diagnostic::error(Code::WrongSizeWord, msg)
                                .label(*span, "here")
                                .help(help),
                        );
                        continue;
                    }
                    let mut low = Lowering {
                        diags: &mut self.diags,
                    };
                    if let Some(c) = low.varying(&cx.env(), e, size_want, &format!("the {key}")) {
                        let v = value_at(&c, 0.0);
                        if v > 0.0 {
                            size = Some(c);
                        } else {
                            self.diags.push(positive(
                                Code::SizeNotPositive,
                                e.span,
                                &format!("the {key}"),
                                v,
                                size_want.dim().example_unit(),
                            ));
                        }
                    }
                }
                PlaceOpt::Rotate(e) => {
                    let mut low = Lowering {
                        diags: &mut self.diags,
                    };
                    if let Some(c) = low.varying(&cx.env(), e, Want::Angle, "the rotation") {
                        rotation = c;
                    }
                }
                PlaceOpt::Compose => compose = true,
                PlaceOpt::Axis(_) => self.diags.push(
                    Diagnostic::error(Code::VolumeOnly, "`axis` orients a placement in a volume")
                        .label(*span, "in a 2D field")
                        .help("a field's placements turn with `rotate A`"),
                ),
            }
        }
        // An unknown behaviour says enough; do not also ask where it goes.
        if resolved.is_some() && !seen.contains_key("at") {
            self.diags.push(
                Diagnostic::error(Code::NoCentre, "a placement needs a centre")
                    .label(p.phrase_span, "placed where?")
                    .help("add `at (x, y) mm`"),
            );
        }
        let (metric, args) = resolved?;
        let met = &self.program.metrics[metric];
        if met.body.uses_local(Local::Z) {
            let span = met.span;
            self.diags.push(
                Diagnostic::error(
                    Code::MetricNeedsVolume,
                    format!("`{}` reads `z`, which a 2D field does not have", met.name),
                )
                .label(p.phrase_span, "placed in a 2D field")
                .secondary(span, "defined with `z` here")
                .help("place it in a `volume`, or use a metric of `x`, `y` and `r` only"),
            );
            return None;
        }
        let radius_given = size.is_some() || seen.contains_key("radius");
        let footprint = self.footprint(p, metric, radius_given, "whole-field")?;
        let (centre, centre_is_virtual) = at?;
        let size = size.unwrap_or(ir::Code::Const(if in_region { 1.0 } else { 1000.0 }));
        let varies = |c: &ir::Code| !matches!(c, ir::Code::Const(_));
        // Only what reads `t` moves; the rest keeps its static value.
        let motion = Motion {
            centre: centre.iter().any(varies).then(|| centre.clone()),
            rotation: varies(&rotation).then(|| rotation.clone()),
            size: varies(&size).then(|| size.clone()),
            args: args.iter().any(varies).then(|| args.clone()),
        };
        Some(Placed {
            name: p.lens.as_ref().map(|n| n.name.clone()),
            is_lens: p.lens.is_some(),
            metric,
            args: args.iter().map(|c| value_at(c, 0.0)).collect(),
            text: p.phrase_text.clone(),
            centre: [value_at(&centre[0], 0.0), value_at(&centre[1], 0.0)],
            centre_is_virtual,
            size: value_at(&size, 0.0),
            rotation: value_at(&rotation, 0.0),
            compose,
            footprint,
            motion,
            at_s: 0.0,
            span: p.span,
        })
    }

    /// A placement's centre, as codes over `t`: µm in the frame, or virtual
    /// coordinates (plain numbers) in a region.
    fn centre(&mut self, cx: &Cx, pt: &ast::Point, is_virtual: bool) -> Option<[ir::Code; 2]> {
        if pt.is_virtual && !is_virtual {
            // `point` explains that a virtual point belongs in a region.
            self.point(cx, pt, "the centre")?;
        }
        let (want, what) = if is_virtual {
            (Want::Number, "a virtual point")
        } else {
            (Want::Length, "the centre")
        };
        if let Some(z) = &pt.z {
            self.diags.push(
                Diagnostic::error(
                    Code::Point3dInField,
                    format!("{what} has three coordinates in a 2D field"),
                )
                .label(z.span, "a third coordinate")
                .help("a field's points are `(x, y)`; 3D points belong in a `volume`"),
            );
            return None;
        }
        let c = self.coords_varying(cx, pt, &[&pt.x, &pt.y], want, what)?;
        let [x, y]: [ir::Code; 2] = c.try_into().ok()?;
        Some([x, y])
    }

    /// A placement's footprint: a lens takes its metric's rim (a disk if it has
    /// none) and needs a radius; a whole-field (or whole-volume) behaviour must have
    /// no rim. `whole` names the latter in the diagnostic. Shared by fields and
    /// volumes.
    pub(super) fn footprint(
        &mut self,
        p: &ast::Placement,
        metric: usize,
        radius_given: bool,
        whole: &str,
    ) -> Option<Footprint> {
        let met = &self.program.metrics[metric];
        let footprint = match (p.lens.is_some(), met.footprint) {
            (true, Footprint::Whole) => Footprint::Disk(1.0),
            (true, f) => f,
            (false, Footprint::Whole) => Footprint::Whole,
            (false, _) => {
                let span = met.span;
                self.diags.push(
                    Diagnostic::error(
                        Code::RimAsWholeField,
                        format!("`{}` has a rim, so it is placed as a lens", met.name),
                    )
                    .label(p.phrase_span, format!("placed as a {whole} behaviour"))
                    .secondary(span, "its footprint is declared here")
                    .help("write `lens NAME: …` with a `radius`"),
                );
                return None;
            }
        };
        if p.lens.is_some() && !radius_given {
            self.diags.push(
                Diagnostic::error(Code::NoRadius, "a lens needs a radius")
                    .label(p.span, "no `radius`")
                    .help("add `radius 1.2 mm`"),
            );
            return None;
        }
        Some(footprint)
    }
}
