use super::*;
use base64::Engine as _;
use glam::{Vec2, Vec3, Vec4};
use serde_json::{Value, json};

const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

fn bytes_of(floats: &[[f32; 3]]) -> Vec<u8> {
    floats.iter().flatten().flat_map(|f| f.to_le_bytes()).collect()
}

fn data_uri(bytes: &[u8]) -> String {
    format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

/// A one-primitive glTF whose buffer 0 is `bin` as a data URI, with a POSITION accessor
/// over the first `vertices` vertices (bufferView 0 at byte 0).
fn document(bin: &[u8], vertices: usize) -> Value {
    json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [{
            "bufferView": 0, "componentType": 5126, "count": vertices, "type": "VEC3",
            "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0]
        }],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": vertices * 12}],
        "buffers": [{"byteLength": bin.len(), "uri": data_uri(bin)}]
    })
}

fn run(doc: &Value) -> Result<Vec<GltfPrimitive>> {
    run_with(doc, &Assets::new(), &Limits::default())
}

fn run_with(doc: &Value, assets: &Assets, limits: &Limits) -> Result<Vec<GltfPrimitive>> {
    import("model.gltf", &serde_json::to_vec(doc).unwrap(), assets, limits)
}

fn glb(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
    let pad = |v: &mut Vec<u8>, with: u8| {
        while !v.len().is_multiple_of(4) {
            v.push(with);
        }
    };
    let mut j = json.to_vec();
    pad(&mut j, b' ');
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(0u32.to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&j);
    if let Some(bin) = bin {
        let mut b = bin.to_vec();
        pad(&mut b, 0);
        out.extend((b.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(&b);
    }
    let len = out.len() as u32;
    out[8..12].copy_from_slice(&len.to_le_bytes());
    out
}

/// The error message of a Malformed decode error, failing otherwise.
fn malformed_message(r: Result<Vec<GltfPrimitive>>) -> String {
    match r {
        Err(Error::Decode { kind: DecodeErrorKind::Malformed, message, .. }) => message,
        other => panic!("expected a Malformed error, got {other:?}"),
    }
}

#[test]
fn triangle_with_generated_normals_and_default_material() {
    let doc = document(&bytes_of(&TRIANGLE), 3);
    let prims = run(&doc).unwrap();
    assert_eq!(prims.len(), 1);
    let p = &prims[0];
    assert_eq!(p.mesh.positions, TRIANGLE.map(Vec3::from_array).to_vec());
    assert_eq!(p.mesh.indices, vec![0, 1, 2]);
    assert!(p.mesh.normals.iter().all(|&n| (n - Vec3::Z).length() < 1e-6));
    assert!(p.mesh.uvs.is_empty() && p.mesh.colors.is_empty());
    assert_eq!(p.transform, Mat4::IDENTITY);
    assert_eq!(p.material, GltfMaterial::default());
}

#[test]
fn glb_with_bin_chunk_and_material() {
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["buffers"][0].as_object_mut().unwrap().remove("uri");
    doc["meshes"][0]["primitives"][0]["material"] = json!(0);
    doc["materials"] = json!([{
        "name": "flat", "doubleSided": true,
        "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1.0, 0.75]},
        "extensions": {"KHR_materials_unlit": {}}
    }]);
    doc["extensionsUsed"] = json!(["KHR_materials_unlit"]);
    let bytes = glb(&serde_json::to_vec(&doc).unwrap(), Some(&bytes_of(&TRIANGLE)));
    let prims = import("m.glb", &bytes, &Assets::new(), &Limits::default()).unwrap();
    let m = &prims[0].material;
    assert_eq!(m.base_color, Vec4::new(0.5, 0.25, 1.0, 0.75));
    assert!(m.unlit && m.double_sided);
    assert_eq!(m.name.as_deref(), Some("flat"));
}

#[test]
fn node_transforms_compose_parent_first() {
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["scenes"][0]["nodes"] = json!([1]);
    doc["nodes"] = json!([
        {"mesh": 0, "scale": [2.0, 2.0, 2.0], "rotation": [0.0, 0.0, std::f32::consts::FRAC_1_SQRT_2, std::f32::consts::FRAC_1_SQRT_2]},
        {"children": [0], "translation": [10.0, 0.0, 0.0]},
    ]);
    let prims = run(&doc).unwrap();
    let world = prims[0].transform;
    // (1, 0, 0): scaled to (2, 0, 0), rotated 90° about z to (0, 2, 0), moved by +10 x.
    let p = world.transform_point3(Vec3::X);
    assert!((p - Vec3::new(10.0, 2.0, 0.0)).length() < 1e-5, "{p}");

    doc["nodes"][1] = json!({"children": [0], "matrix":
        [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 2.0, 3.0, 1.0]});
    let p = run(&doc).unwrap()[0].transform.transform_point3(Vec3::ZERO);
    assert!((p - Vec3::new(1.0, 2.0, 3.0)).length() < 1e-6);
}

#[test]
fn scene_choice_without_default_scene() {
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc.as_object_mut().unwrap().remove("scene");
    doc["scenes"] = json!([{"nodes": [1]}, {"nodes": [0]}]);
    doc["nodes"] = json!([{"mesh": 0}, {"mesh": 0, "translation": [0.0, 5.0, 0.0]}]);
    let prims = run(&doc).unwrap();
    assert_eq!(prims.len(), 1);
    assert_eq!(prims[0].transform.w_axis.y, 5.0);
    // No scenes at all: every root node, in order; a node's child is not a root.
    doc.as_object_mut().unwrap().remove("scenes");
    doc["nodes"] =
        json!([{"mesh": 0}, {"mesh": 0, "children": [2]}, {"mesh": 0, "translation": [1.0, 0.0, 0.0]}]);
    let prims = run(&doc).unwrap();
    assert_eq!(prims.len(), 3);
    assert_eq!(prims[2].transform.w_axis.x, 1.0);
}

#[test]
fn attributes_of_every_accepted_type() {
    // positions (36 B) | normals (36 B) | uv u16 norm (12 B) | colour u8 norm vec4 (12 B)
    // | tangents (48 B) | indices u8 (3 B, padded)
    let mut bin = bytes_of(&TRIANGLE);
    bin.extend(bytes_of(&[[0.0, 0.0, 2.0]; 3]));
    for uv in [[0u16, 0], [65535, 0], [0, 65535]] {
        bin.extend(uv.iter().flat_map(|c| c.to_le_bytes()));
    }
    bin.extend([255u8, 0, 0, 255, 0, 255, 0, 128, 0, 0, 255, 0]);
    for _ in 0..3 {
        bin.extend([1.0f32, 0.0, 0.0, -1.0].iter().flat_map(|f| f.to_le_bytes()));
    }
    bin.extend([2u8, 1, 0, 0]);
    let mut doc = document(&bin, 3);
    doc["bufferViews"] = json!([
        {"buffer": 0, "byteOffset": 0, "byteLength": 36},
        {"buffer": 0, "byteOffset": 36, "byteLength": 36},
        {"buffer": 0, "byteOffset": 72, "byteLength": 12},
        {"buffer": 0, "byteOffset": 84, "byteLength": 12},
        {"buffer": 0, "byteOffset": 96, "byteLength": 48},
        {"buffer": 0, "byteOffset": 144, "byteLength": 3},
    ]);
    let acc = |view: usize, ct: u32, ty: &str, normalized: bool| {
        json!({"bufferView": view, "componentType": ct, "count": 3, "type": ty,
               "normalized": normalized})
    };
    let accessors = doc["accessors"].as_array_mut().unwrap();
    accessors.push(acc(1, 5126, "VEC3", false));
    accessors.push(acc(2, 5123, "VEC2", true));
    accessors.push(acc(3, 5121, "VEC4", true));
    accessors.push(acc(4, 5126, "VEC4", false));
    accessors.push(acc(5, 5121, "SCALAR", false));
    doc["meshes"][0]["primitives"][0] = json!({
        "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2, "COLOR_0": 3, "TANGENT": 4},
        "indices": 5
    });
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.indices, vec![2, 1, 0]);
    assert_eq!(m.normals, vec![Vec3::Z; 3], "normals are normalised");
    assert_eq!(m.uvs, vec![Vec2::ZERO, Vec2::X, Vec2::Y]);
    assert_eq!(m.colors[0], Vec4::new(1.0, 0.0, 0.0, 1.0));
    assert_eq!(m.colors[1], Vec4::new(0.0, 1.0, 0.0, 128.0 / 255.0));
    assert_eq!(m.tangents, vec![Vec4::new(1.0, 0.0, 0.0, -1.0); 3]);
}

#[test]
fn strips_fans_and_skipped_modes() {
    let quad = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
    let mut doc = document(&bytes_of(&quad), 4);
    doc["meshes"][0]["primitives"][0]["mode"] = json!(5);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.indices, vec![0, 1, 2, 2, 1, 3]);
    doc["meshes"][0]["primitives"][0]["mode"] = json!(6);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.indices, vec![0, 1, 2, 0, 2, 3]);
    for lines in [0, 1, 2, 3] {
        doc["meshes"][0]["primitives"][0]["mode"] = json!(lines);
        assert!(run(&doc).unwrap().is_empty());
    }
}

