//! Robot populations end to end: `vary`, `noise`, `samples`, verdicts on fractions.

mod common;

use stmc::verify::simulate::Outcome;

const RALLY: &str = "use lenses
field rs {
  frame 400 x 400 px
  pixel 5 um
  robot width 20 um, speed 20 um/s
  rally at (0, 0) scale 1 mm
  verify {
    robot at (0.6 mm, 0.8 mm) heading 233.130102354 deg for 1200 s
    POPULATION
    expect at least 90 % arrive within 50 um
  }
}
";

fn rally(population: &str) -> stmc::build::Built {
    common::build_first(&RALLY.replace("POPULATION", population))
}

#[test]
fn samples_without_variation_are_the_nominal_robot_bit_for_bit() {
    for population in [
        "samples 5",
        "vary speed 0 %, heading 0 deg, start 0 um, turn bias 0 %\n noise rotation 0 rad^2/s\n samples 5",
    ] {
        let b = rally(population);
        let v = &b.verification;
        let nominal = &v.robots[0];
        let s = &v.sampled[0];
        assert_eq!(s.samples.len(), 5);
        for x in &s.samples {
            assert_eq!(x.field.outcome, nominal.field.outcome);
            assert_eq!(x.field.t_end.to_bits(), nominal.field.t_end.to_bits());
            let image = x.image.as_ref().unwrap();
            assert_eq!(image.t_end.to_bits(), nominal.image.t_end.to_bits());
        }
        for d in &s.drawn {
            assert_eq!(d.field.path.len(), nominal.field.path.len());
            for (p, q) in d.field.path.iter().zip(&nominal.field.path) {
                assert_eq!(
                    [
                        p.t.to_bits(),
                        p.x.to_bits(),
                        p.y.to_bits(),
                        p.heading.to_bits()
                    ],
                    [
                        q.t.to_bits(),
                        q.x.to_bits(),
                        q.y.to_bits(),
                        q.heading.to_bits()
                    ]
                );
            }
        }
    }
}

#[test]
fn speed_variation_gives_the_arrival_time_law() {
    // Heading straight at the rally point: r = r0 exp(-k t / R), arrival at r1 after
    // t = R ln(r0 / r1) / k. The speed factor f ~ N(1, 0.1) scales k, so
    // t = t0 / f, and the q quantile of t is t0 / (1 + 0.1 z_(1-q)).
    let b = rally("model geodesic\n vary speed 10 %\n samples 400");
    let v = &b.verification;
    let nominal = &v.robots[0].field;
    assert_eq!(nominal.outcome, Outcome::Arrived);
    let white = b.report.intensity.stats.white;
    let k = 20.0 / white;
    let t0 = 1000.0 * (1000.0f64 / 50.0).ln() / k;
    assert!(
        (nominal.t_end - t0).abs() < 1e-4 * t0,
        "{} vs {t0}",
        nominal.t_end
    );
    let entry = &b.report.robots[0];
    let a = entry.arrival_s.as_ref().expect("arrival times");
    let z90 = 1.2815515655;
    // Standard errors at n = 400 (quantile sd sqrt(q (1 - q) / n) / phi(z_q) in z):
    // median 0.063 z = 0.63 % of t, p10 and p90 0.086 z = 0.9 %; bounds 2.5 % and 3 %.
    let close =
        |got: f64, want: f64, tol: f64| assert!((got / want - 1.0).abs() < tol, "{got} vs {want}");
    close(a.median, t0, 0.025);
    close(a.p10, t0 / (1.0 + 0.1 * z90), 0.03);
    close(a.p90, t0 / (1.0 - 0.1 * z90), 0.03);
    assert_eq!(entry.samples[0].n, 400);
    assert_eq!(entry.samples[0].succeeded, 400);
}

