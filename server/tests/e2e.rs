//! End to end: the real `tessel` binary serving on a free loopback port, driven over HTTP like
//! `curl` would, its images checked against `tessel render` of the same scene run as a
//! subprocess.

mod common;

use std::time::{Duration, Instant};

use common::binary::*;
use common::{SLOW, unbase64};
use ureq::unversioned::multipart::Form;

fn rgba(bytes: &[u8]) -> image::RgbaImage {
    image::load_from_memory(bytes).expect("a decodable image").to_rgba8()
}

/// The fixture of `fixtures/http/`: a PNG (`label.png`), an EXR (`ramp.exr`) and a GLB
/// (`BoxTextured.glb`), as `curl -F scene=@scene.json -F label.png=@label.png ...` sends them.
fn fixture_form() -> Form<'static> {
    let dir = fixtures().join("http");
    let mut form = Form::new();
    for name in ["scene", "label.png", "ramp.exr", "BoxTextured.glb"] {
        let file = if name == "scene" { "scene.json" } else { name };
        form = form.file(name, dir.join(file)).expect("the fixture is there");
    }
    form
}

#[test]
fn the_default_scene_over_http_is_the_image_tessel_render_makes() {
    let server = Server::start(&[]);
    let scene = std::fs::read(fixtures().join("default/scene.json")).unwrap();
    // As `curl -F scene=@fixtures/default/scene.json URL/v1/render -o out.png` sends it: the
    // embedded default assets need no upload.
    let form = Form::new().file("scene", fixtures().join("default/scene.json")).unwrap();
    let a = answer(agent().post(format!("{}/v1/render", server.url)).send(form).unwrap());
    assert_eq!(a.status, 200, "{}", String::from_utf8_lossy(&a.body));
    assert_eq!(a.content_type, "image/png");
    // And as plain JSON.
    let j = answer(
        agent()
            .post(format!("{}/v1/render", server.url))
            .header("content-type", "application/json")
            .send(&scene[..])
            .unwrap(),
    );
    assert_eq!(j.status, 200);
    let scratch = Scratch::new("e2e-default");
    let out = scratch.0.join("default.png");
    cli_render(&fixtures().join("default/scene.json"), &out, &[]);
    let cli = rgba(&std::fs::read(&out).unwrap());
    assert_eq!(cli.dimensions(), (960, 540));
    assert!(rgba(&a.body) == cli, "multipart render differs from tessel render");
    assert!(rgba(&j.body) == cli, "JSON render differs from tessel render");
}

