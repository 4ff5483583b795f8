//! glTF import across the crate boundary: files made with the test GLB writer, broken files
//! (each a clear error, never a panic), Khronos sample models and the S4 mesh, for geometry and
//! for materials, textures, samplers and images.
//!
//! Takes fixtures from `fixtures/gltf/` and `fixtures/bench/s4_mesh.glb` (written by
//! `gen_fixtures`) and gives pass/fail; nothing is rendered here.

use glam::{Mat4, Vec2, Vec3, Vec4};
use serde_json::{Value, json};
use tessel_core::color::srgb_u8_to_linear;
use tessel_core::decode::gltf::{
    AlphaMode, GltfModel, GltfPrimitive, IMAGE_BUDGET_FACTOR, import, import_model,
};
use tessel_core::error::DecodeErrorKind;
use tessel_core::texture::{Filter, Wrap};
use tessel_core::{Assets, Error, Limits};
use tessel_tests::glb::{base64, embed_buffer, mesh_document, pack_glb, push_view, s4_mesh_glb, write_glb};

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures");

const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
const COLORS: [[f32; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.25]];

fn fixture(path: &str) -> Vec<u8> {
    let full = format!("{FIXTURES}/{path}");
    std::fs::read(&full).unwrap_or_else(|e| {
        panic!("{full}: {e} (generated fixtures: cargo run --release -p tessel-tests --bin gen_fixtures)")
    })
}

fn import_bytes(name: &str, bytes: &[u8]) -> Result<Vec<GltfPrimitive>, Error> {
    import(name, bytes, &Assets::new(), &Limits::default())
}

/// The triangle as (JSON document, BIN buffer), with colours.
fn triangle_document() -> (Value, Vec<u8>) {
    mesh_document(&TRIANGLE, Some(&COLORS), None, None, &[0, 1, 2], false)
}

fn glb_of(doc: &Value, bin: &[u8]) -> Vec<u8> {
    pack_glb(&serde_json::to_vec(doc).unwrap(), Some(bin))
}

/// Asserts a Decode error of `kind` whose message contains `needle`.
#[track_caller]
fn assert_decode_error(result: Result<Vec<GltfPrimitive>, Error>, kind: DecodeErrorKind, needle: &str) {
    match result {
        Err(Error::Decode { kind: k, message, .. }) => {
            assert_eq!(k, kind, "{message}");
            assert!(message.contains(needle), "{message:?} does not mention {needle:?}");
        }
        other => panic!("expected a {kind:?} decode error mentioning {needle:?}, got {other:?}"),
    }
}

