//! The HTTP service in-process (tower `oneshot`): routes, problem documents, status codes.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use tessel_core::Limits;
use tessel_server::http::AppState;

mod common;

use common::{SLOW, SMALL, multipart, post_json, render_in_process, send, state, unbase64};

fn problem(bytes: &[u8]) -> serde_json::Value {
    serde_json::from_slice(bytes).expect("a problem document")
}

#[tokio::test]
async fn the_index_page_renders_the_default_scene_through_the_api() {
    let (s, h, b) = send(state(), Request::get("/").body(Body::empty()).unwrap()).await;
    assert_eq!(s, StatusCode::OK);
    assert!(h[header::CONTENT_TYPE].to_str().unwrap().starts_with("text/html"));
    let page = String::from_utf8(b).unwrap();
    assert!(page.contains("/v1/scene/default") && page.contains("/v1/render"));
}

#[tokio::test]
async fn health_default_scene_and_schema() {
    let (s, _, b) = send(state(), Request::get("/healthz").body(Body::empty()).unwrap()).await;
    assert_eq!((s, b.as_slice()), (StatusCode::OK, b"ok".as_slice()));
    let (s, h, b) = send(state(), Request::get("/v1/scene/default").body(Body::empty()).unwrap()).await;
    assert_eq!(s, StatusCode::OK);
    assert_eq!(h[header::CONTENT_TYPE], "application/json");
    assert_eq!(b, tessel_server::cli::DEFAULT_SCENE.as_bytes());
    let (s, _, b) = send(state(), Request::get("/v1/schema").body(Body::empty()).unwrap()).await;
    assert_eq!(s, StatusCode::OK);
    let schema: serde_json::Value = serde_json::from_slice(&b).unwrap();
    assert!(schema["properties"]["objects"].is_object());
}

#[tokio::test]
async fn render_json_answers_a_png_with_server_timing() {
    let (s, h, b) = send(state(), post_json("/v1/render", SMALL)).await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&b));
    assert_eq!(h[header::CONTENT_TYPE], "image/png");
    let timing = h["server-timing"].to_str().unwrap();
    assert!(timing.contains("main;dur=") && timing.contains("composite;dur="), "{timing}");
    let img = image::load_from_memory(&b).unwrap();
    assert_eq!((img.width(), img.height()), (32, 24));
}

#[tokio::test]
async fn a_point_light_s_six_shadow_passes_have_six_timing_names() {
    // A light in the middle of a room (a box seen from inside, the camera's view wide enough
    // to see every wall but the one behind it, which the light's +z face sees in part) with a
    // crate in it (the room alone, convex, casts no shadow on itself): every cube face sees
    // something the camera sees.
    let scene = r#"{ "image": { "width": 32, "height": 24 },
        "camera": { "eye": [0, 0, 1.5], "target": [0, 0, -1], "up": [0, 1, 0], "fov_y": 120 },
        "lights": [ { "point": { "position": [0.1, 0.2, 0], "shadow": { "size": 16 } } } ],
        "materials": { "wall": { "cull": "none" } },
        "objects": [ { "mesh": { "box": { "size": [4, 4, 4] } }, "material": "wall" },
                     { "mesh": { "box": { "size": [0.3, 0.3, 0.3] } }, "transform": { "translate": [0.6, -0.5, -0.4] } } ] }"#;
    let (s, h, b) = send(state(), post_json("/v1/render", scene)).await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&b));
    let timing = h["server-timing"].to_str().unwrap();
    let mut names: Vec<&str> =
        timing.split(", ").filter_map(|m| m.split(';').next()).filter(|n| n.starts_with("shadow")).collect();
    names.sort();
    assert_eq!(
        names,
        [
            "shadow_light0_+x",
            "shadow_light0_+y",
            "shadow_light0_+z",
            "shadow_light0_-x",
            "shadow_light0_-y",
            "shadow_light0_-z"
        ],
        "{timing}"
    );
}

