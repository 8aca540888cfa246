//! Time in a field: what varies, when each phase plays, and which frames the
//! projector shows. Times are seconds since the field started (`t = 0`).
//!
//! A field without any of this has no `Timeline` and every stage treats it as
//! before. A field with one is, at each instant, a static field: `Field::at(t)`
//! gives it (placements of the phase playing, moving parts evaluated, metric bodies
//! that read `t` bound to it), and during a fade two of them and the weight of
//! the one faded to. The image stages build frames from such snapshots; the
//! simulator reads the field at a robot's own time and stops at `switches`.

use super::program::{Field, Placed};
use crate::eval::fold::value_at;
use crate::ir::Code;
use crate::source::Span;

/// How a placement varies in time. Each code reads `t` (`Local::T`, s) and yields
/// internal units (µm, or virtual units inside a region; rad); `None`: fixed at
/// the placement's static value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Motion {
    pub centre: Option<[Code; 2]>,
    pub rotation: Option<Code>,
    /// Radius (lens) or scale.
    pub size: Option<Code>,
    /// One code per metric argument, when any argument varies.
    pub args: Option<Vec<Code>>,
}

impl Motion {
    pub fn is_static(&self) -> bool {
        self.centre.is_none()
            && self.rotation.is_none()
            && self.size.is_none()
            && self.args.is_none()
    }
}

/// One `phase NAME for D { … }`.
#[derive(Clone, Debug)]
pub struct Phase {
    pub name: String,
    /// When it first starts, s.
    pub start_s: f64,
    /// `for D`; `None`: until the end (only the last phase, outside a cycle).
    pub duration_s: Option<f64>,
    /// `fade D` written before this phase: over its first D seconds the field
    /// blends linearly from the previous phase's intensity to this one's. 0: a cut.
    pub fade_in_s: f64,
    /// Frame-level placements of this phase (besides the field's own, which hold
    /// throughout).
    pub placements: Vec<Placed>,
    /// Per region, in `Field::regions` order: the region's virtual placements
    /// during this phase (besides the region's own).
    pub region_placements: Vec<Vec<Placed>>,
    /// Something in it varies continuously while it plays: a moving placement, a
    /// metric body or the background reading `t`. The fade into it is apart
    /// (`fade_in_s`, [`Timeline::fading_in`]): after the fade such a phase is static.
    pub varies: bool,
    pub span: Span,
}

/// A field's time structure.
#[derive(Clone, Debug)]
pub struct Timeline {
    /// `background` as code over `t`, when it varies (`Field::background` is its
    /// value at `t = 0`).
    pub background: Option<Code>,
    /// The phases in playing order; empty: the field's placements hold throughout.
    pub phases: Vec<Phase>,
    /// `cycle { … }`: the phases from this index on repeat, in order, for ever.
    pub cycle_from: Option<usize>,
    /// `frames N per s`: the rate at which continuously varying parts are sampled.
    pub frames_per_s: Option<f64>,
    pub frames_span: Option<Span>,
    /// Anything varies continuously (with no phases: the field's own placements or
    /// background); such parts need `frames_per_s`.
    pub varies: bool,
    /// Length of the frame sequence, s: the phases' total, one pass through a cycle
    /// after the phases before it, or (an open last phase, no phases) the longest
    /// robot run of the field's verify blocks.
    pub horizon_s: f64,
}

/// One playing of a phase (a cycle's phases play again and again).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Occurrence {
    /// Index into `Timeline::phases`; `None` for a field without phases.
    pub phase: Option<usize>,
    pub start_s: f64,
    /// `f64::INFINITY` for an open last phase.
    pub end_s: f64,
}

/// One image of the sequence the projector plays.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameSpec {
    pub index: usize,
    pub start_s: f64,
    /// `None`: shown until the end (an open last phase that does not vary).
    pub duration_s: Option<f64>,
    pub phase: Option<usize>,
    /// The time whose field the frame shows: the middle of its interval (its start
    /// when open-ended), so a varying field is sampled to second order.
    pub sample_s: f64,
}

impl Timeline {
    /// Period of the cycle, s.
    pub fn cycle_period(&self) -> Option<f64> {
        let from = self.cycle_from?;
        Some(
            self.phases[from..]
                .iter()
                .map(|p| p.duration_s.unwrap_or(0.0))
                .sum(),
        )
    }

