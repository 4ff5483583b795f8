//! Every limit the core enforces, in one place, with the defaults of CONTRACT.md.
//!
//! A limit is checked before the work it bounds is done (allocation, decoding, tessellation),
//! so that a hostile scene costs a clear error, not memory or time.

use std::time::Duration;

/// Limits on what one render may ask for.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Largest output width in pixels.
    pub max_width: u32,
    /// Largest output height in pixels.
    pub max_height: u32,
    /// Most samples per pixel (supersampling).
    pub max_samples: u32,
    /// Largest decoded map side, in texels.
    pub max_map_side: u32,
    /// Largest decoded map, in bytes (as decoded, before mip chains).
    pub max_map_bytes: u64,
    /// Most triangles in the scene after tessellation.
    pub max_triangles: u64,
    /// Largest shadow map side.
    pub max_shadow_size: u32,
    /// Largest dynamic cube face side.
    pub max_cube_face: u32,
    /// Most layers.
    pub max_layers: u32,
    /// Deepest composite expression.
    pub max_composite_depth: u32,
    /// Longest a render may take.
    pub render_time: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_width: 4096,
            max_height: 4096,
            max_samples: 16,
            max_map_side: 8192,
            max_map_bytes: 256 << 20,
            max_triangles: 8_000_000,
            max_shadow_size: 8192,
            max_cube_face: 2048,
            max_layers: 32,
            max_composite_depth: 64,
            render_time: Duration::from_secs(30),
        }
    }
}
