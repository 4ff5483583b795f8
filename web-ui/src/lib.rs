//! # tessel-preview
//!
//! Tessel's preview: an egui app that shows what the service renders, in the browser (wasm,
//! served by the service at `/`) and natively (`cargo run -p tessel-preview`).
//!
//! One module per panel: [`scene`] (the JSON editor, validation at the error's pointer, files
//! and uploads), [`view`] (the answer's outputs, drawn by kind, with zoom and pan), [`compare`]
//! (two variants: swipe, side by side, difference), [`plot`] (timings per pass; later time
//! against error), over [`api`] (the service's client, native and web) and [`files`] (dialogs
//! and drops). [`PreviewApp`] ties them together: edits are validated once typing pauses, a valid
//! edit re-renders (when auto-render is on), and every failure is shown as a sentence in the
//! panel that asked.

pub mod api;
pub mod compare;
pub mod files;
pub mod plot;
pub mod scene;
pub mod view;

use std::time::Duration;

use eframe::egui::{self, Color32, RichText};

use api::{Answer, ApiError, Client, Pending, Service};
use files::Files;
use plot::{BarSeries, Chart};
use scene::{ScenePanel, Validation};
use view::{ImageView, Picture};

/// Where the preview finds the service.
#[derive(Clone, Debug)]
pub struct Config {
    /// The service.
    pub service: Service,
    /// Load the default scene (and render it) at start.
    pub load_default: bool,
}

impl Config {
    /// Natively: `TESSEL_URL`, or `http://127.0.0.1:8080`.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn from_env() -> Self {
        let url = std::env::var("TESSEL_URL").ok().filter(|u| !u.trim().is_empty());
        Config {
            service: Service::new(url.unwrap_or_else(|| "http://127.0.0.1:8080".to_owned())),
            load_default: true,
        }
    }

    /// In the browser: the page's origin.
    #[cfg(target_arch = "wasm32")]
    pub fn from_page() -> Self {
        let origin = web_sys::window().and_then(|w| w.location().origin().ok()).unwrap_or_default();
        Config { service: Service::new(origin), load_default: true }
    }
}

/// Which view fills the centre.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The last render's outputs.
    Render,
    /// Two variants side by side.
    Compare,
}

/// What the render view shows.
#[derive(Default)]
pub struct RenderState {
    /// The render in flight, with the scene generation it renders.
    pending: Option<(u64, Pending<Answer>)>,
    /// The last answer and its pictures (one per tab).
    pub answer: Option<Answer>,
    /// Its pictures, one per tab.
    pub pictures: Vec<Picture>,
    /// The tab shown.
    pub tab: usize,
    /// Why the last render gave no answer.
    pub error: Option<ApiError>,
    /// The generation of the scene last sent to render.
    pub rendered: Option<u64>,
    /// Round trip of the last answer (request to decoded answer).
    pub round_trip: Option<Duration>,
    /// Set when the user cancelled.
    pub cancelled: bool,
    /// Where the shown image is on screen (points), when one is shown.
    pub image_rect: Option<egui::Rect>,
    view: ImageView,
    counter: u64,
}

/// The preview.
pub struct PreviewApp {
    client: Client,
    /// The scene panel.
    pub scene: ScenePanel,
    /// The render view.
    pub render: RenderState,
    /// The compare view.
    pub compare: compare::ComparePanel,
    /// Which view is shown.
    pub mode: Mode,
    /// Re-render when a change validates.
    pub auto_render: bool,
    files: Files,
    default_scene: Option<Pending<String>>,
    /// Why the default scene could not be loaded.
    pub load_error: Option<ApiError>,
    /// Whether the first frame ran (style set, default scene asked for).
    started: bool,
    load_default_at_start: bool,
}

impl PreviewApp {
    /// The app; with `config.load_default` it fetches the default scene on its first frame.
    pub fn new(config: Config) -> Self {
        PreviewApp {
            client: Client::new(config.service),
            scene: ScenePanel::default(),
            render: RenderState::default(),
            compare: compare::ComparePanel::default(),
            mode: Mode::Render,
            auto_render: true,
            files: Files::default(),
            default_scene: None,
            load_error: None,
            started: false,
            load_default_at_start: config.load_default,
        }
    }

    /// The service this app talks to.
    pub fn service(&self) -> &Service {
        &self.client.service
    }

    fn load_default(&mut self, ctx: &egui::Context) {
        let ctx = ctx.clone();
        self.load_error = None;
        self.default_scene = Some(self.client.default_scene(move || ctx.request_repaint()));
    }

    /// Whether a render is running.
    pub fn rendering(&self) -> bool {
        self.render.pending.is_some()
    }

