//! A minimal, correct glTF 2.0 writer for test fixtures, and the S4 benchmark mesh.
//!
//! Takes one indexed triangle mesh (f32 positions, optional f32 normals, linear f32 RGB colours
//! and f32 texture coordinates, u32 indices) and gives a `.glb`: a 12-byte header, a JSON chunk
//! padded with spaces and a BIN chunk padded with zeros, both to 4 bytes. The document has one
//! scene with one node (identity transform) drawing one mesh with one triangle-list primitive,
//! and one material with base colour 1 (plus `KHR_materials_unlit`, listed in `extensionsUsed`,
//! when asked). POSITION carries the `min`/`max` glTF requires. Coordinates are written as
//! given: glTF, like Tessel, is right-handed with +y up.
//!
//! [`mesh_document`] gives the JSON and binary parts separately so that tests can break one
//! field of an otherwise valid file, then pack it with [`pack_glb`] or inline the buffer as a
//! data URI with [`embed_buffer`] for a `.gltf`.
//!
//! [`s4_mesh`] rebuilds SCENES.md S4 exactly as `scenes.py` `s4_mesh()` does, in `f64` and
//! stored as `f32`; [`s4_mesh_glb`] is the `fixtures/bench/s4_mesh.glb` that `gen_fixtures`
//! writes.

use serde_json::{Value, json};

/// `ARRAY_BUFFER`, the bufferView target of vertex attributes.
const ARRAY_BUFFER: u32 = 34962;
/// `ELEMENT_ARRAY_BUFFER`, the bufferView target of indices.
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
/// `FLOAT` component type.
const FLOAT: u32 = 5126;
/// `UNSIGNED_INT` component type.
const UNSIGNED_INT: u32 = 5125;

/// Writes a one-mesh `.glb`. `colors` become `COLOR_0` (f32 VEC3, linear), `normals` `NORMAL`,
/// `uvs` `TEXCOORD_0`; every attribute given must have one entry per position.
pub fn write_glb(
    positions: &[[f32; 3]],
    colors: Option<&[[f32; 3]]>,
    normals: Option<&[[f32; 3]]>,
    uvs: Option<&[[f32; 2]]>,
    indices: &[u32],
    unlit: bool,
) -> Vec<u8> {
    let (doc, bin) = mesh_document(positions, colors, normals, uvs, indices, unlit);
    pack_glb(&serde_json::to_vec(&doc).expect("JSON serialises"), Some(&bin))
}

