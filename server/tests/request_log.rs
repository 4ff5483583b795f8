//! The request log, in a test binary of its own: the test captures the log with a
//! thread-local subscriber, and in a process where other tests' threads hit the same log
//! callsite at the same moment, tracing could cache that callsite as uninteresting before the
//! subscriber was counted (the test then saw no lines, about one run in seven).

mod common;

use std::sync::{Arc, Mutex};

use axum::http::StatusCode;
use common::*;

#[derive(Clone, Default)]
struct Captured(Arc<Mutex<Vec<u8>>>);

impl std::io::Write for Captured {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[tokio::test]
async fn every_request_is_one_log_line_with_route_status_ms_and_pixels() {
    let captured = Captured::default();
    let writer = captured.clone();
    let subscriber = tracing_subscriber::fmt()
        .with_writer(move || writer.clone())
        .with_ansi(false)
        .with_max_level(tracing::Level::INFO)
        .finish();
    // This test's runtime is single-threaded: the middleware runs on this thread.
    let _guard = tracing::subscriber::set_default(subscriber);
    assert_eq!(send(state(), post_json("/v1/render", SMALL)).await.0, StatusCode::OK);
    assert_eq!(send(state(), post_json("/v1/render", "{")).await.0, StatusCode::BAD_REQUEST);
    assert_eq!(send(state(), get("/healthz")).await.0, StatusCode::OK);
    let text = String::from_utf8(captured.0.lock().unwrap().clone()).unwrap();
    let lines: Vec<&str> = text.lines().filter(|l| l.contains("tessel::request")).collect();
    assert_eq!(lines.len(), 3, "{text}");
    let field = |line: &str, name: &str| -> String {
        let at = line.find(&format!(" {name}=")).unwrap_or_else(|| panic!("no {name} in {line}"));
        line[at + name.len() + 2..].split(' ').next().unwrap().to_owned()
    };
    assert_eq!(field(lines[0], "route"), "/v1/render");
    assert_eq!(field(lines[0], "method"), "POST");
    assert_eq!(field(lines[0], "status"), "200");
    assert_eq!(field(lines[0], "pixels"), "768", "32 × 24");
    assert!(field(lines[0], "ms").parse::<f64>().unwrap() > 0.0);
    assert_eq!((field(lines[1], "status").as_str(), field(lines[1], "pixels").as_str()), ("400", "0"));
    assert_eq!(field(lines[2], "route"), "/healthz");
}
