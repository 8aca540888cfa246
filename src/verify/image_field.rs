//! The field as a robot on the projector sees it: the emitted 8-bit image, turned
//! back into intensity by the projector calibration and interpolated bilinearly
//! between pixel centres.

use super::scene::Scene;
use crate::projector::Calibration;
use crate::resolve::program::Field;

pub struct ImageField {
    grid: sc::Grid,
    width: usize,
    height: usize,
    /// Intensity of each pixel, row-major from the top.
    values: Vec<f64>,
    /// Region boundaries and their open sides, as on the analytic field.
    walls: Vec<(Vec<[f64; 2]>, Vec<usize>)>,
}

impl ImageField {
    pub fn new(field: &Field, gray8: &[u8], cal: &Calibration) -> ImageField {
        let walls = field
            .regions
            .iter()
            .map(|r| (r.polygon.clone(), r.exits.iter().map(|x| x.side).collect()))
            .collect();
        let lut: Vec<f64> = (0..256)
            .map(|g| cal.intensity(f64::from(g), 255.0))
            .collect();
        ImageField {
            grid: field.pixel_grid(),
            width: field.width_px as usize,
            height: field.height_px as usize,
            values: gray8.iter().map(|&g| lut[g as usize]).collect(),
            walls,
        }
    }

    /// The four neighbouring pixel centres and the position between them.
    fn cell(&self, p: [f64; 2]) -> ([f64; 4], f64, f64) {
        let (fx, fy) = self.grid.locate(sc::Complex64::new(p[0], p[1]));
        let fx = fx.clamp(0.0, (self.width - 1) as f64);
        let fy = fy.clamp(0.0, (self.height - 1) as f64);
        let i = (fx.floor() as usize).min(self.width.saturating_sub(2));
        let j = (fy.floor() as usize).min(self.height.saturating_sub(2));
        let (i1, j1) = ((i + 1).min(self.width - 1), (j + 1).min(self.height - 1));
        let v = |i: usize, j: usize| self.values[j * self.width + i];
        (
            [v(i, j), v(i1, j), v(i, j1), v(i1, j1)],
            fx - i as f64,
            fy - j as f64,
        )
    }
}

impl Scene for ImageField {
    fn intensity(&self, p: [f64; 2]) -> f64 {
        let ([a, b, c, d], tx, ty) = self.cell(p);
        (a * (1.0 - tx) + b * tx) * (1.0 - ty) + (c * (1.0 - tx) + d * tx) * ty
    }

    fn intensity_grad(&self, p: [f64; 2]) -> (f64, [f64; 2]) {
        let ([a, b, c, d], tx, ty) = self.cell(p);
        let v = (a * (1.0 - tx) + b * tx) * (1.0 - ty) + (c * (1.0 - tx) + d * tx) * ty;
        let dx = ((b - a) * (1.0 - ty) + (d - c) * ty) / self.grid.pixel;
        // Rows count downward, physical y upward.
        let dy = -((c - a) * (1.0 - tx) + (d - b) * tx) / self.grid.pixel;
        (v, [dx, dy])
    }

    fn clearance(&self, p: [f64; 2]) -> Option<f64> {
        self.walls
            .iter()
            .map(|(w, x)| crate::geometry::wall_clearance(w, x, p))
            .reduce(f64::max)
    }

    fn inside(&self, p: [f64; 2]) -> Option<f64> {
        if self.walls.iter().all(|(_, x)| x.is_empty()) {
            return None;
        }
        self.walls
            .iter()
            .map(|(w, _)| crate::geometry::signed_distance(w, p))
            .reduce(f64::max)
    }
}
