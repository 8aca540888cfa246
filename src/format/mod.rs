//! `stmc fmt`: one canonical layout for `.stm` files. Beside the pipeline, on the
//! parser's tokens (`parse::tokens`): two spaces of indentation a block, one
//! statement a line, tokens canonically spaced, long lines broken where a statement
//! may go on (after a comma or an operator, before a `(`), vertex lists in aligned
//! columns, comments kept where they were (trailing comments of neighbouring lines
//! aligned), at most one blank line in a row.
//!
//! Nothing here knows a statement: new statements format without code here. The
//! result is checked to have the same tokens and comments as the input, so a
//! layout bug cannot change a program's meaning.

mod diff;
mod layout;

pub use diff::diff;

use crate::diagnostic::Diagnostic;
use crate::parse::lines;
use crate::parse::tokens::{Kind, Token};
use crate::source::FileId;

/// Why a file was not formatted.
#[derive(Debug)]
pub enum FormatError {
    /// The file does not parse: these are its syntax errors.
    Syntax(Vec<Diagnostic>),
    /// The layout would have changed the tokens (a bug): the file is left alone.
    Internal(String),
}

/// The canonical layout of a file.
pub fn format(file: FileId, text: &str) -> Result<String, FormatError> {
    let (_, diags) = crate::parse::parse(file, text);
    if diags.iter().any(Diagnostic::is_error) {
        return Err(FormatError::Syntax(diags));
    }
    let tokens = crate::parse::file_tokens(text)
        .ok_or_else(|| FormatError::Internal("the file parses but not item by item".into()))?;
    let out = render(text, &tokens);
    // The safety net: the same tokens and comments, in the same order.
    let again = crate::parse::file_tokens(&out)
        .ok_or_else(|| FormatError::Internal("the formatted text does not parse".into()))?;
    // Line ends count where they separate statements (not next to a brace, one
    // for several).
    let key = |t: &[Token]| -> Vec<(String, Kind)> {
        let brace = |u: Option<&Token>| {
            u.is_some_and(|u| {
                matches!(u.kind, Kind::Literal { .. }) && (u.text == "{" || u.text == "}")
            })
        };
        let mut out: Vec<(String, Kind)> = Vec::new();
        for (i, u) in t.iter().enumerate() {
            if u.kind == Kind::LineEnd
                && (brace(i.checked_sub(1).and_then(|p| t.get(p)))
                    || brace(t.get(i + 1))
                    || out.last().is_none_or(|l| l.1 == Kind::LineEnd))
            {
                continue;
            }
            if brace(Some(u)) && out.last().is_some_and(|l| l.1 == Kind::LineEnd) {
                out.pop();
            }
            out.push((u.text.clone(), u.kind));
        }
        out
    };
    let (k0, k1) = (key(&tokens), key(&again));
    if let Some(i) = (0..k0.len().max(k1.len())).find(|&i| k0.get(i) != k1.get(i)) {
        return Err(FormatError::Internal(format!(
            "the layout would change token {} from {:?} to {:?}",
            i + 1,
            k0.get(i).map(|k| &k.0),
            k1.get(i).map(|k| &k.0)
        )));
    }
    if comment_texts(text) != comment_texts(&out) {
        return Err(FormatError::Internal(
            "the layout would move a comment out of order".into(),
        ));
    }
    Ok(out)
}

fn comment_texts(text: &str) -> Vec<&str> {
    lines::comments(text)
        .into_iter()
        .map(|(s, e)| text[s..e].trim_end())
        .collect()
}

/// One piece of a file in order: a token or a comment.
enum Piece<'a> {
    Tok(&'a Token),
    Comment {
        text: &'a str,
        own_line: bool,
        start: usize,
    },
}

/// A statement being assembled: runs of tokens separated where a comment forces a
/// line break.
#[derive(Default)]
pub(crate) struct Segment {
    pub tokens: Vec<Token>,
    pub comment: Option<String>,
}

/// An output line: code (maybe with a trailing comment) indented by `indent`
/// spaces, or blank.
pub(crate) enum Line {
    Code {
        indent: usize,
        code: String,
        comment: Option<String>,
    },
    Blank,
}

struct Printer<'a> {
    text: &'a str,
    lines: Vec<Line>,
    depth: usize,
    stmt: Vec<Segment>,
}

fn render(text: &str, tokens: &[Token]) -> String {
    let comments = lines::comments(text);
    let mut pieces: Vec<(usize, Piece)> = tokens.iter().map(|t| (t.start, Piece::Tok(t))).collect();
    for &(s, e) in &comments {
        let line_start = text[..s].rfind('\n').map_or(0, |i| i + 1);
        let own_line = text[line_start..s].trim().is_empty();
        pieces.push((
            s,
            Piece::Comment {
                text: text[s..e].trim_end(),
                own_line,
                start: s,
            },
        ));
    }
    // Stable: a zero-width line end and a comment never share an offset.
    pieces.sort_by_key(|(at, _)| *at);
    let mut p = Printer {
        text,
        lines: Vec::new(),
        depth: 0,
        stmt: Vec::new(),
    };
    for (_, piece) in pieces {
        match piece {
            Piece::Tok(t) => p.token(t),
            Piece::Comment {
                text,
                own_line,
                start,
            } => p.comment(text, own_line, start),
        }
    }
    p.flush();
    p.finish()
}

