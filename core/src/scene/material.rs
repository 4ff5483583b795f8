//! Maps and materials: procedural map generators, and how a surface is coloured and lit.
//!
//! A map name resolves to a procedural generator declared under the scene's `maps`, or else to
//! an uploaded file of that name; nothing else (never a path outside the maps folder). PNG and
//! JPEG uploads are sRGB colour unless used as data (`data`, bump and displacement maps are
//! linear); EXR is linear float; procedural maps are generated in linear RGB.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A procedural map generator, written as `{ "checker": {...} }`, `{ "gradient": {...} }` or
/// `{ "noise": {...} }`. Every generator makes a square map of `size` × `size` texels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum MapDef {
    /// A checkerboard.
    Checker(CheckerMap),
    /// A linear or radial gradient.
    Gradient(GradientMap),
    /// Fractal value noise.
    Noise(NoiseMap),
    /// An uploaded mip chain, `{ "levels": ["wall.png", "wall_1.png", ...] }`: level 0 first,
    /// then each level exactly `max(1, ⌊side / 2⌋)` of the one before, as uploaded files (PNG,
    /// JPEG or EXR, decoded like any map). The chain may stop before 1×1. Used instead of the
    /// box-filtered chain the renderer would build.
    Levels(Vec<String>),
}

impl MapDef {
    /// The map's side in texels (0 for uploaded levels: known only once decoded).
    pub fn size(&self) -> u32 {
        match self {
            MapDef::Checker(m) => m.size,
            MapDef::Gradient(m) => m.size,
            MapDef::Noise(m) => m.size,
            MapDef::Levels(_) => 0,
        }
    }
}

/// A checkerboard of `checks` × `checks` squares, `a` in the corner at texel (0, 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct CheckerMap {
    /// Side in texels (1 to the configured limit, 8192 by default).
    pub size: u32,
    /// Squares along each side, 1 to `size`.
    pub checks: u32,
    /// Linear RGB of the first squares.
    pub a: [f32; 3],
    /// Linear RGB of the other squares.
    pub b: [f32; 3],
}

impl Default for CheckerMap {
    fn default() -> Self {
        CheckerMap { size: 256, checks: 8, a: [1.0; 3], b: [0.0; 3] }
    }
}

/// A gradient from `from` to `to`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct GradientMap {
    /// Side in texels (1 to the configured limit, 8192 by default).
    pub size: u32,
    /// Linear RGB at the start (left, top, or centre).
    pub from: [f32; 3],
    /// Linear RGB at the end (right, bottom, or the inscribed circle and beyond).
    pub to: [f32; 3],
    /// Which way the gradient runs.
    pub direction: GradientDirection,
}

impl Default for GradientMap {
    fn default() -> Self {
        GradientMap { size: 256, from: [0.0; 3], to: [1.0; 3], direction: GradientDirection::Horizontal }
    }
}

/// Which way a gradient runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum GradientDirection {
    /// Left (`from`) to right (`to`).
    #[default]
    Horizontal,
    /// Top (`from`) to bottom (`to`).
    Vertical,
    /// Centre (`from`) to the inscribed circle (`to`).
    Radial,
}

/// Fractal value noise between `low` and `high`, tiling seamlessly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseMap {
    /// Side in texels (1 to the configured limit, 8192 by default).
    pub size: u32,
    /// Noise cells along each side at the first octave (greater than 0).
    pub scale: f32,
    /// Octaves summed, each at twice the frequency and half the amplitude, 1 to 16.
    pub octaves: u32,
    /// Random seed: the same seed gives the same map.
    pub seed: u32,
    /// Linear RGB where the noise is 0.
    pub low: [f32; 3],
    /// Linear RGB where the noise is 1.
    pub high: [f32; 3],
}

impl Default for NoiseMap {
    fn default() -> Self {
        NoiseMap { size: 256, scale: 8.0, octaves: 4, seed: 0, low: [0.0; 3], high: [1.0; 3] }
    }
}

/// How a surface looks: Blinn-Phong lighting of a base colour, with optional maps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Material {
    /// Linear RGB base colour (multiplies `texture`).
    pub color: [f32; 3],
    /// Opacity, 0 to 1 (output is premultiplied).
    pub alpha: f32,
    /// Specular reflectance (0 or more).
    pub specular: f32,
    /// Blinn-Phong specular exponent (0 or more).
    pub shininess: f32,
    /// Ignore lights: the surface shows its colour as is.
    pub unlit: bool,
    /// Which triangles are not drawn.
    pub cull: Cull,
    /// A colour map multiplying `color`.
    pub texture: Option<TextureRef>,
    /// Bump or normal mapping.
    pub bump: Option<Bump>,
    /// Displacement of the geometry along its normals.
    pub displacement: Option<Displacement>,
    /// Mirror reflection of the environment or of the rest of the scene.
    pub reflection: Option<Reflection>,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            color: [1.0; 3],
            alpha: 1.0,
            specular: 0.0,
            shininess: 32.0,
            unlit: false,
            cull: Cull::None,
            texture: None,
            bump: None,
            displacement: None,
            reflection: None,
        }
    }
}

