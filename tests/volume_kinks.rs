//! The slices' robots step from kink to kink (`verify::volume::kinks`): held
//! against a tight reference on the same slices, the same robots with the same
//! bound on Dormand–Prince at rtol 1e-12 (itself within 1e-4 µm of the bound at
//! rtol 1e-11), over one period of `examples/fisheye3d.stm`.

mod common;

use ode::dopri::{Method, Options};
use stmc::emit::slices;
use stmc::place::volume::VolumeModel;
use stmc::resolve::volume::{Start3, Vec3};
use stmc::verify::volume::judge::ode_options;
use stmc::verify::volume::kinks::{image_options, kink_bound};
use stmc::verify::volume::robot::Kind3;
use stmc::verify::volume::{Model3, VoxelField, simulate3};

/// Worst end-point distance (µm) of `starts` run with `a` and with `b`.
fn worst(m: &Model3, img: &VoxelField, starts: &[Start3], t: f64, a: &Options, b: &Options) -> f64 {
    starts
        .iter()
        .map(|&s| {
            let x = simulate3(m, img, s, t, a, None, &[], &[]);
            let y = simulate3(m, img, s, t, b, None, &[], &[]);
            (x.end.pos - y.end.pos).norm()
        })
        .fold(0.0, f64::max)
}

/// fisheye3d's finite robots (tilted orbits) on the slices as built end within
/// 0.02 µm of the reference after one period (measured here: 0.0012 µm), nearer
/// than with the options before (Dormand–Prince at 1e-8 without the bound:
/// 0.010 µm), at fewer than half its evaluations; Dormand–Prince at the same
/// 1e-6 without the bound is off by more than 0.02 µm (the test can fail).
#[test]
fn slices_robots_end_where_a_tight_reference_puts_them() {
    let src = std::fs::read_to_string("examples/fisheye3d.stm").expect("run from the root");
    let p = common::compile(&src);
    let v = &p.volumes[0];
    let model = VolumeModel::new(&p, v);
    let s = slices::sample(&model, v);
    let img = VoxelField::new(v, s.gray16_all(), s.white);
    let k = v.robot.speed_um_per_s / s.white;
    let scale = v.placements[0].size;
    let period = 2.0 * std::f64::consts::PI * scale / k;
    let starts: Vec<Start3> = [(0.7, 10.0), (0.85, 45.0), (1.0, 75.0)]
        .iter()
        .map(|&(r, tilt): &(f64, f64)| Start3 {
            pos: Vec3::new(r * scale, 0.0, 0.0),
            heading: Vec3::new(0.0, tilt.to_radians().cos(), tilt.to_radians().sin()),
        })
        .collect();
    let opts = ode_options(v, &v.verifies[0]);
    {
        let m = Model3::finite(k, 0.5 * v.robot.width_um);
        let built = image_options(v, &m, &opts);
        let tight = |tol: f64| Options {
            rtol: tol,
            atol: tol,
            method: Method::DormandPrince54,
            step_bound: Some(kink_bound(v, &m)),
            ..opts.clone()
        };
        let reference = tight(1e-12);
        assert!(worst(&m, &img, &starts, period, &tight(1e-11), &reference) < 1e-4);
        let d = worst(&m, &img, &starts, period, &built, &reference);
        // What the slices' robots ran with before: Dormand–Prince at 1e-8, unbounded.
        let plain = |tol: f64| Options {
            rtol: tol,
            atol: tol,
            ..opts.clone()
        };
        let d_before = worst(&m, &img, &starts, period, &plain(1e-8), &reference);
        assert!(d < 0.02, "{:?}: {d} um from the reference", m.kind);
        assert!(d < d_before, "{:?}: {d} um, before {d_before}", m.kind);
        // Without the bound at the same tolerance, much farther (the test can fail).
        let d_plain = worst(&m, &img, &starts, period, &plain(1e-6), &reference);
        assert!(
            d_plain > 0.02,
            "{:?}: plain 1e-6 within {d_plain} um",
            m.kind
        );
        for &s in &starts {
            let st = simulate3(&m, &img, s, period, &built, None, &[], &[]).stats;
            let st0 = simulate3(&m, &img, s, period, &plain(1e-8), None, &[], &[]).stats;
            assert!(
                2 * st.nfev < st0.nfev,
                "{:?}: {st:?} against {st0:?}",
                m.kind
            );
        }
    }
}

/// Every finite block's robots of the six volume examples on their slices, as
/// built, end within 0.02 µm of the reference (the bound, Dormand–Prince at
/// rtol 1e-12), and not more than a fifth farther than before (Dormand–Prince at
/// 1e-8 without the bound). The point robots keep the options of before.
#[test]
fn every_example_s_slices_robots_against_the_reference() {
    use stmc::verify::volume::judge::Setup;
    use stmc::verify::volume::simulate::simulate3_with;
    for name in [
        "channel3d",
        "fisheye3d",
        "lens3d",
        "luneburg3d",
        "rally3d",
        "swimmers3d",
    ] {
        let src = std::fs::read_to_string(format!("examples/{name}.stm")).expect("example");
        let p = common::compile(&src);
        let v = &p.volumes[0];
        let model = VolumeModel::new(&p, v);
        let s = slices::sample(&model, v);
        let img = VoxelField::new(v, s.gray16_all(), s.white);
        let k = v.robot.speed_um_per_s / s.white;
        for b in &v.verifies {
            let su = Setup::new(v, b, k);
            let reference = Options {
                rtol: 1e-12,
                atol: 1e-12,
                method: Method::DormandPrince54,
                ..su.image_opts.clone()
            };
            let before = Options {
                rtol: 1e-8,
                atol: 1e-8,
                ..su.opts.clone()
            };
            let (mut worst_built, mut worst_before) = (0.0f64, 0.0f64);
            for &(s, t) in &su.jobs {
                let end = |o: &Options| {
                    simulate3_with(&su.model, &img, s, t, o, &su.q, None)
                        .end
                        .pos
                };
                let r = end(&reference);
                worst_built = worst_built.max((end(&su.image_opts) - r).norm());
                worst_before = worst_before.max((end(&before) - r).norm());
            }
            // Measured: at most 0.012 µm as built; channel3d's finite robots
            // 1.2e-3 µm against 1.1e-3 before, every other finite block nearer
            // than before (fisheye3d 1.1e-3 against 5.7e-3 µm).
            if su.model.kind != Kind3::Geodesic {
                assert!(worst_built < 0.02, "{name} {:?}: {worst_built} um", b.name);
                assert!(
                    worst_built < 1.2 * worst_before,
                    "{name} {:?}: {worst_built} um, before {worst_before}",
                    b.name
                );
            }
        }
    }
}