#[test]
fn same_seed_same_bytes_other_seed_other_samples_same_statistics() {
    let src = RALLY.replace(
        "POPULATION",
        "vary speed 10 %, heading 30 deg, turn bias 1 %\n noise rotation 2e-4 rad^2/s\n samples 200",
    );
    let build = |seed: u64| {
        let mut p = common::compile(&src);
        for v in &mut p.fields[0].verifies {
            v.seed = seed;
        }
        stmc::build::build_field(&p, &p.fields[0], &|| {}).unwrap()
    };
    let (a, b, c) = (build(0), build(0), build(7));
    assert_eq!(a.report.to_json(), b.report.to_json());
    assert_eq!(
        a.encode(&common::compile(&src).fields[0])[4],
        b.encode(&common::compile(&src).fields[0])[4]
    );
    let (sa, sc) = (&a.verification.sampled[0], &c.verification.sampled[0]);
    let differ = sa
        .samples
        .iter()
        .zip(&sc.samples)
        .filter(|(x, y)| x.field.t_end != y.field.t_end)
        .count();
    assert!(differ > 190, "{differ} of 200 differ");
    // Same population: the fractions agree within their intervals, the medians closely.
    let (ea, ec) = (
        &a.report.robots[0].samples[0],
        &c.report.robots[0].samples[0],
    );
    assert!(
        ea.ci95[0] <= ec.fraction.unwrap() && ec.fraction.unwrap() <= ea.ci95[1],
        "{ea:?} {ec:?}"
    );
    // Medians: the difference of two sample medians has a standard deviation of about
    // sqrt(2) 1.2533 sigma / sqrt(n) (sigma from the interquartile range): 4 of them.
    let arrived = |s: &stmc::verify::sample::Sampled| {
        let mut t: Vec<f64> = s
            .samples
            .iter()
            .filter(|x| x.field.outcome == Outcome::Arrived)
            .map(|x| x.field.t_end)
            .collect();
        t.sort_by(f64::total_cmp);
        t
    };
    let (ta, tc) = (arrived(sa), arrived(sc));
    let q = stmc::verify::sample::quantile;
    let sigma = (q(&ta, 0.75) - q(&ta, 0.25)) / 1.349;
    let sd = 2f64.sqrt() * 1.2533 * sigma / (ta.len() as f64).sqrt();
    let (ma, mc) = (
        a.report.robots[0].arrival_s.as_ref().unwrap().median,
        c.report.robots[0].arrival_s.as_ref().unwrap().median,
    );
    assert_eq!(ma, q(&ta, 0.5));
    assert!((ma - mc).abs() < 4.0 * sd, "{ma} vs {mc} (sd {sd})");
    assert!(q(&tc, 0.5) == mc);
}

#[test]
fn fractions_decide_and_confidence_asks_for_the_lower_bound() {
    // Heading spread 60 deg about the direct line. A point robot at angle a0 off it
    // arrives after t0 / cos a0 (t0 = 211.3 s straight in), so within 1200 s iff
    // |a0| < acos(t0 / 1200) = 79.86 deg: p = P(|z| < 79.86 / 60) = 0.8168.
    let b = common::build_first(&RALLY.replace(
        "POPULATION\n    expect at least 90 % arrive within 50 um",
        "model geodesic\n vary heading 60 deg\n samples 300
    expect at least 70 % arrive within 50 um
    expect at least 70 % arrive within 50 um with confidence 95 %
    expect at least 80 % arrive within 50 um with confidence 99 %
    expect at least 90 % arrive within 50 um",
    ));
    let t0 = b.verification.robots[0].field.t_end;
    let p = {
        // 2 Phi(x) - 1 = erf(x / sqrt 2), x = acos(t0 / 1200) / 60 deg; by Simpson.
        let x = (t0 / 1200.0).acos() / 60f64.to_radians();
        let n = 1000;
        let h = x / n as f64;
        let phi = |z: f64| (-z * z / 2.0).exp() / (2.0 * std::f64::consts::PI).sqrt();
        let s: f64 = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * phi(i as f64 * h)
            })
            .sum();
        2.0 * s * h / 3.0
    };
    assert!((p - 0.8168).abs() < 2e-3, "{p}");
    let e = &b.verification.expectations;
    let entry = &b.report.robots[0].samples[0];
    let f = entry.fraction.unwrap();
    // The binomial standard deviation at n = 300 is 2.2 %.
    assert!(
        (f - p).abs() < 3.0 * (p * (1.0 - p) / 300.0).sqrt(),
        "{entry:?} vs {p}"
    );
    assert!(entry.ci95[0] < p && p < entry.ci95[1]);
    assert!(e[0].passed && e[1].passed, "{e:?}");
    // The 99 % interval's lower bound lies below 80 %: not shown at that confidence.
    assert!(!e[2].passed, "{:?}", e[2]);
    assert!(!e[3].passed);
    assert!(e[1].detail.contains("95 % CI"), "{}", e[1].detail);
    assert!(
        e[2].detail.contains("lower bound at 99.0 % confidence"),
        "{}",
        e[2].detail
    );
}

