//! Reading a scene's maps and models from its folder for the command line.
//!
//! Only the names the scene uses are read, each checked to be a plain file name inside the maps
//! folder (no separators, no `..`, no absolute paths), and each bounded in size. A `.gltf` file's
//! relative buffer and image URIs are read the same way. Nothing else is ever opened.

use std::path::Path;

use tessel_core::Assets;
use tessel_core::scene::{Scene, check_asset_name};

/// Largest file the command line reads (the HTTP request limit).
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// Reads a file with a size bound.
pub fn read_bounded(path: &Path) -> Result<Vec<u8>, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if meta.len() > MAX_FILE_BYTES {
        return Err(format!(
            "{}: {} bytes, more than the limit of {MAX_FILE_BYTES}",
            path.display(),
            meta.len()
        ));
    }
    std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))
}

/// Loads every uploaded-file name the scene uses from `dir`. Names that are not there are
/// simply not loaded: the core reports them as missing, with their pointer.
pub fn load_assets(scene: &Scene, dir: &Path) -> Result<Assets, String> {
    let mut assets = Assets::new();
    let mut names: Vec<String> = scene
        .used_map_names()
        .into_iter()
        .chain(scene.used_model_names())
        .map(|(n, _)| n)
        .filter(|n| !scene.maps.contains_key(n))
        .collect();
    names.sort();
    names.dedup();
    let mut i = 0;
    while i < names.len() {
        let name = names[i].clone();
        i += 1;
        if check_asset_name(&name).is_err() || assets.get(&name).is_some() {
            continue;
        }
        let path = dir.join(&name);
        if !path.is_file() {
            continue;
        }
        let bytes = read_bounded(&path)?;
        if name.to_ascii_lowercase().ends_with(".gltf") {
            for uri in gltf_relative_uris(&bytes) {
                if !names.contains(&uri) {
                    names.push(uri);
                }
            }
        }
        assets.insert(name, bytes);
    }
    Ok(assets)
}

/// The relative (non-`data:`) buffer and image URIs of a `.gltf` JSON document, percent-decoded.
pub fn gltf_relative_uris(bytes: &[u8]) -> Vec<String> {
    let Ok(doc) = serde_json::from_slice::<serde_json::Value>(bytes) else { return vec![] };
    let mut out = Vec::new();
    for key in ["buffers", "images"] {
        if let Some(list) = doc.get(key).and_then(|v| v.as_array()) {
            for item in list {
                if let Some(uri) = item.get("uri").and_then(|u| u.as_str()) {
                    if uri.starts_with("data:") || uri.contains(':') {
                        continue;
                    }
                    if let Ok(name) = percent_decode(uri) {
                        out.push(name);
                    }
                }
            }
        }
    }
    out
}

fn percent_decode(s: &str) -> Result<String, ()> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b.get(i + 1..i + 3).ok_or(())?;
            let hex = std::str::from_utf8(hex).map_err(|_| ())?;
            out.push(u8::from_str_radix(hex, 16).map_err(|_| ())?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| ())
}
