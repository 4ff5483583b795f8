//! Compositing: the Porter-Duff operators on premultiplied linear float, checked against their
//! F/G table (exactly), their algebra and tiny-skia's 8-bit blend modes, and the composite pass
//! end to end: no dark fringes, no colour leaking out of fully transparent texels, blending in
//! linear light, a scene split into two layers equal to one layer, and the leaves and errors of
//! the `composite` expression.
//!
//! Measured numbers are printed (`cargo test --test composite -- --nocapture` shows them).

use serde_json::{Value, json};
use tessel_core::composite::Operator;
use tessel_core::image::RgbaImage;
use tessel_core::output::encode::{Encoding8, png, png_bytes, to_rgba8};
use tessel_core::{Assets, Cancel, Error, Frame, Limits, render_scene};
use tessel_tests::operators::OPERATORS;
use tessel_tests::random::{Rng, random_pixmap};
use tiny_skia::{Color, Paint, Pixmap, PixmapPaint, Rect, Transform};

/// The F/G table of the issue, by operator name (written out here, not taken from the core).
fn table(name: &str, af: f32, ag: f32) -> (f32, f32) {
    match name {
        "over" => (1.0, 1.0 - af),
        "in" => (ag, 0.0),
        "out" => (1.0 - ag, 0.0),
        "atop" => (ag, 1.0 - af),
        "xor" => (1.0 - ag, 1.0 - af),
        "clear" => (0.0, 0.0),
        "set" => (1.0, 0.0),
        _ => unreachable!("{name}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Random pixels: tessel_tests::random
// ---------------------------------------------------------------------------------------------

fn max_abs_diff(a: [f32; 4], b: [f32; 4]) -> f32 {
    (0..4).map(|i| (a[i] - b[i]).abs()).fold(0.0, f32::max)
}

fn add(a: [f32; 4], b: [f32; 4]) -> [f32; 4] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

// ---------------------------------------------------------------------------------------------
// The operators
// ---------------------------------------------------------------------------------------------

#[test]
fn every_operator_matches_the_f_g_table_exactly() {
    let mut rng = Rng(1);
    let n = 10_000;
    let fs: Vec<[f32; 4]> = (0..n).map(|_| rng.premul()).collect();
    let gs: Vec<[f32; 4]> = (0..n).map(|_| rng.premul()).collect();
    for (op, name, _) in OPERATORS {
        let mut want = Vec::with_capacity(n);
        for (&f, &g) in fs.iter().zip(&gs) {
            let (ff, gg) = table(name, f[3], g[3]);
            assert_eq!(op.factors(f[3], g[3]), (ff, gg), "{name} factors of {f:?} {g:?}");
            let w =
                [ff * f[0] + gg * g[0], ff * f[1] + gg * g[1], ff * f[2] + gg * g[2], ff * f[3] + gg * g[3]];
            assert_eq!(op.pixel(f, g), w, "{name}: {f:?} onto {g:?}");
            want.push(w);
        }
        // The whole-image form gives the same pixels, into the background operand.
        let f = RgbaImage { width: 100, height: 100, pixels: fs.clone() };
        let mut g = RgbaImage { width: 100, height: 100, pixels: gs.clone() };
        op.apply_into(&f, &mut g);
        assert!(g.pixels == want, "{name}: apply_into differs from pixel");
    }
}

#[test]
fn the_operators_obey_their_algebra() {
    let mut rng = Rng(2);
    let tol = 1e-6;
    let (mut assoc, mut split, mut range) = (0.0f32, 0.0f32, 0.0f32);
    for _ in 0..10_000 {
        let (a, b, c) = (rng.premul(), rng.premul(), rng.premul());
        // clear gives 0; a over clear = a; set gives a.
        assert_eq!(Operator::Clear.pixel(a, b), [0.0; 4]);
        assert_eq!(Operator::Over.pixel(a, Operator::Clear.pixel(b, c)), a);
        assert_eq!(Operator::Set.pixel(a, b), a);
        // over is associative.
        let l = Operator::Over.pixel(Operator::Over.pixel(a, b), c);
        let r = Operator::Over.pixel(a, Operator::Over.pixel(b, c));
        assoc = assoc.max(max_abs_diff(l, r));
        assert!(max_abs_diff(l, r) <= tol, "over is not associative: {a:?} {b:?} {c:?}: {l:?} {r:?}");
        // (a in b) + (a out b) = a.
        let s = add(Operator::In.pixel(a, b), Operator::Out.pixel(a, b));
        split = split.max(max_abs_diff(s, a));
        assert!(max_abs_diff(s, a) <= tol, "in + out: {a:?} {b:?}: {s:?}");
        // a atop b has b's alpha.
        let t = Operator::Atop.pixel(a, b);
        assert!((t[3] - b[3]).abs() <= tol, "atop alpha: {a:?} {b:?}: {t:?}");
        // xor's alpha is symmetric.
        let (x, y) = (Operator::Xor.pixel(a, b)[3], Operator::Xor.pixel(b, a)[3]);
        assert!((x - y).abs() <= tol, "xor alpha: {a:?} {b:?}: {x} {y}");
        // Every result is premultiplied again: alpha in [0, 1], colour at most alpha.
        for (op, name, _) in OPERATORS {
            let p = op.pixel(a, b);
            let over = (p[3] - 1.0).max(-p[3]).max(p[0] - p[3]).max(p[1] - p[3]).max(p[2] - p[3]);
            range = range.max(over);
            assert!(over <= tol && p.iter().all(|v| *v >= 0.0), "{name}: {a:?} {b:?} gives {p:?}");
        }
    }
    println!(
        "algebra: over associativity max error {assoc:e}, |in + out − a| max {split:e}, \
         premultiplied-range excess max {range:e}"
    );
}

/// Our operator on 8-bit premultiplied inputs taken as `v / 255`, rounded back: `round(255·c)`.
fn ours8(op: Operator, s: &[u8], d: &[u8]) -> [u8; 4] {
    let unit = |p: &[u8]| [p[0], p[1], p[2], p[3]].map(|v| f32::from(v) / 255.0);
    op.pixel(unit(s), unit(d)).map(|c| (255.0 * c).round().clamp(0.0, 255.0) as u8)
}

/// The largest channel difference between our result and tiny-skia's, and how many of the
/// channels differ.
fn compare8(op: Operator, src: &Pixmap, dst: &Pixmap, theirs: &Pixmap) -> (u8, usize) {
    let (mut max, mut differ) = (0u8, 0usize);
    for ((s, d), t) in src.data().chunks(4).zip(dst.data().chunks(4)).zip(theirs.data().chunks(4)) {
        let ours = ours8(op, s, d);
        for ch in 0..4 {
            let diff = ours[ch].abs_diff(t[ch]);
            differ += usize::from(diff > 0);
            max = max.max(diff);
            assert!(
                diff <= 1,
                "{op:?}: {diff} LSB from tiny-skia: src {s:?} dst {d:?} ours {ours:?} theirs {t:?}"
            );
        }
    }
    (max, differ)
}

#[test]
fn the_operators_agree_with_tiny_skia_within_one_lsb() {
    let mut rng = Rng(3);
    let (n, w) = (64 * 64 * 4, 64);
    let (src, dst) = (random_pixmap(&mut rng, w, w), random_pixmap(&mut rng, w, w));
    let mut outputs: Vec<Vec<u8>> = Vec::new();
    for (op, name, blend_mode) in OPERATORS {
        // `draw_pixmap` reads the source through a pattern, which only tiny-skia's f32 pipeline
        // can: it rounds `255·c` as we do.
        let mut theirs = dst.clone();
        let paint = PixmapPaint { blend_mode, ..PixmapPaint::default() };
        theirs.draw_pixmap(0, 0, src.as_ref(), &paint, Transform::identity(), None);
        let (max, differ) = compare8(op, &src, &dst, &theirs);
        println!(
            "tiny-skia draw_pixmap {blend_mode:?} vs {name}: max difference {max} LSB, {differ} of {n} channels differ"
        );
        // The inputs tell the modes apart: no two give the same image.
        assert!(!outputs.iter().any(|o| o.as_slice() == theirs.data()), "{blend_mode:?} repeats a mode");
        outputs.push(theirs.data().to_vec());

        // A solid colour per pixel (`fill_rect` of 1 × 1) goes through tiny-skia's u16 pipeline,
        // whose division by 255 is `(v + 255) >> 8`.
        let mut lowp = dst.clone();
        for (i, s) in src.data().chunks(4).enumerate() {
            let straight = |c: u8| if s[3] == 0 { 0.0 } else { f32::from(c) / f32::from(s[3]) };
            let color =
                Color::from_rgba(straight(s[0]), straight(s[1]), straight(s[2]), f32::from(s[3]) / 255.0)
                    .expect("colour");
            // tiny-skia premultiplies it again and rounds to 8 bits: the same bytes as ours.
            let p = color.premultiply();
            let back = [p.red(), p.green(), p.blue(), p.alpha()].map(|c| (c * 255.0 + 0.5) as u8);
            assert_eq!(&back[..], s, "input {i} does not round-trip");
            let mut paint = Paint { blend_mode, anti_alias: false, ..Paint::default() };
            paint.set_color(color);
            let rect = Rect::from_xywh((i % 64) as f32, (i / 64) as f32, 1.0, 1.0).expect("rect");
            lowp.fill_rect(rect, &paint, Transform::identity(), None);
        }
        let (max, differ) = compare8(op, &src, &dst, &lowp);
        println!(
            "tiny-skia fill_rect   {blend_mode:?} vs {name}: max difference {max} LSB, {differ} of {n} channels differ"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Scenes
// ---------------------------------------------------------------------------------------------

fn render_with(scene: &Value, assets: &Assets, limits: &Limits) -> tessel_core::Result<Frame> {
    render_scene(scene.to_string().as_bytes(), assets, limits, &Cancel::new())
}

fn render(scene: &Value, assets: &Assets) -> Frame {
    render_with(scene, assets, &Limits::default()).unwrap_or_else(|e| panic!("{e}: {scene}"))
}

fn layer<'a>(frame: &'a Frame, name: &str) -> &'a RgbaImage {
    &frame.layers.iter().find(|l| l.name == name).unwrap_or_else(|| panic!("no layer {name}")).color
}

/// An 8-bit straight-alpha RGBA PNG of `w × h` with pixel `(x, y)` from `f`.
fn png_rgba(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 4]) -> Vec<u8> {
    let bytes: Vec<u8> =
        (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).flat_map(|(x, y)| f(x, y)).collect();
    png_bytes(&bytes, w, h, image::ExtendedColorType::Rgba8).expect("PNG")
}

fn srgb8(p: [f32; 4]) -> [u8; 4] {
    to_rgba8(p, Encoding8::Srgb)
}

/// The fringe scene: a white unlit sphere in `front`, antialiased with 16 samples, over an unlit
/// plane of colour `BRIGHT` filling the view in `back`.
const BRIGHT: [f32; 3] = [0.9, 0.8, 0.7];

fn fringe_scene(composite: bool) -> Value {
    let sphere = json!({ "mesh": { "sphere": { "radius": 1, "segments": 64, "rings": 32 } },
                         "material": "white", "layer": "front" });
    let plane = json!({ "mesh": { "plane": { "size": [100, 100] } },
                        "transform": { "translate": [0, 0, -2], "rotate_x": 90 },
                        "material": "bright", "layer": "back" });
    let mut s = json!({
        "version": 1,
        "image": { "width": 64, "height": 64, "samples": 16 },
        "camera": { "eye": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40, "near": 0.1, "far": 100 },
        "background": [0, 0, 0, 1],
        "materials": {
            "white": { "color": [1, 1, 1], "unlit": true },
            "bright": { "color": BRIGHT, "unlit": true }
        },
        // Without a composite the first layer used is the bottom one.
        "objects": if composite { json!([sphere, plane]) } else { json!([plane, sphere]) },
    });
    if composite {
        s["composite"] = json!({ "over": ["front", "back"] });
    }
    s
}

#[test]
fn antialiased_edges_have_no_dark_fringe() {
    let frame = render(&fringe_scene(true), &Assets::new());
    let (front, back) = (layer(&frame, "front"), layer(&frame, "back"));
    let (mut edges, mut alphas) = (0, (1.0f32, 0.0f32));
    // The darkest channel of any edge pixel, premultiplied compositing and the straight-alpha bug.
    let (mut ours, mut bug) = (f32::MAX, f32::MAX);
    let (mut ours8, mut bug8) = (u8::MAX, u8::MAX);
    let mut floor = f32::MAX;
    for k in 0..front.pixels.len() {
        let (f, b, c) = (front.pixels[k], back.pixels[k], frame.image.pixels[k]);
        let a = f[3];
        if a <= 0.0 || a >= 1.0 {
            continue;
        }
        edges += 1;
        alphas = (alphas.0.min(a), alphas.1.max(a));
        // The layer's colour is premultiplied white: `a` in every channel.
        assert!(
            (0..3).all(|i| (f[i] - a).abs() <= 1e-6),
            "front pixel {k} is not premultiplied white: {f:?}"
        );
        assert_eq!(b[3], 1.0, "back pixel {k}: {b:?}");
        // What the bug computes: the premultiplied colour taken for a straight one, blended by alpha.
        let wrong = [0, 1, 2, 3].map(|i| if i == 3 { 1.0 } else { a * f[i] + (1.0 - a) * b[i] });
        for i in 0..3 {
            // The two colours are white (1) and the back layer's colour.
            let (lo, hi) = (b[i].min(1.0), b[i].max(1.0));
            floor = floor.min(lo);
            assert!(
                c[i] >= lo - 1e-6 && c[i] <= hi + 1e-6,
                "edge pixel {k} (alpha {a}) channel {i} = {} outside [{lo}, {hi}]",
                c[i]
            );
            ours = ours.min(c[i]);
            bug = bug.min(wrong[i]);
            ours8 = ours8.min(srgb8(c)[i]);
            bug8 = bug8.min(srgb8(wrong)[i]);
        }
    }
    let floor8 = srgb8([BRIGHT[0], BRIGHT[1], BRIGHT[2], 1.0]).iter().take(3).copied().min().unwrap_or(0);
    println!(
        "fringe: {edges} edge pixels (alpha {:.4}..{:.4}); darkest edge channel: premultiplied {ours:.4} \
         (sRGB {ours8}), straight-alpha bug {bug:.4} (sRGB {bug8}); darker colour {floor:.4} (sRGB {floor8})",
        alphas.0, alphas.1
    );
    assert!(edges >= 60, "only {edges} edge pixels");
    assert!(alphas.0 < 0.2 && alphas.1 > 0.8, "edge alphas {alphas:?}");
    assert!(ours >= floor - 1e-6 && ours8 >= floor8);
    // The check can tell the two apart: the bug's halo is far darker than either colour.
    assert!(bug < floor - 0.1 && bug8 + 10 < floor8, "the straight-alpha bug would pass: {bug} {bug8}");

    // The default stacking (first layer at the bottom) gives the same image as the expression.
    let stacked = render(&fringe_scene(false), &Assets::new());
    let d = stacked.image.pixels.iter().zip(&frame.image.pixels).map(|(a, b)| max_abs_diff(*a, *b));
    assert!(d.fold(0.0, f32::max) <= 1e-6);
}

/// A lit sphere in layer `main` over a coloured background, `n × n` pixels.
fn sphere_scene(n: u32, composite: Option<Value>) -> Value {
    let mut s = json!({
        "version": 1,
        "image": { "width": n, "height": n, "samples": 4 },
        "camera": { "eye": [0, 0, 4], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40, "near": 0.1, "far": 100 },
        "background": [0.2, 0.3, 0.4, 1],
        "ambient": [0.1, 0.1, 0.1],
        "lights": [ { "directional": { "direction": [-0.5, -1, -0.6], "intensity": 2 } } ],
        "materials": { "orange": { "color": [1, 0.45, 0.1], "specular": 0.5, "shininess": 30 } },
        "objects": [ { "mesh": { "sphere": { "radius": 1, "segments": 32, "rings": 16 } },
                       "material": "orange", "layer": "main" } ],
    });
    if let Some(c) = composite {
        s["composite"] = c;
    }
    s
}

#[test]
fn colour_in_fully_transparent_texels_does_not_leak() {
    let n = 24;
    // Fully transparent texels with colour (red, white, green) between opaque blue ones.
    let mask = png_rgba(n, n, |x, y| match (x + 2 * y) % 4 {
        0 => [0, 0, 255, 255],
        1 => [255, 0, 0, 0],
        2 => [255, 255, 255, 0],
        _ => [0, 255, 0, 0],
    });
    let mut assets = Assets::new();
    assets.insert("mask.png", mask);
    let reference = render(&sphere_scene(n, None), &assets);
    for composite in [json!({ "over": ["mask.png", "main"] }), json!({ "over": ["main", "mask.png"] })] {
        let frame = render(&sphere_scene(n, Some(composite.clone())), &assets);
        let (mut transparent, mut covered) = (0, 0);
        for y in 0..n {
            for x in 0..n {
                let (got, want) = (frame.image.get(x, y), reference.image.get(x, y));
                if (x + 2 * y) % 4 == 0 {
                    if composite["over"][0] == "mask.png" {
                        assert_eq!(srgb8(got), [0, 0, 255, 255], "{composite} at ({x}, {y})");
                    }
                    continue;
                }
                transparent += 1;
                covered += usize::from(layer(&reference, "main").get(x, y)[3] > 0.0);
                assert_eq!(got, want, "{composite}: a transparent texel changed ({x}, {y})");
            }
        }
        println!(
            "no leak ({composite}): {transparent} transparent texels unchanged, {covered} on the sphere"
        );
        assert!(covered > 50, "the sphere covers only {covered} of the transparent texels");
    }
}

#[test]
fn half_white_over_black_is_188_in_srgb() {
    let black = |objects: Value, composite: Option<Value>| {
        let mut s = json!({
            "version": 1,
            "image": { "width": 8, "height": 8 },
            "camera": { "eye": [0, 0, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40, "near": 0.1, "far": 10 },
            "background": [0, 0, 0, 1],
            "materials": { "half": { "color": [1, 1, 1], "alpha": 0.5, "unlit": true } },
            "objects": objects,
        });
        if let Some(c) = composite {
            s["composite"] = c;
        }
        s
    };
    let mut assets = Assets::new();
    assets.insert("half.png", png_rgba(8, 8, |_, _| [255, 255, 255, 128]));
    let uploaded = render(&black(json!([]), Some(json!("half.png"))), &assets);
    let quad = json!([ { "mesh": { "plane": { "size": [10, 10] } }, "transform": { "rotate_x": 90 },
                         "material": "half" } ]);
    let material = render(&black(quad, None), &assets);
    for (what, frame) in
        [("a PNG of white at alpha 128", &uploaded), ("an unlit white quad of alpha 0.5", &material)]
    {
        let bytes = png(&frame.image, Encoding8::Srgb).expect("PNG");
        let decoded = image::load_from_memory(&bytes).expect("decodes").to_rgba8();
        let p = decoded.get_pixel(4, 4).0;
        let linear = to_rgba8(frame.image.get(4, 4), Encoding8::Linear);
        println!("{what} over black: sRGB output {p:?}, linear output {linear:?}");
        for c in &p[..3] {
            assert!(c.abs_diff(188) <= 1, "{what}: {p:?}, not 188 (128 would be blending in sRGB)");
        }
        assert_eq!(p[3], 255);
        assert!(decoded.pixels().all(|q| q.0 == p), "{what}: not uniform");
    }
}

/// A lit ground plane and three objects above it (nothing of them below y = 0.1), all in `main`
/// or split into `back` (the ground) and `front` (the rest).
///
/// The ground fills the view and has one colour (diffuse only, one directional light), so what
/// the back layer shows behind a front edge is what the single layer's uncovered samples show.
/// (Where the back layer itself changes within a pixel behind a front edge, e.g. at the ground's
/// far edge against the sky, the two legitimately differ: compositing resolved layers averages
/// the back over the whole pixel, the single layer only over the samples the front leaves.)
fn split_scene(split: bool) -> Value {
    let (back, front) = if split { ("back", "front") } else { ("main", "main") };
    let mut s = json!({
        "version": 1,
        "image": { "width": 160, "height": 120, "samples": 4 },
        "camera": { "eye": [0, 4, 7], "target": [0, 0.5, 0], "up": [0, 1, 0], "fov_y": 45, "near": 0.1, "far": 1000 },
        "background": [0.02, 0.03, 0.05, 1],
        "ambient": [0.05, 0.05, 0.06],
        "lights": [ { "directional": { "direction": [-0.4, -1, -0.3], "color": [1, 0.95, 0.9], "intensity": 1.5 } } ],
        "materials": {
            "ground": { "color": [0.6, 0.6, 0.55] },
            "orange": { "color": [1, 0.45, 0.1], "specular": 0.5, "shininess": 40 },
            "teal": { "color": [0.1, 0.6, 0.55], "specular": 0.2, "shininess": 20 }
        },
        "objects": [
            { "mesh": { "plane": { "size": [400, 400] } }, "material": "ground", "layer": back },
            { "mesh": { "sphere": { "radius": 1, "segments": 48, "rings": 24 } },
              "transform": { "translate": [-0.8, 1.1, 0] }, "material": "orange", "layer": front },
            { "mesh": { "box": { "size": [1, 1, 1] } },
              "transform": { "translate": [1.5, 0.6, -0.5], "rotate_y": 30 }, "material": "teal", "layer": front },
            { "mesh": { "sphere": { "radius": 0.4, "segments": 32, "rings": 16 } },
              "transform": { "translate": [0.4, 0.5, 1.6] }, "material": "teal", "layer": front }
        ],
    });
    if split {
        s["composite"] = json!({ "over": ["front", "back"] });
    }
    s
}

#[test]
fn two_layers_that_do_not_overlap_in_depth_equal_one() {
    let one = render(&split_scene(false), &Assets::new());
    let two = render(&split_scene(true), &Assets::new());
    let front = layer(&two, "front");
    let (mut edges, mut same, mut one_lsb, mut float_max) = (0, 0, 0, 0.0f32);
    for k in 0..one.image.pixels.len() {
        let (a, b) = (one.image.pixels[k], two.image.pixels[k]);
        float_max = float_max.max(max_abs_diff(a, b));
        let diff = (0..4).map(|i| srgb8(a)[i].abs_diff(srgb8(b)[i])).max().unwrap_or(0);
        let alpha = front.pixels[k][3];
        let edge = alpha > 0.0 && alpha < 1.0;
        edges += usize::from(edge);
        match diff {
            0 => same += 1,
            1 if edge => one_lsb += 1,
            _ => panic!(
                "pixel ({}, {}) (front alpha {alpha}) differs by {diff}: {a:?} vs {b:?}",
                k % 160,
                k / 160
            ),
        }
    }
    let n = one.image.pixels.len();
    println!(
        "two layers vs one: {n} pixels, {edges} shared-edge pixels, {same} identical, {one_lsb} within \
         1 LSB (all at edges), float max difference {float_max:e}"
    );
    assert!(edges > 100, "only {edges} edge pixels");
}

// ---------------------------------------------------------------------------------------------
// Leaves and errors
// ---------------------------------------------------------------------------------------------

/// An 8 × 8 opaque image whose every pixel differs: (32x + 16, 32y + 16, 200, 255).
fn small_png() -> Vec<u8> {
    png_rgba(8, 8, |x, y| [32 * x as u8 + 16, 32 * y as u8 + 16, 200, 255])
}

#[test]
fn an_image_of_another_size_needs_an_offset() {
    let mut assets = Assets::new();
    assets.insert("small.png", small_png());
    match render_with(
        &sphere_scene(32, Some(json!({ "over": ["small.png", "main"] }))),
        &assets,
        &Limits::default(),
    ) {
        Err(Error::Scene { pointer, message }) => {
            assert_eq!(pointer, "/composite/over/0");
            assert!(message.contains("small.png") && message.contains("offset"), "{message}");
        }
        other => panic!("{:?}", other.map(|_| ())),
    }
}

#[test]
fn an_image_with_an_offset_is_placed_there_and_transparent_elsewhere() {
    let n = 32u32;
    let mut assets = Assets::new();
    assets.insert("small.png", small_png());
    let placed = |x0: i32, y0: i32, x: u32, y: u32| {
        let (ix, iy) = (x as i32 - x0, y as i32 - y0);
        ((0..8).contains(&ix) && (0..8).contains(&iy))
            .then(|| [32 * ix as u8 + 16, 32 * iy as u8 + 16, 200, 255])
    };
    // Alone, over a transparent background: the image's pixels in its rectangle, 0 elsewhere.
    let mut alone = sphere_scene(n, Some(json!({ "image": "small.png", "offset": [10, 5] })));
    alone["background"] = json!([0, 0, 0, 0]);
    let frame = render(&alone, &assets);
    let mut inside = 0;
    for y in 0..n {
        for x in 0..n {
            match placed(10, 5, x, y) {
                Some(want) => {
                    inside += 1;
                    assert_eq!(srgb8(frame.image.get(x, y)), want, "({x}, {y})");
                }
                None => assert_eq!(frame.image.get(x, y), [0.0; 4], "({x}, {y}) is not transparent"),
            }
        }
    }
    assert_eq!(inside, 64);
    // Twice, once partly outside the output, over the layer: the layer is unchanged elsewhere.
    let reference = render(&sphere_scene(n, None), &assets);
    let c = json!({ "over": [ { "image": "small.png", "offset": [10, 5] },
                              { "over": [ { "image": "small.png", "offset": [-4, 28] }, "main" ] } ] });
    let frame = render(&sphere_scene(n, Some(c)), &assets);
    let (mut first, mut second) = (0, 0);
    for y in 0..n {
        for x in 0..n {
            let got = frame.image.get(x, y);
            if let Some(want) = placed(10, 5, x, y) {
                first += 1;
                assert_eq!(srgb8(got), want, "({x}, {y})");
            } else if let Some(want) = placed(-4, 28, x, y) {
                second += 1;
                assert_eq!(srgb8(got), want, "({x}, {y})");
            } else {
                assert_eq!(got, reference.image.get(x, y), "({x}, {y}) changed");
            }
        }
    }
    assert_eq!((first, second), (64, 16));
}

#[test]
fn a_missing_image_is_a_missing_asset() {
    for (c, at) in [
        (json!({ "over": ["nothere.png", "main"] }), "/composite/over/0"),
        (
            json!({ "atop": ["main", { "image": "nothere.png", "offset": [1, 2] }] }),
            "/composite/atop/1/image",
        ),
    ] {
        match render_with(&sphere_scene(16, Some(c.clone())), &Assets::new(), &Limits::default()) {
            Err(Error::MissingAsset { name, pointer }) => {
                assert_eq!((name.as_str(), pointer.as_str()), ("nothere.png", at))
            }
            other => panic!("{c}: {:?}", other.map(|_| ())),
        }
    }
}

/// Three layers: `a` a 16 × 8 sphere (224 triangles), `b` a 32 × 16 sphere (960), `c` a box (12).
fn three_layers(composite: Value) -> Value {
    let sphere = |segments: u32, x: f32, layer: &str| {
        json!({ "mesh": { "sphere": { "radius": 0.8, "segments": segments, "rings": segments / 2 } },
                "transform": { "translate": [x, 0, 0] }, "layer": layer })
    };
    let mut s = sphere_scene(48, Some(composite));
    s["objects"] = json!([
        sphere(16, -0.6, "a"),
        sphere(32, 0.0, "b"),
        { "mesh": { "box": { "size": [1.2, 1.2, 1.2] } }, "transform": { "translate": [0.6, 0.2, 0.3], "rotate_y": 30 },
          "layer": "c" }
    ]);
    s
}

#[test]
fn layers_the_composite_does_not_read_are_not_rendered() {
    let frame = render(&three_layers(json!({ "over": ["c", "a"] })), &Assets::new());
    let mut names: Vec<&str> = frame.layers.iter().map(|l| l.name.as_str()).collect();
    names.sort_unstable();
    let passes: Vec<&str> = frame.passes.iter().map(|p| p.name.as_str()).collect();
    println!(
        "unreferenced layer: layers {names:?}, passes {passes:?}, triangles in {}",
        frame.stats.triangles_in
    );
    assert_eq!(names, ["a", "c"]);
    assert!(passes.contains(&"a") && passes.contains(&"c") && passes.contains(&"composite"), "{passes:?}");
    assert!(!passes.contains(&"b"), "{passes:?}");
    assert_eq!(frame.stats.triangles_in, 224 + 12);
}

/// A scene whose composite is `{"over": [{"over": [... "main" ...], "main"]}, "main"]}`, `depth`
/// operators deep (as text: serde_json's `Value` would refuse to parse this deep a document).
fn deep(depth: usize) -> String {
    let mut c = String::from("\"main\"");
    for _ in 0..depth {
        c = format!(r#"{{"over":[{c},"main"]}}"#);
    }
    let s = sphere_scene(8, None).to_string();
    format!("{},\"composite\":{c}}}", &s[..s.len() - 1])
}

fn render_text(doc: &str, limits: &Limits) -> tessel_core::Result<Frame> {
    render_scene(doc.as_bytes(), &Assets::new(), limits, &Cancel::new())
}

#[test]
fn a_composite_deeper_than_the_limit_is_a_limit_error() {
    let default = Limits::default();
    assert_eq!(default.max_composite_depth, 64);
    let small = Limits { max_composite_depth: 8, ..Limits::default() };
    assert!(render_text(&deep(8), &small).is_ok());
    match render_text(&deep(9), &small) {
        Err(Error::Limit { pointer, what, actual, limit }) => {
            assert_eq!((pointer.as_str(), what, actual, limit), ("/composite", "composite depth", 9, 8));
        }
        other => panic!("{:?}", other.map(|_| ())),
    }
    let ok = render_text(&deep(63), &default).expect("63 deep renders");
    assert_eq!(ok.image.width, 8);
    // One past the default limit is the composite-depth limit, not a JSON nesting failure.
    match render_text(&deep(65), &default) {
        Err(Error::Limit { pointer, what, actual, limit }) => {
            assert_eq!((pointer.as_str(), what, actual, limit), ("/composite", "composite depth", 65, 64));
        }
        other => panic!("{:?}", other.map(|_| ())),
    }
}

#[test]
fn a_composite_exactly_at_the_limit_renders() {
    let frame = render_text(&deep(64), &Limits::default());
    assert!(frame.is_ok(), "{:?}", frame.map(|_| ()));
}

#[test]
fn inside_and_outside_are_in_and_out() {
    for (alias, op) in [("inside", "in"), ("outside", "out")] {
        let a = render(&three_layers(json!({ alias: ["a", "c"] })), &Assets::new());
        let b = render(&three_layers(json!({ op: ["a", "c"] })), &Assets::new());
        assert!(a.image == b.image, "{alias} differs from {op}");
        // Not trivially equal: some of `a` is kept and some cut away.
        let (la, lc) = (layer(&b, "a"), layer(&b, "c"));
        let factor = |c: &[f32; 4]| if op == "in" { c[3] } else { 1.0 - c[3] };
        let kept = la.pixels.iter().zip(&lc.pixels).filter(|(a, c)| a[3] > 0.0 && factor(c) > 0.0).count();
        let dropped =
            la.pixels.iter().zip(&lc.pixels).filter(|(a, c)| a[3] > 0.0 && factor(c) == 0.0).count();
        println!("{alias} = {op}: {kept} pixels of `a` kept, {dropped} cut away");
        assert!(kept > 20, "{op}: nothing of `a` survives");
        assert!(dropped > 20, "{op}: nothing of `a` is cut away");
    }
}
