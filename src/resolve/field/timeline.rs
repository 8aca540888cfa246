//! Time in a field: its phases (`phase`, `cycle`, `fade`), `frames`, and the
//! `Timeline` they make (`resolve::time` documents its meaning). A field that
//! reads no `t` and has no phases gets no timeline and resolves as it always has.

use std::collections::HashMap;

use super::Cx;
use crate::diagnostic::{Code, Diagnostic};
use crate::ir;
use crate::parse::ast::{self, FieldStmt, RegionStmt};
use crate::resolve::Resolver;
use crate::resolve::expr::{Lowering, Want};
use crate::resolve::program::*;
use crate::resolve::suggest::did_you_mean;
use crate::resolve::time::{Phase, Timeline};
use crate::source::Span;
use crate::units::show;

/// Most frames one field's sequence may have.
pub const MAX_FRAMES: usize = 10_000;

/// The time statements of one field, gathered by the statement loop.
#[derive(Default)]
pub(super) struct TimeStmts<'a> {
    /// `phase`, `fade` and `cycle`, in the order written.
    pub sequence: Vec<&'a FieldStmt>,
    /// `frames RATE per s [for T]`, the statement's span.
    pub frames: Option<(&'a ast::Expr, &'a ast::Ident, Option<&'a ast::Expr>, Span)>,
    /// The background as code, when it reads `t`, and its statement.
    pub background: Option<(ir::Code, Span)>,
    /// The regions' ASTs, in `Field::regions` order.
    pub regions: Vec<&'a ast::RegionDef>,
    /// Errors reported before the field: a warning that nothing varies is
    /// withheld when a placement of this field failed (it may have read `t`).
    pub errors_before: usize,
}

/// What the phases resolved to, before the verify blocks are known.
pub(super) struct Sequence {
    phases: Vec<Phase>,
    cycle_from: Option<usize>,
    /// The `fade` statement into each phase, if any.
    fade_spans: Vec<Option<Span>>,
    frames_per_s: Option<f64>,
    until_s: Option<f64>,
    frames_span: Option<Span>,
    /// Where something varies continuously, for the diagnostic asking for `frames`.
    varying_span: Option<Span>,
    /// Per phase: it varies by itself, not only by fading in.
    moves: Vec<bool>,
    /// Something failed: no frame checks (they would repeat the error).
    failed: bool,
}

/// Whether a placement reads `t`: it moves, or its metric's body reads `t`.
fn placed_varies(p: &Placed, metrics: &[Metric]) -> bool {
    !p.motion.is_static() || metrics[p.metric].body.uses_local(ir::Local::T)
}

