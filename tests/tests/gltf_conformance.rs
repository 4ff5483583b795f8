//! glTF 2.0 conformance beyond the sample models: small files of our own, each for one rule of
//! the specification that real models rely on.
//!
//! - Mirroring: "when a mesh primitive uses any triangle-based topology, the determinant of the
//!   node's global transform defines the winding order of that primitive. If the determinant is
//!   a positive value, the winding order triangle faces is counterclockwise; in the opposite
//!   case, the winding order is clockwise" (glTF 2.0, "Meshes"). The same holds for a scene
//!   object's own `transform` with a negative scale: a mirrored object shows (and lights) the
//!   same faces as the unmirrored one, mirrored.
//! - Texture coordinate sets: a texture reference's `texCoord` picks `TEXCOORD_0` or `TEXCOORD_1`
//!   ("client implementations SHOULD support at least two texture coordinate sets", "Meshes").

use serde_json::{Value, json};
use tessel_core::output::encode::{self, Encoding8};
use tessel_core::{Assets, Cancel, Limits};
use tessel_tests::glb::{mesh_document, pack_glb, push_view};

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

/// A 4×4 PNG of 16 different colours.
fn sixteen_colours() -> Vec<u8> {
    let img =
        image::RgbaImage::from_fn(4, 4, |x, y| image::Rgba([40 + 60 * x as u8, 40 + 60 * y as u8, 200, 255]));
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png).unwrap();
    out
}

/// An unlit quad filling the view, textured (nearest) by [`sixteen_colours`] through
/// `TEXCOORD_<tex_coord>`. `TEXCOORD_0` is `uv0`; `uv1`, if given, becomes `TEXCOORD_1`.
fn two_set_quad(uv0: [[f32; 2]; 4], uv1: Option<[[f32; 2]; 4]>, tex_coord: u32) -> Vec<u8> {
    let positions = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
    let (mut doc, mut bin) = mesh_document(&positions, None, None, Some(&uv0), &[0, 1, 2, 0, 2, 3], true);
    if let Some(uv1) = uv1 {
        let bytes: Vec<u8> = uv1.as_flattened().iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = push_view(&mut doc, &mut bin, &bytes);
        let accessors = doc["accessors"].as_array_mut().unwrap();
        accessors.push(json!({"bufferView": view, "componentType": 5126, "count": 4, "type": "VEC2"}));
        let index = accessors.len() - 1;
        doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_1"] = json!(index);
    }
    let view = push_view(&mut doc, &mut bin, &sixteen_colours());
    doc["images"] = json!([{"bufferView": view, "mimeType": "image/png"}]);
    doc["samplers"] = json!([{"magFilter": 9728, "minFilter": 9728}]);
    doc["textures"] = json!([{"source": 0, "sampler": 0}]);
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] =
        json!({"index": 0, "texCoord": tex_coord});
    pack_glb(&serde_json::to_vec(&doc).unwrap(), Some(&bin))
}

#[test]
fn a_texture_on_texcoord_1_is_read_through_the_second_set() {
    let mapped = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let constant = [[0.1, 0.1]; 4];
    let mut assets = Assets::new();
    assets.insert("set0.glb", two_set_quad(mapped, None, 0));
    assets.insert("set1.glb", two_set_quad(constant, Some(mapped), 1));
    assets.insert("set0_of_two.glb", two_set_quad(constant, Some(mapped), 0));
    let look = |name: &str| {
        let mut s = scene(json!({ "gltf": name }));
        s["camera"]["fov_y"] = json!(30);
        render(&s, &assets)
    };
    let reference = look("set0.glb");
    let colours: std::collections::BTreeSet<[u8; 4]> = reference.iter().copied().collect();
    assert!(colours.len() >= 16, "the quad shows the 16 texels: {} colours", colours.len());
    // The texture through TEXCOORD_1 is the same picture (before: the plain white quad).
    assert_eq!(differing(&look("set1.glb"), &reference), 0);
    // And a texture on set 0 still reads set 0 where there are two: one texel everywhere
    // the quad covers.
    let flat: std::collections::BTreeSet<[u8; 4]> = look("set0_of_two.glb").into_iter().collect();
    assert!(flat.len() <= 3, "{flat:?}");
}

/// The warnings of preparing one object drawing `doc` (with `bin`) as `name`.
fn warnings_of(name: &str, doc: &Value, bin: &[u8]) -> Vec<String> {
    let mut assets = Assets::new();
    assets.insert(name, pack_glb(&serde_json::to_vec(doc).unwrap(), Some(bin)));
    let scene = scene(json!({ "gltf": name }));
    let scene = tessel_core::scene::parse(&serde_json::to_vec(&scene).unwrap()).unwrap();
    tessel_core::prepare(&scene, &assets, &Limits::default()).unwrap().warnings
}

