//! The report's JSON Schema: the published `docs/report.schema.json` is the one
//! derived from the report's types, it is a valid schema, and every example's
//! report validates against it (and a broken report does not).

mod common;

use std::path::Path;

use serde_json::Value;
use stmc::report::schema::{REPORT_SCHEMA, schema_json};

const PUBLISHED: &str = "docs/report.schema.json";

fn published() -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(PUBLISHED);
    serde_json::from_str(&std::fs::read_to_string(path).expect("docs/report.schema.json")).unwrap()
}

#[test]
fn the_published_schema_is_the_derived_one() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(PUBLISHED);
    let derived = schema_json();
    if std::env::var_os("STMC_UPDATE_SCHEMA").is_some() {
        std::fs::write(&path, &derived).unwrap();
    }
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        on_disk == derived,
        "{PUBLISHED} is not the schema of the report's types: after changing the report, \
         regenerate it with `STMC_UPDATE_SCHEMA=1 cargo test --test report_schema`, check \
         the diff and say in docs/report.md what changed"
    );
    let schema = published();
    assert!(
        jsonschema::meta::is_valid(&schema),
        "not a valid JSON Schema"
    );
    assert_eq!(schema["$id"], REPORT_SCHEMA);
    assert!(
        schema["required"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r == "$schema")
    );
}

#[test]
fn every_example_report_validates() {
    let validator = jsonschema::validator_for(&published()).expect("the schema compiles");
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "stm"))
        .collect();
    files.sort();
    let mut n = 0;
    for path in files {
        let p = common::compile_as(&std::fs::read_to_string(&path).unwrap(), &path);
        for f in &p.fields {
            let b = stmc::build::build_field(&p, f, &|| {}).expect("builds");
            let report: Value = serde_json::from_str(&b.report.to_json()).unwrap();
            let errors: Vec<String> = validator
                .iter_errors(&report)
                .map(|e| format!("{} at {}", e, e.instance_path()))
                .collect();
            assert!(
                errors.is_empty(),
                "{}: {}",
                path.display(),
                errors.join("; ")
            );
            assert_eq!(report["$schema"], REPORT_SCHEMA);
            n += 1;
        }
    }
    assert!(n >= 9, "only {n} reports");
}

#[test]
fn the_volume_schema_is_the_derived_one_and_every_volume_report_validates() {
    use stmc::report::volume::{VOLUME_REPORT_SCHEMA, volume_schema_json};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/volume-report.schema.json");
    let derived = volume_schema_json();
    if std::env::var_os("STMC_UPDATE_SCHEMA").is_some() {
        std::fs::write(&path, &derived).unwrap();
    }
    let on_disk = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        on_disk == derived,
        "docs/volume-report.schema.json is not the schema of the volume report's types: \
         regenerate it with `STMC_UPDATE_SCHEMA=1 cargo test --test report_schema`"
    );
    let schema: Value = serde_json::from_str(&on_disk).unwrap();
    assert!(
        jsonschema::meta::is_valid(&schema),
        "not a valid JSON Schema"
    );
    let validator = jsonschema::validator_for(&schema).expect("the schema compiles");
    let mut n = 0;
    for name in [
        "fisheye3d",
        "rally3d",
        "luneburg3d",
        "lens3d",
        "swimmers3d",
        "channel3d",
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("examples/{name}.stm"));
        let p = common::compile_as(&std::fs::read_to_string(&path).unwrap(), &path);
        for v in &p.volumes {
            let b = stmc::build::volume::build_volume(&p, v).expect("builds");
            let report: Value = serde_json::from_str(&b.report.to_json()).unwrap();
            let errors: Vec<String> = validator
                .iter_errors(&report)
                .map(|e| format!("{} at {}", e, e.instance_path()))
                .collect();
            assert!(errors.is_empty(), "{name}: {}", errors.join("; "));
            assert_eq!(report["$schema"], VOLUME_REPORT_SCHEMA);
            let mut broken = report.clone();
            broken["volume"].as_object_mut().unwrap().remove("voxel_um");
            assert!(!validator.is_valid(&broken));
            n += 1;
        }
    }
    assert_eq!(n, 6);
}

#[test]
fn a_broken_report_does_not_validate() {
    let validator = jsonschema::validator_for(&published()).unwrap();
    let b = common::build_first(
        "use lenses\nfield f {\n  frame 100 x 100 px\n  pixel 5 um\n  rally at (0, 0)\n  \
         verify {\n    robot at (0.1 mm, 0) heading 180 deg for 10 s\n    \
         expect all arrive within 20 um\n  }\n}\n",
    );
    let good: Value = serde_json::from_str(&b.report.to_json()).unwrap();
    assert!(validator.is_valid(&good));
    let broken = |f: &dyn Fn(&mut Value)| {
        let mut v = good.clone();
        f(&mut v);
        validator.is_valid(&v)
    };
    assert!(!broken(&|v| v["$schema"] = "urn:stmc:report:0".into()));
    assert!(!broken(&|v| {
        v.as_object_mut().unwrap().remove("$schema");
    }));
    assert!(!broken(&|v| v["robots"] = "none".into()));
    assert!(!broken(&|v| v["robots"][0]["t_end_s"] = "long".into()));
    assert!(!broken(&|v| {
        v["frame"].as_object_mut().unwrap().remove("pixel_um");
    }));
    assert!(!broken(&|v| v["expectations"][0]["passed"] = 1.into()));
}
