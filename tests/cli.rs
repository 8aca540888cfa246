//! The built binary as users run it: exit codes, stderr, quiet stdout.

mod common;

use std::process::Command;

use common::{scratch, stmc};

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
    let out = common::stmc_command()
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
fn build_into_a_file_refuses_before_building() {
    let file = std::env::temp_dir().join(format!("stmc-not-a-folder-{}", std::process::id()));
    std::fs::write(&file, "x").unwrap();
    for out in [file.clone(), file.join("sub")] {
        let (code, stdout, err) =
            stmc(&["build", "-o", out.to_str().unwrap(), "examples/rally.stm"]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains("is a file, not a folder"), "{err}");
        // Nothing built, so no summary line claims outputs.
        assert!(stdout.is_empty(), "{stdout}");
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
    std::fs::remove_file(&file).ok();
    // A write that fails after building (a folder in the way of the report): the
    // summary line says nothing was written rather than naming the image.
    let dir = std::env::temp_dir().join(format!("stmc-in-the-way-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("rally.report.md")).unwrap();
    let (code, stdout, err) = stmc(&["build", "-o", dir.to_str().unwrap(), "examples/rally.stm"]);
    assert_eq!(code, 2, "{err}");
    assert!(stdout.contains("-> nothing written"), "{stdout}");
    assert!(!dir.join("rally.png").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn build_of_a_volume_writes_its_slices_sidecar_and_report() {
    let dir = std::env::temp_dir().join(format!("stmc-volume-{}", std::process::id()));
    let (code, out, err) = stmc(&["build", "-o", dir.to_str().unwrap(), "examples/lens3d.stm"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("lens3d: 240 x 240 x 160 voxels"), "{out}");
    assert!(out.contains("4/4 expectations hold"), "{out}");
    let slices: Vec<_> = std::fs::read_dir(dir.join("lens3d.z"))
        .unwrap()
        .flatten()
        .collect();
    assert_eq!(slices.len(), 160);
    let first = image::open(dir.join("lens3d.z/0000.png")).unwrap();
    assert_eq!((first.width(), first.height()), (240, 240));
    assert!(matches!(first, image::DynamicImage::ImageLuma16(_)));
    let side: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("lens3d.z.json")).unwrap()).unwrap();
    assert_eq!(side["voxel_um"], 25.0);
    assert_eq!(side["white"], 1.0);
    for f in ["lens3d.report.json", "lens3d.report.md", "lens3d.paths.png"] {
        assert!(dir.join(f).is_file(), "missing {f}");
    }
    // A second build replaces the set with the same bytes.
    let before = std::fs::read(dir.join("lens3d.z/0020.png")).unwrap();
    let (code, _, err) = stmc(&["build", "-o", dir.to_str().unwrap(), "examples/lens3d.stm"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read(dir.join("lens3d.z/0020.png")).unwrap(),
        before
    );
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        5,
        "no staging left"
    );
    // `stmc test` judges a volume's expectations.
    let (code, out, _) = stmc(&["test", "examples/lens3d.stm"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("PASS examples/lens3d.stm: lens3d: expect all leaves volume"),
        "{out}"
    );
    assert!(out.ends_with("4 passed, 0 failed\n"), "{out}");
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

/// Anything in `dir` that looks like a temporary of ours: a staging folder
/// (`.stmc-tmp-PID`) or an earlier version's `.NAME.tmpPID`.
fn temporaries(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".stmc-tmp-") || (n.starts_with('.') && n.contains(".tmp")))
        .collect()
}

const OUTPUTS: [&str; 5] = ["png", "16.png", "report.json", "report.md", "paths.png"];

fn outputs(dir: &std::path::Path, name: &str) -> Vec<Option<Vec<u8>>> {
    OUTPUTS
        .iter()
        .map(|ext| std::fs::read(dir.join(format!("{name}.{ext}"))).ok())
        .collect()
}

#[test]
fn a_write_that_fails_leaves_the_previous_set_and_names_the_file() {
    // A folder named like one of the outputs is in the way. Nothing of the new set
    // may appear (before, the images were replaced and the rest left old), and the
    // error names that file.
    let dir = scratch("atomic");
    let prog = dir.join("small.stm");
    std::fs::write(&prog, common::SMALL).unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let (code, _, err) = stmc(&["build", "-o", o, prog.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let good = outputs(&out, "small");
    assert!(good.iter().all(Option::is_some));
    // The second build differs in every file (another robot start and frame shade).
    std::fs::write(
        &prog,
        common::SMALL
            .replace("(-0.9 mm, 0.2 mm)", "(-0.9 mm, 0.3 mm)")
            .replace("background 1", "background 1\n  projector white 1.2"),
    )
    .unwrap();
    let json = out.join("small.report.json");
    std::fs::remove_file(&json).unwrap();
    std::fs::create_dir(&json).unwrap();
    std::fs::write(json.join("keep"), b"not a report").unwrap();

    let (code, stdout, err) = stmc(&["build", "-o", o, prog.to_str().unwrap()]);
    assert_eq!(code, 2, "an I/O error exits 2: {stdout}{err}");
    assert!(
        err.contains("cannot write the outputs of `small`")
            && err.contains(json.to_str().unwrap())
            && err.contains("is a directory"),
        "stderr names the file and the problem: {err}"
    );
    assert_eq!(temporaries(&out), Vec::<String>::new(), "temporaries left");
    let now = outputs(&out, "small");
    for (k, ext) in OUTPUTS.iter().enumerate() {
        if *ext != "report.json" {
            assert!(now[k] == good[k], "small.{ext} was replaced: a mixed set");
        }
    }
    assert_eq!(std::fs::read(json.join("keep")).unwrap(), b"not a report");
    // Out of the way, the next build writes the whole new set.
    std::fs::remove_dir_all(&json).unwrap();
    let (code, _, err) = stmc(&["build", "-o", o, prog.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let now = outputs(&out, "small");
    for (k, ext) in OUTPUTS.iter().enumerate() {
        if *ext != "report.json" {
            assert!(now[k] != good[k], "small.{ext} is still the old one");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_field_name_near_the_file_name_limit_builds() {
    // 238 + ".report.json" = 250 bytes: fits in 255, but `.NAME.report.json.tmpPID`
    // did not. Temporaries are never longer than the final names.
    let dir = scratch("long-name");
    let name = "a".repeat(238);
    let prog = dir.join("long.stm");
    std::fs::write(
        &prog,
        common::SMALL.replace("field small", &format!("field {name}")),
    )
    .unwrap();
    let out = dir.join("out");
    let (code, _, err) = stmc(&["build", "-o", out.to_str().unwrap(), prog.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(outputs(&out, &name).iter().all(Option::is_some));
    assert_eq!(temporaries(&out), Vec::<String>::new());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn stale_temporaries_of_earlier_runs_are_removed() {
    let dir = scratch("stale");
    let prog = dir.join("small.stm");
    std::fs::write(&prog, common::SMALL).unwrap();
    let out = dir.join("out");
    // Left by runs that were killed: no process has these ids (above pid_max).
    std::fs::create_dir_all(out.join(".stmc-tmp-999999999/old")).unwrap();
    std::fs::write(out.join(".stmc-tmp-999999999/small.png"), b"x").unwrap();
    std::fs::write(out.join(".small.map.f32.tmp999999999"), vec![0u8; 1000]).unwrap();
    // Not ours: kept.
    std::fs::write(out.join(".notes.txt.tmp999999999"), b"mine").unwrap();
    let (code, _, err) = stmc(&["build", "-o", out.to_str().unwrap(), prog.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let mut left = temporaries(&out);
    left.sort();
    assert_eq!(left, vec![".notes.txt.tmp999999999".to_string()]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sigterm_during_a_build_exits_130_and_leaves_nothing_partial() {
    let dir = scratch("signal");
    let prog = dir.join("slow.stm");
    // Many long robots: the build is still simulating when the signal comes.
    std::fs::write(
        &prog,
        common::SMALL.replace(
            "robot at (-0.9 mm, 0.2 mm) heading 0 deg for 200 s",
            "robots 1000 from (-0.9 mm, -0.4 mm) to (-0.9 mm, 0.4 mm) heading 0 deg for 20000 s",
        ),
    )
    .unwrap();
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let mut child = common::ChildGuard::spawn(
        common::stmc_command()
            .args(["build", "-o", out.to_str().unwrap(), prog.to_str().unwrap()])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped()),
    );
    // Early, so that even a fast machine is still simulating (1000 robots take
    // seconds; the signal must not come after the build is done).
    std::thread::sleep(std::time::Duration::from_millis(250));
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{status:?}");
    assert_eq!(temporaries(&out), Vec::<String>::new());
    assert!(outputs(&out, "small").iter().all(Option::is_none));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn two_programs_with_one_field_name_are_refused_before_anything_is_written() {
    let dir = scratch("clash");
    let (a, b) = (dir.join("a.stm"), dir.join("b.stm"));
    std::fs::write(&a, common::SMALL).unwrap();
    std::fs::write(&b, format!("# another\n{}", common::SMALL)).unwrap();
    let out = dir.join("out");
    let args = ["build", "-o", out.to_str().unwrap()];
    let (code, stdout, err) =
        stmc(&[&args[..], &[a.to_str().unwrap(), b.to_str().unwrap()]].concat());
    assert_eq!(code, 2, "{stdout}{err}");
    assert!(err.contains("stm::output::clash"), "{err}");
    assert!(
        err.contains(a.to_str().unwrap()) && err.contains(b.to_str().unwrap()),
        "both programs named: {err}"
    );
    assert!(
        err.contains("b.stm:4:7") && err.contains("a.stm:3:7"),
        "both spans: {err}"
    );
    assert!(!out.exists(), "nothing written, not even the folder");
    // The same file twice is one program, built once.
    let (code, stdout, err) =
        stmc(&[&args[..], &[a.to_str().unwrap(), a.to_str().unwrap()]].concat());
    assert_eq!(code, 0, "{err}");
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    // `test` without -o writes nothing: no clash.
    let (code, stdout, _) = stmc(&["test", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert_eq!(code, 0, "{stdout}");
    assert!(stdout.ends_with("2 passed, 0 failed\n"), "{stdout}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn test_with_a_write_failure_still_lists_and_counts_and_exits_2() {
    let dir = scratch("test-write");
    let prog = dir.join("small.stm");
    std::fs::write(&prog, common::SMALL).unwrap();
    let out = dir.join("out");
    std::fs::create_dir_all(out.join("small.paths.png")).unwrap();
    let (code, stdout, err) = stmc(&["test", "-o", out.to_str().unwrap(), prog.to_str().unwrap()]);
    assert_eq!(code, 2, "{stdout}{err}");
    assert!(stdout.starts_with("PASS "), "{stdout}");
    assert!(stdout.ends_with("1 passed, 0 failed\n"), "{stdout}");
    assert!(
        err.contains("small.paths.png") && err.contains("is a directory"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn test_does_not_follow_symlinked_folders() {
    let dir = scratch("symlinks");
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    std::fs::write(dir.join("sub/small.stm"), common::SMALL).unwrap();
    // A link back up: following it loops (until the path is too long: 41 times the
    // program; with a second such link, without end).
    std::os::unix::fs::symlink("..", dir.join("sub/up")).unwrap();
    let (code, stdout, err) = stmc(&["test", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{stdout}{err}");
    assert_eq!(stdout.lines().count(), 2, "each program once: {stdout}");
    assert!(stdout.ends_with("1 passed, 0 failed\n"), "{stdout}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn test_names_each_program_that_did_not_build() {
    let dir = scratch("broken");
    std::fs::write(dir.join("good.stm"), common::SMALL).unwrap();
    std::fs::write(dir.join("bad.stm"), "field f {\n  pixel 0 um\n}\n").unwrap();
    std::fs::copy("tests/build_ui/rim_not_one.stm", dir.join("rim.stm")).unwrap();
    let (code, stdout, _) = stmc(&["test", dir.to_str().unwrap()]);
    assert_eq!(code, 1, "{stdout}");
    let bad = dir.join("bad.stm");
    assert!(
        stdout.contains(&format!("FAIL {}: did not build (1 error)", bad.display())),
        "{stdout}"
    );
    let rim = dir.join("rim.stm");
    assert!(
        stdout.contains(&format!(
            "FAIL {}: f: did not build (1 error)",
            rim.display()
        )),
        "{stdout}"
    );
    assert!(stdout.ends_with("1 passed, 2 failed\n"), "{stdout}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn build_warns_about_failed_expectations_but_exits_0() {
    let dir = scratch("build-warn");
    let prog = dir.join("small.stm");
    std::fs::write(
        &prog,
        common::SMALL.replace("turned -90 deg", "turned 90 deg"),
    )
    .unwrap();
    let out = dir.join("out");
    let (code, stdout, err) = stmc(&["build", "-o", out.to_str().unwrap(), prog.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("0/1 expectations hold"), "{stdout}");
    assert!(
        err.contains("warning: 1 expectation failed") && err.contains("stmc test"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_integrator_failure_is_its_own_outcome_and_fails_expectations() {
    // The index is NaN beyond x = R: the step size underflows there.
    let dir = scratch("integration");
    let prog = dir.join("nan.stm");
    std::fs::write(
        &prog,
        "metric bad = index 1 / (1 + sqrt(1 - x))

field nan {
  frame 200 x 200 px
  pixel 10 um
  robot width 2 um, speed 20 um/s
  bad at (0, 0) scale 0.5 mm

  verify {
    robot at (-0.5 mm, 0) heading 0 deg for 100 s
    expect on field all turned 0 deg within 1 deg
  }
}
",
    )
    .unwrap();
    let out = dir.join("out");
    let (code, stdout, err) = stmc(&["test", "-o", out.to_str().unwrap(), prog.to_str().unwrap()]);
    assert_eq!(code, 1, "{stdout}{err}");
    // It went straight (turned 0) until it failed: before, that passed.
    assert!(stdout.starts_with("FAIL "), "{stdout}");
    assert!(
        stdout.contains("integration failed for robot 0 on the field"),
        "{stdout}"
    );
    assert!(err.contains("stm::verify::integration"), "{err}");
    assert!(
        err.contains("robot 0 on the field: integration failed at t ="),
        "{err}"
    );
    let report = std::fs::read_to_string(out.join("nan.report.json")).unwrap();
    assert!(
        report.contains("\"outcome\": \"integrator_failed\""),
        "{report}"
    );
    // Drawn in its own colour (magenta) in the paths picture.
    let img = image::open(out.join("nan.paths.png")).unwrap().to_rgb8();
    assert!(
        img.pixels().any(|p| p.0 == [255, 0, 255]),
        "no magenta path"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_run_out_of_proportion_is_refused_up_front() {
    let dir = scratch("cost");
    let prog = dir.join("cost.stm");
    std::fs::write(
        &prog,
        common::SMALL.replace(
            "robot at (-0.9 mm, 0.2 mm) heading 0 deg for 200 s",
            "robots 1000 at (-0.9 mm, 0.2 mm) heading 0 deg for 1000000 s",
        ),
    )
    .unwrap();
    let started = std::time::Instant::now();
    let out = dir.join("out");
    let (code, _, err) = stmc(&["build", "-o", out.to_str().unwrap(), prog.to_str().unwrap()]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("stm::verify::cost"), "{err}");
    assert!(
        err.contains("integration steps") && err.contains("MB of memory"),
        "{err}"
    );
    assert!(
        started.elapsed().as_secs() < 20,
        "refused before simulating"
    );
    assert!(!out.exists());
    let (code, _, err) = stmc(&["check", prog.to_str().unwrap()]);
    assert_eq!(code, 1, "`check` finds it too: {err}");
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

#[test]
fn check_warns_about_an_exit_outside_the_frame() {
    // The far door (x = 0.8 mm) lies beyond the frame's edge at 0.5 mm; the near
    // one, on x = 0, inside it, is not warned about.
    let (code, out, err) = stmc(&["check", "tests/check/exit_outside.stm"]);
    assert_eq!(code, 0, "a warning does not fail the check: {err}");
    assert!(out.is_empty(), "{out}");
    assert_eq!(err.matches("stm::outside-frame::exit").count(), 1, "{err}");
    assert!(err.contains("exit `far` of region `room`"), "{err}");
    insta::assert_snapshot!(err);
}

#[test]
fn check_warns_about_no_wall_contact_without_walls() {
    let (code, out, err) = stmc(&["check", "tests/check/no_walls.stm"]);
    assert_eq!(code, 0, "a warning does not fail the check: {err}");
    assert!(out.is_empty(), "{out}");
    assert_eq!(err.matches("stm::verify::no-walls").count(), 1, "{err}");
    insta::assert_snapshot!(err);
}

#[test]
fn check_warns_about_robots_that_collide_at_the_start() {
    let (code, out, err) = stmc(&["check", "tests/check/collided_at_start.stm"]);
    assert_eq!(code, 0, "a warning does not fail the check: {err}");
    assert!(out.is_empty(), "{out}");
    assert_eq!(
        err.matches("stm::time::collided-at-start").count(),
        1,
        "{err}"
    );
    insta::assert_snapshot!(err);
}

#[test]
fn check_warns_about_a_lens_partly_outside_the_frame() {
    // The warning `build` reports from the check stage, without sampling or simulating.
    let (code, out, err) = stmc(&["check", "tests/check/lens_partly_outside.stm"]);
    assert_eq!(code, 0, "a warning does not fail the check: {err}");
    assert!(out.is_empty(), "{out}");
    assert!(err.contains("stm::outside-frame::partly"), "{err}");
    insta::assert_snapshot!(err);
}
