//! The 3D laws of docs/physics.md ("Volumes"), on volumes compiled from
//! `lib/lenses.stm`: the geodesic model of the paper's supplement (and our finite
//! four-sensor model) must reproduce them to the stated tolerances.

mod common;

use std::f64::consts::PI;

use ode::dopri::{self, Solution};
use stmc::place::volume::VolumeModel;
use stmc::resolve::volume::Vec3;
use stmc::verify::volume::Model3;
use stmc::verify::volume::robot::parts;

/// A volume with one placement (scale or radius 1 mm), background 1.
fn volume(placement: &str) -> VolumeModel {
    let p = common::compile(&format!(
        "use lenses\nvolume v {{\n box 20 mm x 20 mm x 20 mm\n voxel 100 um\n background 1\n {placement}\n}}\n"
    ));
    VolumeModel::new(&p, &p.volumes[0])
}

fn opts(rtol: f64) -> dopri::Options {
    dopri::Options {
        rtol,
        atol: rtol,
        max_steps: 2_000_000,
        ..Default::default()
    }
}

fn run(f: &VolumeModel, m: &Model3, p: Vec3, chi: Vec3, t: f64, rtol: f64) -> Solution<9> {
    let s = dopri::integrate(
        |_, y| m.rhs(f, y),
        0.0,
        Model3::state(p, chi.normalize()),
        t,
        &opts(rtol),
        &mut [],
    );
    assert_eq!(s.status, dopri::Status::Finished);
    s
}

fn pos(y: &[f64; 9]) -> Vec3 {
    parts(y).0
}

fn heading(y: &[f64; 9]) -> Vec3 {
    parts(y).1.normalize()
}

/// Starts off every coordinate plane, with headings out of every plane (µm).
const STARTS: [(Vec3, Vec3); 4] = [
    (Vec3::new(700.0, 300.0, 400.0), Vec3::new(-0.2, 1.0, 0.3)),
    (Vec3::new(-500.0, 450.0, -350.0), Vec3::new(0.6, 0.4, 0.7)),
    (Vec3::new(350.0, -600.0, 550.0), Vec3::new(0.1, -0.5, -0.9)),
    (Vec3::new(-420.0, -380.0, -610.0), Vec3::new(0.9, -0.3, 0.2)),
];

#[test]
fn n_r_cross_chi_is_conserved_in_spherically_symmetric_metrics() {
    // Any radial n(r): d/dt (n r x chi) = 0, so paths stay in the plane through
    // the centre. Fisheye (unbounded), rally (an intensity), Luneburg (a lens).
    let k = 10.0;
    let m = Model3::geodesic(k);
    for placement in [
        "orbit at (0, 0, 0) mm scale 1 mm",
        "rally at (0, 0, 0) mm scale 1 mm",
        "lens l: focus in lens at (0, 0, 0) mm radius 1 mm",
    ] {
        let f = volume(placement);
        for (p, chi) in STARTS {
            let t = 2.0 * PI * 1000.0 / k;
            let s = run(
                &f,
                &m,
                p,
                chi,
                if placement.starts_with("rally") {
                    60.0
                } else {
                    t
                },
                1e-13,
            );
            let l = |y: &[f64; 9]| {
                let n = 1.0 / f.intensity(pos(y));
                pos(y).cross(&heading(y)) * n
            };
            let l0 = l(&s.y[0]);
            let worst =
                s.y.iter()
                    .map(|y| (l(y) - l0).norm() / l0.norm())
                    .fold(0.0, f64::max);
            assert!(
                worst < 1e-10,
                "{placement} from {p:?}: |dL|/|L| = {worst:e}"
            );
            // And so the path stays in its plane: its height over it is rounding.
            let nrm = l0.normalize();
            let off =
                s.y.iter()
                    .map(|y| pos(y).dot(&nrm).abs())
                    .fold(0.0, f64::max);
            assert!(off < 1e-7, "{placement}: {off} um out of the plane");
        }
    }
}

#[test]
fn rally_radius_decays_as_r0_exp_minus_k_t_cos_a0_in_3d() {
    // I = r / R: r(t) = r0 exp(-(k / R) t cos a0), whatever the plane.
    let f = volume("rally at (0, 0, 0) mm scale 1 mm");
    let k = 10.0;
    let m = Model3::geodesic(k);
    for (p, tilt) in STARTS {
        let rhat = p.normalize();
        // A direction perpendicular to r: the plane of motion, tilted.
        let u = rhat.cross(&tilt.normalize()).normalize();
        for a0_deg in [-80.0f64, -45.0, 0.0, 30.0, 70.0, 85.0] {
            let a0 = a0_deg.to_radians();
            let chi = rhat * -a0.cos() + u * a0.sin();
            let r0 = p.norm();
            let rate = k / 1000.0 * a0.cos();
            let t_max = 10f64.ln() / rate; // down to r0 / 10
            let s = run(&f, &m, p, chi, t_max, 1e-12);
            for i in 1..=10 {
                let t = t_max * f64::from(i) / 10.0;
                let r = pos(&s.sample(t)).norm();
                let want = r0 * (-rate * t).exp();
                assert!(
                    ((r - want) / want).abs() < 1e-6,
                    "from {p:?} at {a0_deg} deg, t = {t}: r = {r}, law {want}"
                );
            }
        }
    }
}

