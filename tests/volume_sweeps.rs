//! Volumes under `stmc test --partition K/N` and `stmc merge`, and `stmc build
//! --sensitivity` on a volume, as users run them.

mod common;

use common::{stmc, stmc_command};

/// A field and two volumes in one program. `vpass` holds everything; `vfail` has
/// a sampled `at most 3` that no share of three parts can break (each runs at
/// most 3 of its 8 samples, all of which arrive) but the whole run does, and a
/// nominal block whose robots circle the rally point and never leave the volume.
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

volume vpass {
  box 1 mm x 1 mm x 1 mm
  voxel 50 um
  robot width 20 um, speed 20 um/s, vary speed 10 %, heading 5 deg, start 10 um
  rally at (0, 0, 0) mm
  verify swarm {
    robots 2 at (0.3, 0.2, 0.15) mm heading 213.69 deg elevation -22.59 deg spread 10 deg for 400 s
    samples 5
    expect at least 90 % arrive within 30 um
  }
  verify nominal {
    robot at (0.3, 0.2, 0.15) mm heading 213.69 deg elevation -22.59 deg for 400 s
    expect all arrive within 30 um
  }
}

volume vfail {
  box 1 mm x 1 mm x 1 mm
  voxel 50 um
  robot width 20 um, speed 20 um/s, vary speed 10 %, heading 5 deg
  rally at (0, 0, 0) mm
  verify swarm {
    robots 2 at (0.3, 0.2, 0.15) mm heading 213.69 deg elevation -22.59 deg spread 10 deg for 400 s
    samples 4
    expect at most 3 arrive within 30 um
    expect at least 50 % arrive within 30 um
  }
  verify circling {
    robot at (0.3, 0.2, 0.15) mm heading 213.69 deg elevation -22.59 deg for 300 s
    expect all leaves volume
  }
}
";

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = common::scratch(&format!("vol-{name}"));
    std::fs::write(dir.join("mixed.stm"), PROGRAM).unwrap();
    dir
}

fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn partitioned_volumes_merge_into_the_whole_run_and_their_failures_surface() {
    let dir = scratch("merge");
    let prog = dir.join("mixed.stm");
    let (parts, whole) = (dir.join("parts"), dir.join("whole"));
    let (code, out, err) = stmc(&["test", "-o", s(&whole), s(&prog)]);
    assert_eq!(code, 1, "{out}\n{err}");
    for line in [
        "FAIL",
        ": vfail: expect at most 3 arrive within 30 um (8/8 samples on the field",
    ] {
        assert!(out.contains(line), "{line}\n{out}");
    }
    assert!(
        out.contains(": vfail: expect all leaves volume (0/1 robots"),
        "{out}"
    );
    assert!(out.contains("4 passed, 2 failed"), "{out}");
    // Three jobs, on different thread counts: a sample does not care.
    let mut part_lines = String::new();
    for (k, threads) in [("1/3", "1"), ("count:2/3", "2"), ("3/3", "4")] {
        let o = stmc_command()
            .args(["test", "--partition", k, "-o", s(&parts), s(&prog)])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        let (stdout, stderr) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert_eq!(o.status.code(), Some(0), "{stdout}\n{stderr}");
        part_lines += &stdout;
    }
    // Every volume expectation is reported by every part, as a share's verdict.
    for name in ["vpass", "vfail"] {
        let n = part_lines
            .lines()
            .filter(|l| l.starts_with("PART ") && l.contains(&format!(": {name}: ")))
            .count();
        assert_eq!(n, 3 * if name == "vpass" { 2 } else { 3 }, "{part_lines}");
    }
    // No share breaks `at most 3`: only the merge can see that it fails.
    let at_most: Vec<&str> = part_lines
        .lines()
        .filter(|l| l.contains("expect at most 3"))
        .collect();
    assert_eq!(at_most.len(), 3);
    assert!(at_most.iter().all(|l| l.contains(" pass ")), "{at_most:?}");
    for (name, want_code) in [("sweep", 0), ("vpass", 0), ("vfail", 1)] {
        let merged = dir.join(format!("merged/{name}.report.json"));
        let files: Vec<String> = (1..=3)
            .rev()
            .map(|k| s(&parts.join(format!("{name}.report.part-{k}-of-3.json"))).to_string())
            .collect();
        let mut args = vec!["merge", s(&merged)];
        args.extend(files.iter().map(String::as_str));
        let (code, mout, err) = stmc(&args);
        assert_eq!(code, want_code, "{name}: {mout}\n{err}");
        assert_eq!(
            std::fs::read(&merged).unwrap(),
            std::fs::read(whole.join(format!("{name}.report.json"))).unwrap(),
            "{name}: the merged JSON report is the whole run's"
        );
        assert_eq!(
            std::fs::read_to_string(dir.join(format!("merged/{name}.report.md"))).unwrap(),
            std::fs::read_to_string(whole.join(format!("{name}.report.md"))).unwrap(),
            "{name}: the merged Markdown report is the whole run's"
        );
        // The merge's verdict lines are the whole run's, each once.
        let want: Vec<String> = out
            .lines()
            .filter(|l| l.contains(&format!(": {name}: ")))
            .map(|l| l.replacen(&format!(" {}: ", prog.display()), " ", 1))
            .collect();
        let got: Vec<&str> = mout.lines().filter(|l| !l.contains("passed")).collect();
        assert_eq!(got, want, "{name}");
    }
    // A volume's parts and a field's do not mix: by their file names they are two
    // groups, which one report file cannot hold ...
    let (code, _, err) = stmc(&[
        "merge",
        s(&dir.join("mix.json")),
        s(&parts.join("vpass.report.part-1-of-3.json")),
        s(&parts.join("sweep.report.part-2-of-3.json")),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("the parts are of 2 fields or volumes"),
        "{err}"
    );
    // ... and renamed into one group, the merge itself refuses them.
    let (a, b) = (dir.join("a.json"), dir.join("b.json"));
    std::fs::copy(parts.join("vpass.report.part-1-of-3.json"), &a).unwrap();
    std::fs::copy(parts.join("sweep.report.part-2-of-3.json"), &b).unwrap();
    let (code, _, err) = stmc(&["merge", s(&dir.join("mix.json")), s(&a), s(&b)]);
    assert_eq!(code, 2);
    assert!(err.contains("a volume's partial report"), "{err}");
    assert!(!dir.join("mix.json").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_volume_merge_refuses_parts_that_are_not_one_run() {
    let dir = scratch("refuse");
    let prog = dir.join("mixed.stm");
    let parts = dir.join("parts");
    for k in ["1/2", "2/2"] {
        let (code, out, err) = stmc(&["test", "--partition", k, "-o", s(&parts), s(&prog)]);
        assert_eq!(code, 0, "{out}\n{err}");
    }
    let read = |k: u64| {
        let p = parts.join(format!("vfail.report.part-{k}-of-2.json"));
        (format!("part {k}"), std::fs::read_to_string(p).unwrap())
    };
    let (p1, p2) = (read(1), read(2));
    let merge = |parts: &[(String, String)]| stmc::report::partial::merge(parts).map(|m| m.json);
    assert!(merge(&[p1.clone(), p2.clone()]).is_ok());
    let err = |parts: &[(String, String)]| merge(parts).err().unwrap();
    assert!(err(std::slice::from_ref(&p1)).contains("part 2/2 is missing"));
    assert!(err(&[p1.clone(), p1.clone()]).contains("both part 1/2"));
    // A sample record lost on the way: the shares no longer add up. (Edited in
    // the merge's own order-keeping JSON, so only the record changes.)
    use stmc::report::json::Json;
    let edit = |f: &dyn Fn(&mut Json)| {
        let mut j: Json = serde_json::from_str(&p2.1).unwrap();
        f(&mut j);
        (p2.0.clone(), j.pretty())
    };
    let lost = edit(&|j| {
        let blocks = j.get_mut("partition").unwrap().get_mut("blocks").unwrap();
        let Json::Arr(bs) = blocks else { panic!() };
        let Some(Json::Arr(samples)) = bs[0].get_mut("samples") else {
            panic!()
        };
        samples.pop();
    });
    assert_eq!(edit(&|_| {}).1, p2.1, "the JSON round-trips");
    assert!(err(&[p1.clone(), lost]).contains("each once"), "lost");
    // Another nominal run: not the same run.
    let other = edit(&|j| {
        let Some(Json::Arr(bs)) = j.get_mut("blocks") else {
            panic!()
        };
        let Some(Json::Arr(rs)) = bs[1].get_mut("robots") else {
            panic!()
        };
        rs[0].set("t_end", Json::of(&1.0), None);
    });
    assert!(err(&[p1.clone(), other]).contains("more than its samples"));
    // Another seed: other streams.
    let reseeded = dir.join("reseeded");
    let (code, _, e) = stmc(&[
        "test",
        "--seed",
        "7",
        "--partition",
        "2/2",
        "-o",
        s(&reseeded),
        s(&prog),
    ]);
    assert_eq!(code, 0, "{e}");
    let r2 = (
        "reseeded".to_string(),
        std::fs::read_to_string(reseeded.join("vfail.report.part-2-of-2.json")).unwrap(),
    );
    let e = err(&[p1, r2]);
    assert!(
        e.contains("different streams") || e.contains("more than its samples"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sensitivity_on_a_volume_finds_the_heading_tolerance_over_the_same_draws() {
    // A point robot in the rally volume I = r, headed straight at the centre, runs
    // in `r(t) = r0 exp(-k t cos a0)`: it arrives within w at t0 / cos a0, t0 the
    // nominal time. With only the heading varied, sample j's heading is turned by
    // sigma |(z_h, z_t)|_j, so it arrives within T iff sigma |z|_j <= a* =
    // acos(t0 / T). `at least 80 %` then holds up to sigma_e = a* / |z|_(32), the
    // 32nd smallest of the 40 draws' |z|: the bisection must bracket that edge.
    let src = "use lenses
volume sens {
  box 2 mm x 2 mm x 2 mm
  voxel 100 um
  robot width 20 um, speed 20 um/s
  rally at (0, 0, 0) mm
  verify {
    model geodesic
    robot at (0.6, 0.48, 0.0) mm heading 218.659808 deg for 300 s
    vary heading 40 deg, speed 5 %
    samples 40
    expect on field at least 80 % arrive within 50 um
  }
}
";
    let p = common::compile(src);
    let vol = &p.volumes[0];
    let built = stmc::build::volume::build_volume(&p, vol).unwrap_or_else(|_| panic!("builds"));
    let sens = built.sensitivity(vol);
    let e = &sens.blocks[0].expectations[0];
    let heading = e
        .quantities
        .iter()
        .find(|r| r.quantity == "heading")
        .unwrap();
    let v = &vol.verifies[0];
    let mut z: Vec<f64> = (0..40u64)
        .map(|j| {
            let mut rng =
                stmc::verify::rng::Rng::new(stmc::verify::rng::derive(v.stream, &[0, 0, j]));
            let d = stmc::verify::volume::population::Draw3::new(&mut rng);
            d.plane.heading.hypot(d.tilt)
        })
        .collect();
    z.sort_by(f64::total_cmp);
    let t0 = built.report.blocks[0].robots[0].field.t_end;
    assert_eq!(built.report.blocks[0].robots[0].field.outcome, "arrived");
    let a_star = (t0 / 300.0).acos().to_degrees();
    let edge = a_star / z[31];
    let alone = z.iter().filter(|&&x| 40.0 * x <= a_star).count() as f64 / 40.0;
    assert_eq!(heading.fraction_alone, alone);
    let tol = heading.tolerance.unwrap();
    // The bracket starts at [0, 40] deg (or doubles from 40): its 1/64 is at most
    // 1.25 deg.
    assert!(tol <= edge + 1e-6 && edge - tol < 1.25, "{tol} vs {edge}");
    assert!(!heading.tolerance_at_least);
    // The speed spread alone loses nothing here: the heading hurts most.
    assert_eq!(e.hurts_most, Some("heading"));
    let speed = e.quantities.iter().find(|r| r.quantity == "speed").unwrap();
    assert_eq!(speed.fraction_alone, 1.0);
}

#[test]
fn build_sensitivity_analyses_a_volume_and_writes_its_file() {
    let dir = scratch("sens");
    let src = "use lenses
volume vs {
  box 1 mm x 1 mm x 1 mm
  voxel 100 um
  robot width 20 um, speed 20 um/s, vary heading 10 deg
  rally at (0, 0, 0) mm
  verify {
    robots 1 at (0.3, 0.2, 0.15) mm heading 213.69 deg elevation -22.59 deg for 400 s
    samples 6
    expect at least 50 % arrive within 30 um
  }
}
";
    let prog = dir.join("vs.stm");
    std::fs::write(&prog, src).unwrap();
    let out = dir.join("out");
    let (code, stdout, err) = stmc(&["build", "--sensitivity", "-o", s(&out), s(&prog)]);
    assert_eq!(code, 0, "{err}");
    assert!(
        stdout.starts_with(
            "vs: verify (unnamed): `expect at least 50 % arrive within 30 um`: 100.0 % of 6 samples per start; hurts most: -\n  heading         10 deg: 100.0 % alone; tolerance "
        ),
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("vs.sensitivity.json")).unwrap())
            .unwrap();
    assert_eq!(json["field"], "vs");
    assert_eq!(json["blocks"][0]["samples"], 6);
    assert_eq!(
        json["blocks"][0]["expectations"][0]["quantities"][0]["quantity"],
        "heading"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_partitioned_volume_is_costed_for_its_share_of_the_samples() {
    // 1000 starts drawn 10 000 times, each an hour: far beyond one job's budget,
    // and the cost of part K of N counts the samples it runs, N times fewer.
    let src = "use lenses
volume v {
  box 2 mm x 2 mm x 2 mm
  voxel 100 um
  rally at (0, 0, 0) mm
  verify {
    robots 1000 from (0.5, 0.5, 0.2) mm to (0.5, 0.5, 0.8) mm heading 180 deg for 3600 s
    vary speed 10 %
    samples 10000
    expect at least 90 % arrive within 50 um
  }
}
";
    let mut p = common::compile(src);
    let whole = stmc::verify::volume::cost::cost(&p.volumes[0]);
    assert!(!whole.within_budget());
    p.volumes[0].verifies[0].partition = Some([3, 400]);
    let part = stmc::verify::volume::cost::cost(&p.volumes[0]);
    // Every job runs the 1000 nominal robots and 10 000 / 400 = 25 samples of each.
    assert_eq!(whole.robots, 1000 + 10_000_000);
    assert_eq!(part.robots, 1000 + 25_000);
    let ratio = part.steps / whole.steps;
    let want = (1.0 + 25.0) / (1.0 + 10_000.0);
    assert!((ratio / want - 1.0).abs() < 1e-12, "{ratio} vs {want}");
}
