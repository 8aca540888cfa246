//! The built binary as users run it: exit codes, stderr, quiet stdout.

use std::process::Command;

fn stmc(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_stmc"))
        .args(args)
        .env_remove("STM_PATH")
        .env("NO_COLOR", "1")
        .output()
        .expect("run stmc");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn clean_check_is_silent_and_succeeds() {
    let (code, out, err) = stmc(&["check", "examples/rally.stm", "examples/maze.stm"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.is_empty(), "stdout should be empty: {out}");
    assert!(err.is_empty(), "stderr should be empty: {err}");
}

#[test]
fn verbose_check_reports_on_stdout() {
    let (code, out, _) = stmc(&["check", "-v", "examples/turn180.stm"]);
    assert_eq!(code, 0);
    assert_eq!(out.trim(), "ok: examples/turn180.stm (1 field)");
}

#[test]
fn program_errors_exit_1_with_diagnostics_on_stderr() {
    let (code, out, err) = stmc(&["check", "tests/ui/unknown_behaviour.stm"]);
    assert_eq!(code, 1);
    assert!(out.is_empty());
    assert!(err.contains("unknown behaviour `ralley`"), "{err}");
    assert!(err.contains("did you mean `rally`?"), "{err}");
    assert!(err.contains("tests/ui/unknown_behaviour.stm:3:3"), "{err}");
    assert!(err.contains("has 1 error"), "{err}");
}

#[test]
fn missing_file_is_an_io_error_exit_2() {
    let (code, _, err) = stmc(&["check", "no/such/file.stm"]);
    assert_eq!(code, 2);
    assert!(err.contains("cannot read no/such/file.stm"), "{err}");
}

#[test]
fn worst_status_wins_over_several_files() {
    let (code, _, _) = stmc(&[
        "check",
        "examples/rally.stm",
        "tests/ui/zero_pixel.stm",
        "nope.stm",
    ]);
    assert_eq!(code, 2);
    let (code, _, _) = stmc(&["check", "examples/rally.stm", "tests/ui/zero_pixel.stm"]);
    assert_eq!(code, 1);
}

#[test]
fn usage_errors_exit_2() {
    let (code, _, err) = stmc(&["chekc", "examples/rally.stm"]);
    assert_eq!(code, 2);
    assert!(err.contains("unrecognized subcommand"), "{err}");
    let (code, _, _) = stmc(&["check"]);
    assert_eq!(code, 2);
}

#[test]
fn help_and_version() {
    let (code, out, _) = stmc(&["--help"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("Examples:") && out.contains("stmc check examples/rally.stm"),
        "{out}"
    );
    let (code, out, _) = stmc(&["--version"]);
    assert_eq!(code, 0);
    assert!(out.starts_with("stmc "), "{out}");
}

#[test]
fn stm_path_is_searched_for_modules() {
    let dir = std::env::temp_dir().join(format!("stmc-cli-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("mods")).unwrap();
    std::fs::write(dir.join("mods/mine.stm"), "metric flat = index 1\n").unwrap();
    std::fs::write(
        dir.join("prog.stm"),
        "use mine\nfield f {\n  flat at (0, 0)\n}\n",
    )
    .unwrap();
    let prog = dir.join("prog.stm");
    let (code, _, err) = stmc(&["check", prog.to_str().unwrap()]);
    assert_eq!(code, 1, "without STM_PATH the module is missing: {err}");
    let out = Command::new(env!("CARGO_BIN_EXE_stmc"))
        .args(["check", prog.to_str().unwrap()])
        .env("STM_PATH", dir.join("mods"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn build_writes_every_output_and_summarises_on_stdout() {
    let dir = std::env::temp_dir().join(format!("stmc-build-{}", std::process::id()));
    let (code, out, err) = stmc(&["build", "-o", dir.to_str().unwrap(), "examples/turn180.stm"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("turn180: 1280 x 800 px"), "{out}");
    assert!(out.contains("1/1 expectations hold"), "{out}");
    for ext in ["png", "16.png", "report.json", "report.md", "paths.png"] {
        assert!(
            dir.join(format!("turn180.{ext}")).is_file(),
            "missing turn180.{ext}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn build_with_an_adjacency_error_exits_1_before_writing() {
    let dir = std::env::temp_dir().join(format!("stmc-build-fail-{}", std::process::id()));
    let (code, _, err) = stmc(&[
        "build",
        "-o",
        dir.to_str().unwrap(),
        "tests/build_ui/rim_not_one.stm",
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("does not meet the background"), "{err}");
    assert!(!dir.exists(), "nothing is written, not even the folder");
}

/// Files in `dir` whose names look like `write_atomic`'s temporaries (`.NAME.tmpPID`).
fn temporaries(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && n.contains(".tmp"))
        .collect()
}

#[test]
fn a_write_that_fails_late_leaves_whole_files_and_no_temporaries() {
    // The last output written is NAME.paths.png (`Built::paths`). Make it a folder,
    // so that its final rename fails after the other four files were written.
    let dir = std::env::temp_dir().join(format!("stmc-atomic-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let out = dir.to_str().unwrap();
    let (code, _, err) = stmc(&["build", "-o", out, "examples/turn90.stm"]);
    assert_eq!(code, 0, "{err}");
    let names = ["png", "16.png", "report.json", "report.md"];
    let good: Vec<Vec<u8>> = names
        .iter()
        .map(|ext| std::fs::read(dir.join(format!("turn90.{ext}"))).unwrap())
        .collect();
    let paths = dir.join("turn90.paths.png");
    std::fs::remove_file(&paths).unwrap();
    std::fs::create_dir(&paths).unwrap();
    std::fs::write(paths.join("keep"), b"not an image").unwrap();

    let (code, stdout, err) = stmc(&["build", "-o", out, "examples/turn90.stm"]);
    assert_eq!(code, 2, "an I/O error exits 2: {stdout}{err}");
    assert!(
        err.contains("cannot write the outputs of `turn90`") && err.contains(out),
        "{err}"
    );
    assert!(
        err.to_lowercase().contains("is a directory"),
        "stderr names the problem: {err}"
    );
    assert_eq!(
        temporaries(&dir),
        Vec::<String>::new(),
        "temporary files left"
    );
    // Every file written is whole: byte-identical to the good build's.
    for (ext, bytes) in names.iter().zip(&good) {
        let now = std::fs::read(dir.join(format!("turn90.{ext}"))).unwrap();
        assert!(now == *bytes, "turn90.{ext} differs from the good build's");
    }
    // The folder in the way is untouched.
    assert!(paths.is_dir());
    assert_eq!(std::fs::read(paths.join("keep")).unwrap(), b"not an image");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn test_command_prints_each_expectation_and_a_total() {
    let (code, out, err) = stmc(&["test", "examples/turn90.stm", "examples/turn180.stm"]);
    assert_eq!(code, 0, "{out}{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 3, "{out}");
    assert!(
        lines[0].starts_with(
            "PASS examples/turn90.stm: turn90: expect all turned -90 deg within 1 deg"
        ),
        "{out}"
    );
    assert_eq!(lines[2], "2 passed, 0 failed");
}

#[test]
fn test_command_fails_on_a_false_expectation() {
    let dir = std::env::temp_dir().join(format!("stmc-test-fail-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let prog = dir.join("wrong.stm");
    let src = std::fs::read_to_string("examples/turn90.stm")
        .unwrap()
        .replace("turned -90 deg", "turned 90 deg");
    std::fs::write(&prog, src).unwrap();
    let (code, out, _) = stmc(&["test", dir.to_str().unwrap()]);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("FAIL") && out.ends_with("0 passed, 1 failed\n"),
        "{out}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn emit_map_writes_virtual_coordinates_per_pixel() {
    let dir = std::env::temp_dir().join(format!("stmc-map-{}", std::process::id()));
    let (code, _, err) = stmc(&[
        "build",
        "--emit",
        "map",
        "-o",
        dir.to_str().unwrap(),
        "examples/sorter.stm",
    ]);
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(dir.join("sorter.junction.map.f32")).expect("map file");
    assert_eq!(bytes.len(), 300 * 260 * 2 * 4);
    let f: Vec<f32> = bytes
        .chunks(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    // Exactly the pixels whose centres lie inside the junction's polygon have
    // coordinates (the frame, 1.5 x 1.3 mm of 5 um pixels, is centred on the origin;
    // no pixel centre lies on an edge), and the junction maps into the unit disk.
    let polygon = [
        (-0.3, -1.0),
        (0.3, -1.0),
        (0.3, 0.0),
        (0.9, 0.0),
        (0.9, 0.6),
        (-0.9, 0.6),
        (-0.9, 0.0),
        (-0.3, 0.0),
    ];
    let in_polygon = |x: f64, y: f64| {
        let mut inside = false;
        for k in 0..polygon.len() {
            let ((x0, y0), (x1, y1)) = (polygon[k], polygon[(k + 1) % polygon.len()]);
            if (y0 > y) != (y1 > y) && x < x0 + (y - y0) * (x1 - x0) / (y1 - y0) {
                inside = !inside;
            }
        }
        inside
    };
    let mut count = 0;
    for (k, w) in f.chunks(2).enumerate() {
        let (i, j) = (k % 300, k / 300);
        let x = (-750.0 + (i as f64 + 0.5) * 5.0) / 1000.0;
        let y = (650.0 - (j as f64 + 0.5) * 5.0) / 1000.0;
        let mapped = !w[0].is_nan();
        assert_eq!(
            mapped,
            in_polygon(x, y),
            "pixel ({i}, {j}) at ({x}, {y}) mm"
        );
        assert_eq!(w[0].is_nan(), w[1].is_nan());
        if mapped {
            count += 1;
            assert!(
                w[0] * w[0] + w[1] * w[1] < 1.0 + 1e-6,
                "({}, {})",
                w[0],
                w[1]
            );
        }
    }
    // stem 0.6 x 0.65 mm + bar 1.5 x 0.6 mm, in 25 um^2 pixels
    assert_eq!(count, 120 * 130 + 300 * 120);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn check_places_and_checks_each_field() {
    // A lens whose rim does not meet the background: found by `check`, not only `build`.
    let (code, out, err) = stmc(&["check", "tests/build_ui/rim_not_one.stm"]);
    assert_eq!(code, 1, "{err}");
    assert!(out.is_empty(), "{out}");
    assert!(err.contains("stm::adjacency::background"), "{err}");
    assert!(
        err.contains("lens `p` does not meet the background at its rim"),
        "{err}"
    );
    assert!(err.contains("field `f` has 1 error"), "{err}");
    // Every program that `build` refuses after placing, `check` refuses too.
    let mut bad: Vec<_> = std::fs::read_dir("tests/build_ui")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "stm"))
        .collect();
    bad.sort();
    assert!(!bad.is_empty());
    for p in &bad {
        let (code, _, err) = stmc(&["check", p.to_str().unwrap()]);
        assert_eq!(code, 1, "{}: {err}", p.display());
        assert!(err.contains("error"), "{}: {err}", p.display());
    }
}

#[test]
fn every_example_checks_clean() {
    let mut examples: Vec<String> = std::fs::read_dir("examples")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "stm"))
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    examples.sort();
    assert!(!examples.is_empty());
    let mut args = vec!["check", "-v"];
    args.extend(examples.iter().map(String::as_str));
    let (code, out, err) = stmc(&args);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "stderr should be empty: {err}");
    assert_eq!(out.lines().count(), examples.len(), "{out}");
    assert!(out.lines().all(|l| l.starts_with("ok: ")), "{out}");
}
