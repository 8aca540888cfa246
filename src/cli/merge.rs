//! `stmc merge OUT PARTS…`: partial reports (or folders of them) into the reports
//! the unsharded run writes. OUT ending in `.json` is one field's report; anything
//! else is a folder, where each field's (volume's) parts, grouped by the name in
//! their file names, merge into `OUT/NAME.report.json`. Every merge is computed
//! before anything is written: one that fails writes nothing.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `NAME` of a file named `NAME.report.part-K-of-N.json`.
fn part_name(file: &Path) -> Option<String> {
    let name = file.file_name()?.to_str()?;
    let (stem, rest) = name.rsplit_once(".report.part-")?;
    let (k, n) = rest.strip_suffix(".json")?.split_once("-of-")?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    (digits(k) && digits(n) && !stem.is_empty()).then(|| stem.to_string())
}

/// The partial reports named: files as given, folders as every
/// `NAME.report.part-K-of-N.json` in them (sorted, not recursive).
fn expand(parts: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    for p in parts {
        if !p.is_dir() {
            out.push(p.clone());
            continue;
        }
        let entries =
            std::fs::read_dir(p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
        let mut found: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|f| f.is_file() && part_name(f).is_some())
            .collect();
        if found.is_empty() {
            return Err(format!(
                "{} holds no partial reports (NAME.report.part-K-of-N.json, written by `stmc test --partition K/N -o DIR`)",
                p.display()
            ));
        }
        found.sort();
        out.extend(found);
    }
    Ok(out)
}

/// The parts grouped by the field or volume their file names give (in order of
/// first appearance); parts named otherwise form one group of their own.
fn group(parts: Vec<PathBuf>) -> Vec<(Option<String>, Vec<PathBuf>)> {
    let mut groups: Vec<(Option<String>, Vec<PathBuf>)> = Vec::new();
    for p in parts {
        let key = part_name(&p);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, list)) => list.push(p),
            None => groups.push((key, vec![p])),
        }
    }
    groups
}

/// The Markdown report's name beside a JSON report's: `.json` replaced by (or
/// `.md` added to) the name.
fn markdown_name(name: &str) -> String {
    match name.strip_suffix(".json") {
        Some(stem) => format!("{stem}.md"),
        None => format!("{name}.md"),
    }
}

pub fn merge(out: &Path, parts: &[PathBuf]) -> ExitCode {
    let fail = |e: String| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    };
    let groups = match expand(parts) {
        Ok(p) => group(p),
        Err(e) => return fail(e),
    };
    let into_file = out.extension().is_some_and(|e| e == "json") && !out.is_dir();
    if into_file && groups.len() > 1 {
        let names: Vec<String> = groups
            .iter()
            .map(|(k, _)| {
                k.clone()
                    .map_or("(unnamed parts)".into(), |k| format!("`{k}`"))
            })
            .collect();
        return fail(format!(
            "the parts are of {} fields or volumes ({}): give a folder to write each one's report into, e.g. `stmc merge out PARTS…`",
            groups.len(),
            names.join(", ")
        ));
    }
    let mut merged = Vec::new();
    for (_, files) in &groups {
        let mut texts = Vec::new();
        for p in files {
            match std::fs::read_to_string(p) {
                Ok(t) => texts.push((p.display().to_string(), t)),
                Err(e) => return fail(format!("cannot read {}: {e}", p.display())),
            }
        }
        match stmc::report::partial::merge(&texts) {
            Ok(m) => merged.push(m),
            Err(e) => return fail(format!("cannot merge: {e}")),
        }
    }
    let mut written = Vec::new();
    for m in &merged {
        let (dir, name) = if into_file {
            let dir = out
                .parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            let Some(name) = out.file_name() else {
                return fail(format!("{} is not a file name", out.display()));
            };
            (dir.to_path_buf(), name.to_string_lossy().into_owned())
        } else {
            (out.to_path_buf(), format!("{}.report.json", m.field))
        };
        if written.contains(&(dir.clone(), name.clone())) {
            return fail(format!(
                "two groups of parts are of `{}`: merge its parts from one place",
                m.field
            ));
        }
        written.push((dir, name));
    }
    for (m, (dir, name)) in merged.iter().zip(&written) {
        let set = [
            (markdown_name(name), m.markdown.clone().into_bytes()),
            (name.clone(), m.json.clone().into_bytes()),
        ];
        if let Err(e) = stmc::build::files::write_set(dir, &set) {
            return fail(format!("cannot write {}: {e}", dir.join(name).display()));
        }
    }
    let (mut passed, mut failed) = (0, 0);
    for m in &merged {
        for (text, ok, detail) in &m.expectations {
            println!(
                "{} {}: {text} ({detail})",
                if *ok { "PASS" } else { "FAIL" },
                m.field
            );
            passed += usize::from(*ok);
            failed += usize::from(!ok);
        }
    }
    println!("{passed} passed, {failed} failed");
    ExitCode::from(u8::from(failed > 0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn part_names_are_read_from_the_file_name() {
        let n = |s: &str| part_name(Path::new(s));
        assert_eq!(
            n("out/maze.report.part-3-of-8.json").as_deref(),
            Some("maze")
        );
        assert_eq!(n("a.b.report.part-10-of-10.json").as_deref(), Some("a.b"));
        assert_eq!(n("maze.report.json"), None);
        assert_eq!(n("maze.report.part-x-of-8.json"), None);
        assert_eq!(n(".report.part-1-of-2.json"), None);
        assert_eq!(n("maze.report.part-1-of-2.json.bak"), None);
    }
}
