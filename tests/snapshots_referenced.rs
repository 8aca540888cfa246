//! Every snapshot in `tests/snapshots/` belongs to a test (a stand-in for
//! `cargo insta test --unreferenced=reject`, which CI machines do not have), and no
//! pending `.snap.new` / `.pending-snap` file is left behind.
//!
//! A snapshot `<testfile>__<testname>.snap` needs `tests/<testfile>.rs` with a
//! `fn <testname>`; a glob snapshot `<testfile>__<testname>@<input>.snap` also needs
//! that function to call `insta::glob!` and its `input_file:` header to name an
//! existing file called `<input>` in the glob's folder.

use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The body of `fn name` in `src`: from its signature to the next item at column 0.
fn function_body<'a>(src: &'a str, name: &str) -> Option<&'a str> {
    let sig = format!("fn {name}(");
    let start = src.find(&sig)?;
    let rest = &src[start..];
    let end = rest[sig.len()..]
        .find("\n}")
        .map_or(rest.len(), |i| sig.len() + i + 2);
    Some(&rest[..end])
}

/// The folder an `insta::glob!` call in `body` searches, relative to the package:
/// `glob!("dir/*.stm", …)` is relative to the test file's folder, and
/// `glob!(concat!(env!("CARGO_MANIFEST_DIR"), "/dir"), "*.stm", …)` to the package.
fn glob_folder(body: &str) -> Option<PathBuf> {
    let call = &body[body.find("insta::glob!(")? + "insta::glob!(".len()..];
    let call = call.trim_start();
    if let Some(after) = call.strip_prefix("concat!(env!(\"CARGO_MANIFEST_DIR\"),") {
        let lit = after.trim_start().strip_prefix('"')?;
        let dir = &lit[..lit.find('"')?];
        return Some(PathBuf::from(dir.trim_start_matches('/')));
    }
    let lit = call.strip_prefix('"')?;
    let pattern = &lit[..lit.find('"')?];
    let dir = Path::new(pattern).parent()?;
    Some(Path::new("tests").join(dir))
}

/// The `input_file:` header of a snapshot.
fn input_file(snap: &str) -> Option<&str> {
    let header = snap.strip_prefix("---\n")?;
    let header = &header[..header.find("\n---")?];
    header
        .lines()
        .find_map(|l| l.strip_prefix("input_file: "))
        .map(str::trim)
}

/// Why a snapshot belongs to no test, or `None` if it is referenced.
fn unreferenced(name: &str, snap: &str) -> Option<String> {
    let stem = name.strip_suffix(".snap")?;
    let (test, input) = match stem.split_once('@') {
        Some((t, i)) => (t, Some(i)),
        None => (stem, None),
    };
    let Some((file, func)) = test.split_once("__") else {
        return Some("name is not <testfile>__<testname>".into());
    };
    let path = Path::new(ROOT).join("tests").join(format!("{file}.rs"));
    let Ok(src) = std::fs::read_to_string(&path) else {
        return Some(format!("no tests/{file}.rs"));
    };
    let Some(body) = function_body(&src, func) else {
        return Some(format!("tests/{file}.rs has no `fn {func}`"));
    };
    // A plain snapshot needs only its test function.
    let input = input?;
    let Some(folder) = glob_folder(body) else {
        return Some(format!(
            "`fn {func}` in tests/{file}.rs has no insta::glob!"
        ));
    };
    let Some(header) = input_file(snap) else {
        return Some("no input_file: header".into());
    };
    let want = folder.join(input);
    if Path::new(header) != want {
        return Some(format!(
            "input_file {header} is not {} (the glob's folder)",
            want.display()
        ));
    }
    if !Path::new(ROOT).join(&want).is_file() {
        return Some(format!("glob input {} does not exist", want.display()));
    }
    None
}

#[test]
fn every_snapshot_belongs_to_a_test() {
    let dir = Path::new(ROOT).join("tests/snapshots");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut bad = Vec::new();
    let mut checked = 0;
    for name in &names {
        if name.ends_with(".snap.new") || name.ends_with(".pending-snap") {
            bad.push(format!(
                "{name}: pending snapshot (review it with cargo insta)"
            ));
            continue;
        }
        if !name.ends_with(".snap") {
            bad.push(format!("{name}: not a snapshot"));
            continue;
        }
        let snap = std::fs::read_to_string(dir.join(name)).unwrap();
        checked += 1;
        if let Some(why) = unreferenced(name, &snap) {
            bad.push(format!("{name}: {why}"));
        }
    }
    assert!(
        bad.is_empty(),
        "unreferenced snapshots:\n{}",
        bad.join("\n")
    );
    // Sanity: the snapshots of the three snapshot suites are all here.
    assert!(checked >= 80, "only {checked} snapshots found");
}

#[test]
fn the_checker_rejects_what_it_must() {
    let header = |input: &str| {
        format!("---\nsource: tests/fields.rs\nexpression: x\ninput_file: {input}\n---\nbody\n")
    };
    // A test that exists, with its glob input.
    let ok = header("tests/build_ui/rim_not_one.stm");
    assert_eq!(
        unreferenced(
            "fields__build_failures_have_diagnostics@rim_not_one.stm.snap",
            &ok
        ),
        None
    );
    let ex = header("examples/maze.stm");
    assert_eq!(
        unreferenced("fields__example_images_are_snapshots@maze.stm.snap", &ex),
        None
    );
    // No such test function (the orphans this test was written for).
    assert!(
        unreferenced(
            "fields__adjacency_failures_have_diagnostics@rim_not_one.stm.snap",
            &ok
        )
        .unwrap()
        .contains("no `fn adjacency_failures_have_diagnostics`")
    );
    // No such test file.
    assert!(
        unreferenced("nofile__x.snap", "")
            .unwrap()
            .contains("no tests/nofile.rs")
    );
    // The input is gone, or lies outside the glob's folder.
    let gone = header("tests/build_ui/deleted.stm");
    assert!(
        unreferenced(
            "fields__build_failures_have_diagnostics@deleted.stm.snap",
            &gone
        )
        .unwrap()
        .contains("does not exist")
    );
    let elsewhere = header("tests/ui/zero_pixel.stm");
    assert!(
        unreferenced(
            "fields__build_failures_have_diagnostics@zero_pixel.stm.snap",
            &elsewhere
        )
        .unwrap()
        .contains("glob's folder")
    );
    // A glob snapshot of a test that does not glob.
    assert!(
        unreferenced(
            "fields__joined_lenses_of_turn180_meet_seamlessly@turn180.stm.snap",
            &ex
        )
        .unwrap()
        .contains("no insta::glob!")
    );
    assert!(unreferenced("noseparator.snap", "").is_some());
}
