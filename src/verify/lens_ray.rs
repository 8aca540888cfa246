//! Deflection of a ray by a radially symmetric lens (test helper).
//!
//! Shoots a geodesic-model robot through `n(r)` (rim at r = 1, n = 1 outside,
//! lens of unit radius at the origin) from "infinity": outside the rim rays
//! are straight, so starting at x = -1.5 is exact. Used to check lens
//! profiles (Luneburg, Eaton here; the constant-deflection lens elsewhere).

use super::fixtures::RadialLens;
use super::robot::Model;
use super::simulate::{Frame, Outcome, Pose, SimOptions, Trajectory, simulate};

/// Deflection angle (rad, counter-clockwise positive) of a ray entering along
/// +x at height `b` (impact parameter, units of the lens radius), with the
/// trajectory. `Err` carries the outcome if the ray did not leave the lens
/// region (stalled at a zero of I, step failure, trapped).
pub fn lens_deflection<P: Fn(f64) -> (f64, f64) + Sync>(
    profile: P,
    b: f64,
    rtol: f64,
) -> Result<(f64, Trajectory), Outcome> {
    let lens = RadialLens {
        center: [0.0, 0.0],
        radius: 1.0,
        i0: 1.0,
        profile,
    };
    let mut opts = SimOptions {
        t_max: 1e3,
        frame: Some(Frame {
            x0: -2.0,
            x1: 2.0,
            y0: -2.0,
            y1: 2.0,
        }),
        ..Default::default()
    };
    opts.ode.rtol = rtol;
    opts.ode.atol = rtol * 1e-2;
    let start = Pose {
        x: -1.5,
        y: b,
        heading: 0.0,
    };
    let tr = simulate(&lens, &Model::geodesic(1.0), start, &opts);
    match tr.outcome {
        Outcome::LeftFrame => Ok((tr.turned, tr)),
        o => Err(o),
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::{eaton, luneburg};
    use super::*;

    #[test]
    fn luneburg_focuses_on_the_rim() {
        // Bouguer at the exit (r = 1, n = 1): sin(psi) = b, and the ray passes
        // the focus (1, 0), so it leaves turned by -asin(b).
        for b in [0.1, 0.3, 0.5, 0.7, 0.9, -0.4] {
            let (d, tr) = lens_deflection(luneburg, b, 1e-11).unwrap();
            eprintln!("luneburg b {b}: deflection error {:.2e}", d + f64::asin(b));
            assert!((d + f64::asin(b)).abs() < 1e-7, "b {b}: {d}");
            // the straight exit line passes through the focus (1, 0)
            let (x, y, h) = (tr.end.x, tr.end.y, tr.end.heading);
            let miss = (x - 1.0) * h.sin() - y * h.cos();
            assert!(miss.abs() < 1e-7, "b {b}: misses the focus by {miss}");
        }
    }

    #[test]
    fn eaton_retro_reflects() {
        for b in [0.2, 0.5, 0.8, -0.6] {
            let (d, _) = lens_deflection(eaton, b, 1e-11).unwrap();
            let want = -std::f64::consts::PI * f64::signum(b);
            eprintln!("eaton b {b}: deflection error {:.2e}", d - want);
            assert!((d - want).abs() < 1e-6, "b {b}: {d}");
        }
    }
}
