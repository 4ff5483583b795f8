//! # Rasterization: clip-space triangles in, a visibility buffer out
//!
//! The rasterizer takes triangles whose vertices are already in homogeneous clip space
//! (`clip = P · V · M · p`, OpenGL conventions, NDC z in [−1, 1]) and produces, tile by tile, a
//! *visibility buffer*: for every sample the window depth (in [0, 1], 1 = nothing) and the id of
//! the nearest triangle. It does not interpolate or shade anything; [`crate::shade`] does that
//! per sample from the triangle id, which keeps shading cost proportional to visible samples.
//!
//! Stages, one module each:
//! - [`vertex`]: clip space → fixed-point window coordinates (8 sub-pixel bits) plus outcodes.
//! - [`clip`]: homogeneous clipping of the rare triangles that cross the near or far plane or
//!   leave the guard band (±[`GUARD`] in NDC); the rest are never clipped.
//! - [`setup`]: edge functions, orientation and culling, the top-left fill rule, depth plane.
//! - [`bin`]: triangles into screen tiles, in submission order, in parallel chunks.
//! - [`tile`]: the per-tile edge walk and depth test (LESS), in parallel over tiles.
//!
//! Window space is the *sample grid*: the image size times the supersampling factor per axis,
//! x to the right, y **down** (row 0 at the top), sample (i, j) centred at (i + ½, j + ½).
//!
//! **Invariants.** Every sample is covered by at most one triangle of a watertight mesh (shared
//! edges are owned by exactly one side, by the top-left rule on exact integer edge functions).
//! The output depends only on the input and the tile size, never on the number of threads:
//! chunks have a fixed size and each tile replays the chunks in submission order.

pub mod bin;
pub mod clip;
pub mod setup;
pub mod tile;
pub mod vertex;

use glam::Vec4;
use rayon::prelude::*;

use crate::cancel::Cancel;
use crate::error::Result;

pub use vertex::ScreenVertex;

/// Sub-pixel precision of window coordinates.
pub const SUBPIXEL_BITS: u32 = 8;
/// One sample in fixed point.
pub const ONE: i64 = 1 << SUBPIXEL_BITS;
/// The guard band, in NDC units: triangles inside |x|, |y| ≤ GUARD·w are never clipped in x/y.
pub const GUARD: f32 = 8.0;
/// The id of a sample no triangle covers.
pub const EMPTY: u32 = u32::MAX;
/// Largest sample-grid side the fixed-point range supports.
pub const MAX_GRID: u32 = 1 << 15;

/// Which faces to discard. Front faces are counter-clockwise in GL window space (y up).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Cull {
    /// Draw both sides.
    #[default]
    None,
    /// Discard back faces.
    Back,
    /// Discard front faces.
    Front,
}

impl Cull {
    /// The same faces of a mesh drawn mirrored (a model matrix of negative determinant, which
    /// turns its counter-clockwise faces clockwise on screen): back and front swap.
    pub fn mirrored(self) -> Cull {
        match self {
            Cull::None => Cull::None,
            Cull::Back => Cull::Front,
            Cull::Front => Cull::Back,
        }
    }
}

/// The sample grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Viewport {
    /// Width in samples.
    pub width: u32,
    /// Height in samples.
    pub height: u32,
}

/// One batch of triangles sharing vertex arrays (an object's mesh).
#[derive(Debug, Clone, Copy)]
pub struct Draw<'a> {
    /// Clip-space positions, one per vertex.
    pub clip: &'a [Vec4],
    /// The same vertices in window space (from [`vertex::project`]).
    pub screen: &'a [ScreenVertex],
    /// Triangle list into both arrays.
    pub indices: &'a [u32],
    /// Face culling.
    pub cull: Cull,
    /// Id of this draw's first triangle in the visibility buffer (triangle `t` gets `first_id + t`).
    pub first_id: u32,
}

/// A rectangle of the sample grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TileRect {
    /// Left sample column.
    pub x0: u32,
    /// Top sample row.
    pub y0: u32,
    /// Width in samples.
    pub w: u32,
    /// Height in samples.
    pub h: u32,
}

/// The visibility buffer of one tile, row-major within the tile.
#[derive(Debug)]
pub struct VisTile<'a> {
    /// Where the tile is.
    pub rect: TileRect,
    /// Window depth per sample (1 where empty).
    pub depth: &'a [f32],
    /// Triangle id per sample ([`EMPTY`] where empty); empty in a pass that keeps depth alone.
    pub ids: &'a [u32],
    /// No triangle reached the tile: every id is [`EMPTY`] and every depth 1.
    pub empty: bool,
}

