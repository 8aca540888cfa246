//! Rasterise a 1280 x 800 frame holding four lenses and a rally field (target: < 50 ms).

use criterion::{Criterion, criterion_group, criterion_main};
use stmc::emit::Raster;
use stmc::place::FieldModel;
use stmc::resolve::{self, SearchPath};
use stmc::source::Sources;

const PROGRAM: &str = "
use lenses
field bench {
  frame 1280 x 800 px
  pixel 5 um
  rally at (0, 0)
  lens a: turn 90 deg in lens at (-1.6 mm, 0.9 mm) radius 0.9 mm
  lens b: turn 90 deg in lens at ( 1.6 mm, 0.9 mm) radius 0.9 mm
  lens c: turn 45 deg in kim lens at (-1.6 mm, -0.9 mm) radius 0.9 mm
  lens d: focus in lens at ( 1.6 mm, -0.9 mm) radius 0.9 mm
}
";

fn raster(c: &mut Criterion) {
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        "bench.stm",
        None,
        PROGRAM.into(),
        &SearchPath::default(),
    );
    assert!(!out.has_errors());
    let field = &out.program.fields[0];
    let model = FieldModel::new(&out.program, field).expect("bench field builds");
    c.bench_function("raster 1280x800, 4 lenses + rally", |b| {
        b.iter(|| Raster::sample(field, |p| model.intensity(p)))
    });
}

criterion_group!(benches, raster);
criterion_main!(benches);
