//! Compare: the editor's scene rendered twice, differing in one setting — the interpolation
//! (perspective or affine), every scene material's texture filter (nearest, bilinear, trilinear,
//! anisotropic), a height map as a bump map or as a displacement map (or neither), every shadow's
//! filter (hard, PCF widths, or no shadow), or one layer against the composite — shown with a
//! swipe, side by side, or as their difference, with each render's timings. A new axis is one
//! more [`Axis`] variant and its [`Axis::apply`].

use eframe::egui::{self, Color32, ColorImage, Pos2, Rect, Sense};

use crate::api::{Answer, Client, Pending, Upload};
use crate::plot::{BarSeries, Chart};
use crate::view::{self, IMAGE_OPTIONS, ImageView};

/// The setting two variants differ in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    /// The scene's `interpolation`.
    Interpolation,
    /// Every scene material's `texture.filter` (glTF materials keep their own).
    Filter,
    /// Each scene material's height map as a `bump` map, as a `displacement` map, or neither
    /// (`flat`).
    Relief,
    /// Every light's shadow filter: `hard` (pcf 1), `pcf2` (bilinear compare), `pcf3`, `pcf5`,
    /// or `none` (the shadow removed).
    Shadows,
    /// One layer alone (`composite` set to that layer) against the scene's composite.
    Layer,
}

/// How finely a bump map made a displacement map is tessellated, in pixels.
pub const RELIEF_MAX_EDGE_PX: f32 = 1.0;

impl Axis {
    /// Every axis.
    pub const ALL: [Axis; 5] = [Axis::Interpolation, Axis::Filter, Axis::Relief, Axis::Shadows, Axis::Layer];

    /// Its name in the UI.
    pub fn label(self) -> &'static str {
        match self {
            Axis::Interpolation => "Interpolation",
            Axis::Filter => "Texture filter",
            Axis::Relief => "Bump vs displacement",
            Axis::Shadows => "Shadow filter",
            Axis::Layer => "Layer vs composite",
        }
    }

    /// The values it takes for `scene` (the layers the scene's objects use, for [`Axis::Layer`]).
    pub fn choices(self, scene: &serde_json::Value) -> Vec<String> {
        let owned = |v: &[&str]| v.iter().map(|s| (*s).to_owned()).collect();
        match self {
            Axis::Interpolation => owned(&["perspective", "affine"]),
            Axis::Filter => owned(&["nearest", "bilinear", "trilinear", "anisotropic"]),
            Axis::Relief => owned(&["bump", "displacement", "flat"]),
            Axis::Shadows => owned(&["hard", "pcf2", "pcf3", "pcf5", "none"]),
            Axis::Layer => {
                let mut layers: Vec<String> = Vec::new();
                for o in scene.get("objects").and_then(|o| o.as_array()).into_iter().flatten() {
                    let l = o.get("layer").and_then(|l| l.as_str()).unwrap_or("main").to_owned();
                    if !layers.contains(&l) {
                        layers.push(l);
                    }
                }
                layers.push(COMPOSITED.to_owned());
                layers
            }
        }
    }

    /// The two values compared by default.
    pub fn defaults(self, scene: &serde_json::Value) -> (String, String) {
        let c = self.choices(scene);
        match self {
            Axis::Filter => ("trilinear".into(), "anisotropic".into()),
            Axis::Relief => ("bump".into(), "displacement".into()),
            Axis::Shadows => ("hard".into(), "pcf3".into()),
            _ => (c[0].clone(), c[c.len() - 1].clone()),
        }
    }

    /// `scene` with this axis set to `value`.
    pub fn apply(self, scene: &serde_json::Value, value: &str) -> Result<serde_json::Value, String> {
        let mut s = scene.clone();
        let obj = s.as_object_mut().ok_or("the scene is not a JSON object")?;
        match self {
            Axis::Interpolation => {
                obj.insert("interpolation".into(), value.into());
            }
            Axis::Filter => {
                let mut n = 0;
                for (_, m) in obj.get_mut("materials").and_then(|m| m.as_object_mut()).into_iter().flatten() {
                    if let Some(t) = m.get_mut("texture").and_then(|t| t.as_object_mut()) {
                        t.insert("filter".into(), value.into());
                        if value == "anisotropic" && !t.contains_key("anisotropy") {
                            t.insert("anisotropy".into(), 16.into());
                        }
                        n += 1;
                    }
                }
                if n == 0 {
                    return Err("no scene material has a texture to filter".to_owned());
                }
            }
            Axis::Relief => {
                let mut n = 0;
                for (_, m) in obj.get_mut("materials").and_then(|m| m.as_object_mut()).into_iter().flatten() {
                    let Some(m) = m.as_object_mut() else { continue };
                    // The height map and its scale, from either form (a height bump map, or a
                    // displacement map).
                    let height = m
                        .get("bump")
                        .filter(|b| b.get("height").is_some())
                        .map(|b| (b["height"].clone(), b.get("scale").cloned()));
                    let height = height.or_else(|| {
                        m.get("displacement").map(|d| (d["map"].clone(), d.get("scale").cloned()))
                    });
                    let Some((map, scale)) = height else { continue };
                    let scale = scale.unwrap_or_else(|| 1.0.into());
                    n += 1;
                    match value {
                        "bump" => {
                            m.remove("displacement");
                            if m.get("bump").is_none_or(|b| b.get("height").is_none()) {
                                m.insert("bump".into(), serde_json::json!({ "height": map, "scale": scale }));
                            }
                        }
                        "displacement" => {
                            m.remove("bump");
                            if m.get("displacement").is_none() {
                                let d = serde_json::json!({ "map": map, "scale": scale, "max_edge_px": RELIEF_MAX_EDGE_PX });
                                m.insert("displacement".into(), d);
                            }
                        }
                        _ => {
                            m.remove("bump");
                            m.remove("displacement");
                        }
                    }
                }
                if n == 0 {
                    return Err("no scene material has a height bump map or a displacement map".to_owned());
                }
            }
            Axis::Shadows => {
                let pcf = match value {
                    "hard" => Some(1),
                    "none" => None,
                    v => Some(v.trim_start_matches("pcf").parse::<u32>().map_err(|_| format!("`{v}`?"))?),
                };
                let mut n = 0;
                for light in obj.get_mut("lights").and_then(|l| l.as_array_mut()).into_iter().flatten() {
                    // `{ "directional": { ..., "shadow": {...} } }`, or a point or spot light.
                    for (_, l) in light.as_object_mut().into_iter().flatten() {
                        let Some(l) = l.as_object_mut().filter(|l| l.contains_key("shadow")) else {
                            continue;
                        };
                        n += 1;
                        match pcf {
                            Some(k) => {
                                if let Some(sh) = l.get_mut("shadow").and_then(|s| s.as_object_mut()) {
                                    sh.insert("pcf".into(), k.into());
                                }
                            }
                            None => {
                                l.remove("shadow");
                            }
                        }
                    }
                }
                if n == 0 {
                    return Err("no light casts shadows".to_owned());
                }
            }
            Axis::Layer => {
                if value != COMPOSITED {
                    obj.insert("composite".into(), value.into());
                }
            }
        }
        Ok(s)
    }
}