    /// Where a cycle's frames loop from, s: the cycle's start, or with a fade into its
    /// first phase, the start of its second pass (the first pass fades in from the
    /// phase before the cycle, or at t = 0 not at all; every later one from the
    /// cycle's last phase, which is what the loop must replay). The sequence runs
    /// one period past it.
    pub fn loop_start_s(&self) -> Option<f64> {
        let from = self.cycle_from?;
        let period = self.cycle_period()?;
        let start: f64 = self.phases[..from]
            .iter()
            .map(|p| p.duration_s.unwrap_or(0.0))
            .sum();
        Some(if self.phases[from].fade_in_s > 0.0 {
            start + period
        } else {
            start
        })
    }

    /// How the sequence goes on past its end (the horizon): `Some((from, period))`
    /// when a cycle's frames loop, replaying `[from, from + period)` again and
    /// again from the horizon on; `None` when the last frame holds.
    pub fn replay(&self) -> Option<(f64, f64)> {
        let from = self.loop_start_s()?;
        let period = self.cycle_period()?.min(self.horizon_s - from);
        (period > 0.0).then_some((from, period))
    }

    /// The time whose field is shown at `t`: `t` itself within the sequence; past
    /// its end what the projector plays then, the cycle's loop replayed
    /// ([`Timeline::replay`]) or, without one, the field as it was at the end
    /// (the last frame holds). A field's expressions of `t` are read at this time,
    /// so a cycle repeats on the analytic field as on the images.
    pub fn shown_at(&self, t: f64) -> f64 {
        let h = self.horizon_s;
        if !(t >= h && h.is_finite()) {
            return t;
        }
        match self.replay() {
            Some((from, period)) => from + (t - h).rem_euclid(period),
            None => h,
        }
    }

    /// The phase occurrences that overlap `[0, end)`, in order.
    pub fn occurrences(&self, end: f64) -> Vec<Occurrence> {
        if self.phases.is_empty() {
            return vec![Occurrence {
                phase: None,
                start_s: 0.0,
                end_s: f64::INFINITY,
            }];
        }
        let mut out = Vec::new();
        let mut t = 0.0;
        let once = self.cycle_from.unwrap_or(self.phases.len());
        for (k, p) in self.phases[..once].iter().enumerate() {
            let e = p.duration_s.map_or(f64::INFINITY, |d| t + d);
            out.push(Occurrence {
                phase: Some(k),
                start_s: t,
                end_s: e,
            });
            t = e;
            if t >= end {
                return out;
            }
        }
        let Some(from) = self.cycle_from else {
            return out;
        };
        // A cycle of zero length would never advance; resolve refuses it.
        if self.cycle_period().is_none_or(|p| p <= 0.0) {
            return out;
        }
        while t < end {
            for (k, p) in self.phases.iter().enumerate().skip(from) {
                let e = t + p.duration_s.unwrap_or(0.0);
                out.push(Occurrence {
                    phase: Some(k),
                    start_s: t,
                    end_s: e,
                });
                t = e;
                if t >= end {
                    break;
                }
            }
        }
        out
    }

    /// The occurrence playing at time `t >= 0` (at a boundary, the one starting).
    pub fn occurrence_at(&self, t: f64) -> Occurrence {
        let occ = self.occurrences(t + f64::EPSILON.max(t.abs() * 1e-15));
        *occ.iter().rev().find(|o| o.start_s <= t).unwrap_or(&occ[0])
    }

    /// Times in `(0, end)` where the field jumps or starts or stops changing (phase
    /// boundaries and fade ends): a robot's integration stops at each, so no step
    /// straddles one.
    pub fn switches(&self, end: f64) -> Vec<f64> {
        let mut out = Vec::new();
        for o in self.occurrences(end) {
            if o.start_s > 0.0 && o.start_s < end {
                out.push(o.start_s);
            }
            if let Some(k) = o.phase {
                let f = self.phases[k].fade_in_s;
                let e = o.start_s + f;
                if f > 0.0 && e > 0.0 && e < end && e < o.end_s {
                    out.push(e);
                }
            }
        }
        out.dedup();
        out
    }

