//! The preview's entry points: natively a window talking to `TESSEL_URL` (default
//! `http://127.0.0.1:8080`); in the browser (wasm32, built by `web-ui/build`) the canvas
//! `#tessel_canvas` of the page the service serves at `/`, talking to the page's origin.

#[cfg(not(target_arch = "wasm32"))]
fn main() -> eframe::Result<()> {
    let config = tessel_preview::Config::from_env();
    println!("tessel-preview: using the service at {}", config.service.base);
    let options = eframe::NativeOptions {
        viewport: eframe::egui::ViewportBuilder::default()
            .with_inner_size([1400.0, 900.0])
            .with_drag_and_drop(true),
        ..Default::default()
    };
    eframe::run_native(
        "Tessel preview",
        options,
        Box::new(move |_cc| Ok(Box::new(tessel_preview::PreviewApp::new(config)))),
    )
}

#[cfg(target_arch = "wasm32")]
fn main() {
    use wasm_bindgen::JsCast;
    eframe::WebLogger::init(log::LevelFilter::Info).ok();
    wasm_bindgen_futures::spawn_local(async {
        let doc = web_sys::window().and_then(|w| w.document()).expect("a document");
        let canvas = doc
            .get_element_by_id("tessel_canvas")
            .and_then(|c| c.dyn_into::<web_sys::HtmlCanvasElement>().ok())
            .expect("the page has a canvas #tessel_canvas");
        let started = eframe::WebRunner::new()
            .start(
                canvas,
                eframe::WebOptions::default(),
                Box::new(|_cc| {
                    Ok(Box::new(tessel_preview::PreviewApp::new(tessel_preview::Config::from_page())))
                }),
            )
            .await;
        // The page shows a loading note until the app runs, and a reason if it cannot.
        if let Some(note) = doc.get_element_by_id("loading") {
            match started {
                Ok(()) => note.remove(),
                Err(e) => {
                    let why = e.as_string().unwrap_or_else(|| format!("{e:?}"));
                    log::error!("the preview cannot start: {why}");
                    note.set_text_content(Some(&format!("The preview cannot start here: {why}")));
                    let _ = note.set_attribute("class", "failed");
                }
            }
        }
    });
}
