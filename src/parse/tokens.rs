//! A parsed statement as its tokens, and their one canonical spacing. The formatter
//! lays out files from these tokens; the builder gives statements their canonical
//! text (`expect all arrive within 10 um`) however they were spaced. The rules know
//! token roles (a unary minus, a call's bracket), not statements, so statements
//! added to the grammar are spaced without code for them.

use pest::iterators::Pair;

use super::Rule;

/// One token of a parse: a leaf pair of the tree, a literal of the grammar between
/// them (`(`, `,`, `{`, `x`), or the end of a statement's line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Token {
    pub text: String,
    pub kind: Kind,
    /// Byte offsets into the parsed text.
    pub start: usize,
    pub end: usize,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A leaf pair (a keyword, name, number, unit, operator, quoted path).
    Leaf(Rule),
    /// A literal of the rule `owner` (the innermost pair whose own text holds it).
    Literal { owner: Rule },
    /// A line end that ends a statement (inside a block).
    LineEnd,
}

impl Token {
    fn is_literal(&self, s: &str) -> bool {
        matches!(self.kind, Kind::Literal { .. }) && self.text == s
    }

    fn is_leaf(&self, r: Rule) -> bool {
        self.kind == Kind::Leaf(r)
    }

    /// Whether this is a binary or comparison operator (after which a line may break).
    pub fn is_operator(&self) -> bool {
        matches!(self.kind, Kind::Leaf(r) if is_operator_rule(r)) || self.is_literal("=")
    }

    pub fn is_comma(&self) -> bool {
        self.is_literal(",")
    }

    pub fn is_open(&self) -> bool {
        self.is_literal("(")
    }

    pub fn is_close(&self) -> bool {
        self.is_literal(")")
    }
}

/// The binary and comparison operators' rules (the grammar's `infix`).
pub fn is_operator_rule(rule: Rule) -> bool {
    matches!(
        rule,
        Rule::add
            | Rule::sub
            | Rule::mul
            | Rule::div
            | Rule::pow
            | Rule::lt
            | Rule::le
            | Rule::gt
            | Rule::ge
            | Rule::eq
            | Rule::ne
    )
}

/// The tokens of a pair, in order. `base` is added to every offset.
pub fn tokens(pair: Pair<'_, Rule>, base: usize) -> Vec<Token> {
    let mut out = Vec::new();
    collect(pair, base, &mut out);
    out
}

fn collect(pair: Pair<'_, Rule>, base: usize, out: &mut Vec<Token>) {
    let rule = pair.as_rule();
    let span = pair.as_span();
    let text = pair.as_str();
    // `string` is compound-atomic: its inner pair is the path, not a token.
    let inner: Vec<Pair<'_, Rule>> = if rule == Rule::string {
        Vec::new()
    } else {
        pair.clone().into_inner().collect()
    };
    if inner.is_empty() {
        let t = text.split_whitespace().collect::<Vec<_>>().join(" ");
        if !t.is_empty() {
            let lead = text.len() - text.trim_start().len();
            out.push(Token {
                text: t,
                kind: Kind::Leaf(rule),
                start: base + span.start() + lead,
                end: base + span.start() + text.trim_end().len(),
            });
        }
        return;
    }
    let mut at = span.start();
    for child in inner {
        let s = child.as_span();
        literals(
            &text[at - span.start()..s.start() - span.start()],
            base + at,
            rule,
            out,
        );
        at = s.end();
        collect(child, base, out);
    }
    literals(&text[at - span.start()..], base + at, rule, out);
}

/// The grammar's literals in text between leaves: brackets and punctuation one by
/// one, words whole, other symbols as runs; line ends mark statement ends.
fn literals(gap: &str, base: usize, owner: Rule, out: &mut Vec<Token>) {
    let b = gap.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let start = i;
        if c == b'\n' {
            out.push(Token {
                text: "\n".into(),
                kind: Kind::LineEnd,
                start: base + i,
                end: base + i + 1,
            });
            i += 1;
            continue;
        }
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        if b"(){},:=".contains(&c) {
            i += 1;
        } else if c.is_ascii_alphanumeric() || c == b'_' {
            while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                i += 1;
            }
        } else if c == b'#' {
            // Comments are blanked in the text the grammar reads; be safe anyway.
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
            continue;
        } else {
            while i < b.len()
                && !b[i].is_ascii_whitespace()
                && !b[i].is_ascii_alphanumeric()
                && !b"(){},:=#".contains(&b[i])
            {
                i += 1;
            }
            // Keep whole UTF-8 characters.
            while i < b.len() && !gap.is_char_boundary(i) {
                i += 1;
            }
        }
        out.push(Token {
            text: gap[start..i].to_string(),
            kind: Kind::Literal { owner },
            start: base + start,
            end: base + i,
        });
    }
}

/// Whether one space separates `a` and `b` in the canonical layout.
pub fn space_between(a: &Token, b: &Token) -> bool {
    if a.is_open() || b.is_close() || b.is_comma() || b.is_literal(":") {
        return false;
    }
    // `f(x)`, `metric grin(A)`: a call's or a parameter list's bracket.
    if b.is_open()
        && matches!(
            b.kind,
            Kind::Literal {
                owner: Rule::call | Rule::params
            }
        )
    {
        return false;
    }
    if a.is_leaf(Rule::neg) || a.is_leaf(Rule::pow) || b.is_leaf(Rule::pow) {
        return false;
    }
    true
}

/// Tokens on one line, canonically spaced (line ends are dropped).
pub fn join(tokens: &[Token]) -> String {
    let mut s = String::new();
    let mut prev: Option<&Token> = None;
    for t in tokens.iter().filter(|t| t.kind != Kind::LineEnd) {
        if let Some(p) = prev
            && space_between(p, t)
        {
            s.push(' ');
        }
        s += &t.text;
        prev = Some(t);
    }
    s
}
