//! The exact laws of fields that vary in time (issue 12, docs/physics.md "Fields in
//! time"): time rescaling, phase changes, a moving rally target, and the
//! expectations judged over time (`visit … then …`, `arrive … by`, `no collision`).
//! Until the language has time, the IR is built by hand: a static program is
//! resolved, then its field is given a `Timeline`, motions or a background over `t`.

mod common;

use std::f64::consts::PI;

use stmc::ir::{BinOp, Builtin, Code, Local};
use stmc::place::FieldModel;
use stmc::resolve::program::{ExpectKind, Field, Judged, Placed, Program, Visit};
use stmc::resolve::time::{Phase, Timeline};
use stmc::verify::robot::Model;
use stmc::verify::run::RobotRun;
use stmc::verify::scene::{Scene, Tracked};
use stmc::verify::simulate::{Outcome, Pose, SimOptions, Trajectory, simulate};
use stmc::verify::timed::{Frames, Held, TimedField, render_frames, verify_timed};
use stmc::verify::{ExpectResult, Verification};

fn c(v: f64) -> Code {
    Code::Const(v)
}
fn t() -> Code {
    Code::Local(Local::T)
}
fn bin(op: BinOp, a: Code, b: Code) -> Code {
    Code::Bin(op, Box::new(a), Box::new(b))
}

/// A 4 mm square field (400 px of 10 um), background 1, with `body` inside.
fn program(robot: &str, body: &str) -> Program {
    common::compile(&format!(
        "use lenses\nfield f {{\n frame 400 x 400 px\n pixel 10 um\n robot {robot}\n background 1\n {body}\n}}\n"
    ))
}

fn phase(name: &str, start: f64, d: Option<f64>, placements: Vec<Placed>) -> Phase {
    Phase {
        name: name.into(),
        start_s: start,
        duration_s: d,
        fade_in_s: 0.0,
        placements,
        region_placements: Vec::new(),
        varies: false,
        span: stmc::source::Span::new(stmc::source::FileId(0), 0, 0),
    }
}

fn timeline(phases: Vec<Phase>, fps: Option<f64>, varies: bool, horizon: f64) -> Timeline {
    Timeline {
        background: None,
        phases,
        cycle_from: None,
        frames_per_s: fps,
        frames_span: None,
        varies,
        horizon_s: horizon,
    }
}

/// Tight integration, dense output, no frame or stall: for the laws.
fn tight(t_max: f64) -> SimOptions {
    let mut o = SimOptions {
        t_max,
        frame: None,
        stall_speed: None,
        ..SimOptions::default()
    };
    o.ode.rtol = 1e-12;
    o.ode.atol = 1e-12;
    o.ode.dense = true;
    o
}

fn at(tr: &Trajectory, s: f64) -> Pose {
    tr.sample(s).expect("dense output")
}

/// Build frames and verify a time-varying field as `stmc build` will.
fn verify(program: &Program, field: &Field) -> Verification {
    let mut base = FieldModel::new(program, field).expect("places");
    let (specs, gray8, cal) = render_frames(program, field, &base).expect("frames");
    base.outside = cal.white;
    let held = Held(gray8.iter().map(Vec::as_slice).collect());
    let frames = Frames::each(&specs, &held, &cal);
    verify_timed(program, field, &base, &frames, &|| {}, &|_| {})
}

