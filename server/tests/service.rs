//! The service's operations side, in-process: metrics, the OpenAPI description, JSON answers
//! with every output, uploads, and graceful shutdown (over a real loopback socket, served by
//! `serve_until` in this process). The request log has a test binary of its own
//! (`request_log.rs`).

mod common;

use std::time::{Duration, Instant};

use axum::http::{StatusCode, header};
use common::*;
use tessel_core::Limits;
use tessel_server::http::AppState;

/// The value of the sample `key` (`name{labels}` exactly as exposed) in a Prometheus text page.
fn sample(text: &str, key: &str) -> Option<f64> {
    text.lines().find_map(|l| l.strip_prefix(key)?.strip_prefix(' ')?.trim().parse().ok())
}

async fn scrape(st: &AppState) -> String {
    let (s, h, b) = send(st.clone(), get("/metrics")).await;
    assert_eq!(s, StatusCode::OK);
    assert!(h[header::CONTENT_TYPE].to_str().unwrap().starts_with("text/plain; version=0.0.4"));
    String::from_utf8(b).unwrap()
}

/// Polls the metrics until `key` reads `want` (a render's progress is only visible there).
async fn wait_for(st: &AppState, key: &str, want: f64) {
    let t = Instant::now();
    loop {
        let text = scrape(st).await;
        if sample(&text, key) == Some(want) {
            return;
        }
        assert!(t.elapsed() < Duration::from_secs(20), "{key} never reached {want}:\n{text}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_count_requests_renders_rejections_and_the_queue() {
    let st = AppState::new(Limits::default(), 1, 1);
    let text = scrape(&st).await;
    for key in [
        "tessel_queue_depth",
        "tessel_renders_running",
        "tessel_render_seconds_count",
        r#"tessel_rejected_requests_total{reason="queue_full"}"#,
    ] {
        assert_eq!(sample(&text, key), Some(0.0), "{key}:\n{text}");
    }
    assert_eq!(sample(&text, "tessel_render_workers"), Some(1.0));
    assert_eq!(sample(&text, "tessel_queue_capacity"), Some(1.0));

    // One render that succeeds, one body that is not JSON (never reaches a worker).
    assert_eq!(send(st.clone(), post_json("/v1/render", SMALL)).await.0, StatusCode::OK);
    assert_eq!(send(st.clone(), post_json("/v1/render", "{ nope")).await.0, StatusCode::BAD_REQUEST);
    let text = scrape(&st).await;
    let count = |status: u16| {
        format!(r#"tessel_http_requests_total{{method="POST",route="/v1/render",status="{status}"}}"#)
    };
    assert_eq!(sample(&text, &count(200)), Some(1.0), "{text}");
    assert_eq!(sample(&text, &count(400)), Some(1.0), "{text}");
    assert_eq!(sample(&text, "tessel_render_seconds_count"), Some(1.0), "{text}");
    assert!(sample(&text, "tessel_render_seconds_sum").unwrap() > 0.0);
    assert_eq!(sample(&text, r#"tessel_render_seconds_bucket{le="+Inf"}"#), Some(1.0), "{text}");

    // A slow render on the one worker, a second one waiting in the one queue place, a third
    // turned away.
    let first = tokio::spawn(send(st.clone(), post_json("/v1/render", SLOW)));
    wait_for(&st, "tessel_renders_running", 1.0).await;
    let second = tokio::spawn(send(st.clone(), post_json("/v1/render", SLOW)));
    wait_for(&st, "tessel_queue_depth", 1.0).await;
    assert_eq!(send(st.clone(), post_json("/v1/render", SMALL)).await.0, StatusCode::TOO_MANY_REQUESTS);
    // Both clients go away: the running render is cancelled and the waiting one leaves.
    second.abort();
    first.abort();
    let _ = (first.await, second.await);
    wait_for(&st, "tessel_renders_running", 0.0).await;
    let text = scrape(&st).await;
    assert_eq!(sample(&text, "tessel_queue_depth"), Some(0.0), "{text}");
    assert_eq!(sample(&text, r#"tessel_rejected_requests_total{reason="queue_full"}"#), Some(1.0), "{text}");
    assert_eq!(sample(&text, &count(429)), Some(1.0), "{text}");
    // Requests whose client went away are counted as 499.
    assert_eq!(sample(&text, &count(499)), Some(2.0), "{text}");
    // The cancelled render's time on the worker is in the histogram too.
    assert_eq!(sample(&text, "tessel_render_seconds_count"), Some(2.0), "{text}");
    // Unknown routes are one series, whatever the path.
    assert_eq!(send(st.clone(), get("/no/such/thing")).await.0, StatusCode::NOT_FOUND);
    assert_eq!(send(st.clone(), get("/nor/this")).await.0, StatusCode::NOT_FOUND);
    let text = scrape(&st).await;
    let unmatched = r#"tessel_http_requests_total{method="GET",route="unmatched",status="404"}"#;
    assert_eq!(sample(&text, unmatched), Some(2.0), "{text}");
}

/// The routes of CONTRACT.md's HTTP table (`METHOD /path`), read from the contract when it is
/// beside the repository (as in CI), else this copy of it.
fn contract_routes() -> Vec<(String, String)> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/CONTRACT.md");
    let text = std::fs::read_to_string(path).unwrap_or_else(|_| {
        "`POST /v1/render` `POST /v1/validate` `GET /v1/scene/default` `GET /v1/schema` `GET /v1/tradeoffs` \
         `GET /openapi.json` `GET /healthz` `GET /readyz` `GET /metrics` `GET /`"
            .to_owned()
    });
    let mut routes = Vec::new();
    for cell in text.split('`').skip(1).step_by(2) {
        if let Some((method, path)) = cell.split_once(' ')
            && (method == "GET" || method == "POST")
            && path.starts_with('/')
            && !path.contains(' ')
        {
            routes.push((method.to_owned(), path.to_owned()));
        }
    }
    routes.sort();
    routes.dedup();
    assert!(routes.len() >= 9, "read {routes:?} from {path}");
    routes
}

/// Every `$ref` in `v`, which must each resolve inside `doc`.
fn check_refs(doc: &serde_json::Value, v: &serde_json::Value, seen: &mut usize) {
    match v {
        serde_json::Value::Object(o) => {
            if let Some(serde_json::Value::String(r)) = o.get("$ref") {
                let pointer = r.strip_prefix('#').unwrap_or_else(|| panic!("external $ref {r}"));
                assert!(doc.pointer(pointer).is_some(), "dangling $ref {r}");
                *seen += 1;
            }
            o.values().for_each(|x| check_refs(doc, x, seen));
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| check_refs(doc, x, seen)),
        _ => {}
    }
}

#[tokio::test]
async fn openapi_describes_every_route_of_the_contract_that_exists() {
    let (s, h, b) = send(state(), get("/openapi.json")).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(h[header::CONTENT_TYPE], "application/json");
    let doc: serde_json::Value = serde_json::from_slice(&b).expect("the description is JSON");
    assert!(doc["openapi"].as_str().unwrap().starts_with("3."), "{}", doc["openapi"]);
    let paths = doc["paths"].as_object().unwrap();
    for (method, path) in contract_routes() {
        // A route exists when the service answers it with something other than 404.
        let req = if method == "GET" { get(&path) } else { post_json(&path, SMALL) };
        let (s, _, _) = send(state(), req).await;
        if s == StatusCode::NOT_FOUND {
            assert!(!paths.contains_key(&path), "{path} is described but not served");
            continue;
        }
        let op = &paths.get(&path).unwrap_or_else(|| panic!("{method} {path} is served but not described"))
            [method.to_ascii_lowercase()];
        assert!(op.is_object(), "{method} {path} has no operation");
        assert!(op["responses"]["200"].is_object(), "{method} {path} has no 200");
    }
    // And nothing is described that is not served.
    for path in paths.keys() {
        let (s, _, _) = send(state(), get(path)).await;
        assert_ne!(s, StatusCode::NOT_FOUND, "{path} is described but not served");
    }
    // The render route: both bodies, the multipart parts, every answer type and error status.
    let render = &doc["paths"]["/v1/render"]["post"];
    let body = &render["requestBody"]["content"];
    assert_eq!(body["application/json"]["schema"]["$ref"], "#/components/schemas/Scene");
    assert_eq!(body["multipart/form-data"]["schema"]["$ref"], "#/components/schemas/RenderUpload");
    let upload = &doc["components"]["schemas"]["RenderUpload"];
    assert_eq!(upload["required"], serde_json::json!(["scene"]));
    assert_eq!(upload["additionalProperties"]["type"], "string");
    let ok = &render["responses"]["200"]["content"];
    for ct in ["image/png", "image/x-exr", "application/json"] {
        assert!(ok[ct].is_object(), "200 {ct}");
    }
    assert_eq!(ok["application/json"]["schema"]["$ref"], "#/components/schemas/RenderDoc");
    for status in ["400", "404", "408", "413", "415", "422", "429", "500", "503"] {
        let r = &render["responses"][status]["content"]["application/problem+json"]["schema"]["$ref"];
        assert_eq!(r, "#/components/schemas/Problem", "render {status}");
    }
    assert!(render["responses"]["429"]["headers"]["Retry-After"].is_object());
    assert!(render["responses"]["200"]["headers"]["Server-Timing"].is_object());
    // The problem document and the JSON answer, field by field.
    let problem = &doc["components"]["schemas"]["Problem"];
    for f in ["type", "title", "status", "detail", "pointer"] {
        assert!(problem["properties"][f].is_object(), "Problem.{f}");
    }
    let answer = &doc["components"]["schemas"]["RenderDoc"]["properties"];
    for f in ["final", "layers", "depth", "shadow_maps", "cube_faces", "timings", "warnings"] {
        assert!(answer[f].is_object(), "RenderDoc.{f}");
    }
    // The scene schema is the core's, embedded; every reference resolves.
    let scene = &doc["components"]["schemas"]["Scene"];
    assert!(scene["properties"]["objects"].is_object(), "{scene}");
    let mut refs = 0;
    check_refs(&doc, &doc, &mut refs);
    assert!(refs > 20, "{refs} references");
}

/// A `tracing` writer into a shared buffer.
#[tokio::test]
async fn json_answers_carry_every_output_with_depth_as_16_bit_png() {
    let scene = tessel_server::cli::DEFAULT_SCENE;
    let req = axum::http::Request::post("/v1/render")
        .header(header::CONTENT_TYPE, "application/json")
        .header(header::ACCEPT, "application/json")
        .body(axum::body::Body::from(scene))
        .unwrap();
    let (s, h, b) = send(state(), req).await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&b));
    assert_eq!(h[header::CONTENT_TYPE], "application/json");
    let doc: serde_json::Value = serde_json::from_slice(&b).unwrap();
    let keys: Vec<&String> = doc.as_object().unwrap().keys().collect();
    assert_eq!(keys, ["cube_faces", "depth", "final", "layers", "shadow_maps", "timings", "warnings"]);
    // The default scene's sun casts shadows: its map, 16-bit grey, checked below.
    let shadow_names: Vec<&String> = doc["shadow_maps"].as_object().unwrap().keys().collect();
    assert_eq!(shadow_names, ["light0"]);
    assert_eq!(doc["cube_faces"], serde_json::json!({}));
    assert_eq!(doc["warnings"], serde_json::json!([]));
    // The timings are the timings file's shape, for one frame.
    let t = &doc["timings"];
    assert_eq!(t["frames_ms"].as_array().unwrap().len(), 1);
    for k in ["median_ms", "min_ms", "max_ms"] {
        assert!(t[k].as_f64().unwrap() > 0.0, "{k}");
    }
    for pass in ["front", "back", "composite", "shadow:light0"] {
        assert!(t["passes_ms"][pass].is_number(), "{pass}: {t}");
    }
    assert_eq!((t["stats"]["width"].as_u64(), t["stats"]["height"].as_u64()), (Some(960), Some(540)));
    assert!(t["stats"]["triangles_in"].as_u64().unwrap() > 1000);

    // Against the same frame rendered in-process.
    let frame = render_in_process(scene);
    for layer in &frame.layers {
        let color = image::load_from_memory(&unbase64(&doc["layers"][&layer.name]["png_base64"])).unwrap();
        let want =
            tessel_core::output::encode::png(&layer.color, tessel_core::output::encode::Encoding8::Srgb)
                .unwrap();
        assert!(
            color.to_rgba8() == image::load_from_memory(&want).unwrap().to_rgba8(),
            "layer {}",
            layer.name
        );
        let d = &doc["depth"][&layer.name];
        assert_eq!((d["width"].as_u64(), d["height"].as_u64()), (Some(960), Some(540)));
        let depth = image::load_from_memory(&unbase64(&d["png_base64"])).unwrap();
        let image::DynamicImage::ImageLuma16(depth) = depth else { panic!("depth is not 16-bit grey") };
        let mut drawn = 0;
        for (q, z) in depth.as_raw().iter().zip(&layer.depth.depth) {
            assert_eq!(*q, (z.clamp(0.0, 1.0) as f64 * 65535.0).round() as u16);
            drawn += usize::from(*q < u16::MAX);
        }
        assert!(drawn > 1000, "layer {} has {drawn} drawn pixels", layer.name);
    }
    assert_eq!(doc["depth"].as_object().unwrap().len(), frame.layers.len());
    for map in &frame.shadow_maps {
        let d = &doc["shadow_maps"][&map.name];
        assert_eq!((d["width"].as_u64(), d["height"].as_u64()), (Some(2048), Some(2048)));
        let image::DynamicImage::ImageLuma16(depth) =
            image::load_from_memory(&unbase64(&d["png_base64"])).unwrap()
        else {
            panic!("a shadow map is not 16-bit grey")
        };
        let mut drawn = 0;
        for (q, z) in depth.as_raw().iter().zip(&map.depth.depth) {
            assert_eq!(*q, (z.clamp(0.0, 1.0) as f64 * 65535.0).round() as u16);
            drawn += usize::from(*q < u16::MAX);
        }
        assert!(drawn > 10_000, "shadow map {} has {drawn} drawn texels", map.name);
    }
    assert_eq!(frame.shadow_maps.len(), 1);
}

#[tokio::test]
async fn a_gltf_s_buffers_are_used_uploads_and_an_unused_upload_is_never_decoded() {
    // Box.gltf with its buffer moved out of its data: URI into an upload `box%20data.bin`.
    let gltf =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/gltf/Box.gltf")).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&gltf).unwrap();
    let uri = doc["buffers"][0]["uri"].as_str().unwrap().to_owned();
    let bin = unbase64(&serde_json::Value::String(uri.split_once(',').unwrap().1.to_owned()));
    doc["buffers"][0]["uri"] = "box%20data.bin".into();
    let gltf = serde_json::to_vec(&doc).unwrap();
    let scene = r#"{ "image": { "width": 32, "height": 32 }, "camera": { "eye": [2, 2, 3], "target": [0, 0, 0] },
                     "objects": [ { "gltf": "Box.gltf" } ] }"#;
    let garbage = b"not an image, and never decoded";
    let req = axum::http::Request::post("/v1/render")
        .header(header::ACCEPT, "application/json")
        .header(header::CONTENT_TYPE, multipart(&[]).0)
        .body(axum::body::Body::from(
            multipart(&[
                ("scene", scene.as_bytes()),
                ("Box.gltf", &gltf),
                ("box data.bin", &bin),
                ("unused.png", garbage),
            ])
            .1,
        ))
        .unwrap();
    let (s, _, b) = send(state(), req).await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&b));
    let doc: serde_json::Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(
        doc["warnings"],
        serde_json::json!(["upload `unused.png` is not used by the scene and was ignored"]),
        "the buffer is used, the garbage is ignored"
    );
    assert!(doc["timings"]["stats"]["triangles_in"].as_u64().unwrap() >= 12);
    // Without the buffer, the model's upload is missing: 404 naming it.
    let req = post_multipart("/v1/render", &[("scene", scene.as_bytes()), ("Box.gltf", &gltf)]);
    let (s, h, b) = send(state(), req).await;
    assert_eq!(s, StatusCode::NOT_FOUND, "{}", String::from_utf8_lossy(&b));
    assert!(problem(s, &h, &b)["detail"].as_str().unwrap().contains("box data.bin"));
}

/// A blocking HTTP client that reports every status (no error for 4xx/5xx).
fn agent() -> ureq::Agent {
    ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(Duration::from_secs(60)))
        .build()
        .into()
}

