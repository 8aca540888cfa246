//! The language of time (docs/language.md, "Time"): what `t`, phases, cycles,
//! fades and `frames` resolve to. Each figure is derived by hand from the program.

mod common;

use stmc::eval::fold::value_at;
use stmc::resolve::program::{ExpectKind, Field};
use stmc::resolve::time::Timeline;

fn timeline(f: &Field) -> &Timeline {
    f.timeline.as_ref().expect("a time-varying field")
}

const RELAY: &str = "use lenses
field relay {
  frame 3 mm x 2 mm
  phase a for 300 s {
    rally at (-1 mm, 0)
  }
  fade 20 s
  phase b {
    rally at (1 mm, 0)
  }
  frames 2 per s
  verify {
    robots 3 from (-1.2 mm, -0.5 mm) to (1.2 mm, 0.5 mm) heading 0 deg for 900 s
    expect visit (-1 mm, 0) within 50 um then visit (1 mm, 0) within 50 um
    expect all arrive within 50 um of (1 mm, 0) by 900 s
    expect no collision within 20 um
  }
}
";

#[test]
fn phases_play_in_order_and_fade() {
    let p = common::compile(RELAY);
    let f = &p.fields[0];
    let tl = timeline(f);
    assert!(f.placements.is_empty());
    let names: Vec<&str> = tl.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["a", "b"]);
    assert_eq!(tl.phases[0].start_s, 0.0);
    assert_eq!(tl.phases[1].start_s, 300.0);
    assert_eq!(tl.phases[0].duration_s, Some(300.0));
    assert_eq!(tl.phases[1].duration_s, None);
    assert_eq!(tl.phases[1].fade_in_s, 20.0);
    assert_eq!(tl.phases[1].placements[0].centre, [1000.0, 0.0]);
    // Only the fade varies: phase a is one frame, b is sampled at 2 frames/s over
    // its fade, then one frame to the end.
    assert!(!tl.phases[0].varies && !tl.phases[1].varies && tl.varies);
    assert_eq!(tl.frames_per_s, Some(2.0));
    assert_eq!(tl.cycle_from, None);
    // Open last phase: the longest robot run.
    assert_eq!(tl.horizon_s, 900.0);
    let frames = tl.frames();
    assert_eq!(frames.len(), 1 + 20 * 2 + 1);
    let last = frames.last().unwrap();
    assert_eq!((last.start_s, last.duration_s), (320.0, None));
    assert!(f.at(last.sample_s).fading_from.is_none());
    assert!(f.at(frames[40].sample_s).fading_from.is_some());
    let e = &f.verifies[0].expects;
    match &e[0].kind {
        ExpectKind::Visit { stops } => {
            assert_eq!(stops.len(), 2);
            assert_eq!(stops[0].point, [-1000.0, 0.0]);
            assert_eq!(stops[1].point, [1000.0, 0.0]);
            assert_eq!(stops[1].within_um, 50.0);
        }
        k => panic!("{k:?}"),
    }
    assert_eq!(
        e[1].kind,
        ExpectKind::Arrive {
            within_um: 50.0,
            target: [1000.0, 0.0],
            by_s: Some(900.0)
        }
    );
    assert_eq!(e[2].kind, ExpectKind::NoCollision { within_um: 20.0 });
    // Halfway through the fade the field shows b, faded from a with weight 1/2.
    let shown = f.at(310.0);
    assert_eq!(shown.field.placements[0].centre, [1000.0, 0.0]);
    let (from, w) = shown.fading_from.expect("fading");
    assert_eq!(from.placements[0].centre, [-1000.0, 0.0]);
    assert!((w - 0.5).abs() < 1e-12);
}

