//! The `stmc` command line. The only place that renders diagnostics.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};

use clap::{Parser, Subcommand};
use miette::{GraphicalReportHandler, GraphicalTheme};

use stmc::diagnostic::Diagnostic;
use stmc::resolve::{self, SearchPath};
use stmc::source::Sources;

#[path = "cli/merge.rs"]
mod merge;
#[path = "cli/watch.rs"]
mod watch;

const EXAMPLES: &str = "\
Examples:
  stmc check examples/rally.stm          check one program
  stmc check examples/*.stm              check several
  stmc build examples/turn180.stm        write out/turn180.png, .16.png, .report.json
  stmc build -o images examples/*.stm    build several into images/
  stmc test examples/                    simulate and judge every `expect`
  stmc fmt examples/                     lay out every program canonically
  stmc fmt --check examples/ lib/        in CI: exit 1 and show a diff if not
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
    /// (JSON and Markdown) and a picture of the simulated robots' paths. A field's
    /// files are written all together or not at all.
    ///
    /// Exits 0 when everything was built and written, even if expectations failed (a
    /// warning counts them: use `stmc test` in CI); 1 for errors in a program; 2 for
    /// usage or I/O errors, or two programs defining the same field name.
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
        /// Draw other samples: mixed into every sample's random stream (`samples N`)
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// For each expectation of a block with `samples` (static fields and volumes; not
        /// yet fields that vary in time, which are skipped with a warning): the
        /// success fraction with only one quantity varied, and each quantity's
        /// tolerance (the largest spread that still holds); printed and written to
        /// NAME.sensitivity.json. Costly: reruns the samples about ten times per
        /// quantity and expectation.
        #[arg(long)]
        sensitivity: bool,
    },
    /// Build each program and judge every `expect`: one line each, a line for each
    /// program that did not build, then `N passed, M failed`. Exits 1 if anything
    /// failed (for CI); 2 if outputs could not be written (with -o).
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
        /// Draw other samples: mixed into every sample's random stream (`samples N`)
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Run the K-th of N shares of every program's samples (`K/N` or `count:K/N`)
        /// and write partial reports NAME.report.part-K-of-N.json (one per field and
        /// per volume) into -o (required); `stmc merge` combines them. Verdicts
        /// printed are of the share only.
        #[arg(long, value_name = "K/N", requires = "out")]
        partition: Option<String>,
    },
    /// Combine partial reports (`stmc test --partition K/N`, all N parts of each
    /// field or volume) into the JSON and Markdown reports the unsharded run
    /// writes, byte for byte (not the paths picture: partial reports carry no
    /// paths); judge their expectations like `stmc test` (exit 1 if any failed).
    #[command(
        after_help = "Examples:\n  stmc merge out parts/                        every field's parts in parts/ into out/NAME.report.json\n  stmc merge out/maze.report.json parts/maze.report.part-*-of-8.json   one field's parts into one file"
    )]
    Merge {
        /// Where to write: a report file (ending in .json; the Markdown goes next to
        /// it, e.g. out/NAME.report.md) for one field's parts, or a folder (anything
        /// else), which gets NAME.report.json and NAME.report.md for each field
        /// or volume, grouped by the NAME in the parts' file names
        out: PathBuf,
        /// The partial reports, in any order, or folders holding them (every
        /// NAME.report.part-K-of-N.json in a folder)
        #[arg(required = true)]
        parts: Vec<PathBuf>,
    },
    /// Lay out programs in the one canonical layout (indentation, spacing, one
    /// statement a line, aligned vertex lists; comments kept). Rewrites the files
    /// that change, or with --check writes nothing, shows a diff and exits 1 if any
    /// would change. A file with syntax errors is left alone (exit 1).
    #[command(after_help = EXAMPLES)]
    Fmt {
        /// Programs or folders of programs
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// Change nothing: exit 1 with a diff if a file is not formatted
        #[arg(long)]
        check: bool,
    },
    /// A language server on stdin/stdout for editors: publishes what `check` finds in
    /// each open document as it changes.
    Lsp,
    /// Build, then rebuild whenever the program, a `use`d module or a calibration
    /// file it names is saved. A build that fails prints its diagnostics and keeps
    /// the last good outputs. `--serve` shows them on a local page that refreshes
    /// itself after each rebuild. Runs until interrupted (Ctrl-C).
    #[command(after_help = watch::EXAMPLES)]
    Watch {
        /// The program to watch (.stm file)
        file: PathBuf,
        /// Folder for the outputs (created if missing)
        #[arg(short, long, default_value = "out")]
        out: PathBuf,
        /// Serve a preview page on 127.0.0.1:PORT (`--serve` alone: 8080; `--serve=0`: any free port)
        #[arg(long, value_name = "PORT", num_args = 0..=1, require_equals = true, default_missing_value = "8080")]
        serve: Option<u16>,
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
    // SIGINT/SIGTERM: let a final rename phase finish, remove our temporary files,
    // exit 130. Outputs appear as whole sets or not at all (build::files).
    let _ = ctrlc::set_handler(|| {
        eprintln!("interrupted: stopping without leaving partial outputs");
        stmc::build::files::on_interrupt(130)
    });
    match cli.command {
        Command::Check { files, verbose } => check(&files, verbose),
        Command::Build {
            files,
            out,
            emit,
            timings,
            seed,
            sensitivity,
        } => build(
            &files,
            &out,
            emit.contains(&Emit::Map),
            timings,
            Run {
                seed,
                partition: None,
            },
            sensitivity,
        ),
        Command::Test {
            paths,
            out,
            timings,
            seed,
            partition,
        } => {
            let partition = match partition.as_deref().map(parse_partition) {
                None => None,
                Some(Ok(p)) => Some(p),
                Some(Err(d)) => {
                    render(vec![d], &Sources::new());
                    return ExitCode::from(2);
                }
            };
            test(&paths, out.as_deref(), timings, Run { seed, partition })
        }
        Command::Merge { out, parts } => merge::merge(&out, &parts),
        Command::Fmt { paths, check } => fmt(&paths, check),
        Command::Lsp => match stmc::lsp::serve_stdio() {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: stmc lsp: {e}");
                ExitCode::from(2)
            }
        },
        Command::Watch { file, out, serve } => watch::run(&file, &out, serve),
    }
}

/// `stmc fmt`: 0 when every file is (or now is) formatted, 1 when one has syntax
/// errors or (with `--check`) is not formatted, 2 for I/O errors.
fn fmt(paths: &[PathBuf], check: bool) -> ExitCode {
    let mut worst = 0u8;
    for path in programs(paths) {
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("error: cannot read {}: {e}", path.display());
                worst = 2;
                continue;
            }
        };
        let mut sources = Sources::new();
        let name = path.display().to_string();
        let file = sources.add(name.clone(), path.parent(), text.clone());
        let out = match stmc::format::format(file, &text) {
            Ok(o) => o,
            Err(stmc::format::FormatError::Syntax(diags)) => {
                render(diags, &sources);
                eprintln!("error: {name} has syntax errors; not formatted");
                worst = worst.max(1);
                continue;
            }
            Err(stmc::format::FormatError::Internal(why)) => {
                eprintln!("error: {name}: internal formatter error ({why}); file left as it is");
                worst = 2;
                continue;
            }
        };
        if out == text {
            continue;
        }
        if check {
            print!("{}", stmc::format::diff(&name, &text, &out));
            worst = worst.max(1);
            continue;
        }
        // Write beside the file (the link's target, for a symlink), keep its
        // permissions, then rename: a failure never leaves half a program.
        let target = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
        let tmp = target.with_extension(format!("stm.fmt{}", std::process::id()));
        let written = std::fs::write(&tmp, &out)
            .and_then(|()| {
                let perms = std::fs::metadata(&target)?.permissions();
                std::fs::set_permissions(&tmp, perms)
            })
            .and_then(|()| std::fs::rename(&tmp, &target));
        match written {
            Ok(()) => eprintln!("formatted {name}"),
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                eprintln!("error: cannot write {name}: {e}");
                worst = 2;
            }
        }
    }
    ExitCode::from(worst)
}

/// Resolve one file and show its diagnostics; `Err((code, errors))` when it cannot go on.
fn resolve_one(
    path: &std::path::Path,
    search: &SearchPath,
) -> Result<(resolve::Output, Sources), (u8, usize)> {
    let mut sources = Sources::new();
    let out = match resolve::resolve_path(&mut sources, path, search) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return Err((2, 1));
        }
    };
    let errors = out.diagnostics.iter().filter(|d| d.is_error()).count();
    render(out.diagnostics.clone(), &sources);
    if errors > 0 {
        let s = if errors == 1 { "" } else { "s" };
        eprintln!("error: {} has {errors} error{s}", path.display());
        return Err((1, errors));
    }
    Ok((out, sources))
}

/// Something on stderr while a field builds, only when a person is watching: a bar
/// over the robots when there are many, else a spinner with the elapsed time (a
/// single robot for a long time, a large frame).
fn progress(total: usize, name: &str) -> Option<indicatif::ProgressBar> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = if total >= 50 {
        let bar = indicatif::ProgressBar::new(total as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{msg:>16} [{bar:40}] {pos}/{len} robots ({eta})",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar
    } else {
        let bar = indicatif::ProgressBar::new_spinner();
        let template = if total == 0 {
            "{spinner} {msg} ({elapsed})"
        } else {
            "{spinner} {msg} ({elapsed}, {pos}/{len} robots)"
        };
        if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
            bar.set_style(style);
        }
        bar.set_length(total as u64);
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        bar
    };
    bar.set_message(name.to_string());
    Some(bar)
}

/// The progress message while samples run: "sweep: 312/1000 samples · 94 % ok".
fn sample_message(field: &str, done: usize, total: usize, ok: usize) -> String {
    format!(
        "{field}: {done}/{total} samples · {:.0} % ok",
        100.0 * ok.min(done) as f64 / done.max(1) as f64
    )
}

/// The progress line while a region's conformal map is solved.
fn map_message(field: &str, region: &str, p: sc::Progress) -> String {
    match p {
        sc::Progress::Solve {
            iteration,
            residual,
        } => format!("{field}: mapping `{region}`, iteration {iteration}, residual {residual:.1e}"),
        sc::Progress::Series { built } => {
            format!("{field}: mapping `{region}`, {built} series built")
        }
        _ => format!("{field}: mapping `{region}`, checking accuracy"),
    }
}

/// How this run draws samples (`--seed`, `--partition`).
#[derive(Clone, Copy)]
struct Run {
    seed: u64,
    partition: Option<[u64; 2]>,
}

impl Run {
    fn apply(&self, program: &mut stmc::resolve::program::Program) {
        for v in program.fields.iter_mut().flat_map(|f| &mut f.verifies) {
            v.seed = self.seed;
            v.partition = self.partition;
        }
        // A volume's samples are shared out by the same rule as a field's.
        for v in program.volumes.iter_mut().flat_map(|f| &mut f.verifies) {
            v.seed = self.seed;
            v.partition = self.partition;
        }
    }
}

/// `K/N` or cargo-nextest's `count:K/N`, with `1 <= K <= N`.
fn parse_partition(text: &str) -> Result<[u64; 2], Diagnostic> {
    let bad = |why: &str| {
        Diagnostic::error(
            stmc::diagnostic::Code::BadPartition,
            format!("`--partition {text}`: {why}"),
        )
        .help("write `--partition K/N` (or `count:K/N`) with 1 <= K <= N, e.g. `--partition 2/8` for the second of 8 jobs")
    };
    let body = text.strip_prefix("count:").unwrap_or(text);
    let Some((k, n)) = body.split_once('/') else {
        return Err(bad("not of the form K/N"));
    };
    let (Ok(k), Ok(n)) = (k.trim().parse::<u64>(), n.trim().parse::<u64>()) else {
        return Err(bad("K and N are whole numbers"));
    };
    if n == 0 || k == 0 || k > n {
        return Err(bad(&format!("part {k} of {n} does not exist")));
    }
    Ok([k, n])
}

/// What did not build: the program, the field (if it got that far), and how many errors.
struct Broken {
    path: PathBuf,
    field: Option<String>,
    errors: usize,
}

/// What [`build_all`] found besides the fields it built.
struct Summary {
    /// The worst exit status.
    worst: u8,
    broken: Vec<Broken>,
    /// Fields built whose outputs could not be written.
    unwritten: usize,
}

/// The given files without repeats (by canonical path), in order.
fn unique(files: &[PathBuf]) -> Vec<PathBuf> {
    let mut seen = std::collections::HashSet::new();
    files
        .iter()
        .filter(|p| seen.insert(std::fs::canonicalize(p).unwrap_or_else(|_| (*p).clone())))
        .cloned()
        .collect()
}

/// Two programs built into one folder must not define the same field name: their
/// files would overwrite each other. Renders an error per clash; `true` if any.
fn clashes(programs: &[(PathBuf, resolve::Output, Sources)], dir: &std::path::Path) -> bool {
    let mut first: std::collections::HashMap<&str, (usize, stmc::source::Span)> =
        std::collections::HashMap::new();
    let mut any = false;
    for (i, (path, out, sources)) in programs.iter().enumerate() {
        let names = out
            .program
            .fields
            .iter()
            .map(|f| (f.name.as_str(), f.span))
            .chain(
                out.program
                    .volumes
                    .iter()
                    .map(|v| (v.name.as_str(), v.span)),
            );
        for (name, span_here) in names {
            match first.get(name) {
                Some(&(j, span)) if j != i => {
                    let (other, _, other_sources) = &programs[j];
                    let (line, col) = other_sources.line_col(span.file, span.lo as usize);
                    let d = Diagnostic::error(
                        stmc::diagnostic::Code::OutputClash,
                        format!(
                            "field `{}` is defined by {} and by {}: both would write {}",
                            name,
                            other.display(),
                            path.display(),
                            dir.join(format!("{}.*", name)).display()
                        ),
                    )
                    .label(span_here, "defined here")
                    .help(format!(
                        "the other `{}` is at {}:{line}:{col}; rename one, or build them into different folders with -o",
                        name,
                        other.display()
                    ));
                    render(vec![d], sources);
                    any = true;
                }
                Some(_) => {}
                None => {
                    first.insert(name, (i, span_here));
                }
            }
        }
    }
    any
}

/// Resolve every file, then (if nothing clashes) build every field of each; write
/// outputs to `dir` if given (with `maps`, each region's map too). Calls `each` with
/// each built field, written or not.
fn build_all(
    files: &[PathBuf],
    dir: Option<&std::path::Path>,
    maps: bool,
    timings: bool,
    run: Run,
    // The last argument: whether the outputs were written (or none were asked for).
    mut each: impl FnMut(&std::path::Path, &stmc::resolve::program::Field, &stmc::build::Built, bool),
    mut each_volume: impl FnMut(
        &std::path::Path,
        &stmc::resolve::volume::Volume,
        &stmc::build::volume::BuiltVolume,
        bool,
    ),
) -> Summary {
    let search = SearchPath::from_env();
    let mut summary = Summary {
        worst: 0,
        broken: Vec::new(),
        unwritten: 0,
    };
    let mut programs = Vec::new();
    for path in unique(files) {
        match resolve_one(&path, &search) {
            Ok((mut out, sources)) => {
                run.apply(&mut out.program);
                programs.push((path, out, sources))
            }
            Err((code, errors)) => {
                summary.worst = summary.worst.max(code);
                summary.broken.push(Broken {
                    path,
                    field: None,
                    errors,
                });
            }
        }
    }
    if let Some(dir) = dir
        && clashes(&programs, dir)
    {
        eprintln!("error: nothing was built");
        summary.worst = 2;
        return summary;
    }
    for (path, out, sources) in &programs {
        if out.program.fields.is_empty() && out.program.volumes.is_empty() {
            eprintln!(
                "warning: {} defines no field: nothing to build",
                path.display()
            );
        }
        for field in &out.program.fields {
            let bar = progress(stmc::verify::robot_count(field), &field.name);
            let tick = || {
                if let Some(b) = &bar {
                    if b.position() == 0 {
                        b.set_message(field.name.clone());
                    }
                    b.inc(1);
                }
            };
            // Samples done and how many met their block's expectations so far.
            let samples_total = stmc::verify::sample_count(field);
            let (done, ok) = (AtomicUsize::new(0), AtomicUsize::new(0));
            let sample_tick = |passed: bool| {
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                let o = ok.fetch_add(usize::from(passed), Ordering::Relaxed) + usize::from(passed);
                if let Some(b) = &bar {
                    b.set_message(sample_message(&field.name, d, samples_total, o));
                    b.inc(1);
                }
            };
            let map_progress = |region: &str, p: sc::Progress| {
                if let Some(b) = &bar {
                    b.set_message(map_message(&field.name, region, p));
                }
            };
            // A sequence's frames are spooled where they will be written.
            let built = match (dir, run.partition) {
                (Some(dir), None) => stmc::build::build_field_beside(
                    &out.program,
                    field,
                    &tick,
                    &sample_tick,
                    &map_progress,
                    dir,
                ),
                // Only verdicts or a report: a sequence's frames are not encoded.
                _ => stmc::build::build_field_unwritten(
                    &out.program,
                    field,
                    &tick,
                    &sample_tick,
                    &map_progress,
                ),
            };
            if let Some(b) = bar {
                b.finish_and_clear();
            }
            let built = match built {
                Ok(b) => b,
                Err(errors) => {
                    let n = errors.iter().filter(|d| d.is_error()).count();
                    render(errors, sources);
                    eprintln!(
                        "error: field `{}` has {n} error{}",
                        field.name,
                        if n == 1 { "" } else { "s" }
                    );
                    summary.worst = summary.worst.max(1);
                    summary.broken.push(Broken {
                        path: path.clone(),
                        field: Some(field.name.clone()),
                        errors: n,
                    });
                    continue;
                }
            };
            render(built.warnings.clone(), sources);
            // Printed once the outputs are written: drawing them is a stage too.
            let mut output_timings = None;
            let written = match (dir, run.partition) {
                (None, _) => Ok(Vec::new()),
                (Some(dir), None) => {
                    let (written, t) = built.write_timed(field, dir, maps);
                    output_timings = Some(t);
                    written
                }
                // A share of the samples: only its partial report, for `stmc merge`.
                (Some(dir), Some([k, n])) => stmc::build::files::write_set(
                    dir,
                    &[(
                        format!("{}.report.part-{k}-of-{n}.json", field.name),
                        built.report.to_json().into_bytes(),
                    )],
                ),
            };
            if timings {
                eprintln!(
                    "{}",
                    match &output_timings {
                        Some(t) => built.timings.line_with(&field.name, t),
                        None => built.timings.line(&field.name),
                    }
                );
            }
            let wrote = written.is_ok();
            if let (Some(_), Err(e)) = (dir, written) {
                eprintln!(
                    "error: cannot write the outputs of `{}` (none of them were written): {e}",
                    field.name,
                );
                summary.worst = 2;
                summary.unwritten += 1;
            }
            each(path, field, &built, wrote);
        }
        for vol in &out.program.volumes {
            let built = match stmc::build::volume::build_volume(&out.program, vol) {
                Ok(b) => b,
                Err(errors) => {
                    let n = errors.iter().filter(|d| d.is_error()).count();
                    render(errors, sources);
                    eprintln!(
                        "error: volume `{}` has {n} error{}",
                        vol.name,
                        if n == 1 { "" } else { "s" }
                    );
                    summary.worst = summary.worst.max(1);
                    summary.broken.push(Broken {
                        path: path.clone(),
                        field: Some(vol.name.clone()),
                        errors: n,
                    });
                    continue;
                }
            };
            render(built.warnings.clone(), sources);
            let written = match (dir, run.partition) {
                (None, _) => Ok(Vec::new()),
                (Some(dir), None) => built.write(vol, dir),
                // A share of the samples: only its partial report, for `stmc merge`.
                (Some(dir), Some([k, n])) => stmc::build::files::write_set(
                    dir,
                    &[(
                        format!("{}.report.part-{k}-of-{n}.json", vol.name),
                        built.report.to_json().into_bytes(),
                    )],
                ),
            };
            let mut wrote = true;
            if let (Some(_), Err(e)) = (dir, written) {
                eprintln!(
                    "error: cannot write the outputs of `{}` (none of them were written): {e}",
                    vol.name,
                );
                summary.worst = 2;
                summary.unwritten += 1;
                wrote = false;
            }
            each_volume(path, vol, &built, wrote);
        }
    }
    summary
}

fn build(
    files: &[PathBuf],
    dir: &std::path::Path,
    maps: bool,
    timings: bool,
    run: Run,
    sensitivity: bool,
) -> ExitCode {
    if let Some(file) = file_in_the_way(dir) {
        eprintln!(
            "error: cannot write into {}: {} is a file, not a folder (nothing was built)",
            dir.display(),
            file.display()
        );
        return ExitCode::from(2);
    }
    let failed = std::cell::Cell::new(0usize);
    let unwritten = std::cell::Cell::new(false);
    // `--sensitivity`: the table on stdout, `NAME.sensitivity.json` beside the outputs.
    let sensitivity_out = |name: &str, s: stmc::verify::sensitivity::Sensitivity| {
        print!("{}", s.table());
        let file = format!("{name}.sensitivity.json");
        if let Err(e) = stmc::build::files::write_set(dir, &[(file, s.to_json().into_bytes())]) {
            eprintln!("error: cannot write the sensitivity of `{name}`: {e}");
            unwritten.set(true);
        }
    };
    let volume_line = |_: &std::path::Path,
                       vol: &stmc::resolve::volume::Volume,
                       built: &stmc::build::volume::BuiltVolume,
                       wrote: bool| {
        if sensitivity {
            sensitivity_out(&vol.name, built.sensitivity(vol));
        }
        let r = &built.report;
        let held = r.expectations.iter().filter(|e| e.passed).count();
        failed.set(failed.get() + r.expectations.len() - held);
        let robots: usize = r.blocks.iter().map(|b| b.robots.len()).sum();
        println!(
            "{}: {} x {} x {} voxels, intensity {}..{}; {robots} robots, {held}/{} expectations hold -> {}",
            vol.name,
            vol.size_vox[0],
            vol.size_vox[1],
            vol.size_vox[2],
            stmc::units::show(r.intensity.min),
            stmc::units::show(r.intensity.max),
            r.expectations.len(),
            written_to(wrote, &dir.join(format!("{}.z", vol.name)))
        );
    };
    let summary = build_all(
        files,
        Some(dir),
        maps,
        timings,
        run,
        |_, field, built, wrote| {
            // The analysis reruns samples on one static image: a field in time
            // would be judged on its first frame alone, so it is not analysed.
            let sampled = field.verifies.iter().any(|v| v.samples.is_some());
            if sensitivity && built.sequence.is_some() && sampled {
                eprintln!(
                    "warning: --sensitivity does not analyse fields that vary in time yet: `{}` skipped (no {}.sensitivity.json)",
                    field.name, field.name
                );
            } else if sensitivity {
                let s = stmc::verify::sensitivity::analyse(
                    field,
                    &built.model,
                    &built.images.gray8,
                    &built.images.calibration,
                );
                sensitivity_out(&field.name, s);
            }
            let s = &built.images.stats;
            let v = &built.verification;
            let held = v.expectations.iter().filter(|e| e.passed).count();
            failed.set(failed.get() + v.expectations.len() - held);
            // A field in time writes frames, not one image.
            let (frames, out) = match &built.sequence {
                Some(seq) => (
                    format!(", {} frames", seq.specs.len()),
                    dir.join(format!("{}.frames", field.name)),
                ),
                None => (String::new(), dir.join(format!("{}.png", field.name))),
            };
            println!(
                "{}: {} x {} px{frames}, intensity {}..{}, {} gray levels, {} clipped; {} robots, {held}/{} expectations hold -> {}",
                field.name,
                field.width_px,
                field.height_px,
                stmc::units::show(s.min),
                stmc::units::show(s.max),
                s.gray_levels_used,
                stmc::units::percent(s.clipped_fraction),
                v.robots.len(),
                v.expectations.len(),
                written_to(wrote, &out)
            );
        },
        volume_line,
    );
    let failed = failed.get();
    if failed > 0 {
        eprintln!(
            "warning: {failed} expectation{} failed (`build` still exits 0 for them; `stmc test` exits 1: use it in CI)",
            if failed == 1 { "" } else { "s" }
        );
    }
    ExitCode::from(if unwritten.get() { 2 } else { summary.worst })
}

/// Where a summary line says the outputs went: nowhere when writing them failed
/// (the error above says why).
fn written_to(wrote: bool, out: &std::path::Path) -> String {
    if wrote {
        out.display().to_string()
    } else {
        "nothing written".to_string()
    }
}

/// The nearest existing ancestor of `dir` (itself included) when it is not a
/// folder: outputs could not be written there, so say so before building.
fn file_in_the_way(dir: &std::path::Path) -> Option<PathBuf> {
    let existing = dir.ancestors().find(|p| p.exists())?;
    (!existing.is_dir()).then(|| existing.to_path_buf())
}

/// `.stm` files under the given paths (folders are searched recursively, without
/// following symlinked folders, so a link to a parent cannot loop), each once, sorted
/// within each folder given.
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
            // `DirEntry::file_type` does not follow symlinks: a linked folder is skipped.
            let Ok(kind) = e.file_type() else { continue };
            if kind.is_dir() {
                if !hidden {
                    walk(&p, out);
                }
            } else if p.extension().is_some_and(|x| x == "stm") && p.is_file() {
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
    unique(&out)
}

fn test(paths: &[PathBuf], dir: Option<&std::path::Path>, timings: bool, run: Run) -> ExitCode {
    let files = programs(paths);
    let (passed, failed) = (std::cell::Cell::new(0usize), std::cell::Cell::new(0usize));
    // One line per judged expectation, for fields and volumes alike.
    let line = |path: &std::path::Path, name: &str, e: &stmc::verify::ExpectResult| {
        let mark = if e.passed { "PASS" } else { "FAIL" };
        println!(
            "{mark} {}: {name}: {} ({})",
            path.display(),
            e.text,
            e.detail
        );
        let c = if e.passed { &passed } else { &failed };
        c.set(c.get() + 1);
    };
    // Under `--partition`, only a share of the samples: the verdicts are `stmc merge`'s.
    let part_or_whole = |path: &std::path::Path, name: &str, e: &stmc::verify::ExpectResult| {
        let Some([k, n]) = run.partition else {
            return line(path, name, e);
        };
        let mark = if e.passed { "pass" } else { "fail" };
        println!(
            "PART {k}/{n} {mark} {}: {name}: {} ({})",
            path.display(),
            e.text,
            e.detail
        );
    };
    let summary = build_all(
        &files,
        dir,
        false,
        timings,
        run,
        |path, field, built, _| {
            for e in &built.verification.expectations {
                part_or_whole(path, &field.name, e);
            }
        },
        |path, vol, built, _| {
            for e in &built.report.expectations {
                part_or_whole(path, &vol.name, e);
            }
        },
    );
    let (passed, mut failed) = (passed.get(), failed.get());
    // A program or field that does not build is a failure too.
    for b in &summary.broken {
        let s = if b.errors == 1 { "" } else { "s" };
        match &b.field {
            Some(f) => println!(
                "FAIL {}: {f}: did not build ({} error{s})",
                b.path.display(),
                b.errors
            ),
            None => println!(
                "FAIL {}: did not build ({} error{s})",
                b.path.display(),
                b.errors
            ),
        }
    }
    failed += summary.broken.len();
    if let Some([k, n]) = run.partition {
        println!(
            "part {k}/{n} written; {failed} failed to build (merge the {n} parts with `stmc merge` for the verdicts)"
        );
    } else {
        println!("{passed} passed, {failed} failed");
    }
    if summary.unwritten > 0 {
        eprintln!(
            "error: the outputs of {} field{} could not be written",
            summary.unwritten,
            if summary.unwritten == 1 { "" } else { "s" }
        );
    }
    if files.is_empty() {
        eprintln!("error: no .stm programs found");
        return ExitCode::from(2);
    }
    ExitCode::from(if summary.worst == 2 {
        2
    } else {
        u8::from(failed > 0)
    })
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
            Err((code, _)) => {
                worst = worst.max(code);
                continue;
            }
        };
        let mut clean = true;
        for field in &out.program.fields {
            // Solving a large region's map can take a while: say so on a terminal.
            let bar = (!field.regions.is_empty())
                .then(|| progress(0, &field.name))
                .flatten();
            let map_progress = |region: &str, p: sc::Progress| {
                if let Some(b) = &bar {
                    b.set_message(map_message(&field.name, region, p));
                }
            };
            let diags = stmc::build::check_field_observed(&out.program, field, &map_progress);
            if let Some(b) = bar {
                b.finish_and_clear();
            }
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
        for vol in &out.program.volumes {
            let diags = stmc::build::volume::check_volume(&out.program, vol);
            let n = diags.iter().filter(|d| d.is_error()).count();
            render(diags, &sources);
            if n > 0 {
                eprintln!(
                    "error: volume `{}` has {n} error{}",
                    vol.name,
                    if n == 1 { "" } else { "s" }
                );
                worst = worst.max(1);
                clean = false;
            }
        }
        if verbose && clean {
            let n = out.program.fields.len() + out.program.volumes.len();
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
