//! A volume's paths picture, `NAME.paths.png`: three orthogonal projections side
//! by side (xy, xz, yz), each over the dimmed intensity of the box's mid-plane in
//! it, with every robot's path projected onto it, coloured by outcome (green
//! arrived, blue left, purple out of time, magenta failed): bold on the analytic
//! field, thin and faint on the slices as emitted; under them, fainter still, the
//! first paths of each start's samples (`samples N`, on the analytic field: the
//! ones `verify::volume::sample` keeps, as a field's picture draws its samples).
//! Below the panels, a legend
//! card and a scale bar (the panels share one scale), drawn with the 2D
//! picture's primitives.

use super::canvas::{Canvas, Ink, Pen};
use super::legend::{Legend, Swatch};
use super::scale_bar::ScaleBar;
use super::stroke_font::Lettering;
use crate::place::volume::VolumeModel;
use crate::resolve::volume::{Vec3, Volume};
use crate::verify::volume::judge::VolumeRun;
use crate::verify::volume::sample::Drawn3;
use crate::verify::volume::{Outcome3, VolumeBlock};

/// Pixels along the longer side of each panel.
const PANEL: usize = 320;
/// Gap between panels.
const GAP: usize = 8;
/// Height of the panels' names above them.
const TITLE: usize = 16;

const FONT: Lettering = Lettering { size: 8.0 };
const INK: Ink = Ink::solid([30, 30, 30]);

/// Outcomes in the legend's order: what the report says, the colour, the words.
const OUTCOMES: [(&str, [u8; 3], &str); 3] = [
    ("arrived", [30, 170, 60], "arrived"),
    ("left volume", [40, 90, 220], "left volume"),
    ("timeout", [150, 60, 200], "out of time"),
];
const FAILED: [u8; 3] = [230, 0, 200];

fn colour(outcome: &str) -> [u8; 3] {
    OUTCOMES
        .iter()
        .find(|o| o.0 == outcome)
        .map_or(FAILED, |o| o.1)
}

/// The report's words for a sample's outcome (`judge::report_run`'s, failures
/// as one).
fn label(o: Outcome3) -> &'static str {
    match o {
        Outcome3::Timeout => "timeout",
        Outcome3::LeftVolume => "left volume",
        Outcome3::Arrived => "arrived",
        Outcome3::Failed(_) => "failed",
    }
}

const FIELD_WIDTH: f32 = 1.6;
const IMAGE_WIDTH: f32 = 0.9;
const SAMPLE_WIDTH: f32 = 0.7;
const SAMPLE_ALPHA: f32 = 0.25;

struct Panel {
    /// Which coordinates are across and up.
    axes: [usize; 2],
    w: usize,
    h: usize,
    x0: usize,
}

