//! A volume's report, `NAME.report.json` and `NAME.report.md`: like a field's, with
//! `volume` (the box of voxels) where a field has `frame`. Its JSON Schema is
//! published as `docs/volume-report.schema.json` (kept equal by
//! `tests/report_schema.rs`).

use std::borrow::Cow;
use std::fmt::Write;

use schemars::{JsonSchema, Schema, SchemaGenerator, json_schema};
use serde::{Serialize, Serializer};

use crate::check::adjacency::Joint;
use crate::emit::slices::Slices;
use crate::resolve::volume::Volume;
use crate::verify::Law;
use crate::verify::expect::ExpectResult;
use crate::verify::run::On;
use crate::verify::volume::VolumeBlock;

use super::volume_partial::VolumePartition;

/// The volume report format and its version.
pub const VOLUME_REPORT_SCHEMA: &str = "urn:stmc:volume-report:1";

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct VolumeSchemaId;

impl Serialize for VolumeSchemaId {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(VOLUME_REPORT_SCHEMA)
    }
}

impl JsonSchema for VolumeSchemaId {
    fn schema_name() -> Cow<'static, str> {
        "VolumeSchemaId".into()
    }

    fn inline_schema() -> bool {
        true
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "The volume report format and its version.",
            "type": "string",
            "const": VOLUME_REPORT_SCHEMA
        })
    }
}

#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct VolumeBoxReport {
    /// Voxels along x, y, z.
    pub size_voxels: [u32; 3],
    pub voxel_um: f64,
    /// `[[x0, x1], [y0, y1], [z0, z1]]`
    pub extent_um: [[f64; 2]; 3],
    /// The slices: `NAME.z/0000.png` (z0) upwards.
    pub slices: String,
}

#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct VolumeRobotReport {
    pub width_um: f64,
    pub speed_um_per_s: f64,
}

#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct VolumeIntensityReport {
    /// Smallest and largest valid intensity at voxel centres (program units).
    pub min: f64,
    pub max: f64,
    /// Intensity shown as 16-bit white (the brightest voxel centre).
    pub white: f64,
    /// Fraction of voxels where the index is not positive or not a number (black).
    pub invalid_fraction: f64,
}

#[derive(Clone, Debug, Serialize, JsonSchema)]
pub struct VolumeReport {
    /// Which report format this is: `urn:stmc:volume-report:N`.
    #[serde(rename = "$schema")]
    pub schema: VolumeSchemaId,
    pub field: String,
    pub volume: VolumeBoxReport,
    pub robot: VolumeRobotReport,
    pub intensity: VolumeIntensityReport,
    /// Every lens's rim against the background, and touching lenses.
    pub adjacency: Vec<Joint>,
    pub blocks: Vec<VolumeBlock>,
    /// Every block's expectations, in order.
    pub expectations: Vec<ExpectResult>,
    /// What the metrics' laws predict against the robots on the analytic field
    /// (`robot`: its place among the blocks' robots, in order, from 0).
    pub laws: Vec<Law>,
    pub warnings: Vec<String>,
    /// `--partition K/N`: this run's share of the samples, record by record, for
    /// `stmc merge` (`volume_partial.rs`); absent from a whole run's report, so not
    /// in its schema.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(skip)]
    pub partition: Option<VolumePartition>,
}

/// The Markdown expectations section of a volume's report: `(text, passed,
/// detail)` per expectation (the merge renders it from the merged verdicts).
pub fn expectations_markdown(rows: &[(&str, bool, &str)]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "## Expectations\n");
    let _ = writeln!(s, "| | expectation | detail |\n|---|---|---|");
    for (text, passed, detail) in rows {
        let mark = if *passed { "pass" } else { "**FAIL**" };
        let _ = writeln!(s, "| {mark} | `{text}` | {detail} |");
    }
    s
}