impl Resolver<'_> {
    /// The field's phases and frame rate, and the timeline without its horizon
    /// (`finish_timeline` adds it once the verify blocks are known). Sets
    /// `field.timeline` when the field varies in time.
    pub(super) fn timeline(
        &mut self,
        m: usize,
        cx: &Cx,
        ts: &TimeStmts,
        lens_names: &HashMap<String, Span>,
        field: &mut Field,
    ) -> Option<Sequence> {
        let mut seq = Sequence {
            phases: Vec::new(),
            cycle_from: None,
            fade_spans: Vec::new(),
            frames_per_s: None,
            until_s: None,
            frames_span: ts.frames.map(|f| f.3),
            varying_span: None,
            moves: Vec::new(),
            failed: false,
        };
        if let Some((rate, per, until, _)) = ts.frames {
            // Frames per second, or per any time unit.
            let per_s = match crate::units::Unit::parse(&per.name) {
                Some(u) if u.dim() == crate::units::Dim::TIME => u.factor(None),
                _ => None,
            };
            if per_s.is_none() {
                self.diags.push(
                    Diagnostic::error(
                        Code::FrameRateUnit,
                        format!(
                            "`per {}`: a frame rate is frames per unit of time",
                            per.name
                        ),
                    )
                    .label(per.span, "not a time unit")
                    .help("write `frames N per s` (or `per min`)"),
                );
            }
            seq.frames_per_s = self
                .positive_value(cx, rate, Want::Number, "the frame rate")
                .zip(per_s)
                .map(|(n, s)| n / s);
            seq.until_s = until
                .and_then(|u| self.positive_value(cx, u, Want::Time, "the length of the sequence"));
            seq.failed |= seq.frames_per_s.is_none() || (until.is_some() && seq.until_s.is_none());
        }
        self.sequence(m, cx, ts, lens_names, field, &mut seq);
        self.region_phases(m, cx, ts, lens_names, field, &mut seq);
        let metrics = &self.program.metrics;
        let own = field
            .placements
            .iter()
            .chain(field.regions.iter().flat_map(|r| &r.placements))
            .find(|p| placed_varies(p, metrics))
            .map(|p| p.span)
            .or(ts.background.as_ref().map(|b| b.1));
        seq.varying_span = own;
        for (k, ph) in seq.phases.iter_mut().enumerate() {
            let mine = ph
                .placements
                .iter()
                .chain(ph.region_placements.iter().flatten())
                .find(|p| placed_varies(p, metrics))
                .map(|p| p.span);
            let fade = (ph.fade_in_s > 0.0).then_some(seq.fade_spans[k]).flatten();
            let why = own.or(mine).or(fade);
            ph.varies = own.or(mine).is_some();
            seq.moves.push(ph.varies);
            seq.varying_span = seq.varying_span.or(why);
        }
        if seq.phases.is_empty() && own.is_none() {
            let errors = self.diags.iter().filter(|d| d.is_error()).count();
            if let Some(span) = seq.frames_span
                && errors == ts.errors_before
            {
                self.diags.push(
                    Diagnostic::warning(Code::FramesInStaticField, "nothing in this field varies in time")
                        .label(span, "`frames` is ignored")
                        .help("a static field is one image; `frames` samples placements or a background that read `t`, or phases"),
                );
            }
            return None;
        }
        field.timeline = Some(Timeline {
            background: ts.background.as_ref().map(|b| b.0.clone()),
            varies: if seq.phases.is_empty() {
                own.is_some()
            } else {
                seq.phases.iter().any(|p| p.varies || p.fade_in_s > 0.0)
            },
            phases: std::mem::take(&mut seq.phases),
            cycle_from: seq.cycle_from,
            frames_per_s: seq.frames_per_s,
            frames_span: seq.frames_span,
            horizon_s: 0.0,
        });
        Some(seq)
    }

    /// A positive constant of the wanted kind, or `None` after a diagnostic.
    fn positive_value(&mut self, cx: &Cx, e: &ast::Expr, want: Want, what: &str) -> Option<f64> {
        let v = Lowering {
            diags: &mut self.diags,
        }
        .constant(&cx.env(), e, want, what)?;
        if v > 0.0 {
            return Some(v);
        }
        let unit = if want == Want::Time { " s" } else { "" };
        self.diags.push(
            Diagnostic::error(Code::TimeNotPositive, format!("{what} must be positive"))
                .label(e.span, format!("this is {}{unit}", show(v))),
        );
        None
    }

    /// The phases in playing order, with their placements, durations and fades.
    fn sequence(
        &mut self,
        m: usize,
        cx: &Cx,
        ts: &TimeStmts,
        lens_names: &HashMap<String, Span>,
        field: &Field,
        seq: &mut Sequence,
    ) {
        let mut pending: Option<(f64, Span)> = None;
        let mut cycle_span: Option<Span> = None;
        for item in &ts.sequence {
            if let Some(c) = cycle_span {
                self.diags.push(
                    Diagnostic::error(Code::CycleNotLast, "nothing follows a `cycle`")
                        .label(stmt_span(item), "after the cycle")
                        .secondary(keyword(c), "this cycle repeats for ever")
                        .help("move this before the `cycle`, or into it"),
                );
                seq.failed = true;
                continue;
            }
            match item {
                FieldStmt::Phase(def) => {
                    self.phase(m, cx, def, pending.take(), lens_names, field, seq)
                }
                FieldStmt::Fade { duration, span } => self.fade(
                    cx,
                    duration,
                    *span,
                    seq.phases.is_empty(),
                    &mut pending,
                    seq,
                ),
                FieldStmt::Cycle { items, span } => {
                    cycle_span = Some(*span);
                    let first = seq.phases.len();
                    seq.cycle_from = Some(first);
                    for it in items {
                        match it {
                            FieldStmt::Phase(def) => {
                                self.phase(m, cx, def, pending.take(), lens_names, field, seq)
                            }
                            FieldStmt::Fade { duration, span } => {
                                // A fade after the cycle's last phase fades into its first.
                                let none_before = seq.phases.is_empty();
                                self.fade(cx, duration, *span, none_before, &mut pending, seq)
                            }
                            _ => {}
                        }
                    }
                    if seq.phases.len() == first {
                        self.diags.push(
                            Diagnostic::error(Code::EmptyCycle, "a cycle needs phases")
                                .label(*span, "no `phase` in it")
                                .help("write `cycle { phase a for 10 s { … } phase b for 10 s { … } }`"),
                        );
                        seq.cycle_from = None;
                        seq.failed = true;
                    } else if let Some((d, fspan)) = pending.take() {
                        if let Some(prev) = seq.fade_spans[first] {
                            self.diags.push(
                                Diagnostic::error(
                                    Code::FadeMisplaced,
                                    format!(
                                        "the fade into `{}` is given twice",
                                        seq.phases[first].name
                                    ),
                                )
                                .label(fspan, "fades into the cycle's first phase again")
                                .secondary(prev, "first given here")
                                .help("a cycle's first phase fades in the same way each time it starts: write its fade once, before `cycle` or at the end of the cycle"),
                            );
                            seq.failed = true;
                        } else {
                            seq.phases[first].fade_in_s = d;
                            seq.fade_spans[first] = Some(fspan);
                        }
                    }
                }
                _ => {}
            }
        }
        if let Some((_, span)) = pending {
            self.diags.push(
                Diagnostic::error(
                    Code::FadeMisplaced,
                    "a fade after the last phase fades into nothing",
                )
                .label(span, "no phase follows")
                .help("write `fade D` between the two phases it blends"),
            );
            seq.failed = true;
        }
        // Only the last phase, outside a cycle, may play until the end.
        let n = seq.phases.len();
        for k in 0..n {
            let p = &seq.phases[k];
            let in_cycle = seq.cycle_from.is_some_and(|c| k >= c);
            if p.duration_s.is_none() && (in_cycle || k + 1 < n) {
                let d = Diagnostic::error(
                    Code::PhaseWithoutDuration,
                    format!("phase `{}` needs a duration", p.name),
                )
                .label(
                    p.span,
                    if in_cycle {
                        "a phase in a cycle plays for a set time"
                    } else {
                        "a phase follows it"
                    },
                )
                .help(format!(
                    "write `phase {} for 60 s {{ … }}`; only the last phase, outside a cycle, may omit `for`",
                    p.name
                ));
                self.diags.push(d);
                seq.failed = true;
            }
        }
        self.fade_lengths(seq);
        let mut t = 0.0;
        for p in &mut seq.phases {
            p.start_s = t;
            t += p.duration_s.unwrap_or(0.0);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn phase(
        &mut self,
        m: usize,
        cx: &Cx,
        def: &ast::PhaseDef,
        fade: Option<(f64, Span)>,
        lens_names: &HashMap<String, Span>,
        field: &Field,
        seq: &mut Sequence,
    ) {
        if let Some(prev) = seq.phases.iter().find(|p| p.name == def.name.name) {
            self.diags.push(
                Diagnostic::error(
                    Code::DuplicatePhase,
                    format!("phase `{}` is defined twice", def.name.name),
                )
                .label(def.name.span, "second definition")
                .secondary(prev.span, "first defined here")
                .help("give each phase its own name (a region's `phase NAME { … }` refers to it)"),
            );
            seq.failed = true;
        }
        let duration_s = match &def.duration {
            None => None,
            Some(e) => {
                let d = self.positive_value(cx, e, Want::Time, "a phase's duration");
                seq.failed |= d.is_none();
                // A refused duration counts as given: no second diagnostic.
                Some(d.unwrap_or(f64::NAN))
            }
        };
        // A lens name may recur in another phase (never shown together), not in
        // the field's own placements nor twice in one phase.
        let mut names = lens_names.clone();
        let placements = def
            .placements
            .iter()
            .filter_map(|p| self.placement(m, cx, p, false, &mut names))
            .collect();
        seq.fade_spans.push(fade.map(|f| f.1));
        seq.phases.push(Phase {
            name: def.name.name.clone(),
            start_s: 0.0,
            duration_s,
            fade_in_s: fade.map_or(0.0, |f| f.0),
            placements,
            region_placements: vec![Vec::new(); field.regions.len()],
            varies: false,
            span: def.name.span,
        });
    }

    /// `fade D`: positive, and between two phases.
    fn fade(
        &mut self,
        cx: &Cx,
        duration: &ast::Expr,
        span: Span,
        none_before: bool,
        pending: &mut Option<(f64, Span)>,
        seq: &mut Sequence,
    ) {
        let d = self.positive_value(cx, duration, Want::Time, "a fade");
        if let Some((_, prev)) = pending {
            self.diags.push(
                Diagnostic::error(Code::FadeMisplaced, "two fades in a row")
                    .label(span, "second fade")
                    .secondary(*prev, "first fade")
                    .help("a fade blends the phase before it into the phase after it: write one"),
            );
            seq.failed = true;
            return;
        }
        if none_before {
            self.diags.push(
                Diagnostic::error(Code::FadeMisplaced, "a fade before the first phase fades from nothing")
                    .label(span, "no phase before it")
                    .help("write `fade D` between the two phases it blends; the field starts with its first phase"),
            );
            seq.failed = true;
            return;
        }
        match d {
            Some(d) => *pending = Some((d, span)),
            None => seq.failed = true,
        }
    }

    /// A fade lasts no longer than the phase it fades into, nor the one it fades
    /// from (which would still be fading in itself or long gone).
    fn fade_lengths(&mut self, seq: &mut Sequence) {
        let n = seq.phases.len();
        for k in 0..n {
            let (f, Some(fspan)) = (seq.phases[k].fade_in_s, seq.fade_spans[k]) else {
                continue;
            };
            let mut from = Vec::new();
            if k > 0 {
                from.push(k - 1);
            }
            // A cycle's first phase also fades in from the cycle's last.
            if seq.cycle_from == Some(k) && n - 1 != k.saturating_sub(1) {
                from.push(n - 1);
            }
            let into = &seq.phases[k];
            if let Some(d) = into.duration_s.filter(|&d| f > d) {
                self.diags.push(
                    Diagnostic::error(
                        Code::FadeTooLong,
                        format!("the fade is longer than phase `{}`", into.name),
                    )
                    .label(fspan, format!("{} s", show(f)))
                    .secondary(into.span, format!("lasts {} s", show(d)))
                    .help("a fade blends over the first seconds of the phase it fades into: shorten it or lengthen the phase"),
                );
                seq.failed = true;
                continue;
            }
            for j in from {
                let p = &seq.phases[j];
                if let Some(d) = p.duration_s.filter(|&d| f > d && j != k) {
                    self.diags.push(
                        Diagnostic::error(
                            Code::FadeTooLong,
                            format!("the fade is longer than phase `{}`, which it fades from", p.name),
                        )
                        .label(fspan, format!("{} s", show(f)))
                        .secondary(p.span, format!("lasts {} s", show(d)))
                        .help("the phase faded from would have played for less time than the fade: shorten the fade or lengthen that phase"),
                    );
                    seq.failed = true;
                    break;
                }
            }
        }
    }

    /// Each region's `phase NAME { … }`: its virtual placements during the field's
    /// phase of that name.
    fn region_phases(
        &mut self,
        m: usize,
        cx: &Cx,
        ts: &TimeStmts,
        lens_names: &HashMap<String, Span>,
        field: &Field,
        seq: &mut Sequence,
    ) {
        for (ri, r) in ts.regions.iter().enumerate() {
            let mut seen: HashMap<&str, Span> = HashMap::new();
            for s in &r.stmts {
                let RegionStmt::Phase(def) = s else {
                    continue;
                };
                if let Some(prev) = seen.insert(&def.name.name, def.name.span) {
                    self.diags.push(
                        Diagnostic::error(
                            Code::DuplicatePhase,
                            format!(
                                "region `{}` gives phase `{}` twice",
                                r.name.name, def.name.name
                            ),
                        )
                        .label(def.name.span, "second")
                        .secondary(prev, "first")
                        .help("put all of this phase's placements in one block"),
                    );
                    seq.failed = true;
                    continue;
                }
                let known = seq.phases.iter().position(|p| p.name == def.name.name);
                if let Some(d) = &def.duration {
                    let mut e = Diagnostic::error(
                        Code::RegionPhaseFor,
                        "a region's phase has no duration of its own",
                    )
                    .label(d.span, "in a region");
                    if let Some(k) = known {
                        e = e.secondary(seq.phases[k].span, "the field's phase sets when it plays");
                    }
                    self.diags.push(e.help(format!(
                        "timing is declared once, at the field level: give `for` to the field's `phase {} …` and write `phase {} {{ … }}` here",
                        def.name.name, def.name.name
                    )));
                    seq.failed = true;
                }
                let Some(k) = known else {
                    let names: Vec<&str> = seq.phases.iter().map(|p| p.name.as_str()).collect();
                    let mut d = Diagnostic::error(
                        Code::UnknownPhase,
                        format!("the field has no phase `{}`", def.name.name),
                    )
                    .label(def.name.span, "no phase of this name");
                    d = match did_you_mean(&def.name.name, names.iter().copied()) {
                        Some(h) => d.help(h),
                        None if names.is_empty() => d.help(format!(
                            "a region's phase adds placements during the field's phase of that name: declare `phase {} for 60 s {{ }}` in field `{}`",
                            def.name.name, field.name
                        )),
                        None => d.help(format!(
                            "the field's phases are {}",
                            names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ")
                        )),
                    };
                    self.diags.push(d);
                    seq.failed = true;
                    continue;
                };
                let mut names = lens_names.clone();
                let placed: Vec<Placed> = def
                    .placements
                    .iter()
                    .filter_map(|p| self.placement(m, cx, p, true, &mut names))
                    .collect();
                if let Some(list) = seq.phases[k].region_placements.get_mut(ri) {
                    list.extend(placed);
                }
            }
        }
    }

    /// The timeline's horizon, and the checks that need it: a rate for what varies
    /// continuously, a known length, at most `MAX_FRAMES` frames.
    pub(super) fn finish_timeline(&mut self, seq: Sequence, field: &mut Field) {
        let longest_robot = field
            .verifies
            .iter()
            .flat_map(|v| &v.groups)
            .map(|g| g.duration_s)
            .fold(None, |a: Option<f64>, d| Some(a.map_or(d, |a| a.max(d))));
        let Some(tl) = field.timeline.as_mut() else {
            return;
        };
        let phases = &tl.phases;
        let step = seq.frames_per_s.map_or(1.0, |f| 1.0 / f);
        // `None`: nothing bounds a sequence whose open end varies.
        let horizon = if let Some(t) = seq.until_s {
            Some(t)
        } else if tl.cycle_from.is_some() {
            tl.loop_start_s()
                .map(|s| s + tl.cycle_period().unwrap_or(0.0))
        } else if let Some(last) = phases.last() {
            let total: f64 = phases.iter().map(|p| p.duration_s.unwrap_or(0.0)).sum();
            match last.duration_s {
                Some(_) => Some(total),
                None => {
                    let open_start = last.start_s;
                    // The open phase's first frames: its fade, and at least one frame.
                    let least = open_start + last.fade_in_s.max(step);
                    let moves = seq.moves.last().copied().unwrap_or(false);
                    match longest_robot {
                        Some(r) => Some(r.max(least)),
                        None if moves => None,
                        None => Some(least),
                    }
                }
            }
        } else {
            longest_robot
        };
        if seq.failed {
            tl.horizon_s = horizon.unwrap_or(0.0);
            return;
        }
        // `for T` bounds an open sequence; it must not cut phases off unseen.
        if let (Some(t), Some(span)) = (seq.until_s, seq.frames_span)
            && let Some(p) = tl.phases.iter().find(|p| p.start_s >= t)
        {
            self.diags.push(
                Diagnostic::error(
                    Code::SequenceCut,
                    format!("the sequence ends before phase `{}` starts", p.name),
                )
                .label(span, format!("ends at {} s", show(t)))
                .secondary(p.span, format!("starts at {} s", show(p.start_s)))
                .help("lengthen `for`, or remove the phases that never play"),
            );
            return;
        }
        let Some(horizon) = horizon else {
            self.diags.push(
                Diagnostic::error(Code::HorizonUnknown, "how long does this field play?")
                    .label(
                        seq.varying_span.unwrap_or(field.span),
                        "varies until the end, which nothing sets",
                    )
                    .help(
                        "no verify block runs robots through it: write `frames 4 per s for 600 s`",
                    ),
            );
            return;
        };
        tl.horizon_s = horizon;
        if tl.varies && tl.frames_per_s.is_none() {
            self.diags.push(
                Diagnostic::error(Code::FramesNeeded, "this field varies continuously, but has no frame rate")
                    .label(seq.varying_span.unwrap_or(field.span), "varies in time")
                    .help("the projector plays frames: add `frames 4 per s` to the field to sample what varies (phase changes are frame boundaries)"),
            );
            return;
        }
        // Bound the count before listing the frames: each occurrence is at least one.
        if let (Some(c), Some(p)) = (tl.cycle_from, tl.cycle_period())
            && p > 0.0
            && (horizon / p) * (tl.phases.len() - c) as f64 > MAX_FRAMES as f64
        {
            self.too_many_frames(None, horizon, &seq, field.span);
            return;
        }
        let estimate: f64 = tl
            .occurrences(horizon)
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let moves = o.phase.map_or(tl.varies, |k| tl.phases[k].varies);
                let end = o.end_s.min(horizon);
                let sampled = match tl.fading_in(i, o) {
                    _ if moves => end - o.start_s,
                    Some(f) => f.min(end - o.start_s),
                    None => 0.0,
                };
                match tl.frames_per_s {
                    Some(f) if sampled > 0.0 => (sampled * f).ceil() + 1.0,
                    _ => 1.0,
                }
            })
            .sum();
        if estimate > 10.0 * MAX_FRAMES as f64 {
            self.too_many_frames(None, horizon, &seq, field.span);
            return;
        }
        let n = tl.frames().len();
        if n > MAX_FRAMES {
            self.too_many_frames(Some(n), horizon, &seq, field.span);
        }
    }

    fn too_many_frames(&mut self, n: Option<usize>, horizon: f64, seq: &Sequence, field: Span) {
        let what = match n {
            Some(n) => format!("{n} frames over {} s", show(horizon)),
            None => format!("far more than {MAX_FRAMES} frames over {} s", show(horizon)),
        };
        self.diags.push(
            Diagnostic::error(
                Code::TooManyFrames,
                format!("the sequence has more than {MAX_FRAMES} frames"),
            )
            .label(seq.frames_span.unwrap_or(field), what)
            .help("lower the rate, or shorten the sequence (`frames 4 per s for 600 s`, shorter phases)"),
        );
    }
}

/// Where a diagnostic points at a time statement: a phase's name, a fade, or
/// a cycle's keyword (not its whole block).
fn stmt_span(s: &FieldStmt) -> Span {
    match s {
        FieldStmt::Phase(d) => d.name.span,
        FieldStmt::Cycle { span, .. } => keyword(*span),
        FieldStmt::Fade { span, .. } | FieldStmt::Frames { span, .. } => *span,
        _ => Span::new(crate::source::FileId(0), 0, 0),
    }
}

/// The `cycle` keyword at the start of a cycle's span.
fn keyword(span: Span) -> Span {
    Span::new(
        span.file,
        span.lo as usize,
        (span.lo as usize + 5).min(span.hi as usize),
    )
}
