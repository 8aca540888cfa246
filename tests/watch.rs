//! `stmc watch`: the rebuild loop, the preview server's answers, and the page in a
//! real browser (headless Chromium; see tests/README.md for when it may be skipped).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

mod common;
use common::ChildGuard;

/// Generous: two loaded cores, a debug build.
const TIMEOUT: Duration = Duration::from_secs(180);

/// common::SMALL with a second expectation, which fails (the lens turns by -90 deg).
fn changed() -> String {
    common::SMALL.replace(
        "    expect all turned -90 deg within 2 deg\n",
        "    expect all turned -90 deg within 2 deg\n    expect all turned 90 deg within 2 deg\n",
    )
}

const BROKEN: &str = "use lenses

field small {
  frame 200 x 200 px
  lens bend: turn 90 deg in lens at (0, 0) radius
}
";

fn scratch(name: &str) -> PathBuf {
    common::scratch(&format!("watch-{name}"))
}

/// Save as editors do: a new file renamed over the old one.
fn save(path: &Path, text: &str) {
    let tmp = path.with_extension("stm.swp");
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

/// `stmc watch` running, its stderr collected line by line.
struct Watch {
    _child: ChildGuard,
    lines: Arc<Mutex<Vec<String>>>,
}

impl Watch {
    fn start(dir: &Path, args: &[&str]) -> Watch {
        let mut child = ChildGuard::spawn(
            common::stmc_command()
                .current_dir(dir)
                .arg("watch")
                .args(args)
                .stdout(Stdio::null())
                .stderr(Stdio::piped()),
        );
        let err = child.stderr.take().unwrap();
        let lines = Arc::new(Mutex::new(Vec::new()));
        let sink = lines.clone();
        std::thread::spawn(move || {
            for l in BufReader::new(err).lines().map_while(Result::ok) {
                sink.lock().unwrap().push(l);
            }
        });
        Watch {
            _child: child,
            lines,
        }
    }

    fn stderr(&self) -> String {
        self.lines.lock().unwrap().join("\n")
    }

    /// Wait until `n` lines satisfy `pred`; the last of them.
    fn wait_for(&self, n: usize, pred: impl Fn(&str) -> bool) -> String {
        let start = Instant::now();
        loop {
            let found: Vec<String> = self
                .lines
                .lock()
                .unwrap()
                .iter()
                .filter(|l| pred(l))
                .cloned()
                .collect();
            if found.len() >= n {
                return found[n - 1].clone();
            }
            assert!(
                start.elapsed() < TIMEOUT,
                "timed out waiting; stderr so far:\n{}",
                self.stderr()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Wait for the `n`th finished build (good or failed): its status line.
    fn build(&self, n: usize) -> String {
        self.wait_for(n, |l| {
            l.starts_with("rebuilt in ") || l.starts_with("build failed")
        })
    }

    /// The preview's port, from `preview: http://127.0.0.1:PORT/`.
    fn port(&self) -> u16 {
        let line = self.wait_for(1, |l| l.starts_with("preview: http://"));
        let rest = line
            .strip_prefix("preview: http://127.0.0.1:")
            .unwrap_or_else(|| panic!("the preview must listen on 127.0.0.1 only: {line}"));
        rest.trim_end_matches('/').parse().unwrap()
    }
}

fn outputs(out: &Path) -> Vec<Vec<u8>> {
    ["png", "16.png", "report.json", "report.md", "paths.png"]
        .iter()
        .map(|x| std::fs::read(out.join(format!("small.{x}"))).unwrap())
        .collect()
}

#[test]
fn rebuilds_on_save_and_keeps_the_last_good_outputs_when_a_build_fails() {
    let dir = scratch("loop");
    let prog = dir.join("small.stm");
    std::fs::write(&prog, common::SMALL).unwrap();
    let w = Watch::start(&dir, &["-o", "out", "small.stm"]);
    let out = dir.join("out");
    assert!(
        w.build(1).contains(": 1 passed, 0 failed"),
        "{}",
        w.stderr()
    );
    let first = outputs(&out);
    let report = String::from_utf8(first[2].clone()).unwrap();
    assert!(!report.contains("turned 90 deg"), "{report}");

    // A new expectation: the new report has it, and it fails.
    save(&prog, &changed());
    let line = w.build(2);
    assert!(line.contains(": 1 passed, 1 failed"), "{}", w.stderr());
    let second = outputs(&out);
    let report = String::from_utf8(second[2].clone()).unwrap();
    assert!(report.contains("turned 90 deg within 2 deg"), "{report}");
    assert_ne!(first[2], second[2]);

    // Broken: the diagnostics are printed as `stmc build` prints them, and the
    // outputs are still those of the last good build, with nothing left half-written.
    let before = w.stderr().len();
    save(&prog, BROKEN);
    let line = w.build(3);
    assert!(line.starts_with("build failed"), "{}", w.stderr());
    let after = &w.stderr()[before..];
    assert!(after.contains("╭─[small.stm:"), "{after}");
    assert!(after.contains("error: small.stm has"), "{after}");
    assert_eq!(outputs(&out), second, "the last good outputs must survive");
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 5, "{names:?}");

    // Fixed again: back to the first program's report.
    save(&prog, common::SMALL);
    assert!(
        w.build(4).contains(": 1 passed, 0 failed"),
        "{}",
        w.stderr()
    );
    assert_eq!(outputs(&out)[2], first[2]);
    drop(w);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_missing_program_is_refused_at_once() {
    let dir = scratch("missing");
    for target in ["nowhere.stm", "."] {
        let out = common::stmc_command()
            .current_dir(&dir)
            .args(["watch", target])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{target}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("error: cannot watch {target}")),
            "{err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A `use`d module in another folder is watched too.
#[test]
fn a_used_module_in_another_folder_triggers_a_rebuild() {
    let dir = scratch("module");
    std::fs::create_dir_all(dir.join("lib")).unwrap();
    std::fs::write(dir.join("lib/sizes.stm"), "let size = 0.5 mm\n").unwrap();
    let prog = dir.join("small.stm");
    std::fs::write(
        &prog,
        common::SMALL
            .replace("use lenses\n", "use lenses\nuse \"lib/sizes.stm\"\n")
            .replace("radius 0.5 mm", "radius size"),
    )
    .unwrap();
    let w = Watch::start(&dir, &["-o", "out", "small.stm"]);
    assert!(
        w.build(1).contains(": 1 passed, 0 failed"),
        "{}",
        w.stderr()
    );
    // A lens too small to meet the robot: the -90 deg expectation now fails.
    save(&dir.join("lib/sizes.stm"), "let size = 0.1 mm\n");
    assert!(
        w.build(2).contains(": 0 passed, 1 failed"),
        "{}",
        w.stderr()
    );
    drop(w);
    std::fs::remove_dir_all(&dir).ok();
}

/// One raw HTTP/1.1 request: status code, content type, body.
fn get(port: u16, method: &str, target: &str) -> (u16, String, Vec<u8>) {
    get_as(&format!("127.0.0.1:{port}"), port, method, target)
}

/// [`get`] with the given `Host` header.
fn get_as(host: &str, port: u16, method: &str, target: &str) -> (u16, String, Vec<u8>) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    write!(
        s,
        "{method} {target} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut all = Vec::new();
    s.read_to_end(&mut all).unwrap();
    let split = all
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a complete head");
    let head = String::from_utf8(all[..split].to_vec()).unwrap();
    let body = all[split + 4..].to_vec();
    let code = head.split_whitespace().nth(1).unwrap().parse().unwrap();
    let ty = head
        .lines()
        .find_map(|l| l.strip_prefix("Content-Type: "))
        .unwrap_or("")
        .to_string();
    let len: usize = head
        .lines()
        .find_map(|l| l.strip_prefix("Content-Length: "))
        .unwrap()
        .parse()
        .unwrap();
    if method != "HEAD" {
        assert_eq!(len, body.len(), "{head}");
    }
    (code, ty, body)
}

#[test]
fn the_preview_server_answers_the_page_status_and_outputs_and_nothing_else() {
    let dir = scratch("serve");
    std::fs::write(dir.join("small.stm"), common::SMALL).unwrap();
    std::fs::write(dir.join("secret.png"), b"not an output").unwrap();
    let w = Watch::start(&dir, &["--serve=0", "-o", "out", "small.stm"]);
    let port = w.port();
    w.build(1);
    let out = dir.join("out");

    let (code, ty, page) = get(port, "GET", "/");
    assert_eq!((code, ty.as_str()), (200, "text/html; charset=utf-8"));
    let page = String::from_utf8(page).unwrap();
    assert!(page.contains("<script>") && page.contains("/status?after="));
    // No outside assets: nothing is fetched from anywhere but this server.
    for outside in ["http://", "https://", "src=\"//", "@import"] {
        assert!(!page.contains(outside), "{outside}");
    }

    let (code, ty, status) = get(port, "GET", "/status");
    assert_eq!((code, ty.as_str()), (200, "application/json"));
    let status: serde_json::Value = serde_json::from_slice(&status).unwrap();
    assert_eq!(status["version"], 1);
    assert_eq!(status["ok"], true);
    assert_eq!(status["fields"], serde_json::json!(["small"]));
    assert!(
        status["message"]
            .as_str()
            .unwrap()
            .ends_with(": 1 passed, 0 failed")
    );
    // Nothing new after version 1: a long poll answers, unchanged, after its wait.
    let clock = Instant::now();
    let (code, _, again) = get(port, "GET", "/status?after=1");
    assert_eq!(code, 200);
    assert!(clock.elapsed() >= Duration::from_millis(900));
    let again: serde_json::Value = serde_json::from_slice(&again).unwrap();
    assert_eq!(again["version"], 1);

    for (name, ty) in [
        ("small.png", "image/png"),
        ("small.paths.png", "image/png"),
        ("small.16.png", "image/png"),
        ("small.report.json", "application/json"),
    ] {
        let (code, got, body) = get(port, "GET", &format!("/out/{name}"));
        assert_eq!((code, got.as_str()), (200, ty), "{name}");
        assert_eq!(body, std::fs::read(out.join(name)).unwrap(), "{name}");
    }
    let (code, _, body) = get(port, "HEAD", "/out/small.png");
    assert_eq!(code, 200);
    assert!(body.is_empty());

    for target in [
        "/nothing",
        "/out/",
        "/out/missing.png",
        "/out/../secret.png",
        "/out/..%2fsecret.png",
        "/out/%2e%2e/secret.png",
        "/out/../small.stm",
        "/out/small.stm",
        "/out/.stmc-tmp-1",
        "/../secret.png",
        "/secret.png",
    ] {
        let (code, ty, _) = get(port, "GET", target);
        assert_eq!(
            (code, ty.as_str()),
            (404, "text/plain; charset=utf-8"),
            "{target}"
        );
    }
    assert_eq!(get(port, "POST", "/").0, 405);
    // Another site's name rebound to this machine gets nothing.
    assert_eq!(
        get_as(&format!("localhost:{port}"), port, "GET", "/").0,
        200
    );
    for host in [
        "evil.example".to_string(),
        format!("evil.example:{port}"),
        "127.0.0.1:1".into(),
    ] {
        assert_eq!(
            get_as(&host, port, "GET", "/out/small.png").0,
            403,
            "{host}"
        );
    }
    assert_eq!(get(port, "DELETE", "/out/small.png").0, 405);
    assert!(out.join("small.png").exists());
    drop(w);
    std::fs::remove_dir_all(&dir).ok();
}

/// Debian's headless Chromium, if installed.
fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    for name in ["chromium-headless-shell", "chromium"] {
        for dir in std::env::split_paths(&path) {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Load the page with its scripts run for `budget_ms` of virtual time (which stands
/// still while a request is pending, so the page's long polls take real time);
/// the DOM afterwards.
fn dump_dom(browser: &Path, port: u16, budget_ms: u32, profile: &Path) -> ChildGuard {
    ChildGuard::spawn(
        Command::new(browser)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(format!("--virtual-time-budget={budget_ms}"))
            .arg("--dump-dom")
            .arg(format!("http://127.0.0.1:{port}/"))
            .stdout(Stdio::piped())
            .stderr(Stdio::null()),
    )
}

/// What the browser printed, once it has exited (or panic after [`TIMEOUT`]).
fn dom(mut browser: ChildGuard) -> String {
    let mut stdout = browser.0.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stdout.read_to_string(&mut s);
        let _ = tx.send(s);
    });
    rx.recv_timeout(TIMEOUT)
        .expect("the browser did not finish in time")
}

#[test]
fn the_page_in_a_real_browser_shows_the_summary_and_refreshes_after_a_rebuild() {
    let Some(browser) = chromium() else {
        let msg = "chromium-headless-shell (or chromium) is not installed: `apt-get install chromium-headless-shell`";
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("{msg}; CI must run the browser test");
        }
        eprintln!("SKIPPED the browser test: {msg}");
        return;
    };
    let dir = scratch("browser");
    let prog = dir.join("small.stm");
    std::fs::write(&prog, common::SMALL).unwrap();
    let w = Watch::start(&dir, &["--serve=0", "-o", "out", "small.stm"]);
    let port = w.port();
    w.build(1);

    // The page's script renders the report: the summary is not in the HTML served.
    let dom1 = dom(dump_dom(&browser, port, 1000, &dir.join("profile1")));
    assert!(
        dom1.contains("<p class=\"summary\">1 passed, 0 failed</p>"),
        "{dom1}"
    );
    assert!(dom1.contains("turned -90 deg within 2 deg"), "{dom1}");
    assert!(dom1.contains("src=\"/out/small.paths.png?v=1\""), "{dom1}");

    // Open the page, rebuild while it is open: the same page shows the new summary.
    let opened = w
        .lines
        .lock()
        .unwrap()
        .iter()
        .filter(|l| *l == "preview: page opened")
        .count();
    let second = dump_dom(&browser, port, 6000, &dir.join("profile2"));
    w.wait_for(opened + 1, |l| l == "preview: page opened");
    // Time to show build 1 (virtual time makes the page's own waits instant).
    std::thread::sleep(Duration::from_millis(3000));
    save(&prog, &changed());
    w.build(2);
    let dom2 = dom(second);
    assert!(
        dom2.contains("<p class=\"summary\">1 passed, 1 failed</p>"),
        "{dom2}"
    );
    assert!(dom2.contains("turned 90 deg within 2 deg"), "{dom2}");
    assert!(
        dom2.contains("<span id=\"shown\">1 2</span>"),
        "the page refreshed itself: {dom2}"
    );

    // A failed build: the page says so and still shows the last good outputs.
    save(&prog, BROKEN);
    assert!(w.build(3).starts_with("build failed"));
    let dom3 = dom(dump_dom(&browser, port, 1000, &dir.join("profile3")));
    assert!(
        dom3.contains("<p id=\"state\" class=\"failed\">build failed"),
        "{dom3}"
    );
    assert!(
        dom3.contains("<p class=\"summary\">1 passed, 1 failed</p>"),
        "{dom3}"
    );
    drop(w);
    std::fs::remove_dir_all(&dir).ok();
}

/// The files watched for a program: itself, its `use`d files, and the projector's
/// response table and flat field (not the bundled library).
#[test]
fn the_inputs_of_a_program_include_its_modules_and_calibration_files() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let prog = root.join("calibrated.stm");
    let mut sources = stmc::source::Sources::new();
    let out =
        stmc::resolve::resolve_path(&mut sources, &prog, &stmc::resolve::SearchPath::default())
            .unwrap();
    assert!(!out.has_errors());
    let got: Vec<PathBuf> = stmc::watch::inputs::inputs(&sources, &out.program)
        .iter()
        .map(|p| std::fs::canonicalize(p).unwrap())
        .collect();
    let want: Vec<PathBuf> = [
        "calibrated.stm",
        "calibration/gamma22.csv",
        "calibration/flat.png",
    ]
    .iter()
    .map(|p| std::fs::canonicalize(root.join(p)).unwrap())
    .collect();
    assert_eq!(got, want);
}

/// Saving the flat field rebuilds: the calibration files are watched.
#[test]
fn a_changed_calibration_file_triggers_a_rebuild() {
    let dir = scratch("calibration");
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    std::fs::create_dir_all(dir.join("cal")).unwrap();
    std::fs::copy(
        examples.join("calibration/gamma22.csv"),
        dir.join("cal/lut.csv"),
    )
    .unwrap();
    std::fs::write(
        dir.join("small.stm"),
        common::SMALL.replace(
            "  background 1\n",
            "  background 1\n  projector response \"cal/lut.csv\"\n",
        ),
    )
    .unwrap();
    let w = Watch::start(&dir, &["-o", "out", "small.stm"]);
    assert!(w.build(1).starts_with("rebuilt in "), "{}", w.stderr());
    // A table that is not monotone: the rebuild fails on it.
    save(&dir.join("cal/lut.csv"), "gray,light\n0,1\n255,0\n");
    assert!(w.build(2).starts_with("build failed"), "{}", w.stderr());
    assert!(w.stderr().contains("lut.csv"), "{}", w.stderr());
    drop(w);
    std::fs::remove_dir_all(&dir).ok();
}

/// A volume's expectations count in the status line as a field's do.
#[test]
fn a_volume_counts_in_the_status_line() {
    let dir = scratch("volume");
    let prog = dir.join("small3d.stm");
    std::fs::write(
        &prog,
        "use lenses

volume small3d {
  box 2 mm x 2 mm x 2 mm
  voxel 100 um
  robot width 20 um, speed 20 um/s
  rally at (0, 0, 0) mm

  verify {
    robot at (0.5, 0, 0) mm heading 180 deg elevation 0 deg for 1000 s
    expect all arrive within 50 um
    expect none arrive within 50 um
  }
}
",
    )
    .unwrap();
    let w = Watch::start(&dir, &["-o", "out", "small3d.stm"]);
    assert!(
        w.build(1).contains(": 1 passed, 1 failed"),
        "{}",
        w.stderr()
    );
    assert!(dir.join("out/small3d.report.json").exists());
    drop(w);
    std::fs::remove_dir_all(&dir).ok();
}
