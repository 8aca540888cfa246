//! Simulate every robot of a verify block, on the analytic field and on the image.

use rayon::prelude::*;

use super::image_field::ImageField;
use super::measure::{self, Queries};
use super::robot::Model;
use super::scene::{Scene, Tracked};
use super::simulate::{Frame, Outcome, Pose, SimOptions, Target, Trajectory, simulate};
use super::tabulated::{TABLE_MIN_ROBOTS, Table, Tabulated};
use crate::place::FieldModel;
use crate::projector::Calibration;
use crate::resolve::program::{self as prog, ExpectKind, Field};

/// Which field a robot ran on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum On {
    Field,
    Image,
}

impl On {
    pub fn name(self) -> &'static str {
        match self {
            On::Field => "field",
            On::Image => "image",
        }
    }
}

/// One robot, simulated on both fields.
#[derive(Clone, Debug)]
pub struct RobotRun {
    pub id: usize,
    pub start: Pose,
    pub duration_s: f64,
    pub field: Trajectory,
    pub image: Trajectory,
}

impl RobotRun {
    pub fn on(&self, on: On) -> &Trajectory {
        match on {
            On::Field => &self.field,
            On::Image => &self.image,
        }
    }
}

/// The robot model for a field: speed `k I` with `k` = speed at white / white.
pub fn robot_model(field: &Field, cal: &Calibration, model: prog::Model) -> Model {
    let k = field.robot.speed_um_per_s / cal.white;
    let mut m = match model {
        prog::Model::Finite => Model::finite(k, field.robot.width_um / 2.0),
        prog::Model::Geodesic => Model::geodesic(k),
    };
    if let Some(r) = field.robot.min_turn_radius_um {
        m = m.with_rho_min(r);
    }
    if let Some(s) = field.robot.saturation {
        m = m.with_saturation(s * cal.white);
    }
    if let Some(c) = field.robot.sensor {
        m = m.with_sensor(c);
    }
    m
}

/// Integration settings shared by every robot of a block.
pub fn options(field: &Field, v: &prog::Verify, duration: f64) -> SimOptions {
    let [x0, x1, y0, y1] = field.extent_um;
    let target = v.expects.iter().find_map(|e| match e.kind {
        ExpectKind::Arrive {
            within_um, target, ..
        } => Some(Target {
            p: target,
            radius: within_um,
        }),
        _ => None,
    });
    // Visits, arrival times and collisions are resolved inside steps.
    let dense = v.expects.iter().any(|e| {
        matches!(
            e.kind,
            ExpectKind::Returns { .. }
                | ExpectKind::Period { .. }
                | ExpectKind::Visit { .. }
                | ExpectKind::NoCollision { .. }
                | ExpectKind::Arrive { by_s: Some(_), .. }
        )
    });
    let mut o = SimOptions {
        t_max: duration,
        target,
        frame: Some(Frame { x0, x1, y0, y1 }),
        stall_speed: Some(1e-6 * field.robot.speed_um_per_s),
        record_path: true,
        ..SimOptions::default()
    };
    o.ode.max_steps = MAX_STEPS;
    o.ode.rtol = 1e-8;
    o.ode.atol = 1e-8;
    o.ode.dense = dense;
    // In uniform light the error estimate is zero and steps grow without bound: a robot
    // must not step over a lens. Walls, exits, the frame and the target need no bound:
    // their events are distances, checked without gaps along any step
    // (`simulate::simulate`, Lipschitz events).
    let speed = field.robot.speed_um_per_s.max(1e-300);
    o.ode.max_step = 0.25 * lens_length(field) / speed;
    o
}

/// The image's tolerance for robots whose drive is only C0 on it (see
/// [`image_options`]): with every step ending at a kink, the error control only
/// guards the inside of a cell, where the light is a polynomial.
pub const KINKED_IMAGE_RTOL: f64 = 1e-6;

/// The options of `robot` on the image of `field`, from `opts` (the field's). Point
/// motors (and the point robot) read the bilinear interpolant, only C0 across the
/// grid lines between pixel centres: their steps end where a motor next crosses one
/// ([`super::image_field::kink_bound`]), integrated by Bogacki–Shampine 3(2) at
/// [`KINKED_IMAGE_RTOL`] (bench/README.md, "Image robots and kinks": at a smaller
/// worst end-point error than Dormand–Prince at the field's 1e-8 without the bound,
/// 3 to 6 times fewer evaluations). Box-mean sensors read a C1 light, which the
/// field's own step control integrates best as it is: their options are `opts`.
pub fn image_options(field: &Field, robot: &Model, opts: &SimOptions) -> SimOptions {
    let mut o = opts.clone();
    let boxed = matches!(robot.kind, super::robot::Kind::FiniteWidth { .. })
        && robot.sensor.is_some_and(|s| s.size_um > 0.0);
    if !boxed {
        o.ode.step_bound = Some(super::image_field::kink_bound(&field.pixel_grid(), robot));
        o.ode.method = ode::dopri::Method::BogackiShampine32;
        o.ode.rtol = KINKED_IMAGE_RTOL;
        o.ode.atol = KINKED_IMAGE_RTOL;
    }
    o
}