#[test]
fn external_buffer_from_assets() {
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["buffers"][0]["uri"] = json!("meshes/my%20tri.bin");
    let mut assets = Assets::new();
    assets.insert("meshes/my tri.bin", bytes_of(&TRIANGLE));
    assert_eq!(run_with(&doc, &assets, &Limits::default()).unwrap().len(), 1);
    doc["buffers"][0]["uri"] = json!("./meshes/./my%20tri.bin");
    assert_eq!(run_with(&doc, &assets, &Limits::default()).unwrap().len(), 1);
    doc["buffers"][0]["uri"] = json!("other.bin");
    match run_with(&doc, &assets, &Limits::default()) {
        Err(Error::MissingAsset { name, pointer }) => {
            assert_eq!((name.as_str(), pointer.as_str()), ("other.bin", "/buffers/0/uri"));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn forbidden_uris_are_malformed() {
    let mut assets = Assets::new();
    // Even if an upload has that name, these are refused before any look-up.
    for name in ["../secret.bin", "/etc/passwd", "file:///etc/passwd", "\u{FF}"] {
        assets.insert(name, bytes_of(&TRIANGLE));
    }
    for uri in [
        "%FF",
        "%zz.bin",
        "a%2",
        "../secret.bin",
        "a/../../secret.bin",
        "%2e%2e/secret.bin",
        "file:///etc/passwd",
        "/etc/passwd",
        "//host/share.bin",
        "http://x/y.bin",
        "C:\\data\\y.bin",
        "c:/y.bin",
        "a\\b.bin",
        "x.bin?raw",
        "a//b.bin",
        "",
        "data:text/plain;base64,AAAA",
        "data:application/octet-stream,AAAA",
        "data:application/octet-stream;base64,@@@@",
    ] {
        let mut doc = document(&bytes_of(&TRIANGLE), 3);
        doc["buffers"][0]["uri"] = json!(uri);
        let message = malformed_message(run_with(&doc, &assets, &Limits::default()));
        assert!(message.starts_with("buffer 0 uri"), "{uri}: {message}");
    }
}

#[test]
fn gltf_buffer_media_type_and_unpadded_base64() {
    let bin = bytes_of(&TRIANGLE);
    let mut doc = document(&bin, 3);
    let b64 = base64::engine::general_purpose::STANDARD_NO_PAD.encode(&bin);
    doc["buffers"][0]["uri"] = json!(format!("data:application/gltf-buffer;base64,{b64}"));
    assert_eq!(run(&doc).unwrap().len(), 1);
}

#[test]
fn ranges_are_checked() {
    let bin = bytes_of(&TRIANGLE);
    // A view past its buffer.
    let mut doc = document(&bin, 3);
    doc["bufferViews"][0]["byteOffset"] = json!(4);
    let m = malformed_message(run(&doc));
    assert!(m.contains("runs past the end of buffer 0"), "{m}");
    // A view whose offset + length overflows.
    doc["bufferViews"][0]["byteOffset"] = json!(u64::MAX - 4);
    assert!(malformed_message(run(&doc)).contains("runs past the end of buffer 0"));
    // An accessor past its view.
    let mut doc = document(&bin, 3);
    doc["accessors"][0]["count"] = json!(4);
    let m = malformed_message(run(&doc));
    assert!(m.contains("runs past the end of bufferView 0"), "{m}");
    // An accessor offset past its view.
    let mut doc = document(&bin, 3);
    doc["accessors"][0]["byteOffset"] = json!(4);
    assert!(malformed_message(run(&doc)).contains("runs past the end of bufferView 0"));
    // A stride below the element size.
    let mut doc = document(&bin, 3);
    doc["bufferViews"][0]["byteStride"] = json!(8);
    assert!(malformed_message(run(&doc)).contains("byteStride 8"));
    // A buffer shorter than its byteLength.
    let mut doc = document(&bin, 3);
    doc["buffers"][0]["byteLength"] = json!(37);
    assert!(malformed_message(run(&doc)).contains("byteLength 37"));
}

#[test]
fn strided_views_are_read_by_stride() {
    // Interleaved position + 4 bytes of padding: stride 16.
    let mut bin = Vec::new();
    for p in TRIANGLE {
        bin.extend(bytes_of(&[p]));
        bin.extend([0xAA; 4]);
    }
    let mut doc = document(&bin, 3);
    doc["bufferViews"][0]["byteLength"] = json!(44);
    doc["bufferViews"][0]["byteStride"] = json!(16);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.positions[2], Vec3::Y);
}

#[test]
fn huge_counts_hit_the_limit_before_any_allocation() {
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 0, "byteLength": 8}));
    doc["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": 1, "componentType": 5125, "count": 2147483648u64, "type": "SCALAR"}));
    doc["meshes"][0]["primitives"][0]["indices"] = json!(1);
    match run(&doc) {
        Err(Error::Limit { what, actual, limit, pointer }) => {
            assert_eq!((what, actual, limit), ("triangles in glTF", 715_827_882, 8_000_000));
            assert_eq!(pointer, "");
        }
        other => panic!("{other:?}"),
    }
    // With no triangle limit, the range check still refuses it without allocating.
    let limits = Limits { max_triangles: u64::MAX, ..Limits::default() };
    let m = malformed_message(run_with(&doc, &Assets::new(), &limits));
    assert!(m.contains("2147483648 elements"), "{m}");
    // Instancing counts: two nodes drawing one mesh count twice.
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["scenes"][0]["nodes"] = json!([0, 1]);
    doc["nodes"] = json!([{"mesh": 0}, {"mesh": 0}]);
    let limits = Limits { max_triangles: 1, ..Limits::default() };
    assert!(matches!(run_with(&doc, &Assets::new(), &limits), Err(Error::Limit { actual: 2, .. })));
}

