//! glTF materials: factors, flags, alpha mode, and the texture references of base colour and
//! normal maps with their samplers (the mapping tables are in the parent module's docs).
//!
//! Takes a checked `json::Root`; gives [`GltfMaterial`]s whose [`GltfTextureRef::image`] is an
//! index into [`super::GltfModel::images`], allocated in [`ImageUses`] as materials are read.

use gltf::json;
use json::texture::{MagFilter, MinFilter, WrappingMode};
use json::validation::Checked;

use super::images::ImageUses;
use super::{Importer, malformed};
use crate::error::Result;
use crate::texture::{Filter, Usage, Wrap};
use glam::{Affine2, Mat2, Vec2, Vec3, Vec4};
use serde::Deserialize as _;

/// How a material's alpha is used (glTF `alphaMode`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum AlphaMode {
    /// `OPAQUE`: alpha is ignored; the surface is fully opaque.
    #[default]
    Opaque,
    /// `MASK`: fully opaque where alpha ≥ the cutoff (`alphaCutoff`, default 0.5), fully
    /// transparent elsewhere.
    Mask(f32),
    /// `BLEND`: alpha composites the surface over what is behind it.
    Blend,
}

/// A material's reference to one texture: which decoded image, and how to sample it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GltfTextureRef {
    /// Index into [`super::GltfModel::images`].
    pub image: usize,
    /// The filter the texture's sampler asks for (see the module docs for the mapping).
    pub filter: Filter,
    /// Wrapping of `u` (`wrapS`).
    pub wrap_s: Wrap,
    /// Wrapping of `v` (`wrapT`).
    pub wrap_t: Wrap,
    /// The `TEXCOORD_n` set it is sampled with: 0 or 1 (`KHR_texture_transform`'s `texCoord`
    /// when it gives one).
    pub tex_coord: u32,
    /// Its `KHR_texture_transform`, applied to the texture coordinates before the lookup:
    /// `translation · rotation · scale` (offset, counter-clockwise rotation in radians, scale).
    pub uv_transform: Option<Affine2>,
    /// The reference's scale: `normalTexture.scale` (default 1) for a normal map, 1 otherwise.
    pub scale: f32,
}

/// The part of a glTF material the renderer uses.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfMaterial {
    /// `pbrMetallicRoughness.baseColorFactor`: linear RGBA (default (1, 1, 1, 1)). A base colour
    /// texture is multiplied by it.
    pub base_color: Vec4,
    /// `pbrMetallicRoughness.baseColorTexture`, decoded as colour (sRGB to linear).
    pub base_color_texture: Option<GltfTextureRef>,
    /// `normalTexture` (tangent space, decoded as data), its `scale` in
    /// [`GltfTextureRef::scale`].
    pub normal_texture: Option<GltfTextureRef>,
    /// Linear emitted colour: `emissiveFactor` times `KHR_materials_emissive_strength`'s
    /// `emissiveStrength` (1 without it).
    pub emissive: Vec3,
    /// `emissiveTexture`, decoded as colour, multiplying [`GltfMaterial::emissive`].
    pub emissive_texture: Option<GltfTextureRef>,
    /// `alphaMode`, with `alphaCutoff` for [`AlphaMode::Mask`].
    pub alpha_mode: AlphaMode,
    /// Whether the material has `KHR_materials_unlit`: draw the base colour without lighting.
    pub unlit: bool,
    /// `doubleSided`: draw back faces too (and light them with the flipped normal).
    pub double_sided: bool,
    /// The material's name, if it has one.
    pub name: Option<String>,
}

impl Default for GltfMaterial {
    /// glTF's default material: white, untextured, opaque, lit, single-sided.
    fn default() -> Self {
        GltfMaterial {
            base_color: Vec4::ONE,
            base_color_texture: None,
            normal_texture: None,
            emissive: Vec3::ZERO,
            emissive_texture: None,
            alpha_mode: AlphaMode::Opaque,
            unlit: false,
            double_sided: false,
            name: None,
        }
    }
}