#[test]
fn time_rescaling_law_positions_match_at_equal_tau() {
    // I(x, t) = s(t) I(x), s = 1 + 0.5 sin(2 pi t / P) > 0: the path is the static
    // one at tau = int_0^t s = t + P / (4 pi) (1 - cos(2 pi t / P)).
    let p = program("width 20 um, speed 10 um/s", "rally at (0, 0) scale 1 mm");
    let period = 20.0;
    let s_code = bin(
        BinOp::Add,
        c(1.0),
        bin(
            BinOp::Mul,
            c(0.5),
            Code::Call(
                Builtin::Sin,
                vec![bin(BinOp::Mul, c(2.0 * PI / period), t())],
            ),
        ),
    );
    let tau = |s: f64| s + period / (4.0 * PI) * (1.0 - (2.0 * PI * s / period).cos());
    let static_field = &p.fields[0];
    let mut field = static_field.clone();
    let mut tl = timeline(Vec::new(), Some(1.0), true, 60.0);
    tl.background = Some(s_code);
    field.timeline = Some(tl);
    let base = FieldModel::new(&p, &field).unwrap();
    let t_end = 60.0;
    let timed = TimedField::new(&p, &field, &base, t_end).unwrap();
    let still = FieldModel::new(&p, static_field).unwrap();
    let start = Pose {
        x: 1500.0,
        y: 300.0,
        heading: PI + 0.5,
    };
    for robot in [Model::geodesic(10.0), Model::finite(10.0, 10.0)] {
        let moving = timed.simulate(&robot, start, &tight(t_end));
        assert_eq!(moving.outcome, Outcome::Timeout);
        let reference = simulate(&Tracked::new(&still), &robot, start, &tight(tau(t_end)));
        let mut worst: f64 = 0.0;
        for k in 1..=60 {
            let s = t_end * k as f64 / 60.0;
            let (a, b) = (at(&moving, s), at(&reference, tau(s)));
            let err = (a.x - b.x).hypot(a.y - b.y) / a.x.hypot(a.y);
            worst = worst.max(err);
            assert!(err < 1e-8, "{robot:?} t = {s}: relative error {err:e}");
        }
        eprintln!(
            "{:?}: worst relative position error {worst:.1e}",
            robot.kind
        );
        // The timing did change: at equal t the two are far apart.
        let (a, b) = (at(&moving, 30.0), at(&reference, 30.0));
        assert!((a.x - b.x).hypot(a.y - b.y) > 10.0, "{a:?} {b:?}");
    }
}

/// The relay's two static fields: a rally at A, and one at B.
fn relay_programs(robot: &str, verify: &str) -> (Program, Program) {
    let a = program(
        robot,
        &format!("rally at (-800 um, 0) scale 1 mm\n verify {{\n{verify}\n }}"),
    );
    let b = program(
        robot,
        &format!("rally at (800 um, 0) scale 1 mm\n verify {{\n{verify}\n }}"),
    );
    (a, b)
}

/// Rally at A for `t_switch` s, then at B until the end.
fn relay_field(a: &Program, b: &Program, t_switch: f64, horizon: f64) -> Field {
    let mut field = a.fields[0].clone();
    let pa = field.placements.remove(0);
    let pb = b.fields[0].placements[0].clone();
    field.timeline = Some(timeline(
        vec![
            phase("a", 0.0, Some(t_switch), vec![pa]),
            phase("b", t_switch, None, vec![pb]),
        ],
        None,
        false,
        horizon,
    ));
    field
}