#[tokio::test]
async fn the_default_scene_renders_over_http_like_the_command_line() {
    let scene = tessel_server::cli::DEFAULT_SCENE;
    let req = Request::post("/v1/render")
        .header(header::CONTENT_TYPE, "application/json")
        .header(header::ACCEPT, "application/json")
        .body(Body::from(scene))
        .unwrap();
    let (s, _, b) = send(state(), req).await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&b));
    let doc: serde_json::Value = serde_json::from_slice(&b).unwrap();
    assert_eq!(doc["final"]["width"], 960);
    assert!(doc["layers"]["front"]["png_base64"].is_string() && doc["layers"]["back"].is_object());
    assert!(doc["timings"]["passes_ms"]["composite"].is_number());
    assert_eq!(doc["warnings"], serde_json::json!([]));
    // The same pixels as rendering in-process (what `tessel render` does).
    let png = unbase64(&doc["final"]["png_base64"]);
    let frame = render_in_process(scene);
    let direct =
        tessel_core::output::encode::png(&frame.image, tessel_core::output::encode::Encoding8::Srgb).unwrap();
    let (a, b) = (
        image::load_from_memory(&png).unwrap().to_rgba8(),
        image::load_from_memory(&direct).unwrap().to_rgba8(),
    );
    assert!(a == b, "HTTP and in-process renders differ");
}

#[tokio::test]
async fn multipart_uploads_are_used_and_unused_ones_warned() {
    let mut png = std::io::Cursor::new(Vec::new());
    image::RgbImage::from_pixel(4, 4, image::Rgb([255, 0, 0]))
        .write_to(&mut png, image::ImageFormat::Png)
        .unwrap();
    let scene = r#"{ "image": { "width": 16, "height": 16, "encoding": "linear" },
      "camera": { "eye": [0, 0, 2], "target": [0, 0, 0] },
      "materials": { "m": { "unlit": true, "texture": { "map": "red.png", "filter": "nearest" } } },
      "objects": [ { "mesh": { "plane": { "size": [4, 4] } }, "transform": { "rotate_x": 90 }, "material": "m" } ] }"#;
    let parts = [("scene", scene.as_bytes()), ("red.png", png.get_ref()), ("extra.png", png.get_ref())];
    let (doc, img) = render_parts(&parts).await;
    let warnings = doc["warnings"].as_array().unwrap();
    assert_eq!(warnings.len(), 1);
    assert!(warnings[0].as_str().unwrap().contains("extra.png"));
    assert_eq!(img.get_pixel(8, 8).0, [255, 0, 0]);
}

#[tokio::test]
async fn an_uploaded_lat_long_map_is_the_background_and_a_wrong_aspect_is_422() {
    // 8 × 4: the top half red, the bottom half blue.
    let sky =
        image::RgbImage::from_fn(
            8,
            4,
            |_, y| if y < 2 { image::Rgb([255, 0, 0]) } else { image::Rgb([0, 0, 255]) },
        );
    let mut png = std::io::Cursor::new(Vec::new());
    sky.write_to(&mut png, image::ImageFormat::Png).unwrap();
    let scene = r#"{ "image": { "width": 16, "height": 16, "encoding": "linear" },
      "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_y": 60 },
      "environment": { "latlong": "sky.png" },
      "objects": [ { "mesh": { "box": { "size": [0.1, 0.1, 0.1] } }, "transform": { "translate": [0, 0, 9] } } ] }"#;
    let (_, img) = render_parts(&[("scene", scene.as_bytes()), ("sky.png", png.get_ref())]).await;
    // Looking along −z at the horizon: red sky above, blue ground below.
    assert_eq!(img.get_pixel(8, 1).0, [255, 0, 0]);
    assert_eq!(img.get_pixel(8, 14).0, [0, 0, 255]);
    // The same image as a cube cross: not 4:3 or 3:4.
    let cross = scene.replace(r#""latlong": "sky.png""#, r#""cube": "sky.png""#);
    let (ct, body) = multipart(&[("scene", cross.as_bytes()), ("sky.png", png.get_ref())]);
    let req = Request::post("/v1/render").header(header::CONTENT_TYPE, ct).body(Body::from(body)).unwrap();
    let (s, _, b) = send(state(), req).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{}", String::from_utf8_lossy(&b));
    assert_eq!(problem(&b)["pointer"], "/environment/cube");
}