#[test]
fn writer_triangle_imports_with_positions_colors_and_transform() {
    let glb = write_glb(&TRIANGLE, Some(&COLORS), None, None, &[0, 1, 2], true);
    let prims = import_bytes("tri.glb", &glb).unwrap();
    assert_eq!(prims.len(), 1);
    let p = &prims[0];
    assert_eq!(p.mesh.positions, TRIANGLE.map(Vec3::from_array));
    assert_eq!(p.mesh.colors, COLORS.map(|c| Vec3::from_array(c).extend(1.0)));
    assert_eq!(p.mesh.indices, [0, 1, 2]);
    // No NORMAL: smooth normals are generated; this triangle is CCW seen from +z.
    assert!(p.mesh.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
    assert_eq!(p.transform, Mat4::IDENTITY);
    assert!(p.material.unlit);
    assert_eq!(p.material.base_color, Vec4::ONE);
    assert!(!p.material.double_sided);

    // A node transform reaches the primitive.
    let (mut doc, bin) = triangle_document();
    doc["nodes"][0]["translation"] = json!([1.0, 2.0, 3.0]);
    doc["nodes"][0]["scale"] = json!([2.0, 2.0, 2.0]);
    let prims = import_bytes("moved.glb", &glb_of(&doc, &bin)).unwrap();
    let world = prims[0].transform;
    assert_eq!(world.transform_point3(Vec3::X), Vec3::new(3.0, 2.0, 3.0));
    assert!(!prims[0].material.unlit);
}

#[test]
fn writer_attributes_round_trip() {
    let normals = [[0.0, 0.0, 1.0]; 3];
    let uvs = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let glb = write_glb(&TRIANGLE, None, Some(&normals), Some(&uvs), &[0, 1, 2], false);
    let m = &import_bytes("tri.glb", &glb).unwrap()[0].mesh;
    assert_eq!(m.normals, [Vec3::Z; 3]);
    assert_eq!(m.uvs.len(), 3);
    assert_eq!(m.uvs[1].x, 1.0);
    assert!(m.colors.is_empty() && m.tangents.is_empty());
}

#[test]
fn gltf_json_with_data_uri_buffer() {
    let (mut doc, bin) = triangle_document();
    embed_buffer(&mut doc, &bin);
    let prims = import_bytes("tri.gltf", &serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
    assert_eq!(prims[0].mesh.positions[2], Vec3::Y);
    assert_eq!(prims[0].mesh.colors[1], Vec4::new(0.0, 0.5, 0.0, 1.0));
}

#[test]
fn gltf_json_with_external_buffer_from_assets() {
    let (mut doc, bin) = triangle_document();
    doc["buffers"][0]["uri"] = json!("tri%20angle.bin");
    let mut assets = Assets::new();
    assets.insert("tri angle.bin", bin.clone());
    let bytes = serde_json::to_vec(&doc).unwrap();
    let prims = import("tri.gltf", &bytes, &assets, &Limits::default()).unwrap();
    assert_eq!(prims[0].mesh.positions[1], Vec3::X);

    // Not uploaded: MissingAsset, pointing at the glTF field.
    match import("tri.gltf", &bytes, &Assets::new(), &Limits::default()) {
        Err(Error::MissingAsset { name, pointer }) => {
            assert_eq!(name, "tri angle.bin");
            assert_eq!(pointer, "/buffers/0/uri");
        }
        other => panic!("expected MissingAsset, got {other:?}"),
    }
}

#[test]
fn forbidden_buffer_uris_are_clear_errors() {
    // Uploads with these exact names exist, to show the refusal is not a failed look-up.
    let mut assets = Assets::new();
    let (_, bin) = triangle_document();
    for name in ["../secret.bin", "/etc/passwd", "file:///etc/passwd", "http://x/y.bin"] {
        assets.insert(name, bin.clone());
    }
    for (uri, needle) in [
        ("%FF", "UTF-8"),
        ("../secret.bin", "'..'"),
        ("file:///etc/passwd", "only data: URIs"),
        ("/etc/passwd", "absolute"),
        ("http://x/y.bin", "only data: URIs"),
        ("..\\secret.bin", "backslash"),
        ("%2E%2E/secret.bin", "'..'"),
    ] {
        let (mut doc, _) = triangle_document();
        doc["buffers"][0]["uri"] = json!(uri);
        let bytes = serde_json::to_vec(&doc).unwrap();
        let result = import("bad.gltf", &bytes, &assets, &Limits::default());
        if let Err(Error::Decode { message, .. }) = &result {
            assert!(message.contains(&format!("{uri:?}")), "message names the uri: {message}");
        }
        assert_decode_error(result, DecodeErrorKind::Malformed, needle);
    }
}

#[test]
fn broken_ranges_are_clear_errors() {
    // A buffer view past the end of its buffer.
    let (mut doc, bin) = triangle_document();
    doc["bufferViews"][0]["byteLength"] = json!(400);
    assert_decode_error(
        import_bytes("bad.glb", &glb_of(&doc, &bin)),
        DecodeErrorKind::Malformed,
        "bufferView 0 (bytes 0..400) runs past the end of buffer 0",
    );
    // An accessor count past its view.
    let (mut doc, bin) = triangle_document();
    doc["accessors"][0]["count"] = json!(4);
    doc["accessors"][1]["count"] = json!(4);
    assert_decode_error(
        import_bytes("bad.glb", &glb_of(&doc, &bin)),
        DecodeErrorKind::Malformed,
        "POSITION accessor 0 (4 elements of 12 bytes",
    );
    // A declared buffer longer than the BIN chunk.
    let (mut doc, bin) = triangle_document();
    doc["buffers"][0]["byteLength"] = json!(10_000);
    assert_decode_error(
        import_bytes("bad.glb", &glb_of(&doc, &bin)),
        DecodeErrorKind::Malformed,
        "byteLength 10000",
    );
    // An index past the vertices.
    let glb = write_glb(&TRIANGLE, None, None, None, &[0, 1, 3], false);
    assert_decode_error(
        import_bytes("bad.glb", &glb),
        DecodeErrorKind::Malformed,
        "index 3 (element 2) is out of range for 3 vertices",
    );
}

#[test]
fn two_to_the_31_indices_fail_before_allocating() {
    let (mut doc, bin) = triangle_document();
    // The index accessor (the last) claims 2^31 u32 indices on a 12-byte view.
    let last = doc["accessors"].as_array().unwrap().len() - 1;
    doc["accessors"][last]["count"] = json!(2_147_483_648u64);
    let glb = glb_of(&doc, &bin);
    match import_bytes("huge.glb", &glb) {
        Err(Error::Limit { what, actual, limit, .. }) => {
            assert_eq!(what, "triangles in glTF");
            assert_eq!(actual, 2_147_483_648 / 3);
            assert_eq!(limit, Limits::default().max_triangles);
        }
        other => panic!("expected a triangle Limit error, got {other:?}"),
    }
    // Even with the limit lifted, the range check refuses it (no 8 GiB allocation).
    let limits = Limits { max_triangles: u64::MAX, ..Limits::default() };
    assert_decode_error(
        import("huge.glb", &glb, &Assets::new(), &limits),
        DecodeErrorKind::Malformed,
        "2147483648 elements",
    );
}

#[test]
fn truncated_and_foreign_files() {
    let glb = write_glb(&TRIANGLE, Some(&COLORS), None, None, &[0, 1, 2], false);
    for cut in [0, 3, 8, 12, 16, 24, glb.len() / 2, glb.len() - 4] {
        let result = import_bytes("cut.glb", &glb[..cut]);
        let kind = if cut < 4 { DecodeErrorKind::UnsupportedFormat } else { DecodeErrorKind::Malformed };
        match result {
            Err(Error::Decode { kind: k, .. }) => assert_eq!(k, kind, "cut at {cut}"),
            other => panic!("cut at {cut}: {other:?}"),
        }
    }
    assert_decode_error(
        import_bytes("cut.glb", &glb[..glb.len() - 4]),
        DecodeErrorKind::Malformed,
        "truncated GLB",
    );
    for junk in [&b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR"[..], b"solid ascii stl", b"\0\0\0\0", b"[1, 2, 3]"] {
        assert_decode_error(import_bytes("junk", junk), DecodeErrorKind::UnsupportedFormat, "not glTF");
    }
    // JSON, but not glTF.
    assert_decode_error(
        import_bytes("x.gltf", br#"{"hello": "world"}"#),
        DecodeErrorKind::Malformed,
        "asset",
    );
}

/// Import every mutation of a byte of a real GLB: errors are fine, panics are not.
#[test]
fn single_byte_corruptions_never_panic() {
    let glb = write_glb(&TRIANGLE, Some(&COLORS), None, None, &[0, 1, 2], false);
    for at in 0..glb.len() {
        for value in [0x00, 0x01, 0x7F, 0xFF, glb[at] ^ 0x20] {
            let mut b = glb.clone();
            b[at] = value;
            let _ = import_bytes("mutant.glb", &b);
        }
    }
}

#[test]
fn khronos_box() {
    let prims = import_bytes("Box.gltf", &fixture("gltf/Box.gltf")).unwrap();
    assert_eq!(prims.len(), 1);
    let p = &prims[0];
    assert_eq!(p.mesh.triangle_count(), 12);
    assert_eq!(p.mesh.positions.len(), 24);
    assert!(p.mesh.positions.iter().all(|v| v.abs() == Vec3::splat(0.5)));
    assert_eq!(p.material.base_color, Vec4::new(0.8, 0.0, 0.0, 1.0));
    // The root node's matrix turns +y into −z (a Z-up to Y-up fix): y ↦ −z, z ↦ y.
    let up = p.transform.transform_vector3(Vec3::Y);
    assert!((up - Vec3::NEG_Z).length() < 1e-6, "{up}");
    // Given normals, one per face direction, agree with the CCW winding.
    for t in p.mesh.indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|i| p.mesh.positions[t[i] as usize]);
        assert!((b - a).cross(c - a).dot(p.mesh.normals[t[0] as usize]) > 0.0);
    }
}

#[test]
fn khronos_box_vertex_colors() {
    let prims = import_bytes("BoxVertexColors.gltf", &fixture("gltf/BoxVertexColors.gltf")).unwrap();
    let m = &prims[0].mesh;
    assert_eq!(m.triangle_count(), 12);
    // Its README: each vertex's RGB is its position in the unit cube.
    assert_eq!(m.colors.len(), 24);
    for (c, p) in m.colors.iter().zip(&m.positions) {
        assert_eq!(*c, p.extend(1.0));
    }
    assert_eq!(prims[0].material, Default::default());
}

#[test]
fn khronos_duck() {
    let prims = import_bytes("Duck.glb", &fixture("gltf/Duck.glb")).unwrap();
    assert_eq!(prims.len(), 1);
    let p = &prims[0];
    assert_eq!(p.mesh.triangle_count(), 4212);
    assert_eq!(p.mesh.positions.len(), 2399);
    assert_eq!(p.mesh.uvs.len(), 2399);
    assert_eq!(p.material.name.as_deref(), Some("blinn3-fx"));
    let model = import_model_bytes("Duck.glb", &fixture("gltf/Duck.glb")).unwrap();
    assert_eq!(model.primitives[0].material.base_color_texture.map(|t| t.image), Some(0));
    assert_eq!((model.images.len(), model.images[0].width, model.images[0].height), (1, 512, 512));
    // The root scales by 0.01: the duck is about 1.6 units tall in the world.
    let top = p.mesh.positions.iter().map(|v| p.transform.transform_point3(*v).y).fold(f32::MIN, f32::max);
    assert!((top - 1.6397).abs() < 1e-3, "{top}");
}

#[test]
fn s4_mesh_fixture_is_current_and_imports() {
    let bytes = fixture("bench/s4_mesh.glb");
    assert!(bytes == s4_mesh_glb(), "fixtures/bench/s4_mesh.glb is stale: rerun gen_fixtures");
    let prims = import_bytes("s4_mesh.glb", &bytes).unwrap();
    assert_eq!(prims.len(), 1);
    let p = &prims[0];
    assert_eq!(p.mesh.triangle_count(), 1_000_000);
    assert_eq!(p.mesh.positions.len(), 1001 * 501);
    assert_eq!(p.mesh.colors.len(), 1001 * 501);
    assert_eq!(p.mesh.normals.len(), 1001 * 501);
    assert!(p.material.unlit);
    assert_eq!(p.transform, Mat4::IDENTITY);

    // Spot checks against SCENES.md S4, computed here independently in f64.
    let l = glam::DVec3::new(-0.4, 1.0, 0.3).normalize();
    for (i, k) in [(0usize, 0usize), (1000, 500), (123, 456), (500, 250), (999, 1)] {
        let v = 1001 * k + i;
        let x = -8.0 + 16.0 * i as f64 / 1000.0;
        let z = -6.0 + 12.0 * k as f64 / 500.0;
        let y = 0.35 * (1.7 * x).sin() * (2.3 * z).cos();
        let n = glam::DVec3::new(
            -0.35 * 1.7 * (1.7 * x).cos() * (2.3 * z).cos(),
            1.0,
            0.35 * 2.3 * (1.7 * x).sin() * (2.3 * z).sin(),
        )
        .normalize();
        let shade = 0.15 + 0.85 * n.dot(l).max(0.0);
        let expect_color = glam::DVec3::new(0.85, 0.70, 0.45) * shade;
        assert!((p.mesh.positions[v].as_dvec3() - glam::DVec3::new(x, y, z)).length() < 1e-6);
        assert!((p.mesh.normals[v].as_dvec3() - n).length() < 1e-6);
        assert!((p.mesh.colors[v].truncate().as_dvec3() - expect_color).length() < 1e-6);
        assert_eq!(p.mesh.colors[v].w, 1.0);
    }
    // Quad (i, k) = (0, 0): triangles (a, c, b), (b, c, d).
    assert_eq!(&p.mesh.indices[..6], &[0, 1001, 1, 1, 1001, 1002]);
    // CCW seen from +y.
    let [a, c, b] = [0, 1001, 1].map(|i| p.mesh.positions[i]);
    assert!((c - a).cross(b - a).y > 0.0);
}

// ---------------------------------------------------------------- materials, textures, images

const UVS: [[f32; 2]; 3] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];

