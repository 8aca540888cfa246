//! The robots through `examples/turn180.stm` that the robots bench
//! (`benches/robots.rs`) times and `tests/eval_counts.rs` counts: one setup, so the
//! count asserted is the count of the robots timed.

use super::simulate::{Frame, Pose, SimOptions};
use crate::resolve::program::Field;

/// `n` robots entering the left lens (radius 1.5 mm, centre (-1.5 mm, -1.9 mm))
/// heading north, west of its centre: impact parameter b = 0.1 … 0.9 R.
pub fn starts(n: usize) -> Vec<Pose> {
    (0..n)
        .map(|i| {
            let b = 0.1 + 0.8 * i as f64 / (n.max(2) - 1) as f64;
            Pose {
                x: -1500.0 - b * 1500.0,
                y: -1900.0,
                heading: std::f64::consts::FRAC_PI_2,
            }
        })
        .collect()
}

/// 1200 s in the frame, no paths kept, steps at most a quarter of the lens radius
/// at full speed, at `rtol` (and the same `atol`).
pub fn options(field: &Field, rtol: f64) -> SimOptions {
    let [x0, x1, y0, y1] = field.extent_um;
    let mut o = SimOptions {
        t_max: 1200.0,
        frame: Some(Frame { x0, x1, y0, y1 }),
        record_path: false,
        ..SimOptions::default()
    };
    o.ode.rtol = rtol;
    o.ode.atol = rtol;
    o.ode.max_step = 0.25 * 1500.0 / field.robot.speed_um_per_s;
    o
}
