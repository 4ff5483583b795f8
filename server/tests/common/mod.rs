//! Helpers shared by the in-process service tests (tower `oneshot`, no socket).
#![allow(dead_code)]

pub mod binary;

use axum::body::Body;
use axum::http::{HeaderMap, Request, StatusCode, header};
use http_body_util::BodyExt;
use tessel_core::Limits;
use tessel_server::http::{AppState, app};
use tower::ServiceExt;

/// A service with 2 workers and 4 queue places, default limits.
pub fn state() -> AppState {
    AppState::new(Limits::default(), 2, 4)
}

/// Sends one request to a fresh router over `state`.
pub async fn send(state: AppState, req: Request<Body>) -> (StatusCode, HeaderMap, Vec<u8>) {
    let resp = app(state).oneshot(req).await.expect("the router answers");
    let (parts, body) = resp.into_parts();
    let bytes = body.collect().await.expect("body").to_bytes().to_vec();
    (parts.status, parts.headers, bytes)
}

pub fn get(route: &str) -> Request<Body> {
    Request::get(route).body(Body::empty()).unwrap()
}

pub fn post_json(route: &str, body: &str) -> Request<Body> {
    Request::post(route)
        .header(header::CONTENT_TYPE, "application/json")
        .body(Body::from(body.to_owned()))
        .unwrap()
}

/// A multipart request of (name, bytes) parts, each with a file name (like `curl -F name=@file`).
pub fn post_multipart(route: &str, parts: &[(&str, &[u8])]) -> Request<Body> {
    let (ct, body) = multipart(parts);
    Request::post(route).header(header::CONTENT_TYPE, ct).body(Body::from(body)).unwrap()
}

pub const BOUNDARY: &str = "tessel-test-boundary-7f3a";

/// A multipart body with the given (name, bytes) parts and its content type.
pub fn multipart(parts: &[(&str, &[u8])]) -> (String, Vec<u8>) {
    let mut body = Vec::new();
    for (name, bytes) in parts {
        body.extend_from_slice(format!("--{BOUNDARY}\r\n").as_bytes());
        body.extend_from_slice(
            format!("Content-Disposition: form-data; name=\"{name}\"; filename=\"{name}\"\r\n\r\n")
                .as_bytes(),
        );
        body.extend_from_slice(bytes);
        body.extend_from_slice(b"\r\n");
    }
    body.extend_from_slice(format!("--{BOUNDARY}--\r\n").as_bytes());
    (format!("multipart/form-data; boundary={BOUNDARY}"), body)
}

/// A small scene that renders in a few milliseconds (32×24 pixels).
pub const SMALL: &str = r#"{ "image": { "width": 32, "height": 24 },
  "objects": [ { "mesh": { "sphere": { "radius": 1 } }, "transform": { "translate": [0, 0, -4] } } ] }"#;

/// A render that keeps a worker busy for seconds (about 2 s alone on this project's 2-core
/// machine, 130 MiB): 2048² pixels of 16 samples, each shaded with a 16× anisotropic lookup.
/// (A plain sphere at 4096² now renders in under a second, too short for the tests using it.)
pub const SLOW: &str = r#"{ "image": { "width": 2048, "height": 2048, "samples": 16 },
  "camera": { "eye": [0, 1, 4], "target": [0, 0, 0] },
  "lights": [ { "directional": { "direction": [-0.5, -1, -0.4] } } ],
  "maps": { "tiles": { "checker": { "size": 1024, "checks": 64 } } },
  "materials": { "m": { "texture": { "map": "tiles", "filter": "anisotropic", "anisotropy": 16 } } },
  "objects": [ { "mesh": { "plane": { "size": [200, 200] } }, "material": "m" },
               { "mesh": { "sphere": { "radius": 1, "segments": 256, "rings": 128 } }, "material": "m" } ] }"#;

/// A scene texturing a plane with the upload `name` (unlit, nearest, linear encoding).
pub fn textured(name: &str) -> String {
    format!(
        r#"{{ "image": {{ "width": 16, "height": 16, "encoding": "linear" }},
      "camera": {{ "eye": [0, 0, 2], "target": [0, 0, 0] }},
      "materials": {{ "m": {{ "unlit": true, "texture": {{ "map": "{name}", "filter": "nearest" }} }} }},
      "objects": [ {{ "mesh": {{ "plane": {{ "size": [4, 4] }} }}, "transform": {{ "rotate_x": 90 }}, "material": "m" }} ] }}"#
    )
}

/// A PNG of `w`×`h` pixels of one colour.
pub fn png(w: u32, h: u32, rgb: [u8; 3]) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    image::RgbImage::from_pixel(w, h, image::Rgb(rgb)).write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// The problem document of an error answer, checked to be one.
pub fn problem(status: StatusCode, headers: &HeaderMap, bytes: &[u8]) -> serde_json::Value {
    assert_eq!(
        headers[header::CONTENT_TYPE],
        "application/problem+json",
        "{}",
        String::from_utf8_lossy(bytes)
    );
    let p: serde_json::Value = serde_json::from_slice(bytes).expect("a problem document");
    assert_eq!(p["status"], status.as_u16(), "{p}");
    assert!(p["title"].as_str().is_some_and(|t| !t.is_empty()), "{p}");
    assert!(p["type"].as_str().is_some_and(|t| !t.is_empty()), "{p}");
    assert!(p["detail"].as_str().is_some_and(|d| !d.is_empty()), "{p}");
    p
}

/// Decodes base64.
/// `scene` rendered in-process with the embedded default assets and default limits (what
/// `tessel render` does), to compare a service answer against.
#[allow(dead_code)]
pub fn render_in_process(scene: &str) -> tessel_core::Frame {
    let assets = tessel_server::cli::default_assets();
    tessel_core::render_scene(scene.as_bytes(), &assets, &Limits::default(), &tessel_core::Cancel::new())
        .expect("the scene renders")
}

pub fn unbase64(s: &serde_json::Value) -> Vec<u8> {
    use base64::Engine as _;
    base64::engine::general_purpose::STANDARD.decode(s.as_str().expect("a base64 string")).expect("base64")
}
