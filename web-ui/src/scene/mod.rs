//! The scene panel: the scene's JSON in an editor, checked as you type (locally for syntax at
//! once, then by `POST /v1/validate` once typing pauses), the error shown on the line its JSON
//! pointer names; the default scene; open and save; the uploads (maps and models) with their
//! sizes.

pub mod pointer;

use std::time::Duration;

use eframe::egui::{self, Color32, RichText, text::LayoutJob};
use web_time::Instant;

use crate::api::{ApiError, Client, Pending, Upload};
use crate::files::{FileEvent, Files, human_size};

/// How long typing must pause before the scene is sent to be validated.
pub const DEBOUNCE: Duration = Duration::from_millis(350);

/// What is known about the editor's scene.
#[derive(Clone, Debug, PartialEq)]
pub enum Validation {
    /// Nothing to check yet (empty editor).
    Empty,
    /// Waiting for typing to pause, or for the service's answer.
    Checking,
    /// The service accepted this edit (the scene's generation).
    Valid(u64),
    /// The scene is wrong.
    Invalid(SceneError),
    /// The service could not check it (unreachable, busy, ...).
    Unchecked(ApiError),
}

/// A problem in the scene, placed in the text.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    /// Heading (e.g. `422 Invalid scene` or `JSON syntax`).
    pub title: String,
    /// The message.
    pub detail: String,
    /// The JSON pointer, when the service named one.
    pub pointer: Option<String>,
    /// The 1-based line (and column) it lands on in the editor's text.
    pub line: Option<(usize, usize)>,
}

impl SceneError {
    /// From the service's answer, placed by its pointer in `text`.
    pub fn from_api(e: &ApiError, text: &str) -> Self {
        let pointer = e.pointer().map(str::to_owned);
        let line = pointer.as_deref().and_then(|p| pointer::locate(text, p)).map(|l| (l.line, l.column));
        SceneError { title: e.title(), detail: e.detail(), pointer, line }
    }
}

/// The scene panel's state.
pub struct ScenePanel {
    /// The scene JSON.
    pub text: String,
    /// The maps and models sent with it.
    pub uploads: Vec<Upload>,
    /// Bumped by every change of the text or the uploads.
    pub generation: u64,
    /// What is known about the current generation.
    pub validation: Validation,
    /// The file name the scene was opened from (used when saving).
    pub file_name: String,
    /// A note from the last file operation.
    pub note: Option<String>,
    edited_at: Option<Instant>,
    checking: Option<(u64, Pending<()>)>,
    /// Set to move the editor's cursor to a byte offset next frame.
    jump_to: Option<usize>,
}

impl Default for ScenePanel {
    fn default() -> Self {
        ScenePanel {
            text: String::new(),
            uploads: Vec::new(),
            generation: 0,
            validation: Validation::Empty,
            file_name: "scene.json".to_owned(),
            note: None,
            edited_at: None,
            checking: None,
            jump_to: None,
        }
    }
}

/// What the panel asks the app to do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Requests {
    /// Load the service's default scene into the editor.
    pub load_default: bool,
}

impl ScenePanel {
    /// Replaces the scene (loaded, opened, dropped): it is checked at once, without waiting.
    pub fn set_text(&mut self, text: String) {
        self.text = text;
        self.changed(None);
    }

    fn changed(&mut self, at: Option<Instant>) {
        self.generation += 1;
        self.edited_at = at;
        self.checking = None;
        self.validation = if self.text.trim().is_empty() { Validation::Empty } else { Validation::Checking };
        if let Err(e) = serde_json::from_str::<serde_json::Value>(&self.text)
            && !self.text.trim().is_empty()
        {
            self.validation = Validation::Invalid(SceneError {
                title: "JSON syntax".to_owned(),
                detail: format!("{e}"),
                pointer: None,
                line: Some((e.line(), e.column())),
            });
        }
    }

    /// Adds uploads, replacing any of the same name.
    pub fn add_uploads(&mut self, new: Vec<Upload>) {
        for u in new {
            self.uploads.retain(|o| o.name != u.name);
            self.uploads.push(u);
        }
        self.changed(None);
    }

    /// Applies the file dialogs' and drops' results.
    pub fn apply(&mut self, e: FileEvent) {
        match e {
            FileEvent::Scene { name, text } => {
                self.note = Some(format!("opened {name}"));
                self.file_name = name;
                self.set_text(text);
            }
            FileEvent::Uploads(u) => {
                self.note = Some(format!(
                    "added {}",
                    u.iter().map(|u| u.name.as_str()).collect::<Vec<_>>().join(", ")
                ));
                self.add_uploads(u);
            }
            FileEvent::Saved(name) => self.note = Some(format!("saved {name}")),
            FileEvent::Failed(why) => self.note = Some(why),
        }
    }

