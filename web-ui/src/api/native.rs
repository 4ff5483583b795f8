//! Native transport: HTTP/1.1 over a plain TCP socket on a thread per request, with
//! `Connection: close`. The thread polls a cancel flag between socket reads (100 ms timeouts);
//! when the [`Cancel`] is dropped the thread returns and the socket closes, which is what makes
//! the service stop the render. Plain `http://` only: the service itself speaks no TLS.

use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::{ApiError, Body, Request, Response};

/// Cancels its request when dropped.
pub struct Cancel(Arc<AtomicBool>);

impl Drop for Cancel {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// The longest a request may take before the client gives up (the service's own budget is 30 s).
const OVERALL: Duration = Duration::from_secs(120);

/// Starts `req` on its own thread; `done` gets the response unless the request was cancelled.
pub fn transport(req: Request, done: impl FnOnce(Result<Response, ApiError>) + Send + 'static) -> Cancel {
    let flag = Arc::new(AtomicBool::new(false));
    let cancelled = flag.clone();
    let spawned = std::thread::Builder::new().name("tessel-preview-http".into()).spawn(move || {
        let url = req.url.clone();
        let result = exchange(&req, &cancelled).map_err(|why| ApiError::Network { url, why });
        if !cancelled.load(Ordering::Relaxed) {
            done(result);
        }
    });
    if let Err(e) = spawned {
        log::error!("cannot start a request thread: {e}");
    }
    Cancel(flag)
}

/// A URL split into what the socket needs.
#[derive(Debug, PartialEq, Eq)]
struct Target {
    host: String,
    port: u16,
    path: String,
}

fn parse_url(url: &str) -> Result<Target, String> {
    let rest = match url.split_once("://") {
        Some(("http", rest)) => rest,
        Some((scheme, _)) => {
            return Err(format!(
                "the native preview speaks plain http only, not {scheme}:// (set TESSEL_URL)"
            ));
        }
        None => return Err("the service URL has no http:// in front (set TESSEL_URL)".to_owned()),
    };
    let (authority, path) = match rest.find('/') {
        Some(i) => (&rest[..i], &rest[i..]),
        None => (rest, "/"),
    };
    let bad_port = |p: &str| p.parse::<u16>().map_err(|_| format!("bad port {p:?} in {url}"));
    let (host, port) = if let Some(v6) = authority.strip_prefix('[') {
        let (h, after) = v6.split_once(']').ok_or_else(|| format!("bad IPv6 address in {url}"))?;
        (h, after.strip_prefix(':').map_or(Ok(80), bad_port)?)
    } else {
        match authority.rsplit_once(':') {
            Some((h, p)) => (h, bad_port(p)?),
            None => (authority, 80),
        }
    };
    if host.is_empty() {
        return Err(format!("no host in {url}"));
    }
    Ok(Target { host: host.to_owned(), port, path: path.to_owned() })
}

fn exchange(req: &Request, cancelled: &AtomicBool) -> Result<Response, String> {
    let t = parse_url(&req.url)?;
    let addrs: Vec<_> = (t.host.as_str(), t.port)
        .to_socket_addrs()
        .map_err(|e| format!("cannot resolve {}: {e}", t.host))?
        .collect();
    let mut last = format!("no address for {}", t.host);
    let mut stream = None;
    for a in addrs {
        match TcpStream::connect_timeout(&a, Duration::from_secs(5)) {
            Ok(s) => {
                stream = Some(s);
                break;
            }
            Err(e) => last = e.to_string(),
        }
    }
    let mut stream = stream.ok_or(last)?;
    let (content_type, body): (Option<String>, Vec<u8>) = match &req.body {
        Body::Empty => (None, Vec::new()),
        Body::Json(s) => (Some("application/json".to_owned()), s.as_bytes().to_vec()),
        Body::Multipart { scene, uploads } => {
            let (ct, b) = super::multipart(scene, uploads);
            (Some(ct), b)
        }
    };
    let host = if t.host.contains(':') {
        format!("[{}]:{}", t.host, t.port)
    } else {
        format!("{}:{}", t.host, t.port)
    };
    let mut head = format!(
        "{} {} HTTP/1.1\r\nHost: {host}\r\nAccept: {}\r\nConnection: close\r\nContent-Length: {}\r\n",
        req.method,
        t.path,
        req.accept,
        body.len()
    );
    if let Some(ct) = content_type {
        head.push_str(&format!("Content-Type: {ct}\r\n"));
    }
    head.push_str("\r\n");
    let started = Instant::now();
    stream.set_write_timeout(Some(Duration::from_secs(10))).map_err(|e| e.to_string())?;
    stream.write_all(head.as_bytes()).map_err(|e| e.to_string())?;
    for chunk in body.chunks(256 << 10) {
        if cancelled.load(Ordering::Relaxed) {
            return Err("cancelled".to_owned());
        }
        stream.write_all(chunk).map_err(|e| format!("sending the request: {e}"))?;
    }
    stream.flush().map_err(|e| e.to_string())?;
    stream.set_read_timeout(Some(Duration::from_millis(100))).map_err(|e| e.to_string())?;
    let mut raw = Vec::new();
    let mut buf = vec![0u8; 64 << 10];
    loop {
        if cancelled.load(Ordering::Relaxed) {
            return Err("cancelled".to_owned());
        }
        if started.elapsed() > OVERALL {
            return Err(format!("no complete answer within {} s", OVERALL.as_secs()));
        }
        match stream.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                raw.extend_from_slice(&buf[..n]);
                if let Some(resp) = parse_response(&raw, false)? {
                    return Ok(resp);
                }
            }
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(format!("reading the answer: {e}")),
        }
    }
    parse_response(&raw, true)?.ok_or_else(|| "the connection closed before a complete answer".to_owned())
}

