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
//! The code is split by concern: this file holds the entry points and the checks on declared
//! counts; `glb.rs` frames the file and parses and pre-checks the JSON; `uris.rs` resolves
//! buffers and URIs; `accessors.rs` reads buffer views and accessors; `hierarchy.rs` walks the
//! node hierarchy; `primitives.rs` decodes meshes into triangles; `material.rs` reads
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
//! | glTF `minFilter` (and `magFilter`)                         | [`Filter`](crate::texture::Filter) |
//! |------------------------------------------------------------|-----------|
//! | `NEAREST` 9728, with `magFilter` `NEAREST` 9728 or absent  | `Nearest`   |
//! | `NEAREST` 9728, with `magFilter` `LINEAR` 9729             | `Bilinear`  |
//! | `LINEAR` 9729, any `magFilter`                             | `Bilinear`  |
//! | any `*_MIPMAP_*` (9984, 9985, 9986, 9987), any `magFilter` | `Trilinear` |
//! | absent, any `magFilter`                                    | `Trilinear` |
//!
//! | glTF `wrapS` / `wrapT`     | [`Wrap`](crate::texture::Wrap) |
//! |----------------------------|----------|
//! | `CLAMP_TO_EDGE` 33071      | `Clamp`  |
//! | `MIRRORED_REPEAT` 33648    | `Mirror` |
//! | `REPEAT` 10497, or absent  | `Repeat` |
//!
//! `alphaMode` becomes [`AlphaMode`]: `OPAQUE` (the default), `MASK` with its `alphaCutoff`
//! (default 0.5; it must be a number ≥ 0) or `BLEND`; an `alphaCutoff` on a material that is
//! not `MASK` is ignored, as glTF says. A texture, sampler or image index out of range is
//! [`DecodeErrorKind::Malformed`] naming its JSON pointer.

mod accessors;
mod glb;
mod hierarchy;
mod images;
mod material;
mod primitives;
#[cfg(test)]
mod tests;
mod uris;

use std::borrow::Cow;

use glam::Mat4;
use gltf::json;
use json::mesh::Mode;
use json::validation::Checked;

use glb::{parse_json, split};
use uris::resolve_buffers;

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
    let occlusion = root.materials.iter().filter(|m| m.occlusion_texture.is_some()).count();
    if occlusion > 0 {
        out.push(format!("has {occlusion} occlusion map(s) (occlusionTexture), which Tessel ignores"));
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
}