fn import_model_bytes(name: &str, bytes: &[u8]) -> Result<GltfModel, Error> {
    import_model(name, bytes, &Assets::new(), &Limits::default())
}

/// The (name, kind, message) of a Decode error, failing otherwise.
#[track_caller]
fn decode_error<T: std::fmt::Debug>(result: Result<T, Error>) -> (String, DecodeErrorKind, String) {
    match result {
        Err(Error::Decode { name, kind, message }) => (name, kind, message),
        other => panic!("expected a decode error, got {other:?}"),
    }
}

/// An RGBA8 PNG of `width × height` texels, texel (x, y) from `texel`.
fn png(width: u32, height: u32, texel: impl Fn(u32, u32) -> [u8; 4]) -> Vec<u8> {
    let img = image::RgbaImage::from_fn(width, height, |x, y| image::Rgba(texel(x, y)));
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png).unwrap();
    out
}

/// A 2×2 checker: opaque red where x + y is even, half-transparent blue elsewhere.
fn checker() -> Vec<u8> {
    png(2, 2, |x, y| if (x + y) % 2 == 0 { [255, 0, 0, 255] } else { [0, 0, 255, 128] })
}

/// The 8-bit RGBA texels of an encoded image, decoded independently of Tessel.
fn rgba8(bytes: &[u8]) -> image::RgbaImage {
    image::load_from_memory(bytes).unwrap().to_rgba8()
}

/// CRC-32 (ISO-HDLC, as PNG uses).
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

/// A PNG with a well-formed signature and IHDR (8-bit RGBA, `width × height`), then an IDAT
/// holding an empty zlib stream if `idat` (far too few pixels for any size), then IEND.
fn png_header(width: u32, height: u32, idat: bool) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8; 4], data: &[u8]| {
        let mut body = kind.to_vec();
        body.extend(data);
        out.extend(u32::try_from(data.len()).unwrap().to_be_bytes());
        out.extend(&body);
        out.extend(crc32(&body).to_be_bytes());
    };
    let mut ihdr = width.to_be_bytes().to_vec();
    ihdr.extend(height.to_be_bytes());
    ihdr.extend([8, 6, 0, 0, 0]);
    chunk(b"IHDR", &ihdr);
    if idat {
        chunk(b"IDAT", &[0x78, 0x9C, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01]);
    }
    chunk(b"IEND", &[]);
    out
}