#[test]
fn indices_are_checked() {
    let mut bin = bytes_of(&TRIANGLE);
    bin.extend([0u16, 1, 3, 0].iter().flat_map(|i| i.to_le_bytes()));
    let mut doc = document(&bin, 3);
    doc["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 0, "byteOffset": 36, "byteLength": 6}));
    doc["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}));
    doc["meshes"][0]["primitives"][0]["indices"] = json!(1);
    let m = malformed_message(run(&doc));
    assert!(m.contains("index 3 (element 2) is out of range for 3 vertices"), "{m}");
    // Two indices is not a triangle list.
    doc["accessors"][1]["count"] = json!(2);
    assert!(malformed_message(run(&doc)).contains("not a multiple of 3"));
}

fn u16s(values: &[u16]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// [`document`]'s triangle with POSITION made sparse: its base is bufferView 0 (the
/// triangle), `indices` (UNSIGNED_SHORT) are bufferView 1 and `values` bufferView 2, both
/// tightly packed at byte offset 0 of their views.
fn sparse_document(indices: &[u16], values: &[[f32; 3]]) -> Value {
    let mut bin = bytes_of(&TRIANGLE);
    bin.extend(u16s(indices));
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let values_at = bin.len();
    bin.extend(bytes_of(values));
    let mut doc = document(&bin, 3);
    doc["bufferViews"] = json!([
        {"buffer": 0, "byteOffset": 0, "byteLength": 36},
        {"buffer": 0, "byteOffset": 36, "byteLength": indices.len() * 2},
        {"buffer": 0, "byteOffset": values_at, "byteLength": values.len() * 12},
    ]);
    doc["accessors"][0]["sparse"] = json!({
        "count": indices.len(),
        "indices": {"bufferView": 1, "componentType": 5123},
        "values": {"bufferView": 2}
    });
    doc
}

#[test]
fn sparse_accessor_over_a_base_view_moves_a_vertex() {
    let doc = sparse_document(&[2], &[[0.5, 2.0, -1.0]]);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.positions, vec![Vec3::ZERO, Vec3::X, Vec3::new(0.5, 2.0, -1.0)]);
    assert_eq!(m.indices, vec![0, 1, 2]);
    // Two substitutions, the first and the last element.
    let doc = sparse_document(&[0, 2], &[[-1.0, 0.0, 0.0], [0.0, 3.0, 0.0]]);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.positions, vec![Vec3::NEG_X, Vec3::X, Vec3::new(0.0, 3.0, 0.0)]);
    // A strided base keeps its stride; the substitutions are still tightly packed.
    let mut bin = Vec::new();
    for p in TRIANGLE {
        bin.extend(bytes_of(&[p]));
        bin.extend([0xAA; 4]);
    }
    let values_at = bin.len() + 4;
    bin.extend([1u8, 0, 0, 0]);
    bin.extend(bytes_of(&[[5.0, 6.0, 7.0]]));
    let mut doc = document(&bin, 3);
    doc["bufferViews"] = json!([
        {"buffer": 0, "byteOffset": 0, "byteLength": 44, "byteStride": 16},
        {"buffer": 0, "byteOffset": 48, "byteLength": 16},
    ]);
    doc["accessors"][0]["sparse"] = json!({
        "count": 1,
        "indices": {"bufferView": 1, "componentType": 5121},
        "values": {"bufferView": 1, "byteOffset": values_at - 48}
    });
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.positions, vec![Vec3::ZERO, Vec3::new(5.0, 6.0, 7.0), Vec3::Y]);
}