    /// Sends the scene to be validated once typing paused, and takes the answer. Returns the
    /// time to wait before calling again (the rest of the debounce), if any.
    pub fn tick(&mut self, client: &Client, ctx: &egui::Context) -> Option<Duration> {
        if let Some((generation, p)) = &mut self.checking
            && let Some(r) = p.poll()
        {
            let generation = *generation;
            self.checking = None;
            if generation == self.generation {
                self.validation = match r {
                    Ok(()) => Validation::Valid(generation),
                    Err(e @ ApiError::Status { status: 400 | 404 | 413 | 415 | 422, .. }) => {
                        Validation::Invalid(SceneError::from_api(&e, &self.text))
                    }
                    Err(e) => Validation::Unchecked(e),
                };
            }
        }
        if self.validation != Validation::Checking || self.checking.is_some() {
            return None;
        }
        if let Some(t) = self.edited_at {
            let waited = t.elapsed();
            if waited < DEBOUNCE {
                return Some(DEBOUNCE - waited);
            }
        }
        let ctx = ctx.clone();
        let pending = client.validate(&self.text, &self.uploads, move || ctx.request_repaint());
        self.checking = Some((self.generation, pending));
        None
    }

    /// The error to mark in the editor, if any.
    pub fn error(&self) -> Option<&SceneError> {
        match &self.validation {
            Validation::Invalid(e) => Some(e),
            _ => None,
        }
    }

    /// Draws the panel.
    pub fn ui(&mut self, ui: &mut egui::Ui, files: &Files) -> Requests {
        let mut req = Requests::default();
        ui.horizontal_wrapped(|ui| {
            if ui.button("Default scene").on_hover_text("Load the service's default scene").clicked() {
                req.load_default = true;
            }
            if ui.button("Open…").on_hover_text("Open a scene file (or drop one on the window)").clicked() {
                files.open_scene(ui.ctx());
            }
            if ui.button("Save…").on_hover_text("Save the scene to a file").clicked() {
                files.save_scene(ui.ctx(), &self.file_name, &self.text);
            }
        });
        if let Some(note) = &self.note {
            ui.weak(note);
        }
        ui.separator();
        self.status_ui(ui);
        self.uploads_ui(ui, files);
        ui.separator();
        self.editor_ui(ui);
        req
    }

    fn status_ui(&mut self, ui: &mut egui::Ui) {
        match &self.validation {
            Validation::Empty => {
                ui.weak("Type or load a scene.");
            }
            Validation::Checking => {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label("Checking the scene…");
                });
            }
            Validation::Valid(_) => {
                ui.colored_label(Color32::from_rgb(110, 200, 120), "The scene is valid");
            }
            Validation::Invalid(e) => {
                let e = e.clone();
                egui::Frame::new()
                    .fill(Color32::from_rgb(70, 28, 28))
                    .corner_radius(4.0)
                    .inner_margin(6.0)
                    .show(ui, |ui| {
                        ui.label(
                            RichText::new(e.title.clone()).strong().color(Color32::from_rgb(255, 150, 140)),
                        );
                        let place = match (&e.pointer, e.line) {
                            (Some(p), Some((l, _))) => format!("at {p} (line {l})"),
                            (Some(p), None) => format!("at {p}"),
                            (None, Some((l, c))) => format!("at line {l}, column {c}"),
                            (None, None) => String::new(),
                        };
                        if !place.is_empty() {
                            ui.horizontal(|ui| {
                                ui.label(RichText::new(&place).monospace());
                                if let Some((l, c)) = e.line
                                    && ui.small_button("Go to").clicked()
                                {
                                    self.jump_to = Some(offset_of(&self.text, l, c));
                                }
                            });
                        }
                        ui.label(&e.detail);
                    });
            }
            Validation::Unchecked(e) => {
                ui.colored_label(Color32::from_rgb(240, 180, 90), format!("Not checked: {e}"));
            }
        }
    }

    fn uploads_ui(&mut self, ui: &mut egui::Ui, files: &Files) {
        ui.horizontal(|ui| {
            ui.label(RichText::new("Uploads").strong());
            if ui.button("Add maps or models…").on_hover_text("Or drop files on the window").clicked() {
                files.pick_uploads(ui.ctx());
            }
        });
        if self.uploads.is_empty() {
            ui.weak("None (the default scene's Duck.glb and badge.png are on the service).");
            return;
        }
        let mut remove = None;
        egui::Grid::new("uploads").striped(true).num_columns(3).show(ui, |ui| {
            for (i, u) in self.uploads.iter().enumerate() {
                ui.monospace(&u.name);
                ui.label(human_size(u.bytes.len()));
                if ui.small_button("Remove").on_hover_text(format!("Remove {}", u.name)).clicked() {
                    remove = Some(i);
                }
                ui.end_row();
            }
        });
        if let Some(i) = remove {
            self.uploads.remove(i);
            self.changed(None);
        }
    }

    fn editor_ui(&mut self, ui: &mut egui::Ui) {
        let label = ui.label(RichText::new("Scene JSON").strong());
        let error_line = self.error().and_then(|e| e.line).map(|(l, _)| l);
        let mut layouter = |ui: &egui::Ui, text: &dyn egui::TextBuffer, wrap: f32| {
            let mut job = highlight(ui, text.as_str(), error_line);
            job.wrap.max_width = wrap;
            ui.fonts_mut(|f| f.layout_job(job))
        };
        let id = egui::Id::unique("scene-editor");
        if let Some(offset) = self.jump_to.take()
            && let Some(mut state) = egui::TextEdit::load_state(ui.ctx(), id)
        {
            let c = egui::text::CCursor::new(self.text[..offset.min(self.text.len())].chars().count());
            state.cursor.set_char_range(Some(egui::text::CCursorRange::one(c)));
            state.store(ui.ctx(), id);
            ui.memory_mut(|m| m.request_focus(id));
        }
        let out = egui::ScrollArea::both()
            .id_salt("scene-scroll")
            .auto_shrink([false, false])
            .show(ui, |ui| {
                egui::TextEdit::multiline(&mut self.text)
                    .id(id)
                    .code_editor()
                    .desired_width(f32::INFINITY)
                    .desired_rows(24)
                    .lock_focus(true)
                    .layouter(&mut layouter)
                    .show(ui)
            })
            .inner;
        let response = out.response.response.labelled_by(label.id);
        if response.changed() {
            self.changed(Some(Instant::now()));
        }
    }
}

