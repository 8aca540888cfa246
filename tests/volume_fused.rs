//! A finite robot's four sensors are read in one walk of each metric's tape
//! (`VolumeModel::intensity4`, on `Lanes4`): it must give what four separate
//! readings give, bit for bit, for every metric the library places in a volume
//! (lanes and the per-point fallback alike), inside and outside footprints.

mod common;

use stmc::place::volume::VolumeModel;

/// Points spread through the box and a little beyond it, deterministic.
fn points(ext: [[f64; 2]; 3], n: usize) -> Vec<[f64; 3]> {
    let mut x = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            std::array::from_fn(|i| ext[i][0] - 50.0 + (ext[i][1] - ext[i][0] + 100.0) * next())
        })
        .collect()
}

fn check(src: &str) {
    let p = common::compile(src);
    for v in &p.volumes {
        let model = VolumeModel::new(&p, v);
        let pts = points(model.extent_um, 4000);
        for q in pts.chunks_exact(4) {
            let q: [[f64; 3]; 4] = [q[0], q[1], q[2], q[3]];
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
        for c in [[0.0, 0.0, 0.0], [10.0, -3.0, 7.0]] {
            let q = [
                [c[0] + 10.0, c[1], c[2]],
                [c[0] - 10.0, c[1], c[2]],
                c,
                [c[0], c[1], c[2] - 10.0],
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
