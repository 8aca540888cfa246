//! Stage 7, report: what a build found, as `NAME.report.json` and, for people,
//! `NAME.report.md`. Section names stay stable; sections may grow.

pub mod canvas;
pub mod flatten;
pub mod json;
pub mod legend;
pub mod markdown;
pub mod partial;
pub mod paths;
pub mod paths3d;
pub mod samples;
pub mod scale_bar;
pub mod schema;
pub mod step_curve;
pub mod stroke_font;
pub mod timeline;
pub mod volume;
pub mod volume_partial;

use schemars::JsonSchema;
use serde::Serialize;

use crate::check::adjacency::Joint;
use crate::emit::IntensityStats;
use crate::resolve::program::Field;
use crate::verify::run::outcome_name;
use crate::verify::simulate::{Pose, Trajectory};
use crate::verify::{ExpectResult, Law, On, Verification};

#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct PoseReport {
    pub x_um: f64,
    pub y_um: f64,
    pub heading_deg: f64,
}

impl PoseReport {
    fn new(p: Pose) -> PoseReport {
        PoseReport {
            x_um: p.x,
            y_um: p.y,
            heading_deg: p.heading.to_degrees(),
        }
    }
}

#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct RobotEntry {
    pub id: usize,
    pub start: PoseReport,
    pub outcome: &'static str,
    pub t_end_s: f64,
    pub end: PoseReport,
    pub turned_deg: f64,
    pub path_um: f64,
    pub min_wall_clearance_um: Option<f64>,
    pub on: &'static str,
    /// The outcome on the field and on the image differ.
    pub differs: bool,
    /// With `samples N`: each expectation over this start's samples.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    #[schemars(default)]
    pub samples: Vec<samples::SampleStats>,
    /// With `samples N` and `arrive`: when the samples that arrived did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arrival_s: Option<samples::Arrival>,
    /// With `visit … then …`: when it met each stop, chain by chain.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    #[schemars(default)]
    pub visits: Vec<timeline::VisitReport>,
}

impl RobotEntry {
    fn new(id: usize, start: Pose, t: &Trajectory, on: On, differs: bool) -> RobotEntry {
        RobotEntry {
            id,
            start: PoseReport::new(start),
            outcome: outcome_name(t.outcome),
            t_end_s: t.t_end,
            end: PoseReport::new(t.end),
            turned_deg: t.turned.to_degrees(),
            path_um: t.path_length,
            min_wall_clearance_um: t.min_clearance,
            on: on.name(),
            differs,
            samples: Vec::new(),
            arrival_s: None,
            visits: Vec::new(),
        }
    }
}

#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct MapReport {
    pub region: String,
    pub kind: String,
    pub vertices: usize,
    /// The worse of the two below.
    pub accuracy: f64,
    /// Largest relative error of an integrated side length.
    pub side_residual: f64,
    /// Largest distance of the mapped virtual boundary from the polygon, relative to its diameter.
    pub boundary_error: f64,
    pub min_prevertex_spacing: f64,
    /// max |f'| / min |f'| along the boundary.
    pub derivative_span: f64,
}

#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct FrameReport {
    pub width_px: u32,
    pub height_px: u32,
    pub pixel_um: f64,
    /// `[x0, x1, y0, y1]`
    pub extent_um: [f64; 4],
}

#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct RobotReport {
    pub width_um: f64,
    pub speed_um_per_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_turn_radius_um: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub saturation: Option<f64>,
    /// Each motor's photovoltaic cell: side (square) or diameter (disk); absent for
    /// point motors.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_um: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensor_shape: Option<&'static str>,
}

#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct ProjectorReport {
    /// The power law's exponent and floor; absent when a measured `response`
    /// replaces them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gamma: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub floor: Option<f64>,
    /// The measured response table and flat field, as the program names them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub response: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flatfield: Option<String>,
    /// `none`, `diffusion` or `ordered`.
    pub dither: &'static str,
    /// The optics' Gaussian point spread (sigma) the image robots ran on; absent
    /// when sharp.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blur_um: Option<f64>,
}

fn one_frame(n: &usize) -> bool {
    *n <= 1
}

