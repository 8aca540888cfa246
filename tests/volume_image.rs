//! Robots in a volume also run on the slices as emitted (`VoxelField`): the
//! 16-bit gray levels read back and interpolated trilinearly between voxel
//! centres. These tests hold that reading to exact properties of trilinear
//! interpolation and quantisation.

mod common;

use stmc::emit::slices;
use stmc::place::volume::VolumeModel;
use stmc::resolve::volume::Vec3;
use stmc::verify::volume::{Scene3, VoxelField};

/// A program with one volume (box 1.2 x 1 x 0.8 mm, voxels of 40 um) holding `body`.
fn program(body: &str) -> stmc::resolve::program::Program {
    common::compile(&format!(
        "use lenses\nmetric ramp = intensity 2 + 0.1 * x - 0.2 * y + 0.3 * z\nbehaviour slope = ramp\n\
         volume v {{\n box 1.2 mm x 1 mm x 0.8 mm\n voxel 40 um\n background 1\n {body}\n}}\n"
    ))
}

fn image(p: &stmc::resolve::program::Program) -> (VolumeModel, VoxelField, f64) {
    let v = &p.volumes[0];
    let model = VolumeModel::new(p, v);
    let s = slices::sample(&model, v);
    (
        model.clone(),
        VoxelField::new(v, s.gray16_all(), s.white),
        s.white,
    )
}

/// Points spread through the box (and a little beyond it), deterministic.
fn points(ext: [[f64; 2]; 3], n: usize) -> Vec<Vec3> {
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| Vec3::from_fn(|i, _| ext[i][0] + (ext[i][1] - ext[i][0]) * next()))
        .collect()
}

/// A linear intensity is reproduced by trilinear interpolation between the
/// outermost voxel centres, to the 16-bit quantisation (half a gray level), and
/// its gradient to the quantisation's slope (a gray level over a voxel).
#[test]
fn a_linear_field_is_read_back_to_the_quantisation() {
    let p = program("slope at (0, 0, 0) mm scale 1 mm");
    let (model, img, white) = image(&p);
    let level = white / 65535.0;
    let h = 40.0;
    // Inside the outermost centres: half a voxel in from each face.
    let ext = model.extent_um.map(|[a, b]| [a + 0.5 * h, b - 0.5 * h]);
    for q in points(ext, 2000) {
        let (i, g) = img.intensity_grad(q);
        let (i0, g0) = model.intensity_grad(q);
        assert!((i - i0).abs() <= 0.5 * level + 1e-12, "{q:?}: {i} vs {i0}");
        assert!((i - img.intensity(q)).abs() < 1e-15);
        for a in 0..3 {
            assert!(
                (g[a] - g0[a]).abs() <= level / h + 1e-15,
                "{q:?} axis {a}: {} vs {}",
                g[a],
                g0[a]
            );
        }
    }
}

/// At voxel centres the image is the gray level written there, to the bit.
#[test]
fn voxel_centres_read_their_gray_level() {
    let p = program("orbit at (0.1, -0.1, 0) mm scale 0.5 mm");
    let v = &p.volumes[0];
    let model = VolumeModel::new(&p, v);
    let s = slices::sample(&model, v);
    let img = VoxelField::new(v, s.gray16_all(), s.white);
    let [nx, ny, nz] = s.size;
    for k in (0..nz).step_by(3) {
        let gray = s.gray16(k);
        for j in (0..ny).step_by(5) {
            for i in (0..nx).step_by(7) {
                let c = slices::voxel_centre(v, i, j, k);
                let want = f64::from(gray[j * nx + i]) * (s.white / 65535.0);
                assert_eq!(img.voxel(i, j, k), want);
                // The centre's coordinates are rounded: its cell position is 0 to 1e-12.
                assert!(
                    (img.intensity(c) - want).abs() <= 1e-12 * want,
                    "voxel ({i}, {j}, {k})"
                );
            }
        }
    }
}

