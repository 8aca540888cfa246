//! One `volume` through place → check → emit → verify → report, in memory; files
//! are written only when it all worked, as one set with the slices' folder.

use std::path::{Path, PathBuf};

use super::files;
use crate::diagnostic::{Code, Diagnostic};
use crate::emit::slices::{self, Slices};
use crate::place::volume::VolumeModel;
use crate::png::{Pixels, encode};
use crate::report::volume::VolumeReport;
use crate::resolve::program::Program;
use crate::resolve::volume::{ExpectKind3, Vec3, Volume};
use crate::units::{percent, show};
use crate::verify::volume::{VoxelField, run_volume};

/// A built volume, ready to write.
pub struct BuiltVolume {
    pub name: String,
    pub model: VolumeModel,
    pub slices: Slices,
    pub report: VolumeReport,
    /// Warnings worth showing with the program's text.
    pub warnings: Vec<Diagnostic>,
}

fn box_text(v: &Volume) -> String {
    let e = v.extent_um;
    format!(
        "the box spans x {} … {}, y {} … {}, z {} … {} um",
        show(e[0][0]),
        show(e[0][1]),
        show(e[1][0]),
        show(e[1][1]),
        show(e[2][0]),
        show(e[2][1])
    )
}

fn point(p: Vec3) -> String {
    format!("({}, {}, {}) um", show(p.x), show(p.y), show(p.z))
}

/// Robots and targets inside the box.
fn check(v: &Volume, model: &VolumeModel) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for b in &v.verifies {
        for g in &b.groups {
            let outside: Vec<Vec3> = g
                .starts
                .iter()
                .map(|s| s.pos)
                .filter(|&p| !model.contains(p))
                .collect();
            if let Some(&first) = outside.first() {
                out.push(
                    Diagnostic::error(
                        Code::StartOutsideFrame,
                        format!(
                            "{} of {} robots start outside the volume",
                            outside.len(),
                            g.starts.len()
                        ),
                    )
                    .label(g.span, format!("{} is outside", point(first)))
                    .help(format!(
                        "{}; a robot outside it has left the volume at t = 0",
                        box_text(v)
                    )),
                );
            }
        }
        for e in &b.expects {
            if let ExpectKind3::Arrive { target, .. } = e.kind
                && !model.contains(target)
            {
                out.push(
                    Diagnostic::error(Code::TargetOutsideFrame, "the target is outside the volume")
                        .label(e.span, format!("{} is outside", point(target)))
                        .help(box_text(v)),
                );
            }
        }
    }
    out
}

/// Refuse up front a volume whose robots would cost out of proportion, as a field.
fn cost_check(v: &Volume) -> Option<Diagnostic> {
    let c = crate::verify::volume::cost::cost(v);
    if c.within_budget() {
        return None;
    }
    let weight = |b: &crate::resolve::volume::Verify3, g: &crate::resolve::volume::RobotGroup3| {
        g.starts.len() as f64 * (1 + b.samples.unwrap_or(0)) as f64 * g.duration_s
    };
    let span = v
        .verifies
        .iter()
        .flat_map(|b| b.groups.iter().map(move |g| (weight(b, g), g.span)))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map_or(v.span, |(_, s)| s);
    let sampled = v.verifies.iter().any(|b| b.samples.is_some());
    Some(super::cost_diagnostic(&c, "volume", &v.name, span, sampled))
}

/// Place and check a volume without sampling or simulating (`stmc check`): rims
/// meet the background and each other, robots and targets lie in the box.
pub fn check_volume(program: &Program, v: &Volume) -> Vec<Diagnostic> {
    if let Some(d) = cost_check(v) {
        return vec![d];
    }
    let model = VolumeModel::new(program, v);
    let (_, mut errors) = crate::check::volume::check(v, &model);
    errors.extend(check(v, &model));
    errors
}