    /// Renders the editor's scene now (cancelling a render in flight).
    pub fn start_render(&mut self, ctx: &egui::Context) {
        let generation = self.scene.generation;
        let ctx2 = ctx.clone();
        self.render.cancelled = false;
        self.render.rendered = Some(generation);
        self.render.pending = Some((
            generation,
            self.client.render(&self.scene.text, &self.scene.uploads, move || ctx2.request_repaint()),
        ));
        if self.mode == Mode::Compare {
            self.compare.invalidate();
            self.compare.render(&self.client, ctx, &self.scene.text, &self.scene.uploads, generation);
        }
    }

    /// Drops the render in flight: the connection closes and the service stops it.
    pub fn cancel_render(&mut self) {
        if self.render.pending.take().is_some() {
            self.render.cancelled = true;
        }
        self.compare.cancel();
    }

    /// Everything that is not drawing: requests in and out, files, debouncing.
    fn tick(&mut self, ctx: &egui::Context) {
        if let Some(r) = self.default_scene.as_mut().and_then(|p| p.poll()) {
            self.default_scene = None;
            match r {
                Ok(text) => {
                    self.scene.file_name = "default-scene.json".to_owned();
                    self.scene.set_text(text);
                }
                Err(e) => self.load_error = Some(e),
            }
        }
        self.files.take_dropped(ctx);
        for e in self.files.take() {
            self.scene.apply(e);
        }
        if let Some(wait) = self.scene.tick(&self.client, ctx) {
            ctx.request_repaint_after(wait);
        }
        // A change that validated re-renders.
        if let Validation::Valid(g) = self.scene.validation
            && self.auto_render
            && self.render.rendered != Some(g)
        {
            self.start_render(ctx);
        }
        if let Some((_, p)) = &mut self.render.pending
            && let Some(r) = p.poll()
        {
            let elapsed = p.elapsed();
            self.render.pending = None;
            match r {
                Ok(answer) => {
                    self.render.counter += 1;
                    self.render.pictures =
                        view::pictures(ctx, &answer, &format!("render{}", self.render.counter));
                    self.render.tab = self.render.tab.min(self.render.pictures.len().saturating_sub(1));
                    self.render.answer = Some(answer);
                    self.render.error = None;
                    self.render.round_trip = Some(elapsed);
                }
                Err(e) => self.render.error = Some(e),
            }
        }
        if self.mode == Mode::Compare
            && let Validation::Valid(g) = self.scene.validation
            && self.auto_render
        {
            self.compare.render(&self.client, ctx, &self.scene.text, &self.scene.uploads, g);
        }
        self.compare.tick(ctx);
        if self.rendering() || self.compare.busy() {
            // Keep the elapsed time moving.
            ctx.request_repaint_after(Duration::from_millis(100));
        }
    }