/// A band's tile-sized visibility buffer, reused from tile to tile (and, kept by the caller,
/// from frame to frame).
#[derive(Debug, Default)]
pub struct TileMemory {
    /// Window depth per sample.
    pub depth: Vec<f32>,
    /// Triangle id per sample.
    pub ids: Vec<u32>,
}

/// Counters from one rasterization.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RasterStats {
    /// Triangles submitted.
    pub triangles_in: u64,
    /// Triangles (or clipped pieces) that reached a tile.
    pub triangles_rasterized: u64,
    /// Triangles that needed homogeneous clipping.
    pub triangles_clipped: u64,
}

/// The number of tile rows ("bands") of a viewport with tiles of side `tile`.
pub fn band_count(vp: Viewport, tile: u32) -> usize {
    vp.height.div_ceil(tile.clamp(1, 1024)) as usize
}

/// Rasterizes `draws` into a visibility buffer tile by tile. Tiles come in rows ("bands") of
/// `tile` sample rows; each band goes, with its tiles left to right, to one worker, which hands
/// every finished tile to `per_tile` together with `bands[k].1`, the caller's output for band k
/// (typically the band's rows of a frame-sized buffer, so tiles are written where they belong
/// with no copy and no locking). `bands[k].0` is the memory the band's tiles are rasterized
/// into (any contents: every tile resets what it uses).
///
/// `tile` is the tile side in samples; `bands.len()` must be [`band_count`]. Checks `cancel`
/// once per chunk of triangles and once per tile. With `ids` false (a pass that keeps depth
/// alone) the tiles' ids are neither kept nor written: [`VisTile::ids`] is empty, the depths
/// the same.
#[allow(clippy::too_many_arguments)]
pub fn rasterize<B, F>(
    draws: &[Draw<'_>],
    vp: Viewport,
    tile: u32,
    ids_too: bool,
    cancel: &Cancel,
    bands: Vec<(&mut TileMemory, B)>,
    per_tile: F,
) -> Result<RasterStats>
where
    B: Send,
    F: Fn(&VisTile<'_>, &mut B) + Sync,
{
    if vp.width > MAX_GRID || vp.height > MAX_GRID {
        return Err(crate::error::Error::Limit {
            pointer: "/image".into(),
            what: "sample grid side (image side × samples per axis)",
            actual: vp.width.max(vp.height) as u64,
            limit: MAX_GRID as u64,
        });
    }
    if bands.len() != band_count(vp, tile) {
        return Err(crate::error::Error::Internal(format!(
            "{} band outputs for {} bands",
            bands.len(),
            band_count(vp, tile)
        )));
    }
    let bins = bin::bin(draws, vp, tile, cancel)?;
    let rects = bins.rects();
    let tiles_x = bins.tiles_x() as usize;
    bands.into_par_iter().enumerate().for_each(|(ty, (memory, mut band))| {
        let side = tile.clamp(1, 1024) as usize;
        let TileMemory { depth, ids } = memory;
        depth.resize(side * side, 1.0);
        if ids_too {
            ids.resize(side * side, EMPTY);
        }
        // How much of the band's memory holds the clear (1 and EMPTY): a run of empty tiles
        // clears it once.
        let mut clear = 0usize;
        for tx in 0..tiles_x {
            if cancel.reason().is_some() {
                return;
            }
            let t = ty * tiles_x + tx;
            let rect = rects[t];
            let n = (rect.w * rect.h) as usize;
            if clear < n {
                depth[..n].fill(1.0);
                if ids_too {
                    ids[..n].fill(EMPTY);
                }
                clear = n;
            }
            let ids = if ids_too { &mut ids[..n] } else { &mut [][..] };
            let mut empty = true;
            bins.replay(t, |tri| {
                empty = false;
                if ids_too {
                    tile::raster(tri, rect, &mut depth[..n], ids);
                } else {
                    tile::raster_depth(tri, rect, &mut depth[..n]);
                }
            });
            if !empty {
                clear = 0;
            }
            per_tile(&VisTile { rect, depth: &depth[..n], ids, empty }, &mut band);
        }
    });
    cancel.check()?;
    Ok(bins.stats)
}