    /// Whether the phase of the `i`-th occurrence (of [`Timeline::occurrences`])
    /// fades in, and for how long: a phase with `fade` does each time it starts,
    /// except at `t = 0` (nothing to fade from).
    pub fn fading_in(&self, i: usize, o: &Occurrence) -> Option<f64> {
        let f = self.phases[o.phase?].fade_in_s;
        (i > 0 && f > 0.0).then_some(f)
    }

    /// Whether the field varies continuously during `o` apart from a fade: the phase
    /// moves by itself, or (no phases) the field does.
    fn moves(&self, o: &Occurrence) -> bool {
        match o.phase {
            Some(k) => self.phases[k].varies,
            None => self.varies,
        }
    }

    /// Whether a time inside occurrence `i` (`o`) falls in its fade.
    pub fn in_fade(&self, i: usize, o: &Occurrence, t: f64) -> bool {
        self.fading_in(i, o).is_some_and(|f| t < o.start_s + f)
    }

    /// The frame sequence: over `[0, horizon_s)`, one frame per phase occurrence
    /// that does not vary, and frames of `1 / frames_per_s` (the last of an
    /// occurrence shorter) in one that does; an occurrence that varies only by its
    /// fade has frames over the fade and one frame for the rest. Phase changes and
    /// fade ends are frame boundaries.
    pub fn frames(&self) -> Vec<FrameSpec> {
        let mut out: Vec<FrameSpec> = Vec::new();
        let horizon = self.horizon_s;
        let rate = self.frames_per_s.filter(|&f| f > 0.0);
        for (i, o) in self.occurrences(horizon).iter().enumerate() {
            let end = o.end_s.min(horizon);
            let fade = self.fading_in(i, o);
            // Where frames at the rate stop: the end, or the fade's end when only
            // the fade varies; a single frame shows the rest.
            let (sampled_to, rest_from) = match (rate, self.moves(o), fade) {
                (Some(_), true, _) => (end, None),
                (Some(_), false, Some(f)) if o.start_s + f < end => {
                    (o.start_s + f, Some(o.start_s + f))
                }
                (Some(_), false, Some(_)) => (end, None),
                _ => (o.start_s, Some(o.start_s)),
            };
            if let Some(f) = rate {
                let step = 1.0 / f;
                let mut k = 0u64;
                loop {
                    let a = o.start_s + k as f64 * step;
                    // (the margin absorbs the rounding of `a`; a stretch shorter
                    // than it still gets its one frame)
                    if a >= sampled_to - 1e-9 * step && (k > 0 || a >= sampled_to) {
                        break;
                    }
                    let b = (o.start_s + (k + 1) as f64 * step).min(sampled_to);
                    out.push(FrameSpec {
                        index: out.len(),
                        start_s: a,
                        duration_s: Some(b - a),
                        phase: o.phase,
                        sample_s: 0.5 * (a + b),
                    });
                    k += 1;
                }
            }
            if let Some(from) = rest_from {
                // Shown to the phase's end, or to the horizon where `for T` cuts it;
                // an open last phase holds until the end.
                let duration = o.end_s.is_finite().then_some(end - from);
                out.push(FrameSpec {
                    index: out.len(),
                    start_s: from,
                    duration_s: duration,
                    phase: o.phase,
                    // Any time of a static stretch shows it; past a fade, a time
                    // clear of the fade's end (where the blend weight rounds).
                    sample_s: match (duration, fade) {
                        (Some(d), _) => from + 0.5 * d,
                        (None, Some(f)) => from + f,
                        (None, None) => from,
                    },
                });
            }
        }
        out
    }
}

/// What a field shows at one instant: a static field, and during a fade the field
/// faded from with the weight `a` of `field` (`I = (1 - a) I_from + a I_field`).
#[derive(Clone, Debug)]
pub struct Shown {
    pub field: Field,
    pub fading_from: Option<(Field, f64)>,
}

