//! glTF 2.0 import: `.glb` or `.gltf` bytes in, triangle meshes with world transforms,
//! materials and their decoded images out.
//!
//! [`import_model`] takes the bytes of one model (binary `.glb` or JSON `.gltf`), the request's
//! [`Assets`] (to resolve external buffers and images) and the [`Limits`]. It gives a
//! [`GltfModel`]: one [`GltfPrimitive`] per drawn primitive instance, in scene order
//! (depth-first, parents before children), and the images those primitives' materials use.
//! Each primitive holds its [`Mesh`] in its own object space, the world transform of the node
//! that draws it, and its [`GltfMaterial`]. Positions are in the model's units; glTF is
//! right-handed with +y up like our world, so no axis conversion is applied. Vertex colours are
//! linear (glTF's convention) and stored as given; `base_color` is the linear
//! `baseColorFactor`. [`import`] is the same import, keeping only the primitives.
//!
//! The code is split by concern: this file frames the file, parses and pre-checks the JSON,
//! resolves buffers and URIs, reads accessors and walks the node hierarchy; `material.rs` reads
//! materials, texture references and samplers; `images.rs` finds, budgets and decodes the images
//! those materials use.
//!
//! # Why it is built this way
//!
//! Model files are uploads, so every byte is hostile until checked. `gltf::import_slice` panics
//! on some bad URIs and view ranges and `gltf::import` reads the filesystem (CONVENTIONS.md), so
//! neither is used. `gltf::Gltf::from_slice` is not called on the raw bytes either: its GLB
//! reader subtracts 12 from the header's length field unchecked (a panic with overflow checks
//! on), and its validator indexes `accessors[POSITION]` before checking that the index exists.
//! Instead this module
//!
//! 1. splits a GLB itself, checking every chunk length;
//! 2. deserialises the JSON with `gltf::json::Root::from_slice`, checks the index the validator
//!    trusts and every texture, sampler, image and image-view index (so that those errors name
//!    their JSON pointer, e.g. `/materials/0/pbrMetallicRoughness/baseColorTexture/index`), then
//!    validates with `gltf::Document::from_json` (what `Gltf::from_slice` does, minus the panics);
//! 3. counts triangles and vertices from the accessors' declared counts and enforces
//!    [`Limits::max_triangles`] *before* reading or allocating anything;
//! 4. resolves buffers and images only from the GLB `BIN` chunk, base64 `data:` URIs, or uploads
//!    named by a relative, percent-decoded path without `..` (never a scheme, an absolute path
//!    or a backslash);
//! 5. reads accessors (sparse ones included) and image buffer views itself, after checking
//!    view and accessor ranges with checked arithmetic;
//! 6. reads every used image's header and enforces the per-image map limits and the model's
//!    image budget ([`IMAGE_BUDGET_FACTOR`]) *before* decoding any image.
//!
//! No slice index or arithmetic in this module can panic on any input: every failure is an
//! [`Error`].
//!
//! # What is imported, and what is not
//!
//! * Attributes: `POSITION` (float VEC3, required), `NORMAL` (float VEC3; smooth area-weighted
//!   normals are generated when absent), `TEXCOORD_0` (float, or normalised unsigned byte/short
//!   VEC2), `TEXCOORD_1` (the same, read only when the base colour texture refers to it),
//!   `TANGENT` (float VEC4), `COLOR_0` (VEC3 or VEC4; float, or normalised unsigned
//!   byte/short). Other attributes (more UV sets, joints, weights) are ignored. An attribute
//!   of another type is malformed, naming the attribute and the type.
//! * `KHR_mesh_quantization`: when a model lists it in `extensionsUsed` (or
//!   `extensionsRequired`), `POSITION` may also be BYTE, UNSIGNED_BYTE, SHORT or
//!   UNSIGNED_SHORT, normalised or not; `NORMAL` and `TANGENT` normalised BYTE or SHORT;
//!   `TEXCOORD_0` and `TEXCOORD_1` any of `POSITION`'s types. Components are dequantised as
//!   glTF says: normalised unsigned `c / 255` or `c / 65535`, normalised signed
//!   `max(c / 127, −1)` or `max(c / 32767, −1)`, not normalised the integer as a float. The
//!   dequantisation scale and offset are the node transforms', applied like any other.
//!   Without the extension the core glTF types above are the only ones accepted.
//! * Accessors: dense (a bufferView window, strided or tightly packed) and sparse (glTF 2.0
//!   §3.6.2.3), for attributes and indices alike. A sparse accessor's elements are its base
//!   (its bufferView window, or all zeros without one) with `sparse.count` elements replaced:
//!   `sparse.indices` (tightly packed UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT, strictly
//!   increasing, each below the accessor's `count`) says which, `sparse.values` (tightly
//!   packed, of the accessor's own type) gives them. It is range-checked like any accessor:
//!   `sparse.count` must be 1 to `count`, the indices and values windows must fit their
//!   bufferViews, which must have no `byteStride`; anything else is malformed, naming the
//!   accessor. Substitutions are applied as elements are read, so nothing is copied. Zeros
//!   are not bounded by the file's bytes, so a POSITION accessor without a bufferView counts
//!   toward the vertex limit even in a triangle primitive that draws no triangles.
//! * Modes: triangles; triangle strips and fans, converted to lists (strip triangle i is
//!   (i, i+1, i+2) for even i and (i+1, i, i+2) for odd i; fan triangle i is (0, i+1, i+2): the
//!   same windings as glTF, with the last vertex the one GL would flat-shade with). Degenerate
//!   strip and fan triangles (a repeated index, the usual restart trick) are dropped. Points and
//!   lines are skipped without error and not drawn; so are primitives with no triangles.
//! * The scene: the default `scene`, else scene 0, else (no scenes) every node that is nobody's
//!   child. Node transforms (a matrix, or translation · rotation · scale) compose parent first.
//!   A node reached twice (a cycle, or two parents) or a hierarchy deeper than
//!   [`MAX_NODE_DEPTH`] is an error. Skins, morph targets, cameras and lights are ignored
//!   (meshes are drawn in their bind pose).
//! * Winding: triangles are kept in the file's order, counter-clockwise front faces in object
//!   space. As glTF specifies (and as for any mirrored object), a `transform` with a negative
//!   determinant flips which screen-space winding is front; preparation applies that rule to
//!   culling and to which side two-sided lighting lights (`passes::prepare`, `Drawable::mirrored`).
//! * Materials: `baseColorFactor`, `baseColorTexture`, `normalTexture` (with its `scale`),
//!   `emissiveFactor` and `emissiveTexture` (with `KHR_materials_emissive_strength`; emission
//!   is added to the lit colour), `alphaMode` and `alphaCutoff`, `doubleSided`,
//!   `KHR_materials_unlit` and the name (see below for textures). Metallic-roughness and
//!   occlusion textures and factors are not imported (the renderer lights with Blinn-Phong),
//!   and their images are not decoded. A primitive without a material gets glTF's
//!   default material.
//! * Images: each glTF image some imported material uses is decoded once per use (colour or
//!   data) into [`GltfModel::images`], level 0 only (mip chains are the renderer's business).
//!   Sources: a `bufferView` (range-checked like an accessor's), a base64 `data:` URI, or an
//!   upload, resolved exactly like buffer URIs (a missing upload is [`Error::MissingAsset`] at
//!   `/images/{i}/uri`). The format is sniffed from the bytes (PNG or JPEG, as glTF allows);
//!   `mimeType` is not needed and not trusted. Images no imported material uses are never read.
//! * Extensions: `KHR_materials_unlit`; `KHR_materials_emissive_strength`;
//!   `KHR_texture_transform` on any texture reference
//!   (offset, rotation, scale and its `texCoord`, applied to the texture coordinates before the
//!   lookup); `KHR_mesh_quantization` (see Attributes). Any other extension in
//!   `extensionsRequired` is refused (a clear error naming it: Draco, meshopt,
//!   `KHR_texture_basisu`, ...); one that is only *used* is ignored, with a warning in
//!   [`GltfModel::warnings`] unless it cannot change the picture.
//!
//! # Textures and samplers
//!
//! A material's `baseColorTexture` becomes [`GltfMaterial::base_color_texture`], decoded as
//! colour ([`Usage::Color`](crate::texture::Usage::Color): RGB sRGB-decoded to linear, alpha
//! linear), and its `normalTexture` becomes [`GltfMaterial::normal_texture`], decoded as data
//! ([`Usage::Data`](crate::texture::Usage::Data): `v / 255`, still in 0..1, not yet mapped to
//! −1..1), with the normal `scale` in [`GltfTextureRef::scale`] (1 for base colour). A
//! reference's `texCoord` (0 or 1) is kept in [`GltfTextureRef::tex_coord`], and the primitive's
//! `TEXCOORD_1` is imported into [`Mesh::uvs1`] when the base colour texture reads it (a
//! primitive without it is then malformed); a `texCoord` of 2 or more is refused. A texture
//! without a sampler gets glTF's default (repeat, auto filtering). One filter applies to both minification and magnification:
//!
//! | glTF `minFilter` (and `magFilter`)                         | [`Filter`](crate::scene::Filter) |
//! |------------------------------------------------------------|-----------|
//! | `NEAREST` 9728, with `magFilter` `NEAREST` 9728 or absent  | `Nearest`   |
//! | `NEAREST` 9728, with `magFilter` `LINEAR` 9729             | `Bilinear`  |
//! | `LINEAR` 9729, any `magFilter`                             | `Bilinear`  |
//! | any `*_MIPMAP_*` (9984, 9985, 9986, 9987), any `magFilter` | `Trilinear` |
//! | absent, any `magFilter`                                    | `Trilinear` |
//!
//! | glTF `wrapS` / `wrapT`     | [`Wrap`](crate::scene::Wrap) |
//! |----------------------------|----------|
//! | `CLAMP_TO_EDGE` 33071      | `Clamp`  |
//! | `MIRRORED_REPEAT` 33648    | `Mirror` |
//! | `REPEAT` 10497, or absent  | `Repeat` |
//!
//! `alphaMode` becomes [`AlphaMode`]: `OPAQUE` (the default), `MASK` with its `alphaCutoff`
//! (default 0.5; it must be a number ≥ 0) or `BLEND`; an `alphaCutoff` on a material that is
//! not `MASK` is ignored, as glTF says. A texture, sampler or image index out of range is
//! [`DecodeErrorKind::Malformed`] naming its JSON pointer.

