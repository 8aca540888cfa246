//! `samples N` in a field that varies in time (`Timed::run_samples`): the samples
//! are simulated, finished and judged in parallel, and what comes out (every
//! sample's verdicts, outcome and end time, the kept paths, the expectations'
//! details) is the same bytes whatever the thread count.

mod common;

use stmc::place::FieldModel;
use stmc::verify::Verification;
use stmc::verify::timed::{Frames, Held, render_frames, verify_timed};

/// A relay on a 4 mm field: rally at A for 500 s, then at B (robots at 20 um/s
/// at white, 3.3 mm from A: r shrinks as exp(-t / 164 s), so they come within
/// 40 um of A by the switch and within 60 um of B about 500 s later); three starts, each
/// drawn `samples` times with a heading spread and rotation noise. With
/// `collision`, a `no collision` judges each sample set (sample `j` of every start).
fn relay(samples: usize, collision: bool) -> String {
    let collide = if collision {
        "\n    expect no collision within 5 um"
    } else {
        ""
    };
    format!(
        "use lenses
field f {{
  frame 400 x 400 px
  pixel 10 um
  robot width 20 um, speed 20 um/s
  phase to_a for 500 s {{
    rally at (-0.6 mm, 0)
  }}
  phase to_b {{
    rally at (0.6 mm, 0)
  }}
  verify {{
    robots 3 from (-1.4 mm, -0.2 mm) to (-1.4 mm, 0.2 mm) heading 0 deg for 1100 s
    vary heading 10 deg
    noise rotation 1e-4 rad^2/s
    samples {samples}
    expect at least 50 % visit (-0.6 mm, 0) within 60 um then visit (0.6 mm, 0) within 60 um
    expect at least 10 % arrive within 60 um of (0.6 mm, 0) by 1100 s{collide}
  }}
}}
"
    )
}

/// The field's verification on `threads` threads, as `stmc build` runs it.
fn verify_on(src: &str, threads: usize) -> Verification {
    let program = common::compile(src);
    let field = &program.fields[0];
    let mut base = FieldModel::new(&program, &field.at(0.0).field).unwrap();
    let (specs, gray8, cal) = render_frames(&program, field, &base).unwrap();
    base.outside = cal.white;
    let held = Held(gray8.iter().map(Vec::as_slice).collect());
    let frames = Frames::each(&specs, &held, &cal);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| verify_timed(&program, field, &base, &frames, &|| {}, &|_| {}))
}

/// Everything the report reads of the samples, with every number's bits.
fn printed(v: &Verification) -> String {
    let mut out = String::new();
    for s in &v.sampled {
        out += &format!("{:?}\n", s.samples);
        for d in &s.drawn {
            let paths = [Some(&d.field), d.image.as_ref()];
            for t in paths.into_iter().flatten() {
                let pts: Vec<[u64; 4]> = t
                    .path
                    .iter()
                    .map(|p| [p.t, p.x, p.y, p.heading].map(f64::to_bits))
                    .collect();
                out += &format!("{} {:?} {:?} {pts:?}\n", d.robot, t.outcome, t.end);
            }
        }
    }
    for e in &v.expectations {
        out += &format!("{} {} {}\n", e.text, e.passed, e.detail);
    }
    out
}

#[test]
fn timed_samples_are_the_same_on_one_thread_and_four() {
    for collision in [false, true] {
        let src = relay(14, collision);
        let one = verify_on(&src, 1);
        let four = verify_on(&src, 4);
        let s = &one.sampled[0];
        // Every start's samples, on the field and the image, in order; the first
        // `DRAWN_PER_START` of each kept with their paths.
        assert_eq!(s.samples.len(), 3 * 14);
        assert!(s.samples.iter().all(|x| x.image.is_some()));
        let order: Vec<(usize, usize)> = s.samples.iter().map(|x| (x.robot, x.index)).collect();
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(order, sorted);
        assert_eq!(s.drawn.len(), 3 * 12);
        // The spread and the noise make samples differ: not one path copied.
        let ends: std::collections::HashSet<u64> = s
            .drawn
            .iter()
            .map(|d| d.image.as_ref().unwrap().end.x.to_bits())
            .collect();
        assert_eq!(ends.len(), s.drawn.len());
        assert_eq!(printed(&one), printed(&four), "collision: {collision}");
    }
}
