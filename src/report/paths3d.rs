//! A volume's paths picture, `NAME.paths.png`: three orthogonal projections side
//! by side (xy, xz, yz), each over the dimmed intensity of the box's mid-plane in
//! it, with every robot's path projected onto it, coloured by outcome as in a
//! field's picture (green arrived, blue left, purple timeout, magenta failed).

use crate::place::volume::VolumeModel;
use crate::png::{Pixels, encode};
use crate::resolve::volume::Volume;
use crate::verify::volume::VolumeBlock;

/// Pixels along the longer side of each panel.
const PANEL: usize = 320;
/// Gap between panels.
const GAP: usize = 8;

fn colour(outcome: &str) -> [u8; 3] {
    match outcome {
        "arrived" => [30, 170, 60],
        "left volume" => [40, 90, 220],
        "timeout" => [150, 60, 200],
        _ => [230, 0, 200],
    }
}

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
    let height = panels.iter().map(|p| p.h).max().unwrap_or(1);
    let mut img = vec![255u8; width * height * 3];
    let mid: [f64; 3] = std::array::from_fn(|i| 0.5 * (e[i][0] + e[i][1]));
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
                let k = (row * width + p.x0 + col) * 3;
                img[k..k + 3].copy_from_slice(&[g, g, g]);
            }
        }
    }
    for r in blocks.iter().flat_map(|b| &b.robots) {
        let c = colour(&r.outcome);
        for p in &panels {
            let to_px = |q: [f64; 3]| {
                (
                    (q[p.axes[0]] - e[p.axes[0]][0]) * scale,
                    (e[p.axes[1]][1] - q[p.axes[1]]) * scale,
                )
            };
            let mut put = |x: f64, y: f64, c: [u8; 3]| {
                if x >= 0.0 && y >= 0.0 && (x as usize) < p.w && (y as usize) < p.h {
                    let k = ((y as usize) * width + p.x0 + x as usize) * 3;
                    img[k..k + 3].copy_from_slice(&c);
                }
            };
            for w in r.path.windows(2) {
                let (a, b) = (to_px(w[0].1), to_px(w[1].1));
                let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).clamp(1, 4096);
                for s in 0..=n {
                    let t = s as f64 / n as f64;
                    put(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1), c);
                }
            }
            // A dot at the start.
            let s = to_px(r.start);
            for dy in -2i32..=2 {
                for dx in -2i32..=2 {
                    put(s.0 + f64::from(dx), s.1 + f64::from(dy), [0, 0, 0]);
                }
            }
        }
    }
    encode(width, height, Pixels::Rgb8(&img))
}
