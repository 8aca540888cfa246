//! Wrong results that used to be accepted silently, and messages that used to
//! mislead: each test here failed before its fix. The errors themselves are
//! snapshots (tests/ui, tests/build_ui); these are the cases that build, with
//! warnings or numbers to check.

mod common;

use stmc::build::Built;
use stmc::diagnostic::Code;

fn build(src: &str) -> Built {
    common::build_first(src)
}

fn warning(b: &Built, code: Code) -> Option<String> {
    b.warnings
        .iter()
        .find(|d| d.code == Some(code))
        .map(|d| d.message.clone())
}

/// docs/physics.md §5: where the index is not positive the image is black and the
/// pixel counts invalid. An index of exactly 0 gives I = background / 0 = +inf,
/// which used to show white and count as clipped.
#[test]
fn a_zero_index_shows_black_and_counts_invalid() {
    let b = build(
        "metric half = index max(0, x) + 0
field f {
  frame 100 x 100 px
  pixel 10 um
  half at (0, 0) scale 0.1 mm
}",
    );
    let (w, h) = (b.raster.width, b.raster.height);
    let s = &b.images.stats;
    assert_eq!(s.invalid_fraction, 0.5, "{s:?}");
    assert_eq!(s.clipped_fraction, 0.0, "{s:?}");
    assert!(s.max.is_finite() && s.max > 0.0, "{s:?}");
    for j in 0..h {
        for i in 0..w {
            let g = b.images.gray8[j * w + i];
            if i < w / 2 {
                assert_eq!(g, 0, "pixel ({i}, {j}) has index 0: black");
                assert_eq!(b.images.gray16[j * w + i], 0);
            } else {
                assert!(g > 0, "pixel ({i}, {j}) is lit");
            }
        }
    }
    let m = warning(&b, Code::InvalidIndex).expect("an invalid-index warning");
    assert!(m.contains("50.00 %"), "{m}");
    assert!(warning(&b, Code::Clipped).is_none());
}

/// The fisheye law compares the first return, not the closest: a robot run for
/// many periods passes closest to its start on a later orbit (2261.77 s was
/// reported for a 754 s period).
#[test]
fn a_fisheye_robot_run_for_5000_s_returns_after_one_period() {
    let b = build(
        "use lenses
field fisheye {
  frame 1280 x 800 px
  pixel 5 um
  robot width 20 um, speed 20 um/s
  orbit at (0, 0) scale 0.8 mm
  projector white 3
  verify {
    robot at (0.8 mm, 0) heading 90 deg for 5000 s
    expect all returns to start within 20 um
  }
}",
    );
    let e = &b.verification.expectations;
    assert!(e.iter().all(|e| e.passed), "{e:?}");
    // 2 pi R / k with k = 20 um/s / white 3.
    let period = 2.0 * std::f64::consts::PI * 800.0 / (20.0 / 3.0);
    assert!((period - 754.0).abs() < 0.1);
    let rows: Vec<_> = b
        .verification
        .laws
        .iter()
        .filter(|l| l.law.contains("returns after"))
        .collect();
    assert_eq!(rows.len(), 1, "{:?}", b.verification.laws);
    let row = rows[0];
    assert!((row.predicted - period).abs() < 1e-6 * period, "{row:?}");
    assert!(
        (row.simulated - period).abs() < 1.0,
        "first return at {} s, one period is {period} s",
        row.simulated
    );
    assert!(row.rel_err < 1e-3, "{row:?}");
}

/// Fractions that are not zero never print as `0.00 %`.
#[test]
fn small_fractions_keep_their_digits() {
    let b = build(
        "use lenses
field f {
  rally at (0, 0)
}",
    );
    let s = &b.images.stats;
    assert!(s.dark_fraction > 0.0 && s.dark_fraction < 1e-4, "{s:?}");
    let m = warning(&b, Code::TooDark).expect("a too-dark warning");
    assert!(!m.contains("0.00 %"), "{m}");
    assert!(m.starts_with("0.0004 %"), "{m}");
}

