//! Volumes: the `volume` statement loop, on the field machinery (robot, background,
//! phrases, quantifiers), with 3D points, `box`, `voxel`, `axis` and `elevation`.

use std::collections::HashMap;

use super::grid::{grid_points, plane_axes};
use super::population::BlockSettings;
use super::verify::DEFAULT_DURATION_S;
use super::{Cx, positive};
use crate::diagnostic::{Code, Diagnostic};
use crate::parse::ast::{self, FieldStmt, PlaceOpt, VerifyStmt};
use crate::resolve::Resolver;
use crate::resolve::expr::{Lowering, TimeScope, Want};
use crate::resolve::program::*;
use crate::resolve::volume::*;
use crate::source::Span;
use crate::units::show;

pub const DEFAULT_VOXEL_UM: f64 = 10.0;

/// Most voxels along one side (slices are files: a folder of at most this many).
const MAX_SIDE: u32 = 4096;

fn not_in_volume(span: Span, what: &str, help: &str) -> Diagnostic {
    Diagnostic::error(Code::NotInVolume, format!("a volume has no {what}"))
        .label(span, "in a volume")
        .help(help.to_string())
}

/// A phase, fade, cycle or frame rate in a volume.
fn in_time(span: Span) -> Diagnostic {
    Diagnostic::error(Code::TimeInVolume, "a volume does not vary in time")
        .label(span, "in a volume")
        .help("phases, fades and frames are for 2D fields; a volume is one static field")
}

/// Local axes for a placement: z along `axis`; x the volume's +x made
/// perpendicular to it (+y if the axis is along x), then turned by `rotation`.
pub fn local_frame(axis: Vec3, rotation: f64) -> [Vec3; 3] {
    let ez = axis.normalize();
    let seed = if ez.x.abs() > 0.9 {
        Vec3::y()
    } else {
        Vec3::x()
    };
    let ex0 = (seed - ez * seed.dot(&ez)).normalize();
    let ey0 = ez.cross(&ex0);
    let (s, c) = rotation.sin_cos();
    let ex = ex0 * c + ey0 * s;
    let ey = ez.cross(&ex);
    [ex, ey, ez]
}

