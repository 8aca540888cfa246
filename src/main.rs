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
  stmc test examples/                    simulate and judge every `expect`
  STM_PATH=~/stm stmc check design.stm   also look for `use`d modules in ~/stm";

#[derive(Parser)]
#[command(name = "stmc", version, about = "Compile artificial spacetimes: light fields that steer robots too small to compute", after_help = EXAMPLES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Emit {
    Map,
}

#[derive(Subcommand)]
enum Command {
    /// Check programs without building them: names, units, behaviours, fields, then
    /// each field placed and checked (rims, overlaps, polygons and maps, robots and
    /// targets inside regions). Writes nothing; no images, no simulation.
    #[command(after_help = EXAMPLES)]
    Check {
        /// Programs to check (.stm files)
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print a line for each program that checks clean
        #[arg(short, long)]
        verbose: bool,
    },
    /// Build each field: projector image (8-bit), analysis image (16-bit), report
    /// (JSON and Markdown) and a picture of the simulated robots' paths.
    #[command(after_help = EXAMPLES)]
    Build {
        /// Programs to build (.stm files)
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Folder for the outputs (created if missing)
        #[arg(short, long, default_value = "out")]
        out: PathBuf,
        /// Extra outputs: `map` writes each region's virtual coordinates per pixel
        /// (NAME.REGION.map.f32, float32 (u, v) pairs, NaN outside)
        #[arg(long, value_enum)]
        emit: Vec<Emit>,
        /// Print the time each stage took to stderr (reports never hold timings)
        #[arg(long)]
        timings: bool,
    },
    /// Build each program and judge every `expect`: one line each, then `N passed, M failed`.
    /// Exits 1 if any expectation fails (for CI).
    #[command(after_help = EXAMPLES)]
    Test {
        /// Programs or folders of programs (default: the current folder)
        #[arg(default_value = ".")]
        paths: Vec<PathBuf>,
        /// Also write each field's outputs to this folder
        #[arg(short, long)]
        out: Option<PathBuf>,
        /// Print the time each stage took to stderr
        #[arg(long)]
        timings: bool,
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
        Command::Build {
            files,
            out,
            emit,
            timings,
        } => build(&files, &out, emit.contains(&Emit::Map), timings),
        Command::Test {
            paths,
            out,
            timings,
        } => test(&paths, out.as_deref(), timings),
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

/// A progress bar on stderr while simulating, only when a person is watching.
fn progress(total: usize, name: &str) -> Option<indicatif::ProgressBar> {
    if total < 50 || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(total as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{msg:>16} [{bar:40}] {pos}/{len} robots ({eta})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(name.to_string());
    Some(bar)
}

/// Build every field of every file; write outputs to `dir` if given.
/// Calls `each` with each built field. Returns the worst exit status.
fn build_all(
    files: &[PathBuf],
    dir: Option<&std::path::Path>,
    timings: bool,
    mut each: impl FnMut(&std::path::Path, &stmc::resolve::program::Field, &stmc::build::Built),
) -> (u8, usize) {
    let search = SearchPath::from_env();
    let mut worst = 0u8;
    let mut broken = 0usize;
    for path in files {
        let (out, sources) = match resolve_one(path, &search) {
            Ok(r) => r,
            Err(code) => {
                worst = worst.max(code);
                broken += 1;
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
            let bar = progress(stmc::verify::robot_count(field), &field.name);
            let tick = || {
                if let Some(b) = &bar {
                    b.inc(1);
                }
            };
            let built = stmc::build::build_field(&out.program, field, &tick);
            if let Some(b) = bar {
                b.finish_and_clear();
            }
            let built = match built {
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
                    broken += 1;
                    continue;
                }
            };
            render(built.warnings.clone(), &sources);
            if timings {
                eprintln!("{}", built.timings.line(&field.name));
            }
            if let Some(dir) = dir
                && let Err(e) = built.write(field, dir)
            {
                eprintln!(
                    "error: cannot write the outputs of `{}` to {}: {e}",
                    field.name,
                    dir.display()
                );
                worst = 2;
                continue;
            }
            each(path, field, &built);
        }
    }
    (worst, broken)
}

fn build(files: &[PathBuf], dir: &std::path::Path, maps: bool, timings: bool) -> ExitCode {
    let mut map_error = false;
    let (worst, _) = build_all(files, Some(dir), timings, |_, field, built| {
        if maps && let Err(e) = built.write_maps(dir) {
            eprintln!("error: cannot write the maps of `{}`: {e}", field.name);
            map_error = true;
        }
        let s = &built.images.stats;
        let v = &built.verification;
        let held = v.expectations.iter().filter(|e| e.passed).count();
        println!(
            "{}: {} x {} px, intensity {:.4}..{:.4}, {} gray levels, {:.2} % clipped; {} robots, {held}/{} expectations hold -> {}",
            field.name,
            field.width_px,
            field.height_px,
            s.min,
            s.max,
            s.gray_levels_used,
            s.clipped_fraction * 100.0,
            v.robots.len(),
            v.expectations.len(),
            dir.join(format!("{}.png", field.name)).display()
        );
    });
    ExitCode::from(if map_error { 2 } else { worst })
}

/// `.stm` files under the given paths (folders are searched recursively), sorted.
fn programs(paths: &[PathBuf]) -> Vec<PathBuf> {
    fn walk(dir: &std::path::Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            let hidden = p
                .file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with('.') || n == "target");
            if p.is_dir() && !hidden {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "stm") {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut found = Vec::new();
            walk(p, &mut found);
            found.sort();
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    out
}

fn test(paths: &[PathBuf], dir: Option<&std::path::Path>, timings: bool) -> ExitCode {
    let files = programs(paths);
    let (mut passed, mut failed) = (0usize, 0usize);
    let (worst, broken) = build_all(&files, dir, timings, |path, field, built| {
        for e in &built.verification.expectations {
            let mark = if e.passed { "PASS" } else { "FAIL" };
            println!(
                "{mark} {}: {}: {} ({})",
                path.display(),
                field.name,
                e.text,
                e.detail
            );
            if e.passed {
                passed += 1;
            } else {
                failed += 1;
            }
        }
    });
    // A program or field that does not build is a failure too.
    failed += broken;
    println!("{passed} passed, {failed} failed");
    if files.is_empty() {
        eprintln!("error: no .stm programs found");
        return ExitCode::from(2);
    }
    ExitCode::from(if worst == 2 { 2 } else { u8::from(failed > 0) })
}

/// Resolve each file, then place and check each of its fields (rims, overlaps,
/// polygons and maps, robots and targets inside regions) as `build` would, without
/// emitting images or simulating robots.
fn check(files: &[PathBuf], verbose: bool) -> ExitCode {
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
        let mut clean = true;
        for field in &out.program.fields {
            let diags = stmc::build::check_field(&out.program, field);
            let n = diags.iter().filter(|d| d.is_error()).count();
            render(diags, &sources);
            if n > 0 {
                eprintln!(
                    "error: field `{}` has {n} error{}",
                    field.name,
                    if n == 1 { "" } else { "s" }
                );
                worst = worst.max(1);
                clean = false;
            }
        }
        if verbose && clean {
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
