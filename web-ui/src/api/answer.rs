//! The JSON answer of `POST /v1/render` (CONTRACT.md), read generically: every `<image>`
//! (`{width, height, png_base64}`) anywhere in it becomes an [`Output`], its kind taken from the
//! key it sits under (`final`, `layers`, `depth`, `shadow_maps`, `cube_faces`, or an explicit
//! `"kind"` beside the image). New outputs the service learns to send show up without a change
//! here; the view draws each by its kind.

use std::sync::Arc;

use base64::Engine as _;

use super::{ApiError, Response};

/// How an output is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OutputKind {
    /// Colour with alpha (the final image, layers, cube faces): drawn as is, over a checkerboard.
    Color,
    /// Depth (layer depth, shadow maps): one channel, drawn in false colour between its extremes.
    Depth,
}

/// A decoded image: straight (not premultiplied) 8-bit sRGB RGBA for colour outputs; for depth
/// outputs the first channel as a float in `values` (the PNG's own precision, 8 or 16 bits).
#[derive(Clone, Debug, PartialEq)]
pub struct ImageData {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// RGBA, row-major, `width * height * 4` bytes.
    pub rgba: Vec<u8>,
    /// The first channel in `0..=1`, row-major (used for depth).
    pub values: Vec<f32>,
}

impl ImageData {
    /// Decodes a PNG.
    pub fn from_png(bytes: &[u8]) -> Result<Self, String> {
        let img =
            image::load_from_memory_with_format(bytes, image::ImageFormat::Png).map_err(|e| e.to_string())?;
        let (width, height) = (img.width() as usize, img.height() as usize);
        let values = match img.color() {
            image::ColorType::L8 | image::ColorType::L16 | image::ColorType::La8 | image::ColorType::La16 => {
                img.to_luma32f().into_raw()
            }
            _ => img.to_rgba32f().into_raw().chunks_exact(4).map(|p| p[0]).collect(),
        };
        Ok(ImageData { width, height, rgba: img.to_rgba8().into_raw(), values })
    }

    /// The RGBA of pixel (x, y).
    pub fn pixel(&self, x: usize, y: usize) -> [u8; 4] {
        let i = (y * self.width + x) * 4;
        [self.rgba[i], self.rgba[i + 1], self.rgba[i + 2], self.rgba[i + 3]]
    }
}

/// One image of the answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// The key it came under (`final`, `layers`, `depth`, ...).
    pub group: String,
    /// Its name inside the group (`front`; nested names joined with `/`, e.g. `mirror/px`);
    /// equal to `group` for a top-level image such as `final`.
    pub name: String,
    /// How to draw it.
    pub kind: OutputKind,
    /// The pixels.
    pub image: Arc<ImageData>,
}

impl Output {
    /// The cube face this output is, if its name ends in one (`px`, `nx`, ... or `+x`, `-x`, ...):
    /// 0..6 in the order +X, -X, +Y, -Y, +Z, -Z.
    pub fn cube_face(&self) -> Option<usize> {
        let last = self.name.rsplit(['/', '.', '_', ':', '-']).next().unwrap_or("");
        let tail = if self.name.len() >= 2 { &self.name[self.name.len() - 2..] } else { "" };
        let face = |s: &str| match s.to_ascii_lowercase().as_str() {
            "px" | "+x" | "posx" | "positive_x" => Some(0),
            "nx" | "-x" | "negx" | "negative_x" => Some(1),
            "py" | "+y" | "posy" | "positive_y" => Some(2),
            "ny" | "-y" | "negy" | "negative_y" => Some(3),
            "pz" | "+z" | "posz" | "positive_z" => Some(4),
            "nz" | "-z" | "negz" | "negative_z" => Some(5),
            _ => None,
        };
        face(last).or_else(|| if tail.starts_with(['+', '-']) { face(tail) } else { None })
    }

    /// The name without its cube-face suffix (the cube it belongs to).
    pub fn cube_name(&self) -> &str {
        let n = self.name.len();
        let cut = self.name[..n.saturating_sub(2)].trim_end_matches(['/', '.', '_', ':']);
        if cut.is_empty() { &self.group } else { cut }
    }
}

/// One pass's time.
#[derive(Clone, Debug, PartialEq)]
pub struct PassTime {
    /// The pass (`main`, `composite`, `shadow:sun`, ...).
    pub name: String,
    /// Milliseconds.
    pub ms: f64,
}

/// A render's answer.
#[derive(Clone, Debug, Default)]
pub struct Answer {
    /// Every image, `final` first, then in the order the answer lists them.
    pub outputs: Vec<Output>,
    /// The time of each pass, in the order the service ran them.
    pub passes: Vec<PassTime>,
    /// The service's warnings (unused uploads, ...).
    pub warnings: Vec<String>,
}