/// The filter and wraps (s, t) a sampler asks for, or what is invalid about it. `None` is a
/// texture without a sampler: glTF's default, repeat with auto filtering.
fn sampler_settings(sampler: Option<&json::texture::Sampler>) -> Result<(Filter, Wrap, Wrap), &'static str> {
    let Some(s) = sampler else {
        return Ok((Filter::Trilinear, Wrap::Repeat, Wrap::Repeat));
    };
    let mag = match s.mag_filter {
        None => None,
        Some(Checked::Valid(m)) => Some(m),
        Some(Checked::Invalid) => return Err("magFilter is not NEAREST (9728) or LINEAR (9729)"),
    };
    let filter = match s.min_filter {
        None => Filter::Trilinear,
        Some(Checked::Valid(MinFilter::Nearest)) => match mag {
            None | Some(MagFilter::Nearest) => Filter::Nearest,
            Some(MagFilter::Linear) => Filter::Bilinear,
        },
        Some(Checked::Valid(MinFilter::Linear)) => Filter::Bilinear,
        Some(Checked::Valid(
            MinFilter::NearestMipmapNearest
            | MinFilter::LinearMipmapNearest
            | MinFilter::NearestMipmapLinear
            | MinFilter::LinearMipmapLinear,
        )) => Filter::Trilinear,
        Some(Checked::Invalid) => return Err("minFilter is not a GL filter (9728, 9729 or 9984 to 9987)"),
    };
    let wrap = |w: Checked<WrappingMode>| match w {
        Checked::Valid(WrappingMode::ClampToEdge) => Ok(Wrap::Clamp),
        Checked::Valid(WrappingMode::MirroredRepeat) => Ok(Wrap::Mirror),
        Checked::Valid(WrappingMode::Repeat) => Ok(Wrap::Repeat),
        Checked::Invalid => Err("wrapS or wrapT is not 33071, 33648 or 10497"),
    };
    Ok((filter, wrap(s.wrap_s)?, wrap(s.wrap_t)?))
}

/// Checks every texture index of every material, every texture's sampler and source, and
/// every image's bufferView, naming the JSON pointer of the first one out of range.
pub(super) fn check_indices(name: &str, root: &json::Root) -> Result<()> {
    let out_of_range = |pointer: String, what: &str, index: usize, count: usize| {
        malformed(name, format!("{pointer}: {what} {index} does not exist (there are {count})"))
    };
    for (m, material) in root.materials.iter().enumerate() {
        let pbr = &material.pbr_metallic_roughness;
        let references = [
            ("pbrMetallicRoughness/baseColorTexture", pbr.base_color_texture.as_ref().map(|t| t.index)),
            (
                "pbrMetallicRoughness/metallicRoughnessTexture",
                pbr.metallic_roughness_texture.as_ref().map(|t| t.index),
            ),
            ("normalTexture", material.normal_texture.as_ref().map(|t| t.index)),
            ("occlusionTexture", material.occlusion_texture.as_ref().map(|t| t.index)),
            ("emissiveTexture", material.emissive_texture.as_ref().map(|t| t.index)),
        ];
        for (field, index) in references {
            if let Some(index) = index
                && index.value() >= root.textures.len()
            {
                let pointer = format!("/materials/{m}/{field}/index");
                return Err(out_of_range(pointer, "texture", index.value(), root.textures.len()));
            }
        }
    }
    for (t, texture) in root.textures.iter().enumerate() {
        if let Some(sampler) = texture.sampler
            && sampler.value() >= root.samplers.len()
        {
            let pointer = format!("/textures/{t}/sampler");
            return Err(out_of_range(pointer, "sampler", sampler.value(), root.samplers.len()));
        }
        // gltf-json stores a missing `source` as u32::MAX.
        let source = texture.source.value();
        if source == u32::MAX as usize {
            return Err(malformed(
                name,
                format!(
                    "/textures/{t}/source: the texture has no source image (image sources \
                     from extensions such as KHR_texture_basisu are not supported)"
                ),
            ));
        }
        if source >= root.images.len() {
            return Err(out_of_range(format!("/textures/{t}/source"), "image", source, root.images.len()));
        }
    }
    for (i, image) in root.images.iter().enumerate() {
        if let Some(view) = image.buffer_view
            && view.value() >= root.buffer_views.len()
        {
            let pointer = format!("/images/{i}/bufferView");
            return Err(out_of_range(pointer, "bufferView", view.value(), root.buffer_views.len()));
        }
    }
    Ok(())
}

