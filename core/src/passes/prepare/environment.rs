//! The environment step: the scene's `environment` decoded into an [`Environment`], its shape
//! checked (refused with the field's pointer rather than shown wrong).
//!
//! **Takes** the scene's `environment` and the uploaded images; **gives** the cube's six faces
//! (from six images, or cut from one cross), the lat-long map or the sphere map, linear light
//! (8-bit images sRGB-decoded, EXR as it is). Refused: cube faces that are not square or not of
//! one size, a cross that is not 4:3 or 3:4 in whole faces, a lat-long that is not 2:1, a
//! sphere map that is not square. NaN and infinite EXR samples are made finite by the decoder,
//! as for every map (NaN to 0, infinities to ±65504: a sun brighter than any half float).

use crate::assets::Assets;
use crate::decode::image::decode_image;
use crate::error::{Error, Result};
use crate::limits::Limits;
use crate::scene::{CubeSource, EnvironmentSource, Scene};
use crate::shade::environment::{EnvMap, Environment, cross_faces};
use crate::texture::{Level, Usage};

/// The scene's environment, if it has one.
pub(super) fn environment(scene: &Scene, assets: &Assets, limits: &Limits) -> Result<Option<Environment>> {
    let Some(env) = &scene.environment else { return Ok(None) };
    let Some(source) = env.source() else {
        return Err(Error::scene("/environment", "needs exactly one of `cube`, `latlong` or `sphere`"));
    };
    let load = |name: &str, pointer: &str| -> Result<Level> {
        let bytes = assets
            .get(name)
            .ok_or_else(|| Error::MissingAsset { name: name.to_string(), pointer: pointer.to_string() })?;
        let texture = decode_image(name, bytes, Usage::Color, limits)?;
        texture.levels.into_iter().next().ok_or_else(|| Error::Internal(format!("{name}: no level")))
    };
    let map = match source {
        EnvironmentSource::Cube(CubeSource::Faces(names)) => {
            let mut faces = Vec::with_capacity(6);
            for (k, name) in names.iter().enumerate() {
                let pointer = format!("/environment/cube/{k}");
                let face = load(name, &pointer)?;
                if face.width != face.height {
                    return Err(Error::scene(
                        pointer,
                        format!("a cube face must be square; `{name}` is {}×{}", face.width, face.height),
                    ));
                }
                if let Some(first) = faces.first().map(|f: &Level| f.width).filter(|&w| w != face.width) {
                    return Err(Error::scene(
                        pointer,
                        format!(
                            "the cube's faces must be of one size; `{name}` is {0}×{0}, face 0 is {first}×{first}",
                            face.width
                        ),
                    ));
                }
                faces.push(face);
            }
            let faces: [Level; 6] = faces.try_into().map_err(|_| Error::Internal("six faces".into()))?;
            EnvMap::Cube(Box::new(faces))
        }
        EnvironmentSource::Cube(CubeSource::Cross(name)) => {
            let pointer = "/environment/cube";
            let cross = load(name, pointer)?;
            let faces = cross_faces(&cross).ok_or_else(|| {
                Error::scene(
                    pointer,
                    format!(
                        "a cube cross must be 4:3 (horizontal) or 3:4 (vertical) in whole faces; `{name}` is {}×{}",
                        cross.width, cross.height
                    ),
                )
            })?;
            EnvMap::Cube(Box::new(faces))
        }
        EnvironmentSource::Latlong(name) => {
            let pointer = "/environment/latlong";
            let l = load(name, pointer)?;
            if l.width != 2 * l.height {
                return Err(Error::scene(
                    pointer,
                    format!("a lat-long map must be 2:1; `{name}` is {}×{}", l.width, l.height),
                ));
            }
            EnvMap::LatLong(l)
        }
        EnvironmentSource::Sphere(name) => {
            let pointer = "/environment/sphere";
            let l = load(name, pointer)?;
            if l.width != l.height {
                return Err(Error::scene(
                    pointer,
                    format!("a sphere map must be square; `{name}` is {}×{}", l.width, l.height),
                ));
            }
            EnvMap::Sphere(l)
        }
    };
    Ok(Some(Environment { map, intensity: env.intensity }))
}