/// Standard base64 (RFC 4648 §4, padding optional), the inverse of `glb::base64`.
fn unbase64(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("not base64: {c:#x}"),
    };
    let digits: Vec<u8> = text.bytes().filter(|&c| c != b'=').map(value).collect();
    let mut out = Vec::with_capacity(digits.len() * 3 / 4);
    for group in digits.chunks(4) {
        let n = group.iter().enumerate().fold(0u32, |n, (i, &d)| n | (u32::from(d) << (18 - 6 * i)));
        for i in 0..group.len() - 1 {
            out.push((n >> (16 - 8 * i)) as u8);
        }
    }
    out
}

/// The writer's triangle with TEXCOORD_0, its material 0 textured: `baseColorTexture` 0 →
/// texture 0 (no sampler) → image 0 "checker", the bytes `image` in a bufferView of the BIN.
fn textured_document(image: &[u8]) -> (Value, Vec<u8>) {
    let (mut doc, mut bin) = mesh_document(&TRIANGLE, None, None, Some(&UVS), &[0, 1, 2], false);
    let view = push_view(&mut doc, &mut bin, image);
    doc["images"] = json!([{"bufferView": view, "mimeType": "image/png", "name": "checker"}]);
    doc["textures"] = json!([{"source": 0}]);
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": 0});
    (doc, bin)
}

/// A self-contained `.gltf` (buffer and images as base64 data URIs) repacked as a GLB: the
/// buffer becomes the BIN chunk and each image a bufferView with its mimeType.
fn embedded_to_glb(gltf: &[u8]) -> Vec<u8> {
    let mut doc: Value = serde_json::from_slice(gltf).unwrap();
    assert_eq!(doc["buffers"].as_array().unwrap().len(), 1, "one buffer");
    let payload = |uri: &Value| {
        let (meta, data) = uri.as_str().unwrap().split_once(',').unwrap();
        let media_type = meta.trim_start_matches("data:").trim_end_matches(";base64").to_string();
        (media_type, unbase64(data))
    };
    let (_, mut bin) = payload(&doc["buffers"][0]["uri"]);
    doc["buffers"][0].as_object_mut().unwrap().remove("uri");
    for i in 0..doc["images"].as_array().map_or(0, Vec::len) {
        let (media_type, bytes) = payload(&doc["images"][i]["uri"]);
        let view = push_view(&mut doc, &mut bin, &bytes);
        doc["images"][i] = json!({"bufferView": view, "mimeType": media_type});
    }
    pack_glb(&serde_json::to_vec(&doc).unwrap(), Some(&bin))
}

/// The encoded bytes of image `image` of a GLB whose images are in bufferViews, read here
/// without Tessel.
fn glb_image(glb: &[u8], image: usize) -> Vec<u8> {
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let doc: Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin = &glb[28 + json_len..];
    let view = &doc["bufferViews"][doc["images"][image]["bufferView"].as_u64().unwrap() as usize];
    let offset = view["byteOffset"].as_u64().unwrap_or(0) as usize;
    bin[offset..offset + view["byteLength"].as_u64().unwrap() as usize].to_vec()
}

/// Texel (x, y) of the 8-bit image `png` as Tessel should decode it: RGB sRGB-decoded for
/// colour or `v / 255` for data, alpha `v / 255`.
fn expected_texel(png: &image::RgbaImage, x: u32, y: u32, color: bool) -> [f32; 4] {
    let p = png.get_pixel(x, y).0;
    let c = |v: u8| if color { srgb_u8_to_linear(v) } else { f32::from(v) / 255.0 };
    [c(p[0]), c(p[1]), c(p[2]), f32::from(p[3]) / 255.0]
}

#[test]
fn unbase64_inverts_base64() {
    let bytes: Vec<u8> = (0..=255u8).chain([0, 1]).collect();
    for n in [0, 1, 2, 3, 4, 5, bytes.len()] {
        assert_eq!(unbase64(&base64(&bytes[..n])), &bytes[..n]);
    }
}

#[test]
fn khronos_box_textured() {
    let bytes = fixture("gltf/BoxTextured.glb");
    let model = import_model_bytes("BoxTextured.glb", &bytes).unwrap();
    assert_eq!(model.primitives.len(), 1);
    let p = &model.primitives[0];
    assert_eq!(p.mesh.triangle_count(), 12);
    assert_eq!(p.mesh.uvs.len(), 24);
    // TEXCOORD_0's declared bounds: u in 0..6 (six faces side by side), v in 0..1.
    assert!(p.mesh.uvs.iter().all(|uv| (0.0..=6.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y)));
    assert!(p.mesh.uvs.contains(&Vec2::new(6.0, 0.0)));
    assert_eq!(p.material.name.as_deref(), Some("Texture"));
    assert_eq!(p.material.base_color, Vec4::ONE);
    assert_eq!(p.material.alpha_mode, AlphaMode::Opaque);
    assert_eq!(p.material.normal_texture, None);
    // Sampler 0: magFilter LINEAR, minFilter NEAREST_MIPMAP_LINEAR, REPEAT both ways.
    let t = p.material.base_color_texture.expect("a base colour texture");
    assert_eq!((t.image, t.tex_coord, t.scale), (0, 0, 1.0));
    assert_eq!((t.filter, t.wrap_s, t.wrap_t), (Filter::Trilinear, Wrap::Repeat, Wrap::Repeat));

    assert_eq!(model.images.len(), 1);
    let texture = &model.images[0];
    assert_eq!((texture.width, texture.height, texture.levels.len()), (256, 256, 1));
    // Texel for texel the embedded CesiumLogoFlat.png, sRGB-decoded, row 0 = the top row.
    let png = rgba8(&glb_image(&bytes, 0));
    let level = texture.base().unwrap();
    for (x, y, texel) in png.enumerate_pixels() {
        let got = level.texel(x, y);
        assert_eq!(got, expected_texel(&png, x, y, true), "texel ({x}, {y}) = {texel:?}");
    }
    // And it is the logo: a grey corner, blue sky at the top, green hills at the bottom.
    let [r, g, b, a] = level.texel(2, 2);
    assert!((r - g).abs() < 0.01 && (g - b).abs() < 0.01 && r > 0.3 && a == 1.0, "{r} {g} {b}");
    let [r, g, b, _] = level.texel(128, 40);
    assert!(b > 0.5 && b > 2.0 * r && b > g, "sky {r} {g} {b}");
    let [r, g, b, _] = level.texel(128, 220);
    assert!(g > 1.5 * r && g > 2.0 * b, "hills {r} {g} {b}");
}