/// The [`Axis::Layer`] value that keeps the scene's own composite.
pub const COMPOSITED: &str = "composited";

/// How the two are shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// One image, A left of a draggable line and B right of it.
    Swipe,
    /// Both, next to each other.
    SideBySide,
    /// |A - B| per channel, amplified.
    Difference,
}

/// How far apart the two images are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiffStats {
    /// Largest difference of any channel (0..=255).
    pub max: u8,
    /// Mean absolute difference over RGB (0..=255).
    pub mean: f64,
    /// Pixels where any channel differs.
    pub differing: usize,
    /// PSNR over RGB in dB (infinite when identical).
    pub psnr: f64,
}

/// The per-channel difference `|a - b| × gain` (opaque), and its statistics. `None` if the
/// sizes differ.
pub fn difference(a: &ColorImage, b: &ColorImage, gain: f32) -> Option<(ColorImage, DiffStats)> {
    if a.size != b.size {
        return None;
    }
    let (mut max, mut sum, mut sq, mut differing) = (0u8, 0u64, 0f64, 0usize);
    let pixels = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| {
            let (p, q) = (p.to_srgba_unmultiplied(), q.to_srgba_unmultiplied());
            let d: [u8; 4] = std::array::from_fn(|i| p[i].abs_diff(q[i]));
            if d.iter().any(|&c| c > 0) {
                differing += 1;
            }
            for &c in &d[..3] {
                sum += c as u64;
                sq += (c as f64) * (c as f64);
            }
            max = max.max(*d.iter().max().unwrap_or(&0));
            let amp = |c: u8| ((c as f32) * gain).min(255.0) as u8;
            Color32::from_rgb(amp(d[0].max(d[3])), amp(d[1].max(d[3])), amp(d[2].max(d[3])))
        })
        .collect();
    let n = (a.pixels.len() * 3).max(1) as f64;
    let mse = sq / n;
    let psnr = if mse == 0.0 { f64::INFINITY } else { 10.0 * (255.0f64 * 255.0 / mse).log10() };
    Some((ColorImage::new(a.size, pixels), DiffStats { max, mean: sum as f64 / n, differing, psnr }))
}

