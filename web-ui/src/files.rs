//! Files in and out: the file dialogs (rfd: the desktop's dialog natively, an `<input type=file>`
//! and a download in the browser) and files dropped on the window. Results arrive in an inbox
//! the app empties every frame.

use std::future::Future;
use std::sync::{Arc, Mutex};

use eframe::egui;

use crate::api::Upload;

/// A file operation's outcome.
#[derive(Debug)]
pub enum FileEvent {
    /// A scene was opened (or dropped).
    Scene { name: String, text: String },
    /// Maps or models were picked (or dropped).
    Uploads(Vec<Upload>),
    /// The scene was saved under this name.
    Saved(String),
    /// Something failed; the sentence says what.
    Failed(String),
}

/// Where the dialogs' results land.
#[derive(Clone, Default)]
pub struct Files {
    inbox: Arc<Mutex<Vec<FileEvent>>>,
}

/// Runs a dialog's future: on its own thread natively (the UI keeps running), as a task in the
/// browser.
fn spawn<F: Future<Output = ()> + 'static>(make: impl FnOnce() -> F + Send + 'static) {
    #[cfg(not(target_arch = "wasm32"))]
    if let Err(e) = std::thread::Builder::new().name("tessel-preview-dialog".into()).spawn(move || {
        pollster::block_on(make());
    }) {
        log::error!("cannot open a file dialog: {e}");
    }
    #[cfg(target_arch = "wasm32")]
    wasm_bindgen_futures::spawn_local(make());
}

impl Files {
    fn push(inbox: &Arc<Mutex<Vec<FileEvent>>>, ctx: &egui::Context, e: FileEvent) {
        if let Ok(mut q) = inbox.lock() {
            q.push(e);
        }
        ctx.request_repaint();
    }

    /// The events since the last call.
    pub fn take(&self) -> Vec<FileEvent> {
        self.inbox.lock().map(|mut q| std::mem::take(&mut *q)).unwrap_or_default()
    }

    /// Asks for a scene file to open.
    pub fn open_scene(&self, ctx: &egui::Context) {
        let (inbox, ctx) = (self.inbox.clone(), ctx.clone());
        spawn(move || async move {
            let Some(file) =
                rfd::AsyncFileDialog::new().add_filter("Scene (JSON)", &["json"]).pick_file().await
            else {
                return;
            };
            let name = file.file_name();
            let bytes = file.read().await;
            let e = match String::from_utf8(bytes) {
                Ok(text) => FileEvent::Scene { name, text },
                Err(_) => FileEvent::Failed(format!("{name} is not a text file")),
            };
            Files::push(&inbox, &ctx, e);
        });
    }

    /// Asks for maps and models to upload.
    pub fn pick_uploads(&self, ctx: &egui::Context) {
        let (inbox, ctx) = (self.inbox.clone(), ctx.clone());
        spawn(move || async move {
            let Some(files) = rfd::AsyncFileDialog::new()
                .add_filter("Maps and models", &["png", "jpg", "jpeg", "exr", "glb", "gltf", "bin"])
                .add_filter("Any file", &["*"])
                .pick_files()
                .await
            else {
                return;
            };
            let mut uploads = Vec::new();
            for f in files {
                uploads.push(Upload { name: f.file_name(), bytes: Arc::new(f.read().await) });
            }
            Files::push(&inbox, &ctx, FileEvent::Uploads(uploads));
        });
    }

    /// Asks where to save `text` (a download in the browser).
    pub fn save_scene(&self, ctx: &egui::Context, name: &str, text: &str) {
        let (inbox, ctx, name, text) = (self.inbox.clone(), ctx.clone(), name.to_owned(), text.to_owned());
        spawn(move || async move {
            let Some(file) = rfd::AsyncFileDialog::new()
                .set_file_name(&name)
                .add_filter("Scene (JSON)", &["json"])
                .save_file()
                .await
            else {
                return;
            };
            let saved = file.file_name();
            let e = match file.write(text.as_bytes()).await {
                Ok(()) => FileEvent::Saved(saved),
                Err(e) => FileEvent::Failed(format!("cannot save {saved}: {e}")),
            };
            Files::push(&inbox, &ctx, e);
        });
    }

