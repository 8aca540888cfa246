//! Stage 7, report: what a build found, as `NAME.report.json`.
//! Sections grow with the stages; the names here stay.

use serde::Serialize;

use crate::check::adjacency::Joint;
use crate::emit::IntensityStats;
use crate::resolve::program::Field;

#[derive(Clone, Debug, Serialize)]
pub struct FrameReport {
    pub width_px: u32,
    pub height_px: u32,
    pub pixel_um: f64,
    /// `[x0, x1, y0, y1]`
    pub extent_um: [f64; 4],
}

#[derive(Clone, Debug, Serialize)]
pub struct RobotReport {
    pub width_um: f64,
    pub speed_um_per_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_turn_radius_um: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub saturation: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct ProjectorReport {
    pub gamma: f64,
    pub floor: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub field: String,
    pub frame: FrameReport,
    pub robot: RobotReport,
    pub projector: ProjectorReport,
    pub intensity: IntensityStats,
    pub adjacency: Vec<Joint>,
    pub warnings: Vec<String>,
}

impl Report {
    pub fn new(
        field: &Field,
        intensity: IntensityStats,
        adjacency: Vec<Joint>,
        warnings: Vec<String>,
    ) -> Report {
        Report {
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
            },
            projector: ProjectorReport {
                gamma: field.projector.gamma,
                floor: field.projector.floor,
            },
            intensity,
            adjacency,
            warnings,
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("report serialises") + "\n"
    }
}