#[test]
fn partitions_merge_into_the_unsharded_report_byte_for_byte() {
    // Two sampled blocks (one judged on the field only, so its samples skip the
    // image) and a nominal one; 3 starts x 7 samples and 2 x 5, so that 7 parts
    // leave some starts without a sample in some parts.
    let src = "use lenses
field rs {
  frame 400 x 400 px
  pixel 5 um
  robot width 20 um, speed 20 um/s, vary speed 10 %
  rally at (0, 0) scale 1 mm
  verify a {
    robots 3 from (0.6 mm, 0.8 mm) to (0.8 mm, 0.6 mm) heading 225 deg for 600 s
    vary heading 30 deg, turn bias 1 %
    noise rotation 1e-4 rad^2/s
    samples 7
    expect at least 60 % arrive within 50 um with confidence 90 %
    expect none leaves frame
  }
  verify nominal {
    robot at (0.6 mm, 0.8 mm) heading 233.13 deg for 600 s
    expect arrive within 50 um
  }
  verify b {
    robots 2 at (-0.6 mm, 0.8 mm) heading -53.13 deg for 600 s
    samples 5
    expect on field all arrive within 50 um
  }
}
";
    let build_both = |partition: Option<[u64; 2]>| {
        let mut p = common::compile(src);
        for v in &mut p.fields[0].verifies {
            v.partition = partition;
        }
        let report = stmc::build::build_field(&p, &p.fields[0], &|| {})
            .unwrap()
            .report;
        (report.to_json(), stmc::report::markdown::render(&report))
    };
    let build = |partition: Option<[u64; 2]>| build_both(partition).0;
    let (whole, whole_md) = build_both(None);
    assert!(!whole.contains("\"partition\""));
    assert!(whole_md.contains("## Expectations: "), "{whole_md}");
    for n in [1u64, 2, 3, 7] {
        let built: Vec<(String, String, String)> = (1..=n)
            .rev()
            .map(|k| {
                let (json, md) = build_both(Some([k, n]));
                (format!("part {k}/{n}"), json, md)
            })
            .collect();
        let parts: Vec<(String, String)> = built
            .iter()
            .map(|(k, j, _)| (k.clone(), j.clone()))
            .collect();
        if n > 1 {
            // a part alone is not the whole: its samples decide other details
            assert_ne!(parts[0].1, whole);
            assert!(built.iter().any(|b| b.2 != whole_md), "{n} parts");
        }
        let merged = stmc::report::partial::merge(&parts).unwrap();
        assert_eq!(merged.json, whole, "{n} parts");
        assert_eq!(merged.markdown, whole_md, "{n} parts");
        assert_eq!(merged.expectations.len(), 4);
    }
    // Incomplete or mixed sets are refused.
    let p1 = build(Some([1, 2]));
    let err = |parts: &[(&str, &str)]| {
        let v: Vec<(String, String)> = parts
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        stmc::report::partial::merge(&v).err().unwrap()
    };
    assert!(err(&[("a", &p1)]).contains("part 2/2 is missing"));
    assert!(err(&[("a", &p1), ("b", &p1)]).contains("both part 1/2"));
    assert!(err(&[("a", &whole)]).contains("not a partial report"));
    let reseeded = {
        let mut p = common::compile(src);
        for v in &mut p.fields[0].verifies {
            v.partition = Some([2, 2]);
            v.seed = 9;
        }
        stmc::build::build_field(&p, &p.fields[0], &|| {})
            .unwrap()
            .report
            .to_json()
    };
    assert!(err(&[("a", &p1), ("b", &reseeded)]).contains("different streams"));
    let other = build(Some([2, 3]));
    assert!(err(&[("a", &p1), ("b", &other)]).contains("is part 2/3, but a is of 2 parts"));
}

