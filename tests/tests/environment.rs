//! Environment maps as the background: the same environment given as six cube faces, as a
//! cross and as a lat-long map renders the same background, each against the exact one (the
//! function the maps were made from, evaluated on each pixel's ray); and every malformed map is
//! refused with its field's pointer.

use glam::{DVec3, DVec4, Vec3};
use serde_json::{Value, json};
use tessel_core::{Assets, Cancel, Limits};
use tessel_tests::harness::Camera;

const W: u32 = 160;
const H: u32 = 120;
const FACE: u32 = 64;

/// The environment's exact radiance from direction `d` (unit): smooth, in [0.05, 0.95].
fn exact(d: Vec3) -> Vec3 {
    Vec3::splat(0.5) + d * 0.45
}

/// GL's cube face `k` at `(sc, tc)` as a direction (the table of SCENES.md S3, inverted).
fn cube_direction(k: usize, sc: f32, tc: f32) -> Vec3 {
    match k {
        0 => Vec3::new(1.0, -tc, -sc),
        1 => Vec3::new(-1.0, -tc, sc),
        2 => Vec3::new(sc, 1.0, tc),
        3 => Vec3::new(sc, -1.0, -tc),
        4 => Vec3::new(sc, -tc, 1.0),
        _ => Vec3::new(-sc, -tc, -1.0),
    }
}

/// An EXR of `w × h` linear texels `f(i, j)`.
fn exr(w: u32, h: u32, f: impl Fn(u32, u32) -> Vec3) -> Vec<u8> {
    let pixels = (0..w * h)
        .map(|k| {
            let c = f(k % w, k / w);
            [c.x, c.y, c.z, 1.0]
        })
        .collect();
    tessel_core::output::encode::exr(&tessel_core::image::RgbaImage { width: w, height: h, pixels }).unwrap()
}

/// Face `k`'s texels: the exact radiance at each texel centre's direction.
fn face_texel(k: usize, i: u32, j: u32) -> Vec3 {
    let (sc, tc) = (2.0 * (i as f32 + 0.5) / FACE as f32 - 1.0, 2.0 * (j as f32 + 0.5) / FACE as f32 - 1.0);
    exact(cube_direction(k, sc, tc).normalize())
}

fn scene(environment: Value) -> Value {
    json!({
        "image": { "width": W, "height": H, "samples": 1, "encoding": "linear" },
        "camera": { "eye": [0, 0, 0], "target": [1, 0.4, -0.7], "up": [0, 1, 0], "fov_y": 100, "near": 0.1, "far": 10 },
        "environment": environment,
        // One small box far out of sight: the frame is all background.
        "objects": [ { "mesh": { "box": { "size": [0.1, 0.1, 0.1] } }, "transform": { "translate": [0, 0, 50] } } ]
    })
}

fn render(doc: &Value, assets: &Assets) -> tessel_core::Result<Vec<[f32; 4]>> {
    let bytes = serde_json::to_vec(doc).unwrap();
    Ok(tessel_core::render_scene(&bytes, assets, &Limits::default(), &Cancel::new())?.image.pixels)
}

/// The exact background of the scene's camera: each pixel's centre's ray.
fn exact_image() -> Vec<Vec3> {
    let cam = Camera::new(DVec3::ZERO, DVec3::new(1.0, 0.4, -0.7), DVec3::Y, 100.0, W, H, 0.1, 10.0);
    let inv = cam.inv_view_proj;
    (0..W * H)
        .map(|k| {
            let (x, y) = ((k % W) as f64 + 0.5, (k / W) as f64 + 0.5);
            let (nx, ny) = (2.0 * x / W as f64 - 1.0, 1.0 - 2.0 * y / H as f64);
            let far = inv * DVec4::new(nx, ny, 1.0, 1.0);
            exact((far.truncate() / far.w).as_vec3().normalize())
        })
        .collect()
}

fn prepared_warnings(doc: &Value, assets: &Assets) -> Vec<String> {
    let bytes = serde_json::to_vec(doc).unwrap();
    let scene = tessel_core::scene::parse_with(&bytes, &Limits::default()).unwrap();
    tessel_core::prepare(&scene, assets, &Limits::default()).unwrap().warnings
}

fn psnr(a: &[[f32; 4]], b: &[Vec3]) -> f64 {
    let mse: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (Vec3::new(p[0], p[1], p[2]) - *q).length_squared() as f64 / 3.0)
        .sum::<f64>()
        / a.len() as f64;
    10.0 * (1.0 / mse).log10()
}

fn faces_assets() -> Assets {
    let mut a = Assets::new();
    for k in 0..6 {
        a.insert(format!("f{k}.exr"), exr(FACE, FACE, |i, j| face_texel(k, i, j)));
    }
    a
}

