//! Stage 1, parse: text to syntax tree, with byte spans. Parsing never panics: it
//! returns the items it could read and a diagnostic for each place it could not.

pub mod ast;
mod build;
mod errors;
mod limits;
pub mod lines;
pub mod tokens;

use pest::Parser;

use crate::diagnostic::{Code, Diagnostic};
use crate::source::{FileId, Span};

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/stm.pest"]
pub(crate) struct StmParser;

/// Words that may start a top-level item: where the parser resumes after an error.
const ITEM_KEYWORDS: [&str; 7] = [
    "use",
    "let",
    "metric",
    "law",
    "behaviour",
    "field",
    "volume",
];

/// Parse one file. Returns the module (possibly partial) and the syntax diagnostics.
pub fn parse(file: FileId, text: &str) -> (ast::Module, Vec<Diagnostic>) {
    let mut diags = limits::prescan(file, text);
    let mut items = Vec::new();
    if diags.iter().any(|d| d.code.is_some_and(Code::is_too_deep)) {
        return (ast::Module { items }, diags);
    }
    let unclosed = !diags.is_empty();
    pest::set_error_detail(true);
    // Lines with syntax errors inside a block are blanked here (same length, so
    // spans stay valid) and the item is parsed again: one run reports the errors
    // of several statements of one field. The parser reads statements as lines
    // (`lines::joined`).
    let mut buf = lines::joined(text);
    let mut pos = skip_trivia(&buf, 0);
    while pos < buf.len() {
        let mut last_err = None;
        let mut retries = 0;
        loop {
            match StmParser::parse(Rule::top_item, &buf[pos..]) {
                Ok(mut pairs) => {
                    let pair = pairs.next().expect("top_item produces one pair");
                    let end = pos + pair.as_span().end();
                    let mut b = build::Builder::new(file, pos, &mut diags);
                    if let Some(item) = b.item(pair) {
                        items.push(item);
                    }
                    pos = skip_trivia(&buf, end);
                    break;
                }
                Err(e) => {
                    let err_at = d_pos(&e) + pos;
                    let d = errors::syntax_error(file, &buf, pos, &e);
                    let progressed = last_err.is_none_or(|l| err_at > l);
                    // An unclosed delimiter already explains an error at the end of the file.
                    let at_end = d.primary_span().is_some_and(|s| s.lo as usize >= buf.len());
                    if !(unclosed && at_end) && progressed {
                        diags.push(d);
                    }
                    last_err = Some(err_at);
                    if progressed && retries < MAX_RETRIES && blank_statement(&mut buf, pos, err_at)
                    {
                        retries += 1;
                        continue;
                    }
                    match resync(&buf, err_at.max(pos + 1)) {
                        Some(next) => pos = next,
                        None => pos = buf.len(),
                    }
                    break;
                }
            }
        }
    }
    (ast::Module { items }, diags)
}

/// The tokens of a file that parses cleanly, in order, each top-level item followed
/// by a line end (a zero-width token at its end); `None` if an item does not parse.
pub fn file_tokens(text: &str) -> Option<Vec<tokens::Token>> {
    let buf = lines::joined(text);
    let mut out = Vec::new();
    let mut pos = skip_trivia(&buf, 0);
    while pos < buf.len() {
        let pair = StmParser::parse(Rule::top_item, &buf[pos..]).ok()?.next()?;
        let end = pos + pair.as_span().end();
        out.extend(tokens::tokens(pair, pos));
        out.push(tokens::Token {
            text: "\n".into(),
            kind: tokens::Kind::LineEnd,
            start: end,
            end,
        });
        pos = skip_trivia(&buf, end);
    }
    Some(out)
}

/// Syntax errors recovered from within one item.
const MAX_RETRIES: usize = 16;

/// Blank the statement line an error at `err_at` belongs to, if it lies inside a
/// block of the item starting at `item`. Statements are lines (continued lines are
/// already joined in `buf`), and an incomplete statement fails at its own line's
/// end, so that is the error's line. Lines that open or close blocks are never
/// blanked.
fn blank_statement(buf: &mut String, item: usize, err_at: usize) -> bool {
    let bytes = buf.as_bytes();
    let err_at = err_at.min(bytes.len());
    let depth = bytes[item..err_at].iter().fold(0i32, |d, &b| match b {
        b'{' => d + 1,
        b'}' => d - 1,
        _ => d,
    });
    if depth <= 0 || err_at >= bytes.len() {
        return false;
    }
    let line_start = |i: usize| {
        bytes[..i]
            .iter()
            .rposition(|&b| b == b'\n')
            .map_or(0, |p| p + 1)
    };
    let line_end = |i: usize| {
        bytes[i..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| i + p)
    };
    let start = line_start(err_at);
    let end = line_end(start);
    if start <= item || bytes[start..end].iter().any(|&b| b == b'{' || b == b'}') {
        return false;
    }
    // Spaces for every byte keep the text valid UTF-8 and every offset in place.
    let blank = " ".repeat(end - start);
    buf.replace_range(start..end, &blank);
    true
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
            if let Some(after) = rest.strip_prefix(kw)
                && !after.starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_')
            {
                return Some(i);
            }
        }
    }
    None
}

/// Convenience for building spans relative to a sub-parse.
pub(crate) fn span_of(file: FileId, base: usize, s: pest::Span<'_>) -> Span {
    Span::new(file, base + s.start(), base + s.end())
}