#[test]
fn what_a_model_asks_for_and_tessel_ignores_is_a_warning_naming_it() {
    let positions = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [-0.5, 1.0, 0.0]];
    let (plain, bin) = mesh_document(&positions, None, None, None, &[0, 1, 2], false);
    assert_eq!(warnings_of("plain.glb", &plain, &bin), Vec::<String>::new());
    // Implemented or harmless extensions: no warning.
    let mut doc = plain.clone();
    doc["extensionsUsed"] = json!(["KHR_materials_unlit", "KHR_xmp_json_ld"]);
    assert_eq!(warnings_of("harmless.glb", &doc, &bin), Vec::<String>::new());
    // An extension that changes the picture and is not implemented.
    let mut doc = plain.clone();
    doc["extensionsUsed"] = json!(["KHR_materials_clearcoat"]);
    doc["materials"][0]["extensions"] = json!({ "KHR_materials_clearcoat": { "clearcoatFactor": 1.0 } });
    let w = warnings_of("coat.glb", &doc, &bin);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].starts_with("/objects/0/gltf: coat.glb uses the glTF extension KHR_materials_clearcoat"),
        "{w:?}"
    );
    // Skins are ignored: a warning.
    let mut doc = plain.clone();
    doc["nodes"] = json!([{ "mesh": 0 }, {}]);
    doc["scenes"][0]["nodes"] = json!([0, 1]);
    doc["skins"] = json!([{ "joints": [1] }]);
    let w = warnings_of("skinned.glb", &doc, &bin);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("skin"), "{w:?}");
    // Points are not drawn: a warning.
    let mut doc = plain.clone();
    doc["meshes"][0]["primitives"]
        .as_array_mut()
        .unwrap()
        .push(json!({ "attributes": { "POSITION": 0 }, "mode": 0 }));
    let w = warnings_of("points.glb", &doc, &bin);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains("1 point or line primitive(s), which Tessel does not draw"), "{w:?}");
}

/// The 8-bit colour at the image centre.
fn centre(pixels: &[[u8; 4]]) -> [u8; 4] {
    pixels[(SIZE / 2 * SIZE + SIZE / 2) as usize]
}