/// Extreme values print compactly, not with 300 digits.
#[test]
fn extreme_values_print_compactly() {
    let b = build(
        "use lenses
field f {
  frame 100 x 100 px
  projector white 1e-300
  stay at (0, 0)
}",
    );
    let d = b
        .warnings
        .iter()
        .find(|d| d.code == Some(Code::Clipped))
        .expect("everything clips");
    assert!(d.message.starts_with("100 %"), "{}", d.message);
    let label = &d.labels[0].text;
    assert_eq!(label, "white is intensity 1e-300");
}

/// A lens the frame cuts: robots cross only part of it.
#[test]
fn a_lens_partly_outside_the_frame_is_a_warning() {
    let b = build(
        "use lenses
field f {
  frame 200 x 200 px
  pixel 5 um
  lens a: turn 90 deg in lens at (0.4 mm, 0) radius 0.2 mm
}",
    );
    let m = warning(&b, Code::PartlyOutsideFrame).expect("a partly-outside warning");
    assert!(m.contains("lens `a`"), "{m}");
    // Wholly inside: no warning.
    let b = build(
        "use lenses
field f {
  frame 200 x 200 px
  pixel 5 um
  lens a: turn 90 deg in lens at (0.2 mm, 0) radius 0.2 mm
}",
    );
    assert!(warning(&b, Code::PartlyOutsideFrame).is_none());
}

/// Speeds in m/s and per minute.
#[test]
fn speeds_take_the_usual_units() {
    for (unit, um_per_s) in [
        ("1 m/s", 1e6),
        ("3 mm/min", 50.0),
        ("120 um/min", 2.0),
        ("20 um/s", 20.0),
    ] {
        let p = common::compile(&format!(
            "use lenses\nfield f {{\n robot speed {unit}\n rally at (0, 0)\n}}\n"
        ));
        let got = p.fields[0].robot.speed_um_per_s;
        assert!((got - um_per_s).abs() < 1e-9 * um_per_s, "{unit}: {got}");
    }
}

/// Regions that share a side do not overlap.
#[test]
fn regions_sharing_a_side_are_not_an_overlap() {
    let p = common::compile(
        "use lenses
field f {
  frame 400 x 400 px
  pixel 5 um
  origin bottom left
  region a {
    boundary polygon (0.1, 0.1) (1.0, 0.1) (1.0, 1.0) (0.1, 1.0) mm
    rally at (0.5 mm, 0.5 mm)
  }
  region b {
    boundary polygon (1.0, 0.1) (1.9, 0.1) (1.9, 1.0) (1.0, 1.0) mm
    rally at (1.5 mm, 0.5 mm)
  }
}",
    );
    let errors = stmc::build::check_field(&p, &p.fields[0]);
    assert!(errors.is_empty(), "{:?}", errors);
}

/// A robot stopped by its time limit before it moved a body width cannot show that
/// a design keeps robots off walls or straight: `no wall contact`, `turned 0` and
/// `none leave frame` held for it at t = 0 and used to pass. With a real run the
/// same expectations pass.
#[test]
fn expectations_on_robots_that_did_not_move_fail() {
    let program = |time: &str, samples: &str| {
        format!(
            "use lenses
field f {{
  frame 200 x 200 px
  pixel 5 um
  robot width 20 um, speed 20 um/s
  region box {{
    boundary polygon (-0.4, -0.4) (0.4, -0.4) (0.4, 0.4) (-0.4, 0.4) mm
    map to disk
  }}
  verify {{
    robot at (-0.2 mm, 0) heading 0 deg for {time}
    {samples}
    expect no wall contact
    expect turned 0 deg within 1 deg
    expect none leaves frame
  }}
}}"
        )
    };
    // Judged on the robot, and on samples of it (`samples 5`).
    for samples in ["", "samples 5"] {
        let short = build(&program("0.001 s", samples));
        for e in &short.verification.expectations {
            assert!(!e.passed, "{samples}: {e:?}");
            assert!(e.detail.contains("would hold at t = 0"), "{samples}: {e:?}");
        }
        // 5 s at about 20 um/s: 100 um, clear of the wall 200 um ahead.
        let long = build(&program("5 s", samples));
        for e in &long.verification.expectations {
            assert!(e.passed, "{samples}: {e:?}");
        }
    }
}