#[test]
fn moving_placements_and_background_read_t() {
    let p = common::compile(
        "use lenses
field moving {
  frame 3 mm x 2 mm
  background 1 + 0.5 * sin(2 * pi * t / 60 s)
  rally at (-1 mm + 2 um/s * t, 0)
  lens l: turn 90 deg in lens at (0, 0) radius (0.3 mm + 1 um/s * t) rotate (10 deg/s * t)
  frames 4 per s for 60 s
}
",
    );
    let f = &p.fields[0];
    let tl = timeline(f);
    assert!(tl.phases.is_empty() && tl.varies);
    assert_eq!(tl.horizon_s, 60.0);
    assert_eq!(tl.frames().len(), 240);
    // Static values are those at t = 0.
    assert_eq!(f.background, 1.0);
    assert_eq!(f.placements[0].centre, [-1000.0, 0.0]);
    let bg = tl.background.as_ref().unwrap();
    assert!((value_at(bg, 15.0) - 1.5).abs() < 1e-12);
    let [cx, cy] = f.placements[0].motion.centre.as_ref().unwrap();
    assert!((value_at(cx, 10.0) - -980.0).abs() < 1e-9);
    assert_eq!(value_at(cy, 10.0), 0.0);
    let lens = &f.placements[1];
    assert!(lens.motion.centre.is_none() && lens.motion.args.is_none());
    let rot = lens.motion.rotation.as_ref().unwrap();
    assert!((value_at(rot, 9.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    assert!((value_at(lens.motion.size.as_ref().unwrap(), 100.0) - 400.0).abs() < 1e-9);
    let shown = f.at(10.0);
    assert!((shown.field.placements[0].centre[0] - -980.0).abs() < 1e-9);
    assert!(
        (shown.field.background - (1.0 + 0.5 * (std::f64::consts::PI / 3.0).sin())).abs() < 1e-12
    );
}

#[test]
fn a_cycle_repeats_after_the_phases_before_it() {
    let p = common::compile(
        "use lenses
field blink {
  frame 3 mm x 2 mm
  phase warmup for 10 s {
    rally at (0, 0)
  }
  cycle {
    phase left for 3 s {
      lens l: turn 90 deg in lens at (-0.5 mm, 0) radius 0.3 mm
    }
    phase right for 2 s {
      lens l: turn 90 deg in lens at (0.5 mm, 0) radius 0.3 mm
    }
  }
}
",
    );
    let tl = timeline(&p.fields[0]);
    assert_eq!(tl.cycle_from, Some(1));
    assert_eq!(tl.cycle_period(), Some(5.0));
    let starts: Vec<f64> = tl.phases.iter().map(|p| p.start_s).collect();
    assert_eq!(starts, [0.0, 10.0, 13.0]);
    // One pass through the cycle after the phases before it; nothing varies.
    assert_eq!(tl.horizon_s, 15.0);
    assert!(!tl.varies && tl.frames_per_s.is_none());
    assert_eq!(tl.frames().len(), 3);
    assert_eq!(
        p.fields[0].at(17.0).field.placements[0].centre,
        [-500.0, 0.0]
    );
}

#[test]
fn a_metric_body_that_reads_t_varies() {
    let p = common::compile(
        "metric pulse(period: time) = intensity 1 + 0.5 * sin(2 * pi * t / period)
field pulsing {
  frame 2 mm x 2 mm
  pulse(30 s) at (0, 0)
  frames 2 per s for 30 s
}
",
    );
    let f = &p.fields[0];
    assert!(f.placements[0].motion.is_static());
    assert_eq!(f.placements[0].args, [30.0]);
    let tl = timeline(f);
    assert!(tl.varies);
    assert_eq!(tl.frames().len(), 60);
    assert_eq!(f.at(7.5).field.placements[0].at_s, 7.5);
}

#[test]
fn region_phases_add_virtual_placements() {
    let p = common::compile(
        "use lenses
field gated {
  frame 4 mm x 2 mm
  region hall {
    boundary polygon (-1.5, -0.5) (1.5, -0.5) (1.5, 0.5) (-1.5, 0.5) mm
    map to rectangle corners 0, 1, 2, 3
    phase open {
      rally at virtual (0.5, 0.5)
    }
  }
  phase closed for 60 s {
  }
  phase open {
  }
}
",
    );
    let f = &p.fields[0];
    let tl = timeline(f);
    assert_eq!(tl.phases[0].region_placements.len(), 1);
    assert!(tl.phases[0].region_placements[0].is_empty());
    assert_eq!(tl.phases[1].region_placements[0].len(), 1);
    assert!(tl.phases[1].region_placements[0][0].centre_is_virtual);
    assert!(!tl.varies);
    assert!(f.regions[0].placements.is_empty());
}

#[test]
fn a_static_field_has_no_timeline() {
    let p = common::compile(
        "use lenses
field still {
  frame 3 mm x 2 mm
  rally at (0, 0)
}
",
    );
    assert!(p.fields[0].timeline.is_none());
    assert!(p.fields[0].placements[0].motion.is_static());
}

#[test]
fn arrive_defaults_to_the_one_rally_of_the_sequence() {
    // The rally is placed in the second phase only; the first has a lens. No
    // verify block runs into the open phase's start, so the horizon is one frame
    // (1 s without a rate) past it.
    let p = common::compile(
        "use lenses
field late {
  frame 3 mm x 2 mm
  phase warmup for 30 s {
    lens l: turn 90 deg in lens at (-0.5 mm, 0) radius 0.3 mm
  }
  phase go {
    rally at (0.5 mm, 0.25 mm)
  }
  verify {
    robot at (-1 mm, 0.5 mm) heading 0 deg for 20 s
    expect arrive within 50 um
  }
}
",
    );
    let f = &p.fields[0];
    match f.verifies[0].expects[0].kind {
        ExpectKind::Arrive { target, by_s, .. } => {
            assert_eq!(target, [500.0, 250.0]);
            assert_eq!(by_s, None);
        }
        ref k => panic!("{k:?}"),
    }
    let tl = timeline(f);
    assert!(!tl.varies);
    assert_eq!(tl.horizon_s, 31.0);
    let frames = tl.frames();
    assert_eq!(frames.len(), 2);
    assert_eq!(frames[1].duration_s, None);
}

#[test]
fn a_cycle_bounded_by_for_repeats_and_fades_each_time() {
    // `fade` at the end of the cycle fades its first phase in every time it
    // starts after another (never at t = 0).
    let p = common::compile(
        "use lenses
field blink {
  frame 3 mm x 2 mm
  cycle {
    phase on for 10 s {
      rally at (0, 0)
    }
    phase off for 10 s {
      rally at (1 mm, 0)
    }
    fade 4 s
  }
  frames 1 per s for 100 s
}
",
    );
    let f = &p.fields[0];
    let tl = timeline(f);
    assert_eq!(tl.cycle_from, Some(0));
    assert_eq!(tl.phases[0].fade_in_s, 4.0);
    assert!(!tl.phases[0].varies && !tl.phases[1].varies);
    assert_eq!(tl.horizon_s, 100.0);
    // Five passes: `on` at t = 0 one frame (nothing fades); after that sampled at
    // 1 frame/s over its 4 s fade, then one frame; `off` one frame.
    let frames = tl.frames();
    assert_eq!(frames.len(), (1 + 1) + 4 * (4 + 1 + 1));
    let starts: Vec<f64> = frames[..8].iter().map(|s| s.start_s).collect();
    assert_eq!(starts, [0.0, 10.0, 20.0, 21.0, 22.0, 23.0, 24.0, 30.0]);
    // Rendered once each: `on` unfaded (at 0 and after every fade), `off`, and the
    // 4 x 4 fading frames.
    let distinct = stmc::emit::sequence::Distinct::of(f, tl, &frames);
    assert_eq!(distinct.first.len(), 2 + 16);
    assert_eq!(distinct.image_of[6], distinct.image_of[0]);
    assert!(f.at(1.0).fading_from.is_none());
    let (from, w) = f.at(21.0).fading_from.expect("fading in again");
    assert_eq!(from.placements[0].centre, [1000.0, 0.0]);
    assert!((w - 0.25).abs() < 1e-12);
}

/// The diagnostics' codes of a program.
fn codes(src: &str) -> Vec<&'static str> {
    let mut sources = stmc::source::Sources::new();
    let out = stmc::resolve::resolve_bytes(
        &mut sources,
        "test.stm",
        None,
        src.as_bytes().to_vec(),
        &stmc::resolve::SearchPath::default(),
    );
    out.diagnostics
        .iter()
        .filter_map(|d| d.code.map(|c| c.as_str()))
        .collect()
}

#[test]
fn no_collision_with_samples_needs_two_starts() {
    // A sample set has one robot per start: one start with 100 samples has no
    // pair to judge; with several starts the sets are judged without a warning.
    let block = |robots: &str| {
        format!(
            "use lenses\nfield f {{\n frame 3 mm x 2 mm\n rally at (1 mm, 0)\n verify {{\n  {robots} heading 0 deg for 100 s\n  vary heading 2 deg\n  samples 100\n  expect no collision within 20 um\n }}\n}}\n"
        )
    };
    let one = codes(&block("robot at (-1 mm, 0)"));
    assert!(one.contains(&"stm::time::collision-alone"), "{one:?}");
    let three = codes(&block("robots 3 from (-1 mm, -0.5 mm) to (-1 mm, 0.5 mm)"));
    assert!(three.is_empty(), "{three:?}");
}

/// A horizon far shorter than a frame still has its one frame (it had none, and
/// the build panicked on the empty sequence).
#[test]
fn a_horizon_shorter_than_a_frame_has_one_frame() {
    for horizon in ["1e-12 s", "0.1 s", "0.5 s"] {
        let p = common::compile(&format!(
            "use lenses
field f {{
  frame 1 mm x 1 mm
  pixel 20 um
  rally at (-0.2 mm + 1 um/s * t, 0)
  frames 2 per s for {horizon}
}}
"
        ));
        let tl = timeline(&p.fields[0]);
        let frames = tl.frames();
        assert_eq!(frames.len(), 1, "{horizon}");
        assert_eq!(frames[0].start_s, 0.0);
        assert_eq!(frames[0].duration_s, Some(tl.horizon_s), "{horizon}");
    }
}

/// A frame rate may be per minute: `frames 30 per min` is half a frame a second.
#[test]
fn a_frame_rate_per_minute_is_per_sixty_seconds() {
    let p = common::compile(
        "use lenses
field f {
  frame 1 mm x 1 mm
  pixel 20 um
  rally at (-0.2 mm + 1 um/s * t, 0)
  frames 30 per min for 10 s
}
",
    );
    let tl = timeline(&p.fields[0]);
    assert_eq!(tl.frames_per_s, Some(0.5));
    assert_eq!(tl.frames().len(), 5);
}

/// `for T` that ends the sequence inside a cycle's first pass: the last frame is
/// shown only to the horizon, and the frame index loops the stretch the projector
/// (and verification, `Timeline::shown_at`) replays, not the whole cycle.
#[test]
fn a_sequence_cut_inside_a_cycle_loops_what_it_shows() {
    let p = common::compile(
        "use lenses
field blink {
  frame 3 mm x 2 mm
  frames 1 per s for 30 s
  cycle {
    phase on for 20 s { rally at (0, 0) }
    phase off for 20 s { }
  }
}
",
    );
    let f = &p.fields[0];
    let tl = timeline(f);
    assert_eq!(tl.horizon_s, 30.0);
    let frames = tl.frames();
    let shown: Vec<(f64, Option<f64>)> = frames.iter().map(|s| (s.start_s, s.duration_s)).collect();
    assert_eq!(shown, [(0.0, Some(20.0)), (20.0, Some(10.0))]);
    assert_eq!(tl.replay(), Some((0.0, 30.0)));
    let index = stmc::emit::sequence::FramesIndex::new(f, tl, &frames, 1.0);
    let lp = index.loop_from.expect("a cycle loops");
    assert_eq!((lp.frame, lp.start_s, lp.period_s), (0, 0.0, 30.0));
    // Past the end the projector replays from the start: t = 35 s shows t = 5 s.
    assert_eq!(tl.shown_at(35.0), 5.0);
}
