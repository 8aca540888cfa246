//! Finding the file behind `use`: the bundled library, the program's folder, `STM_PATH`.

use std::path::{Path, PathBuf};

/// The standard library, embedded so the binary works from anywhere.
pub const BUNDLED: &[(&str, &str)] = &[("lenses", include_str!("../../lib/lenses.stm"))];

/// Where `use NAME` looks after the bundled library and the program's folder.
#[derive(Clone, Debug, Default)]
pub struct SearchPath {
    pub dirs: Vec<PathBuf>,
}

impl SearchPath {
    /// The folders of the `STM_PATH` environment variable (`:`-separated, like `PATH`).
    pub fn from_env() -> SearchPath {
        let dirs = std::env::var_os("STM_PATH")
            .map(|v| std::env::split_paths(&v).collect())
            .unwrap_or_default();
        SearchPath { dirs }
    }
}

/// A module found on disk or in the bundle.
pub struct Found {
    /// Identity for cycle and reuse checks.
    pub key: String,
    pub name: String,
    pub dir: Option<PathBuf>,
    pub text: Result<String, String>,
}

/// Look up `use NAME` from a file in `from_dir`.
pub fn find_module(
    name: &str,
    from_dir: Option<&Path>,
    search: &SearchPath,
) -> Result<Found, Vec<String>> {
    if let Some((_, text)) = BUNDLED.iter().find(|(n, _)| *n == name) {
        return Ok(Found {
            key: format!("<lib>/{name}"),
            name: format!("<lib>/{name}.stm"),
            dir: None,
            text: Ok((*text).to_string()),
        });
    }
    let file = format!("{name}.stm");
    let mut tried = Vec::new();
    for dir in from_dir
        .into_iter()
        .chain(search.dirs.iter().map(PathBuf::as_path))
    {
        let p = dir.join(&file);
        if p.is_file() {
            return Ok(read(&p));
        }
        tried.push(p.display().to_string());
    }
    Err(tried)
}

/// Look up `use "path.stm"` relative to the using file.
pub fn find_path(path: &str, from_dir: Option<&Path>) -> Result<Found, String> {
    let p = match from_dir {
        Some(d) => d.join(path),
        None => PathBuf::from(path),
    };
    if p.is_file() {
        Ok(read(&p))
    } else {
        Err(p.display().to_string())
    }
}

fn read(p: &Path) -> Found {
    let key = p
        .canonicalize()
        .unwrap_or_else(|_| p.to_path_buf())
        .display()
        .to_string();
    let text = std::fs::read(p)
        .map_err(|e| e.to_string())
        .and_then(|b| String::from_utf8(b).map_err(|_| "the file is not valid UTF-8".to_string()));
    Found {
        key,
        name: p.display().to_string(),
        dir: p.parent().map(Path::to_path_buf),
        text,
    }
}
