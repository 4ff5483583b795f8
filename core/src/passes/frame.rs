//! A rendered frame: the final image, every layer with its depth, timings and counters.

use std::time::Instant;

use crate::image::{DepthImage, RgbaImage};

/// One layer's output.
#[derive(Debug, Clone)]
pub struct LayerImage {
    /// Layer name.
    pub name: String,
    /// Premultiplied linear colour (transparent where nothing was drawn).
    pub color: RgbaImage,
    /// Window depth, nearest sample per pixel.
    pub depth: DepthImage,
}

/// One shadow map's output.
#[derive(Debug, Clone)]
pub struct ShadowImage {
    /// Its pass's name without `shadow:` (`light0`, or `light0:+x` for a cube face).
    pub name: String,
    /// Window depth from the light, 1 where nothing was drawn, row 0 at the top.
    pub depth: DepthImage,
}

/// How long one pass took.
#[derive(Debug, Clone, PartialEq)]
pub struct PassTiming {
    /// Pass name (a layer name, `composite`, later `shadow:<light>`...).
    pub name: String,
    /// Milliseconds.
    pub ms: f64,
}

impl PassTiming {
    /// The time from `start` to now.
    pub fn since(name: String, start: Instant) -> Self {
        PassTiming { name, ms: start.elapsed().as_secs_f64() * 1e3 }
    }
}

/// Counters of one frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameStats {
    /// Triangles submitted to the rasterizer.
    pub triangles_in: u64,
    /// Triangles (or clipped pieces) that reached a tile.
    pub triangles_rasterized: u64,
    /// Triangles that needed homogeneous clipping.
    pub triangles_clipped: u64,
    /// Triangles made by tessellation.
    pub tessellated_triangles: u64,
    /// Mip levels built on demand so far for the prepared scene's maps (by this frame or an
    /// earlier one: a chain is built once, by the first minified lookup).
    pub mip_levels_built: u64,
    /// Worker threads.
    pub threads: u32,
    /// Output width.
    pub width: u32,
    /// Output height.
    pub height: u32,
}

/// The result of a render.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The final composite over the background: premultiplied linear RGBA.
    pub image: RgbaImage,
    /// Every layer, in stacking order (bottom first).
    pub layers: Vec<LayerImage>,
    /// Every shadow map, in the order rendered (kept when the layers are).
    pub shadow_maps: Vec<ShadowImage>,
    /// Per-pass timings, in the order run.
    pub passes: Vec<PassTiming>,
    /// Counters.
    pub stats: FrameStats,
}
