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
/// integrator's tolerance; no laws promise anything of a metric that is not
/// radially symmetric (a GRIN channel about an axis).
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