#[test]
fn a_phase_change_is_a_clean_restart_from_the_state_at_the_switch() {
    let starts = "  robot at (-1.9 mm, 100 um) heading 0 deg for 200 s\n  robot at (1 mm, -1.5 mm) heading 45 deg for 200 s\n  expect all turned 0 deg within 100000 deg";
    let (a, b) = relay_programs("width 20 um, speed 100 um/s", starts);
    let t_switch = 60.0;
    let field = relay_field(&a, &b, t_switch, 200.0);
    let mut base = FieldModel::new(&a, &field).unwrap();
    let (specs, gray8, cal) = render_frames(&a, &field, &base).unwrap();
    assert_eq!(specs.len(), 2);
    base.outside = cal.white;
    let held = Held(gray8.iter().map(Vec::as_slice).collect());
    let frames = Frames::each(&specs, &held, &cal);
    let v = verify_timed(&a, &field, &base, &frames, &|| {}, &|_| {});
    assert_eq!(v.robots.len(), 2);
    // The static first-phase field and its image (the sequence's frame 0, the
    // sequence's calibration), and the second phase's field.
    let static_a = &a.fields[0];
    let block = &static_a.verifies[0];
    let model_a = FieldModel::new(&a, static_a).unwrap();
    let model_b = FieldModel::new(&b, &b.fields[0]).unwrap();
    let image_a = stmc::verify::image_field::ImageField::new(static_a, &gray8[0], &cal);
    let image_b = stmc::verify::image_field::ImageField::new(static_a, &gray8[1], &cal);
    let robot = stmc::verify::run::robot_model(static_a, &cal, block.model);
    for r in &v.robots {
        let opts = stmc::verify::run::options(static_a, block, r.duration_s);
        // The restart takes its own steps: equal to the integration's accuracy,
        // 1e-6 um on the analytic field, 1e-2 um on the image (piecewise bilinear:
        // its kinks at pixel edges are crossed inside different steps).
        let on: [(&Trajectory, &dyn Scene, &dyn Scene, f64); 2] = [
            (
                &r.field,
                &Tracked::new(&model_a),
                &Tracked::new(&model_b),
                1e-6,
            ),
            (&r.image, &image_a, &image_b, 1e-2),
        ];
        for (k, (timed, first, second, tol)) in on.into_iter().enumerate() {
            // Image robots step as on any image (`run::image_options`).
            let opts = if k == 1 {
                stmc::verify::run::image_options(static_a, &robot, &opts)
            } else {
                opts.clone()
            };
            let before = simulate(first, &robot, r.start, &opts);
            let n = timed.path.iter().filter(|q| q.t < t_switch).count();
            assert!(n > 3, "{n} steps before the switch");
            if timed.t_end < t_switch {
                // Its run ended before the switch: all of it is the static run.
                assert_eq!(timed.path, before.path, "robot {}", r.id);
                assert_eq!(timed.outcome, before.outcome);
                continue;
            }
            // Bit for bit: every step before the switch is the static field's.
            assert_eq!(&timed.path[..n], &before.path[..n], "robot {}", r.id);
            // At the switch, the state it had; then the second phase's field from
            // there.
            let at_switch = timed.path[n];
            assert_eq!(at_switch.t, t_switch);
            let from = Pose {
                x: at_switch.x,
                y: at_switch.y,
                heading: at_switch.heading,
            };
            let mut o = opts.clone();
            o.t_max = r.duration_s - t_switch;
            let after = simulate(second, &robot, from, &o);
            assert_eq!(timed.outcome, after.outcome);
            let (p, q) = (timed.end, after.end);
            let d = (p.x - q.x).hypot(p.y - q.y);
            eprintln!("robot {}: end {:?} vs restart {:?}: {d:.2e} um", r.id, p, q);
            assert!(d < tol, "robot {}: {p:?} vs {q:?}", r.id);
            assert!((timed.t_end - (t_switch + after.t_end)).abs() < 1e-9);
            // And the second phase drew it to B (rather than A).
            assert!(
                (p.x - 800.0).hypot(p.y) < 0.25 * (p.x + 800.0).hypot(p.y),
                "{p:?}"
            );
        }
    }
}

#[test]
fn robots_trail_a_moving_rally_target_at_u_r_over_k() {
    // I = |z - P(t)| / R, P = (u t, 0): the trailing distance r* = u R / k.
    let (u, r_scale, k) = (2.0, 1000.0, 10.0);
    let r_star = u * r_scale / k;
    let p = program("width 20 um, speed 10 um/s", "rally at (0, 0) scale 1 mm");
    let mut field = p.fields[0].clone();
    field.placements[0].motion.centre = Some([bin(BinOp::Mul, c(u), t()), c(0.0)]);
    // Long enough for the slowest mode (the heading's) to decay below 1e-6.
    let t_end = 6000.0;
    field.timeline = Some(timeline(Vec::new(), Some(1.0), true, t_end));
    let base = FieldModel::new(&p, &field).unwrap();
    let timed = TimedField::new(&p, &field, &base, t_end).unwrap();
    for start in [
        Pose {
            x: -500.0,
            y: 300.0,
            heading: 0.0,
        },
        Pose {
            x: 300.0,
            y: -200.0,
            heading: 3.0,
        },
    ] {
        let tr = timed.simulate(&Model::geodesic(k), start, &tight(t_end));
        assert_eq!(tr.outcome, Outcome::Timeout);
        let target = [u * t_end, 0.0];
        let r = (tr.end.x - target[0]).hypot(tr.end.y - target[1]);
        let heading = tr.end.heading.sin().atan2(tr.end.heading.cos());
        eprintln!("from {start:?}: r = {r} (r* = {r_star}), heading {heading:e}");
        assert!(
            ((r - r_star) / r_star).abs() < 1e-6,
            "r = {r}, r* = {r_star}"
        );
        assert!(heading.abs() < 1e-6, "heading {heading}");
        // Behind it: trailing along u.
        assert!((tr.end.x - (target[0] - r_star)).abs() < 1e-6 * r_star);
    }
}