impl VolumeReport {
    pub fn new(
        v: &Volume,
        slices: &Slices,
        adjacency: Vec<Joint>,
        blocks: Vec<VolumeBlock>,
        laws: Vec<Law>,
        warnings: Vec<String>,
    ) -> VolumeReport {
        let n = slices.values.len().max(1);
        let partition = super::volume_partial::section(v, &blocks);
        let mut report = VolumeReport {
            schema: VolumeSchemaId,
            field: v.name.clone(),
            volume: VolumeBoxReport {
                size_voxels: v.size_vox,
                voxel_um: v.voxel_um,
                extent_um: v.extent_um,
                slices: format!("{}.z", v.name),
            },
            robot: VolumeRobotReport {
                width_um: v.robot.width_um,
                speed_um_per_s: v.robot.speed_um_per_s,
            },
            intensity: VolumeIntensityReport {
                min: slices.min,
                max: slices.white,
                white: slices.white,
                invalid_fraction: slices.invalid as f64 / n as f64,
            },
            adjacency,
            expectations: blocks
                .iter()
                .flat_map(|b| b.expectations.iter().cloned())
                .collect(),
            blocks,
            laws,
            warnings,
            partition,
        };
        // A partial report carries the Markdown around what the samples decide.
        if report.partition.is_some() {
            let frame = report.markdown_frame();
            if let Some(p) = report.partition.as_mut() {
                p.markdown = frame;
            }
        }
        report
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("report serialises") + "\n"
    }

    /// `NAME.report.md`.
    pub fn markdown(&self) -> String {
        let [head, tail] = self.markdown_frame();
        let rows: Vec<(&str, bool, &str)> = self
            .expectations
            .iter()
            .map(|e| (e.text.as_str(), e.passed, e.detail.as_str()))
            .collect();
        format!("{head}{}{tail}", expectations_markdown(&rows))
    }

    /// The Markdown report before and after its expectations section.
    pub fn markdown_frame(&self) -> [String; 2] {
        let mut s = String::new();
        let b = &self.volume;
        let side = |i: usize| (b.extent_um[i][1] - b.extent_um[i][0]) / 1000.0;
        let _ = writeln!(s, "# Volume `{}`\n", self.field);
        let _ = writeln!(
            s,
            "{} × {} × {} voxels of {} µm ({} × {} × {} mm). Robots {} µm wide, {} µm/s at white (intensity {}).\n",
            b.size_voxels[0],
            b.size_voxels[1],
            b.size_voxels[2],
            b.voxel_um,
            side(0),
            side(1),
            side(2),
            self.robot.width_um,
            self.robot.speed_um_per_s,
            self.intensity.white
        );
        let head = std::mem::take(&mut s);
        if !self.laws.is_empty() {
            s.push('\n');
            super::markdown::laws_table(&mut s, &self.laws);
        }
        let _ = writeln!(s, "\n## Robots\n");
        let _ = writeln!(
            s,
            "| block | model | on | start (µm) | end (µm) | outcome | t (s) | turned (°) |\n|---|---|---|---|---|---|---|---|"
        );
        let p = |v: [f64; 3]| format!("({:.1}, {:.1}, {:.1})", v[0], v[1], v[2]);
        for blk in &self.blocks {
            for r in &blk.robots {
                for on in [On::Field, On::Image] {
                    let run = r.on(on);
                    // An outcome that differs from the field's is marked.
                    let outcome = if on == On::Image && r.differs {
                        format!("**{}**", run.outcome)
                    } else {
                        run.outcome.clone()
                    };
                    let _ = writeln!(
                        s,
                        "| {} | {} | {} | {} | {} | {} | {:.1} | {:.2} |",
                        blk.name.as_deref().unwrap_or("-"),
                        blk.model,
                        on.name(),
                        p(r.start),
                        p(run.end),
                        outcome,
                        run.t_end,
                        run.turned_deg
                    );
                }
            }
        }
        if !self.warnings.is_empty() {
            let _ = writeln!(s, "\n## Warnings\n");
            for w in &self.warnings {
                let _ = writeln!(s, "- {w}");
            }
        }
        [head, s]
    }
}

/// The volume report's schema, as published (pretty JSON, one trailing newline).
pub fn volume_schema_json() -> String {
    let mut schema = schemars::schema_for!(VolumeReport);
    schema.insert("$id".into(), VOLUME_REPORT_SCHEMA.into());
    schema.insert(
        "description".into(),
        "What `stmc build` found for one volume: NAME.report.json. See docs/report.md.".into(),
    );
    serde_json::to_string_pretty(&schema).expect("a schema serialises") + "\n"
}