#[test]
fn sensitivity_finds_the_heading_tolerance_over_the_same_draws() {
    // Point robots in a rally field arrive iff t0 / cos(a0) <= T, so with only the
    // heading varied sample j arrives iff sigma |z_j| <= a* = acos(t0 / T). `at least
    // 80 %` then holds up to sigma_e = a* / |z|_(m), the m-th smallest of the draws'
    // |z| (m = 32 of 40): the bisection must bracket that edge.
    let src = "use lenses
field sens {
  frame 400 x 400 px
  pixel 5 um
  robot width 20 um, speed 20 um/s
  rally at (0, 0) scale 1 mm
  verify {
    model geodesic
    robot at (0.6 mm, 0.8 mm) heading 233.130102354 deg for 600 s
    vary heading 40 deg, speed 5 %
    samples 40
    expect on field at least 80 % arrive within 50 um
  }
}
";
    let b = common::build_first(src);
    let p = common::compile(src);
    let field = &p.fields[0];
    let s =
        stmc::verify::sensitivity::analyse(field, &b.model, &b.images.gray8, &b.images.calibration);
    let e = &s.blocks[0].expectations[0];
    let heading = e
        .quantities
        .iter()
        .find(|r| r.quantity == "heading")
        .unwrap();
    let v = &field.verifies[0];
    let mut z: Vec<f64> = (0..40u64)
        .map(|j| {
            let mut rng =
                stmc::verify::rng::Rng::new(stmc::verify::rng::derive(v.stream, &[0, 0, j]));
            stmc::verify::variation::Draw::new(&mut rng).heading.abs()
        })
        .collect();
    z.sort_by(f64::total_cmp);
    let t0 = b.verification.robots[0].field.t_end;
    let a_star = (t0 / 600.0).acos().to_degrees();
    let edge = a_star / z[31];
    let alone = z.iter().filter(|&&x| 40.0 * x <= a_star).count() as f64 / 40.0;
    assert_eq!(heading.fraction_alone, alone);
    let tol = heading.tolerance.unwrap();
    // (Judged on the field only: on the 8-bit image the arrival times differ.)
    // The bracket starts at [0, 40] deg (or doubles from 40): its 1/64 is at most 1.25 deg.
    assert!(tol <= edge + 1e-6 && edge - tol < 1.25, "{tol} vs {edge}");
    assert!(!heading.tolerance_at_least);
    // The speed spread alone loses nothing here: the heading hurts most.
    assert_eq!(e.hurts_most, Some("heading"));
}

#[test]
fn the_progress_bar_counts_a_sample_ok_when_it_meets_every_judged_expectation() {
    use stmc::verify::sample::SampleResult;
    use stmc::verify::simulate::Outcome;
    use stmc::verify::ticks::sample_ok;
    let src = "use lenses
field ok {
  frame 200 x 200 px
  pixel 5 um
  robot width 20 um, speed 20 um/s
  rally at (0, 0) scale 1 mm
  verify {
    robot at (0.3 mm, 0.3 mm) heading 225 deg for 100 s
    samples 3
    expect at least 60 % arrive within 50 um
    expect none leaves frame
    expect on image at most 10 % arrive within 20 um of (0.5 mm, 0.5 mm)
  }
}
";
    let p = common::compile(src);
    let v = &p.fields[0].verifies[0];
    let r = |outcome: Outcome, holds: [bool; 3], still: bool| SampleResult {
        outcome,
        t_end: 10.0,
        holds: holds.to_vec(),
        still,
    };
    // Arrived at the rally point, did not leave the frame, not at (0.5, 0.5) mm.
    let good = r(Outcome::Arrived, [true, false, false], false);
    assert!(sample_ok(v, &good, Some(&good)));
    assert!(sample_ok(v, &good, None), "not simulated on the image");
    // The `none` predicate holding is a failure, on either place.
    let left = r(Outcome::LeftFrame, [false, true, false], false);
    assert!(!sample_ok(v, &left, Some(&good)));
    assert!(!sample_ok(v, &good, Some(&left)));
    // `on image`: reaching (0.5, 0.5) mm on the field alone does not count.
    let there = r(Outcome::Arrived, [true, false, true], false);
    assert!(sample_ok(v, &there, Some(&good)));
    assert!(!sample_ok(v, &good, Some(&there)));
    // Unknown outcomes count against every expectation.
    let failed = r(
        Outcome::Failed(ode::dopri::Status::MaxSteps),
        [true, false, false],
        false,
    );
    assert!(!sample_ok(v, &failed, Some(&good)));
    let still = r(Outcome::Timeout, [true, false, false], true);
    assert!(!sample_ok(v, &still, Some(&good)));
}