impl Printer<'_> {
    fn is_literal(t: &Token, s: &str) -> bool {
        matches!(t.kind, Kind::Literal { .. }) && t.text == s
    }

    fn token(&mut self, t: &Token) {
        if t.kind == Kind::LineEnd {
            self.flush();
            return;
        }
        if Self::is_literal(t, "}") {
            self.flush();
            self.depth = self.depth.saturating_sub(1);
            self.blank_not_before_close();
            self.lines.push(Line::Code {
                indent: self.depth * INDENT,
                code: "}".into(),
                comment: None,
            });
            return;
        }
        if self.stmt.is_empty() {
            self.blank_if_before(t.start);
            self.stmt.push(Segment::default());
        } else if self.stmt.last().is_some_and(|s| s.comment.is_some()) {
            self.stmt.push(Segment::default());
        }
        if let Some(seg) = self.stmt.last_mut() {
            seg.tokens.push(t.clone());
        }
        if Self::is_literal(t, "{") {
            self.flush();
            self.depth += 1;
        }
    }

    fn comment(&mut self, text: &str, own_line: bool, start: usize) {
        if self.stmt.is_empty() {
            if own_line {
                self.blank_if_before(start);
                self.lines.push(Line::Code {
                    indent: self.depth * INDENT,
                    code: String::new(),
                    comment: Some(text.into()),
                });
            } else {
                // After a `{` or a `}`: the comment stays on that line.
                match self.lines.last_mut() {
                    Some(Line::Code { comment, .. }) if comment.is_none() => {
                        *comment = Some(text.into())
                    }
                    _ => self.lines.push(Line::Code {
                        indent: self.depth * INDENT,
                        code: String::new(),
                        comment: Some(text.into()),
                    }),
                }
            }
            return;
        }
        // Inside a statement that goes on: the comment forces a line break there.
        let last = self.stmt.last_mut().expect("a statement in progress");
        if own_line || last.comment.is_some() {
            self.stmt.push(Segment {
                tokens: Vec::new(),
                comment: Some(text.into()),
            });
        } else {
            last.comment = Some(text.into());
        }
    }

    /// Lay out the statement in progress.
    fn flush(&mut self) {
        if self.stmt.is_empty() {
            return;
        }
        let stmt = std::mem::take(&mut self.stmt);
        self.lines.extend(layout::statement(&stmt, self.depth));
    }

    /// One blank line before what starts at `at` if the source had one there (not
    /// at the top of the file or of a block).
    fn blank_if_before(&mut self, at: usize) {
        let line_start = self.text[..at].rfind('\n').map_or(0, |i| i + 1);
        if line_start == 0 {
            return;
        }
        let prev_start = self.text[..line_start - 1].rfind('\n').map_or(0, |i| i + 1);
        let blank_before = self.text[prev_start..line_start - 1].trim().is_empty();
        let after_open = match self.lines.last() {
            None | Some(Line::Blank) => true,
            Some(Line::Code { code, .. }) => code.ends_with('{'),
        };
        if blank_before && !after_open {
            self.lines.push(Line::Blank);
        }
    }

    fn blank_not_before_close(&mut self) {
        while matches!(self.lines.last(), Some(Line::Blank)) {
            self.lines.pop();
        }
    }

    fn finish(mut self) -> String {
        self.blank_not_before_close();
        let widths: Vec<Option<usize>> = self
            .lines
            .iter()
            .map(|l| match l {
                Line::Code {
                    indent,
                    code,
                    comment: Some(_),
                } if !code.is_empty() => Some(indent + code.chars().count()),
                _ => None,
            })
            .collect();
        // Trailing comments of neighbouring lines start in one column.
        let mut column = vec![0; self.lines.len()];
        let mut i = 0;
        while i < widths.len() {
            let Some(_) = widths[i] else {
                i += 1;
                continue;
            };
            let mut j = i;
            while j < widths.len() && widths[j].is_some() {
                j += 1;
            }
            let c = widths[i..j].iter().flatten().max().copied().unwrap_or(0) + 2;
            column[i..j].fill(c);
            i = j;
        }
        let mut out = String::new();
        for (l, col) in self.lines.iter().zip(column) {
            match l {
                Line::Blank => {}
                Line::Code {
                    indent,
                    code,
                    comment,
                } => {
                    let mut s = " ".repeat(*indent) + code;
                    if let Some(c) = comment {
                        if code.is_empty() {
                            s += c;
                        } else {
                            let w = s.chars().count();
                            s += &" ".repeat(col.saturating_sub(w).max(2));
                            s += c;
                        }
                    }
                    out += s.trim_end();
                }
            }
            out.push('\n');
        }
        out
    }
}

/// Spaces a block level indents.
pub(crate) const INDENT: usize = 2;
/// The width lines are kept within where a break is allowed.
pub(crate) const WIDTH: usize = 100;

#[cfg(test)]
mod tests;