/// A placement as shown at time `t`: its motion evaluated, and `at_s` set so a
/// metric body that reads `t` is bound to it.
pub fn placed_at(p: &Placed, t: f64) -> Placed {
    let mut q = p.clone();
    if let Some([cx, cy]) = &p.motion.centre {
        q.centre = [value_at(cx, t), value_at(cy, t)];
    }
    if let Some(r) = &p.motion.rotation {
        q.rotation = value_at(r, t);
    }
    if let Some(s) = &p.motion.size {
        q.size = value_at(s, t);
    }
    if let Some(args) = &p.motion.args {
        q.args = args.iter().map(|a| value_at(a, t)).collect();
    }
    q.motion = Motion::default();
    q.at_s = t;
    q
}

impl Field {
    /// The static field shown at time `t` during phase `phase` (see
    /// `Timeline::occurrence_at`), without fading: the field's own placements and
    /// the phase's, moving parts evaluated at `t`.
    pub fn static_at(&self, t: f64, phase: Option<usize>) -> Field {
        let mut f = self.clone();
        let Some(tl) = self.timeline.as_ref() else {
            return f;
        };
        if let Some(b) = &tl.background {
            f.background = value_at(b, t);
        }
        f.placements = self.placements.iter().map(|p| placed_at(p, t)).collect();
        for r in &mut f.regions {
            r.placements = r.placements.iter().map(|p| placed_at(p, t)).collect();
        }
        if let Some(k) = phase {
            let ph = &tl.phases[k];
            f.placements
                .extend(ph.placements.iter().map(|p| placed_at(p, t)));
            for (r, extra) in f.regions.iter_mut().zip(&ph.region_placements) {
                r.placements.extend(extra.iter().map(|p| placed_at(p, t)));
            }
        }
        f.timeline = None;
        f
    }