pub fn picture(v: &Volume, model: &VolumeModel, white: f64, blocks: &[VolumeBlock]) -> Vec<u8> {
    let e = v.extent_um;
    let side = |i: usize| e[i][1] - e[i][0];
    let scale = PANEL as f64 / (0..3).map(side).fold(0.0, f64::max);
    let size = |i: usize| ((side(i) * scale).round() as usize).max(1);
    let mut panels = Vec::new();
    let mut x0 = 0;
    for axes in [[0, 1], [0, 2], [1, 2]] {
        let (w, h) = (size(axes[0]), size(axes[1]));
        panels.push(Panel { axes, w, h, x0 });
        x0 += w + GAP;
    }
    let width = x0 - GAP;
    let panels_h = panels.iter().map(|p| p.h).max().unwrap_or(1);
    let legend = legend(blocks, scale);
    let (_, lh) = legend.size(width as f32);
    let band = (lh + 2.0 * legend_margin()).ceil() as usize;
    let height = TITLE + panels_h + band;
    let mut rgb = vec![[255u8; 3]; width * height];
    let mid = Vec3::from_fn(|i, _| 0.5 * (e[i][0] + e[i][1]));
    for p in &panels {
        for row in 0..p.h {
            for col in 0..p.w {
                let mut q = mid;
                q[p.axes[0]] = e[p.axes[0]][0] + (col as f64 + 0.5) / scale;
                q[p.axes[1]] = e[p.axes[1]][1] - (row as f64 + 0.5) / scale;
                let i = model.intensity(q) / white;
                // Dimmed so that paths show: 0.35 … 0.85 of white.
                let g = if i.is_finite() && i > 0.0 {
                    (255.0 * (0.35 + 0.5 * i.min(1.0))).round() as u8
                } else {
                    0
                };
                rgb[(TITLE + row) * width + p.x0 + col] = [g, g, g];
            }
        }
    }
    let mut canvas = Canvas::from_rgb(width, height, rgb);
    for p in &panels {
        let name: String = p.axes.iter().map(|&a| ['x', 'y', 'z'][a]).collect();
        FONT.draw(&mut canvas, &name, p.x0 as f32 + 2.0, 4.0, INK);
    }
    let robots: Vec<_> = blocks.iter().flat_map(|b| &b.robots).collect();
    for p in &panels {
        let to_px = |q: Vec3| {
            (
                (p.x0 as f64 + (q[p.axes[0]] - e[p.axes[0]][0]) * scale) as f32,
                (TITLE as f64 + (e[p.axes[1]][1] - q[p.axes[1]]) * scale) as f32,
            )
        };
        let mut path = |path: &[(f64, Vec3)], outcome: &str, width: f32, alpha: f32| {
            if path.len() < 2 {
                return;
            }
            let pen = Pen {
                width,
                ink: Ink::faint(colour(outcome), alpha),
            };
            canvas.stroke(pen, |pb| {
                let (x, y) = to_px(path[0].1);
                pb.move_to(x, y);
                for &(_, q) in &path[1..] {
                    let (x, y) = to_px(q);
                    pb.line_to(x, y);
                }
            });
        };
        for d in samples(blocks) {
            path(&d.path, label(d.outcome), SAMPLE_WIDTH, SAMPLE_ALPHA);
        }
        // The slices' robots under the field's, so both show where they agree.
        let mut run = |r: &VolumeRun, width, alpha| path(&r.path, &r.outcome, width, alpha);
        for r in &robots {
            run(&r.image, IMAGE_WIDTH, 0.6);
        }
        for r in &robots {
            run(&r.field, FIELD_WIDTH, 1.0);
        }
        for r in &robots {
            canvas.disk(to_px(r.start.into()), 2.5, Ink::solid([0, 0, 0]));
        }
    }
    let m = legend_margin();
    legend.draw(&mut canvas, m, (TITLE + panels_h) as f32 + m);
    canvas.png()
}

/// The drawn samples of every block, in order.
fn samples(blocks: &[VolumeBlock]) -> impl Iterator<Item = &Drawn3> {
    blocks
        .iter()
        .flat_map(|b| b.sampled.iter().flat_map(|s| &s.drawn))
}

fn legend_margin() -> f32 {
    0.6 * FONT.size
}

fn legend(blocks: &[VolumeBlock], scale: f64) -> Legend {
    let grey = [60, 60, 60];
    let mut entries = vec![
        (
            Swatch::Line(Pen {
                width: FIELD_WIDTH,
                ink: Ink::solid(grey),
            }),
            "robot on the field".to_string(),
        ),
        (
            Swatch::Line(Pen {
                width: IMAGE_WIDTH,
                ink: Ink::faint(grey, 0.6),
            }),
            "robot on the slices".to_string(),
        ),
    ];
    if samples(blocks).next().is_some() {
        entries.push((
            Swatch::Line(Pen {
                width: SAMPLE_WIDTH,
                ink: Ink::faint(grey, SAMPLE_ALPHA),
            }),
            "sampled robot".to_string(),
        ));
    }
    entries.push((Swatch::Dot(2.0, [0, 0, 0]), "start".to_string()));
    let outcomes: Vec<&str> = blocks
        .iter()
        .flat_map(|b| &b.robots)
        .flat_map(|r| [r.field.outcome.as_str(), r.image.outcome.as_str()])
        .chain(samples(blocks).map(|d| label(d.outcome)))
        .collect();
    for (name, c, words) in OUTCOMES {
        if outcomes.contains(&name) {
            entries.push((Swatch::Patch(Ink::solid(c)), words.to_string()));
        }
    }
    if outcomes.iter().any(|o| colour(o) == FAILED) {
        entries.push((
            Swatch::Patch(Ink::solid(FAILED)),
            "integration failed".to_string(),
        ));
    }
    Legend {
        entries,
        // A bar of at most a third of a panel, true to the panels' scale.
        scale: Some(ScaleBar::new(1.0 / scale, PANEL as f32 / 3.0)),
        font: FONT,
    }
}