#[test]
fn khronos_texture_coordinate_test() {
    let bytes = fixture("gltf/TextureCoordinateTest.gltf");
    let model = import_model_bytes("TextureCoordinateTest.gltf", &bytes).unwrap();
    assert_eq!(model.primitives.len(), 5);
    assert_eq!(model.images.len(), 1, "four materials share one image: decoded once");
    assert_eq!((model.images[0].width, model.images[0].height), (512, 512));
    let by_name =
        |name: &str| model.primitives.iter().find(|p| p.material.name.as_deref() == Some(name)).unwrap();
    let back = by_name("BackPlaneMaterial");
    assert_eq!(back.material.base_color_texture, None);
    assert!(back.mesh.uvs.is_empty());
    for name in ["TopLeftMaterial", "TopRightMaterial", "BottomLeftMaterial", "BottomRightMaterial"] {
        let p = by_name(name);
        assert_eq!(p.material.base_color_texture.map(|t| t.image), Some(0), "{name}");
        assert!(p.material.double_sided);
        assert_eq!(p.mesh.uvs.len(), 4);
    }
    // Its README: the top-left quad (+x is left, +y is up) shows the top-left of the image,
    // texture coordinates 0 to about 0.4.
    let top_left = by_name("TopLeftMaterial");
    assert!(top_left.mesh.positions.iter().all(|p| p.x > 0.1 && p.y > 0.1));
    assert!(top_left.mesh.uvs.iter().all(|uv| (0.0..=0.4).contains(&uv.x) && (0.0..=0.4).contains(&uv.y)));
    let bottom_right = by_name("BottomRightMaterial");
    assert!(bottom_right.mesh.uvs.iter().all(|uv| uv.x >= 0.6 && uv.y >= 0.59));

    // Repacked as a GLB (buffer → BIN chunk, image → bufferView + mimeType): the same model.
    let glb = embedded_to_glb(&bytes);
    assert_eq!(import_model_bytes("TextureCoordinateTest.glb", &glb).unwrap(), model);
}

#[test]
fn khronos_texture_settings_test() {
    let bytes = fixture("gltf/TextureSettingsTest.glb");
    let model = import_model_bytes("TextureSettingsTest.glb", &bytes).unwrap();
    assert_eq!(model.primitives.len(), 10);
    assert_eq!(model.images.len(), 3, "nine textures over three images: each decoded once");
    let material = |name: &str| {
        &model.primitives.iter().find(|p| p.material.name.as_deref() == Some(name)).unwrap().material
    };
    use Wrap::{Clamp, Mirror, Repeat};
    // (material, its texture's glTF image, wrapS, wrapT), from the file's samplers.
    let mut images = std::collections::HashMap::new();
    for (name, source, wrap_s, wrap_t) in [
        ("TextureMirrorMaterialT", 0, Repeat, Mirror),
        ("TextureMirrorMaterialS", 1, Mirror, Repeat),
        ("TextureRepeatMaterialT", 0, Clamp, Repeat),
        ("TextureClampMaterialT", 0, Repeat, Clamp),
        ("TextureRepeatMaterialS", 1, Repeat, Clamp),
        ("TextureClampMaterialS", 1, Clamp, Repeat),
        ("DoubleSidedMaterial", 1, Repeat, Repeat),
        ("SingleSidedMaterial", 1, Repeat, Repeat),
        ("LabelMaterial", 2, Repeat, Repeat),
    ] {
        let t = material(name).base_color_texture.unwrap();
        assert_eq!((t.wrap_s, t.wrap_t, t.filter), (wrap_s, wrap_t, Filter::Trilinear), "{name}");
        // Every use of one glTF image is the same decoded image.
        assert_eq!(*images.entry(source).or_insert(t.image), t.image, "{name}");
    }
    let mut decoded: Vec<usize> = images.values().copied().collect();
    decoded.sort_unstable();
    assert_eq!(decoded, [0, 1, 2], "three glTF images, three decoded images");
    // The label image (glTF image 2) is the 256 × 256 one.
    let size = |source: usize| (model.images[images[&source]].width, model.images[images[&source]].height);
    assert_eq!([size(0), size(1), size(2)], [(512, 512), (512, 512), (256, 256)]);
    assert_eq!(material("BackgroundMaterial").base_color_texture, None);
    assert!(material("DoubleSidedMaterial").double_sided);
    assert!(!material("SingleSidedMaterial").double_sided);
}

#[test]
fn khronos_normal_tangent_test() {
    let bytes = fixture("gltf/NormalTangentTest.glb");
    let model = import_model_bytes("NormalTangentTest.glb", &bytes).unwrap();
    assert_eq!(model.primitives.len(), 1);
    let p = &model.primitives[0];
    assert!(p.mesh.tangents.is_empty(), "the model leaves tangents to the renderer");
    assert_eq!(p.mesh.uvs.len(), p.mesh.positions.len());
    let m = &p.material;
    assert!(m.double_sided);
    let (base, normal) = (m.base_color_texture.unwrap(), m.normal_texture.unwrap());
    assert_eq!((base.image, normal.image, normal.scale), (0, 1, 1.0));
    // Image 1 (occlusion, roughness, metallic) is not imported, so it is not decoded.
    assert_eq!(model.images.len(), 2);
    let (base_png, normal_png) = (rgba8(&glb_image(&bytes, 0)), rgba8(&glb_image(&bytes, 2)));
    for (x, y) in [(0, 0), (1024, 8), (415, 200), (2047, 2047), (1700, 1300)] {
        assert_eq!(model.images[0].base().unwrap().texel(x, y), expected_texel(&base_png, x, y, true));
        assert_eq!(model.images[1].base().unwrap().texel(x, y), expected_texel(&normal_png, x, y, false));
    }
    // The normal map is data: a flat texel is the unit +z normal, (0.5, 0.5, 1) in 0..1.
    let [r, g, b, _] = model.images[1].base().unwrap().texel(1024, 8);
    assert!((r - 0.5).abs() < 0.03 && (g - 0.5).abs() < 0.03 && b > 0.97, "{r} {g} {b}");
}

