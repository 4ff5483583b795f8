//! The one place where the scene's JSON types become the core's own.
//!
//! **Takes** the serde types of [`crate::scene`] (the JSON contract of SCENE.md: texture
//! references, filters, wraps, map definitions, culling, lights, interpolation, encodings,
//! operators) and the glTF importer's alpha modes; **gives** the types the stages after
//! prepare read ([`Sampler`], [`texture::Filter`], [`texture::Wrap`], [`Procedural`], raster
//! culling, shading lights and alpha modes, interpolation modes, output encodings, compositing
//! operators), so that nothing after prepare knows the scene format. Every conversion is a
//! field-by-field copy (the same values, variant for variant of the same name) except
//! [`light`], which resolves a light to what the shader computes with.

use glam::Vec3;

use crate::composite::Operator;
use crate::decode::gltf;
use crate::output::encode::Encoding8;
use crate::raster::Cull;
use crate::scene;
use crate::shade::AlphaMode;
use crate::shade::interp::Mode;
use crate::shade::light::Light;
use crate::texture::procedural::{self, Procedural};
use crate::texture::{self, Sampler};

/// The sampler a scene texture reference asks for: its filter, its one `wrap` along both axes,
/// and its anisotropy.
pub fn sampler(t: &scene::TextureRef) -> Sampler {
    Sampler { filter: filter(t.filter), wrap: wrap(t.wrap), wrap_v: wrap(t.wrap), anisotropy: t.anisotropy }
}

/// The texture filter a scene's `filter` names.
pub fn filter(f: scene::Filter) -> texture::Filter {
    match f {
        scene::Filter::Nearest => texture::Filter::Nearest,
        scene::Filter::Bilinear => texture::Filter::Bilinear,
        scene::Filter::Trilinear => texture::Filter::Trilinear,
        scene::Filter::Anisotropic => texture::Filter::Anisotropic,
    }
}

/// The texture wrap mode a scene's `wrap` names.
pub fn wrap(w: scene::Wrap) -> texture::Wrap {
    match w {
        scene::Wrap::Repeat => texture::Wrap::Repeat,
        scene::Wrap::Clamp => texture::Wrap::Clamp,
        scene::Wrap::Mirror => texture::Wrap::Mirror,
    }
}

/// The generator a scene map definition describes, or `None` for uploaded mip levels
/// (`levels`), which are decoded rather than generated.
pub fn procedural(def: &scene::MapDef) -> Option<Procedural> {
    Some(match def {
        scene::MapDef::Checker(m) => {
            Procedural::Checker(procedural::Checker { size: m.size, checks: m.checks, a: m.a, b: m.b })
        }
        scene::MapDef::Gradient(m) => Procedural::Gradient(procedural::Gradient {
            size: m.size,
            from: m.from,
            to: m.to,
            direction: direction(m.direction),
        }),
        scene::MapDef::Noise(m) => Procedural::Noise(procedural::Noise {
            size: m.size,
            scale: m.scale,
            octaves: m.octaves,
            seed: m.seed,
            low: m.low,
            high: m.high,
        }),
        scene::MapDef::Levels(_) => return None,
    })
}

/// The direction a scene gradient's `direction` names.
fn direction(d: scene::GradientDirection) -> procedural::Direction {
    match d {
        scene::GradientDirection::Horizontal => procedural::Direction::Horizontal,
        scene::GradientDirection::Vertical => procedural::Direction::Vertical,
        scene::GradientDirection::Radial => procedural::Direction::Radial,
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::TextureRef;
    use crate::texture::{Filter, Wrap};

    #[test]
    fn sampler_from_scene_and_mip_needs() {
        let r = TextureRef {
            map: "m".into(),
            filter: scene::Filter::Anisotropic,
            anisotropy: 8,
            wrap: scene::Wrap::Mirror,
            data: false,
        };
        let sam = sampler(&r);
        assert_eq!(
            sam,
            Sampler { filter: Filter::Anisotropic, wrap: Wrap::Mirror, wrap_v: Wrap::Mirror, anisotropy: 8 }
        );
        assert!(sam.needs_mips());
        assert!(!Sampler::new(Filter::Bilinear, Wrap::Clamp).needs_mips());
    }

    #[test]
    fn every_variant_keeps_its_name_and_the_defaults_agree() {
        use scene::{Filter as F, Wrap as W};
        let filters = [F::Nearest, F::Bilinear, F::Trilinear, F::Anisotropic];
        for f in filters {
            assert_eq!(format!("{f:?}"), format!("{:?}", filter(f)));
        }
        for w in [W::Repeat, W::Clamp, W::Mirror] {
            assert_eq!(format!("{w:?}"), format!("{:?}", wrap(w)));
        }
        assert_eq!(filter(F::default()), Filter::default());
        assert_eq!(wrap(W::default()), Wrap::default());
        use scene::GradientDirection as D;
        for d in [D::Horizontal, D::Vertical, D::Radial] {
            assert_eq!(format!("{d:?}"), format!("{:?}", direction(d)));
        }
    }

    #[test]
    fn map_definitions_copy_every_field() {
        let checker = scene::CheckerMap { size: 7, checks: 3, a: [0.1, 0.2, 0.3], b: [0.4, 0.5, 0.6] };
        assert_eq!(
            procedural(&scene::MapDef::Checker(checker)),
            Some(Procedural::Checker(procedural::Checker {
                size: 7,
                checks: 3,
                a: [0.1, 0.2, 0.3],
                b: [0.4, 0.5, 0.6]
            }))
        );
        let gradient = scene::GradientMap {
            size: 9,
            from: [1.0, 0.0, 0.5],
            to: [0.0, 1.0, 0.25],
            direction: scene::GradientDirection::Radial,
        };
        assert_eq!(
            procedural(&scene::MapDef::Gradient(gradient)),
            Some(Procedural::Gradient(procedural::Gradient {
                size: 9,
                from: [1.0, 0.0, 0.5],
                to: [0.0, 1.0, 0.25],
                direction: procedural::Direction::Radial
            }))
        );
        let noise =
            scene::NoiseMap { size: 5, scale: 2.5, octaves: 3, seed: 42, low: [0.1; 3], high: [0.9; 3] };
        assert_eq!(
            procedural(&scene::MapDef::Noise(noise)),
            Some(Procedural::Noise(procedural::Noise {
                size: 5,
                scale: 2.5,
                octaves: 3,
                seed: 42,
                low: [0.1; 3],
                high: [0.9; 3]
            }))
        );
        assert_eq!(procedural(&scene::MapDef::Levels(vec!["a.png".into()])), None);
    }
}
