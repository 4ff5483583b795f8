//! The one place where the scene's JSON types become the core's own.
//!
//! **Takes** values of [`crate::scene`] (serde types, the public contract of SCENE.md) and of
//! the glTF importer; **gives** the types the stages after prepare work with (raster culling,
//! shading lights and alpha modes, interpolation modes, output encodings, compositing
//! operators). Nothing after prepare imports [`crate::scene`].

use glam::Vec3;

use crate::composite::Operator;
use crate::decode::gltf;
use crate::output::encode::Encoding8;
use crate::raster::Cull;
use crate::scene;
use crate::shade::AlphaMode;
use crate::shade::interp::Mode;
use crate::shade::light::Light;

/// A scene vector.
pub fn vec3(a: [f32; 3]) -> Vec3 {
    Vec3::from_array(a)
}

/// A material's face culling, in object space.
pub fn cull(c: scene::Cull) -> Cull {
    match c {
        scene::Cull::None => Cull::None,
        scene::Cull::Back => Cull::Back,
        scene::Cull::Front => Cull::Front,
    }
}

/// A glTF material's alpha mode.
pub fn alpha_mode(m: gltf::AlphaMode) -> AlphaMode {
    match m {
        gltf::AlphaMode::Opaque => AlphaMode::Opaque,
        gltf::AlphaMode::Mask(cutoff) => AlphaMode::Mask(cutoff),
        gltf::AlphaMode::Blend => AlphaMode::Blend,
    }
}

/// The scene's interpolation of varyings.
pub fn mode(i: scene::Interpolation) -> Mode {
    match i {
        scene::Interpolation::Perspective => Mode::Perspective,
        scene::Interpolation::Affine => Mode::Affine,
        scene::Interpolation::Flat => Mode::Flat,
    }
}

/// The 8-bit output encoding.
pub fn encoding(e: scene::Encoding) -> Encoding8 {
    match e {
        scene::Encoding::Srgb => Encoding8::Srgb,
        scene::Encoding::Linear => Encoding8::Linear,
    }
}

/// A compositing operator.
pub fn operator(op: scene::Operator) -> Operator {
    match op {
        scene::Operator::Over => Operator::Over,
        scene::Operator::In => Operator::In,
        scene::Operator::Out => Operator::Out,
        scene::Operator::Atop => Operator::Atop,
        scene::Operator::Xor => Operator::Xor,
        scene::Operator::Clear => Operator::Clear,
        scene::Operator::Set => Operator::Set,
    }
}

/// A light in world space: radiance is colour times intensity, directions normalised (a zero
/// one points down), a spot's cone and penumbra as the cosines the shader compares.
pub fn light(l: &scene::Light) -> Light {
    match l {
        scene::Light::Directional(d) => Light::Directional {
            to_light: -vec3(d.direction).normalize_or(Vec3::NEG_Y),
            radiance: vec3(d.color) * d.intensity,
        },
        scene::Light::Point(p) => {
            Light::Point { position: vec3(p.position), radiance: vec3(p.color) * p.intensity, range: p.range }
        }
        scene::Light::Spot(s) => Light::Spot {
            position: vec3(s.position),
            direction: vec3(s.direction).normalize_or(Vec3::NEG_Y),
            cos_outer: s.cone_angle.to_radians().cos(),
            cos_inner: (s.cone_angle - s.penumbra).max(0.0).to_radians().cos(),
            radiance: vec3(s.color) * s.intensity,
        },
    }
}
