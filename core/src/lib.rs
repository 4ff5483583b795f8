//! # tessel-core
//!
//! Tessel's CPU rasterizer: a scene and the bytes of its maps and models in, pixels out.
//!
//! The pipeline, one module per stage (see ARCHITECTURE.md for the whole map):
//!
//! 1. [`scene`] — the JSON scene format: types, defaults, validation with JSON pointers.
//! 2. [`decode`] — bytes to meshes and images (glTF, PNG, JPEG, EXR), with limits.
//! 3. [`geometry`] — meshes: primitives, glTF geometry, transforms.
//! 4. [`passes`] — what the scene needs, as passes that depend on other passes.
//! 5. [`raster`] — clip, triangle setup, fixed-point edge walk, tiles, depth: a visibility buffer.
//! 6. [`shade`] — attribute interpolation and lighting, per sample of the visibility buffer.
//! 7. [`output`] — resolve, encode to PNG/EXR bytes.
//!
//! **Architecture invariant:** the core does no I/O. It takes bytes and returns pixels.
#![deny(missing_docs)]

pub mod assets;
pub mod cancel;
pub mod color;
pub mod composite;
pub mod cpu;
pub mod decode;
pub mod error;
pub mod geometry;
pub mod image;
pub mod limits;
pub mod output;
pub mod passes;
pub mod raster;
pub mod scene;
pub mod shade;
pub mod texture;

#[cfg(test)]
mod test_rng;

pub use assets::Assets;
pub use cancel::Cancel;
pub use error::{Error, Result};
pub use limits::Limits;
pub use passes::{Frame, Outputs, Prepared, prepare, prepare_with, render, render_with};

/// Parses, prepares and renders a scene document in one call (the convenience path; a
/// benchmark calls [`prepare`] once and [`render`] per frame).
pub fn render_scene(json: &[u8], assets: &Assets, limits: &Limits, cancel: &Cancel) -> Result<Frame> {
    let scene = scene::parse_with(json, limits)?;
    let prepared = prepare_with(&scene, assets, limits, cancel)?;
    render(&prepared, cancel)
}
