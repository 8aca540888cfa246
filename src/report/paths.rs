//! The picture people look at: robot paths over a dimmed copy of the field, coloured
//! by outcome, each start marked with a dot and each end with a square; the regions'
//! walls outlined; a legend and a scale bar in a corner. Each step is drawn as the
//! curve the robot drove ([`step_curve`]), never as a chord that would cut a bend.

use super::canvas::{Canvas, Ink, Pen};
use super::flatten::{self, Piece};
use super::legend::{Legend, Swatch};
use super::scale_bar::ScaleBar;
use super::step_curve::{self, Cubic};
use super::stroke_font::Lettering;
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

/// The legend's words for an outcome's colour.
fn outcome_label(o: Outcome) -> &'static str {
    match o {
        Outcome::Arrived => "arrived",
        Outcome::Wall => "wall contact",
        Outcome::LeftFrame | Outcome::Exited => "left frame or region",
        Outcome::Stalled => "stalled",
        Outcome::Timeout => "out of time",
        Outcome::Failed(_) => "integration failed",
    }
}

/// How far, in pixels, the drawn strokes may stray from the step curves.
const TOLERANCE_PX: f64 = 0.15;

/// Path points closer than this (in pixels) to the last one drawn through are
/// passed over: robots record steps of a pixel or two, and a curve tangent to the
/// headings at points two pixels apart is the path to far below a pixel.
pub const MIN_STEP_PX: f64 = 2.0;

const RIM: [u8; 3] = [20, 20, 20];
const WALL: [u8; 3] = [40, 40, 40];

/// The curves the picture draws for a trajectory, in µm, for pixels of
/// `pixel_um`: one per pair of consecutive path points (finer, from the dense
/// output, when it has one) at least [`MIN_STEP_PX`] apart, `None` across a break.
pub fn drawn_curves(t: &Trajectory, pixel_um: f64) -> impl Iterator<Item = Option<Cubic>> + '_ {
    step_curve::curves(step_curve::thin(
        crate::verify::measure::sample_iter(t, 4),
        MIN_STEP_PX * pixel_um,
    ))
}

/// Which cells (8 px squares) of the picture have something drawn in them: where
/// the legend would hide least.
struct Coverage {
    cols: usize,
    rows: usize,
    cells: Vec<bool>,
}

const CELL_PX: f64 = 8.0;

impl Coverage {
    fn new(w: usize, h: usize) -> Coverage {
        let (cols, rows) = (w.div_ceil(8).max(1), h.div_ceil(8).max(1));
        Coverage {
            cols,
            rows,
            cells: vec![false; cols * rows],
        }
    }

    fn mark(&mut self, x: f64, y: f64) {
        let (cx, cy) = ((x / CELL_PX).floor(), (y / CELL_PX).floor());
        if cx >= 0.0 && cy >= 0.0 && (cx as usize) < self.cols && (cy as usize) < self.rows {
            self.cells[cy as usize * self.cols + cx as usize] = true;
        }
    }

