//! `stmc lsp`: a small language server over stdio. It publishes what `stmc check`
//! finds (syntax, names, units, then each field placed and checked) for every open
//! document, on open and, debounced, after changes (full text sync), and clears them
//! on close; it answers hover (what a name is) and completion (keywords and names).
//! Positions are UTF-8 bytes when the client offers that, else UTF-16 units.

mod complete;
mod debounce;
mod decls;
mod hover;
pub mod position;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use lsp_server::{Connection, Message, Notification, Request, Response};
use serde_json::{Value, json};

use crate::diagnostic::{Diagnostic, Severity};
use crate::resolve::{self, SearchPath};
use crate::source::{FileId, Sources};
use debounce::Pending;
use position::{Encoding, position};

/// Serve one client on stdin/stdout until it says `exit`.
pub fn serve_stdio() -> Result<(), String> {
    let (connection, io) = Connection::stdio();
    serve(&connection)?;
    drop(connection);
    io.join().map_err(|e| e.to_string())
}

/// An open document: its latest text and the client's version of it.
struct Doc {
    text: String,
    version: Option<i64>,
}

/// The server loop on any connection.
pub fn serve(connection: &Connection) -> Result<(), String> {
    let (id, params) = connection.initialize_start().map_err(|e| e.to_string())?;
    let offered: Vec<&str> = params
        .pointer("/capabilities/general/positionEncodings")
        .and_then(Value::as_array)
        .map(|v| v.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    let enc = Encoding::negotiate(&offered);
    let result = json!({
        "capabilities": {
            "positionEncoding": enc.name(),
            // 1: the client sends the whole text on every change.
            "textDocumentSync": { "openClose": true, "change": 1 },
            "hoverProvider": true,
            "completionProvider": {}
        },
        "serverInfo": { "name": "stmc", "version": env!("CARGO_PKG_VERSION") }
    });
    connection
        .initialize_finish(id, result)
        .map_err(|e| e.to_string())?;
    let search = SearchPath::from_env();
    let mut docs: HashMap<String, Doc> = HashMap::new();
    let mut pending = Pending::default();
    loop {
        // Wait for a message, or until the next changed document is due for a check.
        let msg = match pending.next_due() {
            None => match connection.receiver.recv() {
                Ok(m) => Some(m),
                Err(_) => return Ok(()),
            },
            Some(due) => {
                let wait = due.saturating_duration_since(Instant::now());
                match connection.receiver.recv_timeout(wait) {
                    Ok(m) => Some(m),
                    Err(e) if e.is_timeout() => None,
                    Err(_) => return Ok(()),
                }
            }
        };
        match msg {
            None => {}
            Some(Message::Request(req)) => {
                if connection
                    .handle_shutdown(&req)
                    .map_err(|e| e.to_string())?
                {
                    return Ok(());
                }
                let resp = answer(req, &docs, &search, enc);
                send(connection, Message::Response(resp))?;
            }
            Some(Message::Notification(n)) => {
                let uri = n
                    .params
                    .pointer("/textDocument/uri")
                    .and_then(Value::as_str)
                    .map(str::to_string);
                let Some(uri) = uri else { continue };
                let version = n
                    .params
                    .pointer("/textDocument/version")
                    .and_then(Value::as_i64);
                match n.method.as_str() {
                    "textDocument/didOpen" => {
                        let text = n
                            .params
                            .pointer("/textDocument/text")
                            .and_then(Value::as_str);
                        let text = text.unwrap_or_default().to_string();
                        docs.insert(uri.clone(), Doc { text, version });
                        // Opening is not typing: check at once.
                        pending.remove(&uri);
                        check(connection, &uri, &docs[&uri], &search, enc)?;
                    }
                    "textDocument/didChange" => {
                        // Full sync: the last change holds the whole text.
                        let text = n
                            .params
                            .pointer("/contentChanges")
                            .and_then(Value::as_array)
                            .and_then(|c| c.last())
                            .and_then(|c| c.get("text"))
                            .and_then(Value::as_str);
                        if let Some(t) = text {
                            docs.insert(
                                uri.clone(),
                                Doc {
                                    text: t.to_string(),
                                    version,
                                },
                            );
                            pending.changed(&uri, Instant::now());
                        }
                    }
                    "textDocument/didClose" => {
                        docs.remove(&uri);
                        pending.remove(&uri);
                        publish(connection, &uri, None, Vec::new())?;
                    }
                    _ => {}
                }
            }
            Some(Message::Response(_)) => {}
        }
        // Checked only when due, always on the latest text (also while messages keep
        // coming, so the wait above never starves).
        for uri in pending.take_due(Instant::now()) {
            if let Some(doc) = docs.get(&uri) {
                check(connection, &uri, doc, &search, enc)?;
            }
        }
    }
}

fn check(
    connection: &Connection,
    uri: &str,
    doc: &Doc,
    search: &SearchPath,
    enc: Encoding,
) -> Result<(), String> {
    let diags = diagnostics(uri, &doc.text, search, enc);
    publish(connection, uri, doc.version, diags)
}

/// The answer to a request: hover and completion; anything else is not offered,
/// and says so rather than leave the client waiting.
fn answer(
    req: Request,
    docs: &HashMap<String, Doc>,
    search: &SearchPath,
    enc: Encoding,
) -> Response {
    let doc = req
        .params
        .pointer("/textDocument/uri")
        .and_then(Value::as_str)
        .and_then(|u| Some((u, docs.get(u)?)));
    let at = |doc: &Doc| {
        let p = |k: &str| {
            req.params
                .pointer(&format!("/position/{k}"))
                .and_then(Value::as_u64)
                .unwrap_or(0) as u32
        };
        position::offset(&doc.text, p("line"), p("character"), enc)
    };
    match (req.method.as_str(), doc) {
        ("textDocument/hover", Some((uri, doc))) => {
            let decls = decls::declarations(&loaded(uri, &doc.text, search));
            let value = hover::hover(&doc.text, at(doc), &decls).map_or(
                Value::Null,
                |h| json!({ "contents": { "kind": "markdown", "value": h } }),
            );
            Response::new_ok(req.id, value)
        }
        ("textDocument/completion", Some((uri, doc))) => {
            let decls = decls::declarations(&loaded(uri, &doc.text, search));
            Response::new_ok(
                req.id,
                json!({ "isIncomplete": false, "items": complete::items(&decls) }),
            )
        }
        ("textDocument/hover" | "textDocument/completion", None) => {
            Response::new_ok(req.id, Value::Null)
        }
        _ => Response::new_err(
            req.id,
            lsp_server::ErrorCode::MethodNotFound as i32,
            format!("stmc lsp does not handle {}", req.method),
        ),
    }
}

/// The document and every module it uses, loaded as `stmc check` would.
fn loaded(uri: &str, text: &str, search: &SearchPath) -> Sources {
    let path = uri_path(uri);
    let name = path
        .as_ref()
        .map_or_else(|| uri.to_string(), |p| p.display().to_string());
    let dir = path.as_deref().and_then(Path::parent);
    let mut sources = Sources::new();
    resolve::resolve_bytes(&mut sources, &name, dir, text.as_bytes().to_vec(), search);
    sources
}

fn send(connection: &Connection, msg: Message) -> Result<(), String> {
    connection.sender.send(msg).map_err(|e| e.to_string())
}

fn publish(
    connection: &Connection,
    uri: &str,
    version: Option<i64>,
    diagnostics: Vec<Value>,
) -> Result<(), String> {
    let mut params = json!({ "uri": uri, "diagnostics": diagnostics });
    if let Some(v) = version {
        params["version"] = json!(v);
    }
    send(
        connection,
        Message::Notification(Notification::new(
            "textDocument/publishDiagnostics".into(),
            params,
        )),
    )
}

/// A `file://` URI's path (percent-escapes decoded); other schemes have none.
fn uri_path(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file://")?;
    let b = rest.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok().map(PathBuf::from)
}

/// What `stmc check` reports for the document, as LSP diagnostics.
fn diagnostics(uri: &str, text: &str, search: &SearchPath, enc: Encoding) -> Vec<Value> {
    let path = uri_path(uri);
    let name = path
        .as_ref()
        .map_or_else(|| uri.to_string(), |p| p.display().to_string());
    let dir = path.as_deref().and_then(Path::parent);
    let mut sources = Sources::new();
    let out = resolve::resolve_bytes(&mut sources, &name, dir, text.as_bytes().to_vec(), search);
    let mut diags = out.diagnostics.clone();
    if !out.has_errors() {
        for field in &out.program.fields {
            diags.extend(crate::build::check_field(&out.program, field));
        }
        for vol in &out.program.volumes {
            diags.extend(crate::build::volume::check_volume(&out.program, vol));
        }
    }
    // The document is the first file loaded.
    let root = FileId(0);
    diags
        .iter()
        .filter(|d| d.severity != Severity::Advice)
        .map(|d| to_lsp(d, uri, root, &sources, text, enc))
        .collect()
}

fn to_lsp(
    d: &Diagnostic,
    uri: &str,
    root: FileId,
    sources: &Sources,
    text: &str,
    enc: Encoding,
) -> Value {
    let range = |lo: usize, hi: usize| {
        let (l0, c0) = position(text, lo, enc);
        let (l1, c1) = position(text, hi, enc);
        json!({ "start": { "line": l0, "character": c0 }, "end": { "line": l1, "character": c1 } })
    };
    let mut message = d.message.clone();
    let primary = d.labels.first();
    // A finding in a `use`d module is shown at the top of the document, named.
    let in_root = primary.is_some_and(|l| l.span.file == root);
    let r = match primary {
        Some(l) if in_root => range(l.span.lo as usize, l.span.hi as usize),
        _ => range(0, 0),
    };
    if let Some(l) = primary {
        if !in_root {
            let f = sources.get(l.span.file);
            let (line, col) = sources.line_col(l.span.file, l.span.lo as usize);
            message = format!("{}:{line}:{col}: {message}", f.name);
        }
        if !l.text.is_empty() {
            message += &format!(" ({})", l.text);
        }
    }
    if let Some(h) = &d.help {
        message += &format!("\nhelp: {h}");
    }
    let related: Vec<Value> = d
        .labels
        .iter()
        .skip(1)
        .filter(|l| l.span.file == root)
        .map(|l| {
            json!({
                "location": { "uri": uri, "range": range(l.span.lo as usize, l.span.hi as usize) },
                "message": l.text,
            })
        })
        .collect();
    let mut v = json!({
        "range": r,
        "severity": if d.is_error() { 1 } else { 2 },
        "source": "stmc",
        "message": message,
    });
    if let Some(c) = d.code {
        v["code"] = json!(c.to_string());
    }
    if !related.is_empty() {
        v["relatedInformation"] = json!(related);
    }
    v
}
