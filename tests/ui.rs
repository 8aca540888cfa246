//! Every bad program in tests/ui gets a clear diagnostic: each is a snapshot.

mod common;

use std::path::Path;

#[test]
fn bad_programs_have_diagnostics() {
    insta::glob!("ui/*.stm", |path| {
        let rel = common::relative(path);
        let (out, sources) = common::resolve(rel);
        let errors = out.diagnostics.iter().filter(|d| d.is_error()).count();
        assert!(errors > 0, "{} should have errors", rel.display());
        // Every label lies inside its file.
        for d in &out.diagnostics {
            for l in &d.labels {
                let len = sources.text(l.span.file).len() as u32;
                assert!(
                    l.span.lo <= l.span.hi && l.span.hi <= len,
                    "span outside the file in {}",
                    rel.display()
                );
            }
        }
        let text = common::render(&out.diagnostics, &sources);
        insta::assert_snapshot!(format!("{text}\n{errors} error(s)\n"));
    });
}

#[test]
fn examples_and_library_check_clean() {
    insta::glob!(
        concat!(env!("CARGO_MANIFEST_DIR"), "/examples"),
        "*.stm",
        |path| {
            let rel = common::relative(path);
            let (out, sources) = common::resolve(rel);
            let text = common::render(&out.diagnostics, &sources);
            assert!(!out.has_errors(), "{}:\n{text}", rel.display());
            let fields: Vec<String> = out
            .program
            .fields
            .iter()
            .map(|f| {
                format!(
                    "field {}: {} x {} px of {} um, {} placements, {} regions, {} verify blocks, {} robots",
                    f.name,
                    f.width_px,
                    f.height_px,
                    f.pixel_um,
                    f.placements.len(),
                    f.regions.len(),
                    f.verifies.len(),
                    f.verifies.iter().flat_map(|v| &v.groups).map(|g| g.starts.len()).sum::<usize>()
                )
            })
            .chain(out.program.volumes.iter().map(|v| {
                format!(
                    "volume {}: {} x {} x {} voxels of {} um, {} placements, {} verify blocks, {} robots",
                    v.name,
                    v.size_vox[0],
                    v.size_vox[1],
                    v.size_vox[2],
                    v.voxel_um,
                    v.placements.len(),
                    v.verifies.len(),
                    v.verifies.iter().flat_map(|b| &b.groups).map(|g| g.starts.len()).sum::<usize>()
                )
            }))
            .collect();
            insta::assert_snapshot!(format!("{text}{}\n", fields.join("\n")));
        }
    );
    let (out, sources) = common::resolve(Path::new("lib/lenses.stm"));
    assert!(
        out.diagnostics.is_empty(),
        "{}",
        common::render(&out.diagnostics, &sources)
    );
    assert_eq!(out.program.metrics.len(), 9);
}
