//! A volume's laws table (`verify::volume::laws`): the metrics' laws against the
//! robots simulated on the analytic field. The geodesic robots obey them to the
//! integrator's tolerance; a wrong law shows as a wrong law.

mod common;

use stmc::build::volume::build_volume;
use stmc::verify::Law;

fn laws(src: &str) -> Vec<Law> {
    let p = common::compile(src);
    build_volume(&p, &p.volumes[0])
        .unwrap_or_else(|_| panic!("builds"))
        .report
        .laws
}

fn example(name: &str) -> Vec<Law> {
    let path = format!("{}/examples/{name}.stm", env!("CARGO_MANIFEST_DIR"));
    laws(&std::fs::read_to_string(path).expect("example"))
}

fn rows<'a>(laws: &'a [Law], starts: &str) -> Vec<&'a Law> {
    laws.iter().filter(|l| l.law.starts_with(starts)).collect()
}

/// fisheye3d: 5 finite robots (ids 0..5) and 3 geodesic ones (5..8) return after
/// 2 pi R / k and keep n r × chi; the geodesic ones to the integrator's tolerance,
/// the finite ones to their O(delta²) sensor error.
#[test]
fn fisheye3d_robots_return_after_two_pi_r_over_k_in_their_planes() {
    let laws = example("fisheye3d");
    let returns = rows(&laws, "fisheye: returns after 2 * pi");
    assert_eq!(returns.len(), 8, "{laws:#?}");
    // 2 pi R / k with R = 800 um, k = 20 um/s / white (6.3509375).
    let period = 2.0 * std::f64::consts::PI * 800.0 * 6.350_937_5 / 20.0;
    for l in &returns {
        assert!((l.predicted - period).abs() < 1e-9 * period);
        let tol = if l.robot >= 5 { 1e-6 } else { 2e-4 };
        assert!(l.rel_err < tol, "{l:?}");
    }
    let kept = rows(&laws, "3D Bouguer invariant");
    assert_eq!(kept.len(), 8);
    for l in &kept {
        let tol = if l.robot >= 5 { 1e-8 } else { 1e-5 };
        assert!(l.rel_err < tol, "{l:?}");
    }
}

/// A metric whose law is wrong (a fisheye claiming to return after pi R / k):
/// its robots come back after 2 pi R / k, a relative error of 1.
#[test]
fn a_wrong_law_fails_in_the_table() {
    let laws = laws(
        "metric fe = index 2 / (1 + r^2)\nlaw fe: returns after pi\nbehaviour o = fe\n\
         volume v {\n box 3.2 mm x 3.2 mm x 3.2 mm\n voxel 80 um\n robot width 20 um, speed 20 um/s\n \
         o at (0, 0, 0) mm scale 0.8 mm\n \
         verify {\n  model geodesic\n  robots 2 from (0.3, 0.3, 0.3) mm to (0.4, 0.4, 0.4) mm heading 150 deg for 1700 s\n  \
         expect all returns to start within 1 um\n }\n}\n",
    );
    let returns = rows(&laws, "fe: returns after pi");
    assert_eq!(returns.len(), 2, "{laws:#?}");
    for l in returns {
        assert!((l.rel_err - 1.0).abs() < 1e-5, "{l:?}");
    }
}

/// Rally about the centre, geodesic robots: those heading within 90° of it
/// arrive when r0 exp(-k t cos a0 / R) reaches the arrival distance; the others
/// never do.
#[test]
fn rally_robots_arrive_on_the_exponential_law() {
    let laws = laws(
        "use lenses\nvolume v {\n box 4 mm x 4 mm x 4 mm\n voxel 100 um\n robot width 20 um, speed 20 um/s\n \
         rally at (0, 0, 0) mm\n \
         verify {\n  model geodesic\n  robots 6 at (1.2, 0.8, 0.6) mm heading 213.69 deg elevation -22.62 deg spread 200 deg for 2400 s\n  \
         expect at least 1 arrive within 50 um\n }\n}\n",
    );
    let times = rows(&laws, "proportional: r(t)");
    let iff = rows(&laws, "proportional: arrives iff");
    assert_eq!(iff.len(), 6, "{laws:#?}");
    assert!(!times.is_empty() && times.len() < 6, "{laws:#?}");
    for l in times.iter().chain(&iff) {
        assert!(l.rel_err < 1e-6, "{l:?}");
    }
}

/// lens3d's exact 90° lens: its geodesic robots (ids 4..7) turn by 90° to the
/// integrator's tolerance; a GRIN channel's robots that do not cross its axis
/// twice within their time have no period to compare.
#[test]
fn lens_crossings_turn_by_the_law_and_channels_promise_nothing() {
    let laws = example("lens3d");
    let turns = rows(&laws, "deflection:");
    assert_eq!(turns.len(), 7, "{laws:#?}");
    for l in turns.iter().filter(|l| l.robot >= 4) {
        assert!(
            (l.predicted - 90.0).abs() < 1e-12 && l.rel_err < 1e-6,
            "{l:?}"
        );
    }
    let channel = laws_of_channel();
    assert!(channel.is_empty(), "{channel:#?}");
}

fn laws_of_channel() -> Vec<Law> {
    laws(
        "use lenses\nvolume v {\n box 2 mm x 2 mm x 2 mm\n voxel 100 um\n robot width 20 um, speed 20 um/s\n \
         guide with gradient 0.5 at (0, 0, 0) mm scale 1 mm\n \
         verify {\n  model geodesic\n  robots 2 from (0, 0.1, -0.9) mm to (0, 0.2, -0.9) mm heading 90 deg elevation 80 deg for 100 s\n  \
         expect all leaves volume\n }\n}\n",
    )
}

