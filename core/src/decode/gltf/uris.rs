//! Buffer and URI resolution: the JSON's buffers (and the GLB `BIN` chunk) in, their bytes
//! out, from data URIs or from the request's [`Assets`], with every URI checked first.

use std::borrow::Cow;

use base64::Engine as _;
use gltf::json;

use super::malformed;
use crate::assets::Assets;
use crate::error::{Error, Result};

/// A URI for messages: data URIs can be megabytes long.
pub(super) fn show_uri(uri: &str) -> String {
    const MAX: usize = 64;
    if uri.chars().count() <= MAX {
        format!("{uri:?}")
    } else {
        format!("{:?}...", uri.chars().take(MAX).collect::<String>())
    }
}

pub(super) fn resolve_buffers<'a>(
    name: &str,
    root: &json::Root,
    bin: Option<&'a [u8]>,
    assets: &'a Assets,
) -> Result<Vec<Cow<'a, [u8]>>> {
    let mut out = Vec::with_capacity(root.buffers.len());
    for (i, buffer) in root.buffers.iter().enumerate() {
        let data: Cow<'a, [u8]> = match (&buffer.uri, bin) {
            (Some(uri), _) => resolve_uri(name, UriOwner::Buffer(i), uri, assets)?,
            (None, Some(bin)) if i == 0 => Cow::Borrowed(bin),
            (None, _) => {
                return Err(malformed(
                    name,
                    format!("buffer {i} has no uri, and only buffer 0 of a GLB can use its BIN chunk"),
                ));
            }
        };
        let declared = usize::try_from(buffer.byte_length.0).unwrap_or(usize::MAX);
        if declared > data.len() {
            return Err(malformed(
                name,
                format!(
                    "buffer {i} declares byteLength {} but its data has only {} bytes",
                    buffer.byte_length.0,
                    data.len()
                ),
            ));
        }
        out.push(match data {
            Cow::Borrowed(d) => Cow::Borrowed(d.get(..declared).unwrap_or(d)),
            Cow::Owned(mut d) => {
                d.truncate(declared);
                Cow::Owned(d)
            }
        });
    }
    Ok(out)
}

/// What a URI belongs to, for messages, pointers and the data URI media types it accepts.
#[derive(Debug, Clone, Copy)]
pub(super) enum UriOwner {
    /// `buffers[i]`.
    Buffer(usize),
    /// `images[i]`.
    Image(usize),
}

impl UriOwner {
    /// The JSON pointer of the URI field.
    fn pointer(self) -> String {
        match self {
            UriOwner::Buffer(i) => format!("/buffers/{i}/uri"),
            UriOwner::Image(i) => format!("/images/{i}/uri"),
        }
    }

    /// Checks that a data URI of this (lower-case) media type may hold this owner's bytes.
    fn accepts(self, media_type: &str) -> std::result::Result<(), &'static str> {
        match self {
            UriOwner::Buffer(_) => {
                if matches!(media_type, "application/octet-stream" | "application/gltf-buffer" | "") {
                    Ok(())
                } else {
                    Err("a buffer data URI must be application/octet-stream or application/gltf-buffer")
                }
            }
            // The format is sniffed from the bytes anyway; octet-stream is a common exporter
            // fallback.
            UriOwner::Image(_) => {
                if matches!(media_type, "image/png" | "image/jpeg" | "application/octet-stream" | "") {
                    Ok(())
                } else {
                    Err("an image data URI must be image/png, image/jpeg or application/octet-stream")
                }
            }
        }
    }
}

impl std::fmt::Display for UriOwner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UriOwner::Buffer(i) => write!(f, "buffer {i}"),
            UriOwner::Image(i) => write!(f, "image {i}"),
        }
    }
}

/// Whether `uri` is a `data:` URI (the scheme is case-insensitive).
pub(super) fn is_data_uri(uri: &str) -> bool {
    uri.get(..5).is_some_and(|s| s.eq_ignore_ascii_case("data:"))
}

/// Resolves a buffer's or image's URI: a base64 `data:` URI, or the relative name of an upload.
pub(super) fn resolve_uri<'a>(
    name: &str,
    owner: UriOwner,
    uri: &str,
    assets: &'a Assets,
) -> Result<Cow<'a, [u8]>> {
    let bad = |why: &str| malformed(name, format!("{owner} uri {}: {why}", show_uri(uri)));
    if is_data_uri(uri) {
        let rest = uri.get(5..).unwrap_or("");
        let Some((meta, payload)) = rest.split_once(',') else {
            return Err(bad("a data URI needs a ',' before its data"));
        };
        let meta = meta.to_ascii_lowercase();
        let Some(media_type) = meta.strip_suffix(";base64") else {
            return Err(bad("only base64 data URIs are supported"));
        };
        owner.accepts(media_type).map_err(bad)?;
        let engine = base64::engine::GeneralPurpose::new(
            &base64::alphabet::STANDARD,
            base64::engine::GeneralPurposeConfig::new()
                .with_decode_padding_mode(base64::engine::DecodePaddingMode::Indifferent),
        );
        return engine.decode(payload).map(Cow::Owned).map_err(|e| bad(&format!("invalid base64: {e}")));
    }
    let asset = relative_asset_name(uri).map_err(bad)?;
    match assets.get(&asset) {
        Some(bytes) => Ok(Cow::Borrowed(bytes)),
        None => Err(Error::MissingAsset { name: asset, pointer: owner.pointer() }),
    }
}

/// The upload a relative URI reference names: percent-decoded, `.` segments dropped.
/// Anything that could mean "somewhere else" is refused, before and after decoding.
fn relative_asset_name(uri: &str) -> std::result::Result<String, &'static str> {
    fn check(path: &str) -> std::result::Result<(), &'static str> {
        if path.is_empty() {
            return Err("an empty URI names no upload");
        }
        if path.starts_with('/') {
            return Err("absolute paths are not allowed; name an uploaded file");
        }
        if path.contains('\\') {
            return Err("backslashes are not allowed in URIs");
        }
        if path.split('/').next().is_some_and(|first| first.contains(':')) {
            return Err("only data: URIs and relative names of uploaded files are allowed");
        }
        if path.split('/').any(|segment| segment == "..") {
            return Err("'..' segments are not allowed");
        }
        if path.chars().any(char::is_control) {
            return Err("control characters are not allowed in URIs");
        }
        Ok(())
    }
    check(uri)?;
    if uri.contains(['?', '#']) {
        return Err("queries and fragments are not allowed in glTF URIs");
    }
    let bytes = uri.as_bytes();
    for (at, _) in uri.match_indices('%') {
        let hex = bytes.get(at + 1..at + 3);
        if !hex.is_some_and(|h| h.iter().all(u8::is_ascii_hexdigit)) {
            return Err("malformed percent-encoding (a '%' must be followed by two hex digits)");
        }
    }
    let decoded = percent_encoding::percent_decode_str(uri)
        .decode_utf8()
        .map_err(|_| "its percent-encoding does not decode to UTF-8")?;
    check(&decoded)?;
    let segments: Vec<&str> = decoded.split('/').filter(|s| *s != ".").collect();
    if segments.iter().any(|s| s.is_empty()) {
        return Err("empty path segments are not allowed");
    }
    Ok(segments.join("/"))
}
