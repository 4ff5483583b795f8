//! The preview run headless through egui_kittest against the real service, in-process on a
//! loopback port: widgets are found by their labels, the scene is edited through its editor,
//! Render is pressed, and the image, the timings and the errors are read back from the UI.
#![cfg(not(target_arch = "wasm32"))]

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT as _, Queryable};
use tessel_preview::api::Service;
use tessel_preview::scene::Validation;
use tessel_preview::{Config, Mode, PreviewApp};

/// Serves the service on a loopback port for the rest of the test process.
fn service(workers: usize, queue: usize) -> SocketAddr {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
        rt.block_on(async move {
            let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
            tx.send(listener.local_addr().unwrap()).unwrap();
            let state = tessel_server::http::AppState::new(tessel_core::Limits::default(), workers, queue);
            axum::serve(listener, tessel_server::http::app(state)).await.unwrap();
        });
    });
    rx.recv().unwrap()
}

fn harness(addr: SocketAddr, load_default: bool) -> Harness<'static, PreviewApp> {
    let app = PreviewApp::new(Config { service: Service::new(format!("http://{addr}")), load_default });
    let mut h = Harness::builder()
        .with_size(eframe::egui::vec2(1400.0, 900.0))
        .build_ui_state(|ui: &mut eframe::egui::Ui, app: &mut PreviewApp| app.show(ui), app);
    h.step();
    h
}

/// Steps the UI until `done` holds (real time passes: requests run on their own threads).
fn wait_for(h: &mut Harness<'_, PreviewApp>, what: &str, done: impl Fn(&Harness<'_, PreviewApp>) -> bool) {
    let start = Instant::now();
    while !done(h) {
        assert!(start.elapsed() < Duration::from_secs(90), "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(15));
        h.step();
    }
    h.step();
}

const SMALL: &str = r#"{ "image": { "width": 32, "height": 24 },
  "objects": [ { "mesh": { "sphere": { "radius": 1 } }, "transform": { "translate": [0, 0, -4] } } ] }"#;

/// Replaces the editor's text the way a screen reader (or a paste over a selection) does.
fn edit_scene(h: &mut Harness<'_, PreviewApp>, text: &str) {
    let editor = h.get_by_label("Scene JSON");
    editor.focus();
    h.step();
    h.get_by_label("Scene JSON").set_text_value_accesskit(text);
    h.step();
    h.step();
    assert_eq!(h.state().scene.text, text, "the editor took the new text");
}

#[test]
fn the_default_scene_loads_renders_and_shows_its_outputs_and_timings() {
    let addr = service(2, 4);
    let mut h = harness(addr, true);
    wait_for(&mut h, "the first render", |h| h.state().render.answer.is_some());
    // The final image, full size, and a tab for every layer the answer carries.
    h.get_by_label("final image, 960×540 pixels");
    h.get_by_label("layer front");
    h.get_by_label("layer back").click();
    h.step();
    h.step();
    h.get_by_label("layer back image, 960×540 pixels");
    // The timings per pass, in the service's order, summed in the summary line.
    let node = h.get_by_label_contains("render: ");
    let summary = node.accesskit_node().label().or_else(|| node.value()).unwrap_or_default();
    assert!(summary.contains("composite") && summary.contains(" ms in all ("), "{summary}");
    let answer = h.state().render.answer.as_ref().unwrap();
    assert!(answer.passes.len() >= 2 && answer.total_ms() > 0.0);
    assert_eq!(answer.passes.last().unwrap().name, "composite", "the composite runs last");
    // The picture is the scene, not a blank: many distinct colours.
    let img = &answer.final_image().unwrap().image;
    let distinct: std::collections::HashSet<[u8; 4]> = (0..img.height)
        .step_by(7)
        .flat_map(|y| (0..img.width).step_by(7).map(move |x| (x, y)))
        .map(|(x, y)| img.pixel(x, y))
        .collect();
    assert!(distinct.len() > 200, "only {} colours", distinct.len());
    assert!(h.query_by_label_contains("Rendered 960×540 in").is_some());
}

#[test]
fn editing_the_scene_validates_and_re_renders_and_an_invalid_one_shows_its_error_at_its_line() {
    let addr = service(2, 4);
    let mut h = harness(addr, false);
    edit_scene(&mut h, SMALL);
    wait_for(&mut h, "the re-render of the edit", |h| {
        h.state().render.answer.as_ref().and_then(|a| a.final_image()).is_some_and(|f| f.image.width == 32)
    });
    h.get_by_label("final image, 32×24 pixels");
    h.get_by_label("The scene is valid");

    // Width 0, on the second line: the service's pointer lands on it.
    let bad = "{ \"objects\": [],\n  \"image\": { \"width\": 0, \"height\": 24 } }";
    edit_scene(&mut h, bad);
    wait_for(&mut h, "the validation error", |h| {
        matches!(h.state().scene.validation, Validation::Invalid(_))
    });
    h.get_by_label("422 Invalid scene");
    h.get_by_label("at /image/width (line 2)");
    h.get_by_label_contains("must be at least 1");
    // The invalid edit did not re-render: the last good image stays.
    assert_eq!(h.state().render.answer.as_ref().unwrap().final_image().unwrap().image.width, 32);

    // Pressing Render anyway shows the service's refusal in the view, above the last image.
    h.get_by_label("Render").click();
    h.step();
    assert!(h.state().rendering());
    wait_for(&mut h, "the refused render", |h| h.state().render.error.is_some() && !h.state().rendering());
    h.get_by_label("The last render failed (showing the one before)");
    assert!(h.state().render.error.as_ref().unwrap().to_string().contains("422 Invalid scene"));

    // A syntax error is placed without a round trip.
    edit_scene(&mut h, "{\n  \"image\": { \"width\": 10,, }\n}");
    h.get_by_label("JSON syntax");
    h.get_by_label_contains("at line 2, column");
}

