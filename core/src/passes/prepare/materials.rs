//! The materials step: each scene material some drawn object uses, with its maps bound, as the
//! shading parameters of [`SurfaceMaterial`].

use std::collections::BTreeMap;

use glam::Vec3;

use super::super::convert;
use super::maps::MapTable;
use crate::cancel::Cancel;
use crate::error::{Error, Result};
use crate::scene::{self, Scene};
use crate::shade::{AlphaMode, MaterialMaps, SurfaceMaterial, TextureBinding};

/// The colour-map binding of every material that an object `drawn` accepts uses, by name
/// (`None` for a material without a map). Only these materials' maps are decoded.
pub(super) fn bind_used<'s>(
    scene: &'s Scene,
    drawn: impl Fn(&scene::Object) -> bool,
    maps: &mut MapTable<'_>,
    cancel: &Cancel,
) -> Result<BTreeMap<&'s str, Option<TextureBinding>>> {
    let mut bound = BTreeMap::new();
    for (name, m) in &scene.materials {
        if !scene.objects.iter().filter(|o| drawn(o)).any(|o| o.material.as_deref() == Some(name.as_str())) {
            continue;
        }
        cancel.check()?;
        let binding = match &m.texture {
            Some(t) => {
                Some(maps.bind(t).map_err(|e| with_pointer(e, &format!("/materials/{name}/texture/map")))?)
            }
            None => None,
        };
        bound.insert(name.as_str(), binding);
    }
    Ok(bound)
}

/// A scene material's shading parameters, its colour times `tint` and its alpha times `alpha`
/// (a glTF base colour factor), reading `texture`.
pub(super) fn surface(
    m: &scene::Material,
    tint: Vec3,
    alpha: f32,
    texture: Option<TextureBinding>,
) -> SurfaceMaterial {
    SurfaceMaterial {
        color: convert::vec3(m.color) * tint,
        alpha: m.alpha * alpha,
        specular: m.specular,
        shininess: m.shininess,
        unlit: m.unlit,
        emissive: Vec3::ZERO,
        alpha_mode: AlphaMode::Blend,
        maps: MaterialMaps { color: texture, emission: None },
    }
}

/// Gives a pointer-less error (from a decoder) the pointer of the scene field that named it.
pub(super) fn with_pointer(e: Error, pointer: &str) -> Error {
    match e {
        Error::Limit { pointer: p, what, actual, limit } if p.is_empty() => {
            Error::Limit { pointer: pointer.into(), what, actual, limit }
        }
        Error::MissingAsset { name, pointer: p } if p.is_empty() => {
            Error::MissingAsset { name, pointer: pointer.into() }
        }
        e => e,
    }
}