/// Complete elliptic integrals `K(m)`, `E(m)` (parameter `m = k²`), by the
/// arithmetic-geometric mean.
fn elliptic_ke(m: f64) -> (f64, f64) {
    let (mut a, mut b, mut c) = (1.0f64, (1.0 - m).sqrt(), m.sqrt());
    let (mut sum, mut w) = (0.5 * c * c, 0.5);
    // Quadratic convergence; a and b may end an ulp apart, so stop on c's size.
    while c > 1e-15 * a {
        (a, b, c) = (0.5 * (a + b), (a * b).sqrt(), 0.5 * (a - b));
        w *= 2.0;
        sum += w * c * c;
    }
    let k = std::f64::consts::PI / (2.0 * a);
    (k, k * (1.0 - sum))
}

/// The exact meridional period of `grin3(A)` (`n = 1 - A rho^2 / 2`, rho in
/// units of R) for the invariant `beta = n cos theta`, in closed form
/// (docs/physics.md §4): with `a = A / 2`, `q = 1 - beta`, `m = q / (1 + beta)`,
/// `T = 4 R / (k sqrt(a (1 + beta))) [K - 2 q (K - E) / m + q² ((2 + m) K - 2 (1 + m) E) / (3 m²)]`.
fn grin3_period(big_a: f64, r: f64, k: f64, beta: f64) -> f64 {
    let a = big_a / 2.0;
    let (q, m) = (1.0 - beta, (1.0 - beta) / (1.0 + beta));
    let (ke, ee) = elliptic_ke(m);
    let i1 = (ke - ee) / m;
    let i2 = ((2.0 + m) * ke - 2.0 * (1.0 + m) * ee) / (3.0 * m * m);
    4.0 * r / (k * (a * (1.0 + beta)).sqrt()) * (ke - 2.0 * q * i1 + q * q * i2)
}

/// `law grin3: period across rho`: in a channel along x (A = 1, R = 500 um),
/// meridional robots (on the axis in three planes, and one off it, 50 um up in
/// y heading in the xy-plane) oscillate with the exact period of their
/// amplitude, the closed form above: the law's prediction to 1e-9 (the
/// quadrature), the geodesic robots' measured periods to 1e-4, the finite one's
/// to its O(delta²) sensor error. A skew robot (off the axis, heading out of
/// its plane) winds about the axis: no row. A period off by any factor, or the
/// paraxial 2 pi R / (k sqrt A) (1 % long at 10 deg), fails.
#[test]
fn meridional_robots_in_a_grin_channel_have_the_exact_elliptic_period() {
    let p = common::compile(
        "use lenses\nvolume v {\n box 8 mm x 0.5 mm x 0.5 mm\n voxel 20 um\n robot width 20 um, speed 20 um/s\n \
         guide with gradient 1 at (0, 0, 0) mm scale 0.5 mm axis (1, 0, 0)\n \
         verify {\n  model geodesic\n  \
         robot at (-3.9, 0, 0) mm heading 0 deg elevation 10 deg for 480 s\n  \
         robot at (-3.9, 0, 0) mm heading 7.107 deg elevation 7.053 deg for 480 s\n  \
         robot at (-3.9, 0, 0) mm heading 10 deg elevation 0 deg for 480 s\n  \
         robot at (-3.9, 0.05, 0) mm heading 10 deg elevation 0 deg for 480 s\n  \
         robot at (-3.9, 0.05, 0) mm heading 0 deg elevation 10 deg for 480 s\n }\n \
         verify {\n  robot at (-3.9, 0, 0) mm heading 7.107 deg elevation 7.053 deg for 480 s\n }\n}\n",
    );
    let built = build_volume(&p, &p.volumes[0]).unwrap_or_else(|_| panic!("builds"));
    let k = 20.0 / built.report.intensity.white;
    let laws = built.report.laws;
    let period = rows(
        &laws,
        "grin3: period across rho, exact at each robot's amplitude",
    );
    let ids: Vec<usize> = period.iter().map(|l| l.robot).collect();
    assert_eq!(ids, [0, 1, 2, 3, 5], "{laws:#?}");
    for l in &period {
        // On the axis n = 1; 50 um off it n = 1 - (0.1)^2 / 2. The cosine of the
        // heading's angle to the axis: cos(azimuth) cos(elevation).
        let n0 = if l.robot == 3 { 1.0 - 0.01 / 2.0 } else { 1.0 };
        let cos = if l.robot == 1 || l.robot == 5 {
            7.107f64.to_radians().cos() * 7.053f64.to_radians().cos()
        } else {
            10f64.to_radians().cos()
        };
        let beta = n0 * cos;
        let want = grin3_period(1.0, 500.0, k, beta);
        assert!((l.predicted / want - 1.0).abs() < 1e-9, "{l:?} vs {want}");
        let tol = if l.robot == 5 { 5e-3 } else { 1e-4 };
        assert!(l.rel_err < tol, "{l:?}");
    }
    // The paraxial period is not the law's: 1 % longer here.
    let paraxial = 2.0 * std::f64::consts::PI * 500.0 / k;
    assert!(period[0].predicted < 0.995 * paraxial, "{:?}", period[0]);
}
