//! When the field changes: the pieces a robot's run is cut into. On the analytic
//! field, one piece per phase occurrence, cut again where its fade ends (so every
//! `Timeline::switches` time is a piece boundary); on the image, one piece per
//! frame shown, the sequence looping through a `cycle` as the projector does.

use crate::resolve::time::{FrameSpec, Timeline};

/// A stretch of time over which the analytic field is one phase's (and, during
/// a fade, blends from another's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    pub start_s: f64,
    pub end_s: f64,
    /// Index into `Timeline::phases`; `None` for a field without phases.
    pub phase: Option<usize>,
    /// During a fade: the phase faded from, the fade's start and length.
    pub fading_from: Option<(Option<usize>, f64, f64)>,
}

/// The analytic pieces covering `[0, end)`.
pub fn pieces(tl: &Timeline, end: f64) -> Vec<Piece> {
    let occ = tl.occurrences(end);
    let mut out = Vec::new();
    for (k, o) in occ.iter().enumerate() {
        let fade = o.phase.map_or(0.0, |p| tl.phases[p].fade_in_s);
        let mut from = o.start_s;
        if fade > 0.0 && k > 0 {
            let cut = (o.start_s + fade).min(o.end_s);
            out.push(Piece {
                start_s: o.start_s,
                end_s: cut,
                phase: o.phase,
                fading_from: Some((occ[k - 1].phase, o.start_s, fade)),
            });
            from = cut;
        }
        if from < o.end_s {
            out.push(Piece {
                start_s: from,
                end_s: o.end_s,
                phase: o.phase,
                fading_from: None,
            });
        }
    }
    out
}

/// The frames shown over `[0, end)`: `(start, end, frame index)` in order. A
/// sequence with a cycle loops the cycle's frames; without one the last frame
/// holds.
pub fn schedule(tl: &Timeline, specs: &[FrameSpec], end: f64) -> Vec<(f64, f64, usize)> {
    let mut out: Vec<(f64, f64, usize)> = specs
        .iter()
        .map(|s| {
            (
                s.start_s,
                s.duration_s.map_or(f64::INFINITY, |d| s.start_s + d),
                s.index,
            )
        })
        .collect();
    let Some(&(_, last_end, _)) = out.last() else {
        return out;
    };
    if last_end >= end {
        return out;
    }
    // Past the sequence's end the projector replays the cycle's loop from its
    // start (`Timeline::replay`, what `Timeline::shown_at` reads the field at).
    match tl.replay() {
        Some((from, period)) => {
            let cycle: Vec<(f64, f64, usize)> = out
                .iter()
                .copied()
                .filter(|f| f.0 >= from - 1e-9 * period && f.0 < from + period * (1.0 - 1e-9))
                .map(|(a, b, k)| (a, b.min(from + period), k))
                .collect();
            let mut n = 0u64;
            'outer: loop {
                let shift = (last_end - from) + n as f64 * period;
                for &(a, b, k) in &cycle {
                    if a + shift >= end {
                        break 'outer;
                    }
                    out.push((a + shift, b + shift, k));
                }
                n += 1;
            }
        }
        None => out.last_mut().expect("not empty").1 = f64::INFINITY,
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::resolve::time::Phase;
    use crate::source::{FileId, Span};

    fn phase(name: &str, d: Option<f64>, fade: f64) -> Phase {
        Phase {
            name: name.into(),
            start_s: 0.0,
            duration_s: d,
            fade_in_s: fade,
            placements: Vec::new(),
            region_placements: Vec::new(),
            varies: fade > 0.0,
            span: Span::new(FileId(0), 0, 0),
        }
    }

    fn timeline(phases: Vec<Phase>, cycle_from: Option<usize>) -> Timeline {
        Timeline {
            background: None,
            phases,
            cycle_from,
            frames_per_s: Some(1.0),
            frames_span: None,
            varies: false,
            horizon_s: 0.0,
        }
    }

    #[test]
    fn pieces_end_at_every_switch() {
        let tl = timeline(
            vec![phase("a", Some(10.0), 0.0), phase("b", None, 4.0)],
            None,
        );
        let p = pieces(&tl, 30.0);
        let ends: Vec<(f64, f64)> = p.iter().map(|p| (p.start_s, p.end_s)).collect();
        assert_eq!(ends, vec![(0.0, 10.0), (10.0, 14.0), (14.0, f64::INFINITY)]);
        assert_eq!(p[1].fading_from, Some((Some(0), 10.0, 4.0)));
        assert_eq!(p[2].fading_from, None);
        let cuts: Vec<f64> = p.iter().skip(1).map(|p| p.start_s).collect();
        assert_eq!(cuts, tl.switches(30.0));
    }

    #[test]
    fn a_cycle_loops_its_frames() {
        let tl = timeline(
            vec![
                phase("a", Some(5.0), 0.0),
                phase("b", Some(2.0), 0.0),
                phase("c", Some(3.0), 0.0),
            ],
            Some(1),
        );
        let spec = |index, start_s, d| FrameSpec {
            index,
            start_s,
            duration_s: Some(d),
            phase: Some(index),
            sample_s: start_s,
        };
        let specs = [spec(0, 0.0, 5.0), spec(1, 5.0, 2.0), spec(2, 7.0, 3.0)];
        let mut tl = tl;
        tl.horizon_s = 10.0;
        let s = schedule(&tl, &specs, 16.0);
        assert_eq!(
            s,
            vec![
                (0.0, 5.0, 0),
                (5.0, 7.0, 1),
                (7.0, 10.0, 2),
                (10.0, 12.0, 1),
                (12.0, 15.0, 2),
                (15.0, 17.0, 1)
            ]
        );
        // Without a cycle the last frame holds.
        let mut tl = timeline(tl.phases.clone(), None);
        tl.horizon_s = 10.0;
        let s = schedule(&tl, &specs, 16.0);
        assert_eq!(s.last(), Some(&(7.0, f64::INFINITY, 2)));
    }
}