/// Renders a multipart request of `parts` with a JSON answer (asserting 200): the answer and
/// its final image.
async fn render_parts(parts: &[(&str, &[u8])]) -> (serde_json::Value, image::RgbImage) {
    let (ct, body) = multipart(parts);
    let req = Request::post("/v1/render")
        .header(header::CONTENT_TYPE, ct)
        .header(header::ACCEPT, "application/json")
        .body(Body::from(body))
        .unwrap();
    let (s, _, b) = send(state(), req).await;
    assert_eq!(s, StatusCode::OK, "{}", String::from_utf8_lossy(&b));
    let doc: serde_json::Value = serde_json::from_slice(&b).unwrap();
    use base64::Engine as _;
    let png = base64::engine::general_purpose::STANDARD
        .decode(doc["final"]["png_base64"].as_str().unwrap())
        .unwrap();
    let img = image::load_from_memory(&png).unwrap().to_rgb8();
    (doc, img)
}

#[tokio::test]
async fn every_error_is_a_problem_document_with_its_status() {
    let cases: Vec<(Request<Body>, StatusCode, Option<&str>)> = vec![
        (post_json("/v1/render", "{ not json"), StatusCode::BAD_REQUEST, None),
        (
            post_json("/v1/render", r#"{ "objects": [], "frobnicate": 1 }"#),
            StatusCode::UNPROCESSABLE_ENTITY,
            Some(""),
        ),
        (
            post_json("/v1/render", r#"{ "image": { "width": 100000, "height": 100000 }, "objects": [] }"#),
            StatusCode::UNPROCESSABLE_ENTITY,
            Some("/image/width"),
        ),
        (
            post_json(
                "/v1/render",
                r#"{ "materials": { "m": { "texture": { "map": "nope.png" } } },
                     "objects": [ { "mesh": { "box": {} }, "material": "m" } ] }"#,
            ),
            StatusCode::NOT_FOUND,
            Some("/materials/m/texture/map"),
        ),
        (
            post_json("/v1/validate", r#"{ "camera": { "fov_y": 180 }, "objects": [] }"#),
            StatusCode::UNPROCESSABLE_ENTITY,
            Some("/camera/fov_y"),
        ),
    ];
    for (req, status, pointer) in cases {
        let (s, h, b) = send(state(), req).await;
        assert_eq!(s, status, "{}", String::from_utf8_lossy(&b));
        assert_eq!(h[header::CONTENT_TYPE], "application/problem+json");
        let p = problem(&b);
        assert_eq!(p["status"], status.as_u16());
        assert!(p["detail"].as_str().is_some_and(|d| !d.is_empty()));
        if let Some(ptr) = pointer.filter(|p| !p.is_empty()) {
            assert_eq!(p["pointer"], ptr, "{p}");
        }
    }
    // A multipart body without a scene part, and an upload of a format no decoder takes.
    let (ct, body) = multipart(&[("x.png", b"hello")]);
    let req = Request::post("/v1/render").header(header::CONTENT_TYPE, ct).body(Body::from(body)).unwrap();
    assert_eq!(send(state(), req).await.0, StatusCode::BAD_REQUEST);
    let scene = r#"{ "materials": { "m": { "texture": { "map": "x.png" } } },
                     "objects": [ { "mesh": { "box": {} }, "material": "m" } ] }"#;
    let (ct, body) = multipart(&[("scene", scene.as_bytes()), ("x.png", b"hello, not a png")]);
    let req = Request::post("/v1/render").header(header::CONTENT_TYPE, ct).body(Body::from(body)).unwrap();
    let (s, _, b) = send(state(), req).await;
    assert_eq!(s, StatusCode::UNSUPPORTED_MEDIA_TYPE, "{}", String::from_utf8_lossy(&b));
    // Validate answers ok for a good scene.
    let (s, _, b) = send(state(), post_json("/v1/validate", SMALL)).await;
    assert_eq!((s, b.as_slice()), (StatusCode::OK, br#"{"ok":true}"#.as_slice()));
}

#[tokio::test]
async fn a_render_over_its_time_budget_is_503() {
    let limits = Limits { render_time: std::time::Duration::from_millis(1), ..Limits::default() };
    let st = AppState::new(limits, 1, 1);
    let scene = r#"{ "image": { "width": 1024, "height": 1024, "samples": 16 },
      "objects": [ { "mesh": { "sphere": { "radius": 1, "segments": 512, "rings": 256 } }, "transform": { "translate": [0, 0, -3] } } ] }"#;
    let (s, _, b) = send(st, post_json("/v1/render", scene)).await;
    assert_eq!(s, StatusCode::SERVICE_UNAVAILABLE, "{}", String::from_utf8_lossy(&b));
    assert_eq!(problem(&b)["status"], 503);
}

#[tokio::test]
async fn a_full_queue_is_429_with_retry_after_at_once() {
    // One worker and no queue: while one render runs, the next request is one too many.
    let st = AppState::new(Limits::default(), 1, 0);
    let held = st.clone();
    // Occupy the one admission slot with a slow render, then ask again.
    let first = tokio::spawn(async move { send(held, post_json("/v1/render", SLOW)).await.0 });
    tokio::time::sleep(std::time::Duration::from_millis(200)).await;
    let t = std::time::Instant::now();
    let (s, h, b) = send(st, post_json("/v1/render", SMALL)).await;
    assert_eq!(s, StatusCode::TOO_MANY_REQUESTS, "{}", String::from_utf8_lossy(&b));
    assert!(t.elapsed() < std::time::Duration::from_millis(500), "429 must be immediate: {:?}", t.elapsed());
    assert_eq!(h[header::RETRY_AFTER], "1");
    assert_eq!(first.await.unwrap(), StatusCode::OK);
}

#[tokio::test]
async fn a_client_that_disconnects_frees_its_worker() {
    let st = AppState::new(Limits::default(), 1, 0);
    let held = st.clone();
    let first = tokio::spawn(async move { send(held, post_json("/v1/render", SLOW)).await });
    tokio::time::sleep(std::time::Duration::from_millis(300)).await;
    // While it renders, the one worker is taken.
    assert_eq!(send(st.clone(), post_json("/v1/render", SMALL)).await.0, StatusCode::TOO_MANY_REQUESTS);
    // The client goes away: its future is dropped, which cancels the render.
    first.abort();
    let t = std::time::Instant::now();
    loop {
        let (s, _, _) = send(st.clone(), post_json("/v1/render", SMALL)).await;
        if s == StatusCode::OK {
            break;
        }
        assert_eq!(s, StatusCode::TOO_MANY_REQUESTS);
        assert!(t.elapsed() < std::time::Duration::from_secs(5), "the worker was not freed");
        tokio::time::sleep(std::time::Duration::from_millis(10)).await;
    }
    // Measured: a few ms to a few tens of ms (one tile's work, at most one pass's setup).
    println!("worker freed {:?} after the disconnect", t.elapsed());
}

/// An uploaded height map bumps a lit plane over HTTP: the answer differs from the same scene
/// without the bump, and a 16-bit PNG height map is read as data (not sRGB-decoded).
#[tokio::test]
async fn an_uploaded_bump_map_changes_the_lit_image() {
    let scene = |bump: &str| {
        format!(
            r#"{{ "image": {{ "width": 16, "height": 16, "encoding": "linear" }},
              "camera": {{ "eye": [0, 3, 0], "target": [0, 0, 0], "up": [0, 0, -1] }},
              "lights": [ {{ "directional": {{ "direction": [-1, -1, 0], "intensity": 1 }} }} ],
              "ambient": [0, 0, 0],
              "materials": {{ "m": {{ "specular": 0 {bump} }} }},
              "objects": [ {{ "mesh": {{ "plane": {{ "size": [2, 2] }} }}, "material": "m" }} ] }}"#
        )
    };
    let centre = |scene: String| async move {
        let (_, img) = render_parts(&[("scene", scene.as_bytes()), ("ramp.png", png_bytes())]).await;
        img.get_pixel(8, 8).0[0]
    };
    /// A 16-bit ramp along x, texel i of 32 at height i / 31.
    fn png_bytes() -> &'static [u8] {
        static PNG: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
        PNG.get_or_init(|| {
            let ramp = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(32, 4, |x, _| {
                image::Luma([(x * 65535 / 31) as u16])
            });
            let mut png = std::io::Cursor::new(Vec::new());
            ramp.write_to(&mut png, image::ImageFormat::Png).unwrap();
            png.into_inner()
        })
    }
    let plain = centre(scene("")).await;
    let bumped = centre(scene(
        r#", "bump": { "height": "ramp.png", "scale": 1, "filter": "bilinear", "wrap": "clamp" }"#,
    ))
    .await;
    // Lambert with the light from (1, 1, 0)/√2: flat, cos 45° (0.707 → 180 of 255). The ramp
    // rises 1/31 a texel, 32/31 per unit of u, 16/31 per unit of x (u = (x + 1)/2): the normal
    // (−16/31, 1, 0) normalised, lit at 0.304 → 78.
    assert!((i32::from(plain) - 180).abs() <= 1, "flat {plain}");
    assert!((i32::from(bumped) - 78).abs() <= 1, "bumped {bumped}");
}