/// What the images cover, and how faithfully the image robots see the design's
/// gradient (`verify::gradient`).
#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct IntensityReport {
    #[serde(flatten)]
    pub stats: IntensityStats,
    /// RMS error of the gradient the image robots read against the design's, in
    /// white per mm; absent when no point qualifies.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gradient_rms_error: Option<f64>,
    /// RMS of the design's gradient over the same points, white per mm.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gradient_rms: Option<f64>,
    pub gradient_samples: usize,
    /// Frames the gradient figures pool (a sequence's distinct images, up to 8,
    /// spread over it); absent for a static field (one frame).
    #[serde(default, skip_serializing_if = "one_frame")]
    pub gradient_frames: usize,
}

#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct Report {
    /// Which report format this is: `urn:stmc:report:N` (docs/report.md).
    #[serde(rename = "$schema")]
    pub schema: schema::SchemaId,
    pub field: String,
    pub frame: FrameReport,
    pub robot: RobotReport,
    /// A field that varies in time: its phases in playing order (absent for a
    /// static field or one without phases).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    #[schemars(default)]
    pub phases: Vec<timeline::PhaseReport>,
    pub projector: ProjectorReport,
    pub intensity: IntensityReport,
    pub maps: Vec<MapReport>,
    pub adjacency: Vec<Joint>,
    pub robots: Vec<RobotEntry>,
    pub expectations: Vec<ExpectResult>,
    pub laws: Vec<Law>,
    pub warnings: Vec<String>,
    /// `--partition K/N`: this run's share of the samples, record by record, for
    /// `stmc merge`; absent from a whole run's report, so not in its schema (a
    /// partial report is an exchange file between `stmc test` and `stmc merge`).
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(skip)]
    pub partition: Option<partial::Partition>,
}

impl Report {
    pub fn new(
        field: &Field,
        intensity: IntensityStats,
        maps: Vec<MapReport>,
        adjacency: Vec<Joint>,
        v: &Verification,
        warnings: Vec<String>,
    ) -> Report {
        let mut robots = Vec::new();
        for r in &v.robots {
            let differs = r.field.outcome != r.image.outcome;
            let block = v.blocks.iter().position(|b| b.contains(&r.id));
            for (t, on) in [(&r.field, On::Field), (&r.image, On::Image)] {
                let mut e = RobotEntry::new(r.id, r.start, t, on, differs);
                if let Some(b) = block {
                    e.visits = timeline::visits(field, b, t);
                }
                robots.push(e);
            }
        }
        samples::attach(field, v, &mut robots);
        let mut report = Report {
            schema: schema::SchemaId,
            field: field.name.clone(),
            frame: FrameReport {
                width_px: field.width_px,
                height_px: field.height_px,
                pixel_um: field.pixel_um,
                extent_um: field.extent_um,
            },
            robot: RobotReport {
                width_um: field.robot.width_um,
                speed_um_per_s: field.robot.speed_um_per_s,
                min_turn_radius_um: field.robot.min_turn_radius_um,
                saturation: field.robot.saturation,
                sensor_um: field.robot.sensor.map(|c| c.size_um),
                sensor_shape: field.robot.sensor.map(|c| c.shape.name()),
            },
            phases: timeline::phases(field),
            projector: {
                let p = &field.projector;
                let power = p.response.is_none();
                ProjectorReport {
                    gamma: power.then_some(p.gamma),
                    floor: power.then_some(p.floor),
                    response: p.response.as_ref().map(|(path, _)| path.clone()),
                    flatfield: p.flatfield.as_ref().map(|(path, _)| path.clone()),
                    dither: p.dither.name(),
                    blur_um: (p.blur_um > 0.0).then_some(p.blur_um),
                }
            },
            intensity: IntensityReport {
                stats: intensity,
                gradient_rms_error: v.gradient.rms_error_per_mm,
                gradient_rms: v.gradient.rms_design_per_mm,
                gradient_samples: v.gradient.samples,
                gradient_frames: v.gradient.frames,
            },
            maps,
            adjacency,
            robots,
            expectations: v.expectations.clone(),
            laws: v.laws.clone(),
            warnings,
            partition: partial::section(field, v),
        };
        // A partial report carries the Markdown around what the samples decide.
        let frame = report.partition.is_some().then(|| markdown::frame(&report));
        if let (Some(p), Some(frame)) = (report.partition.as_mut(), frame) {
            p.markdown = frame;
        }
        report
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("report serialises") + "\n"
    }
}
