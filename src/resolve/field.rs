//! Fields: frame, pixel, robot, projector, placements, regions and verify blocks.

use std::collections::HashMap;

use super::Resolver;
use super::expr::{Env, Lowering, Want};
use super::program::*;
use super::suggest::did_you_mean;
use crate::diagnostic::{Code, Diagnostic};
use crate::ir;
use crate::parse::ast::{self, FieldStmt, PlaceOpt, RegionStmt, VerifyStmt};
use crate::source::Span;
use crate::units::{Dim, Unit};

/// Largest frame side we rasterise, in pixels (8K projectors and SLMs fit).
pub const MAX_FRAME_PX: f64 = 8192.0;
/// Most robots one `robots` statement may start.
pub const MAX_ROBOTS: u64 = 100_000;

pub const DEFAULT_PIXEL_UM: f64 = 5.0;
pub const DEFAULT_DURATION_S: f64 = 600.0;

/// Per-field context: constants, pixel size, and the lowering helper.
struct Cx<'a> {
    lets: &'a HashMap<String, (f64, Dim)>,
    pixel_um: Option<f64>,
}

impl Cx<'_> {
    fn env(&self) -> Env<'_> {
        Env {
            lets: self.lets,
            locals: false,
            params: &[],
            pixel_um: self.pixel_um,
        }
    }
}

