//! Khronos glTF sample models rendered end to end: a scene (inline JSON) naming the model →
//! `render_scene` → 8-bit sRGB, each framed like its Khronos screenshot in
//! `fixtures/gltf/screenshots/` (Duck has none there: it is seen through the camera its own file
//! holds), and compared against a blessed render in `fixtures/reference/gltf/<model>.png`.
//! TextureCoordinateTest and TextureSettingsTest are also checked pixel by pixel against what
//! their textures say, so that the references are not the only judge of texture orientation
//! and wrapping.
//!
//! **Re-blessing** (after a deliberate change in the output, and only after looking at the new
//! images next to the screenshots): `TESSEL_BLESS=1 cargo test -p tessel-tests --test
//! gltf_render` writes the references instead of comparing against them; the spot checks still
//! run. A failed comparison leaves the fresh render in the system temporary directory
//! (`tessel-gltf-<model>.png`) and names it.

use glam::DVec3;
use serde_json::{Value, json};
use tessel_core::color::linear_to_srgb_u8;
use tessel_core::decode::gltf::import_model;
use tessel_core::output::encode::{self, Encoding8};
use tessel_core::texture::Texture;
use tessel_core::{Assets, Cancel, Limits};
use tessel_tests::harness::Camera;

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures");

/// Output size (square) and samples per pixel of every render here.
const SIZE: u32 = 256;
const SAMPLES: u32 = 4;

/// Against the reference: no channel of any pixel may differ by more than `MAX_DIFF` (8-bit
/// codes), and fewer than `MAX_SHARE_OVER_1` of the pixels by more than 1. Rendering is
/// deterministic (runs and thread counts give identical bytes), so this only leaves room for
/// floating-point differences across machines and compilers.
const MAX_DIFF: u8 = 2;
const MAX_SHARE_OVER_1: f64 = 0.005;

fn fixture(path: &str) -> Vec<u8> {
    let full = format!("{FIXTURES}/{path}");
    std::fs::read(&full).unwrap_or_else(|e| panic!("{full}: {e}"))
}

/// An 8-bit sRGB render: the encoded PNG, its straight RGBA pixels (row 0 at the top) and the
/// premultiplied linear pixels they came from.
struct Render {
    png: Vec<u8>,
    pixels: Vec<[u8; 4]>,
    linear: Vec<[f32; 4]>,
}

impl Render {
    fn at(&self, x: u32, y: u32) -> [u8; 4] {
        self.pixels[(y * SIZE + x) as usize]
    }
}

/// Renders the scene `scene`, whose one object is the glTF `model` from `fixtures/gltf/`.
fn render(model: &str, scene: &Value) -> Render {
    let mut assets = Assets::new();
    assets.insert(model, fixture(&format!("gltf/{model}")));
    let json = serde_json::to_vec(scene).unwrap();
    let frame = tessel_core::render_scene(&json, &assets, &Limits::default(), &Cancel::new())
        .unwrap_or_else(|e| panic!("{model}: {e}"));
    assert_eq!((frame.image.width, frame.image.height), (SIZE, SIZE));
    let pixels = frame.image.pixels.iter().map(|&p| encode::to_rgba8(p, Encoding8::Srgb)).collect();
    let png = encode::png(&frame.image, Encoding8::Srgb).unwrap();
    Render { png, pixels, linear: frame.image.pixels }
}

fn blessing() -> bool {
    std::env::var_os("TESSEL_BLESS").is_some_and(|v| v == "1")
}