#[test]
fn fisheye_returns_every_robot_to_its_start_pose_in_any_plane() {
    // n = 2 / (1 + r^2): every ray is a circle, back after 2 pi R / k.
    let f = volume("orbit at (0, 0, 0) mm scale 1 mm");
    let k = 10.0;
    let m = Model3::geodesic(k);
    let period = 2.0 * PI * 1000.0 / k;
    for (p, chi) in STARTS {
        let s = run(&f, &m, p, chi, period, 1e-12);
        let end = s.y_last();
        let d = (pos(&end) - p).norm();
        assert!(d < 1e-6 * 1000.0, "from {p:?}: {d} um from the start");
        let dh = (heading(&end) - chi.normalize()).norm();
        assert!(dh < 1e-6, "from {p:?}: heading off by {dh}");
        // Half a period is not a return: the law is not met trivially.
        let half = (pos(&s.sample(period / 2.0)) - p).norm();
        assert!(half > 100.0, "from {p:?}: {half}");
    }
}

#[test]
fn exact_deflection_lens_turns_by_theta_in_a_tilted_plane_of_incidence() {
    let k = 10.0;
    let m = Model3::geodesic(k);
    // The plane of incidence: spanned by the incoming direction d and the
    // impact offset u, both tilted out of every coordinate plane.
    let d = Vec3::new(0.8, 0.35, -0.45).normalize();
    let u = d.cross(&Vec3::new(0.2, -0.4, 0.9).normalize()).normalize();
    for theta_deg in [90.0f64, 60.0] {
        let f = volume(&format!(
            "lens l: turn {theta_deg} deg in lens at (0, 0, 0) mm radius 1 mm"
        ));
        for b in [0.1, 0.3, 0.5, 0.7, 0.9] {
            let p = d * -3000.0 + u * (1000.0 * b);
            // Outside the lens the intensity is 1: k µm/s. Enough time to get out.
            let s = run(&f, &m, p, d, 9000.0 / k, 1e-11);
            let end = s.y_last();
            assert!(pos(&end).norm() > 2000.0, "b = {b}: still near the lens");
            let turned = heading(&end).dot(&d).clamp(-1.0, 1.0).acos().to_degrees();
            assert!(
                (turned - theta_deg).abs() < 0.05,
                "theta {theta_deg}, b = {b}: turned {turned} deg"
            );
            // In the plane of incidence.
            let out = heading(&end).dot(&d.cross(&u)).abs();
            assert!(out < 1e-9, "b = {b}: {out} out of the plane");
        }
    }
}

#[test]
fn a_field_independent_of_z_reproduces_the_2d_robot_at_zero_elevation() {
    use stmc::verify::robot::Model;
    use stmc::verify::simulate::{Pose, SimOptions, simulate};
    // The 2D GRIN channel along x: n = 1 - A y^2 / 2, no z anywhere.
    let place = "oscillate with gradient 0.5 at (0, 0) mm scale 1 mm";
    let f2 = common::field_model(&format!(
        "use lenses\nfield f {{\n frame 1000 x 1000 px\n pixel 10 um\n {place}\n}}\n"
    ));
    let f3 = volume("oscillate with gradient 0.5 at (0, 0, 0) mm scale 1 mm");
    let k = 10.0;
    let (m2, m3) = (Model::geodesic(k), Model3::geodesic(k));
    for (x, y, th) in [
        (-2000.0, 300.0, 0.2),
        (-1000.0, -450.0, -0.4),
        (0.0, 100.0, 1.0),
    ] {
        // The right-hand sides agree to rounding in the plane z = 0.
        let d2 = m2.rhs(&f2, &[x, y, th]);
        let d3 = m3.rhs(
            &f3,
            &Model3::state(Vec3::new(x, y, 0.0), Vec3::new(th.cos(), th.sin(), 0.0)),
        );
        let turn = [-th.sin() * d2[2], th.cos() * d2[2]];
        for (a, b) in [
            (d2[0], d3[0]),
            (d2[1], d3[1]),
            (turn[0], d3[3]),
            (turn[1], d3[4]),
        ] {
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{a} vs {b}");
        }
        assert_eq!((d3[2], d3[5]), (0.0, 0.0));
        // And the paths, integrated separately (different states: an angle in
        // 2D, a vector in 3D; so different steps), agree to 1e-12 of the path's
        // scale once both integrations are that accurate: at rtol 1e-14 they are
        // 2e-14 apart (7e-11 um at 3 mm), at rtol 1e-12 2e-12 (5e-9 um).
        let mut o = SimOptions {
            t_max: 400.0,
            frame: None,
            ..SimOptions::default()
        };
        o.ode.rtol = 1e-14;
        o.ode.atol = 1e-14;
        o.ode.dense = true;
        let t2 = simulate(&f2, &m2, Pose { x, y, heading: th }, &o);
        let s3 = run(
            &f3,
            &m3,
            Vec3::new(x, y, 0.0),
            Vec3::new(th.cos(), th.sin(), 0.0),
            400.0,
            1e-14,
        );
        for i in 1..=8 {
            let t = 50.0 * f64::from(i);
            let p2 = t2.sample(t).unwrap();
            let p3 = s3.sample(t);
            let dev = (p2.x - p3[0]).hypot(p2.y - p3[1]);
            let scale = p2.x.hypot(p2.y).max(1000.0);
            assert!(dev <= 1e-12 * scale, "t = {t}: {dev} um apart");
            assert_eq!(p3[2], 0.0, "left the plane");
        }
    }
}