impl Answer {
    /// The final image.
    pub fn final_image(&self) -> Option<&Output> {
        self.outputs.iter().find(|o| o.group == "final")
    }

    /// The sum of the passes, in milliseconds.
    pub fn total_ms(&self) -> f64 {
        self.passes.iter().map(|p| p.ms).sum()
    }

    /// Reads a `/v1/render` JSON answer (or a bare PNG answer), with `Server-Timing`.
    pub fn from_response(resp: &Response) -> Result<Self, ApiError> {
        let server_timing = resp.header("server-timing").map(parse_server_timing).unwrap_or_default();
        let ct = resp.header("content-type").unwrap_or("");
        if ct.starts_with("image/png") {
            let image =
                ImageData::from_png(&resp.body).map_err(|e| ApiError::BadAnswer(format!("the PNG: {e}")))?;
            return Ok(Answer {
                outputs: vec![Output {
                    group: "final".into(),
                    name: "final".into(),
                    kind: OutputKind::Color,
                    image: Arc::new(image),
                }],
                passes: server_timing,
                warnings: Vec::new(),
            });
        }
        let doc: serde_json::Value = serde_json::from_slice(&resp.body)
            .map_err(|e| ApiError::BadAnswer(format!("the answer is not JSON ({e})")))?;
        Self::from_json(&doc, &server_timing)
    }

    /// Reads the JSON document; `server_timing` (in the service's order) orders the passes.
    pub fn from_json(doc: &serde_json::Value, server_timing: &[PassTime]) -> Result<Self, ApiError> {
        let obj =
            doc.as_object().ok_or_else(|| ApiError::BadAnswer("the answer is not a JSON object".into()))?;
        let mut outputs = Vec::new();
        // `final` first, then the rest in the answer's order.
        let mut keys: Vec<&String> = obj.keys().collect();
        keys.sort_by_key(|k| *k != "final");
        for key in keys {
            if key == "timings" || key == "warnings" {
                continue;
            }
            collect(key, key, None, &obj[key], default_kind(key), &mut outputs)?;
        }
        if !outputs.iter().any(|o| o.group == "final") {
            return Err(ApiError::BadAnswer("the answer has no `final` image".into()));
        }
        let mut passes: Vec<PassTime> = doc
            .pointer("/timings/passes_ms")
            .and_then(|v| v.as_object())
            .map(|m| {
                m.iter().filter_map(|(k, v)| Some(PassTime { name: k.clone(), ms: v.as_f64()? })).collect()
            })
            .unwrap_or_default();
        if passes.is_empty() {
            passes = server_timing.to_vec();
        } else {
            // JSON objects lose their order; Server-Timing keeps the service's (names sanitised).
            let rank = |name: &str| {
                server_timing.iter().position(|s| s.name == sanitise(name)).unwrap_or(usize::MAX)
            };
            passes.sort_by_key(|p| rank(&p.name));
        }
        let warnings = obj
            .get("warnings")
            .and_then(|w| w.as_array())
            .map(|a| a.iter().map(|w| w.as_str().map_or_else(|| w.to_string(), str::to_owned)).collect())
            .unwrap_or_default();
        Ok(Answer { outputs, passes, warnings })
    }
}

fn default_kind(key: &str) -> OutputKind {
    match key {
        "depth" | "depths" | "shadow_maps" | "shadows" => OutputKind::Depth,
        _ => OutputKind::Color,
    }
}

fn is_image(v: &serde_json::Value) -> bool {
    v.get("png_base64").is_some_and(|p| p.is_string())
}

fn collect(
    group: &str,
    name: &str,
    parent: Option<&str>,
    v: &serde_json::Value,
    kind: OutputKind,
    out: &mut Vec<Output>,
) -> Result<(), ApiError> {
    if is_image(v) {
        let kind = match v.get("kind").and_then(|k| k.as_str()) {
            Some("depth") => OutputKind::Depth,
            Some("color" | "colour") => OutputKind::Color,
            _ => kind,
        };
        let b64 = v["png_base64"].as_str().unwrap_or("");
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(b64)
            .map_err(|e| ApiError::BadAnswer(format!("`{name}`: bad base64 ({e})")))?;
        let image = ImageData::from_png(&bytes).map_err(|e| ApiError::BadAnswer(format!("`{name}`: {e}")))?;
        out.push(Output { group: group.to_owned(), name: name.to_owned(), kind, image: Arc::new(image) });
        return Ok(());
    }
    if let Some(map) = v.as_object() {
        for (k, child) in map {
            let child_name = match parent {
                None if name == group => k.clone(),
                _ => format!("{name}/{k}"),
            };
            collect(group, &child_name, Some(name), child, kind, out)?;
        }
    }
    Ok(())
}

