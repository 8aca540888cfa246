//! The preview server of `stmc watch --serve`: a small HTTP/1.1 server on
//! `127.0.0.1` only (nothing from other machines), one short-lived thread per
//! connection, `Connection: close`. It serves
//!
//! - `/`: the page (`page.html`, self-contained: inline script and style, no outside
//!   assets), which shows each field's image, paths picture and expectations;
//! - `/status`: the build's state as JSON (`version` counts finished builds);
//!   `/status?after=N` waits (up to [`LONG_POLL`]) until the version is past `N`,
//!   so the page refreshes itself right after each rebuild;
//! - `/out/NAME`: an output file of the watched fields (`NAME.png`,
//!   `NAME.paths.png`, `NAME.report.json`, …) read from the output folder. Only
//!   plain file names with an output extension: no folders, no `..`, no hidden files.
//!
//! Anything else is 404; methods other than GET and HEAD are 405. A request naming
//! another host (`Host:` other than `127.0.0.1:PORT` or `localhost:PORT`) is 403, so
//! a web page elsewhere cannot read the outputs by rebinding its name to this machine.

use std::io::{self, BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

/// The page, compiled in.
pub const PAGE: &str = include_str!("page.html");

/// Longest wait of `/status?after=N`.
pub const LONG_POLL: Duration = Duration::from_secs(1);

/// Largest request head read, in bytes.
const MAX_HEAD: u64 = 8 * 1024;

/// What the page shows: published after each build.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Status {
    /// Finished builds so far (0 before the first).
    pub version: u64,
    /// Whether the last build succeeded; if not, the outputs shown are the last good ones.
    pub ok: bool,
    /// The fields whose outputs are in the output folder, in program order.
    pub fields: Vec<String>,
    /// One line on the last build ("rebuilt in 0.8 s: 3 passed, 0 failed").
    pub message: String,
}

type Shared = Arc<(Mutex<Status>, Condvar)>;

/// A running preview server.
pub struct Preview {
    addr: SocketAddr,
    shared: Shared,
}

impl Preview {
    /// Listen on `127.0.0.1:port` (0: any free port) and serve outputs from `out`;
    /// `opened` is called each time the page itself is served (a browser opened it).
    pub fn start(
        port: u16,
        out: &Path,
        opened: impl Fn() + Send + Sync + 'static,
    ) -> io::Result<Preview> {
        let listener = TcpListener::bind(("127.0.0.1", port))?;
        let addr = listener.local_addr()?;
        let shared: Shared = Arc::new((Mutex::new(Status::default()), Condvar::new()));
        let out = out.to_path_buf();
        let state = shared.clone();
        let opened = Arc::new(opened);
        std::thread::spawn(move || {
            for conn in listener.incoming().flatten() {
                let (state, out, opened) = (state.clone(), out.clone(), opened.clone());
                std::thread::spawn(move || {
                    if let Ok(true) = serve(conn, addr.port(), &state, &out) {
                        opened();
                    }
                });
            }
        });
        Ok(Preview { addr, shared })
    }

    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Publish the outcome of a build: bumps the version and wakes waiting pages.
    pub fn publish(&self, ok: bool, fields: Vec<String>, message: String) {
        let (lock, cvar) = &*self.shared;
        let mut s = lock.lock().unwrap_or_else(|e| e.into_inner());
        s.version += 1;
        s.ok = ok;
        s.fields = fields;
        s.message = message;
        cvar.notify_all();
    }
}

/// One response: status line, content type, body.
pub struct Response {
    pub code: u16,
    pub content_type: &'static str,
    pub body: Vec<u8>,
}

fn text(code: u16, body: &str) -> Response {
    Response {
        code,
        content_type: "text/plain; charset=utf-8",
        body: body.as_bytes().to_vec(),
    }
}

fn reason(code: u16) -> &'static str {
    match code {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        _ => "Internal Server Error",
    }
}

