//! Verify blocks: the robot model, robot groups and expectations.

use std::collections::HashMap;

use super::grid::grid_points;
use super::population::BlockSettings;
use super::{Cx, EDGES, positive};
use crate::diagnostic::{Code, Diagnostic};
use crate::ir;
use crate::parse::ast::{self, VerifyStmt};
use crate::resolve::Resolver;
use crate::resolve::expr::{Lowering, Want};
use crate::resolve::program::*;
use crate::resolve::suggest::did_you_mean;
use crate::source::Span;
use crate::units::{Unit, show};

/// Most robots one `robots` statement may start.
pub const MAX_ROBOTS: u64 = 100_000;

pub const DEFAULT_DURATION_S: f64 = 600.0;

/// A default `arrive` target: the frame point, and (region, virtual point) when the
/// rally is placed at `virtual (u, v)` (the frame point is then NaN until mapped).
type DefaultTarget = ([f64; 2], Option<(usize, [f64; 2])>);

impl Resolver<'_> {
    pub(super) fn verify(&mut self, cx: &Cx, v: &ast::VerifyDef, field: &Field) -> Option<Verify> {
        let mut out = Verify {
            name: v.name.as_ref().map(|n| n.name.clone()),
            model: Model::Finite,
            groups: Vec::new(),
            expects: Vec::new(),
            variation: field.robot.variation,
            noise: field.robot.noise,
            samples: None,
            stream: super::population::stream(
                self.sources.text(v.span.file),
                &field.name,
                field.verifies.len() as u64,
            ),
            seed: 0,
            partition: None,
            span: v.span,
        };
        let mut seen = HashMap::new();
        let mut set = BlockSettings::new(out.variation, out.noise);
        for s in &v.stmts {
            if self.block_setting(cx, s, &mut seen, &mut set, false) {
                continue;
            }
            match s {
                VerifyStmt::Robots(r) => {
                    if let Some(g) = self.robots(cx, r) {
                        out.groups.push(g);
                    }
                }
                VerifyStmt::Expect(e) => {
                    if let Some(e) = self.expect(cx, e, field) {
                        out.expects.push(e);
                    }
                }
                _ => {}
            }
        }
        (out.model, out.variation, out.noise, out.samples) =
            (set.model, set.variation, set.noise, set.samples);
        let population = set.population;
        let sampled = v
            .stmts
            .iter()
            .any(|s| matches!(s, VerifyStmt::Samples { .. }));
        self.population_checks(population, sampled, out.samples, v.span);
        for e in &out.expects {
            self.confidence_check(e.confidence, e.quantifier, out.samples, e.span);
        }
        let written = v
            .stmts
            .iter()
            .filter(|s| matches!(s, VerifyStmt::Robots(_)))
            .count();
        if written > 0 && written == out.groups.len() {
            self.trivial_expectations(&out, field);
        }
        if out.groups.is_empty() && v.stmts.iter().all(|s| !matches!(s, VerifyStmt::Robots(_))) {
            self.diags.push(
                Diagnostic::error(Code::VerifyWithoutRobots, "a verify block needs robots")
                    .label(v.span, "no `robot` or `robots`")
                    .help("add `robot at (0, 0) mm heading 0 deg for 60 s`"),
            );
        }
        Some(out)
    }

    /// A `robots` statement's `N` (1 for `robot`): at least one, at most [`MAX_ROBOTS`].
    pub(super) fn robot_count(&mut self, r: &ast::RobotSet) -> Option<usize> {
        Some(match r.count {
            None => 1,
            Some((0, s)) => {
                self.diags.push(
                    Diagnostic::error(Code::ZeroRobots, "zero robots")
                        .label(s, "0")
                        .help("start at least one robot"),
                );
                return None;
            }
            Some((n, s)) if n > MAX_ROBOTS => {
                self.diags.push(
                    Diagnostic::error(
                        Code::TooManyRobots,
                        format!("more than {MAX_ROBOTS} robots in one statement"),
                    )
                    .label(s, "too many"),
                );
                return None;
            }
            Some((n, _)) => n as usize,
        })
    }

    fn robots(&mut self, cx: &Cx, r: &ast::RobotSet) -> Option<RobotGroup> {
        let count = self.robot_count(r)?;
        let mut seen = HashMap::new();
        let (mut heading, mut spread, mut duration) = (Some(0.0), 0.0, Some(DEFAULT_DURATION_S));
        for (c, span) in &r.clauses {
            let env = cx.env();
            match c {
                ast::RobotClause::Heading(e) => {
                    self.once(&mut seen, "heading", *span);
                    heading = Lowering {
                        diags: &mut self.diags,
                    }
                    .constant(&env, e, Want::Angle, "the heading");
                }
                ast::RobotClause::Elevation(_) => {
                    self.diags.push(
                        Diagnostic::error(
                            Code::VolumeOnly,
                            "`elevation` starts a robot out of the plane, in a volume",
                        )
                        .label(*span, "in a 2D field")
                        .help("a field's robots move in its plane: give only `heading`"),
                    );
                    return None;
                }
                ast::RobotClause::Spread(e) => {
                    self.once(&mut seen, "spread", *span);
                    spread = Lowering {
                        diags: &mut self.diags,
                    }
                    .constant(&env, e, Want::Angle, "the spread")
                    .unwrap_or(0.0);
                }
                ast::RobotClause::For(e) => {
                    self.once(&mut seen, "for", *span);
                    duration = match (Lowering {
                        diags: &mut self.diags,
                    })
                    .constant(&env, e, Want::Time, "the duration")
                    {
                        Some(t) if t > 0.0 => Some(t),
                        Some(t) => {
                            self.diags.push(positive(
                                Code::DurationNotPositive,
                                e.span,
                                "the duration",
                                t,
                                "s",
                            ));
                            None
                        }
                        None => None,
                    };
                }
            }
        }
        let points: Vec<(f64, f64)> = match &r.layout {
            ast::Layout::At(p) => vec![self.point(cx, p, "a robot's start")?; count],
            ast::Layout::Line(a, b) => {
                let a = self.point(cx, a, "the line's start");
                let b = self.point(cx, b, "the line's end");
                let (a, b) = (a?, b?);
                (0..count)
                    .map(|i| {
                        let t = if count == 1 {
                            0.5
                        } else {
                            i as f64 / (count - 1) as f64
                        };
                        (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
                    })
                    .collect()
            }
            ast::Layout::Grid {
                nx,
                ny,
                nz,
                from,
                to,
            } => {
                if let Some((_, s)) = nz {
                    self.diags.push(
                        Diagnostic::error(
                            Code::VolumeOnly,
                            "a grid of three counts fills a volume's box",
                        )
                        .label(nx.1.to(*s), "in a 2D field")
                        .help("a field's grid is `grid NX x NY`"),
                    );
                    return None;
                }
                let a = self.point(cx, from, "the grid's corner");
                let b = self.point(cx, to, "the grid's corner");
                let (a, b) = (a?, b?);
                let n = self.grid_counts(r, &[*nx, *ny], count)?;
                let (a, b) = ([a.0, a.1], [b.0, b.1]);
                self.grid_spans(&[*nx, *ny], &[0, 1], a, b, from.span.to(to.span))?;
                grid_points(a, b, &n, &[0, 1])
                    .into_iter()
                    .map(|[x, y]| (x, y))
                    .collect()
            }
        };
        let (heading, duration) = (heading?, duration?);
        let starts = points
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| {
                let t = if count == 1 {
                    0.0
                } else {
                    i as f64 / (count - 1) as f64 - 0.5
                };
                Pose {
                    x,
                    y,
                    heading: heading + spread * t,
                }
            })
            .collect();
        Some(RobotGroup {
            starts,
            duration_s: duration,
            span: r.span,
        })
    }

    /// An expectation's quantifier (`all` when none is written).
    pub(super) fn quantifier(&mut self, cx: &Cx, e: &ast::Expect) -> Option<Quantifier> {
        let env = cx.env();
        Some(match &e.quantifier {
            None | Some((ast::Quantifier::All, _)) => Quantifier::All,
            Some((ast::Quantifier::None, _)) => Quantifier::None,
            Some((ast::Quantifier::AtLeast(x) | ast::Quantifier::AtMost(x), span)) => {
                let most = matches!(e.quantifier, Some((ast::Quantifier::AtMost(_), _)));
                let mut low = Lowering {
                    diags: &mut self.diags,
                };
                let (code, ty) = low.lower(&env, x)?;
                let ir::Code::Const(v) = code else {
                    return None;
                };
                let percent = matches!(
                    &x.kind,
                    ast::ExprKind::Number {
                        unit: Some((Unit::Percent, _)),
                        ..
                    }
                );
                if !ty.dim.is_dimensionless() || ty.dim.angle {
                    low.check_kind(v, ty, x, Want::Number, "a count")?;
                }
                if percent {
                    if !(0.0..=1.0).contains(&v) {
                        self.diags.push(
                            Diagnostic::error(
                                Code::FractionOutOfRange,
                                "a fraction of robots lies in 0 … 100 %",
                            )
                            .label(*span, format!("{} %", show(v * 100.0))),
                        );
                        return None;
                    }
                    if most {
                        Quantifier::AtMostFraction(v)
                    } else {
                        Quantifier::AtLeastFraction(v)
                    }
                } else if v >= 0.0 && v.fract() == 0.0 {
                    if most {
                        Quantifier::AtMostCount(v as u64)
                    } else {
                        Quantifier::AtLeastCount(v as u64)
                    }
                } else {
                    let w = if most { "at most" } else { "at least" };
                    self.diags.push(
                        Diagnostic::error(
                            Code::AtLeastNotWhole,
                            format!("`{w}` takes a whole number of robots or a percentage"),
                        )
                        .label(x.span, show(v))
                        .help(format!("write `{w} 3` or `{w} 80 %`")),
                    );
                    return None;
                }
            }
        })
    }

    fn expect(&mut self, cx: &Cx, e: &ast::Expect, field: &Field) -> Option<Expect> {
        let env = cx.env();
        let quantifier = self.quantifier(cx, e)?;
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let mut virtual_target = None;
        let kind = match &e.what {
            ast::Expectation::Arrive { within, of, by } => {
                let within_um = match within {
                    Some(w) => low.constant(&env, w, Want::Length, "the arrival distance")?,
                    None => 2.0 * field.robot.width_um,
                };
                let by_s = match by {
                    Some(b) => Some(self.expect_positive(cx, b, Want::Time, "the arrival time")?),
                    None => None,
                };
                let target = match of {
                    Some(p) => {
                        let (x, y) = self.point(cx, p, "the target")?;
                        [x, y]
                    }
                    None => {
                        let (t, v) = self.default_target(field, e.span)?;
                        virtual_target = v;
                        t
                    }
                };
                ExpectKind::Arrive {
                    within_um,
                    target,
                    by_s,
                }
            }
            ast::Expectation::Visit(stops) => {
                let mut out = Vec::new();
                for s in stops {
                    let p = self.point(cx, &s.point, "a visited point");
                    let d =
                        self.expect_positive(cx, &s.within, Want::Length, "the visiting distance");
                    if let (Some((x, y)), Some(within_um)) = (p, d) {
                        out.push(Visit {
                            point: [x, y],
                            within_um,
                            span: s.span,
                        });
                    }
                }
                if out.len() != stops.len() {
                    return None;
                }
                ExpectKind::Visit { stops: out }
            }
            ast::Expectation::NoCollision { within } => ExpectKind::NoCollision {
                within_um: self.expect_positive(
                    cx,
                    within,
                    Want::Length,
                    "the collision distance",
                )?,
            },
            ast::Expectation::NoWallContact => ExpectKind::NoWallContact,
            ast::Expectation::Turned { angle, tol } => {
                let a = low.constant(&env, angle, Want::Angle, "the turning angle");
                let t = low.constant(&env, tol, Want::Angle, "the tolerance");
                ExpectKind::Turned { angle: a?, tol: t? }
            }
            ast::Expectation::Returns { tol } => ExpectKind::Returns {
                tol_um: low.constant(&env, tol, Want::Length, "the tolerance")?,
            },
            ast::Expectation::Period { period, tol } => {
                let p = low.constant(&env, period, Want::Time, "the period");
                let t = low.constant(&env, tol, Want::Time, "the tolerance");
                ExpectKind::Period {
                    period_s: p?,
                    tol_s: t?,
                }
            }
            ast::Expectation::LeavesFrame => ExpectKind::LeavesFrame,
            ast::Expectation::LeavesVolume => {
                self.diags.push(
                    Diagnostic::error(Code::VolumeOnly, "a 2D field has a frame, not a volume")
                        .label(e.span, "`leaves volume` in a 2D field")
                        .help("write `leaves frame`"),
                );
                return None;
            }
            ast::Expectation::LeavesBy(id) => {
                let exits: Vec<(String, Exit)> = field
                    .regions
                    .iter()
                    .enumerate()
                    .flat_map(|(ri, r)| {
                        r.exits.iter().enumerate().map(move |(xi, x)| {
                            (
                                x.name.clone(),
                                Exit::Region {
                                    region: ri,
                                    exit: xi,
                                },
                            )
                        })
                    })
                    .chain(EDGES.iter().map(|&(n, e)| (n.to_string(), Exit::Edge(e))))
                    .collect();
                match exits.iter().find(|(n, _)| *n == id.name) {
                    Some((_, exit)) => ExpectKind::LeavesBy(exit.clone()),
                    None => {
                        let mut d = Diagnostic::error(
                            Code::UnknownExit,
                            format!("unknown exit `{}`", id.name),
                        )
                        .label(id.span, "not an edge of the frame nor an exit of a region");
                        d = match did_you_mean(&id.name, exits.iter().map(|(n, _)| n.as_str())) {
                            Some(h) => d.help(h),
                            None => d.help(format!(
                                "the exits here are {}",
                                exits
                                    .iter()
                                    .map(|(n, _)| format!("`{n}`"))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            )),
                        };
                        self.diags.push(d);
                        return None;
                    }
                }
            }
        };
        let confidence = match &e.confidence {
            None => None,
            Some((x, span)) => Some(self.confidence(cx, x, *span)?),
        };
        Some(Expect {
            confidence,
            on: match e.on.as_ref().map(|(t, _)| t.as_str()) {
                Some("field") => Judged::Field,
                Some("image") => Judged::Image,
                _ => Judged::Both,
            },
            text: e.text.clone(),
            quantifier,
            kind,
            virtual_target,
            span: e.span,
        })
    }

    /// A positive constant in an expectation (`visit … within D`, `by T`).
    fn expect_positive(&mut self, cx: &Cx, e: &ast::Expr, want: Want, what: &str) -> Option<f64> {
        let v = Lowering {
            diags: &mut self.diags,
        }
        .constant(&cx.env(), e, want, what)?;
        if v > 0.0 {
            return Some(v);
        }
        self.diags.push(positive(
            Code::ExpectNotPositive,
            e.span,
            what,
            v,
            want.dim().example_unit(),
        ));
        None
    }

    /// Expectations that cannot mean anything for these robots: `at least N` with
    /// fewer than `N` robots (never holds), `arrive` for robots that start within
    /// the arrival distance (holds at t = 0).
    fn trivial_expectations(&mut self, v: &Verify, field: &Field) {
        // With samples, counts are of samples: every start is drawn `samples` times.
        let total: usize =
            v.groups.iter().map(|g| g.starts.len()).sum::<usize>() * v.samples.unwrap_or(1);
        let what = if v.samples.is_some() {
            "samples"
        } else {
            "robots"
        };
        for e in &v.expects {
            if let Quantifier::AtLeastCount(n) = e.quantifier
                && n > total as u64
            {
                self.diags.push(
                    Diagnostic::error(
                        Code::AtLeastTooMany,
                        format!("`at least {n}` of {total} {what} can never hold"),
                    )
                    .label(e.span, format!("asks for {n} {what}"))
                    .secondary(
                        v.span,
                        if v.samples.is_some() {
                            format!("this block draws {total} samples")
                        } else {
                            format!("this block starts {total}")
                        },
                    )
                    .help(
                        "start more robots, or ask for fewer (`at least 80 %` counts a fraction)",
                    ),
                );
            }
            // With one robot there is no pair: `no collision` would hold trivially. A
            // sample set has one robot per start too, so the starts are what count.
            let nominal: usize = v.groups.iter().map(|g| g.starts.len()).sum();
            if matches!(e.kind, ExpectKind::NoCollision { .. }) && nominal < 2 {
                self.diags.push(
                    Diagnostic::error(
                        Code::CollisionAlone,
                        format!("`no collision` needs two robots, this block has {nominal}"),
                    )
                    .label(e.span, "no pair of robots to judge")
                    .secondary(v.groups.first().map_or(v.span, |g| g.span), "the block's only robot")
                    .help("start several robots in the block (`robots 5 from … to …`): `no collision` judges every pair of them (with `samples`, the k-th samples of every start are judged together)"),
                );
            }
            // Robots that start within the collision distance of each other have
            // collided at t = 0 (every sample too, unless the starts vary): the
            // expectation fails whatever the field does.
            if let ExpectKind::NoCollision { within_um } = e.kind
                && v.variation.start.is_none_or(|s| s == 0.0)
                && let Some((g, d)) = closest_starts(v)
                && d <= within_um
            {
                self.diags.push(
                    Diagnostic::warning(
                        Code::CollidedAtStart,
                        format!("two robots start {} um apart: `no collision within {} um` fails at t = 0", show(d), show(within_um)),
                    )
                    .label(e.span, "judged from t = 0")
                    .secondary(g.span, "these robots start this close")
                    .help("start the robots farther apart than the collision distance (`robots N from … to …` spaces them; `robots N at P spread S` starts them all at P), or vary their starts (`vary start …`)"),
                );
            }
            // A deadline after every robot has stopped binds nothing: the block's
            // runs end first, so `by T` is plain `arrive` there.
            let longest = v
                .groups
                .iter()
                .max_by(|a, b| a.duration_s.total_cmp(&b.duration_s));
            if let (ExpectKind::Arrive { by_s: Some(by), .. }, Some(g)) = (&e.kind, longest)
                && *by > g.duration_s * (1.0 + 1e-12)
            {
                let (by, run) = (crate::units::show(*by), crate::units::show(g.duration_s));
                self.diags.push(
                    Diagnostic::warning(
                        Code::DeadlineAfterRun,
                        format!("`by {by} s` is after every robot of the block has stopped (at {run} s at the latest)"),
                    )
                    .label(e.span, format!("a deadline at {by} s"))
                    .secondary(g.span, format!("the block's longest run, {run} s"))
                    .help(format!("run the robots past the deadline (`for {by} s` or more), or ask for an earlier one: as written it is `arrive` within the run")),
                );
            }
            // Walls are region boundaries: without a region there is nothing to
            // touch, and the expectation would hold for every robot at every time.
            if matches!(e.kind, ExpectKind::NoWallContact) && field.regions.is_empty() {
                self.diags.push(
                    Diagnostic::warning(
                        Code::NoWalls,
                        "`no wall contact` in a field without walls holds for every robot",
                    )
                    .label(e.span, "tests nothing here")
                    .secondary(field.span, "this field has no `region`, whose boundaries are walls")
                    .help("a field's frame is not a wall (`none leaves frame` asks that robots stay in it); put the arena's walls in a `region` with a `boundary`, or drop this expectation"),
                );
            }
            // A virtual target is known only once mapped: the check stage asks then.
            if e.virtual_target.is_none() {
                self.diags.extend(met_at_start(v, e));
            }
        }
    }

    /// `arrive` without `of`: the centre of the field's one whole-field behaviour,
    /// with (region, virtual point) when it is placed at `virtual (u, v)` (the frame
    /// point is then NaN until the place stage maps it).
    ///
    /// In a field that varies in time the behaviour may be one of a phase (the
    /// only one of the whole sequence), but not a moving one: its position depends
    /// on when the robot is judged, so the target is asked for.
    /// Whether a behaviour written between `from` (a field's or volume's name) and
    /// `to` (one of its expectations) failed to resolve, already reported (e.g. an
    /// unknown `rally` without `use lenses`): it was probably the target a default
    /// `arrive` asks for, and asking for one again would only repeat that error.
    pub(super) fn behaviour_unresolved_between(&self, from: Span, to: Span) -> bool {
        self.diags.iter().any(|d| {
            d.code == Some(Code::UnknownBehaviour)
                && d.labels.first().is_some_and(|l| {
                    l.span.file == to.file && (from.hi..to.lo).contains(&l.span.lo)
                })
        })
    }

    fn default_target(&mut self, field: &Field, span: Span) -> Option<DefaultTarget> {
        let phases = field.timeline.iter().flat_map(|t| &t.phases);
        let frame = field
            .placements
            .iter()
            .chain(phases.clone().flat_map(|p| &p.placements))
            .map(|p| (None, p));
        let regions = field.regions.iter().enumerate().flat_map(|(ri, r)| {
            r.placements
                .iter()
                .chain(
                    phases
                        .clone()
                        .flat_map(move |p| p.region_placements.get(ri).into_iter().flatten()),
                )
                .map(move |p| (Some(ri), p))
        });
        let whole: Vec<(Option<usize>, &Placed)> =
            frame.chain(regions).filter(|(_, p)| !p.is_lens).collect();
        if let [(_, one)] = whole.as_slice()
            && one.motion.centre.is_some()
        {
            self.diags.push(
                Diagnostic::error(Code::MovingTarget, "`arrive` needs a target: the rally moves")
                    .label(span, "arrive where, and when?")
                    .secondary(one.span, "this moves in time")
                    .help("write `arrive within 100 um of (x, y) mm`, or `visit (x, y) mm within 100 um` for a point passed on the way"),
            );
            return None;
        }
        let whole: Vec<DefaultTarget> = whole
            .iter()
            .map(|(ri, p)| match ri {
                Some(ri) if p.centre_is_virtual => ([f64::NAN; 2], Some((*ri, p.centre))),
                _ => (p.centre, None),
            })
            .collect();
        match whole.as_slice() {
            [one] => Some(*one),
            [] if self.behaviour_unresolved_between(field.span, span) => None,
            _ => {
                self.diags.push(
                    Diagnostic::error(Code::ArriveWithoutTarget, "`arrive` needs a target")
                        .label(
                            span,
                            if whole.is_empty() {
                                "no whole-field behaviour such as `rally at` to arrive at"
                            } else {
                                "several whole-field behaviours: which one?"
                            },
                        )
                        .help("write `arrive within 100 um of (x, y) mm`"),
                );
                None
            }
        }
    }
}