/// The smallest length on which light can change unseen by the step control: lens
/// radii, scales, the frame.
pub(crate) fn lens_length(field: &Field) -> f64 {
    let [x0, x1, y0, y1] = field.extent_um;
    let mut l = (x1 - x0).min(y1 - y0);
    for p in &field.placements {
        let reach = match p.footprint {
            prog::Footprint::Disk(c) => c * p.size,
            prog::Footprint::Band(c) => c * p.size,
            prog::Footprint::Whole => p.size,
        };
        l = l.min(reach);
    }
    l.max(field.pixel_um)
}

/// The smallest length of the field's features: [`lens_length`] and the shortest
/// side of each region (a noise kick must not jump a corridor).
pub(crate) fn feature_length(field: &Field) -> f64 {
    let mut l = lens_length(field);
    for r in &field.regions {
        let n = r.polygon.len();
        for k in 0..n {
            let (a, b) = (r.polygon[k], r.polygon[(k + 1) % n]);
            l = l.min((a[0] - b[0]).hypot(a[1] - b[1]));
        }
    }
    l.max(field.pixel_um)
}

/// Everything the expectations of `v` and the laws of the field will measure on a
/// trajectory (see `expect.rs` and `laws.rs`), asked before it is compacted.
pub(crate) fn queries(field: &Field, v: &prog::Verify) -> Queries {
    let mut q = Queries::default();
    for e in &v.expects {
        match e.kind {
            ExpectKind::Arrive {
                target,
                within_um,
                by_s,
            } => {
                q.targets.push(target);
                if by_s.is_some() {
                    q.visits.push(vec![(target, within_um)]);
                }
            }
            ExpectKind::Returns { tol_um } => q
                .returns_away
                .push(measure::returns_away(tol_um, field.robot.width_um)),
            ExpectKind::Period { .. } => q.period = true,
            ExpectKind::Visit { ref stops } => q.visits.push(super::expect::chain(stops)),
            ExpectKind::NoCollision { within_um } => {
                q.track_dt = Some(super::collision::block_dt(field, v, within_um));
            }
            _ => {}
        }
    }
    // Laws: a metric alone (its `returns` and `period` rows) and the lenses crossed
    // (by path points, which compaction keeps within about a pixel).
    if let Some(only) = alone(field) {
        q.return_time_away.push(0.1 * only.size);
        q.period = true;
    }
    q
}

/// The one placement of a field that is a metric alone (no regions): the field
/// whose laws table has `returns` and `period` rows (`laws.rs`), measured on dense
/// output whatever the block expects, so no law row is silently left out.
pub(crate) fn alone(field: &Field) -> Option<&prog::Placed> {
    match field.placements.as_slice() {
        [only] if field.regions.is_empty() => Some(only),
        _ => None,
    }
}

/// Attempted integration steps (accepted and rejected) before a robot's
/// integration is given up as failed.
pub const MAX_STEPS: usize = 100_000;

/// Budgets for one field's robots, checked before anything is simulated.
pub const STEP_BUDGET: f64 = 1e8;
/// Bytes of memory for one field's robots.
pub const MEMORY_BUDGET: f64 = 4e9;

/// What simulating one field's robots is expected to cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cost {
    pub robots: usize,
    /// Integration steps over all robots, both on the field and on the image: at
    /// least the time limit over the longest step allowed, at most the step limit.
    pub steps: f64,
    /// Bytes held at the end: every robot's kept path (two trajectories each). While
    /// it runs, a robot also holds its steps until it is compacted: at most the
    /// step limit, about 25 MB, per thread.
    pub bytes: f64,
}

impl Cost {
    /// Rough CPU seconds, at about 15 µs per step (measured on a release build).
    pub fn cpu_seconds(&self) -> f64 {
        self.steps * 15e-6
    }

    pub fn within_budget(&self) -> bool {
        self.steps <= STEP_BUDGET && self.bytes <= MEMORY_BUDGET
    }
}

