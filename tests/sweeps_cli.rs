//! `--seed`, `--partition K/N` and `stmc merge` as users run them.

mod common;

use common::stmc;

const PROGRAM: &str = "use lenses
field sweep {
  frame 300 x 300 px
  pixel 5 um
  robot width 20 um, speed 20 um/s
  rally at (0, 0) scale 1 mm
  verify {
    robots 2 from (0.5 mm, 0.5 mm) to (0.5 mm, 0.6 mm) heading 225 deg for 400 s
    vary speed 10 %, heading 20 deg, turn bias 1 %
    samples 9
    expect at least 50 % arrive within 50 um with confidence 90 %
  }
}
";

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = common::scratch(name);
    std::fs::write(dir.join("sweep.stm"), PROGRAM).unwrap();
    dir
}

#[test]
fn bad_partitions_are_usage_errors() {
    let dir = scratch("badpart");
    let prog = dir.join("sweep.stm");
    let out = dir.join("out");
    let mut text = String::new();
    for p in ["3/2", "0/4", "2/0", "two/3", "count:4/3", "1-3"] {
        let (code, stdout, err) = stmc(&[
            "test",
            "--partition",
            p,
            "-o",
            out.to_str().unwrap(),
            prog.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{p}: {err}");
        assert!(stdout.is_empty());
        text += &format!("--partition {p}\n{err}\n");
    }
    assert!(!out.exists(), "nothing is written");
    // A partition needs somewhere to write its partial report.
    let (code, _, err) = stmc(&["test", "--partition", "1/2", prog.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("--out"), "{err}");
    insta::assert_snapshot!(text);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn partial_reports_merge_into_the_whole_run_and_seeds_change_the_draws() {
    let dir = scratch("merge");
    let prog = dir.join("sweep.stm");
    let (p, whole, other) = (dir.join("parts"), dir.join("whole"), dir.join("other"));
    for k in ["1/3", "count:2/3", "3/3"] {
        let (code, out, err) = stmc(&[
            "test",
            "--partition",
            k,
            "-o",
            p.to_str().unwrap(),
            prog.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
        assert!(out.contains("PART "), "{out}");
    }
    let (code, out, err) = stmc(&[
        "test",
        "-o",
        whole.to_str().unwrap(),
        prog.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let merged = dir.join("merged/sweep.report.json");
    let parts: Vec<String> = (1..=3)
        .map(|k| {
            p.join(format!("sweep.report.part-{k}-of-3.json"))
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    let mut args = vec!["merge", merged.to_str().unwrap()];
    args.extend(parts.iter().rev().map(String::as_str));
    let (code, mout, err) = stmc(&args);
    assert_eq!(code, 0, "{err}");
    let want = std::fs::read(whole.join("sweep.report.json")).unwrap();
    assert_eq!(std::fs::read(&merged).unwrap(), want);
    // The Markdown report next to it, as the whole run writes it.
    assert_eq!(
        std::fs::read_to_string(dir.join("merged/sweep.report.md")).unwrap(),
        std::fs::read_to_string(whole.join("sweep.report.md")).unwrap()
    );
    // The merge judges like `test`: the same verdict line.
    let line = out.lines().find(|l| l.starts_with("PASS")).unwrap();
    let detail = line.split_once(": sweep: ").unwrap().1;
    assert!(mout.contains(detail), "{mout}\n{out}");
    // Missing a part: refused, nothing written.
    let (code, _, err) = stmc(&[
        "merge",
        dir.join("m2.json").to_str().unwrap(),
        &parts[0],
        &parts[1],
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("part 3/3 is missing"), "{err}");
    assert!(!dir.join("m2.json").exists());
    // Another seed: other samples.
    let (code, _, err) = stmc(&[
        "test",
        "--seed",
        "12345",
        "-o",
        other.to_str().unwrap(),
        prog.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_ne!(
        std::fs::read(other.join("sweep.report.json")).unwrap(),
        want
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_folder_of_parts_merges_into_a_folder_of_reports() {
    // Two fields and a volume, 2 parts each, merged from their folder in one call.
    let dir = scratch("merge-folder");
    let prog = dir.join("sweep.stm");
    let two = PROGRAM.to_string()
        + &PROGRAM.replace("field sweep", "field other")
        + "volume ball {
  box 2 mm x 2 mm x 2 mm
  voxel 50 um
  robot width 20 um, speed 20 um/s
  rally at (0, 0, 0) mm
  verify {
    robot at (0.5, 0.2, 0.1) mm heading 200 deg for 400 s
    vary heading 10 deg
    samples 5
    expect at least 50 % arrive within 50 um
  }
}
";
    std::fs::write(&prog, two).unwrap();
    let (p, whole) = (dir.join("parts"), dir.join("whole"));
    for k in ["1/2", "2/2"] {
        let (code, _, err) = stmc(&[
            "test",
            "--partition",
            k,
            "-o",
            p.to_str().unwrap(),
            prog.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{err}");
    }
    let (code, out, err) = stmc(&[
        "test",
        "-o",
        whole.to_str().unwrap(),
        prog.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let merged = dir.join("merged");
    let (code, mout, err) = stmc(&["merge", merged.to_str().unwrap(), p.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for name in ["sweep", "other", "ball"] {
        for ext in ["report.json", "report.md"] {
            let f = format!("{name}.{ext}");
            assert_eq!(
                std::fs::read(merged.join(&f)).unwrap(),
                std::fs::read(whole.join(&f)).unwrap(),
                "{f}"
            );
        }
    }
    // Every verdict line of the whole run, and the same total.
    for line in out
        .lines()
        .filter(|l| l.starts_with("PASS") || l.starts_with("FAIL"))
    {
        let (_, rest) = line.split_once(' ').unwrap();
        let rest = rest.split_once(": ").unwrap().1;
        assert!(mout.contains(rest), "{mout}\n{line}");
    }
    assert!(mout.ends_with("3 passed, 0 failed\n"), "{mout}");
    // Several fields' parts into one file: refused, nothing written.
    let one = dir.join("one.report.json");
    let (code, _, err) = stmc(&["merge", one.to_str().unwrap(), p.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("the parts are of 3 fields or volumes (`ball`, `other`, `sweep`)"),
        "{err}"
    );
    assert!(!one.exists());
    // A folder without parts, and a group that cannot merge: nothing is written.
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    let m2 = dir.join("m2");
    let (code, _, err) = stmc(&[
        "merge",
        m2.to_str().unwrap(),
        dir.join("empty").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("holds no partial reports"), "{err}");
    std::fs::remove_file(p.join("other.report.part-2-of-2.json")).unwrap();
    let (code, _, err) = stmc(&["merge", m2.to_str().unwrap(), p.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(err.contains("part 2/2 is missing"), "{err}");
    assert!(!m2.exists(), "no report of the other fields either");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sensitivity_skips_a_field_in_time_rather_than_judging_its_first_frame() {
    // The analysis reruns samples on one static image; a relay judged on its first
    // phase alone would say every sample fails.
    let dir = scratch("sensitivity-time");
    let prog = dir.join("relay.stm");
    std::fs::write(
        &prog,
        "use lenses
field relay {
  frame 3 mm x 2 mm
  robot width 20 um, speed 20 um/s
  phase gather for 300 s { rally at (-1 mm, 0) }
  phase deliver { rally at (1 mm, 0) }
  verify {
    robot at (-1.4 mm, 0.1 mm) heading 0 deg for 1200 s
    vary heading 5 deg
    samples 4
    expect at least 50 % visit (-1 mm, 0) within 50 um then visit (1 mm, 0) within 50 um
  }
}
",
    )
    .unwrap();
    let out = dir.join("out");
    let (code, stdout, err) = stmc(&[
        "build",
        "--sensitivity",
        "-o",
        out.to_str().unwrap(),
        prog.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains(
            "--sensitivity does not analyse fields that vary in time yet: `relay` skipped"
        ),
        "{err}"
    );
    assert!(!stdout.contains("fails even without spread"), "{stdout}");
    assert!(!out.join("relay.sensitivity.json").exists());
    assert!(out.join("relay.report.json").exists());
    std::fs::remove_dir_all(&dir).ok();
}