#[test]
fn arriving_closer_than_the_trailing_distance_fails() {
    // As above, verified as a build does (frames every 10 s), over 1500 s: at
    // P(1500 s) within 0.9 r* fails, within 1.1 r* holds (on the field).
    let (u, t_end) = (2.0, 1500.0);
    let p = program(
        "width 20 um, speed 50 um/s",
        "rally at (0, 0) scale 1 mm\n verify {\n  robot at (-1 mm, -700 um) heading 0 deg for 1500 s\n  expect all arrive within 10 um\n  expect all arrive within 10 um\n }",
    );
    let mut field = p.fields[0].clone();
    field.placements[0].motion.centre = Some([bin(BinOp::Mul, c(u), t()), c(-1000.0)]);
    field.extent_um = [-2000.0, 4000.0, -2000.0, 2000.0];
    field.width_px = 600;
    field.timeline = Some(timeline(Vec::new(), Some(0.1), true, t_end));
    // The robot's speed factor is the sequence's white (unknown here): r* is read
    // off the field run, and must be u R / k with that k.
    let end_target = [u * t_end, -1000.0];
    let mut v = verify(&p, &{
        let mut f = field.clone();
        f.verifies[0].expects.clear();
        f
    });
    let run = v.robots.remove(0);
    let white = 50.0
        / stmc::verify::run::robot_model(&field, &cal_of(&p, &field), field.verifies[0].model).k;
    let r_star = u * 1000.0 * white / 50.0;
    let r_end = (run.field.end.x - end_target[0]).hypot(run.field.end.y - end_target[1]);
    // Near the limit (its exactness is the test above; here the heading's slow
    // mode has not quite decayed): within 1 %.
    assert!(
        ((r_end - r_star) / r_star).abs() < 1e-2,
        "{r_end} vs r* {r_star}"
    );
    for (within, pass) in [(0.9 * r_star, false), (1.1 * r_star, true)] {
        let mut f = field.clone();
        for e in &mut f.verifies[0].expects {
            e.kind = ExpectKind::Arrive {
                within_um: within,
                target: end_target,
                by_s: None,
            };
            e.on = Judged::Field;
        }
        let v = verify(&p, &f);
        assert_eq!(v.expectations[0].passed, pass, "{:?}", v.expectations[0]);
    }
}

/// The calibration the frames of `field` get.
fn cal_of(p: &Program, field: &Field) -> stmc::projector::Calibration {
    let base = FieldModel::new(p, field).unwrap();
    render_frames(p, field, &base).unwrap().2
}

fn expectation(v: &Verification, k: usize) -> &ExpectResult {
    &v.expectations[k]
}

#[test]
fn relay_visits_in_order_and_arrives_by() {
    // Rally at A (-800, 0) for 200 s, then at B (800, 0): a robot visits A, then B.
    let (a, b) = relay_programs(
        "width 20 um, speed 100 um/s",
        "  robot at (-1.9 mm, 100 um) heading 0 deg for 600 s\n  robot at (-1.9 mm, -200 um) heading 10 deg for 600 s\n  expect all turned 0 deg within 5 deg",
    );
    let mut field = relay_field(&a, &b, 200.0, 600.0);
    let template = field.verifies[0].expects[0].clone();
    let stop = |x: f64| Visit {
        point: [x, 0.0],
        within_um: 50.0,
        span: template.span,
    };
    let kinds = [
        ExpectKind::Visit {
            stops: vec![stop(-800.0), stop(800.0)],
        },
        ExpectKind::Visit {
            stops: vec![stop(800.0), stop(-800.0)],
        },
        ExpectKind::Arrive {
            within_um: 50.0,
            target: [800.0, 0.0],
            by_s: Some(550.0),
        },
        ExpectKind::Arrive {
            within_um: 50.0,
            target: [800.0, 0.0],
            by_s: Some(210.0),
        },
    ];
    field.verifies[0].expects = kinds
        .iter()
        .map(|k| {
            let mut e = template.clone();
            e.kind = k.clone();
            e
        })
        .collect();
    let v = verify(&a, &field);
    for (k, want) in [(0, true), (1, false), (2, true), (3, false)] {
        let e = expectation(&v, k);
        assert_eq!(e.passed, want, "expectation {k}: {e:?}");
    }
    // The times of the visits: A before the switch, B after it.
    for r in &v.robots {
        for t in [&r.field, &r.image] {
            let times =
                stmc::verify::visit::visit_times(t, &[([-800.0, 0.0], 50.0), ([800.0, 0.0], 50.0)]);
            let (ta, tb) = (times[0].unwrap(), times[1].unwrap());
            assert!(ta < 200.0 && tb > 200.0 && tb < 550.0, "{ta} {tb}");
            // At its visit time the robot is exactly 50 um from the stop.
            let p = t.sample(ta).unwrap();
            assert!(((p.x + 800.0).hypot(p.y) - 50.0).abs() < 1e-6, "{p:?}");
        }
    }
}