    /// The whole UI, in `ui` (eframe's root, or a test harness).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        if !self.started {
            self.started = true;
            ctx.set_visuals(egui::Visuals::dark());
            if self.load_default_at_start {
                self.load_default(&ctx);
            }
        }
        self.tick(&ctx);
        egui::Panel::top("top").show(ui, |ui| self.top_bar(ui));
        egui::Panel::left("scene").resizable(true).default_size(420.0).size_range(260.0..=900.0).show(
            ui,
            |ui| {
                if let Some(e) = &self.load_error {
                    error_card(ui, "Cannot load the default scene", &e.to_string());
                    if ui.button("Retry").clicked() {
                        self.load_default(&ctx);
                    }
                }
                let req = self.scene.ui(ui, &self.files);
                if req.load_default {
                    self.load_default(&ctx);
                }
            },
        );
        let chart = match self.mode {
            Mode::Render => Chart::Passes(
                self.render
                    .answer
                    .iter()
                    .map(|a| BarSeries { label: "render".to_owned(), passes: a.passes.clone() })
                    .collect(),
            ),
            Mode::Compare => self.compare.chart(),
        };
        egui::Panel::bottom("timings").resizable(true).default_size(230.0).show(ui, |ui| {
            ui.label(RichText::new("Timings per pass").strong());
            chart.show(ui, "timings-plot");
        });
        egui::CentralPanel::default().show(ui, |ui| match self.mode {
            Mode::Render => self.render_view(ui),
            Mode::Compare => {
                if let Validation::Valid(g) = self.scene.validation
                    && !self.auto_render
                    && ui.button("Render both").clicked()
                {
                    self.compare.invalidate();
                    self.compare.render(&self.client, &ctx, &self.scene.text, &self.scene.uploads, g);
                }
                self.compare.ui(ui, &self.scene.text);
            }
        });
        #[cfg(target_arch = "wasm32")]
        self.report_to_page();
    }

    fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.heading("Tessel");
            ui.weak(&self.client.service.base);
            ui.separator();
            ui.selectable_value(&mut self.mode, Mode::Render, "Outputs");
            ui.selectable_value(&mut self.mode, Mode::Compare, "Compare");
            ui.separator();
            let ctx = ui.ctx().clone();
            if ui.button("Render").on_hover_text("Render the scene in the editor now").clicked() {
                self.start_render(&ctx);
            }
            ui.checkbox(&mut self.auto_render, "Re-render on change");
            if let Some((_, p)) = &self.render.pending {
                ui.spinner();
                ui.label(format!("Rendering… {:.1} s", p.elapsed().as_secs_f64()));
                if ui.button("Cancel").clicked() {
                    self.cancel_render();
                }
            } else if self.compare.busy() {
                ui.spinner();
                ui.label("Rendering both variants…");
                if ui.button("Cancel").clicked() {
                    self.cancel_render();
                }
            } else if self.render.cancelled {
                ui.label("Cancelled");
            } else if let (Some(a), Some(rt)) = (&self.render.answer, self.render.round_trip) {
                let size = a
                    .final_image()
                    .map(|f| format!("{}×{}", f.image.width, f.image.height))
                    .unwrap_or_default();
                ui.label(format!(
                    "Rendered {size} in {:.0} ms ({:.1} ms in passes)",
                    rt.as_secs_f64() * 1e3,
                    a.total_ms()
                ));
            }
        });
    }

    fn render_view(&mut self, ui: &mut egui::Ui) {
        if let Some(e) = &self.render.error {
            let heading = if self.render.answer.is_some() {
                "The last render failed (showing the one before)"
            } else {
                "The render failed"
            };
            error_card(ui, heading, &e.to_string());
        }
        let Some(answer) = &self.render.answer else {
            if self.render.error.is_none() {
                ui.centered_and_justified(|ui| {
                    if self.rendering() || self.default_scene.is_some() {
                        ui.spinner();
                    } else {
                        ui.weak("Nothing rendered yet: load a scene, then press Render.");
                    }
                });
            }
            return;
        };
        for w in &answer.warnings {
            ui.colored_label(Color32::from_rgb(240, 180, 90), format!("Warning: {w}"));
        }
        ui.horizontal_wrapped(|ui| {
            for (i, p) in self.render.pictures.iter().enumerate() {
                ui.selectable_value(&mut self.render.tab, i, &p.label);
            }
            ui.separator();
            self.render.view.toolbar(ui);
        });
        if let Some(p) = self.render.pictures.get(self.render.tab) {
            if let Some(note) = &p.note {
                ui.weak(note);
            }
            self.render.image_rect = view::show_picture(ui, &mut self.render.view, p);
        }
    }

    /// Tells the page what the app shows (`data-status`, `data-image-rect` on the canvas and the
    /// document title), for people and for the browser test.
    #[cfg(target_arch = "wasm32")]
    fn report_to_page(&self) {
        use wasm_bindgen::JsCast;
        let status = if self.render.answer.is_some() && !self.rendering() {
            "rendered"
        } else if self.render.error.is_some() || self.load_error.is_some() {
            "error"
        } else {
            "working"
        };
        let Some(doc) = web_sys::window().and_then(|w| w.document()) else { return };
        let Some(canvas) =
            doc.get_element_by_id("tessel_canvas").and_then(|c| c.dyn_into::<web_sys::Element>().ok())
        else {
            return;
        };
        if canvas.get_attribute("data-status").as_deref() != Some(status) {
            let _ = canvas.set_attribute("data-status", status);
            doc.set_title(&format!("Tessel · {status}"));
        }
        if let Some(r) = self.render.image_rect.filter(|_| self.mode == Mode::Render) {
            let v = format!("{:.0},{:.0},{:.0},{:.0}", r.min.x, r.min.y, r.width(), r.height());
            if canvas.get_attribute("data-image-rect").as_deref() != Some(v.as_str()) {
                let _ = canvas.set_attribute("data-image-rect", &v);
            }
        }
    }
}

/// A failure, as a readable card: what failed, and the service's words.
pub fn error_card(ui: &mut egui::Ui, heading: &str, detail: &str) {
    egui::Frame::new().fill(Color32::from_rgb(70, 28, 28)).corner_radius(4.0).inner_margin(8.0).show(
        ui,
        |ui| {
            ui.label(RichText::new(heading).strong().color(Color32::from_rgb(255, 150, 140)));
            ui.label(detail);
        },
    );
}

impl eframe::App for PreviewApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }
}
