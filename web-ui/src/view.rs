//! Drawing what a render answered: one [`Picture`] per tab, made from the answer's outputs by
//! their kind (colour as is; depth in false colour between its nearest and farthest sample;
//! six cube faces, colour or depth, as a horizontal cross), and an [`ImageView`] that shows a
//! picture with zoom (nearest texels when magnified, to see pixels) and pan.

use eframe::egui::{self, Color32, ColorImage, Pos2, Rect, Sense, TextureHandle, TextureOptions, Vec2};

use crate::api::{Answer, ImageData, Output, OutputKind};

/// Texels magnify as squares (to see pixels), minify smoothly.
pub const IMAGE_OPTIONS: TextureOptions = TextureOptions {
    magnification: egui::TextureFilter::Nearest,
    minification: egui::TextureFilter::Linear,
    wrap_mode: egui::TextureWrapMode::ClampToEdge,
    mipmap_mode: Some(egui::TextureFilter::Linear),
};

/// One tab's image, ready to draw.
pub struct Picture {
    /// The tab's label (`final`, `layer front`, `depth front`, `cube mirror`, ...).
    pub label: String,
    /// The texture.
    pub texture: TextureHandle,
    /// Its size in pixels.
    pub size: [usize; 2],
    /// The colour image it was made from (for the pixel readout and differences).
    pub pixels: ColorImage,
    /// What one pixel means, for the readout: the depth value, or nothing for colour.
    pub values: Option<Vec<f32>>,
    /// A line under the tabs (e.g. the depth range the false colours span).
    pub note: Option<String>,
}

/// What a tab shows.
#[derive(Clone, Debug, PartialEq)]
pub enum Tab {
    /// One output (its index in the answer).
    Single(usize),
    /// Six faces of one cube (indices in the answer, in +X, -X, +Y, -Y, +Z, -Z order).
    Cube { group: String, name: String, faces: [usize; 6] },
}

/// The tabs for an answer: `final` first, every other output in answer order, and every six
/// outputs of one group that are the faces of one cube folded into one cross.
pub fn tabs(answer: &Answer) -> Vec<Tab> {
    let mut tabs = Vec::new();
    let mut used = vec![false; answer.outputs.len()];
    for (i, o) in answer.outputs.iter().enumerate() {
        if used[i] {
            continue;
        }
        if o.cube_face().is_some() {
            let mut faces = [usize::MAX; 6];
            for (j, p) in answer.outputs.iter().enumerate() {
                if p.group == o.group
                    && p.cube_name() == o.cube_name()
                    && let Some(f) = p.cube_face()
                    && faces[f] == usize::MAX
                {
                    faces[f] = j;
                }
            }
            if faces.iter().all(|&f| f != usize::MAX) {
                for &f in &faces {
                    used[f] = true;
                }
                tabs.push(Tab::Cube { group: o.group.clone(), name: o.cube_name().to_owned(), faces });
                continue;
            }
        }
        used[i] = true;
        tabs.push(Tab::Single(i));
    }
    tabs
}

/// A tab's label.
pub fn tab_label(answer: &Answer, tab: &Tab) -> String {
    match tab {
        Tab::Single(i) => {
            let o = &answer.outputs[*i];
            if o.group == o.name { o.name.clone() } else { format!("{} {}", group_word(&o.group), o.name) }
        }
        Tab::Cube { group, name, .. } => format!("{} {name} (cube)", group_word(group)),
    }
}

fn group_word(group: &str) -> &str {
    match group {
        "layers" => "layer",
        "shadow_maps" => "shadow",
        "cube_faces" => "cube",
        other => other,
    }
}

/// Builds every tab's picture for `answer`.
pub fn pictures(ctx: &egui::Context, answer: &Answer, id: &str) -> Vec<Picture> {
    tabs(answer)
        .iter()
        .enumerate()
        .map(|(n, tab)| {
            let label = tab_label(answer, tab);
            let (pixels, values, note) = match tab {
                Tab::Single(i) => draw_output(&answer.outputs[*i]),
                Tab::Cube { faces, .. } => {
                    let outs: Vec<&Output> = faces.iter().map(|&f| &answer.outputs[f]).collect();
                    cross(&outs)
                }
            };
            let size = pixels.size;
            let texture = ctx.load_texture(format!("{id}/{n}/{label}"), pixels.clone(), IMAGE_OPTIONS);
            Picture { label, texture, size, pixels, values, note }
        })
        .collect()
}