fn http(
    agent: &ureq::Agent,
    method: &str,
    url: &str,
    body: Option<&str>,
) -> Result<(u16, Vec<u8>), ureq::Error> {
    let mut resp = match body {
        Some(b) => agent.post(url).header("content-type", "application/json").send(b)?,
        None if method == "GET" => agent.get(url).call()?,
        None => unreachable!(),
    };
    let status = resp.status().as_u16();
    Ok((status, resp.body_mut().with_config().limit(256 << 20).read_to_vec()?))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_finishes_in_flight_renders_and_answers_503_meanwhile() {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let st = AppState::new(Limits::default(), 1, 2).with_drain(Duration::from_secs(3));
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(tessel_server::http::shutdown::serve_until(listener, st.clone(), async {
        let _ = stopped.await;
    }));
    let u = url.clone();
    let in_flight =
        tokio::task::spawn_blocking(move || http(&agent(), "POST", &format!("{u}/v1/render"), Some(SLOW)));
    wait_for(&st, "tessel_renders_running", 1.0).await;

    stop.send(()).unwrap();
    let t = Instant::now();
    while !st.shutdown().is_shutting_down() {
        assert!(t.elapsed() < Duration::from_secs(5));
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    // While it drains, new connections are answered 503, the health check first.
    let u = url.clone();
    let refused = tokio::task::spawn_blocking(move || {
        let a = agent();
        let health = http(&a, "GET", &format!("{u}/healthz"), None).unwrap();
        let render = http(&a, "POST", &format!("{u}/v1/render"), Some(SMALL)).unwrap();
        (health, render)
    })
    .await
    .unwrap();
    assert_eq!(refused.0.0, 503, "{}", String::from_utf8_lossy(&refused.0.1));
    assert_eq!(refused.1.0, 503, "{}", String::from_utf8_lossy(&refused.1.1));
    let p: serde_json::Value = serde_json::from_slice(&refused.1.1).unwrap();
    assert_eq!(p["title"], "Shutting down");

    // The render that was in flight completes normally.
    let (status, png) = in_flight.await.unwrap().expect("the in-flight request is answered");
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&png));
    let img = image::load_from_memory(&png).unwrap();
    assert_eq!((img.width(), img.height()), (2048, 2048));
    // Then the server returns, and takes no more connections.
    tokio::time::timeout(Duration::from_secs(30), server).await.expect("serve returns").unwrap().unwrap();
    let u = url.clone();
    let after = tokio::task::spawn_blocking(move || http(&agent(), "GET", &format!("{u}/healthz"), None))
        .await
        .unwrap();
    assert!(after.is_err(), "still accepting after shutdown: {after:?}");
}

