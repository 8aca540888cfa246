//! `stmc fmt`: the examples and the library are in the canonical layout; ugly
//! layouts of them format back to it exactly and build to the same reports, byte
//! for byte; formatting is idempotent; `--check` exits 1 with a diff.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use stmc::format::{FormatError, format};
use stmc::parse::tokens::{Kind, Token};
use stmc::source::FileId;

fn fmt(text: &str) -> String {
    match format(FileId(0), text) {
        Ok(s) => s,
        Err(FormatError::Syntax(d)) => panic!("syntax errors: {d:?}"),
        Err(FormatError::Internal(why)) => panic!("{why}"),
    }
}

fn stm_files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(dir))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "stm"))
        .collect();
    v.sort();
    v
}

fn is(t: &Token, s: &str) -> bool {
    matches!(t.kind, Kind::Literal { .. }) && t.text == s
}

/// The same program laid out badly: spaces removed where that is safe, doubled
/// elsewhere, tabs, lines broken after commas and operators and before points,
/// blank lines tripled, comments and lines re-indented. Deterministic.
fn uglify(text: &str) -> String {
    let tokens = stmc::parse::file_tokens(text).expect("parses");
    if tokens.is_empty() {
        return text.replace('\n', "\n\n");
    }
    let mut out = text[..tokens[0].start].to_string();
    for (i, pair) in tokens.windows(2).enumerate() {
        let (a, b) = (&pair[0], &pair[1]);
        out += &text[a.start..a.end];
        let gap = &text[a.end..b.start];
        if gap.contains('\n') || gap.contains('#') {
            let g = gap.replace("\n\n", "\n\n\n");
            out += &g.replace("\n  ", &format!("\n{}", " ".repeat(1 + i % 5)));
            continue;
        }
        if a.kind == Kind::LineEnd {
            out += &" ".repeat(1 + i % 5);
            continue;
        }
        if b.kind == Kind::LineEnd {
            out += &" ".repeat(i % 3);
            continue;
        }
        let safe_glue = ["(", ",", ":", ")"].iter().any(|s| is(a, s))
            || [")", ",", ":"].iter().any(|s| is(b, s));
        let before_open = b.is_open()
            && !matches!(
                b.kind,
                Kind::Literal {
                    owner: stmc::parse::Rule::call | stmc::parse::Rule::params
                }
            );
        // A call's name and its bracket are one token to the grammar.
        let call_open = b.is_open()
            && matches!(
                b.kind,
                Kind::Literal {
                    owner: stmc::parse::Rule::call
                }
            );
        out += if call_open {
            ""
        } else if (a.is_comma() || a.is_operator()) && i % 3 == 0 {
            " \n      "
        } else if (before_open || is(b, "{")) && i % 4 == 1 {
            "\n        "
        } else if safe_glue && !b.is_open() && i % 2 == 0 {
            ""
        } else {
            ["  ", "\t", "   ", " "][i % 4]
        };
    }
    let last = tokens.last().expect("a token");
    out += &text[last.start..];
    out
}

/// Every field's JSON report.
fn reports(src: &str, path: &std::path::Path) -> Vec<String> {
    let p = common::compile_as(src, path);
    p.fields
        .iter()
        .map(|f| {
            stmc::build::build_field(&p, f, &|| {})
                .unwrap_or_else(|_| panic!("field {} builds", f.name))
                .report
                .to_json()
        })
        .collect()
}

#[test]
fn examples_and_library_are_formatted() {
    for path in stm_files("examples").into_iter().chain(stm_files("lib")) {
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(
            fmt(&text),
            text,
            "{} is not formatted: run `stmc fmt`",
            path.display()
        );
    }
}

#[test]
fn ugly_examples_format_back_and_build_the_same() {
    for path in stm_files("examples") {
        let text = std::fs::read_to_string(&path).unwrap();
        let ugly = uglify(&text);
        assert_ne!(
            ugly,
            text,
            "{}: the uglifier changed nothing",
            path.display()
        );
        assert_eq!(
            fmt(&ugly),
            text,
            "{}: an ugly layout does not format back:\n{ugly}",
            path.display()
        );
        // The ugly program means what the formatted one does.
        assert_eq!(
            reports(&ugly, &path),
            reports(&text, &path),
            "{}",
            path.display()
        );
    }
}