/// The glTF JSON and BIN buffer of [`write_glb`], unpacked. Buffer 0 has no `uri` (it is the
/// GLB's BIN chunk); bufferViews are, in order, positions, then whichever of normals, colours,
/// uvs are given, then indices, and accessor `i` reads bufferView `i`.
pub fn mesh_document(
    positions: &[[f32; 3]],
    colors: Option<&[[f32; 3]]>,
    normals: Option<&[[f32; 3]]>,
    uvs: Option<&[[f32; 2]]>,
    indices: &[u32],
    unlit: bool,
) -> (Value, Vec<u8>) {
    for (what, len) in [
        ("colors", colors.map(<[_]>::len)),
        ("normals", normals.map(<[_]>::len)),
        ("uvs", uvs.map(<[_]>::len)),
    ] {
        if let Some(len) = len {
            assert_eq!(len, positions.len(), "{what} must have one entry per position");
        }
    }
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut attributes = serde_json::Map::new();
    // Every element is a multiple of 4 bytes, so every view starts 4-byte aligned.
    // Accessor i reads bufferView i.
    let mut add = |bin: &mut Vec<u8>, bytes: Vec<u8>, mut accessor: Value, target: u32| {
        accessor["bufferView"] = json!(views.len());
        views.push(json!({
            "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len(), "target": target
        }));
        bin.extend(bytes);
        accessors.push(accessor);
        accessors.len() - 1
    };
    let floats = |v: &[f32]| v.iter().flat_map(|f| f.to_le_bytes()).collect::<Vec<u8>>();

    let (mut min, mut max) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in positions {
        for c in 0..3 {
            min[c] = min[c].min(p[c]);
            max[c] = max[c].max(p[c]);
        }
    }
    if positions.is_empty() {
        (min, max) = ([0.0; 3], [0.0; 3]);
    }
    let position = add(
        &mut bin,
        floats(positions.as_flattened()),
        json!({"componentType": FLOAT, "count": positions.len(),
               "type": "VEC3", "min": min, "max": max}),
        ARRAY_BUFFER,
    );
    attributes.insert("POSITION".into(), json!(position));
    let vec3 = |count: usize| json!({"componentType": FLOAT, "count": count, "type": "VEC3"});
    if let Some(normals) = normals {
        let i = add(&mut bin, floats(normals.as_flattened()), vec3(normals.len()), ARRAY_BUFFER);
        attributes.insert("NORMAL".into(), json!(i));
    }
    if let Some(colors) = colors {
        let i = add(&mut bin, floats(colors.as_flattened()), vec3(colors.len()), ARRAY_BUFFER);
        attributes.insert("COLOR_0".into(), json!(i));
    }
    if let Some(uvs) = uvs {
        let accessor = json!({"componentType": FLOAT, "count": uvs.len(), "type": "VEC2"});
        let i = add(&mut bin, floats(uvs.as_flattened()), accessor, ARRAY_BUFFER);
        attributes.insert("TEXCOORD_0".into(), json!(i));
    }
    let accessor = json!({"componentType": UNSIGNED_INT, "count": indices.len(), "type": "SCALAR"});
    let index_bytes = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
    let index = add(&mut bin, index_bytes, accessor, ELEMENT_ARRAY_BUFFER);

    let mut material = json!({"pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0]}});
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "tessel-tests glb.rs"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": attributes, "indices": index, "material": 0, "mode": 4}]}],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    if unlit {
        material["extensions"] = json!({"KHR_materials_unlit": {}});
        doc["extensionsUsed"] = json!(["KHR_materials_unlit"]);
    }
    doc["materials"] = json!([material]);
    (doc, bin)
}

/// Packs JSON text and an optional BIN chunk into GLB bytes (any bytes: tests pass broken
/// JSON too). Chunks are padded to 4 bytes, JSON with spaces and BIN with zeros.
pub fn pack_glb(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
    fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8], pad: u8) {
        let padded = data.len().next_multiple_of(4);
        out.extend(u32::try_from(padded).expect("chunk under 4 GiB").to_le_bytes());
        out.extend(kind);
        out.extend(data);
        out.resize(out.len() + padded - data.len(), pad);
    }
    let mut out = Vec::with_capacity(28 + json.len() + bin.map_or(0, <[u8]>::len) + 6);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend(0u32.to_le_bytes()); // total length, filled in below
    chunk(&mut out, b"JSON", json, b' ');
    if let Some(bin) = bin {
        chunk(&mut out, b"BIN\0", bin, 0);
    }
    let total = u32::try_from(out.len()).expect("GLB under 4 GiB").to_le_bytes();
    out[8..12].copy_from_slice(&total);
    out
}

/// Makes buffer 0 of `doc` an inline `data:application/octet-stream;base64,` URI holding
/// `bin`, turning a [`mesh_document`] into a self-contained `.gltf`.
pub fn embed_buffer(doc: &mut Value, bin: &[u8]) {
    doc["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{}", base64(bin)));
}

