//! Uploaded mip chains (`maps.NAME.levels`): used instead of the built chain, checked level by
//! level, and every file of the chain is an upload like any other map.

use tessel_core::output::encode::{Encoding8, to_rgba8};
use tessel_core::{Assets, Cancel, Error, Limits, render_scene};

/// An 8-bit RGB PNG of one colour.
fn png(side: u32, rgb: [u8; 3]) -> Vec<u8> {
    let img = image::RgbImage::from_pixel(side, side, image::Rgb(rgb));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).expect("png");
    out.into_inner()
}

/// A plane seen edge-on enough that its far part is minified by several levels; unlit, linear
/// output, textured with map `wall` (trilinear unless `filter` says otherwise).
fn scene(filter: &str, levels: &[&str]) -> String {
    let files: Vec<String> = levels.iter().map(|l| format!("\"{l}\"")).collect();
    format!(
        r#"{{
  "version": 1,
  "image": {{ "width": 64, "height": 48, "encoding": "linear" }},
  "camera": {{ "eye": [0, 1, 0], "target": [0, 0.8, -1], "up": [0, 1, 0], "fov_y": 60, "near": 0.1, "far": 1000 }},
  "maps": {{ "wall": {{ "levels": [{}] }} }},
  "materials": {{ "m": {{ "unlit": true, "texture": {{ "map": "wall", "filter": "{filter}" }} }} }},
  "objects": [ {{ "mesh": {{ "plane": {{ "size": [400, 400], "uv_scale": [400, 400] }} }}, "material": "m" }} ]
}}"#,
        files.join(", ")
    )
}

fn assets() -> Assets {
    let mut a = Assets::new();
    a.insert("l0.png", png(8, [255, 255, 255]));
    a.insert("l1.png", png(4, [255, 0, 0]));
    a.insert("l2.png", png(2, [0, 255, 0]));
    a.insert("l3.png", png(1, [0, 0, 255]));
    a.insert("bad1.png", png(3, [255, 0, 0]));
    a
}

fn render(json: &str) -> tessel_core::Result<Vec<[u8; 4]>> {
    let frame = render_scene(json.as_bytes(), &assets(), &Limits::default(), &Cancel::new())?;
    Ok(frame.image.pixels.iter().map(|&p| to_rgba8(p, Encoding8::Linear)).collect())
}

#[test]
fn an_uploaded_chain_is_what_minified_lookups_read() {
    let px = render(&scene("trilinear", &["l0.png", "l1.png", "l2.png", "l3.png"])).unwrap();
    // Level 0 is white, the uploaded levels red, green, blue: a built chain would stay white.
    // The bottom row is about one texel per pixel; rows near the horizon read the last levels.
    let row = |j: usize| &px[j * 64..(j + 1) * 64];
    let bottom = row(47)[32];
    assert!(bottom[0] > 200 && bottom[1] > 100, "bottom {bottom:?}");
    // The first plane row (just under the horizon) is minified past every level.
    let top = (0..48).find(|&j| row(j)[32][3] == 255).expect("the plane is seen");
    let far = row(top)[32];
    assert!(far[2] > 200 && far[0] < 40 && far[1] < 40, "horizon reads the 1×1 blue level: {far:?}");
    let coloured = px.iter().filter(|p| p[3] == 255 && (p[0] < 200 || p[1] < 200 || p[2] < 200)).count();
    assert!(coloured > 500, "only {coloured} pixels read the uploaded levels");
    // Nearest reads level 0 only.
    let nearest = render(&scene("nearest", &["l0.png", "l1.png", "l2.png", "l3.png"])).unwrap();
    assert!(nearest.iter().filter(|p| p[3] == 255).all(|p| p[..3] == [255, 255, 255]));
}

#[test]
fn a_chain_may_stop_early() {
    let px = render(&scene("trilinear", &["l0.png", "l1.png"])).unwrap();
    // The horizon reads the last level given (red), not a built one.
    let top = (0..48).find(|&j| px[j * 64 + 32][3] == 255).expect("the plane is seen");
    let far = px[top * 64 + 32];
    assert!(far[0] > 200 && far[1] < 40 && far[2] < 40, "{far:?}");
}

#[test]
fn a_broken_chain_is_a_clear_error() {
    match render(&scene("trilinear", &["l0.png", "bad1.png"])) {
        Err(Error::Decode { name, message, .. }) => {
            assert!(name.contains("wall"), "{name}");
            assert!(message.contains("level 1 is 3×3, expected 4×4"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    match render(&scene("trilinear", &["l0.png", "missing.png"])) {
        Err(Error::MissingAsset { name, pointer }) => {
            assert_eq!(name, "missing.png");
            assert_eq!(pointer, "/maps/wall/levels/1");
        }
        other => panic!("{other:?}"),
    }
    match render(&scene("trilinear", &["l0.png", "../etc/passwd"])) {
        Err(Error::Scene { pointer, .. }) => assert_eq!(pointer, "/maps/wall/levels/1"),
        other => panic!("{other:?}"),
    }
    match render(&scene("trilinear", &[])) {
        Err(Error::Scene { pointer, .. }) => assert_eq!(pointer, "/maps/wall/levels"),
        other => panic!("{other:?}"),
    }
}