/// One variant's state.
#[derive(Default)]
struct Side {
    value: String,
    pending: Option<Pending<Answer>>,
    answer: Option<Answer>,
    error: Option<String>,
    picture: Option<(egui::TextureHandle, ColorImage)>,
}

/// The compare panel.
pub struct ComparePanel {
    /// The setting compared.
    pub axis: Axis,
    /// How the two are shown.
    pub mode: Mode,
    sides: [Side; 2],
    split: f32,
    gain: f32,
    diff: Option<(egui::TextureHandle, DiffStats)>,
    view: ImageView,
    /// The scene generation and settings last rendered (to re-render on change).
    rendered: Option<(u64, Axis, String, String)>,
    note: Option<String>,
}

impl Default for ComparePanel {
    fn default() -> Self {
        ComparePanel {
            axis: Axis::Interpolation,
            mode: Mode::Swipe,
            sides: [
                Side { value: "perspective".into(), ..Default::default() },
                Side { value: "affine".into(), ..Default::default() },
            ],
            split: 0.5,
            gain: 4.0,
            diff: None,
            view: ImageView::default(),
            rendered: None,
            note: None,
        }
    }
}

impl ComparePanel {
    /// Whether either render is still running.
    pub fn busy(&self) -> bool {
        self.sides.iter().any(|s| s.pending.is_some())
    }

    /// The two renders' timings.
    pub fn chart(&self) -> Chart {
        Chart::Passes(
            self.sides
                .iter()
                .zip(["A", "B"])
                .filter_map(|(s, ab)| {
                    let a = s.answer.as_ref()?;
                    Some(BarSeries { label: format!("{ab}: {}", s.value), passes: a.passes.clone() })
                })
                .collect(),
        )
    }

    /// Renders both variants of `scene` (unless they are rendered already for this generation).
    pub fn render(
        &mut self,
        client: &Client,
        ctx: &egui::Context,
        scene: &str,
        uploads: &[Upload],
        generation: u64,
    ) {
        let key = (generation, self.axis, self.sides[0].value.clone(), self.sides[1].value.clone());
        if self.rendered.as_ref() == Some(&key) {
            return;
        }
        self.rendered = Some(key);
        self.diff = None;
        self.note = None;
        let parsed: Result<serde_json::Value, String> =
            serde_json::from_str(scene).map_err(|e| e.to_string());
        for side in &mut self.sides {
            side.pending = None;
            side.error = None;
            match parsed.clone().and_then(|s| self.axis.apply(&s, &side.value)) {
                Ok(v) => {
                    let text = serde_json::to_string(&v).unwrap_or_default();
                    let ctx = ctx.clone();
                    side.pending = Some(client.render(&text, uploads, move || ctx.request_repaint()));
                }
                Err(e) => side.error = Some(format!("cannot make this variant: {e}")),
            }
        }
    }

    /// Forgets what was rendered, so the next [`Self::render`] renders again.
    pub fn invalidate(&mut self) {
        self.rendered = None;
    }

    /// Cancels both renders (they are not re-rendered until the scene or a setting changes, or
    /// Render is pressed).
    pub fn cancel(&mut self) {
        for s in &mut self.sides {
            if s.pending.take().is_some() {
                s.error = Some("cancelled".into());
            }
        }
    }

    /// Takes the renders' answers.
    pub fn tick(&mut self, ctx: &egui::Context) {
        let mut arrived = false;
        for (i, side) in self.sides.iter_mut().enumerate() {
            if let Some(r) = side.pending.as_mut().and_then(|p| p.poll()) {
                side.pending = None;
                arrived = true;
                match r {
                    Ok(a) => {
                        side.picture = a.final_image().map(|o| {
                            let img = view::color_image(&o.image);
                            (ctx.load_texture(format!("compare/{i}"), img.clone(), IMAGE_OPTIONS), img)
                        });
                        side.answer = Some(a);
                        side.error = None;
                    }
                    Err(e) => side.error = Some(e.to_string()),
                }
            }
        }
        if arrived {
            self.update_diff(ctx);
        }
    }