mod images;
mod material;

use std::borrow::Cow;
use std::fmt::Write as _;

use base64::Engine as _;
use glam::{Mat4, Quat, Vec2, Vec3, Vec4};
use gltf::json;
use json::accessor::{ComponentType, Type};
use json::mesh::{Mode, Semantic};
use json::validation::Checked;

use crate::assets::Assets;
use crate::error::{DecodeErrorKind, Error, Result};
use crate::geometry::mesh::Mesh;
use crate::limits::Limits;
use crate::texture::Texture;

pub use images::IMAGE_BUDGET_FACTOR;
pub use material::{AlphaMode, GltfMaterial, GltfTextureRef};

/// The deepest node hierarchy [`import`] accepts: root nodes are at depth 1.
pub const MAX_NODE_DEPTH: usize = 64;

/// The only extensions a glTF may *require* and still be imported.
const SUPPORTED_REQUIRED_EXTENSIONS: &[&str] =
    &["KHR_materials_unlit", TEXTURE_TRANSFORM, MESH_QUANTIZATION, EMISSIVE_STRENGTH];

/// The extension that scales a material's emission (read from the material's extension map).
const EMISSIVE_STRENGTH: &str = "KHR_materials_emissive_strength";

/// The extension that widens the component types vertex attributes may have (see the module
/// documentation).
const MESH_QUANTIZATION: &str = "KHR_mesh_quantization";

/// The extension that transforms a texture reference's coordinates (read from the reference's
/// extension map, gltf-json's feature for it being off).
const TEXTURE_TRANSFORM: &str = "KHR_texture_transform";

/// Required extensions gltf-json's validator refuses for want of a feature of its own, although
/// the importer implements them: [`parse_json`] hides them from the validator.
const HIDDEN_FROM_VALIDATOR: &[&str] = &[MESH_QUANTIZATION, TEXTURE_TRANSFORM, EMISSIVE_STRENGTH];

/// One primitive instance of an imported glTF: what to draw, where, and with what.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfPrimitive {
    /// The geometry in the mesh's object space; indices are checked, normals are unit.
    pub mesh: Mesh,
    /// World transform of the node that draws it (all its ancestors composed), column vectors.
    /// A negative determinant mirrors the mesh, which makes its front faces clockwise on screen.
    pub transform: Mat4,
    /// Its material; its texture references index [`GltfModel::images`].
    pub material: GltfMaterial,
}

/// An imported glTF model: its primitive instances and the images their materials use.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfModel {
    /// Every drawn primitive instance, in scene order (see the module documentation).
    pub primitives: Vec<GltfPrimitive>,
    /// The decoded images, indexed by [`GltfTextureRef::image`], in order of first use. Each
    /// holds level 0 only (no mip chain): linear RGBA with straight alpha, row 0 the image's top
    /// row (`v = 0`, as glTF's texture coordinates have it). A glTF image used both as colour
    /// (sRGB-decoded) and as data (linear) appears twice, once per decoding.
    pub images: Vec<Texture>,
    /// What the file asks for that Tessel ignores and that changes the picture, a sentence
    /// each (unimplemented extensions it uses, skins, morph target weights, emission): the model
    /// renders, but not as the file intends.
    pub warnings: Vec<String>,
}

