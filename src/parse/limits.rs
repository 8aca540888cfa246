//! A lexical pre-scan before the real parse: nesting depth and unclosed delimiters.
//! It keeps hostile input (a million `(`) from ever reaching the recursive parser.

use crate::diagnostic::{Code, Diagnostic};
use crate::source::{FileId, Span};

/// Deepest nesting of `(` or `{`, and the longest run of prefix minus signs, that we parse.
pub const MAX_NESTING: usize = 64;

pub fn prescan(file: FileId, text: &str) -> Vec<Diagnostic> {
    let bytes = text.as_bytes();
    let mut stack: Vec<(u8, usize)> = Vec::new();
    let mut minus_run = 0usize;
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let b = bytes[i];
        match b {
            b'#' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'"' => {
                i += 1;
                while i < bytes.len() && bytes[i] != b'"' && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'(' | b'{' => {
                stack.push((b, i));
                if stack.len() > MAX_NESTING {
                    out.push(
                        Diagnostic::error(Code::BracketsTooDeep, "brackets nest too deeply")
                            .label(
                                Span::new(file, i, i + 1),
                                format!("more than {MAX_NESTING} levels open here"),
                            )
                            .help("split the expression into `let` definitions"),
                    );
                    return out;
                }
            }
            b')' | b'}' => {
                let want = if b == b')' { b'(' } else { b'{' };
                if let Some(&(open, _)) = stack.last()
                    && open == want
                {
                    stack.pop();
                }
            }
            b'-' => {
                minus_run += 1;
                if minus_run > MAX_NESTING {
                    out.push(
                        Diagnostic::error(Code::TooManyMinus, "too many minus signs in a row")
                            .label(
                                Span::new(file, i, i + 1),
                                format!("more than {MAX_NESTING} in a row"),
                            )
                            .help("`--x` is `x`: remove them in pairs"),
                    );
                    return out;
                }
                i += 1;
                continue;
            }
            b' ' | b'\t' | b'\r' | b'\n' => {
                i += 1;
                continue;
            }
            _ => {}
        }
        minus_run = 0;
        i += 1;
    }
    if let Some(&(open, at)) = stack.last() {
        let (name, close) = if open == b'(' {
            ("`(`", ")")
        } else {
            ("`{`", "}")
        };
        out.push(
            Diagnostic::error(Code::Unclosed, format!("unclosed {name}"))
                .label(Span::new(file, at, at + 1), "opened here")
                .secondary(
                    Span::new(file, text.len(), text.len()),
                    "the file ends here",
                )
                .help(format!("add the missing `{close}`")),
        );
    }
    out
}