#[test]
fn one_image_for_two_materials_is_decoded_once_per_usage() {
    let (mut doc, bin) = textured_document(&checker());
    // A second primitive with material 1, whose texture 1 reuses image 0 with a sampler.
    let mut second = doc["meshes"][0]["primitives"][0].clone();
    second["material"] = json!(1);
    doc["meshes"][0]["primitives"].as_array_mut().unwrap().push(second);
    doc["materials"].as_array_mut().unwrap().push(json!({
        "pbrMetallicRoughness": {"baseColorTexture": {"index": 1}},
        "alphaMode": "MASK", "alphaCutoff": 0.3
    }));
    doc["textures"] = json!([{"source": 0}, {"source": 0, "sampler": 0}]);
    doc["samplers"] = json!([{"minFilter": 9729, "wrapS": 33071}]);
    let model = import_model_bytes("two.glb", &glb_of(&doc, &bin)).unwrap();
    assert_eq!(model.images.len(), 1);
    let [a, b] = [0, 1].map(|i| model.primitives[i].material.base_color_texture.unwrap());
    assert_eq!((a.image, a.filter, a.wrap_s, a.wrap_t), (0, Filter::Trilinear, Wrap::Repeat, Wrap::Repeat));
    assert_eq!((b.image, b.filter, b.wrap_s, b.wrap_t), (0, Filter::Bilinear, Wrap::Clamp, Wrap::Repeat));
    assert_eq!(model.primitives[0].material.alpha_mode, AlphaMode::Opaque);
    assert_eq!(model.primitives[1].material.alpha_mode, AlphaMode::Mask(0.3));
    let level = model.images[0].base().unwrap();
    assert_eq!(level.texel(0, 0), [1.0, 0.0, 0.0, 1.0]);
    assert_eq!(level.texel(1, 0), [0.0, 0.0, 1.0, 128.0 / 255.0]);

    // The same image as material 1's normal map too: a second, linear decoding.
    doc["materials"][1]["normalTexture"] = json!({"index": 0, "scale": 2.0});
    let model = import_model_bytes("two.glb", &glb_of(&doc, &bin)).unwrap();
    assert_eq!(model.images.len(), 2);
    let normal = model.primitives[1].material.normal_texture.unwrap();
    assert_eq!((normal.image, normal.scale), (1, 2.0));
    assert_eq!(model.images[1].base().unwrap().texel(1, 1), [1.0, 0.0, 0.0, 1.0]);
    // Only the primitives: the same import.
    assert_eq!(import_bytes("two.glb", &glb_of(&doc, &bin)).unwrap(), model.primitives);
}