#[test]
fn sparse_accessor_without_a_buffer_view_is_over_zeros() {
    // One view: UNSIGNED_INT indices [1, 2] at 0, positions at 8, UNSIGNED_BYTE uv index
    // [2] at 32, normalised UNSIGNED_SHORT uv [65535, 32768] at 36.
    let mut bin: Vec<u8> = [1u32, 2].iter().flat_map(|i| i.to_le_bytes()).collect();
    bin.extend(bytes_of(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]));
    bin.extend([2, 0, 0, 0]);
    bin.extend(u16s(&[65535, 32768]));
    let mut doc = document(&bin, 3);
    doc["bufferViews"] = json!([{"buffer": 0, "byteLength": 40}]);
    doc["accessors"] = json!([
        {"componentType": 5126, "count": 3, "type": "VEC3",
         "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0], "sparse": {
            "count": 2,
            "indices": {"bufferView": 0, "componentType": 5125},
            "values": {"bufferView": 0, "byteOffset": 8}
        }},
        {"componentType": 5123, "normalized": true, "count": 3, "type": "VEC2", "sparse": {
            "count": 1,
            "indices": {"bufferView": 0, "byteOffset": 32, "componentType": 5121},
            "values": {"bufferView": 0, "byteOffset": 36}
        }}
    ]);
    doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(1);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.positions, TRIANGLE.map(Vec3::from_array).to_vec());
    assert_eq!(m.uvs, vec![Vec2::ZERO, Vec2::ZERO, Vec2::new(1.0, 32768.0 / 65535.0)]);
    assert!(m.normals.iter().all(|&n| (n - Vec3::Z).length() < 1e-6));
}

#[test]
fn sparse_index_accessors() {
    // Base indices [0, 1, 2, 0, 0, 0] at 48; UNSIGNED_BYTE sparse indices [4, 5] at 60;
    // UNSIGNED_SHORT values [2, 3] at 64.
    let quad = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
    let mut bin = bytes_of(&quad);
    bin.extend(u16s(&[0, 1, 2, 0, 0, 0]));
    bin.extend([4, 5, 0, 0]);
    bin.extend(u16s(&[2, 3]));
    let mut doc = document(&bin, 4);
    let views = doc["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": 0, "byteOffset": 48, "byteLength": 12}));
    views.push(json!({"buffer": 0, "byteOffset": 60, "byteLength": 2}));
    views.push(json!({"buffer": 0, "byteOffset": 64, "byteLength": 4}));
    doc["accessors"].as_array_mut().unwrap().push(json!({
        "bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR", "sparse": {
            "count": 2,
            "indices": {"bufferView": 2, "componentType": 5121},
            "values": {"bufferView": 3}
        }
    }));
    doc["meshes"][0]["primitives"][0]["indices"] = json!(1);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.indices, vec![0, 1, 2, 0, 2, 3]);
    // Without a bufferView: [0, 0, 0] with elements 1 and 2 replaced by 2 and 3 (the
    // UNSIGNED_SHORT sparse indices [1, 2] are bytes 50..54 of the base indices).
    let mut zeros = doc.clone();
    zeros["accessors"][1].as_object_mut().unwrap().remove("bufferView");
    zeros["accessors"][1]["count"] = json!(3);
    zeros["accessors"][1]["sparse"]["indices"]["componentType"] = json!(5123);
    zeros["bufferViews"][2] = json!({"buffer": 0, "byteOffset": 50, "byteLength": 4});
    let m = &run(&zeros).unwrap()[0].mesh;
    assert_eq!(m.indices, vec![0, 2, 3]);
    // A substituted index is range-checked like any other: element 4 becomes 0x0504.
    doc["bufferViews"][3] = json!({"buffer": 0, "byteOffset": 60, "byteLength": 2});
    doc["accessors"][1]["sparse"]["count"] = json!(1);
    let m = malformed_message(run(&doc));
    assert!(m.contains("indices accessor 1: index 1284 (element 4) is out of range for 4 vertices"), "{m}");
}

