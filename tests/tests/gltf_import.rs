//! glTF geometry import across the crate boundary: files made with the test GLB writer,
//! broken files (each a clear error, never a panic), Khronos sample models and the S4 mesh.
//!
//! Takes fixtures from `fixtures/gltf/` and `fixtures/bench/s4_mesh.glb` (written by
//! `gen_fixtures`) and gives pass/fail; nothing is rendered here.

use glam::{Mat4, Vec3, Vec4};
use serde_json::{Value, json};
use tessel_core::decode::gltf::{GltfPrimitive, import};
use tessel_core::error::DecodeErrorKind;
use tessel_core::{Assets, Error, Limits};
use tessel_tests::glb::{embed_buffer, mesh_document, pack_glb, s4_mesh_glb, write_glb};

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
