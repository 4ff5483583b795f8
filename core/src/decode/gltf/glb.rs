//! GLB and JSON framing: the raw bytes of a `.glb` or `.gltf` in, the JSON text and the `BIN`
//! chunk out; then that JSON in, a deserialised and pre-checked [`json::Root`] out.

use std::fmt::Write as _;

use gltf::json;
use json::mesh::Semantic;
use json::validation::Checked;

use super::{
    HIDDEN_FROM_VALIDATOR, SUPPORTED_REQUIRED_EXTENSIONS, malformed, material, unsupported,
    unsupported_feature,
};
use crate::error::Result;

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let b: [u8; 4] = bytes.get(at..at.checked_add(4)?)?.try_into().ok()?;
    Some(u32::from_le_bytes(b))
}

/// Splits the input into its JSON text and, for a GLB, the `BIN` chunk.
pub(super) fn split<'a>(name: &str, bytes: &'a [u8]) -> Result<(&'a [u8], Option<&'a [u8]>)> {
    if bytes.starts_with(b"glTF") {
        return split_glb(name, bytes);
    }
    let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    match text.iter().find(|b| !b.is_ascii_whitespace()) {
        Some(b'{') => Ok((text, None)),
        _ => Err(unsupported(name, "not glTF: neither a GLB (magic \"glTF\") nor a JSON object")),
    }
}

fn split_glb<'a>(name: &str, bytes: &'a [u8]) -> Result<(&'a [u8], Option<&'a [u8]>)> {
    let (Some(version), Some(length)) = (u32_at(bytes, 4), u32_at(bytes, 8)) else {
        return Err(malformed(
            name,
            format!("truncated GLB: {} bytes, less than its 12-byte header", bytes.len()),
        ));
    };
    if version != 2 {
        return Err(unsupported(name, format!("GLB version {version}; only version 2 is supported")));
    }
    let length = length as usize;
    if length > bytes.len() {
        return Err(malformed(
            name,
            format!("truncated GLB: its header says {length} bytes, but there are {}", bytes.len()),
        ));
    }
    // Everything past the declared length is ignored.
    let glb = bytes.get(..length).unwrap_or(bytes);
    let chunk = |at: usize, what: &str| -> Result<Option<([u8; 4], &'a [u8])>> {
        if at >= glb.len() {
            return Ok(None);
        }
        let body = at.saturating_add(8);
        let (Some(len), Some(ty)) = (u32_at(glb, at), glb.get(at.saturating_add(4)..body)) else {
            return Err(malformed(
                name,
                format!("truncated GLB: the {what} chunk header at byte {at} is cut off"),
            ));
        };
        let data = body.checked_add(len as usize).and_then(|end| glb.get(body..end)).ok_or_else(|| {
            malformed(
                name,
                format!(
                    "truncated GLB: the {what} chunk at byte {at} says {len} bytes, \
                         but only {} remain",
                    glb.len().saturating_sub(body)
                ),
            )
        })?;
        let ty: [u8; 4] = ty.try_into().unwrap_or([0; 4]);
        Ok(Some((ty, data)))
    };
    let Some((ty, json)) = chunk(12, "JSON")? else {
        return Err(malformed(name, "GLB has no JSON chunk"));
    };
    if &ty != b"JSON" {
        return Err(malformed(name, "GLB's first chunk is not JSON"));
    }
    // The BIN chunk, if any, comes second; later chunks are skipped (the spec says ignore
    // unknown chunk types). A trailing fragment shorter than a chunk header is padding.
    let next = 20 + json.len();
    let bin = if glb.len().saturating_sub(next) >= 8 {
        match chunk(next, "second")? {
            Some((ty, data)) if &ty == b"BIN\0" => Some(data),
            _ => None,
        }
    } else {
        None
    };
    Ok((json, bin))
}

/// Deserialises and validates the glTF JSON.
pub(super) fn parse_json(name: &str, text: &[u8]) -> Result<json::Root> {
    let root =
        json::Root::from_slice(text).map_err(|e| malformed(name, format!("invalid glTF JSON: {e}")))?;
    for ext in &root.extensions_required {
        if !SUPPORTED_REQUIRED_EXTENSIONS.contains(&ext.as_str()) {
            return Err(unsupported_feature(
                name,
                format!("the model requires the glTF extension {ext}, which is not supported"),
            ));
        }
    }
    // gltf-json's validator indexes `accessors[POSITION]` unchecked: check every attribute
    // index first.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, accessor) in &prim.attributes {
                if accessor.value() >= root.accessors.len() {
                    return Err(malformed(
                        name,
                        format!(
                            "/meshes/{m}/primitives/{p}/attributes/{}: accessor {} does not \
                             exist (there are {})",
                            semantic_name(semantic),
                            accessor.value(),
                            root.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    // Texture, sampler, image and image-view indices, so that their errors name a JSON pointer
    // (the validator below would catch them too, in its own path syntax).
    material::check_indices(name, &root)?;
    // gltf-json's validator refuses every required extension it has no feature for, including
    // the ones implemented here (HIDDEN_FROM_VALIDATOR): validate without them, then put the
    // list back as it was.
    let mut root = root;
    let required = root.extensions_required.clone();
    root.extensions_required.retain(|e| !HIDDEN_FROM_VALIDATOR.contains(&e.as_str()));
    let document = gltf::Document::from_json(root).map_err(|e| match e {
        gltf::Error::Validation(errors) => {
            let mut message = String::from("invalid glTF:");
            for (path, error) in errors.iter().take(5) {
                let _ = write!(message, " {path}: {error};");
            }
            if errors.len() > 5 {
                let _ = write!(message, " and {} more", errors.len() - 5);
            }
            malformed(name, message.trim_end_matches(';'))
        }
        other => malformed(name, format!("invalid glTF: {other}")),
    })?;
    let mut root = document.into_json();
    root.extensions_required = required;
    Ok(root)
}

fn semantic_name(semantic: &Checked<Semantic>) -> String {
    match semantic {
        Checked::Valid(s) => s.to_string(),
        Checked::Invalid => "(invalid)".into(),
    }
}