/// Asserts that `doc` is malformed with a message naming POSITION accessor 0 and holding
/// `needle`.
#[track_caller]
fn assert_sparse_error(doc: &Value, needle: &str) {
    let m = malformed_message(run(doc));
    assert!(m.contains("POSITION accessor 0") && m.contains(needle), "{m:?} does not mention {needle:?}");
}

#[test]
fn sparse_ranges_are_checked() {
    let good = sparse_document(&[2], &[[0.5, 2.0, -1.0]]);
    assert_eq!(run(&good).unwrap().len(), 1);
    // A sparse index past the accessor's count.
    assert_sparse_error(
        &sparse_document(&[3], &[[0.0; 3]]),
        "sparse index 3 (sparse element 0) is out of range for its 3 elements",
    );
    assert_sparse_error(
        &sparse_document(&[0, 65535], &[[0.0; 3]; 2]),
        "sparse index 65535 (sparse element 1) is out of range",
    );
    // Indices that do not strictly increase.
    assert_sparse_error(
        &sparse_document(&[1, 1], &[[0.0; 3]; 2]),
        "sparse indices must strictly increase, but sparse element 1 is 1 after 1",
    );
    assert_sparse_error(&sparse_document(&[0, 2, 1], &[[0.0; 3]; 3]), "sparse element 2 is 1 after 2");
    // A sparse count of 0 or above the accessor's count.
    for count in [0, 4] {
        let mut doc = good.clone();
        doc["accessors"][0]["sparse"]["count"] = json!(count);
        assert_sparse_error(&doc, &format!("sparse count {count} is not between 1 and its count 3"));
    }
    // Indices past their view: too many, or an offset (even one that overflows).
    let mut doc = good.clone();
    doc["accessors"][0]["sparse"]["count"] = json!(2);
    assert_sparse_error(
        &doc,
        "sparse indices (2 elements of 2 bytes, stride 2, at offset 0) runs past the end of \
         bufferView 1 (2 bytes)",
    );
    for offset in [2, u64::MAX - 1] {
        let mut doc = good.clone();
        doc["accessors"][0]["sparse"]["indices"]["byteOffset"] = json!(offset);
        assert_sparse_error(&doc, "sparse indices (1 elements of 2 bytes, stride 2, at offset");
    }
    // UNSIGNED_INT indices need 4 bytes; the view has 2.
    let mut doc = good.clone();
    doc["accessors"][0]["sparse"]["indices"]["componentType"] = json!(5125);
    assert_sparse_error(&doc, "sparse indices (1 elements of 4 bytes, stride 4");
    // Values past their view.
    let mut doc = good.clone();
    doc["accessors"][0]["sparse"]["values"]["byteOffset"] = json!(4);
    assert_sparse_error(
        &doc,
        "sparse values (1 elements of 12 bytes, stride 12, at offset 4) runs past the end of \
         bufferView 2 (12 bytes)",
    );
    // A values view past its buffer.
    let mut doc = good.clone();
    doc["bufferViews"][2]["byteLength"] = json!(100);
    assert_sparse_error(
        &doc,
        "sparse values: bufferView 2 (bytes 40..140) runs past the end of buffer 0 (52 bytes)",
    );
    // A byteStride on the indices' or the values' view.
    let mut doc = good.clone();
    doc["bufferViews"][1]["byteStride"] = json!(4);
    assert_sparse_error(&doc, "sparse indices: bufferView 1 has byteStride 4");
    let mut doc = good.clone();
    doc["bufferViews"][2]["byteStride"] = json!(12);
    assert_sparse_error(&doc, "sparse values: bufferView 2 has byteStride 12");
    // An indices componentType that is not unsigned (caught by validation, which names
    // the accessor by its path).
    for component in [5126, 5122, 5120, 1] {
        let mut doc = good.clone();
        doc["accessors"][0]["sparse"]["indices"]["componentType"] = json!(component);
        let m = malformed_message(run(&doc));
        assert!(m.contains("accessors[0].sparse.indices.componentType"), "{component}: {m}");
    }
    // A byteOffset without a bufferView.
    let mut doc = good.clone();
    doc["accessors"][0].as_object_mut().unwrap().remove("bufferView");
    doc["accessors"][0]["byteOffset"] = json!(12);
    assert_sparse_error(&doc, "has byteOffset 12 but no bufferView");
    // The substitutions are checked even for a primitive that draws no triangles.
    let mut doc = sparse_document(&[3], &[[0.0; 3]]);
    doc["meshes"][0]["primitives"][0]["mode"] = json!(5);
    doc["accessors"][0]["count"] = json!(2);
    doc["accessors"][0]["sparse"]["count"] = json!(1);
    assert_sparse_error(&doc, "sparse index 3 (sparse element 0) is out of range for its 2 elements");
}

