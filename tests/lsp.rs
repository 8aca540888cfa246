//! `stmc lsp` over stdio, as an editor drives it: initialize (the position
//! encoding negotiated), open a document with an error, change it twice, close it,
//! shut down.

use std::io::{BufRead, BufReader, Read, Write};
use std::process::{ChildStdin, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;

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
        "jsonrpc": "2.0", "id": 7, "method": "textDocument/hover",
        "params": { "textDocument": { "uri": URI }, "position": { "line": 0, "character": 0 } }
    }));
    let r = s.next_where(|m| m["id"] == 7);
    assert_eq!(r["error"]["code"], -32601, "{r}");
    s.shutdown();
}