/// Build one volume. `Err` holds the errors that stop it.
pub fn build_volume(program: &Program, v: &Volume) -> Result<BuiltVolume, Vec<Diagnostic>> {
    if let Some(d) = cost_check(v) {
        return Err(vec![d]);
    }
    let model = VolumeModel::new(program, v);
    let (joints, mut errors) = crate::check::volume::check(v, &model);
    errors.extend(check(v, &model));
    if !errors.is_empty() {
        return Err(errors);
    }
    let slices = slices::sample(&model, v);
    if slices.white <= 0.0 {
        return Err(vec![
            Diagnostic::error(Code::BlackImage, "no voxel of the volume is lit")
                .label(v.span, "the index is not positive anywhere in the box")
                .help("a metric's index must stay positive where it applies"),
        ]);
    }
    let mut warnings = Vec::new();
    if slices.invalid > 0 {
        warnings.push(
            Diagnostic::warning(
                Code::InvalidIndex,
                format!(
                    "the index is not positive over {} of the volume",
                    percent(slices.invalid as f64 / slices.values.len() as f64)
                ),
            )
            .label(v.span, "shown black there")
            .help("a metric's index must stay positive wherever it applies: shrink its scale or limit it with `within`"),
        );
    }
    // Robots also run on the slices as they are written (16-bit, read back).
    let image = VoxelField::new(v, slices.gray16_all(), slices.white);
    let blocks = run_volume(v, &model, &image, slices.white);
    for (b, blk) in v.verifies.iter().zip(&blocks) {
        let failed = blk
            .robots
            .iter()
            .filter(|r| {
                r.field.outcome.starts_with("failed") || r.image.outcome.starts_with("failed")
            })
            .count();
        if failed > 0 {
            warnings.push(
                Diagnostic::warning(
                    Code::IntegrationFailed,
                    format!("{failed} robots' integration failed (on the field or the image)"),
                )
                .label(b.span, "in this block")
                .help("their outcome is `failed` and every expectation judged on them fails; a shorter time limit (`for T`) may help"),
            );
        }
    }
    let k = v.robot.speed_um_per_s / slices.white;
    let laws = crate::verify::volume::laws::laws(program, v, &model, &blocks, k);
    warnings.extend(super::law_warnings(v.span, "volume", &laws));
    let texts = warnings.iter().map(|d| d.message.clone()).collect();
    let report = VolumeReport::new(v, &slices, joints, blocks, laws, texts);
    Ok(BuiltVolume {
        name: v.name.clone(),
        model,
        slices,
        report,
        warnings,
    })
}

impl BuiltVolume {
    /// `--sensitivity`: each sampled block's expectations with one quantity
    /// varied at a time, on the field and the slices as built.
    pub fn sensitivity(&self, v: &Volume) -> crate::verify::sensitivity::Sensitivity {
        let image = VoxelField::new(v, self.slices.gray16_all(), self.slices.white);
        crate::verify::volume::sensitivity::analyse_volume(
            v,
            &self.model,
            &image,
            self.slices.white,
        )
    }

    /// The slices' sidecar, `NAME.z.json`: what a user needs to place them.
    pub fn sidecar(&self, v: &Volume) -> String {
        let first: [f64; 3] = slices::voxel_centre(v, 0, 0, 0).into();
        let value = serde_json::json!({
            "volume": v.name,
            "slices": format!("{}.z", v.name),
            "count": self.slices.size[2],
            "size_voxels": v.size_vox,
            "voxel_um": v.voxel_um,
            "extent_um": v.extent_um,
            "first_voxel_centre_um": first,
            "layout": "slice k (NAME.z/kkkk.png) is the layer z = z0 + (k + 0.5) voxel; its rows run from y1 (top) down, its columns from x0",
            "gray": "16-bit, linear in intensity: 65535 is white",
            "white": self.slices.white,
        });
        serde_json::to_string_pretty(&value).expect("sidecar serialises") + "\n"
    }

    /// Every output: the files and the slices' folder.
    pub fn encode(&self, v: &Volume) -> (files::Files, Vec<(String, files::Files)>) {
        let [nx, ny, nz] = self.slices.size;
        let slices: files::Files = (0..nz)
            .map(|k| {
                (
                    format!("{k:04}.png"),
                    encode(nx, ny, Pixels::Gray16(&self.slices.gray16(k))),
                )
            })
            .collect();
        let files = vec![
            (
                format!("{}.z.json", self.name),
                self.sidecar(v).into_bytes(),
            ),
            (
                format!("{}.report.json", self.name),
                self.report.to_json().into_bytes(),
            ),
            (
                format!("{}.report.md", self.name),
                self.report.markdown().into_bytes(),
            ),
            (
                format!("{}.paths.png", self.name),
                crate::report::paths3d::picture(
                    v,
                    &self.model,
                    self.slices.white,
                    &self.report.blocks,
                ),
            ),
        ];
        (files, vec![(format!("{}.z", self.name), slices)])
    }

    /// Write everything as one set: every file and the folder, or none.
    pub fn write(&self, v: &Volume, dir: &Path) -> Result<Vec<PathBuf>, files::WriteError> {
        let (files, folders) = self.encode(v);
        files::write_set_with_folders(dir, &files, &folders)
    }
}