#[test]
fn huge_sparse_counts_over_zeros_are_refused_before_any_allocation() {
    // POSITION: 2^31 zeros with one substitution, in a primitive whose 2 indices draw no
    // triangle. No bytes bound those zeros, so the vertex limit does.
    let mut doc = sparse_document(&[0], &[[0.0; 3]]);
    doc["accessors"][0].as_object_mut().unwrap().remove("bufferView");
    doc["accessors"][0]["count"] = json!(2147483648u64);
    doc["accessors"]
        .as_array_mut()
        .unwrap()
        .push(json!({"bufferView": 0, "componentType": 5123, "count": 2, "type": "SCALAR"}));
    doc["meshes"][0]["primitives"][0]["indices"] = json!(1);
    match run(&doc) {
        Err(Error::Limit { what, actual, limit, .. }) => {
            assert_eq!((what, actual, limit), ("vertices in glTF", 2_147_483_648, 24_000_000));
        }
        other => panic!("{other:?}"),
    }
    // Points are not decoded, so they are not counted.
    doc["meshes"][0]["primitives"][0]["mode"] = json!(0);
    assert!(run(&doc).unwrap().is_empty());
    // A huge NORMAL over zeros is refused by its count, before anything is read.
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["bufferViews"].as_array_mut().unwrap().push(json!({"buffer": 0, "byteLength": 16}));
    doc["accessors"].as_array_mut().unwrap().push(json!({
        "componentType": 5126, "count": 1u64 << 40, "type": "VEC3", "sparse": {
            "count": 1,
            "indices": {"bufferView": 1, "componentType": 5125},
            "values": {"bufferView": 1, "byteOffset": 4}
        }
    }));
    doc["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = json!(1);
    let m = malformed_message(run(&doc));
    assert!(m.contains("NORMAL accessor 1 has 1099511627776 elements but POSITION has 3"), "{m}");
}

#[test]
fn wrong_attribute_types_are_named() {
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["accessors"][0]["componentType"] = json!(5123);
    doc["accessors"][0]["count"] = json!(6);
    let m = malformed_message(run(&doc));
    assert!(m.contains("POSITION accessor 0 is UNSIGNED_SHORT VEC3; expected VEC3 of FLOAT"), "{m}");
}

/// `N`-component integer elements of glTF componentType `component` (5120 BYTE, 5121
/// UNSIGNED_BYTE, 5122 SHORT, 5123 UNSIGNED_SHORT), each padded to a multiple of 4 bytes as
/// glTF requires of vertex attributes; and that stride.
fn quantized<const N: usize>(component: u32, elements: &[[i32; N]]) -> (Vec<u8>, usize) {
    let size = if component <= 5121 { 1 } else { 2 };
    let stride = (N * size).next_multiple_of(4);
    let mut out = Vec::new();
    for element in elements {
        for c in element {
            out.extend(&c.to_le_bytes()[..size]);
        }
        out.resize(out.len().next_multiple_of(4), 0);
    }
    (out, stride)
}

/// `document`'s float triangle (accessor 0) and, for `semantic`, accessor 1: the three
/// `elements` as `component` (see [`quantized`]) of type `ty`, `normalized` or not, in
/// bufferView 1 with its byteStride; the model uses KHR_mesh_quantization.
fn quantized_document<const N: usize>(
    semantic: &str,
    component: u32,
    ty: &str,
    normalized: bool,
    elements: &[[i32; N]; 3],
) -> Value {
    let (bytes, stride) = quantized(component, elements);
    let mut bin = bytes_of(&TRIANGLE);
    bin.extend(&bytes);
    let mut doc = document(&bin, 3);
    doc["bufferViews"]
        .as_array_mut()
        .unwrap()
        .push(json!({"buffer": 0, "byteOffset": 36, "byteLength": bytes.len(), "byteStride": stride}));
    let mut accessor = json!({"bufferView": 1, "componentType": component, "count": 3,
                              "type": ty, "normalized": normalized});
    if semantic == "POSITION" {
        accessor["min"] = json!([-1.0, -1.0, -1.0]);
        accessor["max"] = json!([1.0, 1.0, 1.0]);
    }
    doc["accessors"].as_array_mut().unwrap().push(accessor);
    doc["meshes"][0]["primitives"][0]["attributes"][semantic] = json!(1);
    doc["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
    doc
}

/// `doc` without KHR_mesh_quantization is malformed with `message`.
#[track_caller]
fn refused_without_quantization(doc: &Value, message: &str) {
    let mut doc = doc.clone();
    doc.as_object_mut().unwrap().remove("extensionsUsed");
    let m = malformed_message(run(&doc));
    assert!(m.contains(message), "{m}");
}

#[test]
fn quantized_positions() {
    let n = |c: i32, max: f32| c as f32 / max;
    // SHORT, not normalized: the integers.
    let doc =
        quantized_document("POSITION", 5122, "VEC3", false, &[[-3, 0, 32767], [100, -32768, 1], [0, 7, -1]]);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(
        m.positions,
        [Vec3::new(-3.0, 0.0, 32767.0), Vec3::new(100.0, -32768.0, 1.0), Vec3::new(0.0, 7.0, -1.0)]
    );
    refused_without_quantization(&doc, "POSITION accessor 1 is SHORT VEC3; expected VEC3 of FLOAT");
    // UNSIGNED_BYTE, not normalized.
    let doc = quantized_document("POSITION", 5121, "VEC3", false, &[[0, 0, 0], [255, 0, 0], [0, 128, 1]]);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.positions, [Vec3::ZERO, Vec3::new(255.0, 0.0, 0.0), Vec3::new(0.0, 128.0, 1.0)]);
    refused_without_quantization(&doc, "POSITION accessor 1 is UNSIGNED_BYTE VEC3; expected VEC3 of FLOAT");
    // BYTE, normalized: c / 127, with -128 clamped to -1.
    let doc =
        quantized_document("POSITION", 5120, "VEC3", true, &[[-128, 127, 0], [64, -127, 1], [0, 0, -64]]);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(
        m.positions,
        [
            Vec3::new(-1.0, 1.0, 0.0),
            Vec3::new(n(64, 127.0), -1.0, n(1, 127.0)),
            Vec3::new(0.0, 0.0, n(-64, 127.0))
        ]
    );
    refused_without_quantization(&doc, "POSITION accessor 1 is normalized BYTE VEC3; expected VEC3 of FLOAT");
    // Required rather than only used is the same (gltf-json's validator does not know it).
    let mut required = doc.clone();
    required.as_object_mut().unwrap().remove("extensionsUsed");
    required["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    assert_eq!(run(&required).unwrap()[0].mesh.positions, m.positions);
    let bytes = serde_json::to_vec(&required).unwrap();
    check_model("model.gltf", &bytes, &Limits::default()).unwrap();
    required["extensionsRequired"] = json!(["KHR_mesh_quantization", "KHR_draco_mesh_compression"]);
    assert!(matches!(
        run(&required),
        Err(Error::Decode { kind: DecodeErrorKind::UnsupportedFeature, ref message, .. })
            if message.contains("KHR_draco_mesh_compression")
    ));
    // Even quantized, UNSIGNED_INT is not a position type.
    let mut doc = quantized_document("POSITION", 5122, "VEC3", false, &[[0; 3]; 3]);
    doc["accessors"][1]["componentType"] = json!(5125);
    doc["bufferViews"][1].as_object_mut().unwrap().remove("byteStride");
    doc["accessors"][1]["count"] = json!(2);
    let m = malformed_message(run(&doc));
    assert!(
        m.contains(
            "POSITION accessor 1 is UNSIGNED_INT VEC3; expected VEC3 of FLOAT or BYTE or \
             normalized BYTE or UNSIGNED_BYTE or normalized UNSIGNED_BYTE or SHORT or \
             normalized SHORT or UNSIGNED_SHORT or normalized UNSIGNED_SHORT"
        ),
        "{m}"
    );
}

#[test]
fn quantized_normals_and_tangents() {
    // BYTE, normalized: -128 is clamped to -1 before the normal is normalised.
    let doc = quantized_document("NORMAL", 5120, "VEC3", true, &[[-128, 127, 0], [0, 0, 127], [0, -128, 0]]);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.normals, [Vec3::new(-1.0, 1.0, 0.0).normalize(), Vec3::Z, Vec3::NEG_Y]);
    refused_without_quantization(&doc, "NORMAL accessor 1 is normalized BYTE VEC3; expected VEC3 of FLOAT");
    // SHORT, normalized: -32768 is clamped to -1.
    let doc = quantized_document(
        "NORMAL",
        5122,
        "VEC3",
        true,
        &[[-32768, 0, 32767], [0, 32767, 0], [0, 0, -32768]],
    );
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.normals, [Vec3::new(-1.0, 0.0, 1.0).normalize(), Vec3::Y, Vec3::NEG_Z]);
    refused_without_quantization(&doc, "NORMAL accessor 1 is normalized SHORT VEC3; expected VEC3 of FLOAT");
    // Directions must be normalized signed: not plain BYTE, not UNSIGNED_BYTE.
    let expected = "expected VEC3 of FLOAT or normalized BYTE or normalized SHORT";
    let doc = quantized_document("NORMAL", 5120, "VEC3", false, &[[0, 0, 1]; 3]);
    let m = malformed_message(run(&doc));
    assert!(m.contains(&format!("NORMAL accessor 1 is BYTE VEC3; {expected}")), "{m}");
    let doc = quantized_document("NORMAL", 5121, "VEC3", true, &[[0, 0, 255]; 3]);
    let m = malformed_message(run(&doc));
    assert!(m.contains(&format!("NORMAL accessor 1 is normalized UNSIGNED_BYTE VEC3; {expected}")), "{m}");
    // TANGENT: BYTE or SHORT normalized VEC4, w keeping its sign.
    let doc = quantized_document(
        "TANGENT",
        5120,
        "VEC4",
        true,
        &[[127, 0, 0, 127], [0, 127, 0, -128], [-128, 0, 0, 127]],
    );
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(
        m.tangents,
        [Vec4::new(1.0, 0.0, 0.0, 1.0), Vec4::new(0.0, 1.0, 0.0, -1.0), Vec4::NEG_X.with_w(1.0)]
    );
    refused_without_quantization(&doc, "TANGENT accessor 1 is normalized BYTE VEC4; expected VEC4 of FLOAT");
    let doc = quantized_document("TANGENT", 5122, "VEC4", true, &[[0, 0, 32767, -32767]; 3]);
    assert_eq!(run(&doc).unwrap()[0].mesh.tangents, [Vec4::new(0.0, 0.0, 1.0, -1.0); 3]);
}

