//! The files a program's build reads: the program, every `use`d module that is a
//! file (the bundled library is not), the projector's response table and flat field.

use std::path::PathBuf;

use crate::resolve::program::Program;
use crate::source::Sources;

/// Every file on disk that a resolve of the program read or named, each once, in
/// load order.
pub fn inputs(sources: &Sources, program: &Program) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = Vec::new();
    let mut push = |p: PathBuf| {
        if !out.contains(&p) {
            out.push(p);
        }
    };
    for i in 0..sources.len() {
        let f = sources.get(crate::source::FileId(i as u32));
        // Bundled modules have no folder: they are in the binary.
        if f.dir.is_some() {
            push(PathBuf::from(&f.name));
        }
    }
    for field in &program.fields {
        let dir = sources.get(field.span.file).dir.clone();
        let beside = |p: &str| match &dir {
            Some(d) => d.join(p),
            None => PathBuf::from(p),
        };
        if let Some((p, _)) = &field.projector.response {
            push(beside(p));
        }
        if let Some((p, _)) = &field.projector.flatfield {
            push(beside(p));
        }
    }
    out
}