fn draw_output(o: &Output) -> (ColorImage, Option<Vec<f32>>, Option<String>) {
    match o.kind {
        OutputKind::Color => (color_image(&o.image), None, None),
        OutputKind::Depth => {
            let (img, range) = false_color(&o.image.values, o.image.width, o.image.height, None);
            (img, Some(o.image.values.clone()), Some(depth_note(range)))
        }
    }
}

fn depth_note(range: Option<(f32, f32)>) -> String {
    match range {
        Some((lo, hi)) => {
            format!("false colour: near {lo:.4} (blue) to far {hi:.4} (red); empty samples black")
        }
        None => "no sample was covered (every value is the clear depth)".to_owned(),
    }
}

/// The colour output as an egui image (straight alpha in, premultiplied for egui).
pub fn color_image(img: &ImageData) -> ColorImage {
    ColorImage::from_rgba_unmultiplied([img.width, img.height], &img.rgba)
}

/// The range of `values` that is not the clear value: samples equal to the largest value are
/// taken as empty (the depth buffer's clear value) when other samples exist.
pub fn depth_range(values: &[f32]) -> Option<(f32, f32)> {
    let clear = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for &v in values {
        if v < clear {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if lo > hi {
        return None;
    }
    Some((lo, hi))
}

/// Depth in false colour (turbo) between its nearest and farthest covered sample; empty samples
/// (the clear value) are black. `range` overrides the range (to share one across cube faces).
pub fn false_color(
    values: &[f32],
    w: usize,
    h: usize,
    range: Option<Option<(f32, f32)>>,
) -> (ColorImage, Option<(f32, f32)>) {
    let range = range.unwrap_or_else(|| depth_range(values));
    let pixels = values
        .iter()
        .map(|&v| match range {
            Some((lo, hi)) if v <= hi => {
                let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                turbo(t)
            }
            _ => Color32::BLACK,
        })
        .collect();
    (ColorImage::new([w, h], pixels), range)
}

/// The turbo colour map (Google's polynomial approximation), `t` in 0..=1.
pub fn turbo(t: f32) -> Color32 {
    let t = t.clamp(0.0, 1.0) as f64;
    let (t2, t3, t4, t5) = (t * t, t * t * t, t.powi(4), t.powi(5));
    let r = 0.13572138 + 4.61539260 * t - 42.66032258 * t2 + 132.13108234 * t3 - 152.94239396 * t4
        + 59.28637943 * t5;
    let g =
        0.09140261 + 2.19418839 * t + 4.84296658 * t2 - 14.18503333 * t3 + 4.27729857 * t4 + 2.82956604 * t5;
    let b = 0.10667330 + 12.64194608 * t - 60.58204836 * t2 + 110.36276771 * t3 - 89.90310912 * t4
        + 27.34824973 * t5;
    let c = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    Color32::from_rgb(c(r), c(g), c(b))
}

/// Six faces (+X, -X, +Y, -Y, +Z, -Z) as a horizontal cross, four faces wide and three high:
/// +Y above +Z, -Y below it, and -X, +Z, +X, -Z across the middle. Depth faces share one range.
fn cross(faces: &[&Output]) -> (ColorImage, Option<Vec<f32>>, Option<String>) {
    let s = faces.iter().map(|f| f.image.width.max(f.image.height)).max().unwrap_or(1);
    let (w, h) = (4 * s, 3 * s);
    let mut img = ColorImage::new([w, h], vec![Color32::TRANSPARENT; w * h]);
    let depth = faces.iter().all(|f| f.kind == OutputKind::Depth);
    let range = if depth {
        let all: Vec<f32> = faces.iter().flat_map(|f| f.image.values.iter().copied()).collect();
        Some(depth_range(&all))
    } else {
        None
    };
    // (column, row) of each face in the cross.
    const AT: [(usize, usize); 6] = [(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)];
    let mut values = depth.then(|| vec![f32::NAN; w * h]);
    for (f, &(cx, cy)) in faces.iter().zip(AT.iter()) {
        let src = if depth {
            false_color(&f.image.values, f.image.width, f.image.height, range).0
        } else {
            color_image(&f.image)
        };
        for y in 0..f.image.height {
            for x in 0..f.image.width {
                let (dx, dy) = (cx * s + x, cy * s + y);
                img.pixels[dy * w + dx] = src.pixels[y * f.image.width + x];
                if let Some(v) = values.as_mut() {
                    v[dy * w + dx] = f.image.values[y * f.image.width + x];
                }
            }
        }
    }
    let note =
        range.map(|r| format!("cube cross (+Y top, -X +Z +X -Z across, -Y bottom); {}", depth_note(r)));
    (img, values, note.or_else(|| Some("cube cross: +Y top; -X, +Z, +X, -Z across; -Y bottom".to_owned())))
}

/// How an image sits in its view: the zoom (`None`: fit the view) and the image point at the
/// view's centre.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImageView {
    /// Screen points per image pixel, or `None` to fit.
    pub zoom: Option<f32>,
    /// The image point (pixels) at the centre of the view.
    pub center: Option<Pos2>,
}

/// What the view's frame gives its drawing: where the image lands on screen.
pub struct Placed {
    /// The whole image's rectangle on screen (may extend past the view).
    pub image_rect: Rect,
    /// The view's rectangle on screen.
    pub view_rect: Rect,
    /// The pixel under the pointer, if any.
    pub hovered_pixel: Option<[usize; 2]>,
    /// The interaction response of the view.
    pub response: egui::Response,
}

impl ImageView {
    /// A row of zoom buttons.
    pub fn toolbar(&mut self, ui: &mut egui::Ui) {
        if ui
            .selectable_label(self.zoom.is_none(), "Fit")
            .on_hover_text("Fit the view (double-click)")
            .clicked()
        {
            *self = ImageView::default();
        }
        for z in [1.0, 2.0, 4.0, 8.0] {
            if ui.selectable_label(self.zoom == Some(z), format!("{z}:1")).clicked() {
                self.zoom = Some(z);
            }
        }
        if let Some(z) = self.zoom
            && ![1.0, 2.0, 4.0, 8.0].contains(&z)
        {
            ui.weak(format!("{:.0}%", z * 100.0));
        }
    }

    /// Allocates the rest of `ui` for an image of `size` pixels, handles drag (pan), scroll
    /// (zoom about the pointer) and double-click (fit / 1:1), and says where the image lands.
    pub fn frame(&mut self, ui: &mut egui::Ui, size: [usize; 2], label: &str) -> Placed {
        let avail = ui.available_size().max(Vec2::splat(64.0));
        let (view_rect, response) = ui.allocate_exact_size(avail, Sense::click_and_drag());
        let img = Vec2::new(size[0] as f32, size[1] as f32).max(Vec2::splat(1.0));
        let fit = (view_rect.width() / img.x).min(view_rect.height() / img.y).max(1e-3);
        let mut zoom = self.zoom.unwrap_or(fit);
        let mut center = self.center.unwrap_or((img / 2.0).to_pos2());
        if response.dragged() {
            center -= response.drag_delta() / zoom;
            self.zoom = Some(zoom);
        }
        if response.hovered() {
            let (scroll, pinch) = ui.input(|i| (i.smooth_scroll_delta.y, i.zoom_delta()));
            let factor = pinch * (scroll / 300.0).exp();
            if (factor - 1.0).abs() > 1e-4
                && let Some(p) = response.hover_pos()
            {
                let before = center + (p - view_rect.center()) / zoom;
                zoom = (zoom * factor).clamp(fit.min(0.05), 64.0);
                center = before - (p - view_rect.center()) / zoom;
                self.zoom = Some(zoom);
            }
        }
        if response.double_clicked() {
            if self.zoom.is_none() {
                self.zoom = Some(1.0);
            } else {
                *self = ImageView::default();
            }
            zoom = self.zoom.unwrap_or(fit);
            center = self.center.unwrap_or((img / 2.0).to_pos2());
        } else if self.zoom.is_some() {
            // Keep some of the image in view.
            center = center.clamp(Pos2::ZERO, img.to_pos2());
            self.center = Some(center);
        }
        let image_rect = Rect::from_min_size(view_rect.center() - center.to_vec2() * zoom, img * zoom);
        let hovered_pixel = response.hover_pos().and_then(|p| {
            let q = (p - image_rect.min) / zoom;
            (q.x >= 0.0 && q.y >= 0.0 && q.x < img.x && q.y < img.y).then_some([q.x as usize, q.y as usize])
        });
        let label = format!("{label} image, {}×{} pixels", size[0], size[1]);
        response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Image, true, &label));
        Placed { image_rect, view_rect, hovered_pixel, response }
    }
}