#[test]
fn quantized_texcoords() {
    let n = |c: i32| c as f32 / 32767.0;
    // SHORT, normalized: c / 32767, with -32768 clamped to -1.
    let doc =
        quantized_document("TEXCOORD_0", 5122, "VEC2", true, &[[-32768, 32767], [16384, -16384], [0, 1]]);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.uvs, [Vec2::new(-1.0, 1.0), Vec2::new(n(16384), n(-16384)), Vec2::new(0.0, n(1))]);
    let core_types = "expected VEC2 of FLOAT or normalized UNSIGNED_BYTE or normalized UNSIGNED_SHORT";
    refused_without_quantization(
        &doc,
        &format!("TEXCOORD_0 accessor 1 is normalized SHORT VEC2; {core_types}"),
    );
    // UNSIGNED_SHORT, not normalized: the integers.
    let doc = quantized_document("TEXCOORD_0", 5123, "VEC2", false, &[[0, 65535], [1, 2], [300, 0]]);
    let m = &run(&doc).unwrap()[0].mesh;
    assert_eq!(m.uvs, [Vec2::new(0.0, 65535.0), Vec2::new(1.0, 2.0), Vec2::new(300.0, 0.0)]);
    refused_without_quantization(
        &doc,
        &format!("TEXCOORD_0 accessor 1 is UNSIGNED_SHORT VEC2; {core_types}"),
    );
    // Core glTF's normalized unsigned types still need no extension.
    let mut doc = quantized_document("TEXCOORD_0", 5123, "VEC2", true, &[[0, 65535], [65535, 0], [0, 0]]);
    doc.as_object_mut().unwrap().remove("extensionsUsed");
    assert_eq!(run(&doc).unwrap()[0].mesh.uvs, [Vec2::Y, Vec2::X, Vec2::ZERO]);
}

