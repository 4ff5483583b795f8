//! Render targets kept from frame to frame.
//!
//! A GPU's framebuffer outlives its frames; so do ours. The frame-sized buffers of a frame
//! (layer colour and depth, the final image) handed back with [`Prepared::recycle`] are taken
//! again by the next frame of the same prepared scene, instead of being allocated, zeroed by the
//! allocator and faulted in page by page every frame. So is each band's working memory (the
//! tile's visibility buffer and the shading scratch), and the texels of the maps a frame's
//! passes write for later passes to sample (a depth map's texels are a colour buffer of the
//! same size: they come from, and go back to, the colour pool at the end of the frame).
//!
//! **Invariant.** A buffer taken from here holds whatever the last frame left in it: whoever
//! takes one writes every element before anything reads it. The passes do (every tile writes
//! all its pixels and depths, every composite all of its output); the tests poison recycled
//! buffers with NaN and compare the next frame with a fresh render, bit for bit.
//!
//! [`Prepared::recycle`]: super::Prepared::recycle

use std::fmt;
use std::sync::Mutex;

use super::frame::LayerImage;
use crate::raster::TileMemory;
use crate::shade::ShadeScratch;

/// At most this many buffers of each kind are kept (more are freed).
const KEPT: usize = 8;

/// The working memory of one band of tiles: the tile's visibility buffer, the shading scratch
/// and the supersampled tile.
#[derive(Debug, Default)]
pub struct BandScratch {
    /// The tile's visibility buffer.
    pub tile: TileMemory,
    /// What shading reuses from tile to tile.
    pub shade: ShadeScratch,
    /// The tile's shaded samples (supersampled frames only).
    pub samples: Vec<[f32; 4]>,
}

/// Buffers kept for the next frame (empty when cloned: a clone renders into its own).
#[derive(Default)]
pub struct Targets {
    color: Mutex<Vec<Vec<[f32; 4]>>>,
    depth: Mutex<Vec<Vec<f32>>>,
    bands: Mutex<Vec<BandScratch>>,
}

impl Clone for Targets {
    fn clone(&self) -> Self {
        Targets::default()
    }
}

impl fmt::Debug for Targets {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Targets")
            .field("color", &self.color.lock().map_or(0, |v| v.len()))
            .field("depth", &self.depth.lock().map_or(0, |v| v.len()))
            .field("bands", &self.bands.lock().map_or(0, |v| v.len()))
            .finish()
    }
}

/// A kept buffer of exactly `n` elements, else a new one filled with `fill`.
fn take<T: Copy>(pool: &Mutex<Vec<Vec<T>>>, n: usize, fill: T) -> Vec<T> {
    let kept = pool.lock().ok().and_then(|mut p| {
        let k = p.iter().position(|v| v.len() == n)?;
        Some(p.swap_remove(k))
    });
    kept.unwrap_or_else(|| vec![fill; n])
}

fn give<T>(pool: &Mutex<Vec<T>>, item: T) {
    if let Ok(mut p) = pool.lock()
        && p.len() < KEPT
    {
        p.push(item);
    }
}

impl Targets {
    /// A colour buffer of `n` pixels, **with unspecified contents** (see the module's invariant).
    pub fn color(&self, n: usize) -> Vec<[f32; 4]> {
        take(&self.color, n, [0.0; 4])
    }

    /// A depth buffer of `n` pixels, with unspecified contents.
    pub fn depth(&self, n: usize) -> Vec<f32> {
        take(&self.depth, n, 1.0)
    }

    /// `count` bands' working memory (kept ones first).
    pub fn bands(&self, count: usize) -> Vec<BandScratch> {
        let mut out: Vec<BandScratch> = match self.bands.lock() {
            Ok(mut p) => {
                let keep = p.len().saturating_sub(count);
                p.split_off(keep)
            }
            Err(_) => Vec::new(),
        };
        out.resize_with(count, BandScratch::default);
        out
    }

    /// Frees every kept buffer.
    pub fn clear(&self) {
        if let Ok(mut p) = self.color.lock() {
            p.clear();
        }
        if let Ok(mut p) = self.depth.lock() {
            p.clear();
        }
        if let Ok(mut p) = self.bands.lock() {
            p.clear();
        }
    }

    /// Keeps a colour buffer for a later frame.
    pub fn give_color(&self, v: Vec<[f32; 4]>) {
        if !v.is_empty() {
            give(&self.color, v);
        }
    }

    /// Keeps a depth buffer for a later frame.
    pub fn give_depth(&self, v: Vec<f32>) {
        if !v.is_empty() {
            give(&self.depth, v);
        }
    }

    /// Keeps a layer's colour and depth for a later frame.
    pub fn give_layer(&self, l: LayerImage) {
        self.give_color(l.color.pixels);
        self.give_depth(l.depth.depth);
    }

    /// Keeps bands' working memory for a later frame.
    pub fn give_bands(&self, bands: impl IntoIterator<Item = BandScratch>) {
        if let Ok(mut p) = self.bands.lock() {
            let room = (4 * KEPT).saturating_sub(p.len());
            p.extend(bands.into_iter().take(room));
        }
    }
}
