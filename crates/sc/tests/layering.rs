//! The crate's modules form layers: each file in `src/` may import (through
//! `super::X` or `crate::X`) only modules listed before it in `LAYERS`. So the
//! imports form a DAG pointing one way, with `map` (the public `ScMap`) on top.

use std::path::Path;

/// The modules of `src/`, from the lowest layer to the highest.
const LAYERS: &[&str] = &[
    // The choice of virtual domain (named by errors).
    "kind",
    "error",
    // Progress reports and limits of the constructor.
    "options",
    // Numeric helpers and geometry.
    "complex",
    "polygon",
    "quadrature",
    "solve",
    // The SC integrand F' of every domain and its quadrature.
    "integrand",
    // Parameter problems.
    "disk",
    "strip",
    // The fast evaluator and the forward map built on it.
    "expansion",
    "forward",
    // The rectangle's parameter problem uses its own strip map's forward map.
    "rectangle",
    "inverse",
    // The public map composes all of the above.
    "map",
];

/// A module reference: line number and module name.
type Reference = (usize, String);

/// Every `super::NAME` and `crate::NAME` in the code of `text` (comments
/// skipped), including each member of `super::{a, b::C}` groups.
fn references(text: &str) -> Vec<Reference> {
    let code: String = text
        .lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n");
    let line_of = |at: usize| code[..at].matches('\n').count() + 1;
    let mut out = Vec::new();
    for prefix in ["super::", "crate::"] {
        let mut from = 0;
        while let Some(i) = code[from..].find(prefix) {
            let at = from + i;
            from = at + prefix.len();
            // `foo_super::` is not a path to the parent.
            let before = code[..at].chars().next_back();
            if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') {
                continue;
            }
            let after = &code[from..];
            if let Some(group) = after.strip_prefix('{') {
                let mut depth = 1;
                let end = group
                    .char_indices()
                    .find(|&(_, c)| {
                        depth += match c {
                            '{' => 1,
                            '}' => -1,
                            _ => 0,
                        };
                        depth == 0
                    })
                    .map_or(group.len(), |(k, _)| k);
                let mut depth = 0;
                let mut part_start = 0;
                let inner = &group[..end];
                let mut parts = Vec::new();
                for (k, c) in inner.char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => depth -= 1,
                        ',' if depth == 0 => {
                            parts.push(&inner[part_start..k]);
                            part_start = k + 1;
                        }
                        _ => {}
                    }
                }
                parts.push(&inner[part_start..]);
                for p in parts {
                    let name = ident(p.trim_start());
                    if !name.is_empty() {
                        out.push((line_of(at), name));
                    }
                }
            } else {
                let name = ident(after);
                if !name.is_empty() {
                    out.push((line_of(at), name));
                }
            }
        }
    }
    out.sort();
    out
}

fn ident(s: &str) -> String {
    s.chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect()
}

/// The violations in module `module` whose source is `text`: references to
/// modules at the same or a higher layer. Names that are not modules (such as
/// `super::*` in a nested test module) are not references between files.
fn violations(module: &str, text: &str) -> Vec<String> {
    let rank = |m: &str| LAYERS.iter().position(|x| *x == m);
    let Some(me) = rank(module) else {
        return vec![format!("{module} is not in LAYERS")];
    };
    references(text)
        .into_iter()
        .filter_map(|(line, target)| {
            let to = rank(&target)?;
            (to >= me && target != module).then(|| {
                format!(
                    "{module}.rs:{line}: {module} imports {target}, which is not below it in LAYERS"
                )
            })
        })
        .collect()
}

/// The modules of `src/` (file stems, without `lib`) with their text.
fn sources() -> Vec<(String, String)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut out: Vec<(String, String)> = std::fs::read_dir(&src)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "rs"))
        .map(|p| {
            let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
            (stem, std::fs::read_to_string(&p).unwrap())
        })
        .filter(|(stem, _)| stem != "lib")
        .collect();
    out.sort();
    assert!(
        !std::fs::read_dir(&src)
            .unwrap()
            .flatten()
            .any(|e| e.path().is_dir()),
        "src/ has subdirectories: extend tests/layering.rs to nested modules"
    );
    out
}

#[test]
fn every_module_has_a_layer() {
    let files: Vec<String> = sources().into_iter().map(|(m, _)| m).collect();
    let mut listed: Vec<String> = LAYERS.iter().map(|s| s.to_string()).collect();
    listed.sort();
    assert_eq!(files, listed, "src/*.rs and LAYERS disagree");
}

#[test]
fn imports_point_down_the_layers() {
    let bad: Vec<String> = sources()
        .iter()
        .flat_map(|(m, text)| violations(m, text))
        .collect();
    assert!(bad.is_empty(), "imports that point up:\n{}", bad.join("\n"));
}

#[test]
fn the_checker_catches_an_upward_import() {
    // Plain, grouped, nested and inline references are all found.
    let text = "use super::integrand::{Integrand, nrm};\n\
                use super::{\n    error::ScError,\n    map::{ScMap, MapKind},\n};\n\
                // use super::inverse::Grid; (a comment, skipped)\n\
                let e = crate::forward::Forward::new(ig);\n\
                fn f() -> super_x::Y {}\n";
    let refs = references(text);
    let names: Vec<(usize, &str)> = refs.iter().map(|(l, n)| (*l, n.as_str())).collect();
    assert_eq!(
        names,
        [(1, "integrand"), (2, "error"), (2, "map"), (7, "forward")]
    );
    // An evaluator that reaches up to the map, as expansion.rs once did.
    let v = violations(
        "expansion",
        "use super::map::ScMap;\nuse super::integrand::Shape;\n",
    );
    assert_eq!(v.len(), 1, "{v:?}");
    assert!(v[0].contains("expansion imports map"), "{v:?}");
    // Sideways (same layer is only itself) and downward imports pass.
    assert!(
        violations(
            "map",
            "use super::expansion::Evaluator;\nuse crate::kind::MapKind;"
        )
        .is_empty()
    );
    // A test module's `use super::*` names no sibling.
    assert!(violations("quadrature", "mod tests { use super::*; }").is_empty());
    // Unknown modules are reported.
    assert_eq!(violations("mystery", "").len(), 1);
}
