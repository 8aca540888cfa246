//! `robots N grid …` in a volume: `NX x NY x NZ` fills the box between the
//! corners, `NX x NY` is a rectangle in the coordinate plane the corners share.

mod common;

use stmc::resolve::volume::{Start3, Vec3};

const HEAD: &str = "use lenses\nvolume v {\n box 4 mm x 3 mm x 3 mm\n voxel 50 um\n \
    robot width 20 um, speed 20 um/s\n lens l: focus in lens at (0, 0, 0) mm radius 1 mm\n";

fn starts(robots: &str) -> Vec<Start3> {
    let p = common::compile(&format!(
        "{HEAD} verify {{\n model geodesic\n {robots}\n expect all leaves volume\n }}\n}}\n"
    ));
    p.volumes[0].verifies[0].groups[0].starts.clone()
}

fn close(a: Vec3, b: [f64; 3]) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() < 1e-9)
}

#[test]
fn three_counts_fill_the_box_x_fastest() {
    let s = starts(
        "robots 12 grid 3 x 2 x 2 from (-1, -0.5, -0.25) mm to (1, 0.5, 0.25) mm heading 0 deg for 1 s",
    );
    assert_eq!(s.len(), 12);
    for (k, st) in s.iter().enumerate() {
        let (i, j, l) = (k % 3, (k / 3) % 2, k / 6);
        let want = [
            -1000.0 + 1000.0 * i as f64,
            -500.0 + 1000.0 * j as f64,
            -250.0 + 500.0 * l as f64,
        ];
        assert!(close(st.pos, want), "start {k}: {:?} != {want:?}", st.pos);
    }
}

#[test]
fn two_counts_lie_in_the_plane_the_corners_share() {
    // Equal x: the grid runs along y (NX) and z (NY).
    let s = starts(
        "robots 6 grid 3 x 2 from (-1.8, -0.3, -0.2) mm to (-1.8, 0.3, 0.2) mm heading 0 deg for 1 s",
    );
    let want: Vec<[f64; 3]> = [-200.0, 200.0]
        .iter()
        .flat_map(|&z| [-300.0, 0.0, 300.0].map(|y| [-1800.0, y, z]))
        .collect();
    assert_eq!(s.len(), want.len());
    for (st, w) in s.iter().zip(&want) {
        assert!(close(st.pos, *w), "{:?} != {w:?}", st.pos);
    }
    // Equal z (and y): z is the shared one, the grid runs along x and y.
    let s = starts("robots 2 grid 2 x 1 from (-1, 0, 0) mm to (1, 0, 0) mm heading 0 deg for 1 s");
    assert!(close(s[0].pos, [-1000.0, 0.0, 0.0]) && close(s[1].pos, [1000.0, 0.0, 0.0]));
    // Equal y: x and z.
    let s =
        starts("robots 4 grid 2 x 2 from (-1, 0.5, -1) mm to (1, 0.5, 1) mm heading 0 deg for 1 s");
    assert!(close(s[1].pos, [1000.0, 500.0, -1000.0]));
    assert!(close(s[2].pos, [-1000.0, 500.0, 1000.0]));
}

/// A Luneburg lens focuses a parallel beam on its far rim, whatever the impact
/// parameter and the plane through the axis: a square grid across the beam (its
/// centre, edges and corners up to 0.71 R off the axis) all arrive at (R, 0, 0).
#[test]
fn a_grid_beam_focuses_through_a_luneburg_lens() {
    let p = common::compile(&format!(
        "{HEAD} verify {{\n model geodesic\n robots 9 grid 3 x 3 from (-1.8, -0.5, -0.5) mm to (-1.8, 0.5, 0.5) mm heading 0 deg for 200 s\n \
         expect on field all arrive within 1 um of (1, 0, 0) mm\n }}\n}}\n"
    ));
    let r = stmc::build::volume::build_volume(&p, &p.volumes[0])
        .unwrap_or_else(|_| panic!("builds"))
        .report;
    assert_eq!(r.blocks[0].robots.len(), 9);
    assert!(r.expectations[0].passed, "{}", r.expectations[0].detail);
    assert!(
        r.expectations[0]
            .detail
            .starts_with("9/9 robots on the field"),
        "{}",
        r.expectations[0].detail
    );
}