impl Resolver<'_> {
    fn text_of(&self, span: Span) -> String {
        self.sources.text(span.file)[span.range()]
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
    }

    fn once(&mut self, seen: &mut HashMap<&'static str, Span>, what: &'static str, span: Span) {
        if let Some(prev) = seen.insert(what, span) {
            self.diags.push(
                Diagnostic::error(Code::DuplicateStatement, format!("`{what}` is given twice"))
                    .label(span, "second")
                    .secondary(prev, "first")
                    .help("keep one of them"),
            );
        }
    }

    pub(super) fn resolve_field(&mut self, m: usize, f: &ast::FieldDecl) {
        if let Some(prev) = self.program.fields.iter().find(|g| g.name == f.name.name) {
            let prev = prev.span;
            self.diags.push(
                Diagnostic::error(
                    Code::DuplicateField,
                    format!("field `{}` is defined twice", f.name.name),
                )
                .label(f.name.span, "second definition")
                .secondary(prev, "first defined here"),
            );
        }
        let lets = self.lets(m);
        let mut cx = Cx {
            lets: &lets,
            pixel_um: None,
        };
        let mut seen = HashMap::new();
        // The pixel size first: `px` anywhere in the field depends on it.
        let mut pixel = DEFAULT_PIXEL_UM;
        for s in &f.stmts {
            if let FieldStmt::Pixel { size, span } = s {
                self.once(&mut seen, "pixel", *span);
                let mut low = Lowering {
                    diags: &mut self.diags,
                };
                if let Some(p) = low.constant(&cx.env(), size, Want::Length, "the pixel size") {
                    if p > 0.0 {
                        pixel = p;
                    } else {
                        self.diags.push(positive(
                            Code::PixelNotPositive,
                            size.span,
                            "the pixel size",
                            p,
                            "um",
                        ));
                    }
                }
            }
        }
        cx.pixel_um = Some(pixel);
        let mut field = Field {
            name: f.name.name.clone(),
            width_px: 1280,
            height_px: 800,
            pixel_um: pixel,
            extent_um: [0.0; 4],
            robot: RobotSpec {
                width_um: 40.0,
                speed_um_per_s: 20.0,
                min_turn_radius_um: None,
                saturation: None,
            },
            background: 1.0,
            background_span: None,
            projector: Projector {
                gamma: 1.0,
                floor: 0.0,
                white: White::Max,
            },
            placements: Vec::new(),
            regions: Vec::new(),
            verifies: Vec::new(),
            span: f.name.span,
        };
        let mut origin = None;
        let mut lens_names: HashMap<String, Span> = HashMap::new();
        for s in &f.stmts {
            match s {
                FieldStmt::Pixel { .. } => {}
                FieldStmt::Frame { w, h, span } => {
                    self.once(&mut seen, "frame", *span);
                    if let (Some(w), Some(h)) =
                        (self.frame_side(w, pixel), self.frame_side(h, pixel))
                    {
                        field.width_px = w;
                        field.height_px = h;
                    }
                }
                FieldStmt::Origin { origin: o, span } => {
                    self.once(&mut seen, "origin", *span);
                    origin = Some(o.clone());
                }
                FieldStmt::Robot { opts, span } => {
                    self.once(&mut seen, "robot", *span);
                    self.robot(&cx, opts, &mut field.robot);
                }
                FieldStmt::Background { value, span } => {
                    self.once(&mut seen, "background", *span);
                    field.background_span = Some(*span);
                    let mut low = Lowering {
                        diags: &mut self.diags,
                    };
                    if let Some(b) = low.constant(&cx.env(), value, Want::Number, "the background")
                    {
                        if b > 0.0 {
                            field.background = b;
                        } else {
                            self.diags.push(positive(
                                Code::BackgroundNotPositive,
                                value.span,
                                "the background intensity",
                                b,
                                "",
                            ));
                        }
                    }
                }
                FieldStmt::Projector { opts, white, span } => {
                    self.once(&mut seen, "projector", *span);
                    self.projector(&cx, opts, white, &mut field.projector);
                }
                FieldStmt::Place(p) => {
                    if let Some(pl) = self.placement(m, &cx, p, false, &mut lens_names) {
                        field.placements.push(pl);
                    }
                }
                FieldStmt::Region(r) => {
                    if let Some(prev) = field.regions.iter().find(|g| g.name == r.name.name) {
                        let prev = prev.span;
                        self.diags.push(
                            Diagnostic::error(
                                Code::DuplicateRegion,
                                format!("region `{}` is defined twice", r.name.name),
                            )
                            .label(r.name.span, "second definition")
                            .secondary(prev, "first defined here"),
                        );
                    }
                    if let Some(reg) = self.region(m, &cx, r, &mut lens_names) {
                        field.regions.push(reg);
                    }
                }
                FieldStmt::Verify(_) => {}
            }
        }
        if !field.regions.is_empty() {
            // Outside its regions a field is white (walls); frame placements would not show.
            for p in &field.placements {
                self.diags.push(
                    Diagnostic::error(
                        Code::PlacementOutsideRegions,
                        "a field with regions places its behaviours inside them",
                    )
                    .label(p.span, "outside every region")
                    .secondary(field.regions[0].span, "a region of this field")
                    .help("move this placement into a `region { … }` block"),
                );
            }
            // Convex corners make |f'| unbounded: by default, clip the brightest 1 %.
            if !white_given(f) {
                field.projector.white = White::Percentile(0.99);
            }
        }
        let (w, h) = (
            field.width_px as f64 * pixel,
            field.height_px as f64 * pixel,
        );
        let (ox, oy) = match &origin {
            None | Some(ast::Origin::Center) => (w / 2.0, h / 2.0),
            Some(ast::Origin::BottomLeft) => (0.0, 0.0),
            Some(ast::Origin::TopLeft) => (0.0, h),
            Some(ast::Origin::Point(p)) => self
                .point(&cx, p, "the origin")
                .unwrap_or((w / 2.0, h / 2.0)),
        };
        field.extent_um = [-ox, w - ox, -oy, h - oy];
        for s in &f.stmts {
            if let FieldStmt::Verify(v) = s
                && let Some(v) = self.verify(&cx, v, &field)
            {
                field.verifies.push(v);
            }
        }
        self.program.fields.push(field);
    }

    fn frame_side(&mut self, q: &ast::Quantity, pixel: f64) -> Option<u32> {
        let px = match q.unit {
            None | Some((Unit::Px, _)) => q.value,
            Some((u, _)) if u.dim() == Dim::LENGTH => {
                q.value * u.factor(Some(pixel)).unwrap_or(1.0) / pixel
            }
            Some((u, uspan_)) => {
                self.diags.push(
                    Diagnostic::error(
                        Code::FrameUnit,
                        format!(
                            "a frame side is a pixel count or a length, not {}",
                            u.dim().describe()
                        ),
                    )
                    .label(uspan_, format!("`{u}`"))
                    .help("write e.g. `frame 1280 x 800 px`"),
                );
                return None;
            }
        };
        if !px.is_finite() || px < 1.0 {
            self.diags.push(
                Diagnostic::error(
                    Code::FrameTooSmall,
                    "the frame must be at least 1 pixel wide and high",
                )
                .label(q.span, format!("{px} px"))
                .help("the paper's projector shows `frame 1280 x 800 px`"),
            );
            return None;
        }
        if px > MAX_FRAME_PX {
            self.diags.push(
                Diagnostic::error(
                    Code::FrameTooLarge,
                    format!("the frame is larger than {MAX_FRAME_PX} pixels on a side"),
                )
                .label(q.span, format!("{px} px"))
                .help("use a larger pixel size, or split the design into several fields"),
            );
            return None;
        }
        if (q.unit.is_none() || matches!(q.unit, Some((Unit::Px, _)))) && px.fract() != 0.0 {
            self.diags.push(
                Diagnostic::error(
                    Code::FractionalPixels,
                    "a pixel count must be a whole number",
                )
                .label(q.span, format!("{px}")),
            );
            return None;
        }
        Some(px.round() as u32)
    }

    fn robot(&mut self, cx: &Cx, opts: &[ast::KeyValue], out: &mut RobotSpec) {
        let mut seen = HashMap::new();
        for kv in opts {
            let key: &'static str = match kv.key.name.as_str() {
                "width" => "width",
                "speed" => "speed",
                "min turn radius" => "min turn radius",
                _ => "saturation",
            };
            self.once(&mut seen, key, kv.key.span.to(kv.value.span));
            let (want, what) = match key {
                "width" => (Want::Length, "the robot width"),
                "speed" => (Want::Speed, "the robot speed"),
                "min turn radius" => (Want::Length, "the minimum turn radius"),
                _ => (Want::Number, "the motor saturation"),
            };
            let mut low = Lowering {
                diags: &mut self.diags,
            };
            let Some(v) = low.constant(&cx.env(), &kv.value, want, what) else {
                continue;
            };
            if v <= 0.0 {
                self.diags.push(positive(
                    Code::RobotNotPositive,
                    kv.value.span,
                    what,
                    v,
                    want.dim().example_unit(),
                ));
                continue;
            }
            match key {
                "width" => out.width_um = v,
                "speed" => out.speed_um_per_s = v,
                "min turn radius" => out.min_turn_radius_um = Some(v),
                _ => out.saturation = Some(v),
            }
        }
    }

    fn projector(
        &mut self,
        cx: &Cx,
        opts: &[ast::KeyValue],
        white: &Option<(ast::White, Span)>,
        out: &mut Projector,
    ) {
        let mut seen = HashMap::new();
        for kv in opts {
            let key: &'static str = if kv.key.name == "gamma" {
                "gamma"
            } else {
                "floor"
            };
            self.once(&mut seen, key, kv.key.span.to(kv.value.span));
            let mut low = Lowering {
                diags: &mut self.diags,
            };
            let Some(v) = low.constant(
                &cx.env(),
                &kv.value,
                Want::Number,
                &format!("the projector {key}"),
            ) else {
                continue;
            };
            match key {
                "gamma" if (0.1..=10.0).contains(&v) => out.gamma = v,
                "gamma" => self.diags.push(
                    Diagnostic::error(
                        Code::GammaOutOfRange,
                        "the projector gamma must lie in 0.1 … 10",
                    )
                    .label(kv.value.span, format!("{v}"))
                    .help("1 is linear; typical projectors are about 2.2"),
                ),
                _ if (0.0..1.0).contains(&v) => out.floor = v,
                _ => self.diags.push(
                    Diagnostic::error(
                        Code::FloorOutOfRange,
                        "the projector floor must lie in 0 … 1 (excluding 1)",
                    )
                    .label(kv.value.span, format!("{v}"))
                    .help(
                        "the floor is the darkest level as a fraction of white, e.g. `floor 0.02`",
                    ),
                ),
            }
        }
        if let Some((w, span)) = white {
            let mut low = Lowering {
                diags: &mut self.diags,
            };
            out.white = match w {
                ast::White::Max => White::Max,
                ast::White::Percentile(e) => {
                    match low.constant(&cx.env(), e, Want::Number, "the white percentile") {
                        Some(p) if p > 0.0 && p <= 1.0 => White::Percentile(p),
                        Some(p) => {
                            self.diags.push(
                                Diagnostic::error(
                                    Code::PercentileOutOfRange,
                                    "the white percentile must lie in (0, 100] %",
                                )
                                .label(*span, format!("{}", p * 100.0))
                                .help("write e.g. `white percentile 99.5 %`"),
                            );
                            White::Max
                        }
                        None => White::Max,
                    }
                }
                ast::White::Value(e) => {
                    match low.constant(&cx.env(), e, Want::Number, "the white intensity") {
                        Some(v) if v > 0.0 => White::Value(v),
                        Some(v) => {
                            self.diags.push(positive(
                                Code::WhiteNotPositive,
                                e.span,
                                "the white intensity",
                                v,
                                "",
                            ));
                            White::Max
                        }
                        None => White::Max,
                    }
                }
            };
        }
    }

    /// A point in µm (or plain numbers for `virtual` points when `virtual_ok`).
    fn point(&mut self, cx: &Cx, p: &ast::Point, what: &str) -> Option<(f64, f64)> {
        if p.is_virtual {
            self.diags.push(
                Diagnostic::error(
                    Code::VirtualPointInFrame,
                    format!("{what} is in the frame, not a virtual point"),
                )
                .label(p.span, "virtual point")
                .help("`virtual (u, v)` is only for placements inside a region"),
            );
            return None;
        }
        self.coords(cx, p, Want::Length, what)
    }

    fn coords(&mut self, cx: &Cx, p: &ast::Point, want: Want, what: &str) -> Option<(f64, f64)> {
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let env = cx.env();
        let get = |e: &ast::Expr, low: &mut Lowering| -> Option<f64> {
            let (code, ty) = low.lower(&env, e)?;
            let ir::Code::Const(v) = code else {
                return None;
            };
            match p.unit {
                Some((u, uspan)) => {
                    if !ty.dim.is_dimensionless() || ty.dim.angle {
                        low.diags.push(
                            Diagnostic::error(
                                Code::UnitGivenTwice,
                                format!("the unit of {what} is given twice"),
                            )
                            .label(e.span, ty.dim.describe())
                            .secondary(uspan, "a unit for both coordinates")
                            .help("write the unit once after the point, or on each coordinate"),
                        );
                        return None;
                    }
                    if u.dim() != want.dim() {
                        low.diags.push(
                            Diagnostic::error(
                                Code::WrongDimension,
                                format!(
                                    "{what} needs {}, found {}",
                                    want.dim().describe(),
                                    u.dim().describe()
                                ),
                            )
                            .label(uspan, format!("`{u}`")),
                        );
                        return None;
                    }
                    let f = u.factor(env.pixel_um)?;
                    Some(v * f)
                }
                None => {
                    low.check_kind(v, ty, e, want, &format!("a coordinate of {what}"))?;
                    Some(v)
                }
            }
        };
        let x = get(&p.x, &mut low);
        let y = get(&p.y, &mut low);
        let (x, y) = (x?, y?);
        if !(x.is_finite() && y.is_finite()) {
            low.diags.push(
                Diagnostic::error(Code::PointNotFinite, format!("{what} is not finite"))
                    .label(p.span, "here"),
            );
            return None;
        }
        Some((x, y))
    }

    fn placement(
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
        let resolved = self.resolve_phrase(m, p, cx.pixel_um);
        let mut seen = HashMap::new();
        let mut at = None;
        let mut size = None;
        let mut rotation = 0.0;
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
            };
            self.once(&mut seen, key, *span);
            match opt {
                PlaceOpt::At(pt) => {
                    at = if pt.is_virtual {
                        if in_region {
                            self.coords(cx, pt, Want::Number, "a virtual point")
                                .map(|c| (c, true))
                        } else {
                            self.point(cx, pt, "the centre").map(|c| (c, false))
                        }
                    } else {
                        self.point(cx, pt, "the centre").map(|c| (c, false))
                    };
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
                    if let Some(v) = low.constant(&cx.env(), e, size_want, &format!("the {key}")) {
                        if v > 0.0 {
                            size = Some(v);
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
                    if let Some(v) = low.constant(&cx.env(), e, Want::Angle, "the rotation") {
                        rotation = v;
                    }
                }
                PlaceOpt::Compose => compose = true,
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
                    .label(p.phrase_span, "placed as a whole-field behaviour")
                    .secondary(span, "its footprint is declared here")
                    .help("write `lens NAME: …` with a `radius`"),
                );
                return None;
            }
        };
        if p.lens.is_some() && size.is_none() && !seen.contains_key("radius") {
            self.diags.push(
                Diagnostic::error(Code::NoRadius, "a lens needs a radius")
                    .label(p.span, "no `radius`")
                    .help("add `radius 1.2 mm`"),
            );
            return None;
        }
        let ((cx_, cy), centre_is_virtual) = at?;
        Some(Placed {
            name: p.lens.as_ref().map(|n| n.name.clone()),
            is_lens: p.lens.is_some(),
            metric,
            args,
            text: self.text_of(p.phrase_span),
            centre: [cx_, cy],
            centre_is_virtual,
            size: size.unwrap_or(if in_region { 1.0 } else { 1000.0 }),
            rotation,
            compose,
            footprint,
            span: p.span,
        })
    }

    fn region(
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

    fn verify(&mut self, cx: &Cx, v: &ast::VerifyDef, field: &Field) -> Option<Verify> {
        let mut out = Verify {
            name: v.name.as_ref().map(|n| n.name.clone()),
            model: Model::Finite,
            groups: Vec::new(),
            expects: Vec::new(),
            span: v.span,
        };
        let mut seen = HashMap::new();
        for s in &v.stmts {
            match s {
                VerifyStmt::Model { name, span } => {
                    self.once(&mut seen, "model", *span);
                    out.model = if name.name == "geodesic" {
                        Model::Geodesic
                    } else {
                        Model::Finite
                    };
                }
                VerifyStmt::Robots(r) => {
                    if let Some(g) = self.robots(cx, r) {
                        out.groups.push(g);
                    }
                }
                VerifyStmt::Expect(e) => {
                    if let Some(e) = self.expect(cx, e, field) {
                        out.expects.push(e);
                    }
                }
            }
        }
        if out.groups.is_empty() && v.stmts.iter().all(|s| !matches!(s, VerifyStmt::Robots(_))) {
            self.diags.push(
                Diagnostic::error(Code::VerifyWithoutRobots, "a verify block needs robots")
                    .label(v.span, "no `robot` or `robots`")
                    .help("add `robot at (0, 0) mm heading 0 deg for 60 s`"),
            );
        }
        Some(out)
    }

    fn robots(&mut self, cx: &Cx, r: &ast::RobotSet) -> Option<RobotGroup> {
        let count = match r.count {
            None => 1,
            Some((0, s)) => {
                self.diags.push(
                    Diagnostic::error(Code::ZeroRobots, "zero robots")
                        .label(s, "0")
                        .help("start at least one robot"),
                );
                return None;
            }
            Some((n, s)) if n > MAX_ROBOTS => {
                self.diags.push(
                    Diagnostic::error(
                        Code::TooManyRobots,
                        format!("more than {MAX_ROBOTS} robots in one statement"),
                    )
                    .label(s, "too many"),
                );
                return None;
            }
            Some((n, _)) => n as usize,
        };
        let mut seen = HashMap::new();
        let (mut heading, mut spread, mut duration) = (Some(0.0), 0.0, Some(DEFAULT_DURATION_S));
        for (c, span) in &r.clauses {
            let env = cx.env();
            match c {
                ast::RobotClause::Heading(e) => {
                    self.once(&mut seen, "heading", *span);
                    heading = Lowering {
                        diags: &mut self.diags,
                    }
                    .constant(&env, e, Want::Angle, "the heading");
                }
                ast::RobotClause::Spread(e) => {
                    self.once(&mut seen, "spread", *span);
                    spread = Lowering {
                        diags: &mut self.diags,
                    }
                    .constant(&env, e, Want::Angle, "the spread")
                    .unwrap_or(0.0);
                }
                ast::RobotClause::For(e) => {
                    self.once(&mut seen, "for", *span);
                    duration = match (Lowering {
                        diags: &mut self.diags,
                    })
                    .constant(&env, e, Want::Time, "the duration")
                    {
                        Some(t) if t > 0.0 => Some(t),
                        Some(t) => {
                            self.diags.push(positive(
                                Code::DurationNotPositive,
                                e.span,
                                "the duration",
                                t,
                                "s",
                            ));
                            None
                        }
                        None => None,
                    };
                }
            }
        }
        let points: Vec<(f64, f64)> = match &r.layout {
            ast::Layout::At(p) => vec![self.point(cx, p, "a robot's start")?; count],
            ast::Layout::Line(a, b) => {
                let a = self.point(cx, a, "the line's start");
                let b = self.point(cx, b, "the line's end");
                let (a, b) = (a?, b?);
                (0..count)
                    .map(|i| {
                        let t = if count == 1 {
                            0.5
                        } else {
                            i as f64 / (count - 1) as f64
                        };
                        (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
                    })
                    .collect()
            }
            ast::Layout::Grid { nx, ny, from, to } => {
                let a = self.point(cx, from, "the grid's corner");
                let b = self.point(cx, to, "the grid's corner");
                let (a, b) = (a?, b?);
                if nx.0 == 0 || ny.0 == 0 || nx.0.saturating_mul(ny.0) != count as u64 {
                    self.diags.push(
                        Diagnostic::error(
                            Code::GridCount,
                            format!(
                                "a {} x {} grid holds {} robots, not {count}",
                                nx.0,
                                ny.0,
                                nx.0.saturating_mul(ny.0)
                            ),
                        )
                        .label(nx.1.to(ny.1), "grid size")
                        .secondary(r.count.map_or(r.span, |c| c.1), "robot count"),
                    );
                    return None;
                }
                let (nx, ny) = (nx.0 as usize, ny.0 as usize);
                let lerp = |a: f64, b: f64, i: usize, n: usize| {
                    if n == 1 {
                        0.5 * (a + b)
                    } else {
                        a + (b - a) * i as f64 / (n - 1) as f64
                    }
                };
                (0..ny)
                    .flat_map(|j| {
                        (0..nx).map(move |i| (lerp(a.0, b.0, i, nx), lerp(a.1, b.1, j, ny)))
                    })
                    .collect()
            }
        };
        let (heading, duration) = (heading?, duration?);
        let starts = points
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| {
                let t = if count == 1 {
                    0.0
                } else {
                    i as f64 / (count - 1) as f64 - 0.5
                };
                Pose {
                    x,
                    y,
                    heading: heading + spread * t,
                }
            })
            .collect();
        Some(RobotGroup {
            starts,
            duration_s: duration,
            span: r.span,
        })
    }

    fn expect(&mut self, cx: &Cx, e: &ast::Expect, field: &Field) -> Option<Expect> {
        let env = cx.env();
        let quantifier = match &e.quantifier {
            None | Some((ast::Quantifier::All, _)) => Quantifier::All,
            Some((ast::Quantifier::None, _)) => Quantifier::None,
            Some((ast::Quantifier::AtLeast(x), span)) => {
                let mut low = Lowering {
                    diags: &mut self.diags,
                };
                let (code, ty) = low.lower(&env, x)?;
                let ir::Code::Const(v) = code else {
                    return None;
                };
                let percent = matches!(
                    &x.kind,
                    ast::ExprKind::Number {
                        unit: Some((Unit::Percent, _)),
                        ..
                    }
                );
                if !ty.dim.is_dimensionless() || ty.dim.angle {
                    low.check_kind(v, ty, x, Want::Number, "a count")?;
                }
                if percent {
                    if !(0.0..=1.0).contains(&v) {
                        self.diags.push(
                            Diagnostic::error(
                                Code::FractionOutOfRange,
                                "a fraction of robots lies in 0 … 100 %",
                            )
                            .label(*span, format!("{} %", v * 100.0)),
                        );
                        return None;
                    }
                    Quantifier::AtLeastFraction(v)
                } else if v >= 0.0 && v.fract() == 0.0 {
                    Quantifier::AtLeastCount(v as u64)
                } else {
                    self.diags.push(
                        Diagnostic::error(
                            Code::AtLeastNotWhole,
                            "`at least` takes a whole number of robots or a percentage",
                        )
                        .label(x.span, format!("{v}"))
                        .help("write `at least 3` or `at least 80 %`"),
                    );
                    return None;
                }
            }
        };
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let kind = match &e.what {
            ast::Expectation::Arrive { within, of } => {
                let within_um = match within {
                    Some(w) => low.constant(&env, w, Want::Length, "the arrival distance")?,
                    None => 2.0 * field.robot.width_um,
                };
                let target = match of {
                    Some(p) => {
                        let (x, y) = self.point(cx, p, "the target")?;
                        [x, y]
                    }
                    None => self.default_target(field, e.span)?,
                };
                ExpectKind::Arrive { within_um, target }
            }
            ast::Expectation::NoWallContact => ExpectKind::NoWallContact,
            ast::Expectation::Turned { angle, tol } => {
                let a = low.constant(&env, angle, Want::Angle, "the turning angle");
                let t = low.constant(&env, tol, Want::Angle, "the tolerance");
                ExpectKind::Turned { angle: a?, tol: t? }
            }
            ast::Expectation::Returns { tol } => ExpectKind::Returns {
                tol_um: low.constant(&env, tol, Want::Length, "the tolerance")?,
            },
            ast::Expectation::Period { period, tol } => {
                let p = low.constant(&env, period, Want::Time, "the period");
                let t = low.constant(&env, tol, Want::Time, "the tolerance");
                ExpectKind::Period {
                    period_s: p?,
                    tol_s: t?,
                }
            }
            ast::Expectation::LeavesFrame => ExpectKind::LeavesFrame,
            ast::Expectation::LeavesBy(id) => {
                let exits: Vec<(String, Exit)> = field
                    .regions
                    .iter()
                    .enumerate()
                    .flat_map(|(ri, r)| {
                        r.exits.iter().enumerate().map(move |(xi, x)| {
                            (
                                x.name.clone(),
                                Exit::Region {
                                    region: ri,
                                    exit: xi,
                                },
                            )
                        })
                    })
                    .chain(EDGES.iter().map(|&(n, e)| (n.to_string(), Exit::Edge(e))))
                    .collect();
                match exits.iter().find(|(n, _)| *n == id.name) {
                    Some((_, exit)) => ExpectKind::LeavesBy(exit.clone()),
                    None => {
                        let mut d = Diagnostic::error(
                            Code::UnknownExit,
                            format!("unknown exit `{}`", id.name),
                        )
                        .label(id.span, "not an edge of the frame nor an exit of a region");
                        d = match did_you_mean(&id.name, exits.iter().map(|(n, _)| n.as_str())) {
                            Some(h) => d.help(h),
                            None => d.help(format!(
                                "the exits here are {}",
                                exits
                                    .iter()
                                    .map(|(n, _)| format!("`{n}`"))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            )),
                        };
                        self.diags.push(d);
                        return None;
                    }
                }
            }
        };
        Some(Expect {
            on: match e.on.as_ref().map(|(t, _)| t.as_str()) {
                Some("field") => Judged::Field,
                Some("image") => Judged::Image,
                _ => Judged::Both,
            },
            text: self.text_of(e.span),
            quantifier,
            kind,
            span: e.span,
        })
    }

    /// `arrive` without `of`: the centre of the field's one whole-field behaviour.
    fn default_target(&mut self, field: &Field, span: Span) -> Option<[f64; 2]> {
        let whole: Vec<&Placed> = field
            .placements
            .iter()
            .chain(field.regions.iter().flat_map(|r| r.placements.iter()))
            .filter(|p| !p.is_lens && !p.centre_is_virtual)
            .collect();
        match whole.as_slice() {
            [one] => Some(one.centre),
            _ => {
                self.diags.push(
                    Diagnostic::error(Code::ArriveWithoutTarget, "`arrive` needs a target")
                        .label(
                            span,
                            if whole.is_empty() {
                                "no whole-field behaviour such as `rally at` to arrive at"
                            } else {
                                "several whole-field behaviours: which one?"
                            },
                        )
                        .help("write `arrive within 100 um of (x, y) mm`"),
                );
                None
            }
        }
    }
}

/// The frame's edges, as `leaves by` names them.
const EDGES: [(&str, Edge); 4] = [
    ("left", Edge::Left),
    ("right", Edge::Right),
    ("top", Edge::Top),
    ("bottom", Edge::Bottom),
];

impl Resolver<'_> {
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

fn positive(code: Code, span: Span, what: &str, v: f64, unit: &str) -> Diagnostic {
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    Diagnostic::error(code, format!("{what} must be positive"))
        .label(span, format!("this is {v}{unit}"))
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

/// Whether a field's `projector` statement chooses `white`.
fn white_given(f: &ast::FieldDecl) -> bool {
    f.stmts
        .iter()
        .any(|s| matches!(s, FieldStmt::Projector { white: Some(_), .. }))
}