/// `GET /readyz` on `url`: status and `Retry-After`.
fn ready(url: &str) -> (u16, Option<String>) {
    let r = agent().get(format!("{url}/readyz")).call().expect("readyz answers");
    (r.status().as_u16(), r.headers().get("retry-after").map(|v| v.to_str().unwrap().to_owned()))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn readyz_fails_while_the_queue_is_full_and_shutdown_refuses_what_waits_at_once() {
    use std::io::{Read, Write};
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let st = AppState::new(Limits::default(), 1, 2).with_drain(Duration::from_secs(2));
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(tessel_server::http::shutdown::serve_until(listener, st.clone(), async {
        let _ = stopped.await;
    }));
    let u = url.clone();
    assert_eq!(tokio::task::spawn_blocking(move || ready(&u)).await.unwrap(), (200, None));
    let post_slow = |url: &str| {
        let u = url.to_owned();
        tokio::task::spawn_blocking(move || http(&agent(), "POST", &format!("{u}/v1/render"), Some(SLOW)))
    };

    // One render on the one worker, one waiting: a queue place is still free.
    let running = post_slow(&url);
    wait_for(&st, "tessel_renders_running", 1.0).await;
    let queued = post_slow(&url);
    wait_for(&st, "tessel_queue_depth", 1.0).await;
    let u = url.clone();
    assert_eq!(tokio::task::spawn_blocking(move || ready(&u)).await.unwrap().0, 200);
    // An upload still sending its body holds no place: still ready.
    let addr = url.trim_start_matches("http://").to_owned();
    let uploading = tokio::task::spawn_blocking(move || {
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
        s.write_all(
            b"POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: 100000\r\n\r\n{ ",
        )
        .unwrap();
        let mut buf = [0u8; 256];
        let n = s.read(&mut buf).unwrap_or(0);
        String::from_utf8_lossy(&buf[..n]).into_owned()
    });
    wait_for(&st, "tessel_receiving_bytes", 100_000.0).await;
    let u = url.clone();
    assert_eq!(tokio::task::spawn_blocking(move || ready(&u)).await.unwrap().0, 200);
    // A second render waits in the last place: not ready.
    let queued_too = post_slow(&url);
    wait_for(&st, "tessel_queue_depth", 2.0).await;
    let u = url.clone();
    assert_eq!(tokio::task::spawn_blocking(move || ready(&u)).await.unwrap(), (503, Some("1".to_owned())));

    stop.send(()).unwrap();
    let t = Instant::now();
    // The waiting renders and the upload are answered 503 at once, long before the running one
    // ends.
    for waiting in [queued, queued_too] {
        let (status, body) = waiting.await.unwrap().expect("the queued request is answered");
        assert_eq!(status, 503, "{}", String::from_utf8_lossy(&body));
        let p: serde_json::Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(p["title"], "Shutting down");
    }
    let answer = uploading.await.unwrap();
    assert!(answer.starts_with("HTTP/1.1 503"), "{answer}");
    assert!(answer.to_ascii_lowercase().contains("connection: close"), "{answer}");
    assert!(t.elapsed() < Duration::from_secs(2), "{:?}", t.elapsed());
    // Readiness fails while it drains.
    let u = url.clone();
    assert_eq!(tokio::task::spawn_blocking(move || ready(&u)).await.unwrap().0, 503);
    // The running render finishes.
    let (status, png) = running.await.unwrap().expect("the running request is answered");
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&png));
    tokio::time::timeout(Duration::from_secs(30), server).await.expect("serve returns").unwrap().unwrap();
    let text = scrape(&st).await;
    let refused = sample(&text, r#"tessel_rejected_requests_total{reason="shutting_down"}"#).unwrap();
    // Two queued renders, the upload and the readiness check.
    assert_eq!(refused, 4.0, "{text}");
    assert_eq!(sample(&text, "tessel_receiving_bytes"), Some(0.0), "{text}");
    assert_eq!(sample(&text, "tessel_connections_open"), Some(0.0), "{text}");
}

