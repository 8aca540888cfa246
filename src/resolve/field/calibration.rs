//! The projector's measurements and quantisation: `response "lut.csv"`,
//! `flatfield "flat.png"`, `dither MODE`. Files are read here, where `use`d modules
//! are read, relative to the folder of the file that names them; a response table
//! becomes a source file of its own, so that its diagnostics show its lines.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::diagnostic::{Code, Diagnostic};
use crate::parse::ast;
use crate::projector::flatfield::FlatError;
use crate::projector::response::{CsvProblem, parse_csv};
use crate::projector::{Dither, FlatField};
use crate::resolve::Resolver;
use crate::resolve::program::Projector;
use crate::source::Span;

/// Largest response table read, in bytes (256 rows need a few kB).
const MAX_CSV_BYTES: u64 = 1 << 20;
/// Largest flat-field file read, in bytes.
const MAX_PNG_BYTES: u64 = 256 << 20;

impl Resolver<'_> {
    pub(super) fn projector_calibration(
        &mut self,
        opts: &[ast::KeyValue],
        calibration: &[ast::CalibrationOpt],
        out: &mut Projector,
    ) {
        let mut seen = HashMap::new();
        let mut response_span = None;
        for c in calibration {
            match c {
                ast::CalibrationOpt::File { key, path, span } if key.name == "response" => {
                    self.once(&mut seen, "response", key.span.to(*span));
                    response_span = Some(key.span.to(*span));
                    if let Some(t) = self.response_file(path, *span) {
                        out.response = Some((path.clone(), Arc::new(t)));
                    }
                }
                ast::CalibrationOpt::File { key, path, span } => {
                    self.once(&mut seen, "flatfield", key.span.to(*span));
                    if let Some(f) = self.flatfield_file(path, *span) {
                        out.flatfield = Some((path.clone(), Arc::new(f)));
                    }
                }
                ast::CalibrationOpt::Dither { key, mode } => {
                    self.once(&mut seen, "dither", key.span.to(mode.span));
                    match Dither::from_name(&mode.name) {
                        Some(d) => out.dither = d,
                        None => {
                            let names = ["none", "diffusion", "ordered"];
                            let mut d = Diagnostic::error(
                                Code::UnknownDither,
                                format!("`{}` is not a dithering mode", mode.name),
                            )
                            .label(mode.span, "unknown mode");
                            d = d.help(
                                crate::resolve::suggest::did_you_mean(&mode.name, names)
                                    .unwrap_or_else(|| {
                                        "write `dither none`, `dither diffusion` or `dither ordered`"
                                            .into()
                                    }),
                            );
                            self.diags.push(d);
                        }
                    }
                }
            }
        }
        // A measured response is the whole curve: a gamma or floor beside it would
        // be ignored, so it is refused.
        if let Some(rspan) = response_span {
            for kv in opts {
                if matches!(kv.key.name.as_str(), "gamma" | "floor") {
                    self.diags.push(
                        Diagnostic::error(
                            Code::ResponseWithPowerLaw,
                            format!(
                                "`{}` and `response` both describe the projector's curve",
                                kv.key.name
                            ),
                        )
                        .label(kv.key.span.to(kv.value.span), "the power law")
                        .secondary(rspan, "the measured response, which replaces it")
                        .help("keep the measured `response`, or `gamma` and `floor` without it"),
                    );
                }
            }
        }
    }

    /// Where a path named in `span`'s file points: relative to that file's folder.
    fn beside(&self, path: &str, span: Span) -> PathBuf {
        match &self.sources.get(span.file).dir {
            Some(d) => d.join(path),
            None => PathBuf::from(path),
        }
    }

    /// Read a file named by the projector, or say why not (at the string).
    fn read_named(
        &mut self,
        what: &str,
        path: &str,
        span: Span,
        max: u64,
    ) -> Option<(PathBuf, Vec<u8>)> {
        let full = self.beside(path, span);
        let fail = |why: String| {
            Diagnostic::error(
                Code::CalibrationFile,
                format!("cannot read the {what} `{path}`"),
            )
            .label(span, why)
            .help(format!(
                "the path is relative to the folder of this file; {}",
                "docs/bench.md says how to measure it"
            ))
        };
        let len = match std::fs::metadata(&full) {
            Ok(m) if m.is_dir() => {
                self.diags
                    .push(fail(format!("{} is a folder", full.display())));
                return None;
            }
            // Devices and pipes could block or never end (`/dev/zero`).
            Ok(m) if !m.is_file() => {
                self.diags
                    .push(fail(format!("{} is not a regular file", full.display())));
                return None;
            }
            Ok(m) => m.len(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                self.diags
                    .push(fail(format!("no file at {}", full.display())));
                return None;
            }
            Err(e) => {
                self.diags.push(fail(format!("{}: {e}", full.display())));
                return None;
            }
        };
        if len > max {
            self.diags.push(fail(format!(
                "{} is {len} bytes, more than the {max} a {what} may have",
                full.display()
            )));
            return None;
        }
        // Read at most one byte more than allowed: a file that grew since is refused.
        let read = std::fs::File::open(&full).and_then(|f| {
            let mut b = Vec::new();
            std::io::Read::read_to_end(&mut std::io::Read::take(f, max + 1), &mut b).map(|_| b)
        });
        match read {
            Ok(b) if b.len() as u64 > max => {
                self.diags.push(fail(format!(
                    "{} is more than the {max} bytes a {what} may have",
                    full.display()
                )));
                None
            }
            Ok(b) => Some((full, b)),
            Err(e) => {
                self.diags.push(fail(format!("{}: {e}", full.display())));
                None
            }
        }
    }

    fn response_file(&mut self, path: &str, span: Span) -> Option<[f64; 256]> {
        let (full, bytes) = self.read_named("response table", path, span, MAX_CSV_BYTES)?;
        let Ok(text) = String::from_utf8(bytes) else {
            self.diags.push(
                Diagnostic::error(Code::ResponseFormat, "the response table is not UTF-8 text")
                    .label(span, format!("{} is not a CSV file", full.display()))
                    .help("the table is a CSV text file: a header `gray,light`, then 256 rows"),
            );
            return None;
        };
        let file = self.sources.add(
            full.display().to_string(),
            full.parent().or(Some(Path::new("."))),
            text,
        );
        match parse_csv(self.sources.text(file)) {
            Ok(t) => Some(t),
            Err(e) => {
                let code = match e.problem {
                    CsvProblem::Format => Code::ResponseFormat,
                    CsvProblem::Grays => Code::ResponseGrays,
                    CsvProblem::Negative => Code::ResponseNegative,
                    CsvProblem::NotMonotone => Code::ResponseNotMonotone,
                };
                let mut d = Diagnostic::error(code, e.message)
                    .label(Span::new(file, e.at.start, e.at.end), e.label);
                if let Some((at, text)) = e.also {
                    d = d.secondary(Span::new(file, at.start, at.end), text);
                }
                self.diags.push(
                    d.secondary(span, "the response table named here")
                        .help(e.help),
                );
                None
            }
        }
    }

    fn flatfield_file(&mut self, path: &str, span: Span) -> Option<FlatField> {
        let (full, bytes) = self.read_named("flat field", path, span, MAX_PNG_BYTES)?;
        match FlatField::from_png(&bytes) {
            Ok(f) => Some(f),
            Err(FlatError::NotPng(why)) => {
                self.diags.push(
                    Diagnostic::error(Code::FlatfieldFormat, "the flat field is not a PNG image")
                        .label(span, format!("{}: {why}", full.display()))
                        .help("save the measured illumination as a gray or RGB PNG, 8 or 16 bits"),
                );
                None
            }
            Err(FlatError::TooLarge) => {
                self.diags.push(
                    Diagnostic::error(Code::FlatfieldFormat, "the flat field is too large to read")
                        .label(
                            span,
                            format!(
                                "more than {} pixels on a side, or over the decoder's memory limit",
                                crate::projector::flatfield::MAX_SIDE
                            ),
                        )
                        .help("the flat field is smooth: a few hundred pixels on a side are plenty (it is resampled to the frame)"),
                );
                None
            }
            Err(FlatError::Dark) => {
                self.diags.push(
                    Diagnostic::error(Code::FlatfieldDark, "the flat field is black")
                        .label(span, "no pixel of it is lit")
                        .help("the flat field is an image of the projector showing white (docs/bench.md)"),
                );
                None
            }
            Err(FlatError::ZeroPixels { count, first }) => {
                self.diags.push(
                    Diagnostic::error(
                        Code::FlatfieldDark,
                        format!(
                            "{count} pixel{} of the flat field {} 0: no light arrives there to compensate",
                            if count == 1 { "" } else { "s" },
                            if count == 1 { "is" } else { "are" },
                        ),
                    )
                    .label(span, format!("the first at column {}, row {}", first.0, first.1))
                    .help("dark-correct and smooth the measured image so that every pixel is positive (docs/bench.md)"),
                );
                None
            }
        }
    }
}
