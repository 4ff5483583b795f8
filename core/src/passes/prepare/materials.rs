//! The materials step: each scene material some drawn object uses, with its maps bound, as the
//! shading parameters of [`SurfaceMaterial`].

use std::collections::BTreeMap;

use glam::Vec3;

use super::super::convert;
use super::maps::MapTable;
use crate::cancel::Cancel;
use crate::error::{Error, Result};
use crate::scene::{self, BumpSource, Scene};
use crate::shade::{AlphaMode, BumpKind, BumpMap, MaterialMaps, SurfaceMaterial};

/// The maps of every material that an object `drawn` accepts uses, by name, bound. Only these
/// materials' maps are decoded.
pub(super) fn bind_used<'s>(
    scene: &'s Scene,
    drawn: impl Fn(&scene::Object) -> bool,
    maps: &mut MapTable<'_>,
    cancel: &Cancel,
) -> Result<BTreeMap<&'s str, MaterialMaps>> {
    let mut bound = BTreeMap::new();
    for (name, m) in &scene.materials {
        if !scene.objects.iter().filter(|o| drawn(o)).any(|o| o.material.as_deref() == Some(name.as_str())) {
            continue;
        }
        cancel.check()?;
        let color = match &m.texture {
            Some(t) => {
                Some(maps.bind(t).map_err(|e| with_pointer(e, &format!("/materials/{name}/texture/map")))?)
            }
            None => None,
        };
        // A bump of scale 0 changes nothing: no map is read for it.
        let bump = match (&m.bump, m.bump.as_ref().and_then(scene::Bump::source)) {
            (Some(b), Some(source)) if b.scale != 0.0 && !m.unlit => {
                let (kind, map, key) = match source {
                    BumpSource::Height(n) => (BumpKind::Height, n, "height"),
                    BumpSource::Vectors(n) => (BumpKind::Vectors, n, "vectors"),
                    BumpSource::Normal(n) => (BumpKind::Normal, n, "normal"),
                };
                let t = scene::TextureRef {
                    map: map.to_owned(),
                    filter: b.filter,
                    wrap: b.wrap,
                    anisotropy: 16,
                    data: true,
                };
                // A height map is read as its slopes: one lookup per sample.
                let bound = if kind == BumpKind::Height { maps.bind_slopes(&t) } else { maps.bind(&t) };
                let map = bound.map_err(|e| with_pointer(e, &format!("/materials/{name}/bump/{key}")))?;
                Some(BumpMap { kind, map, scale: b.scale })
            }
            _ => None,
        };
        bound.insert(name.as_str(), MaterialMaps { color, emission: None, bump });
    }
    Ok(bound)
}

/// A scene material's shading parameters, its colour times `tint` and its alpha times `alpha`
/// (a glTF base colour factor), reading `maps`.
pub(super) fn surface(m: &scene::Material, tint: Vec3, alpha: f32, maps: MaterialMaps) -> SurfaceMaterial {
    SurfaceMaterial {
        color: convert::vec3(m.color) * tint,
        alpha: m.alpha * alpha,
        specular: m.specular,
        shininess: m.shininess,
        unlit: m.unlit,
        emissive: Vec3::ZERO,
        alpha_mode: AlphaMode::Blend,
        maps,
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
