//! The scene format: JSON bytes in, a validated [`Scene`] out.
//!
//! This stage takes the bytes of one scene document (SCENE.md, format version 1) and gives plain
//! Rust data, or errors that say exactly where the document is wrong. It does no I/O and decodes
//! no images: map and model names stay names, resolved later against [`Assets`] or the
//! procedural `maps`. Units are metres and degrees, the world is right-handed with y up (as
//! glTF), colours are linear RGB, and alpha (`background`, layers) is premultiplied.
//!
//! The steps, each its own function so callers can stop where they need:
//! - [`parse_unvalidated`]: syntax ([`Error::Json`], line and column), then types through serde
//!   with `deny_unknown_fields` ([`Error::Scene`] at the RFC 6901 pointer of the bad value);
//! - [`validate`]: ranges, cross references and [`Limits`], *every* problem, in document order;
//!   [`parse`] / [`parse_with`] do both and return the first problem;
//! - [`unsupported`]: features parsed but not rendered by this build ([`Error::Unsupported`]);
//! - [`missing_assets`]: names that are neither procedural nor uploaded ([`Error::MissingAsset`]).
//!
//! The types are the format: field names are a public contract, and [`json_schema`] is generated
//! from them (descriptions from their doc comments), so the schema cannot drift from the parser.
//!
//! **Architecture invariant:** no input makes this module panic or recurse without bound; a
//! hostile document costs an error, not the process.
//!
//! [`Assets`]: crate::assets::Assets
//! [`Limits`]: crate::limits::Limits
//! [`Error::Json`]: crate::error::Error::Json
//! [`Error::Scene`]: crate::error::Error::Scene
//! [`Error::Unsupported`]: crate::error::Error::Unsupported
//! [`Error::MissingAsset`]: crate::error::Error::MissingAsset

mod check;
mod composite;
mod material;
mod object;
mod parse;
mod pointer;
mod query;
mod types;
mod unique;
mod unsupported;
mod validate;
mod validate_materials;
mod validate_objects;

#[cfg(test)]
mod tests;

pub use check::check_asset_name;
pub use composite::{Composite, Operator};
pub use material::{
    Bump, BumpSource, CheckerMap, Cull, Displacement, Filter, GradientDirection, GradientMap, MapDef,
    Material, NoiseMap, Reflection, ReflectionSource, TextureRef, Wrap,
};
pub use object::{BoxMesh, MeshSource, Object, PlaneMesh, Scale, SphereMesh, Transform};
pub use parse::{parse, parse_unvalidated, parse_with};
pub use query::missing_assets;
pub use types::{
    Camera, CubeSource, DirectionalLight, Encoding, Environment, EnvironmentSource, ImageSpec, Interpolation,
    Light, PointLight, Scene, Shadow, SpotLight,
};
pub use unsupported::unsupported;
pub use validate::{MAX_DISPLACEMENT_LEVEL, MAX_OCTAVES, MAX_PCF, MAX_SPHERE_VERTICES, validate};

/// The JSON Schema (draft 2020-12) of a scene document, with every field's description.
pub fn json_schema() -> serde_json::Value {
    let mut schema = serde_json::Value::from(schemars::schema_for!(Scene));
    shortest_floats(&mut schema);
    schema
}

/// Writes the `f32` defaults as written in the source (`0.05`, not `0.05000000074505806`, which
/// is what widening them to `f64` gives).
fn shortest_floats(v: &mut serde_json::Value) {
    use serde_json::{Number, Value};
    match v {
        Value::Number(n) => {
            if let Some(x) = n.as_f64().filter(|_| n.is_f64())
                && f64::from(x as f32) == x
                && let Some(short) = (x as f32).to_string().parse().ok().and_then(Number::from_f64)
            {
                *n = short;
            }
        }
        Value::Array(items) => items.iter_mut().for_each(shortest_floats),
        Value::Object(map) => map.values_mut().for_each(shortest_floats),
        _ => {}
    }
}