impl Importer<'_> {
    /// The material of a primitive, its textures' images noted in `uses`.
    pub(super) fn material(
        &self,
        prim: &json::mesh::Primitive,
        uses: &mut ImageUses,
    ) -> Result<GltfMaterial> {
        let Some(index) = prim.material.map(|m| m.value()) else {
            return Ok(GltfMaterial::default());
        };
        let m = self
            .root
            .materials
            .get(index)
            .ok_or_else(|| self.malformed(format!("material {index} does not exist")))?;
        let pointer = format!("/materials/{index}");
        let pbr = &m.pbr_metallic_roughness;
        let base_color = Vec4::from_array(pbr.base_color_factor.0);
        if !base_color.is_finite() {
            return Err(self.malformed(format!("material {index}'s baseColorFactor is not finite")));
        }
        let base_color_texture = self.colour_ref(
            &format!("{pointer}/pbrMetallicRoughness/baseColorTexture"),
            pbr.base_color_texture.as_ref(),
            uses,
        )?;
        let normal_texture = match &m.normal_texture {
            Some(normal) => {
                if !normal.scale.is_finite() {
                    return Err(self.malformed(format!("{pointer}/normalTexture/scale is not finite")));
                }
                self.texture_ref(
                    &format!("{pointer}/normalTexture"),
                    normal.index.value(),
                    normal.tex_coord,
                    normal.extensions.as_ref().map(|e| &e.others),
                    normal.scale,
                    Usage::Data,
                    uses,
                )?
            }
            None => None,
        };
        let alpha_mode = match m.alpha_mode {
            Checked::Valid(json::material::AlphaMode::Opaque) => AlphaMode::Opaque,
            Checked::Valid(json::material::AlphaMode::Blend) => AlphaMode::Blend,
            Checked::Valid(json::material::AlphaMode::Mask) => {
                let cutoff = m.alpha_cutoff.map_or(0.5, |c| c.0);
                if !(cutoff.is_finite() && cutoff >= 0.0) {
                    return Err(
                        self.malformed(format!("{pointer}/alphaCutoff: {cutoff} is not a number ≥ 0"))
                    );
                }
                AlphaMode::Mask(cutoff)
            }
            Checked::Invalid => {
                return Err(self.malformed(format!("{pointer}/alphaMode is not OPAQUE, MASK or BLEND")));
            }
        };
        let strength = match m
            .extensions
            .as_ref()
            .and_then(|e| e.others.get("KHR_materials_emissive_strength"))
        {
            None => 1.0,
            Some(v) => match v.get("emissiveStrength").map(serde_json::Value::as_f64) {
                None => 1.0,
                Some(Some(s)) if s.is_finite() && s >= 0.0 => s as f32,
                Some(_) => {
                    return Err(self.malformed(format!(
                        "{pointer}/extensions/KHR_materials_emissive_strength/emissiveStrength is not a number ≥ 0"
                    )));
                }
            },
        };
        let emissive = Vec3::from_array(m.emissive_factor.0) * strength;
        if !emissive.is_finite() {
            return Err(self.malformed(format!("{pointer}/emissiveFactor is not finite")));
        }
        let emissive_texture =
            self.colour_ref(&format!("{pointer}/emissiveTexture"), m.emissive_texture.as_ref(), uses)?;
        Ok(GltfMaterial {
            base_color,
            base_color_texture,
            normal_texture,
            emissive,
            emissive_texture,
            alpha_mode,
            unlit: m.extensions.as_ref().is_some_and(|e| e.unlit.is_some()),
            double_sided: m.double_sided,
            name: m.name.clone(),
        })
    }

    /// A colour texture reference (`baseColorTexture`, `emissiveTexture`) at `pointer`, if the
    /// material has one.
    fn colour_ref(
        &self,
        pointer: &str,
        info: Option<&json::texture::Info>,
        uses: &mut ImageUses,
    ) -> Result<Option<GltfTextureRef>> {
        let Some(info) = info else { return Ok(None) };
        let extensions = info.extensions.as_ref().map(|e| &e.others);
        self.texture_ref(pointer, info.index.value(), info.tex_coord, extensions, 1.0, Usage::Color, uses)
    }

    /// The reference at `pointer` (a texture info object) to texture `texture`, read with
    /// `TEXCOORD_<tex_coord>`; sets 0 and 1 are supported, any other is refused (glTF asks
    /// clients to support two). Its image is noted in `uses`.
    #[allow(clippy::too_many_arguments)]
    fn texture_ref(
        &self,
        pointer: &str,
        texture: usize,
        tex_coord: u32,
        extensions: Option<&serde_json::Map<String, serde_json::Value>>,
        scale: f32,
        usage: Usage,
        uses: &mut ImageUses,
    ) -> Result<Option<GltfTextureRef>> {
        let (uv_transform, tex_coord) = match extensions.and_then(|e| e.get("KHR_texture_transform")) {
            Some(v) => {
                let t = texture_transform(v).map_err(|why| {
                    self.malformed(format!("{pointer}/extensions/KHR_texture_transform: {why}"))
                })?;
                (Some(t.matrix()), t.tex_coord.unwrap_or(tex_coord))
            }
            None => (None, tex_coord),
        };
        if tex_coord > 1 {
            return Err(super::unsupported_feature(
                self.name,
                format!(
                    "{pointer}/texCoord: TEXCOORD_{tex_coord} is not supported (TEXCOORD_0 and TEXCOORD_1 are)"
                ),
            ));
        }
        let t = self.root.textures.get(texture).ok_or_else(|| {
            self.malformed(format!(
                "{pointer}/index: texture {texture} does not exist (there are {})",
                self.root.textures.len()
            ))
        })?;
        let sampler = match t.sampler.map(|s| s.value()) {
            Some(s) => Some(self.root.samplers.get(s).ok_or_else(|| {
                self.malformed(format!(
                    "/textures/{texture}/sampler: sampler {s} does not exist (there are {})",
                    self.root.samplers.len()
                ))
            })?),
            None => None,
        };
        let (filter, wrap_s, wrap_t) = sampler_settings(sampler).map_err(|why| {
            let s = t.sampler.map_or(0, |s| s.value());
            self.malformed(format!("/samplers/{s}: {why}"))
        })?;
        let image = t.source.value();
        if image >= self.root.images.len() {
            return Err(self.malformed(format!(
                "/textures/{texture}/source: image {image} does not exist (there are {})",
                self.root.images.len()
            )));
        }
        let image = uses.slot(image, usage);
        Ok(Some(GltfTextureRef { image, filter, wrap_s, wrap_t, tex_coord, uv_transform, scale }))
    }
}

