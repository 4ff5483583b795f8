//! Tessel's preview: an egui app that shows what the service renders. This is the empty shell;
//! the preview issue fills it (scene editor, render, compare, timings).

/// The preview app.
#[derive(Default)]
pub struct PreviewApp;

impl eframe::App for PreviewApp {
    fn ui(&mut self, ui: &mut eframe::egui::Ui, _frame: &mut eframe::Frame) {
        eframe::egui::CentralPanel::default().show(ui, |ui| {
            ui.heading("Tessel");
            ui.label("The preview is not built yet: render with `tessel render`.");
        });
    }
}