/// A straight corridor mapped to a strip with a rally at its far end: a region
/// field, read through the table when a block has many robots (`verify::tabulated`).
const CORRIDOR: &str = "use lenses
field l {
  frame 400 x 200 px
  pixel 5 um
  robot width 20 um, speed 20 um/s
  region corridor {
    boundary polygon (-0.9, -0.2) (0.9, -0.2) (0.9, 0.2) (-0.9, 0.2) mm
    map to strip ends 0, 2
    rally at (0.6 mm, 0 mm)
  }
  verify {
    robot at (-0.6 mm, 0.05 mm) heading 10 deg for 200 s
    POPULATION
    expect no wall contact
  }
}
";

#[test]
fn samples_read_the_table_the_nominal_robots_read() {
    // 1 start and 20 samples: 21 robots, so the block reads the corridor through the
    // table; with no spread every sample is the nominal robot bit for bit, and both
    // agree with the exact map (a build of the robot alone, which maps its own
    // points) within the table's checked error.
    let tabled = common::build_first(&CORRIDOR.replace("POPULATION", "samples 20"));
    let exact = common::build_first(&CORRIDOR.replace("POPULATION", ""));
    let nominal = &tabled.verification.robots[0].field;
    let reference = &exact.verification.robots[0].field;
    assert_eq!(nominal.outcome, reference.outcome);
    assert!(
        nominal.path_length > 500.0,
        "{:?} {}",
        nominal.outcome,
        nominal.path_length
    );
    let d = (nominal.end.x - reference.end.x).hypot(nominal.end.y - reference.end.y);
    assert!(d < 1e-3, "table vs exact map: {d:e} um");
    assert!(d > 0.0, "the same bits: was the table read at all?");
    let s = &tabled.verification.sampled[0];
    assert_eq!(s.samples.len(), 20);
    for x in &s.samples {
        assert_eq!(x.field.outcome, nominal.outcome);
        assert_eq!(x.field.t_end.to_bits(), nominal.t_end.to_bits());
    }
    for x in &s.drawn {
        assert_eq!(x.field.end.x.to_bits(), nominal.end.x.to_bits());
        assert_eq!(x.field.end.y.to_bits(), nominal.end.y.to_bits());
    }
}

/// Steps per sample allowed below: with the cut cells (`verify::clipped_cell`) these
/// 8 samples took 171 to 799 accepted steps. With four-node cells one of them slid
/// along a wall on the drive's jumps to the step limit (100 000), and the 8 took
/// 50 s instead of 0.7 s.
const MAZE_STEPS_PER_SAMPLE: usize = 1_500;

#[test]
fn varied_maze_samples_do_not_slide_along_walls() {
    // The maze's first robot with the realistic variation of `examples/maze.stm`'s
    // robustness block, on the analytic field only, for the first 2000 s: its 40 um
    // cells reach beyond the walls of the 0.4 mm corridor whenever a sample drifts
    // within 28 um of one.
    let maze =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/maze.stm")).unwrap();
    let head = &maze[..maze.find("  # Three robots").unwrap()];
    let src = format!(
        "{head}  verify {{
    robot at (-2.0 mm, -1.6 mm) heading 0 deg for 2000 s
    vary speed 10 %, turn bias 1 %, heading 2 deg, start 10 um
    noise rotation 2.3e-5 rad^2/s
    samples 8
    expect on field no wall contact
  }}
}}
"
    );
    let built = common::build_first(&src);
    let s = &built.verification.sampled[0];
    assert_eq!(s.samples.len(), 8);
    for x in &s.samples {
        assert!(
            !matches!(x.field.outcome, Outcome::Failed(_)),
            "{:?}",
            x.field.outcome
        );
    }
    let steps: Vec<usize> = s.drawn.iter().map(|d| d.field.steps).collect();
    assert_eq!(steps.len(), 8);
    assert!(
        steps.iter().all(|&n| n <= MAZE_STEPS_PER_SAMPLE),
        "{steps:?}"
    );
}