/// A `KHR_texture_transform` object.
#[derive(Debug, serde::Deserialize)]
#[serde(rename_all = "camelCase")]
struct TextureTransform {
    #[serde(default)]
    offset: [f32; 2],
    #[serde(default)]
    rotation: f32,
    #[serde(default = "unit_scale")]
    scale: [f32; 2],
    tex_coord: Option<u32>,
}

fn unit_scale() -> [f32; 2] {
    [1.0, 1.0]
}

impl TextureTransform {
    /// `translation · rotation · scale`, as the extension's specification writes it (GLSL,
    /// column-major: the rotation's columns are (cos, sin) and (−sin, cos)).
    fn matrix(&self) -> Affine2 {
        let (sin, cos) = self.rotation.sin_cos();
        let rotation = Mat2::from_cols(Vec2::new(cos, sin), Vec2::new(-sin, cos));
        Affine2::from_mat2_translation(
            rotation * Mat2::from_diagonal(Vec2::from(self.scale)),
            Vec2::from(self.offset),
        )
    }
}

/// Parses and checks a `KHR_texture_transform` object (finite numbers).
fn texture_transform(v: &serde_json::Value) -> std::result::Result<TextureTransform, String> {
    let t = TextureTransform::deserialize(v).map_err(|e| e.to_string())?;
    let finite = t.offset.iter().chain(&t.scale).chain([&t.rotation]).all(|c| c.is_finite());
    if !finite {
        return Err("offset, rotation and scale must be finite".into());
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn settings(sampler: serde_json::Value) -> Result<(Filter, Wrap, Wrap), &'static str> {
        let sampler: json::texture::Sampler = serde_json::from_value(sampler).unwrap();
        sampler_settings(Some(&sampler))
    }

    #[test]
    fn every_filter_maps_as_documented() {
        use Filter::{Bilinear, Nearest, Trilinear};
        // (minFilter, magFilter, expected); None is absent.
        let cases: [(Option<u32>, Option<u32>, Filter); 16] = [
            (Some(9728), Some(9728), Nearest),
            (Some(9728), None, Nearest),
            (Some(9728), Some(9729), Bilinear),
            (Some(9729), Some(9728), Bilinear),
            (Some(9729), Some(9729), Bilinear),
            (Some(9729), None, Bilinear),
            (Some(9984), Some(9728), Trilinear),
            (Some(9985), Some(9729), Trilinear),
            (Some(9986), None, Trilinear),
            (Some(9987), Some(9729), Trilinear),
            (Some(9984), None, Trilinear),
            (Some(9985), Some(9728), Trilinear),
            (Some(9986), Some(9729), Trilinear),
            (Some(9987), Some(9728), Trilinear),
            (None, Some(9728), Trilinear),
            (None, None, Trilinear),
        ];
        for (min, mag, expected) in cases {
            let mut s = json!({});
            if let Some(min) = min {
                s["minFilter"] = json!(min);
            }
            if let Some(mag) = mag {
                s["magFilter"] = json!(mag);
            }
            assert_eq!(settings(s).unwrap().0, expected, "min {min:?} mag {mag:?}");
        }
        // No sampler at all: glTF's default.
        assert_eq!(sampler_settings(None), Ok((Trilinear, Wrap::Repeat, Wrap::Repeat)));
    }

    #[test]
    fn every_wrap_maps_as_documented() {
        for (gl, wrap) in [(33071, Wrap::Clamp), (33648, Wrap::Mirror), (10497, Wrap::Repeat)] {
            let (_, s, t) = settings(json!({"wrapS": gl})).unwrap();
            assert_eq!((s, t), (wrap, Wrap::Repeat), "wrapS {gl}");
            let (_, s, t) = settings(json!({"wrapT": gl})).unwrap();
            assert_eq!((s, t), (Wrap::Repeat, wrap), "wrapT {gl}");
        }
        assert_eq!(settings(json!({})).unwrap(), (Filter::Trilinear, Wrap::Repeat, Wrap::Repeat));
    }

    #[test]
    fn invalid_enums_are_reasons_not_panics() {
        assert!(settings(json!({"minFilter": 1})).unwrap_err().contains("minFilter"));
        assert!(settings(json!({"magFilter": 9986})).unwrap_err().contains("magFilter"));
        assert!(settings(json!({"wrapS": 0})).unwrap_err().contains("wrapS"));
        assert!(settings(json!({"wrapT": 33072})).unwrap_err().contains("wrapT"));
    }
}
