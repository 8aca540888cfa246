//! `stmc lsp`: a minimal language server over stdio. It publishes what `stmc check`
//! finds (syntax, names, units, then each field placed and checked) for every open
//! document, on open and on each change (full text sync), and clears them on close.
//! Positions are UTF-8 bytes when the client offers that, else UTF-16 units.

pub mod position;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use lsp_server::{Connection, Message, Notification, Response};
use serde_json::{Value, json};

use crate::diagnostic::{Diagnostic, Severity};
use crate::resolve::{self, SearchPath};
use crate::source::{FileId, Sources};
use position::{Encoding, position};

/// Serve one client on stdin/stdout until it says `exit`.
pub fn serve_stdio() -> Result<(), String> {
    let (connection, io) = Connection::stdio();
    serve(&connection)?;
    drop(connection);
    io.join().map_err(|e| e.to_string())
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
            "textDocumentSync": { "openClose": true, "change": 1 }
        },
        "serverInfo": { "name": "stmc", "version": env!("CARGO_PKG_VERSION") }
    });
    connection
        .initialize_finish(id, result)
        .map_err(|e| e.to_string())?;
    let search = SearchPath::from_env();
    let mut docs: HashMap<String, String> = HashMap::new();
    for msg in &connection.receiver {
        match msg {
            Message::Request(req) => {
                if connection
                    .handle_shutdown(&req)
                    .map_err(|e| e.to_string())?
                {
                    return Ok(());
                }
                // Nothing else is offered: say so rather than leave the client waiting.
                let resp = Response::new_err(
                    req.id,
                    lsp_server::ErrorCode::MethodNotFound as i32,
                    format!("stmc lsp does not handle {}", req.method),
                );
                send(connection, Message::Response(resp))?;
            }
            Message::Notification(n) => {
                let uri = n
                    .params
                    .pointer("/textDocument/uri")
                    .and_then(Value::as_str)
                    .map(str::to_string);
                let Some(uri) = uri else { continue };
                match n.method.as_str() {
                    "textDocument/didOpen" => {
                        let text = n
                            .params
                            .pointer("/textDocument/text")
                            .and_then(Value::as_str);
                        docs.insert(uri.clone(), text.unwrap_or_default().to_string());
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
                            docs.insert(uri.clone(), t.to_string());
                        }
                    }
                    "textDocument/didClose" => {
                        docs.remove(&uri);
                        publish(connection, &uri, Vec::new())?;
                        continue;
                    }
                    _ => continue,
                }
                if let Some(text) = docs.get(&uri) {
                    let diags = diagnostics(&uri, text, &search, enc);
                    publish(connection, &uri, diags)?;
                }
            }
            Message::Response(_) => {}
        }
    }
    Ok(())
}

fn send(connection: &Connection, msg: Message) -> Result<(), String> {
    connection.sender.send(msg).map_err(|e| e.to_string())
}

fn publish(connection: &Connection, uri: &str, diagnostics: Vec<Value>) -> Result<(), String> {
    let params = json!({ "uri": uri, "diagnostics": diagnostics });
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