/// A `visit` chain whose every stop holds the start is met at t = 0 (each stop's
/// first entry is the start), so it tests nothing: an error, as for `arrive`.
fn visited_at_start(v: &Verify, e: &Expect, stops: &[Visit]) -> Vec<Diagnostic> {
    let dist = |s: &Pose, p: &Visit| (s.x - p.point[0]).hypot(s.y - p.point[1]);
    v.groups
        .iter()
        .filter_map(|g| {
            let met: Vec<&Pose> = g
                .starts
                .iter()
                .filter(|s| stops.iter().all(|p| dist(s, p) <= p.within_um))
                .collect();
            let (stop, d) = (&stops[0], dist(met.first()?, &stops[0]));
            let what = if stops.len() == 1 {
                "the visit's distance of its point"
            } else {
                "every stop of the visit"
            };
            Some(
                Diagnostic::error(
                    Code::VisitedAtStart,
                    format!("{} of {} robots start within {what}", met.len(), g.starts.len()),
                )
                .label(
                    e.span,
                    format!(
                        "visits within {} um of ({}, {}) um",
                        show(stop.within_um),
                        show(stop.point[0]),
                        show(stop.point[1])
                    ),
                )
                .secondary(g.span, format!("starts {} um from it", show(d)))
                .help("these robots have made the visit at t = 0, so the expectation tests nothing: give a smaller `within`, start them farther away, or add a stop they must reach after it (`then visit …`)"),
            )
        })
        .collect()
}

