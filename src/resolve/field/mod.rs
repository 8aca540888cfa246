//! Fields: the `field` statement loop. Each concept has its own file: `settings`
//! (pixel, frame, robot, projector, background), `points`, `placement`, `region`
//! (polygons, maps, exits) and `verify` (verify blocks, robots, expectations).

mod calibration;
mod grid;
mod placement;
mod points;
mod population;
mod region;
mod settings;
mod timeline;
mod verify;
mod volume;

pub use verify::met_at_start;

use std::collections::HashMap;

use super::Resolver;
use super::expr::{Env, TimeScope};
use super::program::*;
use crate::diagnostic::{Code, Diagnostic};
use crate::parse::ast::{self, FieldStmt};
use crate::source::Span;
use crate::units::{Dim, show};
use settings::white_given;

pub const DEFAULT_PIXEL_UM: f64 = 5.0;

/// Per-field context: constants, pixel size, and the lowering helper.
struct Cx<'a> {
    lets: &'a HashMap<String, (f64, Dim)>,
    pixel_um: Option<f64>,
    /// A field's expressions may read `t`; a volume's may not.
    time: TimeScope,
}

impl Cx<'_> {
    fn env(&self) -> Env<'_> {
        Env {
            lets: self.lets,
            locals: false,
            params: &[],
            pixel_um: self.pixel_um,
            time: self.time,
        }
    }
}