#[test]
fn png_exr_and_glb_uploads_render_as_tessel_render_renders_them() {
    let server = Server::start(&[]);
    let scratch = Scratch::new("e2e-uploads");
    let scene = fixtures().join("http/scene.json");
    let url = format!("{}/v1/render", server.url);

    // PNG: pixel-identical to the command line's.
    let png = answer(agent().post(&url).send(fixture_form()).unwrap());
    assert_eq!(png.status, 200, "{}", String::from_utf8_lossy(&png.body));
    assert_eq!(png.content_type, "image/png");
    let out = scratch.0.join("out.png");
    cli_render(&scene, &out, &["--outputs", scratch.0.join("outputs").to_str().unwrap()]);
    let cli = rgba(&std::fs::read(&out).unwrap());
    assert_eq!(cli.dimensions(), (320, 240));
    assert!(rgba(&png.body) == cli, "HTTP and tessel render differ");
    // The uploads are in the picture: without the EXR the floor is untextured, without the GLB
    // there is no crate; each missing upload is a 404 naming it.
    for (missing, pointer) in
        [("ramp.exr", "/materials/floor/texture/map"), ("BoxTextured.glb", "/objects/1/gltf")]
    {
        let dir = fixtures().join("http");
        let mut form = Form::new().file("scene", dir.join("scene.json")).unwrap();
        for name in ["label.png", "ramp.exr", "BoxTextured.glb"].into_iter().filter(|n| *n != missing) {
            form = form.file(name, dir.join(name)).unwrap();
        }
        let a = answer(agent().post(&url).send(form).unwrap());
        assert_eq!(a.status, 404, "{}", String::from_utf8_lossy(&a.body));
        assert_eq!(a.content_type, "application/problem+json");
        let p: serde_json::Value = serde_json::from_slice(&a.body).unwrap();
        assert!(p["detail"].as_str().unwrap().contains(missing), "{p}");
        assert_eq!(p["pointer"], pointer);
    }

    // EXR: byte-identical to the command line's.
    let exr = answer(agent().post(&url).header("accept", "image/x-exr").send(fixture_form()).unwrap());
    assert_eq!((exr.status, exr.content_type.as_str()), (200, "image/x-exr"));
    let out_exr = scratch.0.join("out.exr");
    cli_render(&scene, &out_exr, &[]);
    assert!(exr.body == std::fs::read(&out_exr).unwrap(), "the EXR answers differ");

    // JSON: every output; the layers are the command line's `--outputs` layers.
    let form = fixture_form().file("spare.png", fixtures().join("http/label.png")).unwrap();
    let j = answer(agent().post(&url).header("accept", "application/json").send(form).unwrap());
    assert_eq!((j.status, j.content_type.as_str()), (200, "application/json"));
    let doc: serde_json::Value = serde_json::from_slice(&j.body).unwrap();
    assert!(rgba(&unbase64(&doc["final"]["png_base64"])) == cli);
    for layer in ["front", "back"] {
        let want = rgba(&std::fs::read(scratch.0.join(format!("outputs/layer_{layer}.png"))).unwrap());
        assert!(rgba(&unbase64(&doc["layers"][layer]["png_base64"])) == want, "layer {layer}");
        let depth = image::load_from_memory(&unbase64(&doc["depth"][layer]["png_base64"])).unwrap();
        assert!(matches!(depth, image::DynamicImage::ImageLuma16(_)), "depth {layer} is 16-bit grey");
        assert_eq!((depth.width(), depth.height()), (320, 240));
    }
    assert_eq!(doc["shadow_maps"], serde_json::json!({}));
    assert_eq!(doc["cube_faces"], serde_json::json!({}));
    assert!(doc["timings"]["passes_ms"]["composite"].is_number());
    assert_eq!(
        doc["warnings"],
        serde_json::json!(["upload `spare.png` is not used by the scene and was ignored"])
    );

    // The request log has one line per request with its pixels.
    let log = server.log_with("route=/v1/render", 5);
    let renders: Vec<&str> = log.lines().filter(|l| l.contains("route=/v1/render")).collect();
    assert_eq!(renders.len(), 5, "{log}");
    assert!(renders[0].contains("status=200") && renders[0].contains("pixels=76800"), "{}", renders[0]);
    assert!(renders[1].contains("status=404") && renders[1].contains("pixels=0"), "{}", renders[1]);
}

/// Polls `/metrics` until `key` reads `want`.
fn wait_metric(url: &str, key: &str, want: &str, limit: Duration) -> Duration {
    let t = Instant::now();
    loop {
        let m = answer(agent().get(format!("{url}/metrics")).call().unwrap());
        let text = String::from_utf8(m.body).unwrap();
        if text.lines().any(|l| l == format!("{key} {want}")) {
            return t.elapsed();
        }
        assert!(t.elapsed() < limit, "{key} never read {want}:\n{text}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_client_that_disconnects_frees_its_worker_over_a_real_socket() {
    let server = Server::start(&["--workers", "1", "--queue", "0"]);
    let url = server.url.clone();
    // A client that gives up after 400 ms and closes its connection mid-render.
    let impatient: ureq::Agent =
        ureq::Agent::config_builder().timeout_global(Some(Duration::from_millis(400))).build().into();
    let t = Instant::now();
    let r = impatient.post(format!("{url}/v1/render")).header("content-type", "application/json").send(SLOW);
    assert!(r.is_err(), "the render finished within 400 ms: it cannot show the disconnect");
    let gave_up = t.elapsed();
    let freed = wait_metric(&url, "tessel_renders_running", "0", Duration::from_secs(10));
    println!("worker freed {freed:?} after the client closed its connection (at {gave_up:?})");
    assert!(freed < Duration::from_secs(2), "{freed:?}");
    // The next request renders normally.
    let a = answer(
        agent()
            .post(format!("{url}/v1/render"))
            .header("content-type", "application/json")
            .send(SMALL)
            .unwrap(),
    );
    assert_eq!(a.status, 200);
    let log = server.log_with("status=499", 1);
    assert!(log.contains("status=499"), "{log}");
}

const SMALL: &str = r#"{ "image": { "width": 32, "height": 24 },
  "objects": [ { "mesh": { "sphere": { "radius": 1 } }, "transform": { "translate": [0, 0, -4] } } ] }"#;

const MEDIUM: &str = r#"{ "image": { "width": 2048, "height": 2048, "samples": 16 },
  "objects": [ { "mesh": { "sphere": { "radius": 1, "segments": 256, "rings": 128 } }, "transform": { "translate": [0, 0, -3] } } ] }"#;