fn straight_runs(starts: &str, expect: ExpectKind) -> (Vec<RobotRun>, Vec<ExpectResult>) {
    // Uniform light: every robot drives straight at 10 um/s.
    let p = program(
        "width 20 um, speed 10 um/s",
        &format!("verify {{\n{starts}\n  expect all turned 0 deg within 5 deg\n }}"),
    );
    let mut field = p.fields[0].clone();
    field.verifies[0].expects[0].kind = expect;
    let built = stmc::build::build_field(&p, &field, &|| {}).expect("builds");
    (built.verification.robots, built.verification.expectations)
}

#[test]
fn no_collision_is_about_the_same_time() {
    let d = ExpectKind::NoCollision { within_um: 20.0 };
    // Both reach the origin at t = 50 s.
    let (_, e) = straight_runs(
        "  robot at (-500 um, 0) heading 0 deg for 100 s\n  robot at (0, -500 um) heading 90 deg for 100 s",
        d.clone(),
    );
    assert!(!e[0].passed, "{:?}", e[0]);
    // The second 100 s later along the same line: its path crosses the first's,
    // never at the same time (closest 707 um).
    let (_, e) = straight_runs(
        "  robot at (-500 um, 0) heading 0 deg for 100 s\n  robot at (0, -1500 um) heading 90 deg for 100 s",
        d.clone(),
    );
    assert!(e[0].passed, "{:?}", e[0]);
    // Side by side 20.5 um apart: clear; 19.5 um: a collision.
    let (_, e) = straight_runs(
        "  robot at (0, 0) heading 0 deg for 100 s\n  robot at (0, 20.5 um) heading 0 deg for 100 s",
        d.clone(),
    );
    assert!(e[0].passed, "{:?}", e[0]);
    let (_, e) = straight_runs(
        "  robot at (0, 0) heading 0 deg for 100 s\n  robot at (0, 19.5 um) heading 0 deg for 100 s",
        d,
    );
    assert!(!e[0].passed, "{:?}", e[0]);
}

#[test]
fn visits_on_a_static_field_are_judged_inside_steps() {
    let stop = |y: f64, within: f64| Visit {
        point: [0.0, y],
        within_um: within,
        span: stmc::source::Span::new(stmc::source::FileId(0), 0, 0),
    };
    let start = "  robot at (-500 um, 0) heading 0 deg for 100 s";
    let (runs, e) = straight_runs(
        start,
        ExpectKind::Visit {
            stops: vec![stop(15.0, 20.0)],
        },
    );
    assert!(e[0].passed, "{:?}", e[0]);
    // Entered where the line meets the disk: x = -sqrt(20^2 - 15^2), at t = (500 + x) / 10.
    let tv = stmc::verify::visit::visit_times(&runs[0].field, &[([0.0, 15.0], 20.0)])[0].unwrap();
    assert!((tv - (500.0 - 175f64.sqrt()) / 10.0).abs() < 1e-6, "{tv}");
    let (_, e) = straight_runs(
        start,
        ExpectKind::Visit {
            stops: vec![stop(25.0, 20.0)],
        },
    );
    assert!(!e[0].passed, "{:?}", e[0]);
    // Then: the second stop must come after the first.
    let at = |x: f64| Visit {
        point: [x, 0.0],
        within_um: 10.0,
        span: stop(0.0, 0.0).span,
    };
    let (_, e) = straight_runs(
        start,
        ExpectKind::Visit {
            stops: vec![at(-300.0), at(300.0)],
        },
    );
    assert!(e[0].passed, "{:?}", e[0]);
    let (_, e) = straight_runs(
        start,
        ExpectKind::Visit {
            stops: vec![at(300.0), at(-300.0)],
        },
    );
    assert!(!e[0].passed, "{:?}", e[0]);
}

