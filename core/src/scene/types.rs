//! The top of the scene document: the scene itself, the image, the camera and the lights.
//!
//! Every type here is plain data: serde reads it (rejecting unknown fields), schemars describes
//! it (the `///` comments become the schema's descriptions), and nothing is checked beyond JSON
//! types. Ranges, cross references and limits are `validate.rs`'s job. Vectors are plain arrays
//! (`[f32; 3]`) so the schema stays simple; convert with `glam::Vec3::from`.

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::composite::Composite;
use super::material::{MapDef, Material};
use super::object::Object;
use super::unique::unique_keys;

/// A Tessel scene, format version 1: one JSON document. Every field but `objects` has a default.
///
/// Units are metres and degrees; the world is right-handed with y up (as glTF). Colours are
/// linear RGB floats; alpha, where present, is premultiplied.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Format version; must be 1.
    #[serde(default = "one_u32")]
    pub version: u32,
    /// The output image.
    #[serde(default)]
    pub image: ImageSpec,
    /// The viewpoint.
    #[serde(default)]
    pub camera: Camera,
    /// How vertex attributes are interpolated across triangles.
    #[serde(default)]
    pub interpolation: Interpolation,
    /// Premultiplied linear RGBA behind every layer (transparent black by default).
    #[serde(default)]
    pub background: [f32; 4],
    /// Linear RGB ambient light added to every lit surface.
    #[serde(default = "default_ambient")]
    pub ambient: [f32; 3],
    /// The lights, in order.
    #[serde(default)]
    pub lights: Vec<Light>,
    /// An environment map that reflective materials reflect.
    #[serde(default)]
    pub environment: Option<Environment>,
    /// Procedural maps by name. A map name used elsewhere that is not declared here names an
    /// uploaded file.
    #[serde(default, deserialize_with = "unique_keys")]
    pub maps: BTreeMap<String, MapDef>,
    /// Materials by name; objects refer to them by `material`.
    #[serde(default, deserialize_with = "unique_keys")]
    pub materials: BTreeMap<String, Material>,
    /// The content: every object drawn, in order. Required.
    pub objects: Vec<Object>,
    /// How the layers are combined into the final image. Without it the layers are stacked
    /// with `over`, the first layer (in order of first use by `objects`) on top.
    #[serde(default)]
    pub composite: Option<Composite>,
}

fn one_u32() -> u32 {
    1
}

fn default_ambient() -> [f32; 3] {
    [0.05; 3]
}

/// The output image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct ImageSpec {
    /// Width in pixels (1 to the configured limit, 4096 by default).
    pub width: u32,
    /// Height in pixels (1 to the configured limit, 4096 by default).
    pub height: u32,
    /// Samples per pixel: a square grid, so 1, 4, 9 or 16.
    pub samples: u32,
    /// How the final image's values are encoded into 8-bit PNG output.
    pub encoding: Encoding,
}

impl Default for ImageSpec {
    fn default() -> Self {
        ImageSpec { width: 1024, height: 768, samples: 1, encoding: Encoding::Srgb }
    }
}

/// How linear values become 8-bit output values (EXR output is always linear float).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// The sRGB transfer curve (the usual PNG).
    #[default]
    Srgb,
    /// No curve: 8-bit values are linear (as the benchmark references are).
    Linear,
}

/// A perspective camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Camera {
    /// Eye position in world space.
    pub eye: [f32; 3],
    /// The point looked at; must differ from `eye`.
    pub target: [f32; 3],
    /// The up direction; non-zero and not parallel to the view direction.
    pub up: [f32; 3],
    /// Vertical field of view in degrees, strictly between 0 and 180.
    pub fov_y: f32,
    /// Near clipping distance, greater than 0.
    pub near: f32,
    /// Far clipping distance, greater than `near`.
    pub far: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            eye: [0.0, 1.0, 5.0],
            target: [0.0; 3],
            up: [0.0, 1.0, 0.0],
            fov_y: 60.0,
            near: 0.1,
            far: 1000.0,
        }
    }
}

/// How vertex attributes are interpolated across a triangle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    /// Perspective-correct interpolation.
    #[default]
    Perspective,
    /// Screen-space (affine) interpolation, for comparison only.
    Affine,
    /// No interpolation: each triangle is lit once, with its face normal (flat shading).
    Flat,
}

/// A light source, written as `{ "directional": {...} }`, `{ "point": {...} }` or
/// `{ "spot": {...} }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Light {
    /// A light infinitely far away: parallel rays, no falloff.
    Directional(DirectionalLight),
    /// A light at a point, shining in every direction.
    Point(PointLight),
    /// A light at a point, shining in a cone.
    Spot(SpotLight),
}

impl Light {
    /// The variant's JSON name (`"directional"`, `"point"`, `"spot"`), as used in pointers.
    pub fn kind(&self) -> &'static str {
        match self {
            Light::Directional(_) => "directional",
            Light::Point(_) => "point",
            Light::Spot(_) => "spot",
        }
    }
    /// The light's shadow settings, if it casts shadows.
    pub fn shadow(&self) -> Option<&Shadow> {
        match self {
            Light::Directional(l) => l.shadow.as_ref(),
            Light::Point(l) => l.shadow.as_ref(),
            Light::Spot(l) => l.shadow.as_ref(),
        }
    }
}

/// A directional light.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct DirectionalLight {
    /// The direction the light travels (from the light toward the scene); non-zero, any length.
    pub direction: [f32; 3],
    /// Linear RGB colour.
    pub color: [f32; 3],
    /// Multiplies `color`.
    pub intensity: f32,
    /// Shadow-map settings; no shadows when absent.
    pub shadow: Option<Shadow>,
}

