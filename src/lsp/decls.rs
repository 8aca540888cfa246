//! What a program and the modules it uses declare, read from their text: top-level
//! items start in the first column of a line (docs/language.md), so a declaration is
//! a line starting with its keyword. Its documentation is the block of `#` comment
//! lines right above it. Hover and completion read these.

use crate::source::{FileId, Sources};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Metric,
    Behaviour,
    Law,
    Let,
}

impl Kind {
    const ALL: [(&'static str, Kind); 4] = [
        ("metric", Kind::Metric),
        ("behaviour", Kind::Behaviour),
        ("law", Kind::Law),
        ("let", Kind::Let),
    ];

    pub fn keyword(self) -> &'static str {
        Kind::ALL
            .iter()
            .find(|(_, k)| *k == self)
            .map_or("", |(w, _)| w)
    }
}

#[derive(Clone, Debug)]
pub struct Decl {
    pub kind: Kind,
    pub name: String,
    /// The file's name as the sources know it, and the 1-based line.
    pub file: String,
    pub line: usize,
    /// The declaration's line, as written.
    pub text: String,
    /// The comment lines right above it, without their `#`.
    pub doc: Vec<String>,
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// Every declaration of every loaded file, in file and line order.
pub fn declarations(sources: &Sources) -> Vec<Decl> {
    let mut out = Vec::new();
    for id in 0..sources.len() {
        let f = sources.get(FileId(id as u32));
        let lines: Vec<&str> = f.text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            for (word, kind) in Kind::ALL {
                let Some(rest) = line.strip_prefix(word) else {
                    continue;
                };
                if !rest.starts_with([' ', '\t']) {
                    continue;
                }
                let name: String = rest
                    .trim_start()
                    .chars()
                    .take_while(|&c| is_ident(c))
                    .collect();
                if name.is_empty() {
                    continue;
                }
                let mut doc = Vec::new();
                for above in lines[..i].iter().rev() {
                    match above.trim_start().strip_prefix('#') {
                        Some(c) => doc.push(c.strip_prefix(' ').unwrap_or(c).to_string()),
                        None => break,
                    }
                }
                doc.reverse();
                out.push(Decl {
                    kind,
                    name,
                    file: f.name.clone(),
                    line: i + 1,
                    text: line.trim_end().to_string(),
                    doc,
                });
            }
        }
    }
    out
}

/// The name under a byte offset (an identifier the offset is in or just after).
pub fn word_at(text: &str, offset: usize) -> Option<(usize, &str)> {
    let offset = crate::source::floor_char_boundary(text, offset.min(text.len()));
    let start = text[..offset]
        .char_indices()
        .rev()
        .take_while(|&(_, c)| is_ident(c))
        .last()
        .map_or(offset, |(i, _)| i);
    let end = text[offset..]
        .char_indices()
        .find(|&(_, c)| !is_ident(c))
        .map_or(text.len(), |(i, _)| offset + i);
    let w = &text[start..end];
    (w.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')).then_some((start, w))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declarations_with_their_comments() {
        let mut s = Sources::new();
        s.add(
            "a.stm",
            None,
            "# Bowl.\n# Deep.\nmetric bowl(A) = index 1 + A * r^2\nlaw bowl: converges\n\nbehaviour sit in bowl = bowl(1)\nlet w = 2\nmetricx no = 1\n".into(),
        );
        let d = declarations(&s);
        let got: Vec<(Kind, &str, usize, usize)> = d
            .iter()
            .map(|d| (d.kind, d.name.as_str(), d.line, d.doc.len()))
            .collect();
        assert_eq!(
            got,
            [
                (Kind::Metric, "bowl", 3, 2),
                (Kind::Law, "bowl", 4, 0),
                (Kind::Behaviour, "sit", 6, 0),
                (Kind::Let, "w", 7, 0)
            ]
        );
        assert_eq!(d[0].doc, ["Bowl.", "Deep."]);
    }

    #[test]
    fn the_word_under_the_cursor() {
        let t = "rally at (1 mm, 0)";
        assert_eq!(word_at(t, 0), Some((0, "rally")));
        assert_eq!(word_at(t, 3), Some((0, "rally")));
        assert_eq!(word_at(t, 5), Some((0, "rally")));
        assert_eq!(word_at(t, 10), None); // `1`: a number, not a name
        assert_eq!(word_at(t, 13), Some((12, "mm")));
    }
}
