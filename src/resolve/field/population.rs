//! Robot populations: `vary …` (standard deviations), `noise …` (diffusion
//! constants), and the checks on `samples` and `with confidence`.

use std::collections::HashMap;

use super::Cx;
use crate::diagnostic::{Code, Diagnostic};
use crate::parse::{ast, tokens};
use crate::resolve::Resolver;
use crate::resolve::expr::{Lowering, Want};
use crate::resolve::program::{Model, Noise, Quantifier, Variation};
use crate::source::Span;
use crate::units::{Unit, show};

/// Most samples one verify block may draw per start (the cost check bounds the
/// total; this bounds the arithmetic).
pub const MAX_SAMPLES: u64 = 10_000_000;

/// What a verify block's `model`, `vary`, `noise` and `samples` set, in a field
/// and in a volume alike.
pub(super) struct BlockSettings {
    pub model: Model,
    pub variation: Variation,
    pub noise: Noise,
    pub samples: Option<usize>,
    /// The first `vary` or `noise`: the block sets its own population there.
    pub population: Option<Span>,
}

impl BlockSettings {
    /// A block's defaults: the finite model and its field's (or volume's) population.
    pub fn new(variation: Variation, noise: Noise) -> BlockSettings {
        BlockSettings {
            model: Model::Finite,
            variation,
            noise,
            samples: None,
            population: None,
        }
    }
}

/// The root of a verify block's random streams: FNV-1a (64 bit) over the program's
/// tokens (so layout and comments do not change the draws: `stmc fmt` and editing a
/// comment keep every sample), the field's name and the block's index. Stable across
/// platforms and compiler versions (std's hasher is not), so the same program draws
/// the same robots.
pub(super) fn stream(text: &str, field: &str, block: u64) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    match crate::parse::file_tokens(text) {
        Some(tokens) => {
            for t in tokens.iter().filter(|t| t.kind != tokens::Kind::LineEnd) {
                eat(t.text.as_bytes());
                eat(&[0x1f]);
            }
        }
        // A file that resolves parses; the raw text is only a fallback.
        None => eat(text.as_bytes()),
    }
    eat(&[0xff]);
    eat(field.as_bytes());
    eat(&[0xff]);
    eat(&block.to_le_bytes());
    h
}

/// Whether an expression is a literal percentage (`10 %`, `-10 %`).
pub(super) fn written_as_percent(e: &ast::Expr) -> bool {
    match &e.kind {
        ast::ExprKind::Number {
            unit: Some((Unit::Percent, _)),
            ..
        } => true,
        ast::ExprKind::Neg(x) => written_as_percent(x),
        _ => false,
    }
}

pub(super) fn not_percent(e: &ast::Expr, what: &str) -> Diagnostic {
    Diagnostic::error(Code::PercentWithoutSign, format!("{what} is a percentage"))
        .label(e.span, "no `%`")
        .help("write it with `%`, e.g. `10 %`")
}

