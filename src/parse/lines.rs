//! Where statements end. A statement ends at the end of its line, unless
//!
//! 1. the line ends inside parentheses `( … )`,
//! 2. the line's last token is a comma or an operator (`+ - * / ^ < > <= >= == != =`), or
//! 3. the next line that is not blank or a comment starts with `(` or `{` (so a
//!    `boundary polygon`'s vertices can fill the lines below it, and a block's `{`
//!    may stand on its own line).
//!
//! A line that starts in its first column with an item keyword (`use`, `let`,
//! `metric`, `law`, `behaviour`, `field`) always starts a new item, so a bracket
//! left open stops at the next item instead of swallowing the rest of the file.
//!
//! The grammar reads statements as lines: this pass decides which line ends are
//! continuations and gives the parser a copy of the text in which those are spaces
//! and comments are blanked (so a comment never swallows the joined line). The copy
//! has the same length, so every byte offset, and so every span, stays valid.

/// Byte offsets of the line ends that do not end a statement.
pub fn continuations(text: &str) -> Vec<usize> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut depth = 0usize;
    let mut last: Option<u8> = None;
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' && b[i] != b'\n' {
                    i += 1;
                }
                if i < b.len() && b[i] == b'"' {
                    i += 1;
                }
                last = Some(b'"');
                continue;
            }
            b'\n' => {
                let next = next_significant(b, i + 1);
                let joins = !starts_item(&text[i + 1..])
                    && (depth > 0
                        || last.is_some_and(continues_after)
                        || next.is_some_and(|c| c == b'(' || c == b'{'));
                if joins {
                    out.push(i);
                } else {
                    // Brackets left open end with their statement.
                    depth = 0;
                }
            }
            b' ' | b'\t' | b'\r' => {}
            c => {
                match c {
                    b'(' => depth += 1,
                    b')' => depth = depth.saturating_sub(1),
                    // Parentheses never hold a block: a brace means one was left open.
                    b'{' | b'}' => depth = 0,
                    _ => {}
                }
                last = Some(c);
            }
        }
        i += 1;
    }
    out
}

/// Whether a line starts with an item keyword in its first column.
fn starts_item(line: &str) -> bool {
    super::ITEM_KEYWORDS.iter().any(|kw| {
        line.strip_prefix(kw).is_some_and(|after| {
            !after.starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_')
        })
    })
}

/// A line whose last character is this continues (a comma or an operator).
fn continues_after(c: u8) -> bool {
    matches!(
        c,
        b',' | b'+' | b'-' | b'*' | b'/' | b'^' | b'<' | b'>' | b'='
    )
}

/// The first character at or after `i` that is not whitespace or in a comment.
fn next_significant(b: &[u8], mut i: usize) -> Option<u8> {
    while i < b.len() {
        match b[i] {
            b' ' | b'\t' | b'\r' | b'\n' => i += 1,
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            c => return Some(c),
        }
    }
    None
}

/// The text the grammar reads: comments blanked, continuation line ends as spaces.
pub fn joined(text: &str) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for (s, e) in comments(text) {
        bytes[s..e].fill(b' ');
    }
    for i in continuations(text) {
        bytes[i] = b' ';
    }
    // Only whole comments (from `#` to the line end) and single newlines became
    // spaces, so the bytes are still UTF-8.
    String::from_utf8(bytes).unwrap_or_else(|_| text.to_string())
}

/// Every comment, as byte ranges `#…` up to (not including) the line end.
pub fn comments(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'#' => {
                let start = i;
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
                out.push((start, i));
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' && b[i] != b'\n' {
                    i += 1;
                }
                i += 1;
            }
            _ => i += 1,
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(t: &str) -> Vec<String> {
        joined(t)
            .lines()
            .map(|l| l.split_whitespace().collect::<Vec<_>>().join(" "))
            .collect()
    }

    #[test]
    fn a_statement_ends_with_its_line() {
        assert_eq!(
            lines("a radius\nrally at (1, 0)"),
            ["a radius", "rally at (1, 0)"]
        );
    }

    #[test]
    fn brackets_commas_and_operators_continue() {
        assert_eq!(lines("f(1\n, 2)"), ["f(1 , 2)"]);
        assert_eq!(
            lines("robot width 1 um,\nspeed 2 um/s"),
            ["robot width 1 um, speed 2 um/s"]
        );
        assert_eq!(lines("let x = 1 +  # why\n\n  2"), ["let x = 1 + 2"]);
        assert_eq!(lines("let x =\n 2"), ["let x = 2"]);
    }

    #[test]
    fn a_line_starting_with_a_bracket_continues_the_one_before() {
        assert_eq!(
            lines("boundary polygon\n  (0, 0) (1, 0)\n  (1, 1) mm\nmap to disk"),
            ["boundary polygon (0, 0) (1, 0) (1, 1) mm", "map to disk"]
        );
        assert_eq!(lines("field f\n{\n}"), ["field f {", "}"]);
        assert_eq!(
            lines("let a = (1 +\nlet b = 2"),
            ["let a = (1 +", "let b = 2"]
        );
    }

    #[test]
    fn comments_and_strings_are_not_code() {
        assert_eq!(lines("a # x,\nb"), ["a", "b"]);
        assert_eq!(lines("use \"a#(.stm\"\nb"), ["use \"a#(.stm\"", "b"]);
        assert_eq!(comments("a # x\nuse \"#\" # y"), [(2, 5), (14, 17)]);
    }
}
