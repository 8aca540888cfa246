//! `white max` by branch and bound (`emit::bound::brightest`): the brightest pixel
//! found from the tiles whose bound can hold it is the full raster's, bit for bit,
//! on every example's fields and frames and on fields built to defeat it (a lens
//! brighter than the rally's corner, a lens reading `phi`, a band, `clamp`, an
//! index through 0, a background, a uniform field where every tile ties, a field
//! with nothing lit).

mod common;

use std::path::Path;

use stmc::emit::bound::{brightest, brightest_counted};
use stmc::emit::sequence::Frame;
use stmc::place::FieldModel;
use stmc::resolve::program::{Field, Program};
use stmc::resolve::{self, SearchPath};
use stmc::source::Sources;

fn compile(name: &str, dir: Option<&Path>, src: Vec<u8>) -> Program {
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(&mut sources, name, dir, src, &SearchPath::default());
    assert!(
        !out.has_errors(),
        "{name}: {}",
        common::render(&out.diagnostics, &sources)
    );
    out.program
}

/// What `white max` folds from the full raster: the largest finite, positive
/// intensity, 0 when none.
fn full_max(field: &Field, model: &FieldModel) -> f64 {
    Frame::sample(field, model)
        .raster
        .values
        .iter()
        .copied()
        .filter(|v| v.is_finite() && *v >= 0.0 && *v > 0.0)
        .fold(0.0, f64::max)
}

/// Checks one model; returns whether the bound applied.
fn check(what: &str, field: &Field, model: &FieldModel) -> bool {
    let Some(got) = brightest(field, model) else {
        return false;
    };
    let want = full_max(field, model);
    assert_eq!(
        got.to_bits(),
        want.to_bits(),
        "{what}: brightest {got:e}, full raster {want:e}"
    );
    true
}

/// Every field of the program, and every distinct frame of those in time
/// (`stride`: every how many frames).
fn check_program(name: &str, program: &Program, stride: usize) -> (usize, usize) {
    let (mut applied, mut all) = (0, 0);
    for field in &program.fields {
        let Some(tl) = &field.timeline else {
            let model = FieldModel::new(program, field).expect("a model");
            all += 1;
            applied += usize::from(check(&format!("{name} {}", field.name), field, &model));
            continue;
        };
        let base = FieldModel::new(program, &field.at(0.0).field).expect("a model");
        for s in tl.frames().iter().step_by(stride) {
            let model =
                FieldModel::shown(program, &field.at(s.sample_s), &base).expect("a frame's model");
            all += 1;
            let what = format!("{name} {} at {} s", field.name, s.sample_s);
            applied += usize::from(check(&what, field, &model));
        }
    }
    (applied, all)
}

#[test]
fn every_examples_brightest_pixel_is_the_full_rasters() {
    let mut files: Vec<_> = std::fs::read_dir("examples")
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "stm"))
        .collect();
    files.sort();
    let (mut applied, mut all) = (0, 0);
    for path in files {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let program = compile(&name, path.parent(), std::fs::read(&path).unwrap());
        let (a, n) = check_program(&name, &program, 7);
        applied += a;
        all += n;
    }
    // Most examples have no regions: the bound must have been tried on many.
    assert!(
        applied >= 20,
        "the bound applied to {applied} of {all} fields and frames"
    );
}

const ADVERSARIAL: &str = "use lenses
metric peak = intensity 40 - 30 * r^2 within r < 1
metric swirl = index 1 + 0.3 * cos(phi) * r within r < 1
metric dip = index 0.2 + r^2 within r < 1
metric slab = index 1 - 0.5 * (1 - y^2) within abs(y) < 1
metric clipped = index clamp(2 * r, 0.3, 1.5) within r < 1
metric hole = index r - 0.5 within r < 1
metric dim = index 4
field peaked {
  frame 120 x 90 px
  pixel 20 um
  rally at (0, 0)
  lens p: peak at (0.5 mm, 0.2 mm) radius 0.3 mm
}
field swirled {
  frame 101 x 77 px
  pixel 20 um
  background 2.5
  rally at (-0.31 mm, 0.13 mm) rotate 30 deg
  lens s: swirl at (0.4 mm, -0.2 mm) radius 0.4 mm rotate 20 deg
  lens d: dip at (-0.6 mm, 0.5 mm) radius 0.25 mm
  lens t: turn 90 deg in lens at (0.7 mm, 0.5 mm) radius 0.2 mm rotate 10 deg
}
field banded {
  frame 90 x 60 px
  pixel 20 um
  lens b: slab at (0.1 mm, 0) radius 0.2 mm rotate 15 deg
  lens c: clipped at (-0.5 mm, 0.2 mm) radius 0.3 mm
  lens h: hole at (0.5 mm, -0.2 mm) radius 0.25 mm
}
field uniform {
  frame 70 x 40 px
  pixel 20 um
  background 0.7
  stay at (0, 0)
}
field dimmed {
  frame 64 x 64 px
  pixel 20 um
  dim at (0, 0)
  lens k: turn 45 deg in kim lens at (0, 0) radius 0.3 mm
}
";

#[test]
fn adversarial_fields_brightest_pixel_is_the_full_rasters() {
    let program = compile("adversarial.stm", None, ADVERSARIAL.into());
    let (applied, all) = check_program("adversarial", &program, 1);
    assert_eq!(
        applied, all,
        "the bound applies to every one of these fields"
    );
    // The peaked lens's maximum is inside it (40 times the rally's 0.54 there),
    // far above the rally's corner (1.5).
    let field = &program.fields[0];
    let model = FieldModel::new(&program, field).unwrap();
    let m = brightest(field, &model).unwrap();
    assert!(m > 20.0, "the lens's peak, {m}");
}

#[test]
fn a_rally_frame_samples_few_tiles() {
    // The bench's field at the bench's frame size: the rally's brightest pixel is
    // at a corner and the lens dims; few of the 1000 tiles are sampled.
    let src = "use lenses
field moving {
  frame 1280 x 800 px
  pixel 5 um
  rally at (-1.2 mm, 0.1 mm)
  lens a: turn 90 deg in lens at (-1.6 mm, 0.9 mm) radius 0.6 mm
}
";
    let program = compile("moving.stm", None, src.into());
    let field = &program.fields[0];
    let model = FieldModel::new(&program, field).unwrap();
    let (m, (sampled, all)) = brightest_counted(field, &model).unwrap();
    assert_eq!(m.to_bits(), full_max(field, &model).to_bits());
    assert_eq!(all, 40 * 25);
    assert!(sampled <= 4, "{sampled} of {all} tiles sampled");
}
