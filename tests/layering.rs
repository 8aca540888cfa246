//! The layering rule of ARCHITECTURE.md, enforced: a pipeline stage imports only
//! earlier stages and the shared modules; a shared module imports only shared
//! modules listed before it; the numeric crates never name the compiler.

use std::path::{Path, PathBuf};

/// Shared vocabulary, in the order in which they may import each other.
const SHARED: &[&str] = &[
    "source",
    "units",
    "diagnostic",
    "ir",
    "eval",
    "geometry",
    "projector",
    "png",
];

/// The pipeline, in order. `format` (`stmc fmt`) stands beside it on `parse` alone;
/// `lsp` (`stmc lsp`) comes after it all, as the CLI does.
const STAGES: &[&str] = &[
    "parse", "format", "resolve", "place", "check", "emit", "verify", "report", "build", "lsp",
    "watch",
];

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Rank {
    Shared(usize),
    Stage(usize),
}

fn rank(module: &str) -> Option<Rank> {
    if let Some(i) = SHARED.iter().position(|m| *m == module) {
        return Some(Rank::Shared(i));
    }
    STAGES.iter().position(|m| *m == module).map(Rank::Stage)
}

fn may_import(from: Rank, to: Rank) -> bool {
    match (from, to) {
        (Rank::Shared(a), Rank::Shared(b)) => b <= a,
        (Rank::Shared(_), Rank::Stage(_)) => false,
        (Rank::Stage(_), Rank::Shared(_)) => true,
        (Rank::Stage(a), Rank::Stage(b)) => b <= a,
    }
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Every `crate::NAME` a file's code mentions (comments skipped), with line numbers.
fn crate_paths(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            let after = &rest[i + "crate::".len()..];
            let name: String = after
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            // `use crate::{a, b}` lists several.
            if name.is_empty() && after.starts_with('{') {
                let inner = after[1..].split('}').next().unwrap_or("");
                for part in inner.split(',') {
                    let m = part.trim().split("::").next().unwrap_or("").to_string();
                    if !m.is_empty() {
                        out.push((n + 1, m));
                    }
                }
            } else if !name.is_empty() {
                out.push((n + 1, name));
            }
            rest = after;
        }
    }
    out
}

#[test]
fn imports_point_down_the_pipeline() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut bad = Vec::new();
    let mut unknown = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let module = top.trim_end_matches(".rs");
        // The binary's own modules (`src/main.rs`, `src/cli/`) use the library as
        // `stmc::…`; their `crate::` is the binary.
        if module == "lib" || module == "main" || module == "cli" {
            continue;
        }
        let Some(from) = rank(module) else {
            unknown.push(rel.display().to_string());
            continue;
        };
        let text = std::fs::read_to_string(f).unwrap();
        for (line, target) in crate_paths(&text) {
            if target == module {
                continue;
            }
            match rank(&target) {
                Some(to) if may_import(from, to) => {}
                Some(_) => bad.push(format!(
                    "src/{}:{line}: {module} imports {target}",
                    rel.display()
                )),
                None => unknown.push(format!("src/{}:{line}: crate::{target}", rel.display())),
            }
        }
    }
    assert!(
        unknown.is_empty(),
        "modules missing from the layering table in tests/layering.rs (and ARCHITECTURE.md):\n{}",
        unknown.join("\n")
    );
    assert!(
        bad.is_empty(),
        "imports that point up the pipeline:\n{}",
        bad.join("\n")
    );
}

#[test]
fn numeric_crates_know_nothing_of_the_compiler() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates");
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    assert!(!files.is_empty());
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for word in ["stmc", ".stm", "Diagnostic"] {
            assert!(
                !text.contains(word),
                "{} mentions `{word}`: the numeric crates must not know the compiler",
                f.display()
            );
        }
    }
    for manifest in ["crates/sc/Cargo.toml", "crates/ode/Cargo.toml"] {
        let text =
            std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(manifest)).unwrap();
        assert!(!text.contains("stmc"), "{manifest} depends on the compiler");
    }
}

#[test]
fn the_rule_catches_an_upward_import() {
    // The checker itself must be able to fail.
    let paths = crate_paths(
        "use crate::verify::RobotRun; // crate::emit\nlet x = crate::{place::A, report::B};",
    );
    let names: Vec<&str> = paths.iter().map(|(_, n)| n.as_str()).collect();
    assert_eq!(names, ["verify", "place", "report"]);
    assert!(!may_import(rank("emit").unwrap(), rank("verify").unwrap()));
    assert!(!may_import(
        rank("geometry").unwrap(),
        rank("resolve").unwrap()
    ));
    assert!(may_import(
        rank("verify").unwrap(),
        rank("projector").unwrap()
    ));
}