    /// Reads the files dropped on the window this frame (their events arrive in the inbox): a
    /// `.json` file is a scene, anything else an upload.
    pub fn take_dropped(&self, ctx: &egui::Context) {
        let dropped = ctx.input(|i| i.raw.dropped_files.clone());
        for f in dropped {
            let name = f.path().file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            #[cfg(not(target_arch = "wasm32"))]
            Files::push(&self.inbox, ctx, classify(name, f.bytes()));
            #[cfg(target_arch = "wasm32")]
            {
                let (inbox, ctx) = (self.inbox.clone(), ctx.clone());
                wasm_bindgen_futures::spawn_local(async move {
                    let bytes = f.bytes_async().await;
                    Files::push(&inbox, &ctx, classify(name, bytes));
                });
            }
        }
    }
}

/// A dropped file's event: a `.json` file is a scene, anything else an upload.
fn classify(name: String, bytes: Result<Vec<u8>, String>) -> FileEvent {
    match bytes {
        Ok(b) if name.to_ascii_lowercase().ends_with(".json") => match String::from_utf8(b) {
            Ok(text) => FileEvent::Scene { name, text },
            Err(_) => FileEvent::Failed(format!("{name} is not a text file")),
        },
        Ok(b) => FileEvent::Uploads(vec![Upload { name, bytes: Arc::new(b) }]),
        Err(e) => FileEvent::Failed(format!("cannot read {name}: {e}")),
    }
}

/// A size for people: `812 B`, `14.2 KiB`, `3.5 MiB`.
pub fn human_size(n: usize) -> String {
    match n {
        n if n < 1024 => format!("{n} B"),
        n if n < 1024 * 1024 => format!("{:.1} KiB", n as f64 / 1024.0),
        n => format!("{:.1} MiB", n as f64 / (1024.0 * 1024.0)),
    }
}

// Native only: the harness (and a dropped file's synchronous read) are not on wasm32.
#[cfg(all(test, not(target_arch = "wasm32")))]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_like_people_write_them() {
        assert_eq!(human_size(812), "812 B");
        assert_eq!(human_size(14_540), "14.2 KiB");
        assert_eq!(human_size(3_670_016), "3.5 MiB");
    }

    #[derive(Debug)]
    struct Dropped(std::path::PathBuf, Vec<u8>);

    impl egui::DroppedFile for Dropped {
        fn path(&self) -> &std::path::Path {
            &self.0
        }
        fn bytes(&self) -> Result<Vec<u8>, String> {
            Ok(self.1.clone())
        }
    }

    #[test]
    fn dropped_json_is_a_scene_and_the_rest_uploads() {
        let ctx = egui::Context::default();
        let input = egui::RawInput {
            dropped_files: vec![
                Arc::new(Dropped("/tmp/dir/scene.json".into(), b"{}".to_vec())),
                Arc::new(Dropped("/tmp/wall.png".into(), vec![1, 2, 3])),
            ],
            ..Default::default()
        };
        let files = Files::default();
        let mut out = ctx.run_ui(input, |ui| files.take_dropped(ui.ctx()));
        out.textures_delta.clear();
        let events = files.take();
        assert!(
            matches!(&events[0], FileEvent::Scene { name, text } if name == "scene.json" && text == "{}")
        );
        assert!(
            matches!(&events[1], FileEvent::Uploads(u) if u[0].name == "wall.png" && u[0].bytes.len() == 3)
        );
        assert!(matches!(classify("x.json".into(), Ok(vec![0xff])), FileEvent::Failed(_)));
    }
}
