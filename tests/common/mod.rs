//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::Path;

use miette::{GraphicalReportHandler, GraphicalTheme};
use stmc::diagnostic::Diagnostic;
use stmc::resolve::{self, Output, SearchPath};
use stmc::source::Sources;

/// A fresh, empty folder `stmc-NAME-PID` in the temporary directory.
pub fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("stmc-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Resolve a file as the CLI does (without `STM_PATH`).
pub fn resolve(path: &Path) -> (Output, Sources) {
    let mut sources = Sources::new();
    let out = resolve::resolve_path(&mut sources, path, &SearchPath::default()).expect("readable");
    (out, sources)
}

/// Render diagnostics as the terminal shows them, without colour, 80 columns wide.
pub fn render(diags: &[Diagnostic], sources: &Sources) -> String {
    let handler =
        GraphicalReportHandler::new_themed(GraphicalTheme::unicode_nocolor()).with_width(80);
    let mut out = String::new();
    for d in diags {
        let d = d.clone().attach(sources);
        handler.render_report(&mut out, &d).expect("render");
    }
    out
}

/// Compile a program given as text; panics with the rendered diagnostics on errors.
pub fn compile(src: &str) -> stmc::resolve::program::Program {
    compile_named(src, "test.stm", None)
}

/// Compile a program given as text as if it were the file at `path` (files it
/// names, like a projector's response table, are found beside it); panics with the
/// rendered diagnostics on errors.
pub fn compile_as(src: &str, path: &Path) -> stmc::resolve::program::Program {
    compile_named(src, &path.display().to_string(), path.parent())
}

fn compile_named(src: &str, name: &str, dir: Option<&Path>) -> stmc::resolve::program::Program {
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        name,
        dir,
        src.as_bytes().to_vec(),
        &SearchPath::default(),
    );
    assert!(!out.has_errors(), "{}", render(&out.diagnostics, &sources));
    out.program
}

/// Compile a program given as text and build its first field; panics with the
/// rendered diagnostics if either fails.
pub fn build_first(src: &str) -> stmc::build::Built {
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(
        &mut sources,
        "test.stm",
        None,
        src.as_bytes().to_vec(),
        &SearchPath::default(),
    );
    assert!(!out.has_errors(), "{}", render(&out.diagnostics, &sources));
    match stmc::build::build_field(&out.program, &out.program.fields[0], &|| {}) {
        Ok(b) => b,
        Err(e) => panic!("{}", render(&e, &sources)),
    }
}

/// The analytic field of a program's first field.
pub fn field_model(src: &str) -> stmc::place::FieldModel {
    let p = compile(src);
    stmc::place::FieldModel::new(&p, &p.fields[0]).expect("field builds")
}

/// A path from `insta::glob!`, relative to the package root (as users write it).
pub fn relative(path: &Path) -> &Path {
    path.strip_prefix(env!("CARGO_MANIFEST_DIR"))
        .unwrap_or(path)
}

/// Run the built binary as a user would (no `STM_PATH`, no colour): exit code,
/// stdout, stderr.
pub fn stmc(args: &[&str]) -> (i32, String, String) {
    let out = stmc_command().args(args).output().expect("run stmc");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The built binary as a command, as a user runs it (no `STM_PATH`, no colour).
pub fn stmc_command() -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_stmc"));
    c.env_remove("STM_PATH").env("NO_COLOR", "1");
    c
}

/// A spawned child process, killed and reaped when dropped, also when a test panics
/// (a child already waited for is not signalled again).
pub struct ChildGuard(pub std::process::Child);

impl ChildGuard {
    pub fn spawn(cmd: &mut std::process::Command) -> ChildGuard {
        ChildGuard(cmd.spawn().expect("the child starts"))
    }
}

impl std::ops::Deref for ChildGuard {
    type Target = std::process::Child;
    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

impl std::ops::DerefMut for ChildGuard {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.0
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A small fast program: one robot through a 90 degree lens (cli and watch tests).
pub const SMALL: &str = "use lenses

field small {
  frame 200 x 200 px
  pixel 10 um
  robot width 20 um, speed 20 um/s
  background 1

  lens bend: turn 90 deg in lens at (0, 0) radius 0.5 mm

  verify {
    robot at (-0.9 mm, 0.2 mm) heading 0 deg for 200 s
    expect all turned -90 deg within 2 deg
  }
}
";