/// Paints a checkerboard under `rect` (clipped to `clip`) so transparency shows.
pub fn checkerboard(painter: &egui::Painter, rect: Rect) {
    let visible = rect.intersect(painter.clip_rect());
    if !visible.is_positive() {
        return;
    }
    painter.rect_filled(visible, 0.0, Color32::from_gray(58));
    let cell = 12.0;
    let light = Color32::from_gray(84);
    let (x0, y0) =
        (((visible.min.x - rect.min.x) / cell).floor(), ((visible.min.y - rect.min.y) / cell).floor());
    let mut y = y0;
    while rect.min.y + y * cell < visible.max.y {
        let mut x = x0 + ((x0 + y) as i64).rem_euclid(2) as f32;
        while rect.min.x + x * cell < visible.max.x {
            let r = Rect::from_min_size(
                Pos2::new(rect.min.x + x * cell, rect.min.y + y * cell),
                Vec2::splat(cell),
            );
            painter.rect_filled(r.intersect(visible), 0.0, light);
            x += 2.0;
        }
        y += 1.0;
    }
}

/// Shows `picture` with the zoom and pan of `view`, and the pixel under the pointer below it.
pub fn show_picture(ui: &mut egui::Ui, view: &mut ImageView, picture: &Picture) -> Option<Rect> {
    let readout_height = 20.0;
    let mut shown = None;
    ui.allocate_ui(ui.available_size() - Vec2::new(0.0, readout_height), |ui| {
        let placed = view.frame(ui, picture.size, &picture.label);
        let painter = ui.painter_at(placed.view_rect);
        painter.rect_filled(placed.view_rect, 0.0, Color32::from_gray(24));
        checkerboard(&painter, placed.image_rect);
        painter.image(
            picture.texture.id(),
            placed.image_rect,
            Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
            Color32::WHITE,
        );
        shown = Some(placed.image_rect.intersect(placed.view_rect));
        readout(ui, picture, placed.hovered_pixel);
    });
    shown
}