/// Compares `r` with `fixtures/reference/gltf/<stem>.png`, or writes it there when blessing.
fn check_reference(stem: &str, r: &Render) {
    let path = format!("{FIXTURES}/reference/gltf/{stem}.png");
    if blessing() {
        std::fs::create_dir_all(format!("{FIXTURES}/reference/gltf")).unwrap();
        std::fs::write(&path, &r.png).unwrap();
        eprintln!("blessed {path}");
        return;
    }
    let bytes = std::fs::read(&path)
        .unwrap_or_else(|e| panic!("{path}: {e} (write the references with TESSEL_BLESS=1)"));
    let reference = image::load_from_memory(&bytes).unwrap().to_rgba8();
    assert_eq!(reference.dimensions(), (SIZE, SIZE), "{path}");
    let (mut max, mut over_1) = (0u8, 0usize);
    for (a, b) in r.pixels.iter().zip(reference.pixels()) {
        let d = (0..4).map(|c| a[c].abs_diff(b.0[c])).max().unwrap();
        max = max.max(d);
        over_1 += usize::from(d > 1);
    }
    let share = over_1 as f64 / f64::from(SIZE * SIZE);
    eprintln!("{stem}: max |diff| {max}, {over_1} pixels differ by more than 1");
    if max > MAX_DIFF || share >= MAX_SHARE_OVER_1 {
        let fresh = std::env::temp_dir().join(format!("tessel-gltf-{stem}.png"));
        std::fs::write(&fresh, &r.png).unwrap();
        panic!(
            "{stem}: the render differs from {path} by up to {max} (limit {MAX_DIFF}), {over_1} pixels \
             ({:.3} %) by more than 1 (limit {} %); the fresh render is {}",
            share * 100.0,
            MAX_SHARE_OVER_1 * 100.0,
            fresh.display()
        );
    }
}

/// The scene's `camera`, for projecting known points (the renders' gluLookAt/gluPerspective).
fn camera_of(scene: &Value) -> Camera {
    let v = |k: &str| {
        let a = scene["camera"][k].as_array().unwrap();
        DVec3::new(a[0].as_f64().unwrap(), a[1].as_f64().unwrap(), a[2].as_f64().unwrap())
    };
    let fov = scene["camera"]["fov_y"].as_f64().unwrap();
    Camera::new(v("eye"), v("target"), v("up"), fov, SIZE, SIZE, 0.1, 100.0)
}

/// The pixel a world point falls in.
fn pixel_of(cam: &Camera, p: DVec3) -> (u32, u32) {
    let (x, y) = cam.to_window(p).expect("in front of the camera");
    assert!((0.0..f64::from(SIZE)).contains(&x) && (0.0..f64::from(SIZE)).contains(&y), "{p} is off screen");
    (x as u32, y as u32)
}

/// Asserts that the four corner pixels show the opaque background `srgb`.
#[track_caller]
fn assert_background_corners(r: &Render, srgb: [u8; 3]) {
    for (x, y) in [(0, 0), (SIZE - 1, 0), (0, SIZE - 1), (SIZE - 1, SIZE - 1)] {
        assert_eq!(r.at(x, y), [srgb[0], srgb[1], srgb[2], 255], "corner ({x}, {y})");
    }
}

/// Asserts that each channel of `got` is within 2 codes of `want`.
#[track_caller]
fn assert_near(got: [u8; 4], want: [u8; 3], what: &str) {
    let ok = (0..3).all(|c| got[c].abs_diff(want[c]) <= 2) && got[3] == 255;
    assert!(ok, "{what}: {got:?}, want {want:?}");
}

// ---------------------------------------------------------------------------------------------
// BoxTextured
// ---------------------------------------------------------------------------------------------

/// The unit cube with the Cesium logo on every face, seen as in its screenshot: from +x, −z and
/// above, so that the +x face (on the left) shows the logo mirrored, as the file's texture
/// coordinates have it, the −z face (on the right) shows it the right way round, and the top
/// shows a sliver of it, with the sky half on the left.
#[test]
fn box_textured_matches_its_reference() {
    let scene = json!({
        "version": 1,
        "image": { "width": SIZE, "height": SIZE, "samples": SAMPLES },
        "camera": { "eye": [1.6, 0.73, -1.04], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 50,
                    "near": 0.1, "far": 100 },
        "background": [0.2159, 0.2159, 0.2159, 1],
        "ambient": [0.2, 0.2, 0.2],
        "lights": [{ "directional": { "direction": [-0.8, -0.1, 0.6], "intensity": 0.9 } }],
        "objects": [{ "gltf": "BoxTextured.glb" }]
    });
    let r = render("BoxTextured.glb", &scene);
    check_reference("BoxTextured", &r);
    assert_background_corners(&r, [128, 128, 128]);
}

// ---------------------------------------------------------------------------------------------
// TextureCoordinateTest
// ---------------------------------------------------------------------------------------------

/// One of TextureCoordinateTest's four quads: in the plane z = 0, facing −z, each showing its
/// corner (0.4 × 0.4 in uv) of the one texture, tinted by its material's base colour.
struct Quad {
    label: &'static str,
    /// The world x and y of its centre (its extent is ±0.5 about it).
    centre: (f64, f64),
    /// Its material's `baseColorFactor` (RGB).
    tint: [f32; 3],
    /// Which screen quadrant it must appear in: (right, bottom).
    screen: (bool, bool),
}

