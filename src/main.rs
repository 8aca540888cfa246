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
    }
}

fn check(files: &[PathBuf], verbose: bool) -> ExitCode {
    let search = SearchPath::from_env();
    let mut worst = 0u8;
    for path in files {
        let mut sources = Sources::new();
        let out = match resolve::resolve_path(&mut sources, path, &search) {
            Ok(o) => o,
            Err(e) => {
                eprintln!("error: {e}");
                worst = 2;
                continue;
            }
        };
        let errors = out.diagnostics.iter().filter(|d| d.is_error()).count();
        render(out.diagnostics, &sources);
        if errors > 0 {
            let s = if errors == 1 { "" } else { "s" };
            eprintln!("error: {} has {errors} error{s}", path.display());
            worst = worst.max(1);
        } else if verbose {
            let n = out.program.fields.len();
            println!(
                "ok: {} ({n} field{})",
                path.display(),
                if n == 1 { "" } else { "s" }
            );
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
