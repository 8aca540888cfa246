//! `stmc lsp` over stdio, as an editor drives it: initialize (the position
//! encoding negotiated), open a document with an error, change it twice, close it,
//! shut down.

use std::io::{BufRead, BufReader, Read, Write};
use std::process::{ChildStdin, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

mod common;
use common::ChildGuard;

struct Server {
    child: ChildGuard,
    stdin: ChildStdin,
    rx: Receiver<Value>,
}

impl Server {
    fn start() -> Server {
        let mut child = ChildGuard::spawn(
            common::stmc_command()
                .arg("lsp")
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .stderr(Stdio::inherit()),
        );
        let stdin = child.stdin.take().unwrap();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let (tx, rx) = channel();
        // Read framed messages on a thread, so a silent server fails the test, not hangs it.
        std::thread::spawn(move || {
            loop {
                let mut len = None;
                loop {
                    let mut line = String::new();
                    if out.read_line(&mut line).unwrap_or(0) == 0 {
                        return;
                    }
                    let line = line.trim_end();
                    if line.is_empty() {
                        break;
                    }
                    if let Some(v) = line.strip_prefix("Content-Length: ") {
                        len = v.parse::<usize>().ok();
                    }
                }
                let mut body = vec![0; len.expect("a Content-Length header")];
                out.read_exact(&mut body).unwrap();
                if tx.send(serde_json::from_slice(&body).unwrap()).is_err() {
                    return;
                }
            }
        });
        Server { child, stdin, rx }
    }

    fn send(&mut self, msg: Value) {
        let body = msg.to_string();
        write!(self.stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).unwrap();
        self.stdin.flush().unwrap();
    }

    fn recv(&self) -> Value {
        self.rx
            .recv_timeout(Duration::from_secs(60))
            .expect("the server answers within a minute")
    }

    /// The next message that is not a log or other notification we do not await.
    fn next_where(&self, pred: impl Fn(&Value) -> bool) -> Value {
        loop {
            let m = self.recv();
            if pred(&m) {
                return m;
            }
        }
    }

    fn initialize(&mut self, encodings: Option<&[&str]>) -> Value {
        let mut caps = json!({});
        if let Some(e) = encodings {
            caps = json!({ "general": { "positionEncodings": e } });
        }
        self.send(json!({
            "jsonrpc": "2.0", "id": 1, "method": "initialize",
            "params": { "processId": null, "rootUri": null, "capabilities": caps }
        }));
        let r = self.next_where(|m| m["id"] == 1);
        self.send(json!({ "jsonrpc": "2.0", "method": "initialized", "params": {} }));
        r
    }

    fn diagnostics(&self, uri: &str) -> Vec<Value> {
        let m = self.next_where(|m| {
            m["method"] == "textDocument/publishDiagnostics" && m["params"]["uri"] == uri
        });
        m["params"]["diagnostics"].as_array().unwrap().clone()
    }

    /// The next diagnostics published for `uri` within `wait`, with their version.
    fn published_within(&self, uri: &str, wait: Duration) -> Option<(Value, Vec<Value>)> {
        let until = Instant::now() + wait;
        loop {
            let left = until.saturating_duration_since(Instant::now());
            let m = self.rx.recv_timeout(left).ok()?;
            if m["method"] == "textDocument/publishDiagnostics" && m["params"]["uri"] == uri {
                let d = m["params"]["diagnostics"].as_array().unwrap().clone();
                return Some((m["params"]["version"].clone(), d));
            }
        }
    }

    fn open(&mut self, uri: &str, text: &str) {
        self.send(json!({
            "jsonrpc": "2.0", "method": "textDocument/didOpen",
            "params": { "textDocument": { "uri": uri, "languageId": "stm", "version": 1, "text": text } }
        }));
    }

    fn change(&mut self, uri: &str, version: u32, text: &str) {
        self.send(json!({
            "jsonrpc": "2.0", "method": "textDocument/didChange",
            "params": {
                "textDocument": { "uri": uri, "version": version },
                "contentChanges": [ { "text": text } ]
            }
        }));
    }

    /// A request's result.
    fn request(&mut self, id: u32, method: &str, params: Value) -> Value {
        self.send(json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params }));
        let r = self.next_where(|m| m["id"] == id);
        assert!(r.get("error").is_none(), "{r}");
        r["result"].clone()
    }

    fn shutdown(mut self) {
        self.send(json!({ "jsonrpc": "2.0", "id": 2, "method": "shutdown", "params": null }));
        let r = self.next_where(|m| m["id"] == 2);
        assert!(r.get("error").is_none(), "{r}");
        self.send(json!({ "jsonrpc": "2.0", "method": "exit", "params": null }));
        let status = self.child.wait().unwrap();
        assert!(status.success(), "{status}");
    }
}

