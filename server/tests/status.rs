//! Every status code of CONTRACT.md's error table, each provoked by a real request (in-process,
//! tower `oneshot`; 408 and the receive budget's 503 here too, the slow clients over real
//! sockets in `slow_clients.rs`). 429 (full queue) and 503 (time budget) are in `http.rs`; 500 (a panic in a
//! render) is a unit test of `http::render::on_worker`, since no input can make the core panic.

mod common;

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use common::*;
use futures_util::StreamExt as _;
use tessel_core::Limits;
use tessel_server::http::{AppState, UploadLimits};

#[tokio::test]
async fn status_400_for_a_body_that_is_not_json_not_multipart_or_has_a_bad_part() {
    let textured = textured("a.png");
    let a = png(2, 2, [9, 9, 9]);
    let raw = |ct: &str, body: &'static [u8]| {
        Request::post("/v1/render").header(header::CONTENT_TYPE, ct).body(Body::from(body)).unwrap()
    };
    let cases: Vec<(&str, Request<Body>, &str)> = vec![
        ("not JSON", post_json("/v1/render", "{ not json"), "malformed JSON"),
        ("not JSON (validate)", post_json("/v1/validate", "[1, 2"), "malformed JSON"),
        ("multipart without boundary", raw("multipart/form-data", b"--x\r\n"), "multipart"),
        (
            "not multipart",
            raw("multipart/form-data; boundary=zzz", b"this is not a multipart body at all"),
            "multipart",
        ),
        ("no scene part", post_multipart("/v1/render", &[("a.png", &a)]), "no `scene` part"),
        (
            "a part name that is a path",
            post_multipart("/v1/render", &[("scene", textured.as_bytes()), ("../a.png", &a)]),
            "not a usable map name",
        ),
        (
            "a part sent twice",
            post_multipart("/v1/render", &[("scene", textured.as_bytes()), ("a.png", &a), ("a.png", &a)]),
            "sent twice",
        ),
        (
            "two scenes",
            post_multipart("/v1/validate", &[("scene", textured.as_bytes()), ("scene", textured.as_bytes())]),
            "sent twice",
        ),
    ];
    for (what, req, detail) in cases {
        let (s, h, b) = send(state(), req).await;
        assert_eq!(s, StatusCode::BAD_REQUEST, "{what}: {}", String::from_utf8_lossy(&b));
        let p = problem(s, &h, &b);
        assert!(p["detail"].as_str().unwrap().contains(detail), "{what}: {p}");
    }
    // A part with no name.
    let body = format!(
        "--{BOUNDARY}\r\nContent-Disposition: form-data; filename=\"x\"\r\n\r\nxx\r\n--{BOUNDARY}--\r\n"
    );
    let req = Request::post("/v1/render")
        .header(header::CONTENT_TYPE, format!("multipart/form-data; boundary={BOUNDARY}"))
        .body(Body::from(body))
        .unwrap();
    let (s, h, b) = send(state(), req).await;
    assert_eq!(s, StatusCode::BAD_REQUEST, "{}", String::from_utf8_lossy(&b));
    problem(s, &h, &b);
}