#[test]
fn the_library_formats_back_from_an_ugly_layout() {
    for path in stm_files("lib") {
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(fmt(&uglify(&text)), text, "{}", path.display());
    }
}

#[test]
fn formatting_is_idempotent_on_every_program_that_parses() {
    let mut n = 0;
    for dir in ["examples", "lib", "tests/ui", "tests/build_ui"] {
        for path in stm_files(dir) {
            let Ok(text) = std::fs::read_to_string(&path) else {
                continue;
            };
            let Ok(once) = format(FileId(0), &text) else {
                continue;
            };
            assert_eq!(fmt(&once), once, "{}", path.display());
            assert_eq!(fmt(&uglify(&text)), once, "{}", path.display());
            n += 1;
        }
    }
    assert!(n > 60, "only {n} programs formatted");
}

#[test]
fn check_exits_1_with_a_diff_and_fmt_rewrites() {
    let dir = std::env::temp_dir().join(format!("stmc-fmt-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a.stm");
    std::fs::write(&file, "use   lenses\nfield f {\n frame 10 x 10 px\n}\n").unwrap();
    let stmc = env!("CARGO_BIN_EXE_stmc");
    let out = Command::new(stmc)
        .args(["fmt", "--check"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let diff = String::from_utf8_lossy(&out.stdout);
    assert!(diff.contains("-use   lenses\n+use lenses\n"), "{diff}");
    assert!(
        diff.contains("- frame 10 x 10 px\n+  frame 10 x 10 px\n"),
        "{diff}"
    );
    let out = Command::new(stmc).arg("fmt").arg(&file).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(
        std::fs::read_to_string(&file).unwrap(),
        "use lenses\nfield f {\n  frame 10 x 10 px\n}\n"
    );
    let out = Command::new(stmc)
        .args(["fmt", "--check"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(out.stdout.is_empty());
    // A file that does not parse is left alone, with its diagnostics.
    std::fs::write(&file, "field f {\n  frame 10 x\n}\n").unwrap();
    let out = Command::new(stmc).arg("fmt").arg(&file).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("stm::syntax"));
    assert_eq!(
        std::fs::read_to_string(&file).unwrap(),
        "field f {\n  frame 10 x\n}\n"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Odd programs near the examples (a line dropped, two lines joined, a line's
/// tokens doubled): formatting never panics, and what it formats is a fixed point
/// with the same tokens (checked inside `format`).
#[test]
fn formatting_never_panics_on_programs_near_the_examples() {
    let mut formatted = 0;
    for path in stm_files("examples").into_iter().chain(stm_files("lib")) {
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<String> = text.lines().map(str::to_string).collect();
        for k in 0..lines.len() {
            let mut variants = Vec::new();
            let mut dropped = lines.clone();
            dropped.remove(k);
            variants.push(dropped.join("\n"));
            if k + 1 < lines.len() {
                let mut joined = lines.clone();
                let next = joined.remove(k + 1);
                joined[k] = format!("{} {next}", lines[k]);
                variants.push(joined.join("\n"));
            }
            let mut doubled = lines.clone();
            doubled[k] = format!("{0} {0}", lines[k].trim());
            variants.push(doubled.join("\n"));
            for v in variants {
                match format(FileId(0), &v) {
                    Ok(out) => {
                        assert_eq!(fmt(&out), out, "{}: line {k}", path.display());
                        formatted += 1;
                    }
                    Err(FormatError::Syntax(_)) => {}
                    Err(FormatError::Internal(why)) => {
                        panic!("{}: line {k}: {why}\n{v}", path.display())
                    }
                }
            }
        }
    }
    assert!(formatted > 100, "only {formatted} variants parsed");
}