/// The closest two starts of a block (any groups), with the group of one of them:
/// a sweep along x, which stops comparing once x alone is farther than the best.
fn closest_starts(v: &Verify) -> Option<(&RobotGroup, f64)> {
    let mut starts: Vec<(&RobotGroup, &Pose)> = v
        .groups
        .iter()
        .flat_map(|g| g.starts.iter().map(move |s| (g, s)))
        .collect();
    starts.sort_by(|a, b| a.1.x.total_cmp(&b.1.x));
    let mut best: Option<(&RobotGroup, f64)> = None;
    for (i, (g, a)) in starts.iter().enumerate() {
        for (_, b) in &starts[i + 1..] {
            if best.is_some_and(|(_, e)| b.x - a.x > e) {
                break;
            }
            let d = (a.x - b.x).hypot(a.y - b.y);
            if best.is_none_or(|(_, e)| d < e) {
                best = Some((g, d));
            }
        }
    }
    best
}

/// Robots for which expectation `e` holds at t = 0, so it tests nothing: an
/// `arrive` or a `visit` met where they start.
pub fn met_at_start(v: &Verify, e: &Expect) -> Vec<Diagnostic> {
    match &e.kind {
        ExpectKind::Arrive {
            within_um, target, ..
        } => arrived_at_start(v, e, *within_um, *target),
        ExpectKind::Visit { stops } => visited_at_start(v, e, stops),
        _ => Vec::new(),
    }
}

/// Robots that start within the arrival distance of an `arrive` target
/// (`stm::verify::arrived-at-start`).
fn arrived_at_start(v: &Verify, e: &Expect, within_um: f64, target: [f64; 2]) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for g in &v.groups {
        let near: Vec<f64> = g
            .starts
            .iter()
            .map(|s| (s.x - target[0]).hypot(s.y - target[1]))
            .filter(|&d| d <= within_um)
            .collect();
        if let Some(&d) = near.first() {
            out.push(
                Diagnostic::error(
                    Code::ArrivedAtStart,
                    format!(
                        "{} of {} robots start within the arrival distance of the target",
                        near.len(),
                        g.starts.len()
                    ),
                )
                .label(
                    e.span,
                    format!(
                        "arrives within {} um of ({}, {}) um",
                        show(within_um),
                        show(target[0]),
                        show(target[1])
                    ),
                )
                .secondary(g.span, format!("starts {} um from the target", show(d)))
                .help("these robots have arrived at t = 0, so the expectation tests nothing: give a smaller `within` (the default is two robot widths) or start them farther away"),
            );
        }
    }
    out
}