    fn update_diff(&mut self, ctx: &egui::Context) {
        self.diff = None;
        self.note = None;
        if let (Some((_, a)), Some((_, b))) = (&self.sides[0].picture, &self.sides[1].picture) {
            match difference(a, b, self.gain) {
                Some((img, stats)) => {
                    self.diff = Some((ctx.load_texture("compare/diff", img, IMAGE_OPTIONS), stats));
                }
                None => self.note = Some(format!("the sizes differ ({:?} and {:?})", a.size, b.size)),
            }
        }
    }

    /// Draws the controls and the comparison. `scene` is the editor's text (for the choices).
    pub fn ui(&mut self, ui: &mut egui::Ui, scene: &str) {
        let parsed: serde_json::Value = serde_json::from_str(scene).unwrap_or(serde_json::Value::Null);
        ui.horizontal_wrapped(|ui| {
            ui.label("Compare");
            let before = self.axis;
            egui::ComboBox::from_id_salt("compare-axis").selected_text(self.axis.label()).show_ui(ui, |ui| {
                for a in Axis::ALL {
                    ui.selectable_value(&mut self.axis, a, a.label());
                }
            });
            if self.axis != before {
                let (a, b) = self.axis.defaults(&parsed);
                self.sides[0].value = a;
                self.sides[1].value = b;
            }
            let choices = self.axis.choices(&parsed);
            for (i, ab) in ["A", "B"].into_iter().enumerate() {
                ui.label(ab);
                egui::ComboBox::from_id_salt(("compare-side", i))
                    .selected_text(&self.sides[i].value)
                    .show_ui(ui, |ui| {
                        for c in &choices {
                            ui.selectable_value(&mut self.sides[i].value, c.clone(), c);
                        }
                    });
            }
            ui.separator();
            ui.selectable_value(&mut self.mode, Mode::Swipe, "Swipe");
            ui.selectable_value(&mut self.mode, Mode::SideBySide, "Side by side");
            ui.selectable_value(&mut self.mode, Mode::Difference, "Difference");
            if self.mode == Mode::Difference
                && ui
                    .add(egui::Slider::new(&mut self.gain, 1.0..=64.0).logarithmic(true).text("gain"))
                    .changed()
            {
                let ctx = ui.ctx().clone();
                self.update_diff(&ctx);
            }
            ui.separator();
            self.view.toolbar(ui);
        });
        for (side, ab) in self.sides.iter().zip(["A", "B"]) {
            let status = match (&side.pending, &side.answer, &side.error) {
                (Some(p), _, _) => format!("rendering… {:.1} s", p.elapsed().as_secs_f64()),
                (None, _, Some(e)) => e.clone(),
                (None, Some(a), None) => format!("{:.1} ms over {} passes", a.total_ms(), a.passes.len()),
                (None, None, None) => "not rendered yet".to_owned(),
            };
            let color = if side.error.is_some() {
                Color32::from_rgb(255, 150, 140)
            } else {
                ui.visuals().text_color()
            };
            ui.horizontal(|ui| {
                if side.pending.is_some() {
                    ui.spinner();
                }
                ui.colored_label(color, format!("{ab} ({}): {status}", side.value));
            });
        }
        if let Some((_, s)) = &self.diff {
            let psnr = if s.psnr.is_finite() {
                format!("{:.2} dB", s.psnr)
            } else {
                "infinite (identical)".to_owned()
            };
            ui.label(format!(
                "Difference: {} pixels differ, largest {} / 255, mean {:.3}, PSNR {psnr}",
                s.differing, s.max, s.mean
            ));
        }
        if let Some(n) = &self.note {
            ui.colored_label(Color32::from_rgb(240, 180, 90), n);
        }
        let (Some((ta, ia)), Some((tb, _))) = (&self.sides[0].picture, &self.sides[1].picture) else {
            ui.weak("The comparison shows once both variants rendered.");
            return;
        };
        let size = ia.size;
        match self.mode {
            Mode::Swipe => {
                let placed = self.view.frame(ui, size, "swipe");
                let painter = ui.painter_at(placed.view_rect);
                painter.rect_filled(placed.view_rect, 0.0, Color32::from_gray(24));
                view::checkerboard(&painter, placed.image_rect);
                let r = placed.image_rect;
                let x = r.min.x + r.width() * self.split;
                let uv = |f0: f32, f1: f32| Rect::from_min_max(Pos2::new(f0, 0.0), Pos2::new(f1, 1.0));
                let left = Rect::from_min_max(r.min, Pos2::new(x, r.max.y));
                let right = Rect::from_min_max(Pos2::new(x, r.min.y), r.max);
                painter.image(ta.id(), left, uv(0.0, self.split), Color32::WHITE);
                painter.image(tb.id(), right, uv(self.split, 1.0), Color32::WHITE);
                painter.vline(x, placed.view_rect.y_range(), egui::Stroke::new(2.0, Color32::WHITE));
                let handle =
                    Rect::from_center_size(Pos2::new(x, placed.view_rect.center().y), egui::vec2(14.0, 40.0));
                let h = ui.interact(handle.expand(4.0), ui.scope_id().with("swipe-handle"), Sense::drag());
                painter.rect_filled(
                    handle,
                    4.0,
                    if h.hovered() { Color32::WHITE } else { Color32::LIGHT_GRAY },
                );
                if h.dragged() && r.width() > 0.0 {
                    self.split = (self.split + h.drag_delta().x / r.width()).clamp(0.0, 1.0);
                }
                painter.text(
                    placed.view_rect.left_top() + egui::vec2(8.0, 8.0),
                    egui::Align2::LEFT_TOP,
                    format!("A: {}", self.sides[0].value),
                    egui::FontId::proportional(14.0),
                    Color32::WHITE,
                );
                painter.text(
                    placed.view_rect.right_top() + egui::vec2(-8.0, 8.0),
                    egui::Align2::RIGHT_TOP,
                    format!("B: {}", self.sides[1].value),
                    egui::FontId::proportional(14.0),
                    Color32::WHITE,
                );
            }
            Mode::SideBySide => {
                let view = &mut self.view;
                ui.columns(2, |cols| {
                    for (col, (t, label)) in
                        cols.iter_mut().zip([(ta, &self.sides[0].value), (tb, &self.sides[1].value)])
                    {
                        col.label(label.as_str());
                        let placed = view.frame(col, size, label);
                        let painter = col.painter_at(placed.view_rect);
                        painter.rect_filled(placed.view_rect, 0.0, Color32::from_gray(24));
                        view::checkerboard(&painter, placed.image_rect);
                        painter.image(
                            t.id(),
                            placed.image_rect,
                            Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
                            Color32::WHITE,
                        );
                    }
                });
            }
            Mode::Difference => {
                if let Some((t, _)) = &self.diff {
                    let placed = self.view.frame(ui, size, "difference");
                    let painter = ui.painter_at(placed.view_rect);
                    painter.rect_filled(placed.view_rect, 0.0, Color32::BLACK);
                    painter.image(
                        t.id(),
                        placed.image_rect,
                        Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
                        Color32::WHITE,
                    );
                }
            }
        }
    }

