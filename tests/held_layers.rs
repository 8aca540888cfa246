//! Layers that stay put between frames (`emit::held_layers`): their factors,
//! computed once and read by every frame whose layer is the same, give each
//! frame the bits of sampling it directly. The held layers sit first, between
//! and last among layers that move (rally, a composed wave, a turning lens), so
//! multiplying a held factor out of its layer's turn changes the bits; a lens
//! that starts moving part-way is not read from what was held of it.

mod common;

use stmc::emit::held_layers::HeldLayers;
use stmc::emit::sequence::{Frame, SharedIndex};
use stmc::emit::{Raster, rows};
use stmc::place::FieldModel;
use stmc::resolve::program::{Field, Program};

const MOVING: &str = "use lenses
metric wave = index 1 + 0.2 * sin(3 * x) * cos(2 * y)
field moving {
  frame 160 x 100 px
  pixel 10 um
  background 2
  lens a: turn 90 deg in lens at (-0.3 mm, 0.1 mm) radius 0.25 mm rotate 17 deg
  rally at (-0.5 mm + 20 um/s * t, 0.01 mm) rotate (3 deg/s * t)
  lens b: kim(60 deg) at (0.1 mm, -0.1 mm) radius 0.3 mm
  wave at (0.01 mm, 0) scale (0.3 mm + 1 um/s * t) rotate 40 deg compose
  lens c: retroreflect in lens at (0.05 mm, 0) radius 0.35 mm rotate 5 deg
  lens d: turn 45 deg in lens at (0.5 mm, 0.2 mm) radius 0.2 mm rotate (2 deg/s * t)
  frames 1 per s for 8 s
}
";

fn bits(r: &Raster) -> Vec<u64> {
    r.values.iter().map(|v| v.to_bits()).collect()
}

/// The frames' models, from the program's first field.
fn models(program: &Program) -> (Field, Vec<FieldModel>) {
    let field = program.fields[0].clone();
    let base = FieldModel::new(program, &field.at(0.0).field).unwrap();
    let specs = field.timeline.as_ref().expect("a field in time").frames();
    let models = specs
        .iter()
        .map(|s| FieldModel::shown(program, &field.at(s.sample_s), &base).unwrap())
        .collect();
    (field, models)
}

fn assert_direct(field: &Field, models: &[FieldModel], held: &HeldLayers) {
    for (k, m) in models.iter().enumerate() {
        let want = Raster::sample(field, |p| m.intensity(p));
        let got = rows::intensity_with(field, m, held);
        let (g, w) = (bits(&got), bits(&want));
        let differ = g.iter().zip(&w).filter(|(a, b)| a != b).count();
        assert!(differ == 0, "frame {k}: {differ} pixels differ");
    }
}

#[test]
fn held_factors_give_every_frame_the_bits_of_sampling_it() {
    let program = common::compile(MOVING);
    let (field, models) = models(&program);
    assert_eq!(models.len(), 8);
    let all: Vec<&FieldModel> = models.iter().collect();
    let held = HeldLayers::of(&field, &all, usize::MAX);
    // Lenses a, b and c stay put; the rally, the wave and lens d move.
    assert_eq!(held.len(), 3);
    let which: Vec<bool> = held
        .of_layers(&models[3].layers)
        .iter()
        .map(Option::is_some)
        .collect();
    assert_eq!(which, [true, false, true, false, true, false]);
    assert_direct(&field, &models, &held);
    // As the timed build samples a frame (`SharedIndex::frame`).
    let shared = SharedIndex::of(&field, &models, usize::MAX);
    assert_eq!(shared.held.len(), 3);
    for k in [0, 5] {
        let got = shared.frame(&field, &models, k);
        assert_eq!(
            bits(&got.raster),
            bits(&Frame::sample(&field, &models[k]).raster)
        );
    }
    // Without room, nothing is held (and the frames are the same).
    assert!(HeldLayers::of(&field, &all, 0).is_empty());
}

#[test]
fn a_lens_that_starts_moving_is_not_read_from_what_was_held() {
    let program = common::compile(MOVING);
    let (field, mut models) = models(&program);
    // Lens a as placed in frame 0, moved in the later frames: held from frames
    // 0 and 1 (where it is the same), it must not serve frames 2 on.
    let rest = &mut models[2..];
    for m in rest {
        m.layers[0].centre[0] += 7.5;
    }
    let two: Vec<&FieldModel> = models[..2].iter().collect();
    let held = HeldLayers::of(&field, &two, usize::MAX);
    assert_eq!(held.len(), 3);
    assert!(held.of_layers(&models[1].layers)[0].is_some());
    assert!(held.of_layers(&models[2].layers)[0].is_none());
    assert_direct(&field, &models, &held);
}