#[tokio::test]
async fn status_404_names_the_map_or_model_that_was_not_uploaded() {
    for (scene, name, pointer) in [
        (textured("nope.png"), "nope.png", "/materials/m/texture/map"),
        (r#"{ "objects": [ { "gltf": "ghost.glb" } ] }"#.to_owned(), "ghost.glb", "/objects/0/gltf"),
    ] {
        for route in ["/v1/render", "/v1/validate"] {
            // Sent as JSON, and as multipart with another (unused) upload.
            let other = png(1, 1, [0, 0, 0]);
            for req in [
                post_json(route, &scene),
                post_multipart(route, &[("scene", scene.as_bytes()), ("other.png", &other)]),
            ] {
                let (s, h, b) = send(state(), req).await;
                assert_eq!(s, StatusCode::NOT_FOUND, "{route}: {}", String::from_utf8_lossy(&b));
                let p = problem(s, &h, &b);
                assert!(p["detail"].as_str().unwrap().contains(name), "{p}");
                assert_eq!(p["pointer"], pointer, "{p}");
            }
        }
    }
}

#[tokio::test]
async fn status_413_for_a_body_over_the_default_64_mib() {
    // A JSON body one byte over the default limit (CONTRACT.md: request body 64 MiB).
    let mut body = vec![b' '; tessel_server::http::MAX_BODY_BYTES + 1];
    body[0] = b'{';
    let (s, h, b) = send(state(), post_json_bytes("/v1/render", body.clone())).await;
    assert_eq!(s, StatusCode::PAYLOAD_TOO_LARGE, "{}", String::from_utf8_lossy(&b));
    let p = problem(s, &h, &b);
    assert!(p["detail"].as_str().unwrap().contains(&tessel_server::http::MAX_BODY_BYTES.to_string()), "{p}");
    // The same bytes as one multipart upload.
    let req = post_multipart("/v1/render", &[("scene", SMALL.as_bytes()), ("big.png", &body)]);
    let (s, h, b) = send(state(), req).await;
    assert_eq!(s, StatusCode::PAYLOAD_TOO_LARGE, "{}", String::from_utf8_lossy(&b));
    problem(s, &h, &b);
}

/// A body of unknown length that sends `first` and then nothing more.
fn stalling(first: &'static [u8]) -> Body {
    let s =
        futures_util::stream::once(
            async move { Ok::<_, std::io::Error>(axum::body::Bytes::from_static(first)) },
        )
        .chain(futures_util::stream::pending());
    Body::from_stream(s)
}

#[tokio::test]
async fn status_408_for_a_body_that_stops_coming_and_the_connection_is_closed() {
    let limits = UploadLimits {
        body_rate: tessel_server::http::intake::BodyRate {
            timeout: std::time::Duration::from_millis(200),
            min_rate: 0,
        },
        ..UploadLimits::default()
    };
    for route in ["/v1/render", "/v1/validate"] {
        let st = AppState::new(Limits::default(), 1, 1).with_upload_limits(limits);
        let req = Request::post(route)
            .header(header::CONTENT_TYPE, "application/json")
            .body(stalling(b"{ \"image\": "))
            .unwrap();
        let t = std::time::Instant::now();
        let (s, h, b) = send(st, req).await;
        assert_eq!(s, StatusCode::REQUEST_TIMEOUT, "{route}: {}", String::from_utf8_lossy(&b));
        assert!(t.elapsed() < std::time::Duration::from_secs(5), "{:?}", t.elapsed());
        assert_eq!(h[header::CONNECTION], "close");
        let p = problem(s, &h, &b);
        assert!(p["detail"].as_str().unwrap().contains("did not arrive in time"), "{p}");
    }
}

#[tokio::test]
async fn status_503_with_retry_after_for_a_body_over_the_receive_budget() {
    let limits = UploadLimits { max_body_bytes: 4096, receive_budget_bytes: 4096, ..UploadLimits::default() };
    let st = AppState::new(Limits::default(), 1, 1).with_upload_limits(limits);
    // A body of unknown length holding the whole budget, stalled: the next one does not fit.
    let holder = Request::post("/v1/render")
        .header(header::CONTENT_TYPE, "application/json")
        .body(stalling(&[b' '; 4096]))
        .unwrap();
    let held = tokio::spawn(send(st.clone(), holder));
    let t = std::time::Instant::now();
    loop {
        let (_, _, b) = send(st.clone(), get("/metrics")).await;
        if String::from_utf8_lossy(&b).contains("tessel_receiving_bytes 4096") {
            break;
        }
        assert!(t.elapsed() < std::time::Duration::from_secs(10), "never held");
        tokio::time::sleep(std::time::Duration::from_millis(10)).await;
    }
    let (s, h, b) = send(st.clone(), post_json("/v1/render", SMALL)).await;
    assert_eq!(s, StatusCode::SERVICE_UNAVAILABLE, "{}", String::from_utf8_lossy(&b));
    assert_eq!(h[header::RETRY_AFTER], "1");
    let p = problem(s, &h, &b);
    assert_eq!(p["title"], "Busy receiving", "{p}");
    // Once it is gone, the budget is free again.
    held.abort();
    let _ = held.await;
    assert_eq!(send(st.clone(), post_json("/v1/render", SMALL)).await.0, StatusCode::OK);
}

fn post_json_bytes(route: &str, body: Vec<u8>) -> Request<Body> {
    Request::post(route).header(header::CONTENT_TYPE, "application/json").body(Body::from(body)).unwrap()
}

#[tokio::test]
async fn status_413_for_a_body_a_part_or_a_part_count_over_the_configured_limits() {
    let limits =
        UploadLimits { max_body_bytes: 8192, max_part_bytes: 3000, max_parts: 4, ..UploadLimits::default() };
    let st = || AppState::new(Limits::default(), 1, 1).with_upload_limits(limits);
    let scene = textured("a.png");
    let (ok_part, big_part) = (vec![7u8; 2900], vec![7u8; 3001]);
    let cases: Vec<(&str, Request<Body>, &str)> = vec![
        ("a JSON body over 8192 bytes", post_json_bytes("/v1/render", vec![b' '; 8193]), "8192 bytes"),
        (
            "one part over 3000 bytes",
            post_multipart("/v1/render", &[("scene", scene.as_bytes()), ("a.png", &big_part)]),
            "part `a.png` is over the limit of 3000 bytes",
        ),
        (
            "parts adding up to over 8192 bytes",
            post_multipart(
                "/v1/render",
                &[("scene", scene.as_bytes()), ("a.png", &ok_part), ("b.png", &ok_part), ("c.png", &ok_part)],
            ),
            "8192 bytes",
        ),
        (
            "five parts",
            post_multipart(
                "/v1/validate",
                &[("scene", scene.as_bytes()), ("a.png", b"1"), ("b", b"2"), ("c", b"3"), ("d", b"4")],
            ),
            "more than 4 parts",
        ),
    ];
    for (what, req, detail) in cases {
        let (s, h, b) = send(st(), req).await;
        assert_eq!(s, StatusCode::PAYLOAD_TOO_LARGE, "{what}: {}", String::from_utf8_lossy(&b));
        let p = problem(s, &h, &b);
        assert!(p["detail"].as_str().unwrap().contains(detail), "{what}: {p}");
    }
    // Within every limit, the same service renders.
    let a = png(2, 2, [0, 200, 0]);
    let (s, _, b) =
        send(st(), post_multipart("/v1/render", &[("scene", scene.as_bytes()), ("a.png", &a)])).await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&b));
}