/// Imports a glTF 2.0 model (`.glb` or `.gltf` bytes): its geometry, its materials and the
/// images those materials use.
///
/// `name` names the model in errors. External buffers and images are looked up in `assets` by
/// their percent-decoded relative URI (so a buffer `"my%20mesh.bin"` needs an upload called
/// `my mesh.bin`). The total triangle count over every primitive instance must not exceed
/// `limits.max_triangles`, and the total vertex count not three times that; both are checked
/// before any buffer is decoded. Every used image must fit the map limits on its own (as
/// [`crate::decode::image::decode_image`] checks), and all of them together must fit
/// [`IMAGE_BUDGET_FACTOR`] × `limits.max_map_bytes` decoded (16 bytes per texel, level 0); both
/// are checked from the image headers before any image is decoded.
///
/// # Errors
///
/// * [`Error::Decode`] with [`DecodeErrorKind::UnsupportedFormat`]: the bytes are neither GLB
///   nor JSON, a GLB version other than 2, or an image that is not PNG or JPEG (the error's
///   name names the image).
/// * [`Error::Decode`] with [`DecodeErrorKind::UnsupportedFeature`]: a required extension the
///   renderer lacks (named), or a texture reference to `TEXCOORD_2` or above.
/// * [`Error::Decode`] with [`DecodeErrorKind::Malformed`]: anything inconsistent (truncated
///   GLB, invalid JSON or glTF, a forbidden or badly encoded URI, a range past its buffer, an
///   attribute of the wrong type, an index out of range, a bad sparse accessor, a bad
///   hierarchy, a corrupt image), naming what is wrong; an index out of range names its JSON
///   pointer.
/// * [`Error::Decode`] with [`DecodeErrorKind::TooLarge`]: one image is over the map limits
///   (`limits.max_map_side`, `limits.max_map_bytes`); the error's name names the image.
/// * [`Error::MissingAsset`]: a buffer or image URI names an upload that was not supplied; the
///   pointer is the glTF field, `/buffers/{i}/uri` or `/images/{i}/uri`.
/// * [`Error::Limit`]: too many triangles (`what` = "triangles in glTF"), vertices
///   ("vertices in glTF") or decoded image bytes ("decoded image bytes in glTF"), with an empty
///   pointer for the caller to fill in.
pub fn import_model(name: &str, bytes: &[u8], assets: &Assets, limits: &Limits) -> Result<GltfModel> {
    let (json_bytes, bin) = split(name, bytes)?;
    let root = parse_json(name, json_bytes)?;
    let importer = Importer { name, root: &root, buffers: Vec::new() };
    let instances = importer.instances()?;
    importer.check_declared_counts(&instances, limits)?;

    let buffers = resolve_buffers(name, &root, bin, assets)?;
    let importer = Importer { buffers, ..importer };
    let mut uses = images::ImageUses::default();
    let mut decoded: Vec<Option<Vec<(Mesh, GltfMaterial)>>> = vec![None; root.meshes.len()];
    let mut primitives = Vec::new();
    for (mesh, transform) in instances {
        let Some(slot) = decoded.get_mut(mesh) else {
            return Err(importer.malformed(format!("mesh {mesh} does not exist")));
        };
        let meshes = match slot {
            Some(p) => p,
            None => slot.insert(importer.mesh(mesh, &mut uses)?),
        };
        for (mesh, material) in meshes.iter() {
            primitives.push(GltfPrimitive { mesh: mesh.clone(), transform, material: material.clone() });
        }
    }
    let images = importer.decode_images(&uses, assets, limits)?;
    Ok(GltfModel { primitives, images, warnings: model_warnings(&root) })
}

/// Extensions that only carry metadata or offer alternatives whose default is what is drawn:
/// ignoring them changes nothing that is seen.
const HARMLESS_EXTENSIONS: &[&str] = &["KHR_xmp_json_ld", "KHR_materials_variants"];

/// What a model asks for that Tessel ignores although it changes the picture, one sentence
/// each: extensions it uses that are neither implemented nor harmless, skins (a skinned mesh is
/// drawn unposed, placed by its node), morph targets with default weights (the base shape is
/// drawn), point and line primitives (not drawn), and normal and occlusion maps (not applied).
fn model_warnings(root: &json::Root) -> Vec<String> {
    let mut out = Vec::new();
    for ext in &root.extensions_used {
        if !SUPPORTED_REQUIRED_EXTENSIONS.contains(&ext.as_str())
            && !HARMLESS_EXTENSIONS.contains(&ext.as_str())
        {
            out.push(format!(
                "uses the glTF extension {ext}, which Tessel ignores: it may look different elsewhere"
            ));
        }
    }
    if !root.skins.is_empty() {
        out.push(format!(
            "has {} skin(s), which Tessel ignores: skinned meshes are drawn in their bind pose, placed by their node",
            root.skins.len()
        ));
    }
    let morphed = root
        .meshes
        .iter()
        .filter(|m| m.weights.as_ref().is_some_and(|w| w.iter().any(|&w| w != 0.0)))
        .count();
    if morphed > 0 {
        out.push(format!(
            "has {morphed} mesh(es) with morph target weights, which Tessel ignores: their base shape is drawn"
        ));
    }
    let not_triangles = root
        .meshes
        .iter()
        .flat_map(|m| &m.primitives)
        .filter(|p| {
            matches!(p.mode, Checked::Valid(Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip))
        })
        .count();
    if not_triangles > 0 {
        out.push(format!("has {not_triangles} point or line primitive(s), which Tessel does not draw"));
    }
    for (what, n) in [
        (
            "normal map(s) (normalTexture), which Tessel does not apply yet",
            root.materials.iter().filter(|m| m.normal_texture.is_some()).count(),
        ),
        (
            "occlusion map(s) (occlusionTexture), which Tessel ignores",
            root.materials.iter().filter(|m| m.occlusion_texture.is_some()).count(),
        ),
    ] {
        if n > 0 {
            out.push(format!("has {n} {what}"));
        }
    }
    out
}

/// The checks of [`import_model`] that need neither buffers nor images: the framing, the JSON
/// and its validation, the required extensions, the node hierarchy and the declared counts
/// against `limits`. Cheap (nothing but the JSON is read), so a validation can run it on every
/// model a scene uses.
///
/// # Errors
///
/// Those of [`import_model`] that these checks find.
pub fn check_model(name: &str, bytes: &[u8], limits: &Limits) -> Result<()> {
    let (json_bytes, _) = split(name, bytes)?;
    let root = parse_json(name, json_bytes)?;
    let importer = Importer { name, root: &root, buffers: Vec::new() };
    let instances = importer.instances()?;
    importer.check_declared_counts(&instances, limits)
}

impl Importer<'_> {
    /// Refuses a model whose declared accessor counts, summed over every instance, are over the
    /// triangle or vertex limits, before anything is read or allocated.
    fn check_declared_counts(&self, instances: &[(usize, Mat4)], limits: &Limits) -> Result<()> {
        let mut mesh_counts = vec![None; self.root.meshes.len()];
        let (mut triangles, mut vertices) = (0u64, 0u64);
        for &(mesh, _) in instances {
            let slot = mesh_counts
                .get_mut(mesh)
                .ok_or_else(|| self.malformed(format!("mesh {mesh} does not exist")))?;
            let (t, v) = match *slot {
                Some(counts) => counts,
                None => *slot.insert(self.mesh_counts(mesh)?),
            };
            triangles = triangles.saturating_add(t);
            vertices = vertices.saturating_add(v);
        }
        if triangles > limits.max_triangles {
            return Err(Error::Limit {
                pointer: String::new(),
                what: "triangles in glTF",
                actual: triangles,
                limit: limits.max_triangles,
            });
        }
        let max_vertices = limits.max_triangles.saturating_mul(3);
        if vertices > max_vertices {
            return Err(Error::Limit {
                pointer: String::new(),
                what: "vertices in glTF",
                actual: vertices,
                limit: max_vertices,
            });
        }
        Ok(())
    }
}

