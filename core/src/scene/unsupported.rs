//! The features this build parses and validates but cannot render yet.
//!
//! This is the one list of them: when a feature lands, delete its line in [`unsupported`] (and
//! its test). A render should refuse a scene for which this returns anything, so no one gets a
//! silently wrong picture.

use super::pointer::join;
use super::types::Scene;
use crate::error::Error;

/// Every use of a not-yet-implemented feature, as [`Error::Unsupported`] at its pointer, in
/// document order.
pub fn unsupported(scene: &Scene) -> Vec<Error> {
    let mut out = Vec::new();
    let mut flag = |pointer: String, feature: &str| out.push(Error::unsupported(pointer, feature));

    for (name, m) in &scene.materials {
        let p = join("/materials", name);
        if m.reflection.is_some() {
            flag(join(&p, "reflection"), "reflections");
        }
    }
    out
}
