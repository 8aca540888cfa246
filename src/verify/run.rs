//! Simulate every robot of a verify block, on the analytic field and on the image.

use rayon::prelude::*;

use super::image_field::ImageField;
use super::robot::Model;
use super::scene::{Scene, Tracked};
use super::simulate::{Frame, Outcome, Pose, SimOptions, Target, Trajectory, simulate};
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
    m
}

/// Integration settings shared by every robot of a block.
pub fn options(field: &Field, v: &prog::Verify, duration: f64) -> SimOptions {
    let [x0, x1, y0, y1] = field.extent_um;
    let target = v.expects.iter().find_map(|e| match e.kind {
        ExpectKind::Arrive { within_um, target } => Some(Target {
            p: target,
            radius: within_um,
        }),
        _ => None,
    });
    let dense = v.expects.iter().any(|e| {
        matches!(
            e.kind,
            ExpectKind::Returns { .. } | ExpectKind::Period { .. }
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
    o.ode.rtol = 1e-8;
    o.ode.atol = 1e-8;
    o.ode.dense = dense;
    // In uniform light the error estimate is zero and steps grow without bound: a robot
    // must not step over a lens, nor over a target it could reach.
    let speed = field.robot.speed_um_per_s.max(1e-300);
    o.ode.max_step = 0.25 * feature_length(field) / speed;
    if let Some(t) = target {
        o.ode.max_step = o.ode.max_step.min(t.radius / speed);
    }
    o
}

/// The smallest length on which the field can change: lens radii, scales, the frame.
fn feature_length(field: &Field) -> f64 {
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
    // A step must not cross a corridor: the shortest side of each region bounds it.
    for r in &field.regions {
        let n = r.polygon.len();
        for k in 0..n {
            let (a, b) = (r.polygon[k], r.polygon[(k + 1) % n]);
            l = l.min((a[0] - b[0]).hypot(a[1] - b[1]));
        }
    }
    l.max(field.pixel_um)
}

/// Run one verify block; `tick` is called once per finished robot (for progress).
pub fn run_block(
    field: &Field,
    model: &FieldModel,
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
    jobs.par_iter()
        .enumerate()
        .map(|(i, &(start, duration))| {
            let opts = options(field, v, duration);
            let on_field = simulate(&Tracked::new(model), &robot, start, &opts);
            let on_image = simulate(image as &dyn Scene, &robot, start, &opts);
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

pub fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Arrived => "arrived",
        Outcome::Wall => "wall",
        Outcome::LeftFrame => "left_frame",
        Outcome::Exited => "exited",
        Outcome::Stalled => "stalled",
        Outcome::Timeout => "timeout",
        Outcome::Failed(_) => "failed",
    }
}