    /// Mark the cells along a segment (pieces are straight or short).
    fn mark_line(&mut self, a: [f64; 2], b: [f64; 2]) {
        let n = ((b[0] - a[0]).hypot(b[1] - a[1]) / (0.5 * CELL_PX))
            .ceil()
            .min(1e5) as usize;
        for k in 0..=n {
            let t = if n == 0 { 1.0 } else { k as f64 / n as f64 };
            self.mark(a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
        }
    }

    /// Marked cells that meet the rectangle.
    fn count(&self, x: f32, y: f32, w: f32, h: f32) -> usize {
        let cell = |v: f32| (f64::from(v) / CELL_PX).floor().max(0.0) as usize;
        let (x0, y0) = (cell(x), cell(y));
        let (x1, y1) = (
            cell(x + w).min(self.cols - 1),
            cell(y + h).min(self.rows - 1),
        );
        (y0..=y1)
            .flat_map(|r| (x0..=x1).map(move |c| (r, c)))
            .filter(|&(r, c)| self.cells[r * self.cols + c])
            .count()
    }
}

/// Line widths and opacities, for the frame's size.
struct Styles {
    scale: f32,
    field: Pen,
    image: Pen,
    sample: Pen,
}

impl Styles {
    fn new(w: usize, h: usize) -> Styles {
        let scale = (w.max(h) as f32 / 800.0).max(1.0);
        let grey = [60, 60, 60];
        Styles {
            scale,
            field: Pen {
                width: 3.0 * scale,
                ink: Ink::solid(grey),
            },
            image: Pen {
                width: 1.6 * scale,
                ink: Ink::faint(grey, 0.5),
            },
            sample: Pen {
                width: 1.2 * scale,
                ink: Ink::faint(grey, 0.25),
            },
        }
    }
}

/// Pixel coordinates (tiny-skia's: pixel `i` spans `[i, i + 1)`) of a point in µm.
fn to_px(grid: &sc::Grid, p: [f64; 2]) -> (f32, f32) {
    let (x, y) = grid.locate(sc::Complex64::new(p[0], p[1]));
    ((x + 0.5) as f32, (y + 0.5) as f32)
}

fn draw(canvas: &mut Canvas, grid: &sc::Grid, t: &Trajectory, pen: Pen, drawn: &mut Coverage) {
    let pen = Pen {
        ink: Ink {
            rgb: colour(t.outcome),
            ..pen.ink
        },
        ..pen
    };
    // One path per trajectory: where it crosses itself it is not painted twice.
    // `Grid::locate` as one affine map, plus half a pixel (tiny-skia's centres).
    let (x0, y1, px) = (grid.x0, grid.y1, grid.pixel);
    let curves =
        drawn_curves(t, px).map(|c| c.map(|c| c.map(|p| [(p[0] - x0) / px, (y1 - p[1]) / px])));
    let pieces = flatten::pieces(curves, TOLERANCE_PX);
    let mut at = [f64::NAN; 2];
    for p in &pieces {
        let (Piece::Move(a) | Piece::Line(a) | Piece::Cubic(_, _, a)) = *p;
        if matches!(p, Piece::Move(_)) {
            at = a;
        }
        drawn.mark_line(at, a);
        at = a;
    }
    canvas.stroke(pen, |pb| {
        let f = |p: [f64; 2]| (p[0] as f32, p[1] as f32);
        for piece in pieces {
            match piece {
                Piece::Move(a) => pb.move_to(f(a).0, f(a).1),
                Piece::Line(a) => pb.line_to(f(a).0, f(a).1),
                Piece::Cubic(a, b, c) => {
                    let (a, b, c) = (f(a), f(b), f(c));
                    pb.cubic_to(a.0, a.1, b.0, b.1, c.0, c.1);
                }
            }
        }
    });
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
    let grid = field.pixel_grid();
    // Dim the field to the upper half of the range so colours stand out.
    let mut canvas = Canvas::from_rgb(
        w,
        h,
        gray8.iter().map(|&g| {
            let v = 128 + g / 2;
            [v, v, v]
        }),
    );
    let st = Styles::new(w, h);
    let walls = Pen {
        width: 1.2 * st.scale,
        ink: Ink::faint(WALL, 0.8),
    };
    for r in &field.regions {
        let n = r.polygon.len();
        canvas.stroke(walls, |pb| {
            for k in 0..n {
                // An exit is an open side: no wall drawn there.
                if r.exits.iter().any(|e| e.side == k) {
                    continue;
                }
                let (a, b) = (
                    to_px(&grid, r.polygon[k]),
                    to_px(&grid, r.polygon[(k + 1) % n]),
                );
                pb.move_to(a.0, a.1);
                pb.line_to(b.0, b.1);
            }
        });
    }
    let mut drawn = Coverage::new(w, h);
    for t in samples {
        draw(&mut canvas, &grid, t, st.sample, &mut drawn);
    }
    for run in runs {
        // What the robot does on the image: thin and faint under the analytic path.
        draw(&mut canvas, &grid, &run.image, st.image, &mut drawn);
        draw(&mut canvas, &grid, &run.field, st.field, &mut drawn);
    }
    let s = st.scale;
    for run in runs {
        let c = colour(run.field.outcome);
        let start = to_px(&grid, [run.start.x, run.start.y]);
        drawn.mark(f64::from(start.0), f64::from(start.1));
        canvas.disk(start, 4.0 * s, Ink::solid(RIM));
        canvas.disk(start, 2.5 * s, Ink::solid(c));
        let end = to_px(&grid, [run.field.end.x, run.field.end.y]);
        drawn.mark(f64::from(end.0), f64::from(end.1));
        canvas.square(end, 3.0 * s, Ink::solid(RIM));
        canvas.square(end, 2.0 * s, Ink::solid(c));
    }
    let legend = legend(field, runs, samples, &st);
    let (x, y) = legend.place(&canvas, |x, y, w, h| drawn.count(x, y, w, h));
    legend.draw(&mut canvas, x, y);
    canvas.png()
}

fn legend(field: &Field, runs: &[RobotRun], samples: &[&Trajectory], st: &Styles) -> Legend {
    let font = Lettering {
        size: (6.0 * st.scale).max(7.0),
    };
    let mut entries = Vec::new();
    if !runs.is_empty() {
        entries.push((Swatch::Line(st.field), "robot on the field".to_string()));
        entries.push((Swatch::Line(st.image), "robot on the image".to_string()));
    }
    if !samples.is_empty() {
        entries.push((Swatch::Line(st.sample), "sampled robot".to_string()));
    }
    // The outcomes drawn, each once, in the order of [`colour`]'s list.
    let drawn: Vec<Outcome> = runs
        .iter()
        .flat_map(|r| [&r.field, &r.image])
        .chain(samples.iter().copied())
        .map(|t| t.outcome)
        .collect();
    let mut seen: Vec<&str> = Vec::new();
    for o in [
        Outcome::Arrived,
        Outcome::Wall,
        Outcome::LeftFrame,
        Outcome::Stalled,
        Outcome::Timeout,
    ] {
        let any = drawn.iter().any(|d| colour(*d) == colour(o));
        if any && !seen.contains(&outcome_label(o)) {
            seen.push(outcome_label(o));
            entries.push((
                Swatch::Patch(Ink::solid(colour(o))),
                outcome_label(o).to_string(),
            ));
        }
    }
    if let Some(&o) = drawn.iter().find(|o| matches!(o, Outcome::Failed(_))) {
        entries.push((
            Swatch::Patch(Ink::solid(colour(o))),
            outcome_label(o).to_string(),
        ));
    }
    if !runs.is_empty() {
        entries.push((
            Swatch::Dot(2.5 * st.scale, [255, 255, 255]),
            "start".to_string(),
        ));
        entries.push((
            Swatch::Square(2.0 * st.scale, [255, 255, 255]),
            "end on the field".to_string(),
        ));
    }
    if !field.regions.is_empty() {
        entries.push((
            Swatch::Line(Pen {
                width: 1.2 * st.scale,
                ink: Ink::faint(WALL, 0.8),
            }),
            "region wall".to_string(),
        ));
    }
    entries.push((
        Swatch::Patch(Ink::solid([200, 200, 200])),
        "projected light".to_string(),
    ));
    let width = field.width_px as f32;
    Legend {
        entries,
        scale: Some(ScaleBar::new(field.pixel_um, width / 8.0)),
        font,
    }
}
