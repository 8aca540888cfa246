//! The picture people look at: robot paths over a dimmed copy of the field, coloured
//! by outcome, each start marked with a dot and each end with a square.

use crate::png::{Pixels, encode};
use crate::resolve::program::Field;
use crate::verify::RobotRun;
use crate::verify::simulate::{Outcome, Trajectory};

/// Outcome colours: arrived green, wall red, left the frame or a region blue, stalled orange,
/// timed out (still going, e.g. an orbit) purple, integrator failed magenta.
pub fn colour(o: Outcome) -> [u8; 3] {
    match o {
        Outcome::Arrived => [0, 158, 115],
        Outcome::Wall => [213, 40, 40],
        Outcome::LeftFrame | Outcome::Exited => [0, 114, 178],
        Outcome::Stalled => [230, 159, 0],
        Outcome::Timeout => [150, 60, 170],
        Outcome::Failed(_) => [255, 0, 255],
    }
}

struct Canvas {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
}

impl Canvas {
    fn blend(&mut self, x: i64, y: i64, c: [u8; 3], alpha: f64) {
        if x < 0 || y < 0 || x >= self.w as i64 || y >= self.h as i64 {
            return;
        }
        let i = 3 * (y as usize * self.w + x as usize);
        for (px, &ck) in self.rgb[i..i + 3].iter_mut().zip(&c) {
            let old = f64::from(*px);
            *px = (old + (f64::from(ck) - old) * alpha).round() as u8;
        }
    }

    fn disk(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3], alpha: f64) {
        let ri = r.ceil() as i64 + 1;
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                let (x, y) = (cx.round() as i64 + dx, cy.round() as i64 + dy);
                let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
                let cover = (r + 0.5 - d).clamp(0.0, 1.0);
                if cover > 0.0 {
                    self.blend(x, y, c, alpha * cover);
                }
            }
        }
    }

    fn square(&mut self, cx: f64, cy: f64, r: i64, c: [u8; 3]) {
        for dy in -r..=r {
            for dx in -r..=r {
                self.blend(cx.round() as i64 + dx, cy.round() as i64 + dy, c, 1.0);
            }
        }
    }

    /// A line of half-width `r`, drawn as overlapping soft disks.
    fn line(&mut self, a: (f64, f64), b: (f64, f64), r: f64, c: [u8; 3], alpha: f64) {
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        let n = (len / 0.75).ceil().max(1.0) as usize;
        for k in 0..=n {
            let t = k as f64 / n as f64;
            self.disk(a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t, r, c, alpha);
        }
    }
}

fn draw(canvas: &mut Canvas, field: &Field, t: &Trajectory, r: f64, alpha: f64) {
    let c = colour(t.outcome);
    let grid = field.pixel_grid();
    let pts = crate::verify::measure::sample_iter(t, 4)
        .map(|p| grid.locate(sc::Complex64::new(p.x, p.y)));
    // A compacted path has breaks (NaN points): no line across them.
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let mut prev: Option<(f64, f64)> = None;
    for p in pts {
        if let Some(a) = prev
            && finite(&a)
            && finite(&p)
        {
            canvas.line(a, p, r, c, alpha);
        }
        prev = Some(p);
    }
}

/// PNG bytes of the paths picture, the frame's size.
pub fn picture(field: &Field, gray8: &[u8], runs: &[RobotRun]) -> Vec<u8> {
    picture_sampled(field, gray8, runs, &[])
}

/// [`picture`], with sampled robots (`samples N`) drawn thin and faint under the
/// nominal ones.
pub fn picture_sampled(
    field: &Field,
    gray8: &[u8],
    runs: &[RobotRun],
    samples: &[&Trajectory],
) -> Vec<u8> {
    let (w, h) = (field.width_px as usize, field.height_px as usize);
    // Dim the field to the upper half of the range so colours stand out.
    let rgb = gray8.iter().flat_map(|&g| {
        let v = 128 + g / 2;
        [v, v, v]
    });
    let mut canvas = Canvas {
        w,
        h,
        rgb: rgb.collect(),
    };
    let scale = (w.max(h) as f64 / 800.0).max(1.0);
    for t in samples {
        draw(&mut canvas, field, t, 0.6 * scale, 0.25);
    }
    for run in runs {
        // What the robot does on the image: thin and faint under the analytic path.
        draw(&mut canvas, field, &run.image, 0.8 * scale, 0.5);
        draw(&mut canvas, field, &run.field, 1.5 * scale, 1.0);
    }
    for run in runs {
        let c = colour(run.field.outcome);
        let (sx, sy) = field
            .pixel_grid()
            .locate(sc::Complex64::new(run.start.x, run.start.y));
        canvas.disk(sx, sy, 4.0 * scale, [20, 20, 20], 1.0);
        canvas.disk(sx, sy, 2.5 * scale, c, 1.0);
        let (ex, ey) = field
            .pixel_grid()
            .locate(sc::Complex64::new(run.field.end.x, run.field.end.y));
        canvas.square(ex, ey, (3.0 * scale) as i64, [20, 20, 20]);
        canvas.square(ex, ey, (2.0 * scale) as i64, c);
    }
    encode(w, h, Pixels::Rgb8(&canvas.rgb))
}
