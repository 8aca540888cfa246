//! A finite robot's four sensors are read in one walk of each metric's tape
//! (`VolumeModel::intensity4`, on `Lanes4`): it must give what four separate
//! readings give, bit for bit, for every metric the library places in a volume
//! (lanes and the per-point fallback alike), inside and outside footprints.

mod common;

use stmc::place::volume::VolumeModel;
use stmc::resolve::volume::Vec3;

/// Points spread through the box and a little beyond it, deterministic.
fn points(ext: [[f64; 2]; 3], n: usize) -> Vec<Vec3> {
    let mut x = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| Vec3::from_fn(|i, _| ext[i][0] - 50.0 + (ext[i][1] - ext[i][0] + 100.0) * next()))
        .collect()
}

fn check(src: &str) {
    let p = common::compile(src);
    for v in &p.volumes {
        let model = VolumeModel::new(&p, v);
        let pts = points(model.extent_um, 4000);
        for q in pts.chunks_exact(4) {
            let q: [Vec3; 4] = [q[0], q[1], q[2], q[3]];
            let got = model.intensity4(q);
            for j in 0..4 {
                let want = model.intensity(q[j]);
                assert!(
                    got[j].to_bits() == want.to_bits(),
                    "{:?}: {} vs {want}",
                    q[j],
                    got[j]
                );
            }
        }
        // Four sensors around one point (a robot's, half a width apart), and the centre itself.
        for c in [Vec3::zeros(), Vec3::new(10.0, -3.0, 7.0)] {
            let q = [
                c + Vec3::x() * 10.0,
                c - Vec3::x() * 10.0,
                c,
                c - Vec3::z() * 10.0,
            ];
            let got = model.intensity4(q);
            for j in 0..4 {
                assert!(got[j].to_bits() == model.intensity(q[j]).to_bits());
            }
        }
    }
}

#[test]
fn the_examples_volumes_read_four_points_as_four_readings() {
    for name in ["fisheye3d", "rally3d", "luneburg3d", "lens3d"] {
        let path = format!("{}/examples/{name}.stm", env!("CARGO_MANIFEST_DIR"));
        check(&std::fs::read_to_string(path).expect("example"));
    }
}

#[test]
fn branching_and_angular_metrics_read_four_points_as_four_readings() {
    // `min` runs per point (it branches); `phi` and `z` run on lanes; lenses overlap.
    check(
        "use lenses\n\
         metric capped = index min(1.5, 1 + r^2)\n\
         metric swirl = index 1.2 + 0.1 * sin(3 * phi) + 0.05 * z within r < 1\n\
         behaviour cap = capped\nbehaviour spin in lens = swirl\n\
         volume v {\n box 1 mm x 1 mm x 1 mm\n voxel 50 um\n background 2\n \
         cap at (0, 0, 0) mm scale 0.3 mm\n \
         lens s: spin in lens at (0.1, 0.1, 0) mm radius 0.3 mm\n \
         lens k: turn 60 deg in lens at (-0.2, 0, 0.1) mm radius 0.2 mm\n}\n",
    );
}

/// The slices skip, row by row, lenses that cannot reach a row: every voxel is
/// still exactly the model's intensity at its centre (lenses on tilted axes, a
/// lens at the box's edge, and a band).
#[test]
fn slices_are_the_model_at_every_voxel_centre() {
    let p = common::compile(
        "use lenses\nvolume v {\n box 1 mm x 0.8 mm x 0.6 mm\n voxel 20 um\n background 1\n \
         lens a: focus in lens at (0.2, 0.1, 0) mm radius 0.15 mm\n \
         lens b: turn 60 deg in lens at (-0.25, -0.1, 0.05) mm radius 0.12 mm axis (1, 1, 1) rotate 30 deg\n \
         lens c: retroreflect in lens at (0.5, 0.4, 0.3) mm radius 0.1 mm\n}\n",
    );
    let v = &p.volumes[0];
    let model = VolumeModel::new(&p, v);
    let s = stmc::emit::slices::sample(&model, v);
    let [nx, ny, nz] = s.size;
    let mut lit = 0;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let want = model.intensity(stmc::emit::slices::voxel_centre(v, i, j, k));
                let got = s.values[(k * ny + j) * nx + i];
                assert!(
                    got.to_bits() == want.to_bits()
                        || (got.is_nan() && (want.is_nan() || want <= 0.0))
                );
                lit += usize::from(want != 1.0);
            }
        }
    }
    assert!(lit > 1000, "the lenses are sampled ({lit} voxels)");
}