#[tokio::test]
async fn status_413_for_a_decoded_image_over_its_limits() {
    let scene = textured("huge.png");
    // 8193 × 1 texels: one over the default side limit (8192); a few bytes of PNG.
    let wide = png(8193, 1, [1, 2, 3]);
    assert!(wide.len() < 4096);
    let (s, h, b) =
        send(state(), post_multipart("/v1/render", &[("scene", scene.as_bytes()), ("huge.png", &wide)]))
            .await;
    assert_eq!(s, StatusCode::PAYLOAD_TOO_LARGE, "{}", String::from_utf8_lossy(&b));
    let p = problem(s, &h, &b);
    assert!(p["detail"].as_str().unwrap().contains("huge.png"), "{p}");
    // 256 × 256 texels against a decoded-bytes limit of 64 KiB (256² RGBA floats are 1 MiB).
    let limits = Limits { max_map_bytes: 64 << 10, ..Limits::default() };
    let square = png(256, 256, [1, 2, 3]);
    let req = post_multipart("/v1/render", &[("scene", scene.as_bytes()), ("huge.png", &square)]);
    let (s, h, b) = send(AppState::new(limits, 1, 1), req).await;
    assert_eq!(s, StatusCode::PAYLOAD_TOO_LARGE, "{}", String::from_utf8_lossy(&b));
    problem(s, &h, &b);
}

#[tokio::test]
async fn status_415_for_an_upload_in_no_supported_format() {
    let scene = textured("x.png");
    for bytes in [&b"hello, not a png"[..], b"GIF89a\x01\x00\x01\x00", b"BM\x1e\x00\x00\x00"] {
        let (s, h, b) =
            send(state(), post_multipart("/v1/render", &[("scene", scene.as_bytes()), ("x.png", bytes)]))
                .await;
        assert_eq!(s, StatusCode::UNSUPPORTED_MEDIA_TYPE, "{}", String::from_utf8_lossy(&b));
        let p = problem(s, &h, &b);
        assert!(p["detail"].as_str().unwrap().contains("x.png"), "{p}");
    }
    // A model in no supported format.
    let scene = r#"{ "objects": [ { "gltf": "model.glb" } ] }"#;
    let (s, h, b) = send(
        state(),
        post_multipart("/v1/render", &[("scene", scene.as_bytes()), ("model.glb", b"PK\x03\x04zip")]),
    )
    .await;
    assert_eq!(s, StatusCode::UNSUPPORTED_MEDIA_TYPE, "{}", String::from_utf8_lossy(&b));
    problem(s, &h, &b);
}

