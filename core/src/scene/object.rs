//! Objects: what is drawn (a procedural mesh or a glTF model), where, with which material, and
//! into which layer.
//!
//! `Transform::matrix` is the one place the rotation order is defined: object space is scaled,
//! rotated about X, then Y, then Z (degrees), then translated into world space.

use glam::{Mat4, Vec3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One drawn thing: exactly one of `mesh` or `gltf`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Object {
    /// A name, unique among objects, for messages and per-object outputs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// A procedural mesh.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<MeshSource>,
    /// The name of an uploaded glTF or GLB model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gltf: Option<String>,
    /// Object-to-world placement.
    #[serde(default)]
    pub transform: Transform,
    /// A name under `materials`; the default material (white, matte) when absent. A glTF
    /// model uses its own materials when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    /// The layer the object is rendered into.
    #[serde(default = "main_layer")]
    pub layer: String,
    /// Whether the object is drawn into shadow maps.
    #[serde(default = "yes")]
    pub cast_shadows: bool,
}

fn main_layer() -> String {
    "main".to_owned()
}

fn yes() -> bool {
    true
}

/// A procedural mesh, in object space, centred on the origin. Written as `{ "plane": {...} }`,
/// `{ "sphere": {...} }` or `{ "box": {...} }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum MeshSource {
    /// A rectangle in the XZ plane facing +Y: two triangles.
    Plane(PlaneMesh),
    /// A UV sphere.
    Sphere(SphereMesh),
    /// An axis-aligned box: twelve triangles, each face with its own UVs 0 to 1.
    Box(BoxMesh),
}

/// A rectangle in the XZ plane facing +Y.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct PlaneMesh {
    /// Extent along X and Z in metres (each greater than 0).
    pub size: [f32; 2],
    /// UVs run from 0 to `uv_scale` across the plane (so a repeating map tiles that often).
    pub uv_scale: [f32; 2],
}

impl Default for PlaneMesh {
    fn default() -> Self {
        PlaneMesh { size: [1.0; 2], uv_scale: [1.0; 2] }
    }
}

/// A UV sphere: `segments` around the Y axis, `rings` from pole to pole.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SphereMesh {
    /// Radius in metres (greater than 0).
    pub radius: f32,
    /// Divisions around the Y axis (3 or more).
    pub segments: u32,
    /// Divisions from pole to pole (2 or more).
    pub rings: u32,
}

impl Default for SphereMesh {
    fn default() -> Self {
        SphereMesh { radius: 1.0, segments: 32, rings: 16 }
    }
}

/// An axis-aligned box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct BoxMesh {
    /// Extent along X, Y and Z in metres (each greater than 0).
    pub size: [f32; 3],
}

impl Default for BoxMesh {
    fn default() -> Self {
        BoxMesh { size: [1.0; 3] }
    }
}

impl MeshSource {
    /// The variant's JSON name (`"plane"`, `"sphere"`, `"box"`), as used in pointers.
    pub fn kind(&self) -> &'static str {
        match self {
            MeshSource::Plane(_) => "plane",
            MeshSource::Sphere(_) => "sphere",
            MeshSource::Box(_) => "box",
        }
    }
    /// Triangles the mesh will have: plane 2, box 12, sphere 2 · segments · (rings − 1).
    pub fn triangle_count(&self) -> u64 {
        match self {
            MeshSource::Plane(_) => 2,
            MeshSource::Box(_) => 12,
            MeshSource::Sphere(s) => 2 * u64::from(s.segments) * u64::from(s.rings.saturating_sub(1)),
        }
    }
}

/// Object-to-world placement: scale, then rotate about X, Y, Z (degrees), then translate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct Transform {
    /// Translation in metres.
    pub translate: [f32; 3],
    /// Rotation about the X axis in degrees (applied first).
    pub rotate_x: f32,
    /// Rotation about the Y axis in degrees (applied second).
    pub rotate_y: f32,
    /// Rotation about the Z axis in degrees (applied third).
    pub rotate_z: f32,
    /// Scale: one number for all axes, or one per axis; no component may be 0.
    pub scale: Scale,
}

impl Default for Transform {
    fn default() -> Self {
        Transform {
            translate: [0.0; 3],
            rotate_x: 0.0,
            rotate_y: 0.0,
            rotate_z: 0.0,
            scale: Scale::Uniform(1.0),
        }
    }
}

impl Transform {
    /// The object-to-world matrix `T · Rz · Ry · Rx · S`: a point is scaled first, then rotated
    /// about X, then Y, then Z, then translated.
    pub fn matrix(&self) -> Mat4 {
        Mat4::from_translation(Vec3::from(self.translate))
            * Mat4::from_rotation_z(self.rotate_z.to_radians())
            * Mat4::from_rotation_y(self.rotate_y.to_radians())
            * Mat4::from_rotation_x(self.rotate_x.to_radians())
            * Mat4::from_scale(self.scale.to_vec())
    }
}

/// A scale: one number for all axes, or `[x, y, z]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(untagged, expecting = "a number or an array of three numbers")]
pub enum Scale {
    /// The same factor on every axis.
    Uniform(f32),
    /// One factor per axis.
    PerAxis([f32; 3]),
}

impl Default for Scale {
    fn default() -> Self {
        Scale::Uniform(1.0)
    }
}

impl Scale {
    /// The three factors.
    pub fn to_vec(self) -> Vec3 {
        match self {
            Scale::Uniform(s) => Vec3::splat(s),
            Scale::PerAxis(v) => Vec3::from(v),
        }
    }
}