const URI: &str = "file:///tmp/stmc%20lsp/design.stm";

/// A program whose line 5 ends after `radius`, with a two-byte `µ` before it.
fn broken() -> (String, usize) {
    let line = "  lens a: turn 90 deg in lens at (0 µm, 0) radius";
    let text = format!(
        "# design\nuse lenses\nfield f {{\n  frame 100 x 100 px\n  pixel 5 um\n{line}\n}}\n"
    );
    (text, line.len())
}

#[test]
fn diagnostics_follow_the_document_in_utf8_positions() {
    let mut s = Server::start();
    let init = s.initialize(Some(&["utf-16", "utf-8"]));
    assert_eq!(
        init["result"]["capabilities"]["positionEncoding"], "utf-8",
        "{init}"
    );
    let (text, end) = broken();
    s.send(json!({
        "jsonrpc": "2.0", "method": "textDocument/didOpen",
        "params": { "textDocument": { "uri": URI, "languageId": "stm", "version": 1, "text": text } }
    }));
    let d = s.diagnostics(URI);
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0]["code"], "stm::syntax");
    assert_eq!(d[0]["severity"], 1);
    assert!(
        d[0]["message"]
            .as_str()
            .unwrap()
            .contains("`radius` needs a length"),
        "{d:?}"
    );
    assert_eq!(
        d[0]["range"]["start"],
        json!({ "line": 5, "character": end })
    );

    let change = |s: &mut Server, version: u32, text: &str| {
        s.send(json!({
            "jsonrpc": "2.0", "method": "textDocument/didChange",
            "params": {
                "textDocument": { "uri": URI, "version": version },
                "contentChanges": [ { "text": text } ]
            }
        }));
    };
    let typo = text
        .replace("turn", "trun")
        .replace("radius", "radius 100 um");
    change(&mut s, 2, &typo);
    let d = s.diagnostics(URI);
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0]["code"], "stm::unknown-name::behaviour");
    assert!(
        d[0]["message"]
            .as_str()
            .unwrap()
            .contains("did you mean `turn`?"),
        "{d:?}"
    );
    assert_eq!(
        d[0]["range"],
        json!({ "start": { "line": 5, "character": 10 }, "end": { "line": 5, "character": 14 } })
    );

    change(&mut s, 3, &text.replace("radius", "radius 100 um"));
    assert_eq!(s.diagnostics(URI), Vec::<Value>::new());

    s.send(json!({
        "jsonrpc": "2.0", "method": "textDocument/didClose",
        "params": { "textDocument": { "uri": URI } }
    }));
    assert_eq!(s.diagnostics(URI), Vec::<Value>::new());
    s.shutdown();
}

#[test]
fn without_utf8_positions_are_utf16() {
    let mut s = Server::start();
    let init = s.initialize(None);
    assert_eq!(
        init["result"]["capabilities"]["positionEncoding"], "utf-16",
        "{init}"
    );
    let (text, end) = broken();
    s.send(json!({
        "jsonrpc": "2.0", "method": "textDocument/didOpen",
        "params": { "textDocument": { "uri": URI, "languageId": "stm", "version": 1, "text": text } }
    }));
    let d = s.diagnostics(URI);
    // `µ` is two bytes but one UTF-16 unit.
    assert_eq!(
        d[0]["range"]["start"],
        json!({ "line": 5, "character": end - 1 })
    );
    // A request the server does not offer gets an error, not silence.
    s.send(json!({
        "jsonrpc": "2.0", "id": 7, "method": "textDocument/rename",
        "params": { "textDocument": { "uri": URI }, "position": { "line": 0, "character": 0 } }
    }));
    let r = s.next_where(|m| m["id"] == 7);
    assert_eq!(r["error"]["code"], -32601, "{r}");
    s.shutdown();
}

#[test]
fn changes_faster_than_150_ms_are_checked_once_for_the_latest_text() {
    let mut s = Server::start();
    s.initialize(Some(&["utf-8"]));
    let (text, _) = broken();
    s.open(URI, &text);
    let (v, d) = s.published_within(URI, Duration::from_secs(60)).unwrap();
    assert_eq!((v, d.len()), (json!(1), 1));
    // Keystrokes: four broken texts, each with its own error, then a good one.
    let good = text.replace("radius", "radius 100 um");
    for (i, typo) in ["trun", "tur", "tu", "t"].iter().enumerate() {
        s.change(URI, 2 + i as u32, &good.replace("turn", typo));
    }
    s.change(URI, 6, &good);
    let sent = Instant::now();
    let (v, d) = s.published_within(URI, Duration::from_secs(60)).unwrap();
    // Only the latest text is checked, after the changes paused.
    assert_eq!(v, json!(6), "{d:?}");
    assert_eq!(d, Vec::<Value>::new());
    assert!(
        sent.elapsed() >= Duration::from_millis(150),
        "{:?}",
        sent.elapsed()
    );
    assert_eq!(s.published_within(URI, Duration::from_millis(600)), None);
    // A change after the pause is checked on its own.
    s.change(URI, 7, &text);
    let (v, d) = s.published_within(URI, Duration::from_secs(60)).unwrap();
    assert_eq!((v, d.len()), (json!(7), 1), "{d:?}");
    s.shutdown();
}