fn readout(ui: &mut egui::Ui, picture: &Picture, px: Option<[usize; 2]>) {
    let text = match px {
        Some([x, y]) => {
            let i = y * picture.size[0] + x;
            match &picture.values {
                Some(v) if v.get(i).is_some_and(|d| d.is_finite()) => format!("({x}, {y}) depth {:.5}", v[i]),
                Some(_) => format!("({x}, {y})"),
                None => {
                    let c = picture.pixels.pixels[i].to_srgba_unmultiplied();
                    format!("({x}, {y}) rgba {} {} {} {}", c[0], c[1], c[2], c[3])
                }
            }
        }
        None => "drag to pan, scroll to zoom, double-click for 1:1 / fit".to_owned(),
    };
    ui.weak(text);
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;

    fn out(group: &str, name: &str, kind: OutputKind, w: usize, h: usize, v: f32) -> Output {
        let values = vec![v; w * h];
        Output {
            group: group.into(),
            name: name.into(),
            kind,
            image: Arc::new(ImageData { width: w, height: h, rgba: vec![200; w * h * 4], values }),
        }
    }

    #[test]
    fn six_faces_fold_into_one_cross_tab_and_the_rest_stay_single() {
        let mut outputs = vec![out("final", "final", OutputKind::Color, 4, 4, 0.0)];
        for f in ["px", "nx", "py", "ny", "pz", "nz"] {
            outputs.push(out("cube_faces", &format!("mirror/{f}"), OutputKind::Color, 2, 2, 0.0));
        }
        outputs.push(out("depth", "front", OutputKind::Depth, 4, 4, 0.5));
        outputs.push(out("cube_faces", "half/px", OutputKind::Color, 2, 2, 0.0));
        let answer = Answer { outputs, ..Default::default() };
        let t = tabs(&answer);
        assert_eq!(t.len(), 4);
        assert_eq!(
            t[1],
            Tab::Cube { group: "cube_faces".into(), name: "mirror".into(), faces: [1, 2, 3, 4, 5, 6] }
        );
        let labels: Vec<_> = t.iter().map(|t| tab_label(&answer, t)).collect();
        assert_eq!(labels, ["final", "cube mirror (cube)", "depth front", "cube half/px"]);
        let faces: Vec<&Output> = (1..7).map(|i| &answer.outputs[i]).collect();
        let (img, _, _) = cross(&faces);
        assert_eq!(img.size, [8, 6]);
        // +Y sits at column 1, row 0; the corner is empty.
        assert_ne!(img.pixels[2], Color32::TRANSPARENT);
        assert_eq!(img.pixels[0], Color32::TRANSPARENT);
    }

    #[test]
    fn depth_spans_its_covered_samples_and_leaves_the_clear_value_black() {
        let values = [0.2, 0.6, 1.0, 1.0];
        assert_eq!(depth_range(&values), Some((0.2, 0.6)));
        let (img, _) = false_color(&values, 2, 2, None);
        assert_eq!(img.pixels[0], turbo(0.0));
        assert_eq!(img.pixels[1], turbo(1.0));
        assert_eq!(img.pixels[3], Color32::BLACK);
        assert_eq!(depth_range(&[1.0, 1.0]), None);
        assert_ne!(turbo(0.0), turbo(1.0));
    }
}