#[test]
fn every_sampler_enum_maps_across_the_boundary() {
    use Filter::{Bilinear, Nearest, Trilinear};
    let filters = [
        (json!({"magFilter": 9728, "minFilter": 9728}), Nearest),
        (json!({"minFilter": 9728}), Nearest),
        (json!({"magFilter": 9729, "minFilter": 9728}), Bilinear),
        (json!({"magFilter": 9728, "minFilter": 9729}), Bilinear),
        (json!({"minFilter": 9984}), Trilinear),
        (json!({"minFilter": 9985}), Trilinear),
        (json!({"minFilter": 9986}), Trilinear),
        (json!({"minFilter": 9987}), Trilinear),
        (json!({"magFilter": 9728}), Trilinear),
        (json!({}), Trilinear),
    ];
    let wraps = [
        (Some(33071), Wrap::Clamp),
        (Some(33648), Wrap::Mirror),
        (Some(10497), Wrap::Repeat),
        (None, Wrap::Repeat),
    ];
    let (mut doc, bin) = textured_document(&checker());
    let primitive = doc["meshes"][0]["primitives"][0].clone();
    let (mut primitives, mut materials, mut textures, mut samplers) = (vec![], vec![], vec![], vec![]);
    let mut expected = vec![];
    for (i, (sampler, filter)) in filters.into_iter().enumerate() {
        let ((s, wrap_s), (t, wrap_t)) = (wraps[i % 4], wraps[(i + 1) % 4]);
        let mut sampler = sampler;
        if let Some(s) = s {
            sampler["wrapS"] = json!(s);
        }
        if let Some(t) = t {
            sampler["wrapT"] = json!(t);
        }
        samplers.push(sampler);
        textures.push(json!({"source": 0, "sampler": i}));
        materials.push(json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": i}}}));
        let mut p = primitive.clone();
        p["material"] = json!(i);
        primitives.push(p);
        expected.push((filter, wrap_s, wrap_t));
    }
    doc["meshes"][0]["primitives"] = json!(primitives);
    doc["materials"] = json!(materials);
    doc["textures"] = json!(textures);
    doc["samplers"] = json!(samplers);
    let model = import_model_bytes("samplers.glb", &glb_of(&doc, &bin)).unwrap();
    let got: Vec<_> = model
        .primitives
        .iter()
        .map(|p| p.material.base_color_texture.map(|t| (t.filter, t.wrap_s, t.wrap_t)).unwrap())
        .collect();
    assert_eq!(got, expected);
    assert_eq!(model.images.len(), 1);
}

#[test]
fn forbidden_image_uris_are_clear_errors() {
    // Uploads with these exact names exist, to show the refusal is not a failed look-up.
    let mut assets = Assets::new();
    for name in ["../secret.png", "/etc/passwd", "file:///etc/passwd", "secret.png"] {
        assets.insert(name, checker());
    }
    for (uri, needle) in [
        ("%FF", "UTF-8"),
        ("../secret.png", "'..'"),
        ("file:///etc/passwd", "only data: URIs"),
        ("/etc/passwd", "absolute"),
        ("..\\secret.png", "backslash"),
        ("%2e%2e/secret.png", "'..'"),
        ("data:text/plain;base64,AAAA", "image/png"),
    ] {
        let (mut doc, bin) = textured_document(&checker());
        doc["images"][0] = json!({"uri": uri});
        let result = import_model("bad.glb", &glb_of(&doc, &bin), &assets, &Limits::default());
        let (name, kind, message) = decode_error(result);
        assert_eq!((name.as_str(), kind), ("bad.glb", DecodeErrorKind::Malformed), "{message}");
        assert!(message.starts_with(&format!("image 0 uri {uri:?}: ")), "{message}");
        assert!(message.contains(needle), "{message:?} does not mention {needle:?}");
    }
}

#[test]
fn image_uploads_are_looked_up_by_their_decoded_name() {
    let (mut doc, bin) = textured_document(&checker());
    doc["images"][0] = json!({"uri": "maps/check%20er.png"});
    let glb = glb_of(&doc, &bin);
    match import_model("m.glb", &glb, &Assets::new(), &Limits::default()) {
        Err(Error::MissingAsset { name, pointer }) => {
            assert_eq!((name.as_str(), pointer.as_str()), ("maps/check er.png", "/images/0/uri"));
        }
        other => panic!("expected MissingAsset, got {other:?}"),
    }
    let mut assets = Assets::new();
    assets.insert("maps/check er.png", checker());
    let model = import_model("m.glb", &glb, &assets, &Limits::default()).unwrap();
    assert_eq!((model.images[0].width, model.images[0].height), (2, 2));
}

#[test]
fn broken_image_references_name_their_pointer() {
    for (edit, needle) in [
        (
            json!({"/materials/0/pbrMetallicRoughness/baseColorTexture/index": 5}),
            "/materials/0/pbrMetallicRoughness/baseColorTexture/index: texture 5 does not exist (there are 1)",
        ),
        (json!({"/textures/0/sampler": 3}), "/textures/0/sampler: sampler 3 does not exist (there are 0)"),
        (json!({"/textures/0/source": 4}), "/textures/0/source: image 4 does not exist (there are 1)"),
        (json!({"/images/0/bufferView": 40}), "/images/0/bufferView: bufferView 40 does not exist"),
    ] {
        let (mut doc, bin) = textured_document(&checker());
        for (pointer, value) in edit.as_object().unwrap() {
            let (parent, key) = pointer.rsplit_once('/').unwrap();
            doc.pointer_mut(parent).unwrap()[key] = value.clone();
        }
        assert_decode_error(import_bytes("bad.glb", &glb_of(&doc, &bin)), DecodeErrorKind::Malformed, needle);
    }
}

#[test]
fn image_buffer_view_past_its_buffer() {
    let (mut doc, bin) = textured_document(&checker());
    let view = doc["images"][0]["bufferView"].as_u64().unwrap() as usize;
    let offset = doc["bufferViews"][view]["byteOffset"].as_u64().unwrap();
    doc["bufferViews"][view]["byteLength"] = json!(1_000_000);
    assert_decode_error(
        import_bytes("bad.glb", &glb_of(&doc, &bin)),
        DecodeErrorKind::Malformed,
        &format!(
            "image 0: bufferView {view} (bytes {offset}..{}) runs past the end of buffer 0",
            offset + 1_000_000
        ),
    );
    // An offset + length that overflows.
    doc["bufferViews"][view]["byteOffset"] = json!(u64::MAX - 2);
    assert_decode_error(
        import_bytes("bad.glb", &glb_of(&doc, &bin)),
        DecodeErrorKind::Malformed,
        "runs past the end of buffer 0",
    );
}

#[test]
fn bytes_that_are_not_an_image_name_the_image() {
    let (doc, bin) = textured_document(b"GIF89a, or anything else");
    let (name, kind, message) = decode_error(import_bytes("bad.glb", &glb_of(&doc, &bin)));
    assert_eq!((name.as_str(), kind), ("bad.glb image 0 \"checker\"", DecodeErrorKind::UnsupportedFormat));
    assert!(message.contains("not a PNG, JPEG"), "{message}");
    // A PNG cut short is malformed, again naming the image.
    let mut cut = checker();
    cut.truncate(cut.len() - 16);
    let (doc, bin) = textured_document(&cut);
    let (name, kind, _) = decode_error(import_bytes("bad.glb", &glb_of(&doc, &bin)));
    assert_eq!((name.as_str(), kind), ("bad.glb image 0 \"checker\"", DecodeErrorKind::Malformed));
}

#[test]
fn a_huge_image_header_is_refused_before_decoding() {
    // A valid header claiming 100000 × 100000 (160 GB decoded), and hardly any pixel data:
    // refused from the header, before anything the image's size is allocated.
    let (doc, bin) = textured_document(&png_header(100_000, 100_000, true));
    let (name, kind, message) = decode_error(import_bytes("huge.glb", &glb_of(&doc, &bin)));
    assert_eq!(
        (name.as_str(), kind),
        ("huge.glb image 0 \"checker\"", DecodeErrorKind::TooLarge),
        "{message}"
    );
    assert!(message.contains("100000×100000 texels, more than the limit of 8192"), "{message}");
    // Without an IDAT the header probe gives up, and the decoder's own limits refuse it.
    let (doc, bin) = textured_document(&png_header(100_000, 100_000, false));
    let (name, kind, message) = decode_error(import_bytes("huge.glb", &glb_of(&doc, &bin)));
    assert_eq!(
        (name.as_str(), kind),
        ("huge.glb image 0 \"checker\"", DecodeErrorKind::TooLarge),
        "{message}"
    );
    // The same header at a small size is read, and then fails for its missing pixels.
    let (doc, bin) = textured_document(&png_header(4, 4, true));
    assert_eq!(decode_error(import_bytes("small.glb", &glb_of(&doc, &bin))).1, DecodeErrorKind::Malformed);
}

#[test]
fn the_images_of_a_model_share_one_budget() {
    // Five 64 × 64 images (64 KiB each decoded), each within a 64 KiB map limit, are over
    // IMAGE_BUDGET_FACTOR of them together.
    let (mut doc, mut bin) = textured_document(&checker());
    let image = png(64, 64, |x, y| [x as u8, y as u8, 0, 255]);
    let mut images = vec![];
    for i in 0..5 {
        let view = push_view(&mut doc, &mut bin, &image);
        images.push(json!({"bufferView": view, "mimeType": "image/png"}));
        if i > 0 {
            let mut p = doc["meshes"][0]["primitives"][0].clone();
            p["material"] = json!(i);
            doc["meshes"][0]["primitives"].as_array_mut().unwrap().push(p);
            let material = json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": i}}});
            doc["materials"].as_array_mut().unwrap().push(material);
            doc["textures"].as_array_mut().unwrap().push(json!({"source": i}));
        }
    }
    doc["images"] = json!(images);
    let glb = glb_of(&doc, &bin);
    let one_map = 64 * 64 * 16;
    let limits = Limits { max_map_bytes: one_map, ..Limits::default() };
    match import_model("budget.glb", &glb, &Assets::new(), &limits) {
        Err(Error::Limit { pointer, what, actual, limit }) => {
            assert_eq!((pointer.as_str(), what), ("", "decoded image bytes in glTF"));
            assert_eq!((actual, limit), (5 * one_map, IMAGE_BUDGET_FACTOR * one_map));
        }
        other => panic!("expected a Limit error, got {other:?}"),
    }
    let limits = Limits { max_map_bytes: 2 * one_map, ..Limits::default() };
    assert_eq!(import_model("budget.glb", &glb, &Assets::new(), &limits).unwrap().images.len(), 5);
}

/// Import every mutation of a byte of a small textured GLB: errors are fine, panics are not.
#[test]
fn textured_glb_corruptions_never_panic() {
    let (mut doc, bin) = textured_document(&checker());
    doc["materials"][0]["normalTexture"] = json!({"index": 0});
    doc["samplers"] = json!([{"minFilter": 9728, "wrapS": 33648}]);
    doc["textures"][0]["sampler"] = json!(0);
    let glb = glb_of(&doc, &bin);
    assert_eq!(import_model_bytes("ok.glb", &glb).unwrap().images.len(), 2);
    for at in 0..glb.len() {
        for value in [0x00, 0xFF, glb[at] ^ 0x01, glb[at] ^ 0x20] {
            let mut b = glb.clone();
            b[at] = value;
            let _ = import_model_bytes("mutant.glb", &b);
        }
    }
}

#[test]
fn texture_transform_is_imported_used_or_required_and_checked() {
    let (mut doc, bin) = textured_document(&checker());
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] =
        json!({"KHR_texture_transform": {"offset": [0.5, 0.0], "scale": [2.0, 3.0]}});
    doc["extensionsUsed"] = json!(["KHR_texture_transform"]);
    for required in [false, true] {
        if required {
            doc["extensionsRequired"] = json!(["KHR_texture_transform"]);
        }
        let model = import_model_bytes("transform.glb", &glb_of(&doc, &bin)).unwrap();
        let t = model.primitives[0].material.base_color_texture.unwrap();
        let a = t.uv_transform.expect("the transform is imported");
        // u' = 2u + 0.5, v' = 3v (no rotation).
        assert_eq!(a.transform_point2(glam::Vec2::new(1.0, 1.0)), glam::Vec2::new(2.5, 3.0));
        assert!(model.warnings.is_empty(), "{:?}", model.warnings);
    }
    // A transform that is no transform is malformed, naming where it is.
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"]
        ["rotation"] = json!("a lot");
    assert_decode_error(
        import_bytes("transform.glb", &glb_of(&doc, &bin)),
        DecodeErrorKind::Malformed,
        "/materials/0/pbrMetallicRoughness/baseColorTexture/extensions/KHR_texture_transform",
    );
}