/// Standard base64 with padding (RFC 4648 §4).
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for group in bytes.chunks(3) {
        let b = [group[0], *group.get(1).unwrap_or(&0), *group.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= group.len() {
                out.push(char::from(ALPHABET[(n >> (18 - 6 * i) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The S4 mesh as stored: 1001 × 501 vertices, 1 000 000 triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct S4Mesh {
    /// (x, y, z) per vertex; vertex `1001·k + i` is column i (x) of row k (z).
    pub positions: Vec<[f32; 3]>,
    /// The analytic unit normal normalize(−∂y/∂x, 1, −∂y/∂z) per vertex.
    pub normals: Vec<[f32; 3]>,
    /// albedo · (0.15 + 0.85 · max(0, N·L)) per vertex, linear RGB.
    pub colors: Vec<[f32; 3]>,
    /// Triangles (a, c, b), (b, c, d) per quad, as in `scenes.py`.
    pub indices: Vec<u32>,
}

/// SCENES.md S4, exactly as `scenes.py` `s4_mesh()` computes it: coordinates from
/// `numpy.linspace` in `f64`, y, the analytic normal and the colour in `f64` with numpy's
/// operation order, every value rounded to `f32` once at the end.
pub fn s4_mesh() -> S4Mesh {
    const NX: usize = 1000;
    const NZ: usize = 500;
    const AMP: f64 = 0.35;
    const KX: f64 = 1.7;
    const KZ: f64 = 2.3;
    const ALBEDO: [f64; 3] = [0.85, 0.70, 0.45];
    const AMBIENT: f64 = 0.15;
    // numpy.linspace(start, stop, n): i * ((stop - start) / (n - 1)) + start, last = stop.
    let linspace = |start: f64, stop: f64, n: usize| -> Vec<f64> {
        let step = (stop - start) / (n - 1) as f64;
        (0..n).map(|i| if i == n - 1 { stop } else { i as f64 * step + start }).collect()
    };
    let xs = linspace(-8.0, 8.0, NX + 1);
    let zs = linspace(-6.0, 6.0, NZ + 1);
    let light = [-0.4f64, 1.0, 0.3];
    let light_norm = (light[0] * light[0] + light[1] * light[1] + light[2] * light[2]).sqrt();
    let l = light.map(|c| c / light_norm);

    let vertices = (NX + 1) * (NZ + 1);
    let mut mesh = S4Mesh {
        positions: Vec::with_capacity(vertices),
        normals: Vec::with_capacity(vertices),
        colors: Vec::with_capacity(vertices),
        indices: Vec::with_capacity(NX * NZ * 6),
    };
    for &z in &zs {
        for &x in &xs {
            let y = AMP * (KX * x).sin() * (KZ * z).cos();
            let dydx = AMP * KX * (KX * x).cos() * (KZ * z).cos();
            let dydz = -AMP * KZ * (KX * x).sin() * (KZ * z).sin();
            let n = [-dydx, 1.0, -dydz];
            let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let n = n.map(|c| c / norm);
            let lambert = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0);
            let shade = AMBIENT + (1.0 - AMBIENT) * lambert;
            mesh.positions.push([x as f32, y as f32, z as f32]);
            mesh.normals.push(n.map(|c| c as f32));
            mesh.colors.push(ALBEDO.map(|a| (a * shade) as f32));
        }
    }
    for k in 0..NZ {
        for i in 0..NX {
            let a = (k * (NX + 1) + i) as u32;
            let b = a + 1;
            let c = a + (NX + 1) as u32;
            let d = c + 1;
            mesh.indices.extend_from_slice(&[a, c, b, b, c, d]);
        }
    }
    mesh
}

/// `fixtures/bench/s4_mesh.glb`: [`s4_mesh`] with POSITION, NORMAL, COLOR_0 (f32 VEC3) and u32
/// indices, material base colour 1 with `KHR_materials_unlit` (the colour is baked).
pub fn s4_mesh_glb() -> Vec<u8> {
    let m = s4_mesh();
    write_glb(&m.positions, Some(&m.colors), Some(&m.normals), None, &m.indices, true)
}

/// Appends `bytes` to the BIN buffer `bin` of `doc` as a bufferView of their own (4-byte
/// aligned), updating the buffer's length; the view's index.
pub fn push_view(doc: &mut Value, bin: &mut Vec<u8>, bytes: &[u8]) -> usize {
    bin.resize(bin.len().next_multiple_of(4), 0);
    let views = doc["bufferViews"].as_array_mut().expect("a bufferViews array");
    views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
    let index = views.len() - 1;
    bin.extend_from_slice(bytes);
    doc["buffers"][0]["byteLength"] = json!(bin.len());
    index
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (plain, encoded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), encoded);
        }
        assert_eq!(base64(&[0xFF, 0xFE, 0xFD]), "//79");
    }

    #[test]
    fn glb_framing_is_aligned() {
        let glb =
            write_glb(&[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], None, None, None, &[0, 1, 2], true);
        assert_eq!(&glb[..4], b"glTF");
        assert_eq!(u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize, glb.len());
        let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
        assert_eq!(json_len % 4, 0);
        let bin_at = 20 + json_len;
        assert_eq!(&glb[bin_at + 4..bin_at + 8], b"BIN\0");
        let bin_len = u32::from_le_bytes(glb[bin_at..bin_at + 4].try_into().unwrap()) as usize;
        assert_eq!(bin_len, 36 + 12);
        assert_eq!(glb.len(), bin_at + 8 + bin_len);
        let doc: Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
        assert_eq!(doc["accessors"][0]["max"], json!([1.0, 1.0, 0.0]));
        assert_eq!(doc["extensionsUsed"], json!(["KHR_materials_unlit"]));
    }

    #[test]
    fn s4_mesh_shape() {
        let m = s4_mesh();
        assert_eq!(m.positions.len(), 1001 * 501);
        assert_eq!(m.indices.len(), 3_000_000);
        assert_eq!(m.positions[0], [-8.0, (0.35 * (-13.6f64).sin() * (-13.8f64).cos()) as f32, -6.0]);
        assert_eq!(m.positions[1000][0], 8.0);
        assert_eq!(m.positions[1001 * 500][2], 6.0);
        assert_eq!(&m.indices[..6], &[0, 1001, 1, 1, 1001, 1002]);
    }
}