#[tokio::test]
async fn status_422_for_a_model_that_requires_a_gltf_extension_tessel_lacks() {
    let scene = r#"{ "objects": [ { "gltf": "model.gltf" } ] }"#;
    let model = br#"{ "asset": { "version": "2.0" },
        "extensionsUsed": ["KHR_draco_mesh_compression"], "extensionsRequired": ["KHR_draco_mesh_compression"] }"#;
    for route in ["/v1/render", "/v1/validate"] {
        let req = post_multipart(route, &[("scene", scene.as_bytes()), ("model.gltf", model)]);
        let (s, h, b) = send(state(), req).await;
        assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{route}: {}", String::from_utf8_lossy(&b));
        let p = problem(s, &h, &b);
        assert_eq!(p["title"], "Unsupported feature", "{p}");
        assert!(p["detail"].as_str().unwrap().contains("KHR_draco_mesh_compression"), "{p}");
    }
}

#[tokio::test]
async fn status_422_for_an_invalid_scene_or_one_over_a_limit() {
    let cases: Vec<(&str, String, &str)> = vec![
        ("an unknown field", r#"{ "objects": [], "frobnicate": 1 }"#.into(), "/frobnicate"),
        ("a wrong type", r#"{ "image": { "width": "wide" }, "objects": [] }"#.into(), "/image/width"),
        ("an out-of-range value", r#"{ "camera": { "fov_y": 180 }, "objects": [] }"#.into(), "/camera/fov_y"),
        (
            "pixels over the limit",
            r#"{ "image": { "width": 4097, "height": 16 }, "objects": [] }"#.into(),
            "/image/width",
        ),
        (
            "samples over the limit",
            r#"{ "image": { "samples": 25 }, "objects": [] }"#.into(),
            "/image/samples",
        ),
        (
            "triangles after tessellation over the limit",
            r#"{ "objects": [ { "mesh": { "sphere": { "segments": 4096, "rings": 2048 } } } ] }"#.into(),
            "",
        ),
    ];
    for (what, scene, pointer) in cases {
        for route in ["/v1/render", "/v1/validate"] {
            let (s, h, b) = send(state(), post_json(route, &scene)).await;
            assert_eq!(
                s,
                StatusCode::UNPROCESSABLE_ENTITY,
                "{what} ({route}): {}",
                String::from_utf8_lossy(&b)
            );
            let p = problem(s, &h, &b);
            if pointer.is_empty() {
                assert!(p["detail"].as_str().unwrap().contains("more than the limit"), "{what}: {p}");
            } else {
                assert_eq!(p["pointer"], pointer, "{what}: {p}");
            }
        }
    }
    // The triangle limit is the configured one: 2 triangles over a limit of 1.
    let limits = Limits { max_triangles: 1, ..Limits::default() };
    let scene = r#"{ "objects": [ { "mesh": { "plane": {} } } ] }"#;
    let (s, h, b) = send(AppState::new(limits, 1, 1), post_json("/v1/render", scene)).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{}", String::from_utf8_lossy(&b));
    let p = problem(s, &h, &b);
    assert!(p["detail"].as_str().unwrap().contains("triangles"), "{p}");
    // A PNG that claims to be one but is cut short.
    let mut cut = png(64, 64, [5, 6, 7]);
    cut.truncate(cut.len() / 2);
    let scene = textured("cut.png");
    let (s, h, b) =
        send(state(), post_multipart("/v1/render", &[("scene", scene.as_bytes()), ("cut.png", &cut)])).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{}", String::from_utf8_lossy(&b));
    problem(s, &h, &b);
}

#[tokio::test]
async fn status_503_for_every_request_once_the_service_is_shutting_down() {
    let st = state();
    st.shutdown().begin();
    for req in
        [get("/healthz"), post_json("/v1/render", SMALL), post_json("/v1/validate", SMALL), get("/v1/schema")]
    {
        let (s, h, b) = send(st.clone(), req).await;
        assert_eq!(s, StatusCode::SERVICE_UNAVAILABLE, "{}", String::from_utf8_lossy(&b));
        let p = problem(s, &h, &b);
        assert!(p["detail"].as_str().unwrap().contains("shutting down"), "{p}");
    }
    // Metrics still answer, and count the refusals.
    let (s, _, b) = send(st.clone(), get("/metrics")).await;
    assert_eq!(s, StatusCode::OK);
    let text = String::from_utf8(b).unwrap();
    assert!(text.contains(r#"tessel_rejected_requests_total{reason="shutting_down"} 4"#), "{text}");
}
