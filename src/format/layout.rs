//! One statement to lines: on one line when it fits, else a vertex list in aligned
//! columns, else broken where a statement may go on (docs/language.md, "Lines").

use super::{INDENT, Line, Segment, WIDTH};
use crate::parse::Rule;
use crate::parse::tokens::{Kind, Token, join, space_between};

/// The lines of a statement at block depth `depth`.
pub(crate) fn statement(stmt: &[Segment], depth: usize) -> Vec<Line> {
    let indent = depth * INDENT;
    let cont = indent + 2 * INDENT;
    if let [seg] = stmt {
        let mut lines = run(&seg.tokens, indent, cont);
        if let Some(Line::Code { comment, .. }) = lines.last_mut() {
            *comment = seg.comment.clone();
        }
        return lines;
    }
    // A comment inside the statement breaks it there; each run keeps one line.
    stmt.iter()
        .enumerate()
        .map(|(i, seg)| Line::Code {
            indent: if i == 0 { indent } else { cont },
            code: join(&seg.tokens),
            comment: seg.comment.clone(),
        })
        .collect()
}

fn code(indent: usize, code: String) -> Line {
    Line::Code {
        indent,
        code,
        comment: None,
    }
}

fn run(tokens: &[Token], indent: usize, cont: usize) -> Vec<Line> {
    let (text, at) = joined_with_offsets(tokens);
    if indent + text.chars().count() <= WIDTH {
        return vec![code(indent, text)];
    }
    if let Some(lines) = vertex_list(tokens, indent) {
        return lines;
    }
    broken(tokens, &text, &at, indent, cont)
}

/// The joined text and each token's (start, end) in it.
fn joined_with_offsets(tokens: &[Token]) -> (String, Vec<(usize, usize)>) {
    let mut s = String::new();
    let mut at = Vec::new();
    for (i, t) in tokens.iter().enumerate() {
        if i > 0 && space_between(&tokens[i - 1], t) {
            s.push(' ');
        }
        let start = s.chars().count();
        s += &t.text;
        at.push((start, s.chars().count()));
    }
    (s, at)
}

/// Greedy: as much on each line as fits, breaking only after a comma or an
/// operator or before a `(` (not a call's), so every break continues the statement.
fn broken(
    tokens: &[Token],
    text: &str,
    at: &[(usize, usize)],
    indent: usize,
    cont: usize,
) -> Vec<Line> {
    let n = tokens.len();
    // Where a break may go, and how good a place it is (lower is better): outside
    // brackets before inside, commas before comparisons before sums before products.
    let mut depth = 0usize;
    let priority: Vec<Option<usize>> = (0..n)
        .map(|i| {
            let t = &tokens[i];
            if t.is_open() {
                depth += 1;
            } else if t.is_close() {
                depth = depth.saturating_sub(1);
            }
            let before_open = tokens.get(i + 1).is_some_and(|u| {
                u.is_open()
                    && !matches!(
                        u.kind,
                        Kind::Literal {
                            owner: Rule::call | Rule::params
                        }
                    )
            });
            let class = match t.kind {
                _ if i + 1 == n => return None,
                _ if t.is_comma() || t.text == "=" => 0,
                Kind::Leaf(Rule::lt | Rule::le | Rule::gt | Rule::ge | Rule::eq | Rule::ne) => 1,
                Kind::Leaf(Rule::add | Rule::sub) => 2,
                _ if before_open => 2,
                Kind::Leaf(Rule::mul | Rule::div) => 3,
                Kind::Leaf(Rule::pow) => 4,
                _ => return None,
            };
            Some(depth * 5 + class)
        })
        .collect();
    let may_break_after: Vec<bool> = priority.iter().map(Option::is_some).collect();
    let chars: Vec<char> = text.chars().collect();
    let slice = |a: usize, b: usize| -> String { chars[at[a].0..at[b - 1].1].iter().collect() };
    let width = |a: usize, b: usize| at[b - 1].1 - at[a].0;
    let mut out = Vec::new();
    let mut start = 0;
    let mut ind = indent;
    while start < n {
        if ind + width(start, n) <= WIDTH {
            out.push(code(ind, slice(start, n)));
            break;
        }
        // The best kind of break that fills at least half the line, else the last.
        let fitting: Vec<usize> = (start + 1..n)
            .filter(|&e| may_break_after[e - 1] && ind + width(start, e) <= WIDTH)
            .collect();
        let mut kinds: Vec<usize> = fitting.iter().filter_map(|&e| priority[e - 1]).collect();
        kinds.sort_unstable();
        kinds.dedup();
        let half = WIDTH.saturating_sub(ind) / 2;
        let fits = kinds
            .iter()
            .find_map(|&k| {
                fitting
                    .iter()
                    .rev()
                    .find(|&&e| priority[e - 1] == Some(k) && width(start, e) >= half)
                    .copied()
            })
            .or_else(|| fitting.last().copied());
        let end = fits
            .or_else(|| (start + 1..n).find(|&e| may_break_after[e - 1]))
            .unwrap_or(n);
        out.push(code(ind, slice(start, end)));
        start = end;
        ind = cont;
    }
    out
}

/// A point's tokens: `(`, the coordinates, `)`, and a unit or comma after it.
struct Cell {
    open: usize,
    comma: usize,
    close: usize,
    end: usize,
}