impl Resolver<'_> {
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
        // A volume writes files of the same names as a field's.
        let prev = self
            .program
            .fields
            .iter()
            .map(|g| (g.name.as_str(), g.span))
            .chain(
                self.program
                    .volumes
                    .iter()
                    .map(|g| (g.name.as_str(), g.span)),
            )
            .find(|(n, _)| *n == f.name.name)
            .map(|(_, s)| s);
        if let Some(prev) = prev {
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
            time: TimeScope::Field,
        };
        let mut seen = HashMap::new();
        // The pixel size first: `px` anywhere in the field depends on it.
        let mut pixel = DEFAULT_PIXEL_UM;
        let mut pixel_span = None;
        for s in &f.stmts {
            if let FieldStmt::Pixel { size, span } = s {
                self.once(&mut seen, "pixel", *span);
                pixel_span = Some(size.span);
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
                sensor: None,
                variation: Default::default(),
                noise: Default::default(),
            },
            background: 1.0,
            background_span: None,
            projector: Projector {
                gamma: 1.0,
                floor: 0.0,
                white: White::Max,
                blur_um: 0.0,
                response: None,
                flatfield: None,
                dither: crate::projector::Dither::None,
            },
            placements: Vec::new(),
            regions: Vec::new(),
            verifies: Vec::new(),
            timeline: None,
            span: f.name.span,
        };
        let mut origin = None;
        let (mut robot_span, mut width_span) = (None, None);
        let mut lens_names: HashMap<String, Span> = HashMap::new();
        let mut time = timeline::TimeStmts {
            errors_before: self.diags.iter().filter(|d| d.is_error()).count(),
            ..Default::default()
        };
        for s in &f.stmts {
            match s {
                FieldStmt::Pixel { .. } => {}
                FieldStmt::Phase(_) | FieldStmt::Fade { .. } | FieldStmt::Cycle { .. } => {
                    time.sequence.push(s)
                }
                FieldStmt::Frames {
                    rate,
                    per,
                    until,
                    span,
                } => {
                    self.once(&mut seen, "frames", *span);
                    time.frames = Some((rate, per, until.as_ref(), *span));
                }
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
                FieldStmt::Robot {
                    opts,
                    vary,
                    noise,
                    span,
                } => {
                    self.once(&mut seen, "robot", *span);
                    robot_span = Some(*span);
                    width_span = self.robot(&cx, opts, &mut field.robot).or(width_span);
                    field.robot.variation = self.vary(&cx, vary);
                    field.robot.noise = self.noise(noise);
                }
                FieldStmt::Background { value, span } => {
                    self.once(&mut seen, "background", *span);
                    field.background_span = Some(*span);
                    if let Some(b) = self.background(&cx, value) {
                        field.background = crate::eval::fold::value_at(&b, 0.0);
                        if !matches!(b, crate::ir::Code::Const(_)) {
                            time.background = Some((b, *span));
                        }
                    }
                }
                FieldStmt::Projector {
                    opts,
                    white,
                    calibration,
                    span,
                } => {
                    self.once(&mut seen, "projector", *span);
                    self.projector(&cx, opts, white, &mut field.projector);
                    self.projector_calibration(opts, calibration, &mut field.projector);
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
                        time.regions.push(r);
                    }
                }
                FieldStmt::Verify(_) => {}
                FieldStmt::Box { span, .. } | FieldStmt::Voxel { span, .. } => self.diags.push(
                    Diagnostic::error(Code::VolumeOnly, "a field has no box or voxels")
                        .label(*span, "a volume's statement")
                        .help("a field's size is `frame W x H px` of `pixel Q`; for a 3D field write `volume NAME { box … voxel … }`"),
                ),
            }
        }
        let sequence = self.timeline(m, &cx, &time, &lens_names, &mut field);
        if !field.regions.is_empty() {
            // Outside its regions a field is white (walls); frame placements would not show.
            let phased = field.timeline.iter().flat_map(|t| &t.phases);
            for p in field
                .placements
                .iter()
                .chain(phased.flat_map(|p| &p.placements))
            {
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
        self.robot_and_pixel(&field, pixel_span, width_span.or(robot_span));
        for s in &f.stmts {
            if let FieldStmt::Verify(v) = s
                && let Some(v) = self.verify(&cx, v, &field)
            {
                field.verifies.push(v);
            }
        }
        if let Some(seq) = sequence {
            self.finish_timeline(seq, &mut field);
        }
        let population =
            field.robot.variation != Variation::default() || field.robot.noise != Noise::default();
        if population
            && !field.verifies.is_empty()
            && field.verifies.iter().all(|v| v.samples.is_none())
            && let Some(span) = robot_span
        {
            self.diags.push(
                Diagnostic::warning(
                    Code::PopulationWithoutSamples,
                    "the robots vary, but no verify block draws samples",
                )
                .label(span, "this population is never drawn")
                .help("add `samples N` to a verify block to judge the population; blocks without it run the nominal robots"),
            );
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

/// Below this a pixel is finer than half the wavelength of visible light: no
/// projector resolves it (µm).
pub const MIN_PIXEL_UM: f64 = 0.25;

impl Resolver<'_> {
    /// A robot must fit in the frame; a pixel must be one a projector can show, and
    /// a robot narrower than one sees the image, not the design.
    fn robot_and_pixel(&mut self, field: &Field, pixel: Option<Span>, robot: Option<Span>) {
        let (w, h) = (
            field.extent_um[1] - field.extent_um[0],
            field.extent_um[3] - field.extent_um[2],
        );
        let width = field.robot.width_um;
        let robot_span = robot.unwrap_or(field.span);
        if width > w.min(h) {
            self.diags.push(
                Diagnostic::error(
                    Code::RobotWiderThanFrame,
                    "the robot is wider than the frame",
                )
                .label(robot_span, format!("{} um wide", show(width)))
                .secondary(
                    field.span,
                    format!("a frame of {} x {} um", show(w), show(h)),
                )
                .help("a robot's motors must both lie in the field: use a larger frame or pixel, or a narrower robot"),
            );
        }
        if field.pixel_um < MIN_PIXEL_UM {
            self.diags.push(
                Diagnostic::warning(
                    Code::PixelBelowResolution,
                    format!(
                        "a pixel of {} um is finer than any projector can show",
                        show(field.pixel_um)
                    ),
                )
                .label(pixel.unwrap_or(field.span), "the pixel size on the sample")
                .help(format!(
                    "light cannot be focused much below half its wavelength, about {MIN_PIXEL_UM} um for visible light; a typical projector pixel on the sample is a few um"
                )),
            );
        } else if width < field.pixel_um {
            self.diags.push(
                Diagnostic::warning(
                    Code::RobotBelowPixel,
                    "the robot is narrower than one pixel",
                )
                .label(robot_span, format!("{} um wide", show(width)))
                .secondary(
                    pixel.unwrap_or(field.span),
                    format!("pixels of {} um", show(field.pixel_um)),
                )
                .help("both motors see the same pixels: on the image the robot steers by the interpolation between pixel centres, not by the design; use pixels smaller than the robot"),
            );
        }
    }
}

fn positive(code: Code, span: Span, what: &str, v: f64, unit: &str) -> Diagnostic {
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    Diagnostic::error(code, format!("{what} must be positive"))
        .label(span, format!("this is {}{unit}", crate::units::show(v)))
}