/// `Server-Timing` pass names are the pass names with every non-alphanumeric byte made `_`.
fn sanitise(name: &str) -> String {
    name.replace(|c: char| !c.is_ascii_alphanumeric(), "_")
}

/// Parses `Server-Timing: main;dur=3.1, composite;dur=0.2`.
pub fn parse_server_timing(header: &str) -> Vec<PassTime> {
    header
        .split(',')
        .filter_map(|entry| {
            let mut parts = entry.split(';').map(str::trim);
            let name = parts.next().filter(|n| !n.is_empty())?.to_owned();
            let ms = parts.find_map(|p| p.strip_prefix("dur="))?.trim_matches('"').parse().ok()?;
            Some(PassTime { name, ms })
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A PNG of `w`×`h` filled by `f(x, y)`.
    pub(crate) fn png(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 4]) -> Vec<u8> {
        let img = image::RgbaImage::from_fn(w, h, |x, y| image::Rgba(f(x, y)));
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    }

    pub(crate) fn image_json(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 4]) -> serde_json::Value {
        serde_json::json!({
            "width": w, "height": h,
            "png_base64": base64::engine::general_purpose::STANDARD.encode(png(w, h, f)),
        })
    }

    #[test]
    fn every_image_in_the_answer_becomes_an_output_of_its_kind() {
        let red = |_, _| [255, 0, 0, 255];
        let doc = serde_json::json!({
            "layers": { "front": image_json(2, 2, red), "back": image_json(2, 2, red) },
            "final": image_json(4, 3, red),
            "depth": { "front": image_json(2, 2, |x, _| [x as u8 * 200, 0, 0, 255]) },
            "cube_faces": { "mirror": {
                "px": image_json(1, 1, red), "nx": image_json(1, 1, red), "py": image_json(1, 1, red),
                "ny": image_json(1, 1, red), "pz": image_json(1, 1, red), "nz": image_json(1, 1, red) } },
            "timings": { "passes_ms": { "main": 3.0, "composite": 0.5, "shadow:sun": 1.0 } },
            "warnings": ["upload `x.png` is not used"],
        });
        let st = parse_server_timing("shadow_sun;dur=1.000, main;dur=3.000, composite;dur=0.500");
        let a = Answer::from_json(&doc, &st).unwrap();
        let names: Vec<_> = a.outputs.iter().map(|o| format!("{}:{}", o.group, o.name)).collect();
        assert_eq!(names[0], "final:final");
        assert!(
            names.contains(&"layers:front".to_owned()) && names.contains(&"cube_faces:mirror/pz".to_owned())
        );
        assert_eq!(a.outputs.len(), 1 + 2 + 1 + 6);
        let depth = a.outputs.iter().find(|o| o.group == "depth").unwrap();
        assert_eq!(depth.kind, OutputKind::Depth);
        assert!(depth.image.values[1] > 0.7 && depth.image.values[0] == 0.0);
        let faces: Vec<_> = a.outputs.iter().filter_map(|o| o.cube_face()).collect();
        assert_eq!(faces.len(), 6);
        assert_eq!(a.outputs.iter().find(|o| o.name == "mirror/ny").unwrap().cube_name(), "mirror");
        // The service's order, from Server-Timing, not the JSON object's.
        let order: Vec<_> = a.passes.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(order, ["shadow:sun", "main", "composite"]);
        assert_eq!(a.total_ms(), 4.5);
        assert_eq!(a.warnings, ["upload `x.png` is not used"]);
        assert_eq!(a.final_image().unwrap().image.pixel(3, 2), [255, 0, 0, 255]);
    }

    #[test]
    fn an_answer_without_a_final_image_or_with_bad_base64_is_an_error() {
        let e = Answer::from_json(&serde_json::json!({ "layers": {} }), &[]).unwrap_err();
        assert!(e.to_string().contains("no `final` image"), "{e}");
        let bad = serde_json::json!({ "final": { "width": 1, "height": 1, "png_base64": "!!" } });
        assert!(Answer::from_json(&bad, &[]).unwrap_err().to_string().contains("base64"));
    }

    #[test]
    fn server_timing_parses_with_and_without_extras() {
        let t = parse_server_timing("main;dur=3.25, composite;desc=\"c\";dur=0.5, junk, x;dur=abc");
        assert_eq!(
            t,
            vec![PassTime { name: "main".into(), ms: 3.25 }, PassTime { name: "composite".into(), ms: 0.5 }]
        );
    }
}
