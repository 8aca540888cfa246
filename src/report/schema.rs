//! The JSON Schema of `NAME.report.json`, derived from the report's types. The
//! published copy is `docs/report.schema.json`; a test keeps it equal to this one.

use std::borrow::Cow;

use schemars::{JsonSchema, Schema, SchemaGenerator, json_schema};
use serde::{Serialize, Serializer};

use super::Report;

/// The report format and its version. Bumped when a stable field (docs/report.md)
/// changes meaning or goes away; new fields do not bump it.
pub const REPORT_SCHEMA: &str = "urn:stmc:report:1";

/// `"$schema": "urn:stmc:report:1"` in every report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SchemaId;

impl Serialize for SchemaId {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(REPORT_SCHEMA)
    }
}

impl JsonSchema for SchemaId {
    fn schema_name() -> Cow<'static, str> {
        "SchemaId".into()
    }

    fn inline_schema() -> bool {
        true
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        json_schema!({
            "description": "The report format and its version.",
            "type": "string",
            "const": REPORT_SCHEMA
        })
    }
}

/// The schema, as published (pretty JSON, one trailing newline).
pub fn schema_json() -> String {
    let mut schema = schemars::schema_for!(Report);
    schema.insert("$id".into(), REPORT_SCHEMA.into());
    schema.insert(
        "description".into(),
        "What `stmc build` found for one field: NAME.report.json. See docs/report.md for \
         which fields are stable."
            .into(),
    );
    serde_json::to_string_pretty(&schema).expect("a schema serialises") + "\n"
}
