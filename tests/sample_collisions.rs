//! `no collision` in a block with `samples`: judged on sample sets (the k-th
//! sample of every start), each sample against the others of its set.

mod common;

/// Two robots on a plain field (with `extra` lines), head-on along lines `30 um`
/// apart, each start drawn within `vary start 10 um`: straight paths at one
/// speed, so the two of a set pass at exactly the distance between their lines,
/// `|y_b - y_a|`.
fn head_on(extra: &str) -> String {
    format!(
        "field f {{
  frame 3 mm x 2 mm{extra}
  verify {{
    robot at (-1 mm, 0) heading 0 deg for 300 s
    robot at (1 mm, 30 um) heading 180 deg for 300 s
    vary start 10 um
    samples 40
    expect no collision within 20 um
  }}
}}
"
    )
}

#[test]
fn a_sample_collides_exactly_when_its_set_partner_passes_within_d() {
    sets_judged_by_their_gaps(&head_on(""));
}

/// The same in time: the whole field modulated (paths unchanged, both robots of a
/// set at the same speed at the same time, so they still pass `|y_b - y_a|` apart).
#[test]
fn a_sample_collides_exactly_when_its_set_partner_passes_within_d_in_time() {
    sets_judged_by_their_gaps(&head_on(
        "\n  background 1 + 0.5 * sin(2 * pi * t / 100 s)\n  frames 1 per s",
    ));
}

fn sets_judged_by_their_gaps(src: &str) {
    let b = common::build_first(src);
    let v = &b.verification;
    let s = &v.sampled[0];
    assert_eq!(s.samples.len(), 80);
    // The nominal robots pass 30 um apart: clear. Judging them (as before sets)
    // would pass; some sets pass nearer.
    let sample = |robot: usize, index: usize| {
        s.samples
            .iter()
            .find(|x| x.robot == robot && x.index == index)
            .unwrap()
    };
    let start_y = |robot: usize, k: usize| {
        let d: Vec<_> = s.drawn.iter().filter(|d| d.robot == robot).collect();
        d[k].field.path[0].y
    };
    let (mut clear, mut collided) = (0, 0);
    for k in 0..stmc::verify::sample::DRAWN_PER_START {
        let gap = (start_y(1, k) - start_y(0, k)).abs();
        // Within the grid's 1 % of D of the threshold a pass is undecided (and
        // counts as a collision): skip those.
        if (gap - 20.0).abs() < 0.5 {
            continue;
        }
        let want = gap > 20.0;
        for robot in [0, 1] {
            let x = sample(robot, k);
            assert_eq!(x.field.holds[0], want, "set {k}: gap {gap} um");
            assert_eq!(
                x.image.as_ref().unwrap().holds[0],
                want,
                "set {k}: gap {gap}"
            );
        }
        if want {
            clear += 1;
        } else {
            collided += 1;
        }
    }
    assert!(
        clear > 0 && collided > 0,
        "{clear} clear, {collided} collided"
    );
    // Both of a set share its verdict, and the quantifier counts samples.
    for k in 0..40 {
        assert_eq!(
            sample(0, k).field.holds,
            sample(1, k).field.holds,
            "set {k}"
        );
    }
    let holding = s.samples.iter().filter(|x| x.field.holds[0]).count();
    assert!(holding < 80);
    let e = &v.expectations[0];
    assert!(!e.passed, "{}", e.detail);
    assert!(
        e.detail
            .starts_with(&format!("{holding}/80 samples on the field")),
        "{}",
        e.detail
    );
}

#[test]
fn collision_sets_are_partitioned_whole_and_merge_into_the_whole_run() {
    let build = |partition: Option<[u64; 2]>| {
        let mut p = common::compile(&head_on(""));
        p.fields[0].verifies[0].partition = partition;
        let built = stmc::build::build_field(&p, &p.fields[0], &|| {}).unwrap();
        let sets: Vec<usize> = built.verification.sampled[0]
            .samples
            .iter()
            .map(|x| x.index)
            .collect();
        (built.report.to_json(), sets)
    };
    let (whole, _) = build(None);
    for n in [2u64, 3] {
        let parts: Vec<(String, String)> = (1..=n)
            .map(|k| {
                let (json, sets) = build(Some([k, n]));
                // Part k has both robots of each of its sets.
                for j in &sets {
                    assert_eq!(*j as u64 % n, k - 1);
                    assert_eq!(sets.iter().filter(|i| *i == j).count(), 2);
                }
                (format!("part {k}/{n}"), json)
            })
            .collect();
        let merged = stmc::report::partial::merge(&parts).unwrap();
        assert_eq!(merged.json, whole, "{n} parts");
    }
}