#[test]
fn a_texture_on_a_texture_coordinate_set_the_mesh_lacks_or_above_1_is_refused() {
    let (mut doc, bin) = textured_document(&checker());
    // The triangle has TEXCOORD_0 only.
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"] = json!(1);
    assert_decode_error(
        import_bytes("texcoord1.glb", &glb_of(&doc, &bin)),
        DecodeErrorKind::Malformed,
        "reads TEXCOORD_1, which it does not have",
    );
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"] = json!(2);
    assert_decode_error(
        import_bytes("texcoord2.glb", &glb_of(&doc, &bin)),
        DecodeErrorKind::UnsupportedFeature,
        "/materials/0/pbrMetallicRoughness/baseColorTexture/texCoord: TEXCOORD_2 is not supported",
    );
}

#[test]
fn a_quantized_triangle_with_its_node_scale_lands_where_the_float_one_does() {
    // KHR_mesh_quantization: positions as UNSIGNED_SHORT integers, the dequantisation in the
    // node's scale and translation.
    let (mut doc, mut bin) = mesh_document(&TRIANGLE, None, None, None, &[0, 1, 2], false);
    let quantized: [[u16; 3]; 3] = [[2, 4, 0], [4, 4, 0], [2, 6, 0]];
    // Each element padded to 8 bytes, as glTF aligns vertex attributes.
    let bytes: Vec<u8> =
        quantized.iter().flat_map(|p| p.iter().chain(&[0]).flat_map(|c| c.to_le_bytes())).collect();
    let view = push_view(&mut doc, &mut bin, &bytes);
    doc["bufferViews"][view]["byteStride"] = json!(8);
    doc["accessors"][0] = json!({"bufferView": view, "componentType": 5123, "count": 3, "type": "VEC3",
                                 "min": [2, 4, 0], "max": [4, 6, 0]});
    doc["nodes"][0]["scale"] = json!([0.5, 0.5, 0.5]);
    doc["nodes"][0]["translation"] = json!([-1.0, -2.0, 0.0]);
    doc["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
    doc["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    let prims = import_bytes("quantized.glb", &glb_of(&doc, &bin)).unwrap();
    let p = &prims[0];
    assert_eq!(p.mesh.positions, quantized.map(|q| Vec3::from_array(q.map(f32::from))));
    let world: Vec<Vec3> = p.mesh.positions.iter().map(|&q| p.transform.transform_point3(q)).collect();
    let (float_doc, float_bin) = triangle_document();
    let float = &import_bytes("float.glb", &glb_of(&float_doc, &float_bin)).unwrap()[0];
    let float_world: Vec<Vec3> =
        float.mesh.positions.iter().map(|&f| float.transform.transform_point3(f)).collect();
    assert_eq!(world, float_world);
    assert_eq!(world, TRIANGLE.map(Vec3::from_array));
    assert!(p.mesh.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));

    // Without the extension, core glTF's FLOAT positions only.
    let obj = doc.as_object_mut().unwrap();
    obj.remove("extensionsUsed");
    obj.remove("extensionsRequired");
    assert_decode_error(
        import_bytes("quantized.glb", &glb_of(&doc, &bin)),
        DecodeErrorKind::Malformed,
        "POSITION accessor 0 is UNSIGNED_SHORT VEC3; expected VEC3 of FLOAT",
    );
}
