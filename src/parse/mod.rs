//! Stage 1, parse: text to syntax tree, with byte spans. Parsing never panics: it
//! returns the items it could read and a diagnostic for each place it could not.

pub mod ast;
mod build;
mod errors;
mod limits;

use pest::Parser;

use crate::diagnostic::Diagnostic;
use crate::source::{FileId, Span};

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/stm.pest"]
pub(crate) struct StmParser;

/// Words that may start a top-level item: where the parser resumes after an error.
const ITEM_KEYWORDS: [&str; 5] = ["use", "let", "metric", "behaviour", "field"];

/// Parse one file. Returns the module (possibly partial) and the syntax diagnostics.
pub fn parse(file: FileId, text: &str) -> (ast::Module, Vec<Diagnostic>) {
    let mut diags = limits::prescan(file, text);
    let mut items = Vec::new();
    if diags.iter().any(|d| d.code == "stm::too-deep") {
        return (ast::Module { items }, diags);
    }
    let unclosed = !diags.is_empty();
    pest::set_error_detail(true);
    let mut pos = skip_trivia(text, 0);
    while pos < text.len() {
        match StmParser::parse(Rule::top_item, &text[pos..]) {
            Ok(mut pairs) => {
                let pair = pairs.next().expect("top_item produces one pair");
                let end = pos + pair.as_span().end();
                let mut b = build::Builder::new(file, pos, &mut diags);
                if let Some(item) = b.item(pair) {
                    items.push(item);
                }
                pos = skip_trivia(text, end);
            }
            Err(e) => {
                let d = errors::syntax_error(file, text, pos, &e);
                // An unclosed delimiter already explains an error at the end of the file.
                let at_end = d
                    .primary_span()
                    .is_some_and(|s| s.lo as usize >= text.len());
                if !(unclosed && at_end) {
                    diags.push(d);
                }
                let err_at = d_pos(&e) + pos;
                match resync(text, err_at.max(pos + 1)) {
                    Some(next) => pos = next,
                    None => break,
                }
            }
        }
    }
    (ast::Module { items }, diags)
}

fn d_pos(e: &pest::error::Error<Rule>) -> usize {
    match e.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((p, _)) => p,
    }
}

/// Skip whitespace and comments.
fn skip_trivia(text: &str, mut pos: usize) -> usize {
    let b = text.as_bytes();
    loop {
        while pos < b.len() && b[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if pos < b.len() && b[pos] == b'#' {
            while pos < b.len() && b[pos] != b'\n' {
                pos += 1;
            }
        } else {
            return pos;
        }
    }
}

/// The next line at or after `from` that starts (in column 0) with an item keyword.
fn resync(text: &str, from: usize) -> Option<usize> {
    let bytes = text.as_bytes();
    let mut i = from.min(text.len());
    // Newlines are always char boundaries, so slicing after one is safe.
    while let Some(nl) = bytes[i..].iter().position(|&b| b == b'\n') {
        i += nl + 1;
        let rest = &text[i..];
        for kw in ITEM_KEYWORDS {
            if let Some(after) = rest.strip_prefix(kw) {
                if !after.starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_') {
                    return Some(i);
                }
            }
        }
    }
    None
}

/// Convenience for building spans relative to a sub-parse.
pub(crate) fn span_of(file: FileId, base: usize, s: pest::Span<'_>) -> Span {
    Span::new(file, base + s.start(), base + s.end())
}
