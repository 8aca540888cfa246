//! `stm::law::broken`: a build warns when the simulated robots break a stated
//! `law` (here laws that are false for their metric), and stays quiet for laws
//! that hold, in a field and in a volume.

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