/// Imports the primitives of a glTF 2.0 model: [`import_model`] without the images.
///
/// The images are still resolved, checked and decoded (a broken image is an error here too);
/// call [`import_model`] to keep them.
///
/// # Errors
///
/// Those of [`import_model`].
pub fn import(name: &str, bytes: &[u8], assets: &Assets, limits: &Limits) -> Result<Vec<GltfPrimitive>> {
    Ok(import_model(name, bytes, assets, limits)?.primitives)
}

// ------------------------------------------------------------------------------------ framing

fn malformed(name: &str, message: impl Into<String>) -> Error {
    Error::decode(name, DecodeErrorKind::Malformed, message)
}

fn unsupported(name: &str, message: impl Into<String>) -> Error {
    Error::decode(name, DecodeErrorKind::UnsupportedFormat, message)
}

/// A well-formed model that asks for what the renderer lacks (422).
pub(super) fn unsupported_feature(name: &str, message: impl Into<String>) -> Error {
    Error::decode(name, DecodeErrorKind::UnsupportedFeature, message)
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let b: [u8; 4] = bytes.get(at..at.checked_add(4)?)?.try_into().ok()?;
    Some(u32::from_le_bytes(b))
}

/// Splits the input into its JSON text and, for a GLB, the `BIN` chunk.
fn split<'a>(name: &str, bytes: &'a [u8]) -> Result<(&'a [u8], Option<&'a [u8]>)> {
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
fn parse_json(name: &str, text: &[u8]) -> Result<json::Root> {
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

// ------------------------------------------------------------------------------------ buffers

/// A URI for messages: data URIs can be megabytes long.
fn show_uri(uri: &str) -> String {
    const MAX: usize = 64;
    if uri.chars().count() <= MAX {
        format!("{uri:?}")
    } else {
        format!("{:?}...", uri.chars().take(MAX).collect::<String>())
    }
}

fn resolve_buffers<'a>(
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
enum UriOwner {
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
fn is_data_uri(uri: &str) -> bool {
    uri.get(..5).is_some_and(|s| s.eq_ignore_ascii_case("data:"))
}

/// Resolves a buffer's or image's URI: a base64 `data:` URI, or the relative name of an upload.
fn resolve_uri<'a>(name: &str, owner: UriOwner, uri: &str, assets: &'a Assets) -> Result<Cow<'a, [u8]>> {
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

// ---------------------------------------------------------------------------------- accessors

/// A checked window on bytes of one element type: element `e` starts at `e * stride` in
/// `data`, and each of the window's elements lies inside `data`.
#[derive(Debug, Clone, Copy)]
struct Window<'a> {
    data: &'a [u8],
    stride: usize,
}

impl Window<'_> {
    /// Bytes `[at, at + N)` of element `e`'s component `c`.
    fn bytes<const N: usize>(&self, e: usize, c: usize) -> Option<[u8; N]> {
        let at = e.checked_mul(self.stride)?.checked_add(c.checked_mul(N)?)?;
        self.data.get(at..at.checked_add(N)?)?.try_into().ok()
    }

    /// Element `e` (component 0) as an unsigned integer of type `component`.
    fn uint(&self, component: ComponentType, e: usize) -> Option<u32> {
        Some(match component {
            ComponentType::U8 => u32::from(self.bytes::<1>(e, 0)?[0]),
            ComponentType::U16 => u32::from(u16::from_le_bytes(self.bytes::<2>(e, 0)?)),
            ComponentType::U32 => u32::from_le_bytes(self.bytes::<4>(e, 0)?),
            _ => return None,
        })
    }
}

/// How far apart a [`Window`]'s elements are.
#[derive(Debug, Clone, Copy)]
enum Stride {
    /// The bufferView's `byteStride` (at least the element size), tightly packed without one.
    View,
    /// Tightly packed; the bufferView must not have a `byteStride` (sparse indices and values).
    Packed,
}

/// A sparse accessor's checked substitutions: `count` strictly increasing element indices,
/// each below the accessor's count, and as many tightly packed replacement elements.
struct SparseData<'a> {
    count: usize,
    indices: Window<'a>,
    index_component: ComponentType,
    values: Window<'a>,
}

impl SparseData<'_> {
    /// Which replacement, if any, element `e` takes (a binary search of the indices).
    fn find(&self, e: usize) -> Option<usize> {
        let (mut lo, mut hi) = (0, self.count);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            let i = self.indices.uint(self.index_component, mid)? as usize;
            match i.cmp(&e) {
                std::cmp::Ordering::Less => lo = mid + 1,
                std::cmp::Ordering::Greater => hi = mid,
                std::cmp::Ordering::Equal => return Some(mid),
            }
        }
        None
    }
}

/// A checked view of one accessor's `count` elements: its base (a window on its bufferView,
/// or zeros when it has none) with a sparse accessor's substitutions applied on reading.
/// Nothing is copied or allocated: every element is read in place.
struct AccessorData<'a> {
    index: usize,
    /// The dense elements; `None` (a sparse accessor without a bufferView) reads as zeros.
    base: Option<Window<'a>>,
    sparse: Option<SparseData<'a>>,
    count: usize,
    component: ComponentType,
    ty: Type,
    normalized: bool,
}

impl AccessorData<'_> {
    /// Bytes `[at, at + N)` of element `e`'s component `c` (never out of range once built).
    fn bytes<const N: usize>(&self, e: usize, c: usize) -> Option<[u8; N]> {
        if e >= self.count {
            return None;
        }
        if let Some(sparse) = &self.sparse
            && let Some(k) = sparse.find(e)
        {
            return sparse.values.bytes(k, c);
        }
        match &self.base {
            Some(base) => base.bytes(e, c),
            None => {
                let end = c.checked_add(1)?.checked_mul(N)?;
                (end <= self.component.size() * self.ty.multiplicity()).then_some([0; N])
            }
        }
    }

    /// Component `c` of element `e` as a float: normalised integer types mapped to 0..1
    /// (unsigned) or −1..1 (signed, the most negative value clamped to −1), other integer types
    /// as their value (KHR_mesh_quantization); `UNSIGNED_INT` is not a float.
    fn float(&self, e: usize, c: usize) -> Option<f32> {
        let byte = || self.bytes::<1>(e, c).map(|[b]| b);
        let short = || self.bytes::<2>(e, c);
        Some(match (self.component, self.normalized) {
            (ComponentType::F32, _) => f32::from_le_bytes(self.bytes::<4>(e, c)?),
            (ComponentType::U8, true) => f32::from(byte()?) / 255.0,
            (ComponentType::U8, false) => f32::from(byte()?),
            (ComponentType::I8, true) => (f32::from(byte()?.cast_signed()) / 127.0).max(-1.0),
            (ComponentType::I8, false) => f32::from(byte()?.cast_signed()),
            (ComponentType::U16, true) => f32::from(u16::from_le_bytes(short()?)) / 65535.0,
            (ComponentType::U16, false) => f32::from(u16::from_le_bytes(short()?)),
            (ComponentType::I16, true) => (f32::from(i16::from_le_bytes(short()?)) / 32767.0).max(-1.0),
            (ComponentType::I16, false) => f32::from(i16::from_le_bytes(short()?)),
            (ComponentType::U32, _) => return None,
        })
    }

    /// Component 0 of element `e` as an unsigned integer (indices).
    fn uint(&self, e: usize) -> Option<u32> {
        Some(match self.component {
            ComponentType::U8 => u32::from(self.bytes::<1>(e, 0)?[0]),
            ComponentType::U16 => u32::from(u16::from_le_bytes(self.bytes::<2>(e, 0)?)),
            ComponentType::U32 => u32::from_le_bytes(self.bytes::<4>(e, 0)?),
            _ => return None,
        })
    }
}

