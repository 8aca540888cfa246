//! `expect period P within D` in a volume: a robot in a GRIN channel
//! (`grin3`, `n = 1 - A ρ² / 2` about an axis) oscillates across it in its plane
//! of incidence with the exact period of a ray in the profile `n(s)`
//! (`verify::profile_period`), whatever that plane's tilt about the axis.

mod common;

use ode::dopri;
use stmc::emit::slices;
use stmc::place::volume::VolumeModel;
use stmc::resolve::volume::{Start3, Vec3};
use stmc::verify::profile_period::period;
use stmc::verify::volume::Model3;
use stmc::verify::volume::simulate::{Queries3, simulate3_with};

/// A channel along x, scale R = 500 um, A = 1, in a box 8 x 0.5 x 0.5 mm.
fn program(verify: &str) -> stmc::resolve::program::Program {
    common::compile(&format!(
        "use lenses\nvolume v {{\n box 8 mm x 0.5 mm x 0.5 mm\n voxel 20 um\n robot width 20 um, speed 20 um/s\n \
         guide with gradient 1 at (0, 0, 0) mm scale 0.5 mm axis (1, 0, 0)\n {verify}\n}}\n"
    ))
}

/// The exact period of a ray leaving the axis at `theta` from it: `beta = cos theta`.
fn exact(k: f64, theta: f64) -> f64 {
    let n = |s: f64| 1.0 - (s / 500.0).powi(2) / 2.0;
    period(n, theta.cos(), k, 5.0, 400.0).expect("turns")
}

/// The geodesic robot on the analytic field, started on the axis at 10 deg from
/// it in planes turned 0, 30, 45 and 90 deg about it, oscillates with the exact
/// period. Over its 600 s run (about 2.8 periods) the heading is read every
/// 0.15 s; the crossings are interpolated linearly on a smooth projection, so the
/// timing is far better than a sample (1e-4 relative is 0.02 s, a seventh of
/// one), and a period off by a tenth of a percent fails.
#[test]
fn a_ray_in_a_grin_channel_has_the_exact_period_in_any_plane() {
    let p =
        program("verify {\n robot at (-3.9, 0, 0) mm heading 0 deg elevation 10 deg for 600 s\n}");
    let v = &p.volumes[0];
    let model = VolumeModel::new(&p, v);
    let white = slices::sample(&model, v).white;
    let k = v.robot.speed_um_per_s / white;
    let theta = 10f64.to_radians();
    let want = exact(k, theta);
    let q = Queries3 {
        period: true,
        ..Default::default()
    };
    let o = dopri::Options {
        rtol: 1e-10,
        atol: 1e-10,
        max_step: 10.0,
        max_steps: 1_000_000,
        ..Default::default()
    };
    for tilt in [0.0f64, 30.0, 45.0, 90.0] {
        let t = tilt.to_radians();
        let (s, c) = theta.sin_cos();
        let start = Start3 {
            pos: Vec3::new(-3900.0, 0.0, 0.0),
            heading: Vec3::new(c, s * t.sin(), s * t.cos()),
        };
        let tr = simulate3_with(&Model3::geodesic(k), &model, start, 600.0, &o, &q, None);
        let got = tr.period.expect("oscillates");
        assert!(
            (got / want - 1.0).abs() < 1e-4,
            "tilt {tilt}: {got} vs {want}"
        );
    }
    // A robot along the axis does not oscillate: no period.
    let along = Start3 {
        pos: Vec3::new(-3900.0, 0.0, 0.0),
        heading: Vec3::x(),
    };
    let tr = simulate3_with(&Model3::geodesic(k), &model, along, 300.0, &o, &q, None);
    assert_eq!(tr.period, None);
}

/// The expectation judges that period for both models: on the field within
/// 0.5 % (the finite robot is 20 um wide), and on the slices within 2 % (the
/// oscillation's 87 um amplitude spans four 20 um voxels, whose trilinear
/// interpolant steers by piecewise constant gradients: 200.3 s against the
/// field's 202.2 s for the geodesic robot).
#[test]
fn expect_period_holds_at_the_period_and_fails_off_it() {
    let probe =
        program("verify {\n robot at (-3.9, 0, 0) mm heading 0 deg elevation 10 deg for 600 s\n}");
    let v = &probe.volumes[0];
    let white = slices::sample(&VolumeModel::new(&probe, v), v).white;
    let t = exact(v.robot.speed_um_per_s / white, 10f64.to_radians());
    let block = |model: &str, p: f64| {
        format!(
            "verify {{\n model {model}\n robots 3 at (-3.9, 0, 0) mm heading 0 deg elevation 10 deg spread 0 deg for 600 s\n \
             expect on field all period {p} s within {tol} s\n              expect on image all period {t} s within {coarse} s\n}}",
            tol = 0.005 * t,
            coarse = 0.02 * t
        )
    };
    for model in ["geodesic", "finite"] {
        let p = program(&format!("{}\n{}", block(model, t), block(model, 1.02 * t)));
        let b = stmc::build::volume::build_volume(&p, &p.volumes[0])
            .unwrap_or_else(|_| panic!("builds"))
            .report;
        let e = &b.expectations;
        assert!(e[0].passed && e[1].passed, "{model}: {e:?}");
        assert!(e[0].detail.contains(" s;"), "{}", e[0].detail);
        // 2 % longer: off on the field, still within 2 % of the exact period on the slices.
        assert!(!e[2].passed, "{model}: {}", e[2].detail);
    }
}