impl Resolver<'_> {
    pub(in crate::resolve) fn resolve_volume(&mut self, m: usize, f: &ast::FieldDecl) {
        let clash = self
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
        if let Some(prev) = clash {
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
        let cx = Cx {
            lets: &lets,
            pixel_um: None,
            time: TimeScope::Volume,
        };
        let mut seen = HashMap::new();
        let mut voxel = DEFAULT_VOXEL_UM;
        for s in &f.stmts {
            if let FieldStmt::Voxel { size, span } = s {
                self.once(&mut seen, "voxel", *span);
                let v = Lowering {
                    diags: &mut self.diags,
                }
                .constant(&cx.env(), size, Want::Length, "the voxel size");
                match v {
                    Some(v) if v > 0.0 => voxel = v,
                    Some(v) => self.diags.push(positive(
                        Code::VoxelNotPositive,
                        size.span,
                        "the voxel size",
                        v,
                        "um",
                    )),
                    None => {}
                }
            }
        }
        let mut vol = Volume {
            name: f.name.name.clone(),
            voxel_um: voxel,
            size_vox: [100, 100, 100],
            extent_um: [[0.0; 2]; 3],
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
            placements: Vec::new(),
            verifies: Vec::new(),
            span: f.name.span,
        };
        let mut origin: Option<Vec3> = None;
        let mut lens_names: HashMap<String, Span> = HashMap::new();
        for s in &f.stmts {
            match s {
                FieldStmt::Voxel { .. } | FieldStmt::Verify(_) => {}
                FieldStmt::Box { sides, span } => {
                    self.once(&mut seen, "box", *span);
                    if let Some(n) = self.box_sides(&cx, sides, voxel, *span) {
                        vol.size_vox = n;
                    }
                }
                FieldStmt::Origin { origin: o, span } => {
                    self.once(&mut seen, "origin", *span);
                    match o {
                        ast::Origin::Center => {}
                        ast::Origin::Point(p) => origin = self.point3(&cx, p, "the origin"),
                        _ => self.diags.push(not_in_volume(
                            *span,
                            "corner origin",
                            "write `origin center` or `origin (x, y, z) mm`",
                        )),
                    }
                }
                FieldStmt::Robot {
                    opts,
                    vary,
                    noise,
                    span,
                } => {
                    self.once(&mut seen, "robot", *span);
                    for kv in opts {
                        if !matches!(kv.key.name.as_str(), "width" | "speed") {
                            self.diags.push(not_in_volume(
                                kv.key.span.to(kv.value.span),
                                &format!("robot `{}` (yet)", kv.key.name),
                                "a volume's robot has a `speed` and a `width`",
                            ));
                        }
                    }
                    let opts: Vec<ast::KeyValue> = opts
                        .iter()
                        .filter(|kv| matches!(kv.key.name.as_str(), "width" | "speed"))
                        .cloned()
                        .collect();
                    self.robot(&cx, &opts, &mut vol.robot);
                    vol.robot.variation = self.vary3(&cx, vary);
                    vol.robot.noise = self.noise(noise);
                }
                FieldStmt::Background { value, span } => {
                    self.once(&mut seen, "background", *span);
                    if let Some(b) = self.background(&cx, value) {
                        vol.background = crate::eval::fold::value_at(&b, 0.0);
                    }
                }
                FieldStmt::Place(p) => {
                    if let Some(pl) = self.placement3(m, &cx, p, &mut lens_names) {
                        vol.placements.push(pl);
                    }
                }
                FieldStmt::Frame { span, .. } => self.diags.push(not_in_volume(
                    *span,
                    "`frame`",
                    "a volume's size is `box W x D x H` (lengths along x, y, z)",
                )),
                FieldStmt::Pixel { span, .. } => self.diags.push(not_in_volume(
                    *span,
                    "`pixel`",
                    "a volume's grid is `voxel SIZE`, the edge of a cubic voxel",
                )),
                FieldStmt::Projector { span, .. } => self.diags.push(not_in_volume(
                    *span,
                    "`projector`",
                    "a volume is written as 16-bit slices of its intensity, for whatever realises it; a projector's calibration is a field's",
                )),
                FieldStmt::Region(r) => self.diags.push(not_in_volume(
                    r.name.span,
                    "regions",
                    "a region's conformal map is 2D: in a volume place lenses and whole-volume behaviours",
                )),
                FieldStmt::Phase(ast::PhaseDef { name, .. }) => self.diags.push(in_time(name.span)),
                FieldStmt::Fade { span, .. } | FieldStmt::Frames { span, .. } => {
                    self.diags.push(in_time(*span))
                }
                // The keyword: a cycle's span runs over its phases.
                FieldStmt::Cycle { span, .. } => self.diags.push(in_time(Span::new(
                    span.file,
                    span.lo as usize,
                    (span.lo as usize + "cycle".len()).min(span.hi as usize),
                ))),
            }
        }
        let side = vol.size_vox.map(|n| f64::from(n) * voxel);
        let o = origin.unwrap_or(Vec3::new(side[0] / 2.0, side[1] / 2.0, side[2] / 2.0));
        vol.extent_um = std::array::from_fn(|i| [-o[i], side[i] - o[i]]);
        for s in &f.stmts {
            if let FieldStmt::Verify(v) = s
                && let Some(v) = self.verify3(&cx, v, &vol)
            {
                vol.verifies.push(v);
            }
        }
        self.program.volumes.push(vol);
    }

    /// `box W x D x H`: voxel counts, each at least 1, at most [`MAX_VOXELS`] in all.
    fn box_sides(
        &mut self,
        cx: &Cx,
        sides: &[ast::Quantity; 3],
        voxel: f64,
        span: Span,
    ) -> Option<[u32; 3]> {
        let mut n = [0u32; 3];
        for (i, q) in sides.iter().enumerate() {
            let e = ast::Expr {
                kind: ast::ExprKind::Number {
                    value: q.value,
                    unit: q.unit,
                },
                span: q.span,
            };
            let v = Lowering {
                diags: &mut self.diags,
            }
            .constant(&cx.env(), &e, Want::Length, "a side of the box")?;
            let count = (v / voxel).round();
            if count.is_nan() || count < 1.0 {
                self.diags.push(
                    Diagnostic::error(Code::VolumeSize, "a side of the box is less than one voxel")
                        .label(q.span, format!("{} um", show(v)))
                        .help(format!("voxels are {} um", show(voxel))),
                );
                return None;
            }
            if count > f64::from(MAX_SIDE) {
                self.diags.push(
                    Diagnostic::error(
                        Code::VolumeSize,
                        format!("a side of the box is more than {MAX_SIDE} voxels"),
                    )
                    .label(q.span, format!("{} voxels", show(count)))
                    .help("use larger voxels or a smaller box"),
                );
                return None;
            }
            n[i] = count as u32;
        }
        let total = n.iter().map(|&c| u64::from(c)).product::<u64>();
        if total > MAX_VOXELS {
            self.diags.push(
                Diagnostic::error(
                    Code::VolumeSize,
                    format!("a volume holds at most 512³ = {MAX_VOXELS} voxels"),
                )
                .label(span, format!("{} x {} x {} voxels", n[0], n[1], n[2]))
                .help("use larger voxels (`voxel 20 um`) or a smaller box"),
            );
            return None;
        }
        Some(n)
    }

    /// A point of the volume, µm: three coordinates.
    fn point3(&mut self, cx: &Cx, p: &ast::Point, what: &str) -> Option<Vec3> {
        self.coords3(cx, p, Want::Length, what)
    }

    fn coords3(&mut self, cx: &Cx, p: &ast::Point, want: Want, what: &str) -> Option<Vec3> {
        if p.is_virtual {
            self.diags.push(
                Diagnostic::error(
                    Code::NotInVolume,
                    format!("{what} is in a volume, not a virtual point"),
                )
                .label(p.span, "virtual point")
                .help("a volume has no regions; write `(x, y, z) mm`"),
            );
            return None;
        }
        let Some(z) = &p.z else {
            self.diags.push(
                Diagnostic::error(
                    Code::Point2dInVolume,
                    format!("{what} has two coordinates in a volume"),
                )
                .label(p.span, "(x, y) only")
                .help("a volume's points are `(x, y, z)`"),
            );
            return None;
        };
        let c = self.coords_n(cx, p, &[&p.x, &p.y, z], want, what)?;
        Some(Vec3::new(c[0], c[1], c[2]))
    }

    fn placement3(
        &mut self,
        m: usize,
        cx: &Cx,
        p: &ast::Placement,
        lens_names: &mut HashMap<String, Span>,
    ) -> Option<Placed3> {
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
        let resolved = self.resolve_phrase(m, p, None, TimeScope::Volume);
        let mut seen = HashMap::new();
        let (mut at, mut size, mut rotation, mut compose) = (None, None, 0.0, false);
        let mut axis = Some(Vec3::z());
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
                PlaceOpt::At(pt) => at = self.point3(cx, pt, "the centre"),
                PlaceOpt::Axis(pt) => {
                    axis = self.coords3(cx, pt, Want::Number, "the axis");
                    if let Some(a) = axis
                        && a.norm() == 0.0
                    {
                        self.diags.push(
                            Diagnostic::error(Code::AxisZero, "the axis has no direction")
                                .label(pt.span, "zero length")
                                .help("write e.g. `axis (1, 0, 0)`"),
                        );
                        axis = None;
                    }
                }
                PlaceOpt::Radius(e) | PlaceOpt::Scale(e) => {
                    if (key == "radius") != p.lens.is_some() {
                        let (msg, help) = if key == "radius" {
                            (
                                "only a lens has a radius",
                                "write `scale` for a whole-volume behaviour, or place it with `lens NAME:`",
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
                    let v = Lowering {
                        diags: &mut self.diags,
                    }
                    .constant(
                        &cx.env(),
                        e,
                        Want::Length,
                        &format!("the {key}"),
                    );
                    match v {
                        Some(v) if v > 0.0 => size = Some(v),
                        Some(v) => self.diags.push(positive(
                            Code::SizeNotPositive,
                            e.span,
                            &format!("the {key}"),
                            v,
                            "um",
                        )),
                        None => {}
                    }
                }
                PlaceOpt::Rotate(e) => {
                    if let Some(v) = (Lowering {
                        diags: &mut self.diags,
                    })
                    .constant(&cx.env(), e, Want::Angle, "the rotation")
                    {
                        rotation = v;
                    }
                }
                PlaceOpt::Compose => compose = true,
            }
        }
        if resolved.is_some() && !seen.contains_key("at") {
            self.diags.push(
                Diagnostic::error(Code::NoCentre, "a placement needs a centre")
                    .label(p.phrase_span, "placed where?")
                    .help("add `at (x, y, z) mm`"),
            );
        }
        let (metric, args) = resolved?;
        // `t` is refused in a volume's own expressions; a metric body may read it.
        let met = &self.program.metrics[metric];
        if met.body.uses_local(Local::T) {
            let span = met.span;
            self.diags.push(
                Diagnostic::error(
                    Code::TimeInVolume,
                    format!(
                        "`{}` reads `t`, and a volume does not vary in time",
                        met.name
                    ),
                )
                .label(p.phrase_span, "placed in a volume")
                .secondary(span, "defined with `t` here")
                .help("place it in a 2D `field`, or use a metric that does not read `t`"),
            );
            return None;
        }
        let args: Vec<f64> = args
            .iter()
            .map(|c| crate::eval::fold::value_at(c, 0.0))
            .collect();
        let radius_given = size.is_some() || seen.contains_key("radius");
        let footprint = self.footprint(p, metric, radius_given, "whole-volume")?;
        Some(Placed3 {
            name: p.lens.as_ref().map(|n| n.name.clone()),
            is_lens: p.lens.is_some(),
            metric,
            args,
            text: p.phrase_text.clone(),
            centre: at?,
            size: size.unwrap_or(1000.0),
            frame: local_frame(axis?, rotation),
            compose,
            footprint,
            span: p.span,
        })
    }

    /// `vary …` in a volume: a field's, but a volume's robot has no sensor.
    pub(super) fn vary3(&mut self, cx: &Cx, items: &[ast::VaryItem]) -> Variation {
        let (sensor, rest): (Vec<ast::VaryItem>, Vec<ast::VaryItem>) = items
            .iter()
            .cloned()
            .partition(|it| it.key.name == "sensor");
        for it in &sensor {
            self.diags.push(not_in_volume(
                it.span,
                "robot sensor to vary",
                "a volume's robot senses points: vary its `speed`, `width`, `heading`, `start` or `turn bias`",
            ));
        }
        self.vary(cx, &rest)
    }

    fn verify3(&mut self, cx: &Cx, v: &ast::VerifyDef, vol: &Volume) -> Option<Verify3> {
        let mut out = Verify3 {
            name: v.name.as_ref().map(|n| n.name.clone()),
            model: Model::Finite,
            groups: Vec::new(),
            expects: Vec::new(),
            variation: vol.robot.variation,
            noise: vol.robot.noise,
            samples: None,
            stream: super::population::stream(
                self.sources.text(v.span.file),
                &vol.name,
                vol.verifies.len() as u64,
            ),
            seed: 0,
            partition: None,
            span: v.span,
        };
        let mut seen = HashMap::new();
        let mut set = BlockSettings::new(out.variation, out.noise);
        for s in &v.stmts {
            if self.block_setting(cx, s, &mut seen, &mut set, true) {
                continue;
            }
            match s {
                VerifyStmt::Robots(r) => {
                    if let Some(g) = self.robots3(cx, r) {
                        out.groups.push(g);
                    }
                }
                VerifyStmt::Expect(e) => {
                    if let Some(e) = self.expect3(cx, e, vol) {
                        out.expects.push(e);
                    }
                }
                _ => {}
            }
        }
        (out.model, out.variation, out.noise, out.samples) =
            (set.model, set.variation, set.noise, set.samples);
        let population = set.population;
        if v.stmts.iter().all(|s| !matches!(s, VerifyStmt::Robots(_))) {
            self.diags.push(
                Diagnostic::error(Code::VerifyWithoutRobots, "a verify block needs robots")
                    .label(v.span, "no `robot` or `robots`")
                    .help("add `robot at (0, 0, 0) mm heading 0 deg elevation 0 deg for 60 s`"),
            );
        }
        let sampled = v
            .stmts
            .iter()
            .any(|s| matches!(s, VerifyStmt::Samples { .. }));
        self.population_checks(population, sampled, out.samples, v.span);
        for e in &out.expects {
            self.confidence_check(e.confidence, e.quantifier, out.samples, e.span);
        }
        let written = v
            .stmts
            .iter()
            .filter(|s| matches!(s, VerifyStmt::Robots(_)))
            .count();
        if written > 0 && written == out.groups.len() {
            self.trivial3(&out);
        }
        Some(out)
    }

    fn robots3(&mut self, cx: &Cx, r: &ast::RobotSet) -> Option<RobotGroup3> {
        let count = self.robot_count(r)?;
        let mut seen = HashMap::new();
        let (mut heading, mut elevation, mut spread, mut duration) =
            (Some(0.0), Some(0.0), 0.0, Some(DEFAULT_DURATION_S));
        for (c, span) in &r.clauses {
            let env = cx.env();
            let mut low = Lowering {
                diags: &mut self.diags,
            };
            match c {
                ast::RobotClause::Heading(e) => {
                    heading = low.constant(&env, e, Want::Angle, "the heading");
                    self.once(&mut seen, "heading", *span);
                }
                ast::RobotClause::Elevation(e) => {
                    elevation = low.constant(&env, e, Want::Angle, "the elevation");
                    self.once(&mut seen, "elevation", *span);
                    if let Some(b) = elevation
                        && (b.is_nan() || b.abs() > std::f64::consts::FRAC_PI_2 * (1.0 + 1e-12))
                    {
                        self.diags.push(
                            Diagnostic::error(
                                Code::ElevationOutOfRange,
                                "an elevation lies in -90 … 90 deg",
                            )
                            .label(e.span, format!("{} deg", show(b.to_degrees())))
                            .help("the elevation is the angle above the xy-plane; turn the azimuth (`heading`) for the rest"),
                        );
                        elevation = None;
                    }
                }
                ast::RobotClause::Spread(e) => {
                    spread = low
                        .constant(&env, e, Want::Angle, "the spread")
                        .unwrap_or(0.0);
                    self.once(&mut seen, "spread", *span);
                }
                ast::RobotClause::For(e) => {
                    duration = match low.constant(&env, e, Want::Time, "the duration") {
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
                    self.once(&mut seen, "for", *span);
                }
            }
        }
        let points: Vec<Vec3> = match &r.layout {
            ast::Layout::At(p) => vec![self.point3(cx, p, "a robot's start")?; count],
            ast::Layout::Line(a, b) => {
                let a = self.point3(cx, a, "the line's start");
                let b = self.point3(cx, b, "the line's end");
                let (a, b) = (a?, b?);
                (0..count)
                    .map(|i| {
                        let t = if count == 1 {
                            0.5
                        } else {
                            i as f64 / (count - 1) as f64
                        };
                        a + (b - a) * t
                    })
                    .collect()
            }
            ast::Layout::Grid {
                nx,
                ny,
                nz,
                from,
                to,
            } => {
                let a = self.point3(cx, from, "the grid's corner");
                let b = self.point3(cx, to, "the grid's corner");
                let (a, b): ([f64; 3], [f64; 3]) = (a?.into(), b?.into());
                let grid = match nz {
                    Some(nz) => {
                        let n = self.grid_counts(r, &[*nx, *ny, *nz], count)?;
                        let corners = from.span.to(to.span);
                        self.grid_spans(&[*nx, *ny, *nz], &[0, 1, 2], a, b, corners)?;
                        grid_points(a, b, &n, &[0, 1, 2])
                    }
                    None => {
                        let Some(axes) = plane_axes(a, b) else {
                            self.diags.push(
                                Diagnostic::error(
                                    Code::GridPlane,
                                    "a grid of two counts lies in a plane of constant x, y or z",
                                )
                                .label(from.span.to(to.span), "the corners differ in x, y and z")
                                .help("give the corners one equal coordinate, or a third count to fill the box between them: `grid 2 x 2 x 2`"),
                            );
                            return None;
                        };
                        let n = self.grid_counts(r, &[*nx, *ny], count)?;
                        self.grid_spans(&[*nx, *ny], &axes, a, b, from.span.to(to.span))?;
                        grid_points(a, b, &n, &axes)
                    }
                };
                grid.into_iter().map(Vec3::from).collect()
            }
        };
        let (heading, elevation, duration) = (heading?, elevation?, duration?);
        let starts = points
            .iter()
            .enumerate()
            .map(|(i, &pos)| {
                let t = if count == 1 {
                    0.0
                } else {
                    i as f64 / (count - 1) as f64 - 0.5
                };
                Start3 {
                    pos,
                    heading: Start3::direction(heading + spread * t, elevation),
                }
            })
            .collect();
        Some(RobotGroup3 {
            starts,
            duration_s: duration,
            span: r.span,
        })
    }

    fn expect3(&mut self, cx: &Cx, e: &ast::Expect, vol: &Volume) -> Option<Expect3> {
        // `on field`, `on image` as in a field: the image is the emitted slices.
        let on = match e.on.as_ref().map(|(w, _)| w.as_str()) {
            Some("field") => Judged::Field,
            Some("image") => Judged::Image,
            _ => Judged::Both,
        };
        let quantifier = self.quantifier(cx, e)?;
        let confidence = match &e.confidence {
            Some((x, span)) => Some(self.confidence(cx, x, *span)?),
            None => None,
        };
        let env = cx.env();
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let kind = match &e.what {
            ast::Expectation::Arrive {
                within,
                of,
                by: None,
            } => {
                let within_um = match within {
                    Some(w) => low.constant(&env, w, Want::Length, "the arrival distance")?,
                    None => 2.0 * vol.robot.width_um,
                };
                let target = match of {
                    Some(p) => self.point3(cx, p, "the target")?,
                    None => {
                        let whole: Vec<&Placed3> =
                            vol.placements.iter().filter(|p| !p.is_lens).collect();
                        match whole.as_slice() {
                            [one] => one.centre,
                            [] if self.behaviour_unresolved_between(vol.span, e.span) => {
                                return None;
                            }
                            _ => {
                                self.diags.push(
                                    Diagnostic::error(Code::ArriveWithoutTarget, "`arrive` needs a target")
                                        .label(e.span, if whole.is_empty() {
                                            "no whole-volume behaviour such as `rally at` to arrive at"
                                        } else {
                                            "several whole-volume behaviours: which one?"
                                        })
                                        .help("write `arrive within 100 um of (x, y, z) mm`"),
                                );
                                return None;
                            }
                        }
                    }
                };
                ExpectKind3::Arrive { within_um, target }
            }
            ast::Expectation::Turned { angle, tol } => {
                let a = low.constant(&env, angle, Want::Angle, "the turning angle");
                let t = low.constant(&env, tol, Want::Angle, "the tolerance");
                let (a, t) = (a?, t?);
                if a < 0.0 {
                    // In 3D a turn has no sign: the angle between two headings.
                    self.diags.push(
                        Diagnostic::error(Code::NotInVolume, "a volume has no signed turns")
                            .label(angle.span, format!("{} deg", show(a.to_degrees())))
                            .help("in a volume `turned A` is the angle between the start and end headings, 0 … 180 deg: write it without a sign"),
                    );
                    return None;
                }
                ExpectKind3::Turned { angle: a, tol: t }
            }
            ast::Expectation::Returns { tol } => ExpectKind3::Returns {
                tol_um: low.constant(&env, tol, Want::Length, "the tolerance")?,
            },
            ast::Expectation::Period { period, tol } => {
                let p = low.constant(&env, period, Want::Time, "the period");
                let t = low.constant(&env, tol, Want::Time, "the tolerance");
                ExpectKind3::Period {
                    period_s: p?,
                    tol_s: t?,
                }
            }
            ast::Expectation::LeavesVolume => ExpectKind3::LeavesVolume,
            ast::Expectation::NoWallContact
            | ast::Expectation::Arrive { by: Some(_), .. }
            | ast::Expectation::Visit(_)
            | ast::Expectation::NoCollision { .. }
            | ast::Expectation::LeavesFrame
            | ast::Expectation::LeavesBy(_) => {
                let help = if matches!(e.what, ast::Expectation::LeavesFrame) {
                    "write `leaves volume`"
                } else {
                    "a volume judges `arrive` (without `by`), `turned`, `returns to start`, `period` and `leaves volume`"
                };
                self.diags
                    .push(not_in_volume(e.span, "such expectation (yet)", help));
                return None;
            }
        };
        Some(Expect3 {
            text: e.text.clone(),
            on,
            quantifier,
            kind,
            confidence,
            span: e.span,
        })
    }

    /// `at least N` of fewer robots (or samples), and `arrive` for robots that start arrived.
    fn trivial3(&mut self, v: &Verify3) {
        let total: usize =
            v.groups.iter().map(|g| g.starts.len()).sum::<usize>() * v.samples.unwrap_or(1);
        let what = if v.samples.is_some() {
            "samples"
        } else {
            "robots"
        };
        for e in &v.expects {
            if let Quantifier::AtLeastCount(n) = e.quantifier
                && n > total as u64
            {
                self.diags.push(
                    Diagnostic::error(
                        Code::AtLeastTooMany,
                        format!("`at least {n}` of {total} {what} can never hold"),
                    )
                    .label(e.span, format!("asks for {n} {what}"))
                    .secondary(
                        v.span,
                        if v.samples.is_some() {
                            format!("this block draws {total} samples")
                        } else {
                            format!("this block starts {total}")
                        },
                    ),
                );
            }
            let ExpectKind3::Arrive { within_um, target } = e.kind else {
                continue;
            };
            for g in &v.groups {
                let near = g
                    .starts
                    .iter()
                    .filter(|s| (s.pos - target).norm() <= within_um)
                    .count();
                if near > 0 {
                    self.diags.push(
                        Diagnostic::error(
                            Code::ArrivedAtStart,
                            format!(
                                "{near} of {} robots start within the arrival distance of the target",
                                g.starts.len()
                            ),
                        )
                        .label(e.span, format!("arrives within {} um", show(within_um)))
                        .secondary(g.span, "these start there")
                        .help("these robots have arrived at t = 0, so the expectation tests nothing"),
                    );
                }
            }
        }
    }
}