    /// The errors of the last renders, if any.
    pub fn errors(&self) -> Vec<&str> {
        self.sides.iter().filter_map(|s| s.error.as_deref()).collect()
    }

    /// The two variants' last answers.
    pub fn answers(&self) -> [Option<&Answer>; 2] {
        [self.sides[0].answer.as_ref(), self.sides[1].answer.as_ref()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> serde_json::Value {
        serde_json::json!({
            "materials": {
                "g": { "texture": { "map": "tiles", "filter": "nearest" } },
                "plain": { "color": [1, 0, 0] }
            },
            "objects": [ { "mesh": "a", "layer": "back" }, { "mesh": "b", "layer": "front" }, { "mesh": "c" } ],
            "composite": { "over": ["front", "back"] }
        })
    }

    #[test]
    fn each_axis_changes_only_its_setting() {
        let s = scene();
        let a = Axis::Interpolation.apply(&s, "affine").unwrap();
        assert_eq!(a["interpolation"], "affine");
        assert_eq!(a["materials"], s["materials"]);
        let f = Axis::Filter.apply(&s, "anisotropic").unwrap();
        assert_eq!(f["materials"]["g"]["texture"]["filter"], "anisotropic");
        assert_eq!(f["materials"]["g"]["texture"]["anisotropy"], 16);
        assert!(f["materials"]["plain"].get("texture").is_none());
        assert_eq!(Axis::Layer.choices(&s), ["back", "front", "main", COMPOSITED]);
        assert_eq!(Axis::Layer.apply(&s, "front").unwrap()["composite"], "front");
        assert_eq!(Axis::Layer.apply(&s, COMPOSITED).unwrap(), s);
        let untextured = serde_json::json!({ "materials": { "m": { "color": [1, 1, 1] } } });
        assert!(Axis::Filter.apply(&untextured, "nearest").is_err());
        assert_eq!(Axis::Filter.defaults(&s), ("trilinear".into(), "anisotropic".into()));
        assert!(Axis::Relief.apply(&s, "bump").is_err(), "nothing to bump or displace");
    }

    #[test]
    fn relief_turns_a_height_map_into_a_bump_or_a_displacement() {
        let s = serde_json::json!({ "materials": {
            "peel": { "bump": { "height": "dimples", "scale": 0.01 } },
            "rind": { "displacement": { "map": "dimples", "scale": 0.02, "max_edge_px": 2 } },
            "tiles": { "bump": { "normal": "n.png" } },
            "plain": { "color": [1, 1, 1] }
        } });
        let d = Axis::Relief.apply(&s, "displacement").unwrap();
        assert_eq!(
            d["materials"]["peel"],
            serde_json::json!({ "displacement": { "map": "dimples", "scale": 0.01, "max_edge_px": RELIEF_MAX_EDGE_PX } })
        );
        assert_eq!(d["materials"]["rind"], s["materials"]["rind"], "already displaced, as it was");
        assert_eq!(d["materials"]["tiles"], s["materials"]["tiles"], "a normal map has no height");
        let b = Axis::Relief.apply(&s, "bump").unwrap();
        assert_eq!(b["materials"]["peel"], s["materials"]["peel"]);
        assert_eq!(
            b["materials"]["rind"],
            serde_json::json!({ "bump": { "height": "dimples", "scale": 0.02 } })
        );
        let f = Axis::Relief.apply(&s, "flat").unwrap();
        assert_eq!(f["materials"]["peel"], serde_json::json!({}));
        assert_eq!(f["materials"]["rind"], serde_json::json!({}));
        assert_eq!(f["materials"]["plain"], s["materials"]["plain"]);
        assert_eq!(Axis::Relief.defaults(&s), ("bump".into(), "displacement".into()));
    }

    #[test]
    fn shadows_set_every_shadow_s_filter_or_remove_it() {
        let s = serde_json::json!({ "lights": [
            { "directional": { "direction": [0, -1, 0], "shadow": { "size": 512 } } },
            { "point": { "position": [0, 2, 0] } },
            { "spot": { "position": [0, 2, 0], "shadow": {} } }
        ] });
        let hard = Axis::Shadows.apply(&s, "hard").unwrap();
        assert_eq!(hard["lights"][0]["directional"]["shadow"], serde_json::json!({ "size": 512, "pcf": 1 }));
        assert_eq!(hard["lights"][1], s["lights"][1], "a light without a shadow keeps none");
        assert_eq!(hard["lights"][2]["spot"]["shadow"]["pcf"], 1);
        let five = Axis::Shadows.apply(&s, "pcf5").unwrap();
        assert_eq!(five["lights"][2]["spot"]["shadow"]["pcf"], 5);
        let none = Axis::Shadows.apply(&s, "none").unwrap();
        assert!(none["lights"][0]["directional"].get("shadow").is_none());
        assert!(none["lights"][2]["spot"].get("shadow").is_none());
        assert!(Axis::Shadows.apply(&serde_json::json!({ "lights": [] }), "hard").is_err());
        assert!(Axis::Shadows.apply(&s, "pcfx").is_err());
        assert_eq!(Axis::Shadows.defaults(&s), ("hard".into(), "pcf3".into()));
    }

    #[test]
    fn the_difference_counts_and_amplifies() {
        let a = ColorImage::new([2, 1], vec![Color32::from_rgb(10, 10, 10), Color32::from_rgb(0, 0, 0)]);
        let b = ColorImage::new([2, 1], vec![Color32::from_rgb(10, 10, 10), Color32::from_rgb(4, 0, 0)]);
        let (img, s) = difference(&a, &b, 8.0).unwrap();
        assert_eq!(s.differing, 1);
        assert_eq!(s.max, 4);
        assert!((s.mean - 4.0 / 6.0).abs() < 1e-9);
        assert!(s.psnr.is_finite() && s.psnr > 30.0);
        assert_eq!(img.pixels[1], Color32::from_rgb(32, 0, 0));
        assert_eq!(img.pixels[0], Color32::BLACK);
        assert!(difference(&a, &a, 1.0).unwrap().1.psnr.is_infinite());
        assert!(difference(&a, &ColorImage::new([1, 1], vec![Color32::BLACK]), 1.0).is_none());
    }
}