impl Default for DirectionalLight {
    fn default() -> Self {
        DirectionalLight { direction: [0.0, -1.0, 0.0], color: [1.0; 3], intensity: 1.0, shadow: None }
    }
}

/// A point light. Its intensity falls off as 1/d², d the distance in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct PointLight {
    /// Position in world space.
    pub position: [f32; 3],
    /// Linear RGB colour.
    pub color: [f32; 3],
    /// Multiplies `color`; the light received at distance d is `color * intensity / d²`.
    pub intensity: f32,
    /// Distance beyond which the light contributes nothing (greater than 0); unlimited when absent.
    pub range: Option<f32>,
    /// Shadow settings (a cube of six depth maps); no shadows when absent.
    pub shadow: Option<Shadow>,
}

impl Default for PointLight {
    fn default() -> Self {
        PointLight { position: [0.0; 3], color: [1.0; 3], intensity: 1.0, range: None, shadow: None }
    }
}

/// A spot light. Its intensity falls off as 1/d², d the distance in metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SpotLight {
    /// Position in world space.
    pub position: [f32; 3],
    /// The cone's axis, from the light outward; non-zero, any length.
    pub direction: [f32; 3],
    /// The cone's half-angle in degrees, greater than 0 and at most 90.
    pub cone_angle: f32,
    /// Width in degrees of the soft edge inside the cone: full intensity up to
    /// `cone_angle - penumbra`, fading to none at `cone_angle`. From 0 to `cone_angle`.
    pub penumbra: f32,
    /// Linear RGB colour.
    pub color: [f32; 3],
    /// Multiplies `color`; the light received at distance d is `color * intensity / d²`.
    pub intensity: f32,
    /// Shadow-map settings; no shadows when absent.
    pub shadow: Option<Shadow>,
}

impl Default for SpotLight {
    fn default() -> Self {
        SpotLight {
            position: [0.0; 3],
            direction: [0.0, -1.0, 0.0],
            cone_angle: 30.0,
            penumbra: 5.0,
            color: [1.0; 3],
            intensity: 1.0,
            shadow: None,
        }
    }
}

/// Shadow-map settings of a light. The biases are in texels of the map (the world size of a
/// texel where the receiver is), so that one set of values suits a scene of any scale; the
/// depth compare is against the receiver's own plane (the triangle's, extrapolated to each
/// texel the filter reads), so a plane lit at any angle needs no slope-scaled bias to be free
/// of acne.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Shadow {
    /// Depth map side in texels (1 to the configured limit, 8192 by default); a point light has
    /// six such maps.
    pub size: u32,
    /// Constant bias: the receiver is moved this many texels towards the light (0 or more).
    pub bias: f32,
    /// Slope-scaled bias: this many texels times the tangent of the angle between the light
    /// and the receiver's face normal (at most 8), towards the light (0 or more).
    pub slope_bias: f32,
    /// Normal-offset bias: the receiver is moved this many texels along its face normal, times
    /// the sine of that angle (0 or more).
    pub normal_offset: f32,
    /// Percentage-closer filtering kernel width in texels, 1 to 15: 1 is a hard shadow (the
    /// nearest texel), 2 the bilinear-weighted compare of the four nearest (GL's LINEAR
    /// compare), k a box of k − 1 texels (so k × k texels) weighted by area.
    pub pcf: u32,
    /// The world-space box a directional light's map covers (as seen along the light); fitted
    /// to where a shadow can fall on what the camera sees when absent. Refused on point and
    /// spot lights, whose maps follow from their position (and cone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bounds: Option<Bounds>,
}

impl Default for Shadow {
    fn default() -> Self {
        Shadow { size: 2048, bias: 0.5, slope_bias: 0.0, normal_offset: 0.0, pcf: 3, bounds: None }
    }
}

/// An axis-aligned box in world space.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    /// The lowest corner.
    pub min: [f32; 3],
    /// The highest corner.
    pub max: [f32; 3],
}

/// An environment map: exactly one of `cube`, `latlong` or `sphere`, plus an `intensity`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Environment {
    /// A cube map: six face names (+x, −x, +y, −y, +z, −z), or one image in a cross layout.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cube: Option<CubeSource>,
    /// An equirectangular (latitude-longitude) map, typically an HDR EXR.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latlong: Option<String>,
    /// A sphere map.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sphere: Option<String>,
    /// Multiplies the map's values (0 or more).
    #[serde(default = "one_f32")]
    pub intensity: f32,
}

fn one_f32() -> f32 {
    1.0
}

/// The images of a cube environment map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged, expecting = "an array of six map names, or one map name (a cross layout)")]
pub enum CubeSource {
    /// Six map names, in the order +x, −x, +y, −y, +z, −z.
    Faces([String; 6]),
    /// One map holding the six faces in a horizontal or vertical cross.
    Cross(String),
}

/// Which source an [`Environment`] uses (see [`Environment::source`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EnvironmentSource<'a> {
    /// A cube map.
    Cube(&'a CubeSource),
    /// An equirectangular map.
    Latlong(&'a str),
    /// A sphere map.
    Sphere(&'a str),
}

impl Environment {
    /// The one source given, or `None` if there is not exactly one (a validation error).
    pub fn source(&self) -> Option<EnvironmentSource<'_>> {
        match (&self.cube, &self.latlong, &self.sphere) {
            (Some(c), None, None) => Some(EnvironmentSource::Cube(c)),
            (None, Some(l), None) => Some(EnvironmentSource::Latlong(l)),
            (None, None, Some(s)) => Some(EnvironmentSource::Sphere(s)),
            _ => None,
        }
    }
}