#[test]
fn a_missing_upload_and_an_unreachable_service_are_readable_messages() {
    let addr = service(2, 4);
    let mut h = harness(addr, false);
    h.state_mut().auto_render = false;
    let scene = r#"{ "image": { "width": 8, "height": 8 },
      "materials": { "m": { "texture": { "map": "wall.png" } } },
      "objects": [ { "mesh": { "plane": { "size": [1, 1] } }, "material": "m" } ] }"#;
    edit_scene(&mut h, scene);
    wait_for(&mut h, "the missing upload", |h| matches!(h.state().scene.validation, Validation::Invalid(_)));
    h.get_by_label("404 Missing upload");
    h.get_by_label_contains("wall.png");
    h.get_by_label("Render").click();
    h.step();
    wait_for(&mut h, "the failed render", |h| h.state().render.error.is_some());
    h.get_by_label("The render failed");

    // Nothing listens on this port any more.
    let closed = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap();
    let mut h = harness(closed, true);
    wait_for(&mut h, "the load error", |h| h.state().load_error.is_some());
    h.get_by_label("Cannot load the default scene");
    h.get_by_label_contains("The service cannot be reached");
    h.get_by_label("Retry");
}

#[test]
fn compare_renders_two_variants_with_their_difference_and_timings() {
    let addr = service(2, 4);
    let mut h = harness(addr, false);
    edit_scene(&mut h, SMALL);
    wait_for(&mut h, "the render", |h| h.state().render.answer.is_some());
    h.get_by_label("Compare").click();
    h.step();
    assert_eq!(h.state().mode, Mode::Compare);
    wait_for(&mut h, "both variants", |h| h.state().compare.answers().iter().all(|a| a.is_some()));
    h.get_by_label_contains("Difference: ");
    h.get_by_label_contains("A: perspective: ");
    h.get_by_label_contains("B: affine: ");
    h.get_by_label("swipe image, 32×24 pixels");
    h.get_by_label("Difference").click();
    h.step();
    h.step();
    h.get_by_label("difference image, 32×24 pixels");
}

#[test]
fn cancel_drops_the_request_and_frees_the_services_only_worker() {
    // One worker, no queue: a render still running would make the next one a 429.
    let addr = service(1, 0);
    let mut h = harness(addr, false);
    h.state_mut().auto_render = false;
    // The default scene at 4096×4096 with 16 samples runs past the 30 s budget here: if the
    // cancel did not reach the service, its only worker would stay busy far past the 5 s below.
    let mut heavy: serde_json::Value = serde_json::from_str(tessel_server::cli::DEFAULT_SCENE).unwrap();
    heavy["image"] = serde_json::json!({ "width": 4096, "height": 4096, "samples": 16 });
    // Without its displacement, which at this size would pass the triangle limit (a quick 422).
    for m in heavy["materials"].as_object_mut().unwrap().values_mut() {
        m.as_object_mut().unwrap().remove("displacement");
    }
    let heavy = serde_json::to_string_pretty(&heavy).unwrap();
    edit_scene(&mut h, &heavy);
    wait_for(&mut h, "validation", |h| matches!(h.state().scene.validation, Validation::Valid(_)));
    h.get_by_label("Render").click();
    h.step();
    assert!(h.state().rendering());
    std::thread::sleep(Duration::from_millis(700));
    h.step();
    h.get_by_label("Cancel").click();
    h.step();
    h.step();
    assert!(!h.state().rendering());
    h.get_by_label("Cancelled");
    // The service stops the render once it sees the connection close; then the worker is free.
    edit_scene(&mut h, SMALL);
    let start = Instant::now();
    loop {
        h.get_by_label("Render").click();
        h.step();
        assert!(h.state().rendering());
        wait_for(&mut h, "a render after the cancel", |h| !h.state().rendering());
        if h.state().render.answer.is_some() {
            break;
        }
        let e = h.state().render.error.as_ref().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("429"), "{e}");
        assert!(start.elapsed() < Duration::from_secs(5), "the cancelled render kept the worker: {e}");
        std::thread::sleep(Duration::from_millis(100));
    }
}