impl Resolver<'_> {
    /// `vary speed 10 %, heading 2 deg, …`: each a standard deviation, not negative.
    pub(super) fn vary(&mut self, cx: &Cx, items: &[ast::VaryItem]) -> Variation {
        let mut out = Variation::default();
        let mut seen = HashMap::new();
        for it in items {
            let key: &'static str = match it.key.name.as_str() {
                "speed" => "speed",
                "width" => "width",
                "sensor" => "sensor",
                "heading" => "heading",
                "start" => "start",
                _ => "turn bias",
            };
            self.once(&mut seen, key, it.span);
            let relative = !matches!(key, "heading" | "start");
            let (want, unit) = match key {
                "heading" => (Want::Angle, "deg"),
                "start" => (Want::Length, "um"),
                _ => (Want::Number, "%"),
            };
            if relative && !written_as_percent(&it.value) {
                self.diags.push(not_percent(
                    &it.value,
                    &format!("the variation of the {key}"),
                ));
                continue;
            }
            let what = format!("the standard deviation of the {key}");
            let Some(v) = (Lowering {
                diags: &mut self.diags,
            })
            .constant(&cx.env(), &it.value, want, &what) else {
                continue;
            };
            if v < 0.0 {
                let shown = match key {
                    "heading" => format!("{} deg", show(v.to_degrees())),
                    "start" => format!("{} um", show(v)),
                    _ => format!("{} %", show(v * 100.0)),
                };
                self.diags.push(
                    Diagnostic::error(
                        Code::VaryNegative,
                        format!("{what} cannot be negative"),
                    )
                    .label(it.value.span, format!("this is {shown}"))
                    .help(format!("a spread is a standard deviation: write e.g. `{key} 10 {unit}`, or 0 for none")),
                );
                continue;
            }
            let slot = match key {
                "speed" => &mut out.speed,
                "width" => &mut out.width,
                "sensor" => &mut out.sensor,
                "heading" => &mut out.heading,
                "start" => &mut out.start,
                _ => &mut out.turn_bias,
            };
            *slot = Some(v);
        }
        out
    }

    /// `samples N`: 1 to [`MAX_SAMPLES`].
    /// Apply `s` to `b` if it is a setting (`model`, `vary`, `noise`, `samples`);
    /// false for robots and expectations. A volume's `vary` has no `sensor`.
    pub(super) fn block_setting(
        &mut self,
        cx: &Cx,
        s: &ast::VerifyStmt,
        seen: &mut HashMap<&'static str, Span>,
        b: &mut BlockSettings,
        in_volume: bool,
    ) -> bool {
        match s {
            ast::VerifyStmt::Vary { items, span } => {
                self.once(seen, "vary", *span);
                b.population = b.population.or(Some(*span));
                let v = if in_volume {
                    self.vary3(cx, items)
                } else {
                    self.vary(cx, items)
                };
                b.variation = v.over(b.variation);
            }
            ast::VerifyStmt::Noise { items, span } => {
                self.once(seen, "noise", *span);
                b.population = b.population.or(Some(*span));
                b.noise = self.noise(items).over(b.noise);
            }
            ast::VerifyStmt::Samples { count, span } => {
                self.once(seen, "samples", *span);
                b.samples = self.samples_count(*count);
            }
            ast::VerifyStmt::Model { name, span } => {
                self.once(seen, "model", *span);
                b.model = if name.name == "geodesic" {
                    Model::Geodesic
                } else {
                    Model::Finite
                };
            }
            ast::VerifyStmt::Robots(_) | ast::VerifyStmt::Expect(_) => return false,
        }
        true
    }

    pub(super) fn samples_count(&mut self, count: (u64, Span)) -> Option<usize> {
        if count.0 == 0 || count.0 > MAX_SAMPLES {
            self.diags.push(
                Diagnostic::error(
                    Code::SamplesOutOfRange,
                    format!("a verify block draws 1 to {MAX_SAMPLES} samples per start"),
                )
                .label(count.1, if count.0 == 0 { "none" } else { "too many" })
                .help("write e.g. `samples 200`; spread a larger sweep over jobs with `stmc test --partition K/N`"),
            );
            return None;
        }
        Some(count.0 as usize)
    }

    /// A block with its own population (`population`: where) must draw samples
    /// (`sampled`: it wrote `samples`, `samples`: what it resolved to).
    pub(super) fn population_checks(
        &mut self,
        population: Option<Span>,
        sampled: bool,
        samples: Option<usize>,
        block: Span,
    ) {
        if let (Some(span), None, false) = (population, samples, sampled) {
            self.diags.push(
                Diagnostic::error(
                    Code::PopulationWithoutSamples,
                    "this block varies its robots but draws no samples",
                )
                .label(span, "a population to draw from")
                .secondary(block, "no `samples N` in this block")
                .help("add `samples 200`: each start is then drawn 200 times and the expectations judge the fraction that succeeds"),
            );
        }
    }

    /// `with confidence` only with `at least P %` in a block with samples.
    pub(super) fn confidence_check(
        &mut self,
        confidence: Option<f64>,
        quantifier: Quantifier,
        samples: Option<usize>,
        span: Span,
    ) {
        if confidence.is_some()
            && (samples.is_none() || !matches!(quantifier, Quantifier::AtLeastFraction(_)))
        {
            self.diags.push(
                Diagnostic::error(
                    Code::ConfidenceWithoutFraction,
                    "`with confidence` needs `at least P %` over samples",
                )
                .label(span, if samples.is_none() {
                    "this block has no `samples`: its robots are not a sample of anything"
                } else {
                    "no `at least P %` to hold the interval's lower bound to"
                })
                .help("write `expect at least 90 % arrive … with confidence 95 %` in a block with `samples N`"),
            );
        }
    }

    /// `with confidence C %`: a percentage strictly between 0 and 100.
    pub(super) fn confidence(&mut self, cx: &Cx, x: &ast::Expr, span: Span) -> Option<f64> {
        if !written_as_percent(x) {
            self.diags.push(not_percent(x, "a confidence"));
            return None;
        }
        let c = Lowering {
            diags: &mut self.diags,
        }
        .constant(&cx.env(), x, Want::Number, "the confidence")?;
        if !(c > 0.0 && c < 1.0) {
            self.diags.push(
                Diagnostic::error(
                    Code::ConfidenceOutOfRange,
                    "a confidence lies strictly between 0 and 100 %",
                )
                .label(span, format!("{} %", show(c * 100.0)))
                .help(
                    "95 % is usual: the Wilson interval then misses the true fraction 1 time in 20",
                ),
            );
            return None;
        }
        Some(c)
    }

    /// `noise rotation 3e-5 rad^2/s, position 0.05 um^2/s`.
    pub(super) fn noise(&mut self, items: &[ast::NoiseItem]) -> Noise {
        let mut out = Noise::default();
        let mut seen = HashMap::new();
        for it in items {
            let rotation = it.key.name == "rotation";
            let key = if rotation { "rotation" } else { "position" };
            self.once(&mut seen, key, it.span);
            // Factors to rad^2/s and µm^2/s.
            let factor = match (rotation, it.unit.name.as_str()) {
                (true, "rad^2/s") => Some(1.0),
                (true, "deg^2/s") => Some(1f64.to_radians().powi(2)),
                (false, "um^2/s" | "µm^2/s") => Some(1.0),
                (false, "mm^2/s") => Some(1e6),
                (false, "nm^2/s") => Some(1e-6),
                _ => None,
            };
            let Some(factor) = factor else {
                let (want, example) = if rotation {
                    (
                        "an angle squared per second",
                        "`noise rotation 3e-5 rad^2/s`",
                    )
                } else {
                    (
                        "a length squared per second",
                        "`noise position 0.05 um^2/s`",
                    )
                };
                self.diags.push(
                    Diagnostic::error(
                        Code::NoiseUnit,
                        format!("{key} noise is a diffusion constant: {want}"),
                    )
                    .label(it.unit.span, format!("`{}` is not {want}", it.unit.name))
                    .help(format!("write e.g. {example}")),
                );
                continue;
            };
            let v = it.value * factor;
            if !v.is_finite() || v < 0.0 {
                self.diags.push(
                    Diagnostic::error(
                        Code::NoiseNegative,
                        "a diffusion constant is finite and not negative",
                    )
                    .label(it.value_span, format!("this is {}", show(it.value)))
                    .help("write 0 for no noise"),
                );
                continue;
            }
            if rotation {
                out.rotation = Some(v);
            } else {
                out.position = Some(v);
            }
        }
        out
    }
}