/// Beyond the outermost centres the interpolant is constant across the face: the
/// gradient's component across it vanishes, the others stay.
#[test]
fn beyond_the_outermost_centres_the_image_is_constant_across_the_face() {
    let p = program("slope at (0, 0, 0) mm scale 1 mm");
    let (model, img, _) = image(&p);
    let e = model.extent_um;
    // 10 um from the top face (z), inside the box but beyond the last centre.
    let q = Vec3::new(0.1 * e[0][1], 0.2 * e[1][0], e[2][1] - 10.0);
    let below = Vec3::new(q.x, q.y, e[2][1] - 20.0);
    let (i, g) = img.intensity_grad(q);
    assert_eq!(g[2], 0.0);
    assert!((i - img.intensity(below)).abs() < 1e-15);
    assert!(g[0] > 0.0 && g[1] < 0.0);
}

/// A smooth field is read back within trilinear interpolation's error bound,
/// `h² / 8 · (|Ixx| + |Iyy| + |Izz|)` plus the quantisation, and its gradient
/// within `h / 2 · max|second derivative| · 3` plus a gray level per voxel.
#[test]
fn a_smooth_field_is_read_back_within_the_interpolation_bound() {
    // Fisheye intensity (1 + r^2) / 2 over R = 0.5 mm: second derivatives 1 / R^2.
    let p = program("orbit at (0.1, -0.1, 0) mm scale 0.5 mm");
    let (model, img, white) = image(&p);
    let level = white / 65535.0;
    let (h, r) = (40.0, 500.0);
    let d2 = 1.0 / (r * r);
    let ext = model.extent_um.map(|[a, b]| [a + 0.5 * h, b - 0.5 * h]);
    for q in points(ext, 2000) {
        let (i, g) = img.intensity_grad(q);
        let (i0, g0) = model.intensity_grad(q);
        assert!(
            (i - i0).abs() <= h * h / 8.0 * 3.0 * d2 + 0.5 * level + 1e-12,
            "{q:?}: {i} vs {i0}"
        );
        for a in 0..3 {
            assert!(
                (g[a] - g0[a]).abs() <= 0.5 * h * 3.0 * d2 + level / h + 1e-12,
                "{q:?} axis {a}: {} vs {}",
                g[a],
                g0[a]
            );
        }
    }
}

/// `on field` and `on image` in a volume judge where they say, as in a field: a
/// point robot in the fisheye returns within 1 um of its start on the designed
/// field but not on 80 um voxels (the slices' interpolant turns it a little
/// differently), so the same expectation passes on the field only.
#[test]
fn volume_expectations_are_judged_on_the_field_the_image_or_both() {
    let p = common::compile(
        "use lenses\nvolume v {\n box 3.2 mm x 3.2 mm x 3.2 mm\n voxel 80 um\n robot width 20 um, speed 20 um/s\n \
         orbit at (0, 0, 0) mm scale 0.8 mm\n verify {\n  model geodesic\n  \
         robots 3 from (0.3, 0.3, 0.3) mm to (0.4, 0.4, 0.4) mm heading 150 deg for 1700 s\n  \
         expect on field all returns to start within 1 um\n  \
         expect on image all returns to start within 1 um\n  \
         expect all returns to start within 1 um\n  \
         expect on image all returns to start within 20 um\n }\n}\n",
    );
    let b = stmc::build::volume::build_volume(&p, &p.volumes[0]).expect("builds");
    let verdicts: Vec<bool> = b.report.expectations.iter().map(|e| e.passed).collect();
    assert_eq!(
        verdicts,
        [true, false, false, true],
        "{:#?}",
        b.report.expectations
    );
    let e = &b.report.expectations[0];
    assert!(e.detail.contains("3/3 robots on the field"), "{}", e.detail);
    assert!(e.detail.contains("robots on the image") && e.detail.ends_with("(not judged)"));
    // Every robot ran on both, and the report says so.
    for r in &b.report.blocks[0].robots {
        assert_eq!(r.field.outcome, "timeout");
        assert_eq!(r.image.outcome, "timeout");
        assert!(!r.differs);
        let d: f64 = (0..3)
            .map(|i| (r.field.end[i] - r.image.end[i]).powi(2))
            .sum();
        // Different fields, nearby ends (the orbit is the same to a few um).
        assert!(d.sqrt() > 1e-6 && d.sqrt() < 50.0, "{}", d.sqrt());
    }
}
