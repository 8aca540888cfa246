//! The `stmc` command line. The only place that renders diagnostics.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use miette::{GraphicalReportHandler, GraphicalTheme};

use stmc::diagnostic::Diagnostic;
use stmc::resolve::{self, SearchPath};
use stmc::source::Sources;

const EXAMPLES: &str = "\
Examples:
  stmc check examples/rally.stm          check one program
  stmc check examples/*.stm              check several
  stmc build examples/turn180.stm        write out/turn180.png, .16.png, .report.json
  stmc build -o images examples/*.stm    build several into images/
  STM_PATH=~/stm stmc check design.stm   also look for `use`d modules in ~/stm";

#[derive(Parser)]
#[command(name = "stmc", version, about = "Compile artificial spacetimes: light fields that steer robots too small to compute", after_help = EXAMPLES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Parse and check programs: names, units, behaviours, fields. Writes nothing.
    #[command(after_help = EXAMPLES)]
    Check {
        /// Programs to check (.stm files)
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print a line for each program that checks clean
        #[arg(short, long)]
        verbose: bool,
    },
    /// Build each field: projector image (8-bit), analysis image (16-bit), report.
    #[command(after_help = EXAMPLES)]
    Build {
        /// Programs to build (.stm files)
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Folder for the outputs (created if missing)
        #[arg(short, long, default_value = "out")]
        out: PathBuf,
    },
}

/// Exit codes: 0 clean, 1 errors in a program, 2 usage or I/O errors.
fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match cli.command {
        Command::Check { files, verbose } => check(&files, verbose),
        Command::Build { files, out } => build(&files, &out),
    }
}

/// Resolve one file and show its diagnostics; `Err(code)` when it cannot go on.
fn resolve_one(
    path: &std::path::Path,
    search: &SearchPath,
) -> Result<(resolve::Output, Sources), u8> {
    let mut sources = Sources::new();
    let out = match resolve::resolve_path(&mut sources, path, search) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return Err(2);
        }
    };
    let errors = out.diagnostics.iter().filter(|d| d.is_error()).count();
    render(out.diagnostics.clone(), &sources);
    if errors > 0 {
        let s = if errors == 1 { "" } else { "s" };
        eprintln!("error: {} has {errors} error{s}", path.display());
        return Err(1);
    }
    Ok((out, sources))
}

fn build(files: &[PathBuf], dir: &std::path::Path) -> ExitCode {
    let search = SearchPath::from_env();
    let mut worst = 0u8;
    for path in files {
        let (out, sources) = match resolve_one(path, &search) {
            Ok(r) => r,
            Err(code) => {
                worst = worst.max(code);
                continue;
            }
        };
        if out.program.fields.is_empty() {
            eprintln!(
                "warning: {} defines no field: nothing to build",
                path.display()
            );
        }
        for field in &out.program.fields {
            let built = match stmc::build::build_field(&out.program, field) {
                Ok(b) => b,
                Err(errors) => {
                    let n = errors.len();
                    render(errors, &sources);
                    eprintln!(
                        "error: field `{}` has {n} error{}",
                        field.name,
                        if n == 1 { "" } else { "s" }
                    );
                    worst = worst.max(1);
                    continue;
                }
            };
            render(built.warnings.clone(), &sources);
            match built.write(dir) {
                Ok(paths) => {
                    let s = &built.images.stats;
                    println!(
                        "{}: {} x {} px, intensity {:.4}..{:.4}, {} gray levels, {:.2} % clipped -> {}",
                        field.name,
                        field.width_px,
                        field.height_px,
                        s.min,
                        s.max,
                        s.gray_levels_used,
                        s.clipped_fraction * 100.0,
                        paths[0].display()
                    );
                }
                Err(e) => {
                    eprintln!(
                        "error: cannot write the outputs of `{}` to {}: {e}",
                        field.name,
                        dir.display()
                    );
                    worst = 2;
                }
            }
        }
    }
    ExitCode::from(worst)
}

fn check(files: &[PathBuf], verbose: bool) -> ExitCode {
    let search = SearchPath::from_env();
    let mut worst = 0u8;
    for path in files {
        match resolve_one(path, &search) {
            Err(code) => worst = worst.max(code),
            Ok((out, _)) if verbose => {
                let n = out.program.fields.len();
                println!(
                    "ok: {} ({n} field{})",
                    path.display(),
                    if n == 1 { "" } else { "s" }
                );
            }
            Ok(_) => {}
        }
    }
    ExitCode::from(worst)
}

fn render(diags: Vec<Diagnostic>, sources: &Sources) {
    let colour = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    let theme = if colour {
        GraphicalTheme::unicode()
    } else {
        GraphicalTheme::unicode_nocolor()
    };
    let handler = GraphicalReportHandler::new_themed(theme);
    for d in diags {
        let d = d.attach(sources);
        let mut out = String::new();
        if handler.render_report(&mut out, &d).is_ok() {
            eprint!("{out}");
        }
    }
}