#[test]
fn hover_and_completion_know_the_library() {
    let mut s = Server::start();
    s.initialize(Some(&["utf-8"]));
    let text = "use lenses\nmetric bowl(A: number) = index 1 + A * r^2\nfield f {\n  frame 100 x 100 px\n  pixel 5 um\n  rally at (0, 0)\n}\n";
    s.open(URI, text);
    s.published_within(URI, Duration::from_secs(60)).unwrap();
    let hover = |s: &mut Server, id: u32, line: u32, character: u32| {
        s.request(
            id,
            "textDocument/hover",
            json!({ "textDocument": { "uri": URI }, "position": { "line": line, "character": character } }),
        )
    };
    // `rally` (line 5): the library's behaviour, its line and its metric's comment.
    let h = hover(&mut s, 10, 5, 4);
    let value = h["contents"]["value"].as_str().unwrap_or_default();
    assert!(value.contains("behaviour rally = proportional"), "{h}");
    assert!(value.contains("lenses"), "{h}");
    // `A` in the document's own metric: a parameter.
    let h = hover(&mut s, 11, 1, 12);
    assert_eq!(
        h["contents"]["value"],
        "parameter `A`: number, of metric `bowl`"
    );
    // `bowl`: the declaration.
    let h = hover(&mut s, 12, 1, 8);
    assert!(
        h["contents"]["value"]
            .as_str()
            .unwrap()
            .starts_with("```stm\nmetric bowl(A: number)"),
        "{h}"
    );
    // Nothing to say on a number.
    assert_eq!(hover(&mut s, 13, 3, 9), Value::Null);
    let c = s.request(
        14,
        "textDocument/completion",
        json!({ "textDocument": { "uri": URI }, "position": { "line": 5, "character": 2 } }),
    );
    let labels: Vec<&str> = c["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["label"].as_str().unwrap())
        .collect();
    for want in ["verify", "expect", "robot", "bowl", "grin", "rally", "turn"] {
        assert!(labels.contains(&want), "{want} not in {labels:?}");
    }
    s.shutdown();
}

/// The server reports what `stmc check` does: a volume's rim and box checks, and a
/// field's check-stage warnings, not only the resolver's diagnostics.
#[test]
fn volumes_are_placed_and_checked_and_field_warnings_shown() {
    let mut s = Server::start();
    s.initialize(Some(&["utf-8"]));
    let volume = "use lenses\nmetric bump = index 1.5 within r < 1\nvolume v {\n  box 4 mm x 4 mm x 4 mm\n  voxel 100 um\n  lens a: bump() at (0, 0, 0) mm radius 0.5 mm\n  verify {\n    robot at (5, 0, 0) mm heading 180 deg for 10 s\n    expect all arrive within 20 um of (1, 0, 0) mm\n  }\n}\n";
    s.send(json!({
        "jsonrpc": "2.0", "method": "textDocument/didOpen",
        "params": { "textDocument": { "uri": URI, "languageId": "stm", "version": 1, "text": volume } }
    }));
    let d = s.diagnostics(URI);
    let codes: Vec<&str> = d.iter().filter_map(|x| x["code"].as_str()).collect();
    assert_eq!(
        codes,
        ["stm::adjacency::background", "stm::outside-frame::start"],
        "{d:?}"
    );
    assert!(d.iter().all(|x| x["severity"] == 1), "{d:?}");

    let field = "use lenses\nfield f {\n  frame 200 x 200 px\n  pixel 5 um\n  lens a: turn 90 deg in lens at (0.4 mm, 0) radius 0.2 mm\n}\n";
    s.send(json!({
        "jsonrpc": "2.0", "method": "textDocument/didChange",
        "params": {
            "textDocument": { "uri": URI, "version": 2 },
            "contentChanges": [ { "text": field } ]
        }
    }));
    let d = s.diagnostics(URI);
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0]["code"], "stm::outside-frame::partly");
    assert_eq!(d[0]["severity"], 2, "a warning: {d:?}");
    assert_eq!(d[0]["range"]["start"]["line"], 4, "{d:?}");
    s.shutdown();
}
