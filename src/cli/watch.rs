//! `stmc watch FILE [--serve [PORT]]`: build, then rebuild each time the program,
//! a `use`d module or a calibration file it names is saved. Builds go through the
//! same path as `stmc build` (`super::build_all`: diagnostics rendered, each field's
//! outputs written as one set), so a build that fails leaves the last good outputs
//! in place. One status line per build on stderr.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use stmc::resolve::{self, SearchPath};
use stmc::source::Sources;
use stmc::watch::{inputs::inputs, server::Preview, watcher::Watcher};

/// `stmc watch --help`'s examples.
pub const EXAMPLES: &str = "\
Examples:
  stmc watch examples/turn90.stm            rebuild into out/ on each save
  stmc watch --serve examples/turn90.stm    also preview at http://127.0.0.1:8080/
  stmc watch --serve=0 -o preview d.stm     preview on any free port (printed)";

/// Changes closer together than this are one save.
const DEBOUNCE: Duration = Duration::from_millis(150);

/// The files to watch: what a resolve of `file` reads; at least `file` itself, so
/// a program that does not read yet is still watched.
fn files_of(file: &Path) -> Vec<PathBuf> {
    let mut sources = Sources::new();
    let mut out = vec![file.to_path_buf()];
    if let Ok(o) = resolve::resolve_path(&mut sources, file, &SearchPath::from_env()) {
        for p in inputs(&sources, &o.program) {
            if !out.contains(&p) {
                out.push(p);
            }
        }
    }
    out
}

/// Runs until interrupted; exits 2 at once if `file` is not a readable file, the
/// watcher cannot start or the preview cannot listen.
pub fn run(file: &Path, out: &Path, serve: Option<u16>) -> ExitCode {
    // Later a missing file is one more failed build; at the start it is a mistake.
    if let Err(e) = std::fs::File::open(file)
        .and_then(|f| f.metadata())
        .and_then(|m| {
            if m.is_file() {
                Ok(())
            } else {
                Err(std::io::Error::other("not a file"))
            }
        })
    {
        eprintln!("error: cannot watch {}: {e}", file.display());
        return ExitCode::from(2);
    }
    let mut watcher = match Watcher::new(DEBOUNCE) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("error: cannot watch files: {e}");
            return ExitCode::from(2);
        }
    };
    let preview =
        match serve.map(|port| Preview::start(port, out, || eprintln!("preview: page opened"))) {
            None => None,
            Some(Ok(p)) => {
                eprintln!("preview: http://{}/", p.addr());
                Some(p)
            }
            Some(Err(e)) => {
                eprintln!("error: cannot serve the preview: {e}");
                return ExitCode::from(2);
            }
        };
    // The fields whose outputs are in `out`, as the last builds left them.
    let mut shown: Vec<String> = Vec::new();
    loop {
        for e in watcher.watch(&files_of(file)) {
            eprintln!("warning: {e}");
        }
        let clock = Instant::now();
        let (mut passed, mut failed, mut built) = (0usize, 0usize, Vec::new());
        let (mut volume_passed, mut volume_failed) = (0usize, 0usize);
        let summary = super::build_all(
            &[file.to_path_buf()],
            Some(out),
            false,
            false,
            super::Run {
                seed: 0,
                partition: None,
            },
            |_, field, b, wrote| {
                let held = b
                    .verification
                    .expectations
                    .iter()
                    .filter(|e| e.passed)
                    .count();
                passed += held;
                failed += b.verification.expectations.len() - held;
                if wrote {
                    built.push(field.name.clone());
                }
            },
            // Volumes are built and written and counted; the preview shows fields.
            |_, _, v, _| {
                let held = v.report.expectations.iter().filter(|e| e.passed).count();
                volume_passed += held;
                volume_failed += v.report.expectations.len() - held;
            },
        );
        passed += volume_passed;
        failed += volume_failed;
        let secs = clock.elapsed().as_secs_f64();
        let ok = summary.worst == 0;
        let message = if ok {
            shown = built;
            format!("rebuilt in {secs:.1} s: {passed} passed, {failed} failed")
        } else {
            // Fields that built were written; the others keep their last good outputs.
            for f in built {
                if !shown.contains(&f) {
                    shown.push(f);
                }
            }
            format!(
                "build failed after {secs:.1} s: the last good outputs in {} are kept",
                out.display()
            )
        };
        eprintln!("{message}");
        if let Some(p) = &preview {
            p.publish(ok, shown.clone(), message);
        }
        let n = watcher.files().count();
        eprintln!(
            "watching {n} file{} for changes (Ctrl-C to stop)",
            if n == 1 { "" } else { "s" }
        );
        match watcher.wait() {
            Ok(changed) => {
                let names: Vec<String> = changed.iter().map(|p| p.display().to_string()).collect();
                eprintln!("changed: {}", names.join(", "));
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
}