#[test]
fn six_faces_a_cross_and_a_lat_long_give_the_same_background() {
    let want = exact_image();
    // Six faces.
    let names: Vec<String> = (0..6).map(|k| format!("f{k}.exr")).collect();
    let faces = render(&scene(json!({ "cube": names })), &faces_assets()).expect("faces");
    // The horizontal cross of the same faces: +y over the second column, −x +z +x −z, −y under.
    let at = [(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)];
    let cross_px = exr(4 * FACE, 3 * FACE, |i, j| {
        let (c, r) = (i / FACE, j / FACE);
        at.iter().position(|&p| p == (c, r)).map_or(Vec3::ZERO, |k| face_texel(k, i % FACE, j % FACE))
    });
    let mut assets = Assets::new();
    assets.insert("cross.exr", cross_px);
    let cross = render(&scene(json!({ "cube": "cross.exr" })), &assets).expect("cross");
    // A lat-long: its centre along −z, +x to the right, +y at the top.
    let (lw, lh) = (512u32, 256u32);
    let latlong_px = exr(lw, lh, |i, j| {
        let phi = ((i as f32 + 0.5) / lw as f32 - 0.5) * 2.0 * std::f32::consts::PI;
        let theta = (j as f32 + 0.5) / lh as f32 * std::f32::consts::PI;
        exact(Vec3::new(theta.sin() * phi.sin(), theta.cos(), -theta.sin() * phi.cos()))
    });
    let mut assets = Assets::new();
    assets.insert("sky.exr", latlong_px);
    let latlong =
        render(&scene(json!({ "latlong": "sky.exr", "intensity": 1.0 })), &assets).expect("latlong");
    let (pf, pc, pl) = (psnr(&faces, &want), psnr(&cross, &want), psnr(&latlong, &want));
    eprintln!("PSNR against the exact background: faces {pf:.1} dB, cross {pc:.1} dB, lat-long {pl:.1} dB");
    // The cross is the faces, bit for bit.
    assert_eq!(faces, cross);
    // Measured 86.1 and 104.0 dB: a half-texel offset would be about 45.
    assert!(pf > 60.0 && pl > 60.0, "faces {pf:.1} dB, lat-long {pl:.1} dB");
    assert_eq!(prepared_warnings(&scene(json!({ "latlong": "sky.exr" })), &assets), Vec::<String>::new());
    // A background colour as well: not shown, and said.
    let mut both = scene(json!({ "latlong": "sky.exr" }));
    both["background"] = json!([0.2, 0.3, 0.4, 1]);
    assert_eq!(
        prepared_warnings(&both, &assets),
        ["/background: not shown: the environment is the background"]
    );
    assert_eq!(render(&both, &assets).expect("renders"), latlong);
    // Intensity scales it.
    let doubled = render(&scene(json!({ "latlong": "sky.exr", "intensity": 2.0 })), &assets).expect("x2");
    assert!(doubled.iter().zip(&latlong).all(|(a, b)| (a[0] - 2.0 * b[0]).abs() < 1e-6 && a[3] == 1.0));
}

#[test]
fn malformed_environment_maps_are_refused_with_their_pointer() {
    let err = |doc: Value, assets: &Assets| {
        let refused = render(&doc, assets).err();
        refused.unwrap_or_else(|| panic!("not refused: {}", doc["environment"])).to_string()
    };
    let names: Vec<String> = (0..6).map(|k| format!("f{k}.exr")).collect();
    // A face of another size, and a face that is not square.
    let mut a = faces_assets();
    a.insert("f3.exr", exr(32, 32, |_, _| Vec3::ONE));
    let e = err(scene(json!({ "cube": names })), &a);
    assert!(e.contains("/environment/cube/3") && e.contains("one size"), "{e}");
    let mut a = faces_assets();
    a.insert("f5.exr", exr(64, 32, |_, _| Vec3::ONE));
    let e = err(scene(json!({ "cube": names })), &a);
    assert!(e.contains("/environment/cube/5") && e.contains("square"), "{e}");
    // A cross of the wrong aspect, a lat-long that is not 2:1, a sphere map that is not square.
    let mut a = Assets::new();
    a.insert("m.exr", exr(100, 60, |_, _| Vec3::ONE));
    let e = err(scene(json!({ "cube": "m.exr" })), &a);
    assert!(e.contains("/environment/cube") && e.contains("4:3"), "{e}");
    let e = err(scene(json!({ "latlong": "m.exr" })), &a);
    assert!(e.contains("/environment/latlong") && e.contains("2:1"), "{e}");
    let e = err(scene(json!({ "sphere": "m.exr" })), &a);
    assert!(e.contains("/environment/sphere") && e.contains("square"), "{e}");
    // NaN and infinity in an EXR: made finite (NaN 0, infinity 65504), as in every map.
    for bad in [f32::NAN, f32::INFINITY] {
        let mut a = Assets::new();
        a.insert("sky.exr", exr(8, 4, |_, j| if j < 2 { Vec3::splat(bad) } else { Vec3::ONE }));
        let px = render(&scene(json!({ "latlong": "sky.exr" })), &a).expect("made finite");
        assert!(px.iter().all(|p| p.iter().all(|v| v.is_finite() && *v <= 65504.0)), "{bad}");
        let top = px[0][0];
        assert!(if bad.is_nan() { top < 1.0 } else { top > 1000.0 }, "{bad}: {top}");
    }
    // Reflections are not rendered yet: refused, not ignored.
    let mut doc = scene(json!({ "latlong": "sky.exr" }));
    doc["materials"] = json!({ "mirror": { "reflection": { "strength": 1 } } });
    doc["objects"][0]["material"] = json!("mirror");
    let mut a = Assets::new();
    a.insert("sky.exr", exr(64, 32, |_, _| Vec3::ONE));
    let e = err(doc, &a);
    assert!(e.contains("/materials/mirror/reflection") && e.contains("not yet supported"), "{e}");
}