/// Read one request, answer it, close. `Ok(true)` when it served the page.
fn serve(conn: TcpStream, port: u16, state: &Shared, out: &Path) -> io::Result<bool> {
    conn.set_read_timeout(Some(Duration::from_secs(10)))?;
    conn.set_write_timeout(Some(Duration::from_secs(10)))?;
    let mut reader = BufReader::new((&conn).take(MAX_HEAD));
    let mut line = String::new();
    reader.read_line(&mut line)?;
    // The rest of the head: only `Host` matters, but read it all so the client is
    // not cut off mid-request.
    let mut host = None;
    loop {
        let mut h = String::new();
        if reader.read_line(&mut h)? == 0 || h == "\r\n" || h == "\n" {
            break;
        }
        if let Some((k, v)) = h.split_once(':')
            && k.eq_ignore_ascii_case("host")
        {
            host = Some(v.trim().to_ascii_lowercase());
        }
    }
    let local = [format!("127.0.0.1:{port}"), format!("localhost:{port}")];
    let mut parts = line.split_whitespace();
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let response = if method.is_empty() || target.is_empty() {
        text(400, "bad request\n")
    } else if host.is_some_and(|h| !local.contains(&h)) {
        text(
            403,
            "this preview answers only to 127.0.0.1 and localhost\n",
        )
    } else if method != "GET" && method != "HEAD" {
        text(405, "only GET and HEAD\n")
    } else {
        respond(target, state, out)
    };
    let mut w = &conn;
    write!(
        w,
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n\r\n",
        response.code,
        reason(response.code),
        response.content_type,
        response.body.len()
    )?;
    if method != "HEAD" {
        w.write_all(&response.body)?;
    }
    w.flush()?;
    Ok(response.content_type.starts_with("text/html"))
}

/// The answer to `GET target`.
fn respond(target: &str, state: &Shared, out: &Path) -> Response {
    let (path, query) = target.split_once('?').unwrap_or((target, ""));
    match path {
        "/" | "/index.html" => Response {
            code: 200,
            content_type: "text/html; charset=utf-8",
            body: PAGE.as_bytes().to_vec(),
        },
        "/status" => {
            let after = query
                .split('&')
                .find_map(|kv| kv.strip_prefix("after="))
                .and_then(|v| v.parse::<u64>().ok());
            let status = wait_past(state, after);
            Response {
                code: 200,
                content_type: "application/json",
                body: serde_json::to_vec(&status).unwrap_or_default(),
            }
        }
        _ => match path.strip_prefix("/out/").and_then(output_type) {
            Some((name, content_type)) => match std::fs::read(out.join(name)) {
                Ok(body) => Response {
                    code: 200,
                    content_type,
                    body,
                },
                Err(_) => text(404, "no such output\n"),
            },
            None => text(404, "not found\n"),
        },
    }
}

/// The status, once its version is past `after` or [`LONG_POLL`] has gone by.
fn wait_past(state: &Shared, after: Option<u64>) -> Status {
    let (lock, cvar) = &**state;
    let s = lock.lock().unwrap_or_else(|e| e.into_inner());
    let s = match after {
        Some(n) => {
            cvar.wait_timeout_while(s, LONG_POLL, |s| s.version <= n)
                .unwrap_or_else(|e| e.into_inner())
                .0
        }
        None => s,
    };
    s.clone()
}

/// A requested output's file name and content type, if it is one we serve: a
/// single plain name (no `/`, `\`, `..` or leading dot, nothing percent-encoded)
/// with an output extension.
pub fn output_type(name: &str) -> Option<(PathBuf, &'static str)> {
    let plain = !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
        && !name.contains("..");
    if !plain {
        return None;
    }
    let ty = if name.ends_with(".png") {
        "image/png"
    } else if name.ends_with(".apng") {
        "image/apng"
    } else if name.ends_with(".report.json") {
        "application/json"
    } else if name.ends_with(".report.md") {
        "text/markdown; charset=utf-8"
    } else {
        return None;
    };
    Some((PathBuf::from(name), ty))
}

#[cfg(test)]
mod tests {
    use super::output_type;

    #[test]
    fn only_plain_output_names_are_served() {
        assert!(output_type("turn90.png").is_some());
        assert!(output_type("turn90.paths.png").is_some());
        assert!(output_type("turn90.report.json").is_some());
        assert!(output_type("relay.apng").is_some());
        for bad in [
            "../turn90.png",
            "..",
            "a/b.png",
            "a\\b.png",
            ".stmc-tmp-1.png",
            "x..png",
            "%2e%2e%2fx.png",
            "turn90.stm",
            "",
        ] {
            assert!(output_type(bad).is_none(), "{bad}");
        }
    }
}
