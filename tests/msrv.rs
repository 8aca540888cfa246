//! The toolchain promise: `rust-version` in Cargo.toml is exactly what the locked
//! dependencies need (the highest `rust-version` among them), the workspace's
//! crates promise the same, and the README says it.

use std::path::Path;
use std::process::Command;

use serde_json::Value;

/// `1.88` or `1.88.0` as (1, 88, 0).
fn version(v: &str) -> (u32, u32, u32) {
    let mut it = v
        .split('.')
        .map(|p| p.parse::<u32>().expect("a version number"));
    (
        it.next().unwrap_or(0),
        it.next().unwrap_or(0),
        it.next().unwrap_or(0),
    )
}

fn metadata() -> Value {
    let root = env!("CARGO_MANIFEST_DIR");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    // Offline first: the registry cache has every locked crate once they are built.
    for offline in [true, false] {
        let mut c = Command::new(&cargo);
        c.args(["metadata", "--format-version", "1", "--locked"])
            .current_dir(root);
        if offline {
            c.arg("--offline");
        }
        if let Ok(out) = c.output()
            && out.status.success()
        {
            return serde_json::from_slice(&out.stdout).expect("cargo metadata is JSON");
        }
    }
    panic!("cargo metadata failed");
}

#[test]
fn rust_version_is_the_highest_a_locked_dependency_needs() {
    let m = metadata();
    let members: Vec<&str> = m["workspace_members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let packages = m["packages"].as_array().unwrap();
    let ours = packages
        .iter()
        .find(|p| p["name"] == "stmc")
        .and_then(|p| p["rust_version"].as_str())
        .expect("Cargo.toml states a rust-version");
    let mut highest = ("", "0");
    for p in packages {
        let id = p["id"].as_str().unwrap();
        let rv = p["rust_version"].as_str();
        if members.contains(&id) {
            assert_eq!(
                rv,
                Some(ours),
                "{} promises another rust-version",
                p["name"]
            );
            continue;
        }
        if let Some(rv) = rv
            && version(rv) > version(highest.1)
        {
            highest = (p["name"].as_str().unwrap(), rv);
        }
    }
    assert_eq!(
        version(ours),
        version(highest.1),
        "Cargo.toml says rust-version {ours}, but {} needs {}: state what builds",
        highest.0,
        highest.1
    );
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    assert!(
        readme.contains(&format!("Rust toolchain ({ours} or newer")),
        "the README must state the toolchain: `Rust toolchain ({ours} or newer`"
    );
}