/// Three or more points in a row (a polygon's vertices): the statement's head on
/// its line, then the points in columns, x and y right-aligned, on lines below.
fn vertex_list(tokens: &[Token], indent: usize) -> Option<Vec<Line>> {
    let point_open =
        |t: &Token| t.is_open() && matches!(t.kind, Kind::Literal { owner: Rule::point });
    let mut cells: Vec<Cell> = Vec::new();
    let mut depth = 0usize;
    let mut i = 0;
    while i < tokens.len() {
        let t = &tokens[i];
        if depth == 0 && point_open(t) {
            let (mut d, mut j, mut comma) = (0usize, i, None);
            while j < tokens.len() {
                if tokens[j].is_open() {
                    d += 1;
                } else if tokens[j].is_close() {
                    d -= 1;
                    if d == 0 {
                        break;
                    }
                } else if d == 1 && tokens[j].is_comma() {
                    comma.get_or_insert(j);
                }
                j += 1;
            }
            let comma = comma?;
            let close = j;
            let mut end = close + 1;
            if tokens
                .get(end)
                .is_some_and(|u| u.kind == Kind::Leaf(Rule::unit))
            {
                end += 1;
            }
            if tokens.get(end).is_some_and(Token::is_comma) {
                end += 1;
            }
            cells.push(Cell {
                open: i,
                comma,
                close,
                end,
            });
            i = end;
            continue;
        }
        if t.is_open() {
            depth += 1;
        } else if t.is_close() {
            depth = depth.saturating_sub(1);
        }
        i += 1;
    }
    // The longest run of adjacent points.
    let mut best = (0, 0);
    let mut a = 0;
    for k in 0..cells.len() {
        if k > 0 && cells[k - 1].end != cells[k].open {
            a = k;
        }
        if k + 1 - a > best.1 - best.0 {
            best = (a, k + 1);
        }
    }
    let run = &cells[best.0..best.1];
    if run.len() < 3 || run[0].open == 0 {
        return None;
    }
    let xs: Vec<String> = run
        .iter()
        .map(|c| join(&tokens[c.open + 1..c.comma]))
        .collect();
    let ys: Vec<String> = run
        .iter()
        .map(|c| join(&tokens[c.comma + 1..c.close]))
        .collect();
    let (xs, ys) = (Column::new(&xs), Column::new(&ys));
    let cells_text: Vec<String> = run
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let (x, x_pad) = xs.cell(k);
            let (y, y_pad) = ys.cell(k);
            let after = join(&tokens[c.close..c.end]);
            // Padding goes outside the numbers: after the comma, after the point.
            format!("({x},{} {y}{after}{}", " ".repeat(x_pad), " ".repeat(y_pad))
        })
        .collect();
    let width = |v: &[String]| v.iter().map(|s| s.chars().count()).max().unwrap_or(0);
    // The last point is not padded: a unit after it (the list's) must not widen all.
    let cw = width(&cells_text[..cells_text.len() - 1]);
    let inner = indent + INDENT;
    let most = ((WIDTH.saturating_sub(inner) + 1) / (cw + 1)).max(1);
    // Rows as even as they can be: 8 points at most 7 a row are two rows of 4.
    let rows = cells_text.len().div_ceil(most);
    let per_line = cells_text.len().div_ceil(rows);
    let mut lines = vec![code(indent, join(&tokens[..run[0].open]))];
    for chunk in cells_text.chunks(per_line) {
        let row: Vec<String> = chunk.iter().map(|c| format!("{c:<cw$}")).collect();
        lines.push(code(inner, row.join(" ").trim_end().to_string()));
    }
    let last_end = run[run.len() - 1].end;
    if last_end < tokens.len() {
        let tail = join(&tokens[last_end..]);
        if let Some(Line::Code { code, .. }) = lines.last_mut() {
            if space_between(&tokens[last_end - 1], &tokens[last_end]) {
                code.push(' ');
            }
            *code += &tail;
        }
    }
    Some(lines)
}

/// One coordinate of every point in a list, aligned: on the decimal point when all
/// are plain numbers, else right-aligned.
struct Column {
    texts: Vec<String>,
    /// Widths of the part before the decimal point and of the point and decimals.
    int_w: usize,
    frac_w: usize,
    decimal: bool,
}

impl Column {
    fn new(texts: &[String]) -> Column {
        let plain = |t: &str| {
            let t = t.strip_prefix('-').unwrap_or(t);
            !t.is_empty()
                && t.chars().all(|c| c.is_ascii_digit() || c == '.')
                && t.matches('.').count() <= 1
        };
        let decimal = texts.iter().all(|t| plain(t));
        let split = |t: &str| -> (usize, usize) {
            match t.find('.') {
                Some(i) if decimal => (i, t.len() - i),
                _ => (t.chars().count(), 0),
            }
        };
        let int_w = texts.iter().map(|t| split(t).0).max().unwrap_or(0);
        let frac_w = texts.iter().map(|t| split(t).1).max().unwrap_or(0);
        Column {
            texts: texts.to_vec(),
            int_w,
            frac_w,
            decimal,
        }
    }

    /// The k-th text padded on the left, and the padding owed on its right.
    fn cell(&self, k: usize) -> (String, usize) {
        let t = &self.texts[k];
        let (int, frac) = match t.find('.') {
            Some(i) if self.decimal => (i, t.len() - i),
            _ => (t.chars().count(), 0),
        };
        let left = " ".repeat(self.int_w - int);
        (format!("{left}{t}"), self.frac_w - frac)
    }
}