#[test]
fn the_report_has_the_phases_and_each_robots_visit_times() {
    let (a, b) = relay_programs(
        "width 20 um, speed 100 um/s",
        "  robot at (-1.9 mm, 100 um) heading 0 deg for 600 s\n  expect all turned 0 deg within 5 deg",
    );
    let mut field = relay_field(&a, &b, 200.0, 600.0);
    let e = &mut field.verifies[0].expects[0];
    e.text =
        "expect all visit (-800 um, 0) within 50 um then visit (800 um, 0) within 50 um".into();
    e.kind = ExpectKind::Visit {
        stops: [-800.0, 800.0]
            .iter()
            .map(|&x| Visit {
                point: [x, 0.0],
                within_um: 50.0,
                span: e.span,
            })
            .collect(),
    };
    let v = verify(&a, &field);
    assert!(v.expectations[0].passed, "{:?}", v.expectations[0]);
    let stats = common::build_first(
        "use lenses\nfield f {\n frame 40 x 40 px\n pixel 10 um\n rally at (0, 0) scale 1 mm\n}\n",
    )
    .images
    .stats;
    let r = stmc::report::Report::new(&field, stats, Vec::new(), Vec::new(), &v, Vec::new());
    let json: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
    let phases = json["phases"].as_array().expect("phases");
    assert_eq!(phases.len(), 2);
    assert_eq!(phases[0]["name"], "a");
    assert_eq!(phases[0]["duration_s"], 200.0);
    assert_eq!(phases[1]["start_s"], 200.0);
    assert!(phases[1].get("duration_s").is_none());
    let at = json["robots"][0]["visits"][0]["at_s"]
        .as_array()
        .expect("visits");
    let (ta, tb) = (at[0].as_f64().unwrap(), at[1].as_f64().unwrap());
    assert!(ta < 200.0 && tb > 200.0, "{ta} {tb}");
    let md = stmc::report::markdown::render(&r);
    assert!(md.contains("## Phases"), "{md}");
    assert!(md.contains("| b | 200 | until the end | 0 |"), "{md}");
    assert!(md.contains("## Visits"), "{md}");
    assert!(md.contains(", then "), "{md}");
}

#[test]
fn a_robot_stalled_in_the_dark_waits_for_the_next_phase() {
    // Phase `hold` puts the rally point on a point robot's start, a pixel centre: no
    // light there on the field or on the image (gray 0), so it stalls at once. A
    // static field would keep it there for ever; here the rally moves to B at 50 s
    // and the robot must set off then, on both, and get within 50 um of B (2 mm
    // east, 6 deg off its heading: not along a row of pixel centres, where the
    // image's gradient has a kink; speeds are 100 um/s at white, about 3 mm from B
    // in the far corners: r shrinks as exp(-t / 30 s), within 50 um after 120 s).
    let p = common::compile(
        "use lenses\nfield f {\n frame 400 x 400 px\n pixel 10 um\n robot width 20 um, speed 100 um/s\n phase hold for 50 s {\n  rally at (-1005 um, -5 um)\n }\n phase go {\n  rally at (995 um, 200 um)\n }\n verify {\n  model geodesic\n  robot at (-1005 um, -5 um) heading 0 deg for 200 s\n  expect all visit (995 um, 200 um) within 50 um\n }\n}\n",
    );
    let field = &p.fields[0];
    let v = verify(&p, field);
    let e = expectation(&v, 0);
    assert!(e.passed, "{e:?}");
    for t in [&v.robots[0].field, &v.robots[0].image] {
        // Still until the switch, then on its way east.
        let before = t.sample(49.0).unwrap();
        assert_eq!((before.x, before.y), (-1005.0, -5.0), "{:?}", t.outcome);
        assert!(t.sample(60.0).unwrap().x > -1005.0 + 10.0);
    }
}

