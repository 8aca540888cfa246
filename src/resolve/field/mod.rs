//! Fields: the `field` statement loop. Each concept has its own file: `settings`
//! (pixel, frame, robot, projector, background), `points`, `placement`, `region`
//! (polygons, maps, exits) and `verify` (verify blocks, robots, expectations).

mod placement;
mod points;
mod region;
mod settings;
mod verify;

use std::collections::HashMap;

use super::Resolver;
use super::expr::Env;
use super::program::*;
use crate::diagnostic::{Code, Diagnostic};
use crate::parse::ast::{self, FieldStmt};
use crate::source::Span;
use crate::units::Dim;
use settings::white_given;

pub const DEFAULT_PIXEL_UM: f64 = 5.0;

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
                if let Some(p) = self.pixel_size(&cx, size) {
                    pixel = p;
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
                    if let Some(b) = self.background(&cx, value) {
                        field.background = b;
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
}

/// The frame's edges, as `leaves by` names them.
const EDGES: [(&str, Edge); 4] = [
    ("left", Edge::Left),
    ("right", Edge::Right),
    ("top", Edge::Top),
    ("bottom", Edge::Bottom),
];

fn positive(code: Code, span: Span, what: &str, v: f64, unit: &str) -> Diagnostic {
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    Diagnostic::error(code, format!("{what} must be positive"))
        .label(span, format!("this is {v}{unit}"))
}