    /// What the field shows at time `t >= 0`. A field without a timeline shows
    /// itself.
    pub fn at(&self, t: f64) -> Shown {
        let Some(tl) = self.timeline.as_ref() else {
            return Shown {
                field: self.clone(),
                fading_from: None,
            };
        };
        let occ = tl.occurrences(t + f64::EPSILON.max(t.abs() * 1e-15));
        let k = occ.iter().rposition(|o| o.start_s <= t).unwrap_or(0);
        let o = occ[k];
        let field = self.static_at(t, o.phase);
        let fading_from = o.phase.and_then(|p| {
            let f = tl.phases[p].fade_in_s;
            let a = (t - o.start_s) / f;
            if f <= 0.0 || a >= 1.0 || k == 0 {
                return None;
            }
            Some((self.static_at(t, occ[k - 1].phase), a))
        });
        Shown { field, fading_from }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::Span;

    fn phase(name: &str, start: f64, d: Option<f64>, fade: f64, varies: bool) -> Phase {
        Phase {
            name: name.into(),
            start_s: start,
            duration_s: d,
            fade_in_s: fade,
            placements: Vec::new(),
            region_placements: Vec::new(),
            varies,
            span: Span::new(crate::source::FileId(0), 0, 0),
        }
    }

    fn timeline(
        phases: Vec<Phase>,
        cycle_from: Option<usize>,
        fps: Option<f64>,
        h: f64,
    ) -> Timeline {
        Timeline {
            background: None,
            phases,
            cycle_from,
            frames_per_s: fps,
            frames_span: None,
            varies: false,
            horizon_s: h,
        }
    }

    #[test]
    fn past_the_end_a_cycle_replays_and_a_sequence_holds() {
        // a (10 s) once, then b (3 s), c (2 s) for ever: the sequence ends at 15 s.
        let mut tl = timeline(
            vec![
                phase("a", 0.0, Some(10.0), 0.0, false),
                phase("b", 10.0, Some(3.0), 0.0, false),
                phase("c", 13.0, Some(2.0), 0.0, false),
            ],
            Some(1),
            None,
            15.0,
        );
        assert_eq!(tl.replay(), Some((10.0, 5.0)));
        for (t, shown) in [
            (3.0, 3.0),
            (14.5, 14.5),
            (15.0, 10.0),
            (16.5, 11.5),
            (27.0, 12.0),
        ] {
            assert!(
                (tl.shown_at(t) - shown).abs() < 1e-12,
                "{t}: {}",
                tl.shown_at(t)
            );
        }
        // A longer sequence (`for 25 s`, two passes) replays its first pass from its end.
        tl.horizon_s = 20.0;
        assert_eq!(tl.replay(), Some((10.0, 5.0)));
        assert!((tl.shown_at(21.0) - 11.0).abs() < 1e-12);
        // Without a cycle the field holds as it was at the end.
        tl.cycle_from = None;
        assert_eq!(tl.replay(), None);
        assert_eq!(tl.shown_at(19.0), 19.0);
        assert_eq!(tl.shown_at(30.0), 20.0);
    }

    #[test]
    fn occurrences_unroll_a_cycle() {
        // a (10 s) once, then b (3 s), c (2 s) for ever.
        let tl = timeline(
            vec![
                phase("a", 0.0, Some(10.0), 0.0, false),
                phase("b", 10.0, Some(3.0), 0.0, false),
                phase("c", 13.0, Some(2.0), 0.0, false),
            ],
            Some(1),
            None,
            15.0,
        );
        assert_eq!(tl.cycle_period(), Some(5.0));
        let occ = tl.occurrences(21.0);
        let got: Vec<(Option<usize>, f64, f64)> =
            occ.iter().map(|o| (o.phase, o.start_s, o.end_s)).collect();
        assert_eq!(
            got,
            vec![
                (Some(0), 0.0, 10.0),
                (Some(1), 10.0, 13.0),
                (Some(2), 13.0, 15.0),
                (Some(1), 15.0, 18.0),
                (Some(2), 18.0, 20.0),
                (Some(1), 20.0, 23.0),
            ]
        );
        // At a boundary the phase starting plays.
        assert_eq!(tl.occurrence_at(15.0).phase, Some(1));
        assert_eq!(tl.occurrence_at(14.999).phase, Some(2));
        assert_eq!(tl.switches(21.0), vec![10.0, 13.0, 15.0, 18.0, 20.0]);
        // One frame per occurrence over one pass: a, b, c.
        let frames = tl.frames();
        assert_eq!(frames.len(), 3);
        assert_eq!(
            (frames[2].start_s, frames[2].duration_s, frames[2].sample_s),
            (13.0, Some(2.0), 14.0)
        );
    }

    #[test]
    fn frames_sample_varying_phases_at_the_rate() {
        // a holds 1 s, b varies for 1.1 s at 4 frames/s: 0.25 s frames, the last
        // 0.1 s; then an open phase c that does not vary: one frame held.
        let tl = timeline(
            vec![
                phase("a", 0.0, Some(1.0), 0.0, false),
                phase("b", 1.0, Some(1.1), 0.0, true),
                phase("c", 2.1, None, 0.0, false),
            ],
            None,
            Some(4.0),
            5.0,
        );
        let f = tl.frames();
        let starts: Vec<f64> = f.iter().map(|f| f.start_s).collect();
        assert_eq!(starts.len(), 7, "{starts:?}");
        assert!((f[5].duration_s.unwrap() - 0.1).abs() < 1e-12);
        assert_eq!(f[6].duration_s, None);
        assert_eq!(f[6].phase, Some(2));
        assert!((f[1].sample_s - 1.125).abs() < 1e-12);
        assert!(f.iter().enumerate().all(|(k, g)| g.index == k));
    }

    #[test]
    fn a_fade_is_a_switch_and_ends_one() {
        let tl = timeline(
            vec![
                phase("a", 0.0, Some(10.0), 0.0, false),
                phase("b", 10.0, Some(10.0), 4.0, true),
            ],
            None,
            Some(1.0),
            20.0,
        );
        assert_eq!(tl.switches(100.0), vec![10.0, 14.0]);
    }

    #[test]
    fn a_cycle_that_fades_in_loops_from_its_second_pass() {
        // a (10 s), then b (3 s) and c (2 s) for ever, b fading in over 1 s: its
        // first entry fades from a, every later one from c, so the loop replays the
        // second pass (15 ... 20 s), not the first.
        let mut tl = timeline(
            vec![
                phase("a", 0.0, Some(10.0), 0.0, false),
                phase("b", 10.0, Some(3.0), 1.0, true),
                phase("c", 13.0, Some(2.0), 0.0, false),
            ],
            Some(1),
            Some(1.0),
            20.0,
        );
        assert_eq!(tl.loop_start_s(), Some(15.0));
        tl.phases[1].fade_in_s = 0.0;
        assert_eq!(tl.loop_start_s(), Some(10.0));
    }
}