fn type_name(ty: Type) -> &'static str {
    match ty {
        Type::Scalar => "SCALAR",
        Type::Vec2 => "VEC2",
        Type::Vec3 => "VEC3",
        Type::Vec4 => "VEC4",
        Type::Mat2 => "MAT2",
        Type::Mat3 => "MAT3",
        Type::Mat4 => "MAT4",
    }
}

fn component_name(component: ComponentType, normalized: bool) -> &'static str {
    match (component, normalized) {
        (ComponentType::F32, _) => "FLOAT",
        (ComponentType::U8, false) => "UNSIGNED_BYTE",
        (ComponentType::U8, true) => "normalized UNSIGNED_BYTE",
        (ComponentType::U16, false) => "UNSIGNED_SHORT",
        (ComponentType::U16, true) => "normalized UNSIGNED_SHORT",
        (ComponentType::U32, _) => "UNSIGNED_INT",
        (ComponentType::I8, false) => "BYTE",
        (ComponentType::I8, true) => "normalized BYTE",
        (ComponentType::I16, false) => "SHORT",
        (ComponentType::I16, true) => "normalized SHORT",
    }
}

/// The (component type, normalized) pairs a float attribute accepts; for a float, normalized
/// does not matter.
type Components = &'static [(ComponentType, bool)];

/// `NORMAL`, `TANGENT` and `POSITION` in core glTF.
const FLOAT_ONLY: Components = &[(ComponentType::F32, false)];

/// `TEXCOORD_n` in core glTF, and `COLOR_0`.
const FLOAT_OR_UNORM: Components =
    &[(ComponentType::F32, false), (ComponentType::U8, true), (ComponentType::U16, true)];

/// `NORMAL` and `TANGENT` with KHR_mesh_quantization.
const FLOAT_OR_SNORM: Components =
    &[(ComponentType::F32, false), (ComponentType::I8, true), (ComponentType::I16, true)];

/// `POSITION` and `TEXCOORD_n` with KHR_mesh_quantization: float, or any 8- or 16-bit
/// integer, normalized or not.
const FLOAT_OR_ANY_SMALL_INT: Components = &[
    (ComponentType::F32, false),
    (ComponentType::I8, false),
    (ComponentType::I8, true),
    (ComponentType::U8, false),
    (ComponentType::U8, true),
    (ComponentType::I16, false),
    (ComponentType::I16, true),
    (ComponentType::U16, false),
    (ComponentType::U16, true),
];

// ----------------------------------------------------------------------------------- importer

struct Importer<'a> {
    name: &'a str,
    root: &'a json::Root,
    buffers: Vec<Cow<'a, [u8]>>,
}

impl<'a> Importer<'a> {
    fn malformed(&self, message: impl Into<String>) -> Error {
        malformed(self.name, message)
    }

    /// Whether the model uses KHR_mesh_quantization (in `extensionsUsed` or
    /// `extensionsRequired`), which widens the component types of vertex attributes.
    fn quantized(&self) -> bool {
        let root = self.root;
        root.extensions_used.iter().chain(&root.extensions_required).any(|e| e == MESH_QUANTIZATION)
    }

    /// The component types `POSITION` may have.
    fn position_components(&self) -> Components {
        if self.quantized() { FLOAT_OR_ANY_SMALL_INT } else { FLOAT_ONLY }
    }

    /// The component types `NORMAL` and `TANGENT` may have.
    fn direction_components(&self) -> Components {
        if self.quantized() { FLOAT_OR_SNORM } else { FLOAT_ONLY }
    }

    /// The component types `TEXCOORD_n` may have.
    fn texcoord_components(&self) -> Components {
        if self.quantized() { FLOAT_OR_ANY_SMALL_INT } else { FLOAT_OR_UNORM }
    }

    // ------------------------------------------------------------------------------ hierarchy

    /// Every (mesh, world transform) the scene draws, depth-first, parents first.
    fn instances(&self) -> Result<Vec<(usize, Mat4)>> {
        let nodes = &self.root.nodes;
        let roots: Vec<usize> = match (&self.root.scene, self.root.scenes.first()) {
            (Some(scene), _) => self
                .root
                .scenes
                .get(scene.value())
                .ok_or_else(|| self.malformed(format!("scene {} does not exist", scene.value())))?
                .nodes
                .iter()
                .map(|n| n.value())
                .collect(),
            (None, Some(first)) => first.nodes.iter().map(|n| n.value()).collect(),
            (None, None) => {
                let mut is_child = vec![false; nodes.len()];
                for child in nodes.iter().flat_map(|n| n.children.iter().flatten()) {
                    if let Some(flag) = is_child.get_mut(child.value()) {
                        *flag = true;
                    }
                }
                (0..nodes.len()).filter(|&n| !is_child.get(n).copied().unwrap_or(true)).collect()
            }
        };
        let mut visited = vec![false; nodes.len()];
        let mut stack: Vec<(usize, Mat4, usize)> =
            roots.iter().rev().map(|&n| (n, Mat4::IDENTITY, 1)).collect();
        let mut out = Vec::new();
        while let Some((index, parent, depth)) = stack.pop() {
            if depth > MAX_NODE_DEPTH {
                return Err(self.malformed(format!(
                    "the node hierarchy is deeper than {MAX_NODE_DEPTH} levels (at node {index})"
                )));
            }
            let (Some(node), Some(seen)) = (nodes.get(index), visited.get_mut(index)) else {
                return Err(self.malformed(format!("node {index} does not exist")));
            };
            if std::mem::replace(seen, true) {
                return Err(self.malformed(format!(
                    "node {index} is reached twice: the node hierarchy has a cycle, or a node \
                     with two parents"
                )));
            }
            let world = parent * self.local_transform(index, node)?;
            if !world.is_finite() {
                return Err(self.malformed(format!("node {index}'s world transform is not finite")));
            }
            if let Some(mesh) = &node.mesh {
                out.push((mesh.value(), world));
            }
            for child in node.children.iter().flatten().rev() {
                stack.push((child.value(), world, depth + 1));
            }
        }
        Ok(out)
    }

    fn local_transform(&self, index: usize, node: &json::scene::Node) -> Result<Mat4> {
        let local = match node.matrix {
            Some(m) => Mat4::from_cols_array(&m),
            None => {
                let rotation = Quat::from_array(node.rotation.map(|r| r.0).unwrap_or([0.0, 0.0, 0.0, 1.0]));
                let length = rotation.length();
                if !(length.is_finite() && length > 0.0) {
                    return Err(self.malformed(format!("node {index}'s rotation is not a unit quaternion")));
                }
                Mat4::from_scale_rotation_translation(
                    Vec3::from_array(node.scale.unwrap_or([1.0; 3])),
                    rotation / length,
                    Vec3::from_array(node.translation.unwrap_or([0.0; 3])),
                )
            }
        };
        if !local.is_finite() {
            return Err(self.malformed(format!("node {index}'s transform is not finite")));
        }
        Ok(local)
    }

