//! Bump mapping end to end: a height ramp tilts a lit plane's normal as the displaced plane is
//! tilted (against the analytic Lambert term), vector and normal maps that say "unchanged"
//! leave the image as it was, scale 0 is exactly no bump, and no input makes a NaN.

use serde_json::{Value, json};
use tessel_core::image::RgbaImage;
use tessel_core::output::encode;
use tessel_core::{Assets, Cancel, Limits};

const N: u32 = 64;

/// A 2 × 2 plane at y = 0 seen from straight above, lit by one white directional light
/// travelling along `light`, white and diffuse, with `bump` (if any) on its material.
fn scene(light: [f32; 3], bump: Option<Value>, maps: Value) -> Value {
    let mut material = json!({ "color": [1, 1, 1], "specular": 0, "cull": "none" });
    if let Some(b) = bump {
        material["bump"] = b;
    }
    json!({
        "image": { "width": N, "height": N, "samples": 1, "encoding": "linear" },
        "camera": { "eye": [0, 3, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_y": 60, "near": 0.1, "far": 10 },
        "background": [0, 0, 0, 0],
        "ambient": [0, 0, 0],
        "lights": [ { "directional": { "direction": light, "color": [1, 1, 1], "intensity": 1 } } ],
        "maps": maps,
        "materials": { "m": material },
        "objects": [ { "mesh": { "plane": { "size": [2, 2], "uv_scale": [1, 1] } }, "material": "m" } ]
    })
}

fn ramp() -> Value {
    json!({ "ramp": { "gradient": { "size": 64, "from": [0, 0, 0], "to": [1, 1, 1], "direction": "horizontal" } } })
}

fn render_with(doc: &Value, assets: &Assets) -> Vec<[f32; 4]> {
    let bytes = serde_json::to_vec(doc).unwrap();
    tessel_core::render_scene(&bytes, assets, &Limits::default(), &Cancel::new())
        .expect("render")
        .image
        .pixels
}

fn render(doc: &Value) -> Vec<[f32; 4]> {
    render_with(doc, &Assets::new())
}

/// The pixels of the image's middle 40 % along each axis (all on the plane, u and v within
/// 0.15 to 0.85: away from the map's clamped edges).
fn middle(px: &[[f32; 4]]) -> impl Iterator<Item = [f32; 4]> + '_ {
    let lo = (N as f32 * 0.3) as usize;
    let hi = (N as f32 * 0.7) as usize;
    (lo..hi).flat_map(move |j| (lo..hi).map(move |i| px[j * N as usize + i]))
}

fn bits(px: &[[f32; 4]]) -> Vec<u32> {
    px.iter().flat_map(|p| p.map(f32::to_bits)).collect()
}

#[test]
fn a_height_ramp_tilts_the_lit_plane_as_the_displaced_plane_is_tilted() {
    // Height k·u with u = (x + 1)/2: the displaced plane rises k/2 per unit of x, so its
    // normal is (−k/2, 1, 0)/√(1 + k²/4). Lit from above-left (towards (1, 1, 0)/√2) and from
    // straight above.
    let cases = [[-1.0f32, -1.0, 0.0], [0.0, -1.0, 0.0], [1.0, -1.0, 0.0]];
    for k in [0.25f32, 1.0, 3.0] {
        for light in cases {
            let bump = json!({ "height": "ramp", "scale": k, "filter": "bilinear", "wrap": "clamp" });
            let img = render(&scene(light, Some(bump), ramp()));
            let l = glam::Vec3::from_array(light).normalize();
            let n = glam::Vec3::new(-k / 2.0, 1.0, 0.0).normalize();
            let want = n.dot(-l).max(0.0);
            let mut worst = 0.0f32;
            for p in middle(&img) {
                worst = worst.max((p[0] - want).abs());
                assert_eq!(p[3], 1.0);
            }
            assert!(worst < 2e-4, "k {k}, light {light:?}: off by {worst} from {want}");
        }
    }
}

#[test]
fn scale_zero_is_exactly_no_bump_map() {
    let light = [-0.3, -1.0, 0.2];
    let plain = render(&scene(light, None, ramp()));
    for kind in ["height", "vectors", "normal"] {
        let bump = json!({ kind: "ramp", "scale": 0 });
        assert_eq!(bits(&render(&scene(light, Some(bump), ramp()))), bits(&plain), "{kind}");
    }
}

#[test]
fn maps_that_change_nothing_leave_the_image_as_it_was() {
    let light = [-0.3, -1.0, 0.2];
    let plain = render(&scene(light, None, json!({})));
    let flat =
        |rgb: [f32; 3]| json!({ "flat": { "checker": { "size": 4, "checks": 1, "a": rgb, "b": rgb } } });
    let cases = [
        // A constant height has no slope.
        (json!({ "height": "flat", "scale": 5 }), flat([0.7, 0.7, 0.7])),
        // The object-space vector (0, 1, 0) added to the normal +y.
        (json!({ "vectors": "flat", "scale": 1 }), flat([0.5, 1.0, 0.5])),
        // The tangent-space normal (0, 0, 1).
        (json!({ "normal": "flat", "scale": 1 }), flat([0.5, 0.5, 1.0])),
    ];
    for (bump, maps) in cases {
        let img = render(&scene(light, Some(bump.clone()), maps));
        let worst = img
            .iter()
            .zip(&plain)
            .map(|(a, b)| (a[0] - b[0]).abs().max((a[3] - b[3]).abs()))
            .fold(0.0, f32::max);
        // Within the 15-bit trilinear copy's 2·10⁻⁴ of the map's values.
        assert!(worst < 1e-4, "{bump}: off by {worst}");
    }
}

#[test]
fn a_tilted_normal_map_tilts_the_normal_along_the_tangent() {
    // The plane's tangent is +x (u grows with x) and its bitangent n × t = −z, up the image (v
    // grows with z), glTF's +Y. A texel (x, y, z) = (sin 30°, 0, cos 30°) tilts the normal 30°
    // towards +x, 0.2 of it scaled: (0.2 · 0.5, 0, 0.866) normalised; (0, sin 30°, cos 30°)
    // towards −z.
    let (s, c) = (30f32.to_radians().sin(), 30f32.to_radians().cos());
    let cases = [
        ([s, 0.0], 1.0f32, [-1.0f32, -1.0, 0.0]),
        ([s, 0.0], 0.2, [-1.0, -1.0, 0.0]),
        ([s, 0.0], 1.0, [0.0, -1.0, -1.0]),
        ([0.0, s], 1.0, [0.0, -1.0, 1.0]),
        ([0.0, s], 0.5, [0.0, -1.0, -1.0]),
    ];
    for ([x, y], scale, light) in cases {
        let rgb = [0.5 + 0.5 * x, 0.5 + 0.5 * y, 0.5 + 0.5 * c];
        let maps = json!({ "tilt": { "checker": { "size": 4, "checks": 1, "a": rgb, "b": rgb } } });
        let img = render(&scene(light, Some(json!({ "normal": "tilt", "scale": scale })), maps));
        let n = glam::Vec3::new(scale * x, scale * y, c).normalize();
        // Tangent space (x, y, z) is object space (x, z, −y) here.
        let n = glam::Vec3::new(n.x, n.z, -n.y);
        let want = n.dot(-glam::Vec3::from_array(light).normalize()).max(0.0);
        for p in middle(&img) {
            assert!(
                (p[0] - want).abs() < 1e-3,
                "({x}, {y}) × {scale}, light {light:?}: {} against {want}",
                p[0]
            );
        }
    }
}

#[test]
fn no_bump_input_makes_a_nan_or_a_hole() {
    let light = [-0.3, -1.0, 0.2];
    // An EXR height map of NaN, infinities and huge values, and a 1×1 one.
    let exr = |w: u32, h: u32, v: &[f32]| {
        let pixels =
            (0..(w * h) as usize).map(|k| [v[k % v.len()]; 3]).map(|[r, g, b]| [r, g, b, 1.0]).collect();
        encode::exr(&RgbaImage { width: w, height: h, pixels }).unwrap()
    };
    let mut assets = Assets::new();
    assets
        .insert("wild.exr", exr(8, 8, &[f32::NAN, f32::INFINITY, -f32::INFINITY, 65504.0, 0.0, -3.0, 1e-30]));
    assets.insert("one.exr", exr(1, 1, &[0.5]));
    let plain = render(&scene(light, None, json!({})));
    let covered = plain.iter().filter(|p| p[3] == 1.0).count();
    for map in ["wild.exr", "one.exr"] {
        for kind in ["height", "vectors", "normal"] {
            for scale in [1.0f32, -7.0, 1e30, f32::MIN_POSITIVE] {
                let doc = scene(light, Some(json!({ kind: map, "scale": scale })), json!({}));
                let img = render_with(&doc, &assets);
                assert!(img.iter().all(|p| p.iter().all(|c| c.is_finite())), "{map} {kind} {scale}");
                let same = img.iter().filter(|p| p[3] == 1.0).count();
                assert_eq!(same, covered, "{map} {kind} {scale}: a bump changes no coverage");
            }
        }
    }
}

/// Khronos' NormalTangentTest: in each of its 15 pairs of cells the left is real geometry (a
/// dome) and the right a flat quad with a normal map of the same dome at another orientation
/// of its texture coordinates, with no tangents in the file (so MikkTSpace's are used). Lit
/// the same, each pair looks the same where tangents and the map's +Y are read right.
#[test]
fn khronos_normal_tangent_test_pairs_look_alike() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/gltf/NormalTangentTest.glb");
    let mut assets = Assets::new();
    assets.insert("ntt.glb", std::fs::read(path).expect("fixture"));
    // Far away and narrow, so that the domes' height hardly shifts them (parallax under a pixel).
    let (w, dist, fov) = (640u32, 32f32, 4.6f32);
    let doc = json!({
        "image": { "width": w, "height": w, "samples": 4, "encoding": "linear" },
        "camera": { "eye": [0, 0, dist], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": fov, "near": 1, "far": 100 },
        "ambient": [0.05, 0.05, 0.05],
        "lights": [ { "directional": { "direction": [-0.6, -0.5, -1], "color": [1, 1, 1], "intensity": 0.8 } } ],
        "objects": [ { "gltf": "ntt.glb" } ]
    });
    let img = render_with(&doc, &assets);
    let half = dist * (fov.to_radians() / 2.0).tan();
    let pixel = |x: f32, y: f32| {
        let (i, j) =
            (((x / half + 1.0) * 0.5 * w as f32) as usize, ((1.0 - y / half) * 0.5 * w as f32) as usize);
        img[j * w as usize + i]
    };
    let mut worst = 0.0f32;
    for cx in [-0.96f32, -0.16, 0.64] {
        for cy in [-0.8f32, -0.4, 0.0, 0.4, 0.8] {
            // The inner 70 % of the dome (radius 0.1), where the dome's height hardly moves it.
            let (mut diff, mut n) = (0.0f32, 0);
            for k in 0..21 {
                for l in 0..21 {
                    let (dx, dy) = ((k as f32 - 10.0) * 0.007, (l as f32 - 10.0) * 0.007);
                    if dx * dx + dy * dy > 0.07 * 0.07 {
                        continue;
                    }
                    let (a, b) = (pixel(cx + dx, cy + dy), pixel(cx + 0.32 + dx, cy + dy));
                    diff += (0..3).map(|c| (a[c] - b[c]).abs()).sum::<f32>() / 3.0;
                    n += 1;
                }
            }
            worst = worst.max(diff / n as f32);
        }
    }
    eprintln!("NormalTangentTest: worst pair's mean difference {worst}");
    // Measured: 0.010 (the map's 8 bits and the dome's tessellation); with the map's +Y read
    // the other way round (tangent handedness flipped), 0.21.
    assert!(worst < 0.02, "a pair differs by {worst} on average");
}

#[test]
fn a_bump_map_on_a_mesh_without_texture_coordinates_is_a_warning() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/gltf/Box.gltf");
    let mut assets = Assets::new();
    assets.insert("Box.gltf", std::fs::read(path).expect("fixture"));
    let mut doc = scene([-0.3, -1.0, 0.2], Some(json!({ "height": "ramp", "scale": 1 })), ramp());
    doc["objects"] =
        json!([ { "gltf": "Box.gltf", "material": "m" }, { "mesh": { "box": {} }, "material": "m" } ]);
    let s = tessel_core::scene::parse(&serde_json::to_vec(&doc).unwrap()).unwrap();
    let p = tessel_core::prepare(&s, &assets, &Limits::default()).unwrap();
    assert_eq!(
        p.warnings,
        ["/objects/0: the mesh has no texture coordinates (set 0), so its bump map is not applied"],
        "the procedural box has coordinates"
    );
}

#[test]
fn a_bump_with_a_colour_map_is_the_bump_alone_times_the_colour() {
    // A bump map alone is read in batches (the bumped program); with a colour map, sample by
    // sample (the general program). With a white colour map they agree.
    for kind in ["height", "vectors", "normal"] {
        let bump = json!({ kind: "ramp", "scale": 0.7, "filter": "trilinear" });
        let alone = scene([-1.0, -1.0, 0.3], Some(bump), ramp());
        let mut coloured = alone.clone();
        coloured["maps"]["white"] =
            json!({ "checker": { "size": 4, "checks": 1, "a": [1, 1, 1], "b": [1, 1, 1] } });
        coloured["materials"]["m"]["texture"] = json!({ "map": "white" });
        let (a, b) = (render(&alone), render(&coloured));
        let worst =
            a.iter().zip(&b).map(|(a, b)| (a[0] - b[0]).abs().max((a[2] - b[2]).abs())).fold(0.0, f32::max);
        assert!(worst < 1e-4, "{kind}: the two programs differ by {worst}");
        assert!(a.iter().zip(&b).all(|(a, b)| a[3] == b[3]));
    }
}