/// The finite model in a field that does not depend on z, started level: one body
/// axis lies along z, where the two sensors read the centre's light, and the other
/// across the heading in the plane, where they read the 2D robot's motors. So it
/// turns exactly as the 2D finite robot of width `2 delta` does, and never leaves
/// the plane; but it moves at the mean of four sensors, `k (a + b + 2 I) / 4`, the
/// mean of the 2D robot's speed `k (a + b) / 2` and the point speed `k I`. The
/// difference is `k (a + b - 2 I) / 4 = k delta^2 I'' / 4 + O(delta^4)`: it
/// reproduces the 2D finite robot only to O(delta^2), by design (docs/physics.md).
#[test]
fn the_finite_model_in_a_field_independent_of_z_is_the_2d_finite_robot_but_for_speed() {
    use stmc::verify::robot::Model;
    let f2 = common::field_model(
        "use lenses\nfield f {\n frame 1000 x 1000 px\n pixel 10 um\n oscillate with gradient 0.5 at (0, 0) mm scale 1 mm\n}\n",
    );
    let f3 = volume("oscillate with gradient 0.5 at (0, 0, 0) mm scale 1 mm");
    let (k, delta) = (10.0, 40.0);
    let (m2, m3) = (Model::finite(k, delta), Model3::finite(k, delta));
    for (x, y, th) in [
        (-2000.0, 300.0, 0.2f64),
        (-1000.0, -450.0, -0.4),
        (0.0, 100.0, 1.0),
    ] {
        let (s, c) = th.sin_cos();
        let d2 = m2.rhs(&f2, &[x, y, th]);
        let d3 = m3.rhs(
            &f3,
            &Model3::state(Vec3::new(x, y, 0.0), Vec3::new(c, s, 0.0)),
        );
        // Turning: d(chi)/dt = dtheta/dt times the in-plane normal.
        for (a, b) in [(-s * d2[2], d3[3]), (c * d2[2], d3[4])] {
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1e-9), "{a} vs {b}");
        }
        assert_eq!((d3[2], d3[5]), (0.0, 0.0), "left the plane");
        // Speed: the mean of the 2D finite robot's and the point robot's.
        let v2 = d2[0].hypot(d2[1]);
        let v3 = d3[0].hypot(d3[1]);
        let want = 0.5 * (v2 + k * f2.intensity([x, y]));
        assert!((v3 - want).abs() <= 1e-12 * want, "{v3} vs {want}");
        // The O(delta^2) difference is real where the field curves (I'' != 0).
        assert!((v3 - v2).abs() > 1e-9 * v2, "speeds {v3} and {v2} agree");
    }
    // Integrated, the path stays in the plane z = 0 exactly.
    let s3 = run(
        &f3,
        &m3,
        Vec3::new(-2000.0, 300.0, 0.0),
        Vec3::new(0.2f64.cos(), 0.2f64.sin(), 0.0),
        400.0,
        1e-10,
    );
    for y in &s3.y {
        assert_eq!((y[2], y[5]), (0.0, 0.0), "left the plane");
    }
}

#[test]
fn the_finite_model_converges_on_the_geodesic_as_delta_squared() {
    let f = volume("orbit at (0, 0, 0) mm scale 1 mm");
    let k = 10.0;
    let (p, chi) = STARTS[1];
    let t = 300.0;
    let g = run(&f, &Model3::geodesic(k), p, chi, t, 1e-12).y_last();
    let deltas = [10.0, 20.0, 40.0, 80.0];
    let errs: Vec<f64> = deltas
        .iter()
        .map(|&dl| {
            let e = run(&f, &Model3::finite(k, dl), p, chi, t, 1e-12).y_last();
            (pos(&e) - pos(&g)).norm()
        })
        .collect();
    // Least-squares slope of log error against log delta.
    let xs: Vec<f64> = deltas.iter().map(|d| d.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / 4.0, ys.iter().sum::<f64>() / 4.0);
    let slope = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    assert!((slope - 2.0).abs() < 0.1, "slope {slope}, errors {errs:?}");
    assert!(
        errs[0] > 1e-6,
        "the finite model is not the geodesic one: {errs:?}"
    );
}
