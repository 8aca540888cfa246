//! Hover: what a name under the cursor is — a metric, behaviour or `let` (its
//! declaration line, the comments above it, and a metric's laws), or a parameter of
//! the metric or behaviour declared on the cursor's line.

use super::decls::{Decl, Kind, word_at};

/// Markdown for the name at byte `offset` of `text`, given every declaration the
/// document can see (its own and its modules').
pub fn hover(text: &str, offset: usize, decls: &[Decl]) -> Option<String> {
    let (start, word) = word_at(text, offset)?;
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    if let Some(p) = parameter(line, word) {
        return Some(p);
    }
    let main = decls
        .iter()
        .find(|d| d.name == word && d.kind != Kind::Law)?;
    let mut out = format!("```stm\n{}\n```\n", main.text);
    if main.kind == Kind::Metric {
        let laws: Vec<&str> = decls
            .iter()
            .filter(|d| d.kind == Kind::Law && d.name == word)
            .map(|d| d.text.as_str())
            .collect();
        if !laws.is_empty() {
            out += &format!("```stm\n{}\n```\n", laws.join("\n"));
        }
    }
    if !main.doc.is_empty() {
        out += &format!("\n{}\n", main.doc.join("\n"));
    }
    let forms = decls
        .iter()
        .filter(|d| d.kind == main.kind && d.name == word)
        .count();
    let more = if forms > 1 {
        format!(" (and {} more forms)", forms - 1)
    } else {
        String::new()
    };
    out += &format!(
        "\n*{} `{word}`, {}:{}{more}*",
        main.kind.keyword(),
        main.file,
        main.line
    );
    Some(out)
}

/// `A` in `metric grin(A) = …` or `theta` in `behaviour turn theta: angle in lens = …`.
fn parameter(line: &str, word: &str) -> Option<String> {
    if let Some(rest) = line.strip_prefix("metric ") {
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        let params = rest.split_once('(')?.1.split_once(')')?.0;
        let (_, ty) = params
            .split(',')
            .map(|p| {
                p.split_once(':')
                    .map_or((p.trim(), "number"), |(n, t)| (n.trim(), t.trim()))
            })
            .find(|(n, _)| *n == word)?;
        return Some(format!("parameter `{word}`: {ty}, of metric `{name}`"));
    }
    let rest = line.strip_prefix("behaviour ")?;
    let pattern = rest.split('=').next()?;
    let name = pattern.split_whitespace().next()?;
    let mut words = pattern.split_whitespace().peekable();
    while let Some(w) = words.next() {
        if w.strip_suffix(':') == Some(word) {
            let ty = words.next().unwrap_or("?");
            return Some(format!("parameter `{word}`: {ty}, of behaviour `{name}`"));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lsp::decls::declarations;
    use crate::source::Sources;

    fn decls(text: &str) -> Vec<Decl> {
        let mut s = Sources::new();
        s.add("m.stm", None, text.to_string());
        declarations(&s)
    }

    #[test]
    fn metrics_behaviours_and_parameters() {
        let t = "# A bowl.\nmetric bowl(A, w: length) = index 1 + A * r^2\nlaw bowl: converges\nbehaviour sit d: angle in bowl = bowl(1, 1 mm)\n";
        let d = decls(t);
        let at = |s: &str, n: usize| t.match_indices(s).nth(n).unwrap().0 + 1;
        let h = hover(t, at("bowl", 3), &d).unwrap();
        assert_eq!(
            h,
            "```stm\nmetric bowl(A, w: length) = index 1 + A * r^2\n```\n```stm\nlaw bowl: converges\n```\n\nA bowl.\n\n*metric `bowl`, m.stm:2*"
        );
        assert_eq!(
            hover(t, at("A,", 0), &d).unwrap(),
            "parameter `A`: number, of metric `bowl`"
        );
        assert_eq!(
            hover(t, at("w:", 0), &d).unwrap(),
            "parameter `w`: length, of metric `bowl`"
        );
        assert_eq!(
            hover(t, at("d:", 0), &d).unwrap(),
            "parameter `d`: angle, of behaviour `sit`"
        );
        assert!(
            hover(t, at("sit", 0), &d)
                .unwrap()
                .starts_with("```stm\nbehaviour sit d: angle")
        );
        assert_eq!(hover(t, at("index", 0), &d), None);
    }
}
