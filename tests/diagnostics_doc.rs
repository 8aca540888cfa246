//! docs/diagnostics.md documents every diagnostic code, and codes are unique.

use std::collections::HashSet;

use stmc::diagnostic::Code;

#[test]
fn every_code_is_documented() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/diagnostics.md"))
        .unwrap();
    let missing: Vec<&str> = Code::ALL
        .iter()
        .map(|c| c.as_str())
        .filter(|s| !doc.contains(&format!("| `{s}` |")))
        .collect();
    assert!(
        missing.is_empty(),
        "codes missing from docs/diagnostics.md: {missing:?}"
    );
    // And the page names no code that does not exist.
    let known: HashSet<&str> = Code::ALL.iter().map(|c| c.as_str()).collect();
    for line in doc.lines().filter(|l| l.starts_with("| `stm::")) {
        let code = line.split('`').nth(1).unwrap();
        assert!(known.contains(code), "docs/diagnostics.md names `{code}`");
    }
}

#[test]
fn codes_are_unique() {
    let mut seen = HashSet::new();
    for c in Code::ALL {
        assert!(seen.insert(c.as_str()), "{} is used twice", c.as_str());
        assert_eq!(c.to_string(), c.as_str());
    }
    assert!(Code::ALL.len() > 90);
}