    // -------------------------------------------------------------------------------- counting

    fn mesh_json(&self, mesh: usize) -> Result<&'a json::Mesh> {
        self.root.meshes.get(mesh).ok_or_else(|| self.malformed(format!("mesh {mesh} does not exist")))
    }

    fn accessor_json(&self, index: usize, role: &str) -> Result<&'a json::Accessor> {
        self.root
            .accessors
            .get(index)
            .ok_or_else(|| self.malformed(format!("{role} accessor {index} does not exist")))
    }

    fn mode(&self, mesh: usize, p: usize, prim: &json::mesh::Primitive) -> Result<Mode> {
        match prim.mode {
            Checked::Valid(mode) => Ok(mode),
            Checked::Invalid => Err(self.malformed(format!("mesh {mesh} primitive {p} has an invalid mode"))),
        }
    }

    fn position_index(&self, mesh: usize, p: usize, prim: &json::mesh::Primitive) -> Result<usize> {
        prim.attributes
            .get(&Checked::Valid(Semantic::Positions))
            .map(|a| a.value())
            .ok_or_else(|| self.malformed(format!("mesh {mesh} primitive {p} has no POSITION")))
    }

    /// Upper bounds on the (triangles, vertices) one instance of `mesh` draws, from the
    /// declared counts alone.
    fn mesh_counts(&self, mesh: usize) -> Result<(u64, u64)> {
        let (mut triangles, mut vertices) = (0u64, 0u64);
        for (p, prim) in self.mesh_json(mesh)?.primitives.iter().enumerate() {
            let position = self.accessor_json(self.position_index(mesh, p, prim)?, "POSITION")?;
            let vertex_count = position.count.0;
            let element_count = match &prim.indices {
                Some(i) => self.accessor_json(i.value(), "indices")?.count.0,
                None => vertex_count,
            };
            let (t, decoded) = match self.mode(mesh, p, prim)? {
                Mode::Triangles => (element_count / 3, true),
                Mode::TriangleStrip | Mode::TriangleFan => (element_count.saturating_sub(2), true),
                Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => (0, false),
            };
            // A triangle primitive's POSITION is decoded even if it draws no triangles. Without
            // a bufferView (a sparse accessor over zeros) no bytes of the file bound its count,
            // only this limit does: count its vertices too.
            if t > 0 || (decoded && position.buffer_view.is_none()) {
                triangles = triangles.saturating_add(t);
                vertices = vertices.saturating_add(vertex_count);
            }
        }
        Ok((triangles, vertices))
    }

    // -------------------------------------------------------------------------------- decoding

    /// Buffer view `view_index` and its bytes, after checking its range against its buffer;
    /// `what` (e.g. "POSITION accessor 3") names who asks, in errors.
    fn view(&self, view_index: usize, what: &str) -> Result<(&'a json::buffer::View, &[u8])> {
        let view = self
            .root
            .buffer_views
            .get(view_index)
            .ok_or_else(|| self.malformed(format!("{what}: bufferView {view_index} does not exist")))?;
        let buffer_index = view.buffer.value();
        let buffer = self.buffers.get(buffer_index).ok_or_else(|| {
            self.malformed(format!("bufferView {view_index}: buffer {buffer_index} does not exist"))
        })?;
        let view_offset = view.byte_offset.map_or(0, |o| o.0);
        let view_length = view.byte_length.0;
        let data = view_offset
            .checked_add(view_length)
            .and_then(|end| {
                let (start, end) = (usize::try_from(view_offset).ok()?, usize::try_from(end).ok()?);
                buffer.get(start..end)
            })
            .ok_or_else(|| {
                self.malformed(format!(
                    "{what}: bufferView {view_index} (bytes {view_offset}..{}) runs past the end \
                     of buffer {buffer_index} ({} bytes)",
                    view_offset.saturating_add(view_length),
                    buffer.len()
                ))
            })?;
        Ok((view, data))
    }

    /// A checked window on `count` elements of `element` bytes from byte `offset` of bufferView
    /// `view_index`, with `count` as a `usize`; `what` (e.g. "POSITION accessor 3 sparse
    /// values") names who asks, in errors. `stride` says how far apart the elements are.
    fn window(
        &self,
        what: &str,
        view_index: usize,
        offset: u64,
        count: u64,
        element: usize,
        stride: Stride,
    ) -> Result<(Window<'_>, usize)> {
        let (view, view_data) = self.view(view_index, what)?;
        let stride = match (stride, view.byte_stride) {
            (Stride::View, Some(json::buffer::Stride(stride))) => {
                if stride < element {
                    return Err(self.malformed(format!(
                        "{what}: bufferView {view_index}'s byteStride {stride} is less than the \
                         {element}-byte element"
                    )));
                }
                stride
            }
            (Stride::Packed, Some(json::buffer::Stride(stride))) => {
                return Err(self.malformed(format!(
                    "{what}: bufferView {view_index} has byteStride {stride}, but sparse indices \
                     and values must be tightly packed (no byteStride)"
                )));
            }
            (_, None) => element,
        };
        let needed = match count {
            0 => Some(offset),
            n => (n - 1)
                .checked_mul(stride as u64)
                .and_then(|x| x.checked_add(element as u64))
                .and_then(|x| x.checked_add(offset)),
        };
        let fits = needed.is_some_and(|needed| needed <= view_data.len() as u64);
        let (Some(data), true, Ok(count)) =
            (usize::try_from(offset).ok().and_then(|o| view_data.get(o..)), fits, usize::try_from(count))
        else {
            return Err(self.malformed(format!(
                "{what} ({count} elements of {element} bytes, stride {stride}, at offset \
                 {offset}) runs past the end of bufferView {view_index} ({} bytes)",
                view_data.len()
            )));
        };
        Ok((Window { data, stride }, count))
    }

    /// Checks accessor `index`'s ranges (and a sparse accessor's substitutions) and gives a
    /// view of its elements.
    fn accessor(&self, index: usize, role: &str) -> Result<AccessorData<'_>> {
        let acc = self.accessor_json(index, role)?;
        let what = format!("{role} accessor {index}");
        let (Checked::Valid(component), Checked::Valid(ty)) = (&acc.component_type, &acc.type_) else {
            return Err(self.malformed(format!("{what} has an invalid componentType or type")));
        };
        let component = component.0;
        let ty = *ty;
        let element = component.size() * ty.multiplicity();
        let offset = acc.byte_offset.map_or(0, |o| o.0);
        let (base, count) = match (acc.buffer_view, &acc.sparse) {
            (Some(view), _) => {
                let (window, count) =
                    self.window(&what, view.value(), offset, acc.count.0, element, Stride::View)?;
                (Some(window), count)
            }
            // A sparse accessor without a bufferView: its base is all zeros.
            (None, Some(_)) => {
                if offset != 0 {
                    return Err(self.malformed(format!("{what} has byteOffset {offset} but no bufferView")));
                }
                let count = usize::try_from(acc.count.0).map_err(|_| {
                    self.malformed(format!("{what} has {} elements, too many to address", acc.count.0))
                })?;
                (None, count)
            }
            (None, None) => return Err(self.malformed(format!("{what} has no bufferView"))),
        };
        let sparse = match &acc.sparse {
            Some(sparse) => Some(self.sparse(&what, sparse, count, element)?),
            None => None,
        };
        Ok(AccessorData { index, base, sparse, count, component, ty, normalized: acc.normalized })
    }

    /// Checks the substitutions of sparse accessor `what`, which has `count` elements of
    /// `element` bytes: every range, and that the indices strictly increase below `count`.
    /// Nothing is allocated: `sparse.count` is bounded by the indices' bytes before any loop.
    fn sparse(
        &self,
        what: &str,
        sparse: &json::accessor::sparse::Sparse,
        count: usize,
        element: usize,
    ) -> Result<SparseData<'_>> {
        let n = sparse.count.0;
        if n == 0 || n > count as u64 {
            return Err(self
                .malformed(format!("{what}: its sparse count {n} is not between 1 and its count {count}")));
        }
        let index_component = match sparse.indices.component_type {
            Checked::Valid(json::accessor::IndexComponentType(
                c @ (ComponentType::U8 | ComponentType::U16 | ComponentType::U32),
            )) => c,
            _ => {
                return Err(self.malformed(format!(
                    "{what}: its sparse indices have an invalid componentType; expected \
                     UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT"
                )));
            }
        };
        let (indices, n) = self.window(
            &format!("{what} sparse indices"),
            sparse.indices.buffer_view.value(),
            sparse.indices.byte_offset.0,
            n,
            index_component.size(),
            Stride::Packed,
        )?;
        let (values, _) = self.window(
            &format!("{what} sparse values"),
            sparse.values.buffer_view.value(),
            sparse.values.byte_offset.0,
            n as u64,
            element,
            Stride::Packed,
        )?;
        let mut previous = None;
        for k in 0..n {
            let i = indices
                .uint(index_component, k)
                .ok_or_else(|| self.malformed(format!("{what}: sparse index {k} cannot be read")))?;
            if !usize::try_from(i).is_ok_and(|i| i < count) {
                return Err(self.malformed(format!(
                    "{what}: sparse index {i} (sparse element {k}) is out of range for its {count} \
                     elements"
                )));
            }
            if let Some(p) = previous
                && i <= p
            {
                return Err(self.malformed(format!(
                    "{what}: sparse indices must strictly increase, but sparse element {k} is {i} \
                     after {p}"
                )));
            }
            previous = Some(i);
        }
        Ok(SparseData { count: n, indices, index_component, values })
    }

    /// Reads an `N`-component float attribute that must have `vertices` elements;
    /// `components` are the accepted (component type, normalized) pairs.
    fn floats<const N: usize>(
        &self,
        acc: &AccessorData<'_>,
        role: &str,
        vertices: usize,
        components: &[(ComponentType, bool)],
    ) -> Result<Vec<[f32; N]>> {
        let what = format!("{role} accessor {}", acc.index);
        let is_float = acc.component == ComponentType::F32;
        let accepted =
            components.iter().any(|&(c, n)| c == acc.component && (is_float || n == acc.normalized));
        if acc.ty.multiplicity() != N || acc.ty == Type::Mat2 || !accepted {
            let allowed: Vec<&str> = components.iter().map(|&(c, n)| component_name(c, n)).collect();
            return Err(self.malformed(format!(
                "{what} is {} {}; expected VEC{N} of {}",
                component_name(acc.component, acc.normalized),
                type_name(acc.ty),
                allowed.join(" or ")
            )));
        }
        if acc.count != vertices {
            return Err(
                self.malformed(format!("{what} has {} elements but POSITION has {vertices}", acc.count))
            );
        }
        let mut out = Vec::with_capacity(acc.count);
        for e in 0..acc.count {
            let mut v = [0.0f32; N];
            for (c, slot) in v.iter_mut().enumerate() {
                *slot = acc
                    .float(e, c)
                    .ok_or_else(|| self.malformed(format!("{what}: element {e} cannot be read")))?;
                if !slot.is_finite() {
                    return Err(self.malformed(format!("{what}: element {e} is not finite")));
                }
            }
            out.push(v);
        }
        Ok(out)
    }

    /// Reads the index list of a primitive with `vertices` vertices, checking every index.
    fn indices(&self, index: usize, vertices: usize) -> Result<Vec<u32>> {
        let acc = self.accessor(index, "indices")?;
        let what = format!("indices accessor {index}");
        let ok_type = matches!(acc.component, ComponentType::U8 | ComponentType::U16 | ComponentType::U32);
        if acc.ty != Type::Scalar || !ok_type || acc.normalized {
            return Err(self.malformed(format!(
                "{what} is {} {}; expected SCALAR UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
                component_name(acc.component, acc.normalized),
                type_name(acc.ty)
            )));
        }
        let mut out = Vec::with_capacity(acc.count);
        for e in 0..acc.count {
            let i =
                acc.uint(e).ok_or_else(|| self.malformed(format!("{what}: element {e} cannot be read")))?;
            if i as usize >= vertices {
                return Err(self.malformed(format!(
                    "{what}: index {i} (element {e}) is out of range for {vertices} vertices"
                )));
            }
            out.push(i);
        }
        Ok(out)
    }

    /// Decodes every drawn primitive of `mesh` with its material, noting the images the
    /// materials use in `uses`.
    fn mesh(&self, mesh: usize, uses: &mut images::ImageUses) -> Result<Vec<(Mesh, GltfMaterial)>> {
        let mut out = Vec::new();
        for (p, prim) in self.mesh_json(mesh)?.primitives.iter().enumerate() {
            let mode = self.mode(mesh, p, prim)?;
            if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
                continue;
            }
            let decoded = self.primitive(mode, prim).map_err(|e| match e {
                Error::Decode { name, kind, message } => {
                    Error::Decode { name, kind, message: format!("mesh {mesh} primitive {p}: {message}") }
                }
                other => other,
            })?;
            if let Some(mut decoded) = decoded {
                let material = self.material(prim, uses)?;
                // The second texture coordinate set, only when a texture that is drawn reads it.
                let drawn = [material.base_color_texture, material.emissive_texture];
                if drawn.iter().flatten().any(|t| t.tex_coord == 1) {
                    decoded.uvs1 = self.second_uv_set(mesh, p, prim, decoded.positions.len())?;
                }
                out.push((decoded, material));
            }
        }
        Ok(out)
    }

    /// `TEXCOORD_1` of primitive `p` of `mesh`, which a texture of its material reads.
    fn second_uv_set(
        &self,
        mesh: usize,
        p: usize,
        prim: &json::mesh::Primitive,
        vertices: usize,
    ) -> Result<Vec<Vec2>> {
        let Some(i) = prim.attributes.get(&Checked::Valid(Semantic::TexCoords(1))).map(|a| a.value()) else {
            return Err(self.malformed(format!(
                "mesh {mesh} primitive {p}: a texture of its material reads TEXCOORD_1, which it does not have"
            )));
        };
        let acc = self.accessor(i, "TEXCOORD_1")?;
        Ok(self
            .floats::<2>(&acc, "TEXCOORD_1", vertices, self.texcoord_components())?
            .into_iter()
            .map(Vec2::from_array)
            .collect())
    }

    /// Decodes one triangle primitive; `None` if it has no triangles.
    fn primitive(&self, mode: Mode, prim: &json::mesh::Primitive) -> Result<Option<Mesh>> {
        let attribute =
            |semantic: Semantic| prim.attributes.get(&Checked::Valid(semantic)).map(|a| a.value());

        let position_index =
            attribute(Semantic::Positions).ok_or_else(|| self.malformed("no POSITION attribute"))?;
        let positions = self.accessor(position_index, "POSITION")?;
        let vertices = positions.count;
        if u32::try_from(vertices).is_err() {
            return Err(self.malformed(format!("{vertices} vertices is more than 2^32")));
        }
        let mut mesh = Mesh {
            positions: self
                .floats::<3>(&positions, "POSITION", vertices, self.position_components())?
                .into_iter()
                .map(Vec3::from_array)
                .collect(),
            ..Mesh::default()
        };

        let elements = match &prim.indices {
            Some(i) => self.indices(i.value(), vertices)?,
            None => (0..vertices as u32).collect(),
        };
        mesh.indices = triangulate(mode, elements).map_err(|m| self.malformed(m))?;
        if mesh.indices.is_empty() {
            return Ok(None);
        }

        match attribute(Semantic::Normals) {
            Some(i) => {
                let acc = self.accessor(i, "NORMAL")?;
                mesh.normals = self
                    .floats::<3>(&acc, "NORMAL", vertices, self.direction_components())?
                    .into_iter()
                    .map(|n| Vec3::from_array(n).normalize_or(Vec3::Y))
                    .collect();
            }
            None => mesh.generate_normals(),
        }
        if let Some(i) = attribute(Semantic::TexCoords(0)) {
            let acc = self.accessor(i, "TEXCOORD_0")?;
            mesh.uvs = self
                .floats::<2>(&acc, "TEXCOORD_0", vertices, self.texcoord_components())?
                .into_iter()
                .map(Vec2::from_array)
                .collect();
        }
        if let Some(i) = attribute(Semantic::Tangents) {
            let acc = self.accessor(i, "TANGENT")?;
            mesh.tangents = self
                .floats::<4>(&acc, "TANGENT", vertices, self.direction_components())?
                .into_iter()
                .map(|t| {
                    let xyz = Vec3::new(t[0], t[1], t[2]).normalize_or(Vec3::X);
                    xyz.extend(if t[3] < 0.0 { -1.0 } else { 1.0 })
                })
                .collect();
        }
        if let Some(i) = attribute(Semantic::Colors(0)) {
            let acc = self.accessor(i, "COLOR_0")?;
            mesh.colors = if acc.ty == Type::Vec3 {
                self.floats::<3>(&acc, "COLOR_0", vertices, FLOAT_OR_UNORM)?
                    .into_iter()
                    .map(|c| Vec3::from_array(c).extend(1.0))
                    .collect()
            } else {
                self.floats::<4>(&acc, "COLOR_0", vertices, FLOAT_OR_UNORM)?
                    .into_iter()
                    .map(Vec4::from_array)
                    .collect()
            };
        }
        mesh.check().map_err(|m| self.malformed(m))?;
        Ok(Some(mesh))
    }
}

