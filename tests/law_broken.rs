//! `stm::law::broken`: a build warns when the simulated robots break a stated
//! `law` (here laws that are false for their metric), and stays quiet for laws
//! that hold, in a field and in a volume; and a `converges` law is judged only
//! where it decides the run (not on a robot still on its way).

mod common;

use common::stmc;

/// Build `program` and return stderr and the report's warnings.
fn build(name: &str, program: &str, report: &str) -> (String, Vec<String>) {
    let dir = common::scratch(&format!("law-broken-{name}"));
    let prog = dir.join("p.stm");
    std::fs::write(&prog, program).unwrap();
    let out = dir.join("out");
    let (code, _, err) = stmc(&["build", "-o", out.to_str().unwrap(), prog.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join(report)).unwrap()).unwrap();
    let warnings = json["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap().to_string())
        .collect();
    std::fs::remove_dir_all(&dir).ok();
    (err, warnings)
}

// A fisheye orbit of R = 0.5 mm: geodesic robots return after 2 pi R / k, as the
// library's law says; `returns after 3` (a program's extra law) is false.
const FISHEYE: &str = "use lenses
law fisheye: returns after 3
field f {
  frame 600 x 600 px
  robot width 20 um, speed 20 um/s
  orbit at (0, 0) scale 0.5 mm
  verify {
    model geodesic
    robots 2 from (0.2 mm, 0) to (0.3 mm, 0) heading 90 deg for 1800 s
    expect all returns to start within 5 um
  }
}
";

#[test]
fn a_false_law_warns_and_a_true_one_does_not() {
    let (err, warnings) = build("field", FISHEYE, "f.report.json");
    assert_eq!(err.matches("stm::law::broken").count(), 1, "{err}");
    assert!(
        err.contains("robots break the law `fisheye: returns after 3 R / k (s)`: 2 of 2 rows"),
        "{err}"
    );
    // The true law's rows (2 pi) are in the same table and do not warn.
    assert!(!err.contains("2 * pi"), "{err}");
    assert_eq!(
        warnings
            .iter()
            .filter(|w| w.contains("break the law"))
            .count(),
        1
    );

    let (err, warnings) = build(
        "field-true",
        &FISHEYE.replace("law fisheye: returns after 3\n", ""),
        "f.report.json",
    );
    assert!(!err.contains("stm::law::broken"), "{err}");
    assert!(!warnings.iter().any(|w| w.contains("break the law")));
}

#[test]
fn a_converges_law_on_a_field_that_does_not_converge_warns() {
    // Robots in a wedge of light along x never arrive at its centre.
    let program = "metric wedge(s: number) = intensity 1 + s * x
law wedge: converges
behaviour bend with slope S: number = wedge(S)
field w {
  frame 600 x 600 px
  robot width 20 um, speed 20 um/s
  bend with slope 0.3 at (0, 0) scale 1 mm
  verify {
    robots 2 from (-1.2 mm, -0.3 mm) to (-1.2 mm, 0.3 mm) heading 0 deg for 200 s
    expect all leaves frame
  }
}
";
    let (err, _) = build("converges", program, "w.report.json");
    assert!(
        err.contains("robots break the law `wedge: arrives iff |a0| < 90 deg (1 = arrives)`: 2 of 2 rows off by more than 10 % (up to 100.0 %)"),
        "{err}"
    );
}

#[test]
fn a_volume_warns_too() {
    let program = "use lenses
law fisheye: returns after 3
volume v {
  box 2 mm x 2 mm x 2 mm
  voxel 50 um
  robot width 20 um, speed 20 um/s
  orbit at (0, 0, 0) mm scale 0.5 mm
  verify {
    model geodesic
    robot at (0.3, 0, 0) mm heading 90 deg elevation 30 deg for 1300 s
    expect all returns to start within 5 um
  }
}
";
    let (err, warnings) = build("volume", program, "v.report.json");
    assert_eq!(err.matches("stm::law::broken").count(), 1, "{err}");
    assert!(err.contains("the laws table of this volume"), "{err}");
    assert_eq!(
        warnings
            .iter()
            .filter(|w| w.contains("break the law"))
            .count(),
        1
    );
}

/// The `arrives iff` rows of a report's laws table: `(robot, predicted, simulated)`.
fn arrives_rows(json: &serde_json::Value) -> Vec<(u64, f64, f64)> {
    json["laws"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|l| l["law"].as_str().unwrap().contains("arrives iff"))
        .map(|l| {
            (
                l["robot"].as_u64().unwrap(),
                l["predicted"].as_f64().unwrap(),
                l["simulated"].as_f64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn a_robot_still_on_its_way_breaks_no_converges_law() {
    // A rally of scale 1 mm, robots 1 mm out: robot 0 heads in at a0 = 60 deg but runs 20 s, far short of the law's
    // arrival time; robot 1 starts on the tangent (a0 = 90 deg: the law's time is
    // infinite); robot 2 heads in and has the time; robot 3 heads out. Only robots
    // 2 and 3 decide the law, and both keep it. A block without a target at the
    // centre decides only for robots heading out.
    let program = "use lenses
field f {
  frame 800 x 800 px
  robot width 20 um, speed 20 um/s
  rally at (0, 0) scale 1 mm
  verify {
    robot at (1 mm, 0) heading 120 deg for 20 s
    robot at (1 mm, 0) heading 90 deg for 600 s
    robot at (1 mm, 0) heading 180 deg for 3000 s
    robot at (1 mm, 0) heading 0 deg for 600 s
    expect at least 1 arrive within 50 um
  }
  verify elsewhere {
    robot at (1 mm, 0) heading 120 deg for 20 s
    robot at (1 mm, 0) heading 0 deg for 600 s
    expect none arrive within 50 um of (2 mm, 2 mm)
  }
}
";
    let dir = common::scratch("law-broken-on-its-way");
    let prog = dir.join("p.stm");
    std::fs::write(&prog, program).unwrap();
    let out = dir.join("out");
    let (code, _, err) = stmc(&["build", "-o", out.to_str().unwrap(), prog.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains("stm::law::broken"), "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("f.report.json")).unwrap()).unwrap();
    assert_eq!(
        arrives_rows(&json),
        vec![(2, 1.0, 1.0), (3, 0.0, 0.0), (5, 0.0, 0.0)]
    );
    std::fs::remove_dir_all(&dir).ok();
}