#[tokio::test]
async fn a_json_answer_warns_of_what_a_model_asks_for_and_tessel_ignores() {
    // A triangle under a skin, using an extension Tessel does not implement.
    let model = r#"{ "asset": { "version": "2.0" }, "extensionsUsed": ["KHR_materials_sheen"],
      "buffers": [ { "byteLength": 36, "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA" } ],
      "bufferViews": [ { "buffer": 0, "byteLength": 36 } ],
      "accessors": [ { "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0] } ],
      "meshes": [ { "primitives": [ { "attributes": { "POSITION": 0 } } ] } ],
      "nodes": [ { "mesh": 0 }, {} ], "skins": [ { "joints": [1] } ], "scenes": [ { "nodes": [0, 1] } ], "scene": 0 }"#;
    let scene = r#"{ "image": { "width": 16, "height": 16 }, "objects": [ { "gltf": "glow.gltf" } ] }"#;
    let mut req =
        post_multipart("/v1/render", &[("scene", scene.as_bytes()), ("glow.gltf", model.as_bytes())]);
    req.headers_mut().insert(header::ACCEPT, "application/json".parse().unwrap());
    let (s, _, b) = send(state(), req).await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&b));
    let doc: serde_json::Value = serde_json::from_slice(&b).unwrap();
    let warnings: Vec<&str> =
        doc["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap()).collect();
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    assert!(warnings.iter().all(|w| w.starts_with("/objects/0/gltf: glow.gltf ")), "{warnings:?}");
    assert!(warnings.iter().any(|w| w.contains("KHR_materials_sheen")), "{warnings:?}");
    assert!(warnings.iter().any(|w| w.contains("skin")), "{warnings:?}");
}