/// Converts a primitive's element list to a triangle list (see the module docs).
fn triangulate(mode: Mode, elements: Vec<u32>) -> std::result::Result<Vec<u32>, String> {
    let degenerate = |t: &[u32; 3]| t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
    match mode {
        Mode::Triangles => {
            if !elements.len().is_multiple_of(3) {
                return Err(format!("{} triangle-list indices is not a multiple of 3", elements.len()));
            }
            Ok(elements)
        }
        Mode::TriangleStrip => Ok(elements
            .windows(3)
            .enumerate()
            .filter_map(|(i, w)| match *w {
                [a, b, c] if i % 2 == 0 => Some([a, b, c]),
                [a, b, c] => Some([b, a, c]),
                _ => None,
            })
            .filter(|t| !degenerate(t))
            .flatten()
            .collect()),
        Mode::TriangleFan => {
            let Some((&first, rest)) = elements.split_first() else {
                return Ok(Vec::new());
            };
            Ok(rest
                .windows(2)
                .filter_map(|w| match *w {
                    [a, b] => Some([first, a, b]),
                    _ => None,
                })
                .filter(|t| !degenerate(t))
                .flatten()
                .collect())
        }
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => Ok(Vec::new()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
        doc["bufferViews"]
            .as_array_mut()
            .unwrap()
            .push(json!({"buffer": 0, "byteOffset": 36, "byteLength": 6}));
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
        assert!(
            m.contains("indices accessor 1: index 1284 (element 4) is out of range for 4 vertices"),
            "{m}"
        );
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
        let doc = quantized_document(
            "POSITION",
            5122,
            "VEC3",
            false,
            &[[-3, 0, 32767], [100, -32768, 1], [0, 7, -1]],
        );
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
        refused_without_quantization(
            &doc,
            "POSITION accessor 1 is UNSIGNED_BYTE VEC3; expected VEC3 of FLOAT",
        );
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
        refused_without_quantization(
            &doc,
            "POSITION accessor 1 is normalized BYTE VEC3; expected VEC3 of FLOAT",
        );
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
        let doc =
            quantized_document("NORMAL", 5120, "VEC3", true, &[[-128, 127, 0], [0, 0, 127], [0, -128, 0]]);
        let m = &run(&doc).unwrap()[0].mesh;
        assert_eq!(m.normals, [Vec3::new(-1.0, 1.0, 0.0).normalize(), Vec3::Z, Vec3::NEG_Y]);
        refused_without_quantization(
            &doc,
            "NORMAL accessor 1 is normalized BYTE VEC3; expected VEC3 of FLOAT",
        );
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
        refused_without_quantization(
            &doc,
            "NORMAL accessor 1 is normalized SHORT VEC3; expected VEC3 of FLOAT",
        );
        // Directions must be normalized signed: not plain BYTE, not UNSIGNED_BYTE.
        let expected = "expected VEC3 of FLOAT or normalized BYTE or normalized SHORT";
        let doc = quantized_document("NORMAL", 5120, "VEC3", false, &[[0, 0, 1]; 3]);
        let m = malformed_message(run(&doc));
        assert!(m.contains(&format!("NORMAL accessor 1 is BYTE VEC3; {expected}")), "{m}");
        let doc = quantized_document("NORMAL", 5121, "VEC3", true, &[[0, 0, 255]; 3]);
        let m = malformed_message(run(&doc));
        assert!(
            m.contains(&format!("NORMAL accessor 1 is normalized UNSIGNED_BYTE VEC3; {expected}")),
            "{m}"
        );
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
        refused_without_quantization(
            &doc,
            "TANGENT accessor 1 is normalized BYTE VEC4; expected VEC4 of FLOAT",
        );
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
        let ok: Vec<Value> =
            (0..63).map(|i| json!({"children": [i + 1]})).chain([json!({"mesh": 0})]).collect();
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
}