/// Face culling. Front faces wind counter-clockwise in object space: on screen too, unless the
/// object's transform mirrors it (a negative determinant), which makes them clockwise (as glTF).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Cull {
    /// Draw both sides.
    #[default]
    None,
    /// Skip back faces.
    Back,
    /// Skip front faces.
    Front,
}

/// A map applied to a surface through its UV coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TextureRef {
    /// The map's name: declared under `maps`, or an uploaded file.
    pub map: String,
    /// How texels are filtered.
    #[serde(default)]
    pub filter: Filter,
    /// Most samples along the axis of anisotropy, 1 to 16 (used by `anisotropic`).
    #[serde(default = "sixteen")]
    pub anisotropy: u32,
    /// What lies outside UV 0 to 1.
    #[serde(default)]
    pub wrap: Wrap,
    /// The map holds data, not colour: no sRGB decoding of PNG/JPEG.
    #[serde(default)]
    pub data: bool,
}

fn sixteen() -> u32 {
    16
}

/// Texture filtering. Mip maps are built only for maps that are minified somewhere.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Filter {
    /// The nearest texel of the base level.
    Nearest,
    /// Bilinear interpolation of the base level.
    Bilinear,
    /// Bilinear in the two nearest mip levels, blended.
    #[default]
    Trilinear,
    /// Several trilinear samples along the footprint's major axis (up to `anisotropy`).
    Anisotropic,
}

/// Texture coordinate wrapping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Wrap {
    /// Tile.
    #[default]
    Repeat,
    /// Extend the edge texels.
    Clamp,
    /// Tile, flipping every other copy.
    Mirror,
}

/// Bump mapping: exactly one of `height`, `vectors` or `normal`, each naming a data map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Bump {
    /// A scalar height map: n' = n + b_u (n × P_v) − b_v (n × P_u), b its derivatives × `scale`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub height: Option<String>,
    /// A map of vectors (RGB in 0..1 mapped to −1..1) added to the normal, × `scale`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vectors: Option<String>,
    /// A tangent-space normal map (RGB in 0..1 mapped to −1..1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normal: Option<String>,
    /// Strength of the height or vector perturbation.
    pub scale: f32,
    /// How the map is filtered.
    pub filter: Filter,
    /// What lies outside UV 0 to 1.
    pub wrap: Wrap,
}

impl Default for Bump {
    fn default() -> Self {
        Bump {
            height: None,
            vectors: None,
            normal: None,
            scale: 1.0,
            filter: Filter::default(),
            wrap: Wrap::default(),
        }
    }
}

/// Which map a [`Bump`] uses (see [`Bump::source`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BumpSource<'a> {
    /// A height map.
    Height(&'a str),
    /// A vector map.
    Vectors(&'a str),
    /// A tangent-space normal map.
    Normal(&'a str),
}

impl Bump {
    /// The one map given, or `None` if there is not exactly one (a validation error).
    pub fn source(&self) -> Option<BumpSource<'_>> {
        match (&self.height, &self.vectors, &self.normal) {
            (Some(h), None, None) => Some(BumpSource::Height(h)),
            (None, Some(v), None) => Some(BumpSource::Vectors(v)),
            (None, None, Some(n)) => Some(BumpSource::Normal(n)),
            _ => None,
        }
    }
}

/// Displacement: a scalar data map moves vertices along their normals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Displacement {
    /// The scalar map's name.
    pub map: String,
    /// Metres of displacement for a map value of 1.
    #[serde(default = "default_displacement_scale")]
    pub scale: f32,
    /// Tessellate until projected edges are at most this many pixels (greater than 0).
    #[serde(default = "two")]
    pub max_edge_px: f32,
    /// A fixed number of subdivision levels (0 to 8, each level quadruples the triangles)
    /// instead of `max_edge_px`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level: Option<u32>,
}

fn default_displacement_scale() -> f32 {
    0.1
}

fn two() -> f32 {
    2.0
}

/// Mirror reflection, blended over the lit colour by `strength`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Reflection {
    /// How much is reflected, 0 to 1.
    pub strength: f32,
    /// What is reflected.
    pub source: ReflectionSource,
    /// Side of each dynamic cube face in texels (1 to the configured limit, 2048 by default).
    pub size: u32,
}

impl Default for Reflection {
    fn default() -> Self {
        Reflection { strength: 1.0, source: ReflectionSource::Environment, size: 256 }
    }
}

/// What a reflective material reflects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ReflectionSource {
    /// The scene's `environment`, looked up by the reflection vector.
    #[default]
    Environment,
    /// The scene rendered six times from the object's centre, the object removed, into a cube.
    Dynamic,
}
