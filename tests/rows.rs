//! `emit::rows` (a row of pixels at a time, layers on lanes) gives the bits of
//! sampling every pixel centre through `FieldModel` one by one, for every kind of
//! layer: whole-field and lens, rotated, disk and band footprints, a body that
//! reads `phi`, one that cannot run on lanes (`min`), the deflection solve, a
//! pixel centre exactly on a rally point, and a fade.

mod common;

use stmc::emit::{Raster, rows};
use stmc::place::FieldModel;

// 203 x 117 px of 7 um: pixel (101, 58)'s centre is (0, 0), the rally point.
const MANY: &str = "use lenses
metric wave = index 1 + 0.2 * sin(3 * x) * cos(2 * y) + 0.05 * phi
metric capped = index min(1.5, 1 + r^2 / 4)
metric channel = index 1 + 0.3 * (1 - y^2) within abs(y) < 1
field many {
  frame 203 x 117 px
  pixel 7 um
  background 2
  rally at (0, 0) rotate 30 deg
  lens a: turn 90 deg in lens at (-0.3 mm, 0.1 mm) radius 0.2 mm rotate 17 deg
  lens b: kim(60 deg) at (0.35 mm, 0.1 mm) radius 0.15 mm
  lens c: retroreflect in lens at (0.3 mm, -0.25 mm) radius 0.1 mm
  wave at (0.01 mm, 0) scale 0.3 mm rotate 40 deg compose
  capped at (-0.02 mm, 0.03 mm) scale 0.4 mm compose
  lens ch: channel at (0, -0.3 mm) radius 0.05 mm rotate 10 deg compose
}
field other {
  frame 203 x 117 px
  pixel 7 um
  background 0.5
  orbit at (0.1 mm, 0) scale 0.3 mm
  lens a: turn 45 deg in lens at (0.2 mm, 0.1 mm) radius 0.25 mm
}
";

fn bits(r: &Raster) -> Vec<u64> {
    r.values.iter().map(|v| v.to_bits()).collect()
}

fn assert_same(got: &Raster, want: &Raster, what: &str) {
    assert_eq!((got.width, got.height), (want.width, want.height));
    let (g, w) = (bits(got), bits(want));
    let differ = g.iter().zip(&w).filter(|(a, b)| a != b).count();
    assert!(differ == 0, "{what}: {differ} pixels differ");
}

#[test]
fn rows_on_lanes_are_pixels_one_by_one_bit_for_bit() {
    let program = common::compile(MANY);
    let field = &program.fields[0];
    let m = FieldModel::new(&program, field).unwrap();
    // Both walks are exercised: `capped` branches on a value, the others do not.
    let lanewise: Vec<bool> = m.layers.iter().map(|l| l.tape.lanewise()).collect();
    assert_eq!(lanewise, [true, true, true, true, true, false, true]);
    assert!(rows::applies(&m));

    let want = Raster::sample(field, |p| m.intensity(p));
    assert_same(&rows::intensity(field, &m), &want, "intensity");
    // The rally point is a pixel centre: r = 0 there, intensity 0.
    assert_eq!(want.values[58 * 203 + 101], 0.0);
    let want = Raster::sample(field, |p| m.index(p));
    assert_same(&rows::index(field, &m), &want, "index");

    // A fade from another field: `(1 - a) from + a own` per pixel.
    let other = FieldModel::new(&program, &program.fields[1]).unwrap();
    let mut fading = m.clone();
    fading.fading_from = Some((Box::new(other), 0.3));
    assert!(rows::applies(&fading));
    let want = Raster::sample(field, |p| fading.intensity(p));
    assert_same(&rows::intensity(field, &fading), &want, "fade");
}