#[tokio::test]
async fn an_uploaded_displacement_map_is_tessellated_and_its_limit_is_a_422_at_the_object() {
    let grey = common::png(4, 4, [128, 128, 128]);
    let scene = |displacement: &str| {
        format!(
            r#"{{ "image": {{ "width": 48, "height": 48 }},
              "camera": {{ "eye": [0, 0, 3], "target": [0, 0, 0] }},
              "materials": {{ "m": {{ "displacement": {displacement} }} }},
              "objects": [ {{ "mesh": {{ "sphere": {{ "radius": 1, "segments": 64, "rings": 32 }} }}, "material": "m" }} ] }}"#
        )
    };
    let fine = scene(r#"{ "map": "h.png", "scale": 0.2, "max_edge_px": 2 }"#);
    let (doc, _) = render_parts(&[("scene", fine.as_bytes()), ("h.png", grey.as_slice())]).await;
    let made = doc["timings"]["stats"]["tessellated_triangles"].as_u64().unwrap();
    assert!(made > 3968, "{made} triangles from the sphere's 3968");
    // Level 8: 3968 · 4⁸ = 260 M triangles, refused before anything is made, at the object.
    let (ct, body) = multipart(&[
        ("scene", scene(r#"{ "map": "h.png", "scale": 0.2, "level": 8 }"#).as_bytes()),
        ("h.png", grey.as_slice()),
    ]);
    let req = Request::post("/v1/render").header(header::CONTENT_TYPE, ct).body(Body::from(body)).unwrap();
    let (s, _, b) = send(state(), req).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{}", String::from_utf8_lossy(&b));
    let p = problem(&b);
    assert_eq!(p["pointer"], "/objects/0", "{p}");
    assert!(p["detail"].as_str().unwrap().contains("260046848"), "{p}");
}