#[test]
fn sigterm_finishes_the_in_flight_render_then_exits_0() {
    let mut server = Server::start(&["--workers", "1"]);
    let url = server.url.clone();
    let u = url.clone();
    let in_flight = std::thread::spawn(move || {
        answer(
            agent()
                .post(format!("{u}/v1/render"))
                .header("content-type", "application/json")
                .send(MEDIUM)
                .unwrap(),
        )
    });
    wait_metric(&url, "tessel_renders_running", "1", Duration::from_secs(20));
    server.terminate();
    let a = in_flight.join().unwrap();
    assert_eq!(a.status, 200, "{}", String::from_utf8_lossy(&a.body));
    assert_eq!(rgba(&a.body).dimensions(), (2048, 2048));
    let status = server.wait_exit(Duration::from_secs(30));
    assert!(status.success(), "exit {status:?}; log:\n{}", server.log());
    let log = server.log_with("shutting down", 1);
    assert!(log.contains("shutting down"), "{log}");
    // Nothing listens any more.
    assert!(agent().get(format!("{url}/healthz")).call().is_err());
}

#[test]
fn flags_and_environment_variables_set_the_limits() {
    let server = Server::start_with_env(
        &["--max-width", "64", "--max-body-bytes", "4096", "--render-time-secs", "0.001"],
        &[("TESSEL_MAX_PARTS", "2"), ("TESSEL_MAX_SAMPLES", "4")],
    );
    let url = format!("{}/v1/render", server.url);
    let json = |body: &str| {
        let a = answer(agent().post(&url).header("content-type", "application/json").send(body).unwrap());
        let p: serde_json::Value = serde_json::from_slice(&a.body).unwrap_or_default();
        (a.status, p)
    };
    let (s, p) = json(r#"{ "image": { "width": 65, "height": 8 }, "objects": [] }"#);
    assert_eq!((s, p["pointer"].as_str()), (422, Some("/image/width")), "{p}");
    let (s, p) = json(r#"{ "image": { "width": 8, "height": 8, "samples": 9 }, "objects": [] }"#);
    assert_eq!((s, p["pointer"].as_str()), (422, Some("/image/samples")), "{p}");
    let (s, p) = json(&format!("{{ {} }}", " ".repeat(5000)));
    assert_eq!(s, 413, "{p}");
    let busy = r#"{ "image": { "width": 64, "height": 64, "samples": 4 },
      "objects": [ { "mesh": { "sphere": { "segments": 512, "rings": 256 } }, "transform": { "translate": [0, 0, -3] } } ] }"#;
    let (s, p) = json(busy);
    assert_eq!(s, 503, "a render of a 1 ms budget: {p}");
    let form = Form::new()
        .part("scene", ureq::unversioned::multipart::Part::text(SMALL))
        .text("a", "1")
        .text("b", "2");
    let a = answer(agent().post(&url).send(form).unwrap());
    assert_eq!(a.status, 413, "{}", String::from_utf8_lossy(&a.body));
    assert!(String::from_utf8_lossy(&a.body).contains("more than 2 parts"));
    // A budget that is no duration is a usage error.
    let o = tessel().args(["serve", "--addr", "127.0.0.1:0", "--render-time-secs", "0"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_refused_upload_still_being_sent_reads_its_429_not_a_reset() {
    use std::io::{Read, Write};
    let server = Server::start(&["--workers", "1", "--queue", "0"]);
    let url = server.url.clone();
    let u = url.clone();
    let busy = std::thread::spawn(move || {
        answer(
            agent()
                .post(format!("{u}/v1/render"))
                .header("content-type", "application/json")
                .send(SLOW)
                .unwrap(),
        )
    });
    wait_metric(&url, "tessel_renders_running", "1", Duration::from_secs(20));
    // A client that sends its head, then its body a moment later (a slow uplink): the refusal
    // is decided on the head, but is sent once the body is in, so the client reads it instead
    // of a connection reset by its late writes.
    let addr = url.trim_start_matches("http://");
    let body = format!("{SMALL}{}", " ".repeat(16 << 10));
    for _ in 0..3 {
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let head = format!(
            "POST /v1/render HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\nConnection: close\r\nContent-Length: {}\r\n\r\n",
            body.len()
        );
        s.write_all(head.as_bytes()).unwrap();
        std::thread::sleep(Duration::from_millis(300));
        // In two writes, as a client on a slow link does; a write that fails is a failed
        // request for most clients (they never read the answer).
        let (a, b) = body.as_bytes().split_at(body.len() / 2);
        s.write_all(a).expect("the first half of the body is sent");
        std::thread::sleep(Duration::from_millis(100));
        s.write_all(b).expect("the second half of the body is sent");
        let mut answer = Vec::new();
        if let Err(e) = s.read_to_end(&mut answer) {
            panic!("reading the answer: {e} (got {:?})", String::from_utf8_lossy(&answer));
        }
        let text = String::from_utf8_lossy(&answer);
        assert!(text.starts_with("HTTP/1.1 429"), "{text}");
    }
    assert_eq!(busy.join().unwrap().status, 200);
}

/// Every `tessel serve` flag with its variable, as its `--help` lists them.
fn serve_flags() -> Vec<(String, String)> {
    let o = tessel().args(["serve", "--help"]).output().unwrap();
    assert!(o.status.success());
    let help = String::from_utf8(o.stdout).unwrap();
    // clap prints `--flag <VALUE>` on one line and `[env: NAME=]` at the end of its text.
    let mut flags = Vec::new();
    let mut current: Option<String> = None;
    for line in help.lines() {
        let t = line.trim_start();
        if let Some(rest) = t.strip_prefix("--") {
            current = Some(format!("--{}", rest.split([' ', '=']).next().unwrap()));
        }
        if let (Some(flag), Some(at)) = (&current, t.find("[env: ")) {
            let var = t[at + 6..].split(['=', ']']).next().unwrap().to_owned();
            flags.push((flag.clone(), var));
            current = None;
        }
    }
    flags
}

#[test]
fn every_serve_flag_is_in_deploy_md_with_its_variable_and_every_row_is_a_flag() {
    let flags = serve_flags();
    assert!(flags.len() >= 24, "{flags:?}");
    let deploy = std::fs::read_to_string(fixtures().join("../DEPLOY.md")).unwrap();
    let rows: Vec<(String, String)> = deploy
        .lines()
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let flag = cells.get(1)?.strip_prefix('`')?.strip_suffix('`')?;
            let var = cells.get(2)?.strip_prefix('`')?.strip_suffix('`')?;
            (flag.starts_with("--") && var.starts_with("TESSEL_")).then(|| (flag.to_owned(), var.to_owned()))
        })
        .collect();
    for f in &flags {
        assert!(rows.contains(f), "{f:?} is a flag of `tessel serve` but not a row of DEPLOY.md's table");
    }
    for r in &rows {
        assert!(flags.contains(r), "DEPLOY.md lists {r:?}, which `tessel serve` does not take");
    }
}

#[test]
fn connection_and_body_settings_that_cannot_work_are_usage_errors() {
    for args in [
        &["--header-timeout-secs", "0"][..],
        &["--idle-timeout-secs", "-1"],
        &["--body-timeout-secs", "nan"],
        &["--max-connections", "0"],
        // A budget smaller than the largest body could never receive it.
        &["--max-body-bytes", "2048", "--receive-budget-bytes", "1024"],
    ] {
        let o = tessel().args(["serve", "--addr", "127.0.0.1:0"]).args(args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
}