/// The byte offset of 1-based `line`, `column` in `text`.
fn offset_of(text: &str, line: usize, column: usize) -> usize {
    let r = pointer::line_range(text, line);
    let col =
        text[r.clone()].char_indices().nth(column.saturating_sub(1)).map_or(r.end - r.start, |(i, _)| i);
    r.start + col
}

/// The editor's text in the monospace font, the error's line on a red background.
fn highlight(ui: &egui::Ui, text: &str, error_line: Option<usize>) -> LayoutJob {
    let font = egui::TextStyle::Monospace.resolve(ui.style());
    let normal =
        egui::TextFormat { font_id: font.clone(), color: ui.visuals().text_color(), ..Default::default() };
    let mut job = LayoutJob::default();
    match error_line.map(|l| pointer::line_range(text, l)) {
        Some(r) if r.start < text.len() => {
            job.append(&text[..r.start], 0.0, normal.clone());
            let marked = egui::TextFormat {
                background: Color32::from_rgb(110, 30, 30),
                color: Color32::from_rgb(255, 225, 220),
                ..normal.clone()
            };
            job.append(&text[r.clone()], 0.0, marked);
            job.append(&text[r.end..], 0.0, normal);
        }
        _ => job.append(text, 0.0, normal),
    }
    job
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;

    fn upload(name: &str, bytes: Vec<u8>) -> Upload {
        Upload { name: name.to_owned(), bytes: Arc::new(bytes) }
    }

    #[test]
    fn a_syntax_error_is_placed_at_once_without_asking_the_service() {
        let mut p = ScenePanel::default();
        p.set_text("{\n  \"image\": { \"width\": 10,, }\n}".to_owned());
        let e = p.error().expect("a syntax error");
        assert_eq!(e.title, "JSON syntax");
        assert_eq!(e.line.map(|l| l.0), Some(2));
        p.set_text("   ".to_owned());
        assert_eq!(p.validation, Validation::Empty);
        p.set_text("{}".to_owned());
        assert_eq!(p.validation, Validation::Checking);
    }

    #[test]
    fn a_service_error_lands_on_the_line_of_its_pointer() {
        let text = "{\n  \"image\": {\n    \"width\": 0\n  }\n}";
        let e = ApiError::Status {
            status: 422,
            problem: Some(crate::api::Problem {
                status: 422,
                title: "Invalid scene".into(),
                detail: "image.width: must be at least 1".into(),
                pointer: Some("/image/width".into()),
            }),
            body: String::new(),
        };
        let se = SceneError::from_api(&e, text);
        assert_eq!(se.line, Some((3, 5)));
        assert_eq!(offset_of(text, 3, 5), text.find("\"width\"").unwrap());
    }

    #[test]
    fn uploads_of_the_same_name_replace_each_other() {
        let mut p = ScenePanel::default();
        p.add_uploads(vec![upload("a.png", vec![1]), upload("b.png", vec![2])]);
        let g = p.generation;
        p.add_uploads(vec![upload("a.png", vec![3, 4])]);
        assert_eq!(p.uploads.len(), 2);
        assert_eq!(p.uploads.iter().find(|u| u.name == "a.png").unwrap().bytes.len(), 2);
        assert!(p.generation > g);
    }
}