#[test]
fn emission_adds_its_factor_texture_and_strength_to_the_lit_colour_and_not_to_the_unlit() {
    let positions = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
    let normals = [[0.0, 0.0, 1.0]; 4];
    let uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let dark = |doc: &mut Value| {
        // Black base colour, so that only emission shows.
        doc["materials"][0]["pbrMetallicRoughness"]["baseColorFactor"] = json!([0, 0, 0, 1]);
    };
    let look = |doc: &Value, bin: &[u8]| {
        let mut assets = Assets::new();
        assets.insert("glow.glb", pack_glb(&serde_json::to_vec(doc).unwrap(), Some(bin)));
        let mut s = scene(json!({ "gltf": "glow.glb" }));
        s["camera"]["fov_y"] = json!(30);
        s["ambient"] = json!([0, 0, 0]);
        render(&s, &assets)
    };
    let (mut doc, mut bin) =
        mesh_document(&positions, None, Some(&normals), Some(&uvs), &[0, 1, 2, 0, 2, 3], false);
    dark(&mut doc);
    assert_eq!(centre(&look(&doc, &bin)), [0, 0, 0, 255], "black without emission");
    doc["materials"][0]["emissiveFactor"] = json!([1.0, 0.5, 0.0]);
    assert_eq!(centre(&look(&doc, &bin)), [255, 128, 0, 255]);
    // KHR_materials_emissive_strength scales it.
    doc["materials"][0]["emissiveFactor"] = json!([0.25, 0.125, 0.0]);
    doc["materials"][0]["extensions"] =
        json!({ "KHR_materials_emissive_strength": { "emissiveStrength": 2.0 } });
    doc["extensionsUsed"] = json!(["KHR_materials_emissive_strength"]);
    assert_eq!(centre(&look(&doc, &bin)), [128, 64, 0, 255]);
    // An emission map multiplies the factor: the 16 texels show.
    doc["materials"][0]["emissiveFactor"] = json!([1.0, 1.0, 1.0]);
    doc["materials"][0].as_object_mut().unwrap().remove("extensions");
    let view = push_view(&mut doc, &mut bin, &sixteen_colours());
    doc["images"] = json!([{"bufferView": view, "mimeType": "image/png"}]);
    doc["samplers"] = json!([{"magFilter": 9728, "minFilter": 9728}]);
    doc["textures"] = json!([{"source": 0, "sampler": 0}]);
    doc["materials"][0]["emissiveTexture"] = json!({"index": 0});
    let glowing = look(&doc, &bin);
    let colours: std::collections::BTreeSet<[u8; 4]> = glowing.iter().copied().collect();
    assert!(colours.len() >= 16, "{} colours", colours.len());
    // The same map as an unlit base colour: the same picture, since the base is black and
    // no light falls.
    let (mut unlit, mut ubin) =
        mesh_document(&positions, None, Some(&normals), Some(&uvs), &[0, 1, 2, 0, 2, 3], true);
    let view = push_view(&mut unlit, &mut ubin, &sixteen_colours());
    unlit["images"] = json!([{"bufferView": view, "mimeType": "image/png"}]);
    unlit["samplers"] = json!([{"magFilter": 9728, "minFilter": 9728}]);
    unlit["textures"] = json!([{"source": 0, "sampler": 0}]);
    unlit["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 0});
    assert_eq!(differing(&glowing, &look(&unlit, &ubin)), 0);
    // Unlit materials do not emit.
    let mut doc = unlit.clone();
    doc["materials"][0]["pbrMetallicRoughness"] = json!({ "baseColorFactor": [0, 0, 0, 1] });
    doc["materials"][0]["emissiveFactor"] = json!([1.0, 1.0, 1.0]);
    assert_eq!(centre(&look(&doc, &ubin)), [0, 0, 0, 255]);
}

#[test]
fn khr_texture_transform_maps_the_coordinates_as_its_specification_writes() {
    let mapped = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    // offset (0.1, 0.2), rotation 90° counter-clockwise, scale (1.5, 1.25): by the
    // specification's `translation · rotation · scale`, (u, v) → (0.1 − 1.25 v, 0.2 + 1.5 u)
    // (wrapped by the sampler's repeat).
    let by_hand = mapped.map(|[u, v]| [0.1 - 1.25 * v, 0.2 + 1.5 * u]);
    let transform =
        json!({ "offset": [0.1, 0.2], "rotation": std::f32::consts::FRAC_PI_2, "scale": [1.5, 1.25] });
    let mut assets = Assets::new();
    assets.insert("by_hand.glb", two_set_quad(by_hand, None, 0));
    let glb = two_set_quad(mapped, None, 0);
    // Unpack, add the extension on the base colour texture, repack.
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut doc: Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin = &glb[20 + json_len + 8..];
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
        json!({ "KHR_texture_transform": transform });
    doc["extensionsUsed"] = json!(["KHR_materials_unlit", "KHR_texture_transform"]);
    assets.insert("transformed.glb", pack_glb(&serde_json::to_vec(&doc).unwrap(), Some(bin)));
    let look = |name: &str| {
        let mut s = scene(json!({ "gltf": name }));
        s["camera"]["fov_y"] = json!(30);
        render(&s, &assets)
    };
    let reference = look("by_hand.glb");
    let colours: std::collections::BTreeSet<[u8; 4]> = reference.iter().copied().collect();
    assert!(colours.len() >= 5, "the quad shows several texels: {} colours", colours.len());
    let d = differing(&look("transformed.glb"), &reference);
    assert!(d <= SIZE as usize / 4, "{d} pixels differ from the coordinates transformed by hand");
}

#[test]
fn khronos_simple_sparse_accessor_lifts_its_three_vertices() {
    // A 6 × 1 grid of 14 vertices; the sparse POSITION accessor moves vertices 8, 10 and 12 of
    // the top row up to y = 2, 3 and 4 (Khronos' SimpleSparseAccessor). Seen head on, unlit.
    let fixture = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/gltf/SimpleSparseAccessor.gltf");
    let bytes = std::fs::read(fixture).unwrap();
    let covered = |gltf: &[u8]| {
        let mut assets = Assets::new();
        assets.insert("sparse.gltf", gltf.to_vec());
        let s = json!({
            "image": { "width": SIZE, "height": SIZE, "encoding": "linear" },
            "camera": { "eye": [3, 2, 8], "target": [3, 2, 0], "fov_y": 60 },
            "materials": { "white": { "color": [1, 1, 1], "unlit": true } },
            "objects": [ { "gltf": "sparse.gltf", "material": "white" } ]
        });
        render(&s, &assets).iter().filter(|p| p[0] > 128).count()
    };
    let sparse = covered(&bytes);
    // The same file with the sparse substitution removed: the flat grid, 6 × 1.
    let mut doc: Value = serde_json::from_slice(&bytes).unwrap();
    doc["accessors"][1].as_object_mut().unwrap().remove("sparse");
    let flat = covered(&serde_json::to_vec(&doc).unwrap());
    // Three triangles of heights 1, 2 and 3 on a base of 2 rise above the row: +6 on 6.
    let ratio = sparse as f64 / flat as f64;
    assert!(flat > 300, "{flat} pixels");
    assert!((1.85..2.15).contains(&ratio), "covered {sparse} against {flat}: ratio {ratio}");
}