#[test]
fn bad_hierarchies() {
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}]);
    assert!(malformed_message(run(&doc)).contains("reached twice"));
    let deep: Vec<Value> =
        (0..100).map(|i| json!({"children": [i + 1]})).chain([json!({"mesh": 0})]).collect();
    doc["nodes"] = Value::Array(deep);
    assert!(malformed_message(run(&doc)).contains("deeper than 64"));
    // Exactly 64 levels is fine.
    let ok: Vec<Value> = (0..63).map(|i| json!({"children": [i + 1]})).chain([json!({"mesh": 0})]).collect();
    doc["nodes"] = Value::Array(ok);
    assert_eq!(run(&doc).unwrap().len(), 1);
    doc["nodes"] = json!([{"mesh": 0, "rotation": [0.0, 0.0, 0.0, 0.0]}]);
    assert!(malformed_message(run(&doc)).contains("rotation"));
}

#[test]
fn invalid_documents_do_not_panic() {
    // The POSITION index gltf-json's validator would index without checking.
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(7);
    assert!(malformed_message(run(&doc)).contains("accessor 7 does not exist"));
    // Other dangling indices are caught by validation.
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["nodes"][0]["mesh"] = json!(3);
    assert!(malformed_message(run(&doc)).contains("invalid glTF"));
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["bufferViews"][0]["buffer"] = json!(2);
    assert!(malformed_message(run(&doc)).contains("invalid glTF"));
    // Not JSON glTF.
    assert!(malformed_message(run(&json!({"hello": 1}))).contains("invalid glTF JSON"));
    let r = import("x", b"{ not json", &Assets::new(), &Limits::default());
    assert!(malformed_message(r).contains("invalid glTF JSON"));
    // Required extensions are unsupported, not malformed.
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    doc["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
    assert!(matches!(
        run(&doc),
        Err(Error::Decode { kind: DecodeErrorKind::UnsupportedFeature, ref message, .. })
            if message.contains("KHR_draco_mesh_compression")
    ));
}

#[test]
fn broken_glb_framing() {
    let json = serde_json::to_vec(&document(&bytes_of(&TRIANGLE), 3)).unwrap();
    let good = glb(&json, None);
    assert_eq!(import("m.glb", &good, &Assets::new(), &Limits::default()).unwrap().len(), 1);
    let fails = |bytes: &[u8]| import("m.glb", bytes, &Assets::new(), &Limits::default()).unwrap_err();
    for cut in [4, 11, 12, 19, 20, good.len() - 1] {
        assert!(
            matches!(fails(&good[..cut]), Error::Decode { kind: DecodeErrorKind::Malformed, .. }),
            "{cut}"
        );
    }
    // Header lengths below the header itself (gltf's own reader underflows on these).
    for length in [0u32, 11, 12, 19] {
        let mut b = good.clone();
        b[8..12].copy_from_slice(&length.to_le_bytes());
        assert!(matches!(fails(&b), Error::Decode { kind: DecodeErrorKind::Malformed, .. }));
    }
    // A JSON chunk length past the end.
    let mut b = good.clone();
    b[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(fails(&b), Error::Decode { kind: DecodeErrorKind::Malformed, .. }));
    let mut b = good.clone();
    b[4] = 1;
    assert!(matches!(fails(&b), Error::Decode { kind: DecodeErrorKind::UnsupportedFormat, .. }));
    // A buffer with no uri and no BIN chunk.
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["buffers"][0].as_object_mut().unwrap().remove("uri");
    let b = glb(&serde_json::to_vec(&doc).unwrap(), None);
    assert!(matches!(fails(&b), Error::Decode { kind: DecodeErrorKind::Malformed, .. }));
}

#[test]
fn not_gltf_is_unsupported_format() {
    for bytes in [&b""[..], b"\x89PNG\r\n\x1a\n", b"solid cube", b"   ", b"glTX"] {
        let e = import("x", bytes, &Assets::new(), &Limits::default()).unwrap_err();
        assert!(matches!(e, Error::Decode { kind: DecodeErrorKind::UnsupportedFormat, .. }), "{e}");
    }
}

#[test]
fn garbage_never_panics() {
    // Cheap deterministic fuzzing: mutate a valid GLB and JSON and import each.
    let mut doc = document(&bytes_of(&TRIANGLE), 3);
    doc["buffers"][0].as_object_mut().unwrap().remove("uri");
    let json = serde_json::to_vec(&doc).unwrap();
    let good = glb(&json, Some(&bytes_of(&TRIANGLE)));
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for _ in 0..4000 {
        let mut b = good.clone();
        for _ in 0..1 + next() % 4 {
            let at = (next() % b.len() as u64) as usize;
            b[at] = next() as u8;
        }
        let _ = import("fuzz.glb", &b, &Assets::new(), &Limits::default());
    }
}
