//! glTF 2.0 conformance beyond the sample models: small files of our own, each for one rule of
//! the specification that real models rely on.
//!
//! - Mirroring: "when a mesh primitive uses any triangle-based topology, the determinant of the
//!   node's global transform defines the winding order of that primitive. If the determinant is
//!   a positive value, the winding order triangle faces is counterclockwise; in the opposite
//!   case, the winding order is clockwise" (glTF 2.0, 3.7.2.1). The same holds for a scene
//!   object's own `transform` with a negative scale: a mirrored object shows (and lights) the
//!   same faces as the unmirrored one, mirrored.

use serde_json::{Value, json};
use tessel_core::output::encode::{self, Encoding8};
use tessel_core::{Assets, Cancel, Limits};
use tessel_tests::glb::{mesh_document, pack_glb};

const SIZE: u32 = 96;

/// A render's straight 8-bit pixels, row 0 at the top.
fn render(scene: &Value, assets: &Assets) -> Vec<[u8; 4]> {
    let json = serde_json::to_vec(scene).unwrap();
    let frame = tessel_core::render_scene(&json, assets, &Limits::default(), &Cancel::new())
        .unwrap_or_else(|e| panic!("{e}"));
    frame.image.pixels.iter().map(|&p| encode::to_rgba8(p, Encoding8::Linear)).collect()
}

/// The same image mirrored left to right.
fn flipped(pixels: &[[u8; 4]]) -> Vec<[u8; 4]> {
    pixels.chunks(SIZE as usize).flat_map(|row| row.iter().rev().copied()).collect()
}

/// Pixels that differ by more than 2 in some channel.
fn differing(a: &[[u8; 4]], b: &[[u8; 4]]) -> usize {
    a.iter().zip(b).filter(|(p, q)| p.iter().zip(q.iter()).any(|(x, y)| x.abs_diff(*y) > 2)).count()
}

/// Pixels brighter than the background (grey 0.2) and the ambient term: faces lit from the front.
fn lit(pixels: &[[u8; 4]]) -> usize {
    pixels.iter().filter(|p| p[0] > 150).count()
}

/// A scene looking down −z at the origin, lit from the camera, with one object.
fn scene(object: Value) -> Value {
    json!({
        "image": { "width": SIZE, "height": SIZE, "encoding": "linear" },
        "background": [0.2, 0.2, 0.2, 1],
        "camera": { "eye": [0, 0, 3], "target": [0, 0, 0], "fov_y": 60 },
        "ambient": [0.02, 0.02, 0.02],
        "lights": [ { "directional": { "direction": [0, 0, -1] } } ],
        "objects": [ object ]
    })
}

/// A lopsided triangle in z = 0 facing +z (counter-clockwise seen from the camera), white,
/// single- or double-sided, drawn by a node of `scale`.
fn triangle_glb(scale: [f32; 3], double_sided: bool) -> Vec<u8> {
    let positions = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [-0.5, 1.0, 0.0]];
    let normals = [[0.0, 0.0, 1.0]; 3];
    let (mut doc, bin) = mesh_document(&positions, None, Some(&normals), None, &[0, 1, 2], false);
    doc["nodes"][0]["scale"] = json!(scale);
    doc["materials"][0]["doubleSided"] = json!(double_sided);
    pack_glb(&serde_json::to_vec(&doc).unwrap(), Some(&bin))
}

#[test]
fn a_mirrored_gltf_node_shows_and_lights_the_same_faces_mirrored() {
    for double_sided in [false, true] {
        let mut assets = Assets::new();
        assets.insert("plain.glb", triangle_glb([1.0, 1.0, 1.0], double_sided));
        assets.insert("mirrored.glb", triangle_glb([-1.0, 1.0, 1.0], double_sided));
        let plain = render(&scene(json!({ "gltf": "plain.glb" })), &assets);
        let mirrored = render(&scene(json!({ "gltf": "mirrored.glb" })), &assets);
        let n = lit(&plain);
        assert!(n > 500, "double-sided {double_sided}: the plain triangle covers {n} lit pixels");
        assert_ne!(differing(&plain, &flipped(&plain)), 0, "the triangle is lopsided");
        // Culled (single-sided) or lit from behind (double-sided) before winding followed the
        // determinant: no lit pixel at all.
        assert_eq!(lit(&mirrored), n, "double-sided {double_sided}");
        let d = differing(&mirrored, &flipped(&plain));
        assert!(
            d <= SIZE as usize / 2,
            "double-sided {double_sided}: {d} pixels differ from the mirror image"
        );
    }
}

#[test]
fn a_scene_object_with_a_negative_scale_shows_and_lights_the_same_faces_mirrored() {
    // A box, culled back faces: mirrored in x it is the same box; turned so three faces show.
    let object = |scale: Value, cull: &str| {
        json!({ "mesh": { "box": { "size": [1.2, 0.8, 1.0] } }, "material": cull,
                "transform": { "rotate_y": 35, "rotate_x": 20, "scale": scale } })
    };
    for cull in ["back", "none"] {
        let with = |object: Value| {
            let mut s = scene(object);
            s["materials"] = json!({ cull: { "color": [1, 1, 1], "cull": cull } });
            s
        };
        let plain = render(&with(object(json!(1.0), cull)), &Assets::new());
        let mirrored = render(&with(object(json!([-1.0, 1.0, 1.0]), cull)), &Assets::new());
        let n = lit(&plain);
        assert!(n > 500, "cull {cull}: {n} lit pixels");
        assert_eq!(lit(&mirrored), n, "cull {cull}");
        // The box mirrored in x is the same box: the same image.
        let d = differing(&mirrored, &plain);
        assert!(d <= SIZE as usize / 2, "cull {cull}: {d} pixels differ");
    }
}
