//! Native entry of the preview.

fn main() -> eframe::Result<()> {
    eframe::run_native(
        "Tessel preview",
        eframe::NativeOptions::default(),
        Box::new(|_cc| Ok(Box::new(tessel_preview::PreviewApp))),
    )
}