/// Parses a complete response from `raw`; `Ok(None)` while more bytes are needed. With `eof`, a
/// body without a length ends where the bytes end.
fn parse_response(raw: &[u8], eof: bool) -> Result<Option<Response>, String> {
    let Some(end) = raw.windows(4).position(|w| w == b"\r\n\r\n") else {
        return if eof { Err("the answer is not HTTP".to_owned()) } else { Ok(None) };
    };
    let head =
        std::str::from_utf8(&raw[..end]).map_err(|_| "the answer's headers are not text".to_owned())?;
    let mut lines = head.split("\r\n");
    let status_line = lines.next().unwrap_or("");
    let status = status_line
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse::<u16>().ok())
        .filter(|_| status_line.starts_with("HTTP/"))
        .ok_or_else(|| format!("not an HTTP status line: {status_line:?}"))?;
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_owned()))
        .collect();
    let rest = &raw[end + 4..];
    let get = |name: &str| headers.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_str());
    let body = if get("transfer-encoding").is_some_and(|v| v.to_ascii_lowercase().contains("chunked")) {
        match dechunk(rest)? {
            Some(b) => b,
            None if eof => return Err("the answer ended inside a chunk".to_owned()),
            None => return Ok(None),
        }
    } else if let Some(len) = get("content-length") {
        let len: usize = len.parse().map_err(|_| format!("bad Content-Length {len:?}"))?;
        if rest.len() < len {
            return if eof {
                Err("the answer is shorter than its Content-Length".to_owned())
            } else {
                Ok(None)
            };
        }
        rest[..len].to_vec()
    } else if eof {
        rest.to_vec()
    } else {
        return Ok(None);
    };
    Ok(Some(Response { status, headers, body }))
}

/// The body of a chunked transfer, or `None` if the last chunk has not arrived.
fn dechunk(mut rest: &[u8]) -> Result<Option<Vec<u8>>, String> {
    let mut out = Vec::new();
    loop {
        let Some(eol) = rest.windows(2).position(|w| w == b"\r\n") else { return Ok(None) };
        let size_text = std::str::from_utf8(&rest[..eol]).map_err(|_| "bad chunk size".to_owned())?;
        let size_text = size_text.split(';').next().unwrap_or("").trim();
        let size =
            usize::from_str_radix(size_text, 16).map_err(|_| format!("bad chunk size {size_text:?}"))?;
        rest = &rest[eol + 2..];
        if size == 0 {
            return Ok(Some(out));
        }
        if rest.len() < size + 2 {
            return Ok(None);
        }
        out.extend_from_slice(&rest[..size]);
        rest = &rest[size + 2..];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urls_split_into_host_port_and_path() {
        let t = parse_url("http://127.0.0.1:8080/v1/render").unwrap();
        assert_eq!(t, Target { host: "127.0.0.1".into(), port: 8080, path: "/v1/render".into() });
        assert_eq!(parse_url("http://example.test").unwrap().port, 80);
        assert_eq!(parse_url("http://[::1]:9000/x").unwrap().host, "::1");
        assert!(parse_url("https://x/").unwrap_err().contains("plain http"));
        assert!(parse_url("localhost:8080").is_err());
    }

    #[test]
    fn responses_parse_by_length_by_chunks_and_to_the_end() {
        let r = parse_response(
            b"HTTP/1.1 200 OK\r\nContent-Length: 3\r\nServer-Timing: main;dur=1\r\n\r\nabc",
            false,
        )
        .unwrap()
        .unwrap();
        assert_eq!(
            (r.status, r.body.as_slice(), r.header("server-timing")),
            (200, &b"abc"[..], Some("main;dur=1"))
        );
        assert!(parse_response(b"HTTP/1.1 200 OK\r\nContent-Length: 5\r\n\r\nabc", false).unwrap().is_none());
        let chunked =
            b"HTTP/1.1 422 X\r\nTransfer-Encoding: chunked\r\n\r\n3\r\nabc\r\n2;x=y\r\nde\r\n0\r\n\r\n";
        let r = parse_response(chunked, false).unwrap().unwrap();
        assert_eq!((r.status, r.body.as_slice()), (422, &b"abcde"[..]));
        assert!(parse_response(&chunked[..chunked.len() - 7], false).unwrap().is_none());
        let r = parse_response(b"HTTP/1.0 200 OK\r\n\r\nall of it", true).unwrap().unwrap();
        assert_eq!(r.body, b"all of it");
        assert!(parse_response(b"garbage\r\n\r\n", true).is_err());
    }

    #[test]
    fn a_refused_connection_is_a_network_error() {
        // Bind and drop a listener: its port is (almost certainly) closed now.
        let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let (tx, rx) = std::sync::mpsc::channel();
        let req = Request {
            method: "GET",
            url: format!("http://127.0.0.1:{port}/healthz"),
            accept: "*/*",
            body: Body::Empty,
        };
        let _cancel = transport(req, move |r| tx.send(r).unwrap());
        let err = rx.recv_timeout(Duration::from_secs(10)).unwrap().unwrap_err();
        assert!(matches!(err, ApiError::Network { .. }), "{err:?}");
        assert!(err.to_string().contains("cannot be reached"), "{err}");
    }
}