const QUADS: [Quad; 4] = [
    Quad { label: "Top Left", centre: (0.7, 0.7), tint: [1.0, 1.0, 0.0], screen: (false, false) },
    Quad { label: "Top Right", centre: (-0.7, 0.7), tint: [1.0, 0.1, 0.0], screen: (true, false) },
    Quad { label: "Bottom Left", centre: (0.7, -0.7), tint: [0.0, 0.2, 1.0], screen: (false, true) },
    Quad { label: "Bottom Right", centre: (-0.7, -0.7), tint: [0.0, 1.0, 0.0], screen: (true, true) },
];

/// The texture coordinates the file gives world point (x, y) of a quad: u runs against x (the
/// model is seen from −z, so +x is on the screen's left) and v against y, from 0 at the outer
/// corners (|x| = |y| = 1.2) to 0.4 (or from 1 to 0.6) at the inner ones.
fn tct_uv(x: f64, y: f64) -> (f64, f64) {
    (0.5 - 0.4 * x - 0.02 * x.signum(), 0.5 - 0.4 * y - 0.02 * y.signum())
}

/// The mean of the texture's RGB at `uv` (nearest texel; it is black and white).
fn ink(texture: &Texture, (u, v): (f64, f64)) -> f64 {
    let level = &texture.levels[0];
    let x = ((u * f64::from(level.width)) as u32).min(level.width - 1);
    let y = ((v * f64::from(level.height)) as u32).min(level.height - 1);
    let t = level.texel(x, y);
    f64::from(t[0] + t[1] + t[2]) / 3.0
}

/// Whether pixel (x, y) shows a quad's label box: 34 to 140 texels in from the texture's
/// nearest vertical edge, 38 to 96 in from its nearest horizontal one. That holds the label
/// ("Top Left" and so on, 43 to 130 and 47 to 85 texels in) and none of the checkered corner
/// marks (up to 29 texels in) or the crosses (185 to 225).
fn in_label_box(cam: &Camera, x: u32, y: u32) -> bool {
    let d = cam.ray(f64::from(x) + 0.5, f64::from(y) + 0.5);
    let hit = cam.eye + d * (-cam.eye.z / d.z);
    let (u, v) = tct_uv(hit.x, hit.y);
    let (du, dv) = (u.min(1.0 - u) * 512.0, v.min(1.0 - v) * 512.0);
    (34.0..=140.0).contains(&du) && (38.0..=96.0).contains(&dv)
}

/// A change of texture coordinates, to test a mapping against.
type Flip = fn((f64, f64)) -> (f64, f64);

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

