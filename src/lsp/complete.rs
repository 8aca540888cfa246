//! Completion: the language's keywords (read from the grammar itself, so they cannot
//! drift from the parser) and the metrics, behaviours and `let`s the document sees.

use serde_json::{Value, json};

use super::decls::{Decl, Kind};

const GRAMMAR: &str = include_str!("../../grammar/stm.pest");

/// The words of the grammar's keyword rules (`kw_…` and `…_key`), sorted.
pub fn keywords() -> Vec<&'static str> {
    let mut out: Vec<&str> = GRAMMAR
        .lines()
        .filter(|l| {
            l.split_once('=')
                .is_some_and(|(n, _)| n.trim().starts_with("kw_") || n.trim().ends_with("_key"))
        })
        .flat_map(|l| l.split('"').skip(1).step_by(2))
        .filter(|w| w.len() > 1 && w.chars().all(|c| c.is_ascii_lowercase() || c == ' '))
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Completion items (LSP `CompletionItem`s): keywords, then declared names.
pub fn items(decls: &[Decl]) -> Vec<Value> {
    // CompletionItemKind: Function 3, Variable 6, Keyword 14.
    let mut out: Vec<Value> = keywords()
        .into_iter()
        .map(|k| json!({ "label": k, "kind": 14 }))
        .collect();
    let mut seen = std::collections::BTreeSet::new();
    for d in decls {
        let kind = match d.kind {
            Kind::Metric | Kind::Behaviour => 3,
            Kind::Let => 6,
            Kind::Law => continue,
        };
        if seen.insert((d.kind.keyword(), d.name.clone())) {
            out.push(json!({ "label": d.name, "kind": kind, "detail": d.text }));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grammar_s_keywords() {
        let k = keywords();
        for w in [
            "field",
            "region",
            "verify",
            "expect",
            "law",
            "metric",
            "use",
            "through",
            "across",
            "speed",
            "min turn radius",
            "turn bias",
            // Time (docs/language.md, "Time").
            "phase",
            "cycle",
            "fade",
            "frames",
            "per",
            "visit",
            "then",
            "collision",
        ] {
            assert!(k.contains(&w), "{w} missing from {k:?}");
        }
        assert!(k.len() > 50, "{k:?}");
    }
}