#[test]
fn a_robot_stalled_in_a_varying_piece_sets_off_when_the_light_returns() {
    // Uniform light b(t) = max(0, cos(2 pi t / 100 s)), no phases: one piece that
    // varies throughout, dark from 25 s to 75 s. A point robot heading east stalls
    // where k b falls below the stall speed (b < 1e-6, 16 us before 25 s) and must
    // set off again when the light returns (16 us after 75 s), not wait for the
    // piece's end (here the run's end, which would leave it stalled at 25 s).
    // Then x(t) = x0 + k int_0^t b, less the light of the dark spell's edges
    // (under 1e-9 um): 2 k 100 / (2 pi) = 318 um by t = 100 s.
    let p = common::compile(
        "use lenses\nfield f {\n frame 400 x 400 px\n pixel 10 um\n robot width 20 um, speed 10 um/s\n background max(0, cos(2 * pi * t / 100 s))\n frames 1 per s\n verify {\n  model geodesic\n  robot at (-1000 um, 0) heading 0 deg for 100 s\n  expect all visit (-700 um, 0) within 5 um\n }\n}\n",
    );
    let field = &p.fields[0];
    let base = FieldModel::new(&p, &field.at(0.0).field).unwrap();
    let timed = TimedField::new(&p, field, &base, 100.0).unwrap();
    let k = 10.0;
    let mut o = tight(100.0);
    o.stall_speed = Some(1e-6 * k);
    let start = Pose {
        x: -1000.0,
        y: 0.0,
        heading: 0.0,
    };
    let tr = timed.simulate(&Model::geodesic(k), start, &o);
    assert_eq!(tr.outcome, Outcome::Timeout, "ended at {} s", tr.t_end);
    assert_eq!(tr.t_end, 100.0);
    let w = 100.0 / (2.0 * PI);
    let x = |s: f64| {
        let sin = (s / w).sin();
        -1000.0
            + k * w
                * if s <= 25.0 {
                    sin
                } else if s <= 75.0 {
                    1.0
                } else {
                    2.0 + sin
                }
    };
    for s in [10.0, 24.9, 50.0, 75.1, 90.0, 100.0] {
        let a = at(&tr, s);
        assert!((a.x - x(s)).abs() < 1e-6, "t = {s}: {} vs {}", a.x, x(s));
        assert!(a.y.abs() < 1e-9, "{a:?}");
    }
}

/// The S-bend of `examples/corridor.stm` with a rally at its exit, `phases` after
/// the region, and `n` robots in its first leg for 200 s.
fn bend(phases: &str, n: usize) -> Program {
    common::compile(&format!(
        "use lenses\nfield f {{\n frame 1280 x 800 px\n pixel 5 um\n robot width 40 um, speed 20 um/s\n region s_bend {{\n  boundary polygon\n   (-2.8, -1.45) (2.85, -1.45) (2.85, 0.25) (-2.35, 0.25) (-2.35, 0.95) (2.8, 0.95)\n   (2.8, 1.45) (-2.85, 1.45) (-2.85, -0.25) (2.35, -0.25) (2.35, -0.95) (-2.8, -0.95) mm\n  map to strip ends 0, 6\n  rally at (2.6 mm, 1.2 mm)\n }}\n {phases}\n verify {{\n  robots {n} from (-1.5 mm, -1.3 mm) to (-1.5 mm, -1.1 mm) heading 0 deg for 200 s\n  expect all turned 0 deg within 100000 deg\n }}\n}}\n"
    ))
}

#[test]
fn a_fixed_phase_reads_its_regions_through_the_table_as_a_static_field_would() {
    // 16 robots (`TABLE_MIN_ROBOTS`) in a region: a static field reads the region's
    // light through the checked table (`verify::tabulated`), so a phase in which
    // nothing varies must too, step for step: before the switch at 100 s every
    // field robot's path is the static field's through its own table, bit for bit.
    let n = stmc::verify::tabulated::TABLE_MIN_ROBOTS;
    let timed = bend("phase a for 100 s {\n }\n phase b {\n }", n);
    let still = bend("", n);
    let field = &timed.fields[0];
    let v = verify(&timed, field);
    let static_f = &still.fields[0];
    let block = &static_f.verifies[0];
    let model = FieldModel::new(&still, static_f).unwrap();
    let table = stmc::verify::tabulated::Table::for_robots(
        &model,
        static_f.pixel_grid(),
        stmc::verify::tabulated::robots(static_f),
    );
    let cal = cal_of(&timed, field);
    let robot = stmc::verify::run::robot_model(static_f, &cal, block.model);
    assert_eq!(v.robots.len(), n);
    for r in &v.robots {
        let opts = stmc::verify::run::options(static_f, block, r.duration_s);
        let tab = stmc::verify::tabulated::Tabulated::new(&table, &model);
        let before = simulate(&tab, &robot, r.start, &opts);
        let k = r.field.path.iter().filter(|q| q.t < 100.0).count();
        assert!(k > 3, "{k} steps before the switch");
        assert_eq!(&r.field.path[..k], &before.path[..k], "robot {}", r.id);
    }
}