/// The four quads with their labels in the screenshot's places: yellow "Top Left" top left,
/// orange "Top Right" top right, blue "Bottom Left" bottom left, green "Bottom Right" bottom
/// right, each with its checkered corner outwards, its label reading the right way round, and
/// the grey back plane behind them.
#[test]
fn texture_coordinate_test_puts_each_label_in_its_quadrant() {
    let scene = json!({
        "version": 1,
        "image": { "width": SIZE, "height": SIZE, "samples": SAMPLES },
        "camera": { "eye": [0, 0, -3.07], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 45,
                    "near": 0.1, "far": 100 },
        "background": [0.136, 0.136, 0.314, 1],
        "ambient": [0, 0, 0],
        "lights": [{ "directional": { "direction": [0, 0, 1], "intensity": 1 } }],
        "objects": [{ "gltf": "TextureCoordinateTest.gltf" }]
    });
    let r = render("TextureCoordinateTest.gltf", &scene);
    check_reference("TextureCoordinateTest", &r);
    assert_background_corners(&r, [103, 103, 152]);
    let cam = camera_of(&scene);
    // Lit head-on with no ambient, a quad's plain (white) texels show its tint exactly.
    let half = SIZE / 2;
    for q in &QUADS {
        let (cx, cy) = q.centre;
        let (x, y) = pixel_of(&cam, DVec3::new(cx, cy, 0.0));
        assert_eq!((x >= half, y >= half), q.screen, "{}: centre at pixel ({x}, {y})", q.label);
        assert_near(r.at(x, y), q.tint.map(linear_to_srgb_u8), q.label);
    }
    // The back plane (base colour 0.5) shows between the quads.
    let (x, y) = pixel_of(&cam, DVec3::ZERO);
    assert_near(r.at(x, y), [188; 3], "back plane");

    // The texture's black and white, pixel by pixel over each label's box, against what the quad
    // shows: it must correlate with the file's mapping, and far less with the same texture
    // flipped (uv (0, 0) taken as the bottom-left, or u reversed). Measured: 0.994 to 0.995 as
    // the file maps it, 0.04 with v flipped, 0.46 to 0.51 with u flipped, 0.04 with both.
    let model = import_model(
        "TextureCoordinateTest.gltf",
        &fixture("gltf/TextureCoordinateTest.gltf"),
        &Assets::new(),
        &Limits::default(),
    )
    .unwrap();
    let texture = &model.images[0];
    let flips: [(&str, Flip); 4] = [
        ("as the file says", |uv| uv),
        ("v flipped", |(u, v)| (u, 1.0 - v)),
        ("u flipped", |(u, v)| (1.0 - u, v)),
        ("both flipped", |(u, v)| (1.0 - u, 1.0 - v)),
    ];
    for q in &QUADS {
        let (cx, cy) = q.centre;
        let tint = q.tint.map(f64::from);
        let tint2: f64 = tint.iter().map(|t| t * t).sum();
        let (x0, y0) = pixel_of(&cam, DVec3::new(cx + 0.5, cy + 0.5, 0.0));
        let (x1, y1) = pixel_of(&cam, DVec3::new(cx - 0.5, cy - 0.5, 0.0));
        let mut shown = Vec::new();
        let mut expected: Vec<Vec<f64>> = vec![Vec::new(); flips.len()];
        for py in y0 + 2..y1 - 1 {
            for px in x0 + 2..x1 - 1 {
                if !in_label_box(&cam, px, py) {
                    continue;
                }
                // How much of the tint the pixel shows: 1 on white texels, 0 on black.
                let p = r.linear[(py * SIZE + px) as usize];
                shown.push((0..3).map(|c| f64::from(p[c]) * tint[c]).sum::<f64>() / tint2);
                for (k, (_, flip)) in flips.iter().enumerate() {
                    // The texture averaged over the pixel (4 × 4 rays onto the plane z = 0).
                    let mut sum = 0.0;
                    for j in 0..4 {
                        for i in 0..4 {
                            let (sx, sy) = (
                                f64::from(px) + (f64::from(i) + 0.5) / 4.0,
                                f64::from(py) + (f64::from(j) + 0.5) / 4.0,
                            );
                            let d = cam.ray(sx, sy);
                            let hit = cam.eye + d * (-cam.eye.z / d.z);
                            sum += ink(texture, flip(tct_uv(hit.x, hit.y)));
                        }
                    }
                    expected[k].push(sum / 16.0);
                }
            }
        }
        let c: Vec<f64> = expected.iter().map(|e| correlation(&shown, e)).collect();
        assert!(c[0] > 0.95, "{}: the texture as the file maps it correlates only {:.3}", q.label, c[0]);
        for k in 1..flips.len() {
            assert!(
                c[k] < c[0] - 0.3,
                "{}: the texture {} correlates {:.3}, as the file maps it {:.3}",
                q.label,
                flips[k].0,
                c[k],
                c[0]
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// TextureSettingsTest
// ---------------------------------------------------------------------------------------------

/// The rows of TextureSettingsTest: a label, and the world y range of the row's two cells.
const ROWS: [(&str, f64, f64); 8] = [
    ("single-sided", 2.095, 2.995),
    ("double-sided", 1.07, 1.97),
    ("texture clamp s", 0.017, 0.917),
    ("texture clamp t", -1.02, -0.12),
    ("texture repeat s", -2.054, -1.154),
    ("texture repeat t", -3.091, -2.191),
    ("texture mirror s", -4.128, -3.228),
    ("texture mirror t", -5.165, -4.265),
];

/// The world x ranges of the "Test" and "Sample pass" columns.
const TEST_COLUMN: (f64, f64) = (0.005, 0.905);
const SAMPLE_COLUMN: (f64, f64) = (2.151, 3.051);

/// Shares of a cell's pixels that are green (the tick or the clamped bar), red (a cross or a
/// red bar: the wrong texels) and white.
#[derive(Debug)]
struct Cell {
    green: f64,
    red: f64,
    white: f64,
}

fn cell(r: &Render, cam: &Camera, (xa, xb): (f64, f64), (ya, yb): (f64, f64)) -> Cell {
    let (x0, y0) = pixel_of(cam, DVec3::new(xa, yb, 0.0));
    let (x1, y1) = pixel_of(cam, DVec3::new(xb, ya, 0.0));
    let (mut green, mut red, mut white, mut n) = (0, 0, 0, 0);
    for y in y0 + 2..y1 - 1 {
        for x in x0 + 2..x1 - 1 {
            let [r, g, b, _] = r.at(x, y);
            green += usize::from(g > 150 && r < 80 && b < 80);
            red += usize::from(r > 150 && g < 100 && b < 100);
            white += usize::from(r > 200 && g > 200 && b > 200);
            n += 1;
        }
    }
    let n = n as f64;
    Cell { green: green as f64 / n, red: red as f64 / n, white: white as f64 / n }
}

/// The eight rows as in the screenshot: every "Test" cell like its "Sample pass" cell, a green
/// tick on white for single-sided, double-sided, repeat and mirror, a solid green square for
/// both clamp rows, and no red anywhere (the texels a wrong wrap, a missing back face or a
/// culled front face would show are red crosses and bars).
#[test]
fn texture_settings_test_rows_clamp_repeat_and_mirror_as_the_screenshot() {
    let scene = json!({
        "version": 1,
        "image": { "width": SIZE, "height": SIZE, "samples": SAMPLES },
        "camera": { "eye": [0, -0.58, 12], "target": [0, -0.58, 0], "up": [0, 1, 0], "fov_y": 45,
                    "near": 0.1, "far": 100 },
        "background": [0, 0, 0, 1],
        "ambient": [0, 0, 0],
        "lights": [{ "directional": { "direction": [0, 0, -1], "intensity": 1 } }],
        "objects": [{ "gltf": "TextureSettingsTest.glb" }]
    });
    let r = render("TextureSettingsTest.glb", &scene);
    check_reference("TextureSettingsTest", &r);
    let cam = camera_of(&scene);
    // The model's own background plane fills the frame: its base colour, lit head-on.
    let blue = [0.089_192_7f32, 0.179_256_2, 0.64].map(linear_to_srgb_u8);
    for (x, y) in [(0, 0), (SIZE - 1, 0), (0, SIZE - 1), (SIZE - 1, SIZE - 1), (SIZE / 2, 3)] {
        assert_near(r.at(x, y), blue, "background plane");
    }
    for (label, ya, yb) in ROWS {
        let test = cell(&r, &cam, TEST_COLUMN, (ya, yb));
        let sample = cell(&r, &cam, SAMPLE_COLUMN, (ya, yb));
        for (column, c) in [("Test", &test), ("Sample pass", &sample)] {
            assert!(c.red < 0.002, "{label} / {column}: red texels {c:?}");
            if label.starts_with("texture clamp") {
                assert!(c.green > 0.95, "{label} / {column}: not a solid green square {c:?}");
            } else {
                // A tick: some green, mostly white.
                assert!(
                    (0.1..0.45).contains(&c.green) && c.white > 0.5,
                    "{label} / {column}: not a green tick on white {c:?}"
                );
            }
        }
        assert!((test.green - sample.green).abs() < 0.05, "{label}: Test {test:?}, Sample pass {sample:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Duck
// ---------------------------------------------------------------------------------------------

/// The duck (a palette PNG texture) through the camera its own file holds (node 1: from +x, −z
/// and above, looking at its left side), closer: beak to the left, orange; eye white and black.
#[test]
fn duck_matches_its_reference() {
    let scene = json!({
        "version": 1,
        "image": { "width": SIZE, "height": SIZE, "samples": SAMPLES },
        "camera": { "eye": [2.06, 3.11, -2.1], "target": [0.13, 0.87, -0.04], "up": [0, 1, 0],
                    "fov_y": 40, "near": 0.1, "far": 100 },
        "background": [0.2159, 0.2159, 0.2159, 1],
        "ambient": [0.2, 0.2, 0.2],
        "lights": [{ "directional": { "direction": [-0.3, -0.8, 0.5], "intensity": 0.9 } }],
        "objects": [{ "gltf": "Duck.glb" }]
    });
    let r = render("Duck.glb", &scene);
    check_reference("Duck", &r);
    assert_background_corners(&r, [128, 128, 128]);
}