/// Estimate the cost of a field's robots from their count and time limits.
pub fn cost(field: &Field) -> Cost {
    let mut c = Cost {
        robots: 0,
        steps: 0.0,
        bytes: 0.0,
    };
    // Per kept path point: the point, its step's time, state and dense output.
    let per_step = 8.0 * (4.0 + 1.0 + 4.0 + 22.0);
    for v in &field.verifies {
        for g in &v.groups {
            let opts = options(field, v, g.duration_s);
            let steps = (g.duration_s / opts.ode.max_step)
                .ceil()
                .clamp(1.0, MAX_STEPS as f64);
            let n = g.starts.len() as f64;
            // `samples N`: this partition's share of N draws per start, each as
            // costly as a nominal robot; only a few per start keep their paths.
            let share =
                v.samples.unwrap_or(0) as f64 / v.partition.map_or(1, |p| p[1]).max(1) as f64;
            let drawn = share.min(super::sample::DRAWN_PER_START as f64);
            c.robots += g.starts.len() + (n * share).ceil() as usize;
            c.steps += 2.0 * n * (1.0 + share) * steps;
            // A long trajectory is compacted to its path points (32 bytes each).
            let kept = if steps > measure::MAX_PATH_POINTS as f64 {
                measure::MAX_PATH_POINTS as f64 * 32.0
            } else {
                steps * per_step
            };
            c.bytes += 2.0 * n * (1.0 + drawn) * (kept + 1024.0);
            c.bytes += 2.0 * n * share * (64.0 + v.expects.len() as f64);
        }
    }
    c
}

/// Run one verify block; `tick` is called once per finished robot (for progress).
/// Regions are read through a table of its own when the block has at least
/// [`TABLE_MIN_ROBOTS`] robots (see [`run_block_with`]).
pub fn run_block(
    field: &Field,
    model: &FieldModel,
    image: &ImageField,
    cal: &Calibration,
    v: &prog::Verify,
    first_id: usize,
    tick: &(dyn Fn() + Sync),
) -> Vec<RobotRun> {
    let robots: usize = v.groups.iter().map(|g| g.starts.len()).sum();
    let table =
        (robots >= TABLE_MIN_ROBOTS).then(|| Table::for_robots(model, field.pixel_grid(), robots));
    run_block_with(field, model, table.as_ref(), image, cal, v, first_id, tick)
}

/// [`run_block`], reading regions of the analytic field through `table` when given
/// (checked against the exact map, `tabulated.rs`), else mapping each robot's own
/// points exactly.
#[allow(clippy::too_many_arguments)]
pub fn run_block_with(
    field: &Field,
    model: &FieldModel,
    table: Option<&Table>,
    image: &ImageField,
    cal: &Calibration,
    v: &prog::Verify,
    first_id: usize,
    tick: &(dyn Fn() + Sync),
) -> Vec<RobotRun> {
    let robot = robot_model(field, cal, v.model);
    let jobs: Vec<(Pose, f64)> = v
        .groups
        .iter()
        .flat_map(|g| g.starts.iter().map(move |s| (*s, g.duration_s)))
        .collect();
    let queries = queries(field, v);
    // About a pixel: what the paths picture resolves.
    let cell = field.pixel_um;
    jobs.par_iter()
        .enumerate()
        .map(|(i, &(start, duration))| {
            let mut opts = options(field, v, duration);
            // Nominal robots of a metric alone also serve its laws.
            opts.ode.dense |= alone(field).is_some();
            let mut on_field = match table {
                Some(table) => simulate(&Tabulated::new(table, model), &robot, start, &opts),
                None => simulate(&Tracked::new(model), &robot, start, &opts),
            };
            // Measured here, in parallel, rather than when the block is judged.
            measure::measure_visits(&mut on_field, &queries);
            measure::compact(&mut on_field, start, &queries, cell);
            let io = image_options(field, &robot, &opts);
            let mut on_image = simulate(image as &dyn Scene, &robot, start, &io);
            measure::measure_visits(&mut on_image, &queries);
            measure::compact(&mut on_image, start, &queries, cell);
            tick();
            RobotRun {
                id: first_id + i,
                start,
                duration_s: duration,
                field: on_field,
                image: on_image,
            }
        })
        .collect()
}

/// Why the integrator gave up, for warnings and expectation details.
/// Whether a robot ran out of time before it moved a body width: any verdict on it
/// would hold at t = 0 (`no wall contact`, `turned 0`, `none leaves frame`), so it
/// counts against every expectation, like a failed integration.
pub fn did_not_move(t: &Trajectory, width_um: f64) -> bool {
    t.outcome == Outcome::Timeout && t.path_length < width_um
}

pub fn failure_reason(o: Outcome) -> Option<String> {
    match o {
        Outcome::Failed(ode::dopri::Status::MaxSteps) => Some(format!(
            "the integrator reached its step limit ({MAX_STEPS} steps)"
        )),
        Outcome::Failed(ode::dopri::Status::StepTooSmall) => Some(
            "the integrator's step size underflowed (a singularity or a NaN in the field)"
                .to_string(),
        ),
        Outcome::Failed(s) => Some(format!("the integrator failed ({s:?})")),
        _ => None,
    }
}

pub fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Arrived => "arrived",
        Outcome::Wall => "wall",
        Outcome::LeftFrame => "left_frame",
        Outcome::Exited => "exited",
        Outcome::Stalled => "stalled",
        Outcome::Timeout => "timeout",
        Outcome::Failed(_) => "integrator_failed",
    }
}
