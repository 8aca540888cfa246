//! Diagnostics as data. The library never prints them; the binary (and the tests)
//! render them through miette, which this type implements.

mod code;

use std::fmt;
use std::sync::Arc;

use miette::{LabeledSpan, NamedSource, SourceSpan};

use crate::source::{Sources, Span, floor_char_boundary};

pub use code::Code;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    Error,
    Warning,
    /// Only for notes that point into another file.
    Advice,
}

#[derive(Clone, Debug)]
pub struct Label {
    pub span: Span,
    pub text: String,
    pub primary: bool,
}

/// One finding about a program, with everything needed to show it.
#[derive(Clone, Debug)]
pub struct Diagnostic {
    pub severity: Severity,
    /// What kind of problem this is; `None` only for the notes that carry labels in
    /// other files (see [`Diagnostic::attach`]).
    pub code: Option<Code>,
    pub message: String,
    pub labels: Vec<Label>,
    pub help: Option<String>,
    /// Filled in by [`Diagnostics::attach`]: the file of the first label, for rendering.
    source: Option<Arc<NamedSource<Arc<String>>>>,
    /// Labels that live in other files than the first become related diagnostics.
    related: Vec<Diagnostic>,
}

impl Diagnostic {
    pub fn error(code: Code, message: impl Into<String>) -> Diagnostic {
        Diagnostic::new(Severity::Error, Some(code), message.into())
    }

    pub fn warning(code: Code, message: impl Into<String>) -> Diagnostic {
        Diagnostic::new(Severity::Warning, Some(code), message.into())
    }

    fn new(severity: Severity, code: Option<Code>, message: String) -> Diagnostic {
        Diagnostic {
            severity,
            code,
            message,
            labels: Vec::new(),
            help: None,
            source: None,
            related: Vec::new(),
        }
    }

    /// The main place of the problem.
    pub fn label(mut self, span: Span, text: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            text: text.into(),
            primary: self.labels.is_empty(),
        });
        self
    }

    /// A second place that explains the first (the earlier definition, the other lens).
    pub fn secondary(mut self, span: Span, text: impl Into<String>) -> Diagnostic {
        self.labels.push(Label {
            span,
            text: text.into(),
            primary: false,
        });
        self
    }

    pub fn help(mut self, help: impl Into<String>) -> Diagnostic {
        self.help = Some(help.into());
        self
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }

    /// The span of the first label, if any.
    pub fn primary_span(&self) -> Option<Span> {
        self.labels.first().map(|l| l.span)
    }

    /// Attach source text so that miette can render; labels in other files than the
    /// first label's become related diagnostics.
    pub fn attach(mut self, sources: &Sources) -> Diagnostic {
        let Some(first) = self.labels.first().map(|l| l.span.file) else {
            return self;
        };
        let (mut here, elsewhere): (Vec<Label>, Vec<Label>) =
            self.labels.drain(..).partition(|l| l.span.file == first);
        let file = sources.get(first);
        let text = match clip_long_lines(&file.text, &mut here) {
            Some(clipped) => Arc::new(clipped),
            None => file.text.clone(),
        };
        self.labels = here;
        self.source = Some(Arc::new(NamedSource::new(file.name.clone(), text)));
        for label in elsewhere {
            let mut d = Diagnostic::new(Severity::Advice, None, label.text.clone());
            d.labels.push(Label {
                primary: true,
                ..label
            });
            self.related.push(d.attach(sources));
        }
        self
    }
}

/// Lines longer than this that hold no label are shortened when shown.
const LONG_LINE: usize = 240;

/// A copy of `text` in which every line longer than [`LONG_LINE`] bytes that no
/// label touches is cut to its start and a note of what was left out, with the
/// labels moved to match; `None` when nothing needs cutting. A 20 KB polygon on the
/// line after a label is context, not something to print whole.
fn clip_long_lines(text: &str, labels: &mut [Label]) -> Option<String> {
    let mut out = String::new();
    let mut cuts: Vec<(usize, usize)> = Vec::new(); // (offset in text, bytes removed)
    let mut at = 0usize;
    for line in text.split_inclusive('\n') {
        let (lo, hi) = (at, at + line.len());
        at = hi;
        let touched = labels.iter().any(|l| {
            (l.span.lo as usize) < hi && (l.span.hi as usize).max(l.span.lo as usize + 1) > lo
        });
        let body = line.trim_end_matches('\n');
        if body.len() <= LONG_LINE || touched {
            out.push_str(line);
            continue;
        }
        let keep = floor_char_boundary(body, 80);
        let note = format!(" … ({} more bytes)", body.len() - keep);
        out.push_str(&body[..keep]);
        out.push_str(&note);
        out.push_str(&line[body.len()..]);
        cuts.push((
            hi,
            line.len() - (keep + note.len() + line.len() - body.len()),
        ));
    }
    if cuts.is_empty() {
        return None;
    }
    let shift = |p: u32| -> u32 {
        let removed: isize = cuts
            .iter()
            .filter(|(end, _)| *end <= p as usize)
            .map(|&(_, r)| r as isize)
            .sum();
        (p as isize - removed) as u32
    };
    for l in labels.iter_mut() {
        l.span.lo = shift(l.span.lo);
        l.span.hi = shift(l.span.hi);
    }
    Some(out)
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Diagnostic {}

impl miette::Diagnostic for Diagnostic {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.code
            .map(|c| Box::new(c.as_str()) as Box<dyn fmt::Display>)
    }

    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
            Severity::Advice => miette::Severity::Advice,
        })
    }

    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.help
            .as_ref()
            .map(|h| Box::new(h) as Box<dyn fmt::Display>)
    }

    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        self.source
            .as_ref()
            .map(|s| s.as_ref() as &dyn miette::SourceCode)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        let source = self.source.as_ref()?;
        let text = source.inner();
        Some(Box::new(self.labels.iter().map(move |l| {
            // Clamp to char boundaries so a span never splits a UTF-8 sequence.
            let lo = floor_char_boundary(text, l.span.lo as usize);
            let hi = floor_char_boundary(text, (l.span.hi as usize).max(lo));
            let span = SourceSpan::new(lo.into(), hi - lo);
            let text = (!l.text.is_empty()).then(|| l.text.clone());
            if l.primary {
                LabeledSpan::new_primary_with_span(text, span)
            } else {
                LabeledSpan::new_with_span(text, span)
            }
        })))
    }

    fn related<'a>(&'a self) -> Option<Box<dyn Iterator<Item = &'a dyn miette::Diagnostic> + 'a>> {
        if self.related.is_empty() {
            return None;
        }
        Some(Box::new(
            self.related.iter().map(|d| d as &dyn miette::Diagnostic),
        ))
    }
}

/// The diagnostics of one run, in the order found.
#[derive(Debug, Default)]
pub struct Diagnostics {
    pub list: Vec<Diagnostic>,
}

impl Diagnostics {
    pub fn push(&mut self, d: Diagnostic) {
        self.list.push(d);
    }

    pub fn has_errors(&self) -> bool {
        self.list.iter().any(Diagnostic::is_error)
    }

    pub fn error_count(&self) -> usize {
        self.list.iter().filter(|d| d.is_error()).count()
    }

    /// Attach sources to every diagnostic, ready for rendering.
    pub fn attach(self, sources: &Sources) -> Vec<Diagnostic> {
        self.list.into_iter().map(|d| d.attach(sources)).collect()
    }
}
