//! Field settings: pixel size, frame, robot, projector and background.

use std::collections::HashMap;

use super::{Cx, positive};
use crate::diagnostic::{Code, Diagnostic};
use crate::ir;
use crate::parse::ast::{self, FieldStmt};
use crate::resolve::Resolver;
use crate::resolve::expr::{Lowering, Want};
use crate::resolve::program::*;
use crate::source::Span;
use crate::units::{Dim, Unit, show};

/// Largest frame side we rasterise, in pixels (8K projectors and SLMs fit).
pub const MAX_FRAME_PX: f64 = 8192.0;

/// Widest projector blur (sigma), in pixels: its kernel spans 14 sigma, and wider
/// blurs flatten the image rather than model optics.
pub const MAX_BLUR_PX: f64 = 100.0;

impl Resolver<'_> {
    /// `pixel Q`: one projector pixel on the sample, in µm.
    pub(super) fn pixel_size(&mut self, cx: &Cx, size: &ast::Expr) -> Option<f64> {
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let p = low.constant(&cx.env(), size, Want::Length, "the pixel size")?;
        if p > 0.0 {
            return Some(p);
        }
        self.diags.push(positive(
            Code::PixelNotPositive,
            size.span,
            "the pixel size",
            p,
            "um",
        ));
        None
    }

    pub(super) fn frame_side(&mut self, q: &ast::Quantity, pixel: f64) -> Option<u32> {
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
                .label(q.span, format!("{} px", show(px)))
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
                .label(q.span, format!("{} px", show(px)))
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
                .label(q.span, show(px)),
            );
            return None;
        }
        Some(px.round() as u32)
    }

    /// Returns the span of the width, if given.
    pub(super) fn robot(
        &mut self,
        cx: &Cx,
        opts: &[ast::KeyValue],
        out: &mut RobotSpec,
    ) -> Option<Span> {
        let mut seen = HashMap::new();
        let mut width_span = None;
        for kv in opts {
            let key: &'static str = match kv.key.name.as_str() {
                "width" => "width",
                "speed" => "speed",
                "min turn radius" => "min turn radius",
                "sensor" => "sensor",
                _ => "saturation",
            };
            self.once(&mut seen, key, kv.key.span.to(kv.value.span));
            let (want, what) = match key {
                "width" => (Want::Length, "the robot width"),
                "speed" => (Want::Speed, "the robot speed"),
                "min turn radius" => (Want::Length, "the minimum turn radius"),
                "sensor" => (Want::Length, "the sensor size"),
                _ => (Want::Number, "the motor saturation"),
            };
            let shape = match kv.qualifier.as_ref().map(|q| q.name.as_str()) {
                None | Some("square") => SensorShape::Square,
                Some("disk") => SensorShape::Disk,
                Some(other) => {
                    let q = kv.qualifier.as_ref().expect("a qualifier");
                    let mut d = Diagnostic::error(
                        Code::SensorShape,
                        format!("a sensor is a `square` or a `disk`, not `{other}`"),
                    )
                    .label(q.span, "unknown shape");
                    d = match crate::resolve::suggest::did_you_mean(other, ["square", "disk"]) {
                        Some(h) => d.help(h),
                        None => {
                            d.help("write e.g. `sensor 40 um` (a square) or `sensor disk 40 um`")
                        }
                    };
                    self.diags.push(d);
                    continue;
                }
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
                "width" => {
                    out.width_um = v;
                    width_span = Some(kv.value.span);
                }
                "speed" => out.speed_um_per_s = v,
                "min turn radius" => out.min_turn_radius_um = Some(v),
                "sensor" => out.sensor = Some(Sensor { shape, size_um: v }),
                _ => out.saturation = Some(v),
            }
        }
        width_span
    }

    /// `background B`: the intensity outside every placement.
    /// The background intensity as code over `t` (constant unless it reads `t`),
    /// positive at `t = 0` (the check stage checks every frame).
    pub(super) fn background(&mut self, cx: &Cx, value: &ast::Expr) -> Option<ir::Code> {
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let code = low.varying(&cx.env(), value, Want::Number, "the background")?;
        let b = crate::eval::fold::value_at(&code, 0.0);
        if b > 0.0 {
            return Some(code);
        }
        self.diags.push(positive(
            Code::BackgroundNotPositive,
            value.span,
            "the background intensity",
            b,
            "",
        ));
        None
    }

    pub(super) fn projector(
        &mut self,
        cx: &Cx,
        opts: &[ast::KeyValue],
        white: &Option<(ast::White, Span)>,
        out: &mut Projector,
    ) {
        let mut seen = HashMap::new();
        for kv in opts {
            let key: &'static str = match kv.key.name.as_str() {
                "gamma" => "gamma",
                "blur" => "blur",
                _ => "floor",
            };
            self.once(&mut seen, key, kv.key.span.to(kv.value.span));
            let mut low = Lowering {
                diags: &mut self.diags,
            };
            if key == "blur" {
                let Some(v) =
                    low.constant(&cx.env(), &kv.value, Want::Length, "the projector blur")
                else {
                    continue;
                };
                // `blur fwhm W`: a Gaussian's full width at half maximum, 2 sqrt(2 ln 2) sigma.
                let sigma = if kv.qualifier.is_some() {
                    v / (2.0 * (2.0 * std::f64::consts::LN_2).sqrt())
                } else {
                    v
                };
                let max = MAX_BLUR_PX * cx.pixel_um.unwrap_or(1.0);
                if (0.0..=max).contains(&sigma) {
                    out.blur_um = sigma;
                } else {
                    self.diags.push(
                        Diagnostic::error(
                            Code::BlurOutOfRange,
                            format!(
                                "the projector blur (sigma) must lie in 0 … {MAX_BLUR_PX} pixels ({} um)",
                                show(max)
                            ),
                        )
                        .label(kv.value.span, format!("sigma {} um", show(sigma)))
                        .help("the blur is the Gaussian point spread on the sample, e.g. `blur 8 um`; 0 is sharp"),
                    );
                }
                continue;
            }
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
                    .label(kv.value.span, show(v))
                    .help("1 is linear; typical projectors are about 2.2"),
                ),
                _ if (0.0..1.0).contains(&v) => out.floor = v,
                _ => self.diags.push(
                    Diagnostic::error(
                        Code::FloorOutOfRange,
                        "the projector floor must lie in 0 … 1 (excluding 1)",
                    )
                    .label(kv.value.span, show(v))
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
                                .label(*span, format!("{} %", show(p * 100.0)))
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
}

/// Whether a field's `projector` statement chooses `white`.
pub(super) fn white_given(f: &ast::FieldDecl) -> bool {
    f.stmts
        .iter()
        .any(|s| matches!(s, FieldStmt::Projector { white: Some(_), .. }))
}
