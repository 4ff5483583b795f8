//! Binning: triangles into the screen tiles their bounding boxes touch.
//!
//! Triangles are cut into fixed-size chunks (never a function of the thread count); chunks are
//! binned in parallel, each into its own per-tile lists, and every tile later replays the chunks
//! in submission order. Tile lists hold a chunk-local triangle index; the set-up triangle is
//! recomputed from the projected vertices when the tile is walked (cheaper than storing it),
//! except for clipped pieces, which are stored once per chunk.

use rayon::prelude::*;

use super::clip::clip_triangle;
use super::setup::{Tri, setup};
use super::vertex::to_window;
use super::{Draw, RasterStats, TileRect, Viewport};
use crate::cancel::Cancel;
use crate::error::Result;

/// Triangles per chunk.
const CHUNK: usize = 8192;
/// Tag of a tile-list entry that refers to a stored, clipped piece.
const CLIPPED: u32 = 1 << 31;

struct Chunk {
    draw: usize,
    first: usize,
    /// Per tile, the chunk-local triangles (or `CLIPPED | piece`) touching it.
    lists: Vec<Vec<u32>>,
    clipped: Vec<Tri>,
    stats: RasterStats,
}

/// The binned scene.
pub struct Bins {
    tile: u32,
    tiles_x: u32,
    tiles_y: u32,
    vp: Viewport,
    chunks: Vec<Chunk>,
    /// Counters.
    pub stats: RasterStats,
}

/// Bins every triangle of `draws`.
pub fn bin(draws: &[Draw<'_>], vp: Viewport, tile: u32, cancel: &Cancel) -> Result<Bins> {
    let tile = tile.max(1);
    let tiles_x = vp.width.div_ceil(tile);
    let tiles_y = vp.height.div_ceil(tile);
    let mut work = Vec::new();
    for (d, draw) in draws.iter().enumerate() {
        let n = draw.indices.len() / 3;
        for first in (0..n).step_by(CHUNK) {
            work.push((d, first, (first + CHUNK).min(n)));
        }
    }
    let chunks: Vec<Option<Chunk>> = work
        .par_iter()
        .map(|&(d, first, end)| {
            if cancel.reason().is_some() {
                return None;
            }
            Some(bin_chunk(&draws[d], d, first, end, vp, tile, tiles_x, tiles_y))
        })
        .collect();
    cancel.check()?;
    let chunks: Vec<Chunk> = chunks.into_iter().map(|c| c.expect("checked by cancel")).collect();
    let mut stats = RasterStats::default();
    for c in &chunks {
        stats.triangles_in += c.stats.triangles_in;
        stats.triangles_rasterized += c.stats.triangles_rasterized;
        stats.triangles_clipped += c.stats.triangles_clipped;
    }
    Ok(Bins { tile, tiles_x, tiles_y, vp, chunks, stats })
}

#[allow(clippy::too_many_arguments)]
fn bin_chunk(
    draw: &Draw<'_>,
    d: usize,
    first: usize,
    end: usize,
    vp: Viewport,
    tile: u32,
    tiles_x: u32,
    tiles_y: u32,
) -> Chunk {
    let mut lists: Vec<Vec<u32>> = (0..tiles_x * tiles_y).map(|_| Vec::new()).collect();
    let mut clipped = Vec::new();
    let mut stats = RasterStats { triangles_in: (end - first) as u64, ..Default::default() };
    let add = |lists: &mut Vec<Vec<u32>>, b: [u32; 4], entry: u32| {
        let (tx0, ty0, tx1, ty1) = (b[0] / tile, b[1] / tile, b[2] / tile, b[3] / tile);
        for ty in ty0..=ty1 {
            for tx in tx0..=tx1 {
                lists[(ty * tiles_x + tx) as usize].push(entry);
            }
        }
    };
    for t in first..end {
        let idx = &draw.indices[3 * t..3 * t + 3];
        let (a, b, c) = (idx[0] as usize, idx[1] as usize, idx[2] as usize);
        let s = [draw.screen[a], draw.screen[b], draw.screen[c]];
        let any = s[0].out | s[1].out | s[2].out;
        let id = draw.first_id + t as u32;
        if any == 0 {
            if let Some(tri) = setup(s, draw.cull, id, vp) {
                stats.triangles_rasterized += 1;
                add(&mut lists, tri.bbox, (t - first) as u32);
            }
        } else if s[0].out & s[1].out & s[2].out == 0 {
            stats.triangles_clipped += 1;
            let poly = clip_triangle([draw.clip[a], draw.clip[b], draw.clip[c]], any);
            if poly.len < 3 {
                continue;
            }
            let p0 = to_window(poly.v[0], vp);
            for k in 1..poly.len - 1 {
                let piece = [p0, to_window(poly.v[k], vp), to_window(poly.v[k + 1], vp)];
                if let Some(tri) = setup(piece, draw.cull, id, vp) {
                    stats.triangles_rasterized += 1;
                    add(&mut lists, tri.bbox, CLIPPED | clipped.len() as u32);
                    clipped.push(tri);
                }
            }
        }
    }
    Chunk { draw: d, first, lists, clipped, stats }
}

impl Bins {
    /// The tiles, row-major.
    pub fn rects(&self) -> Vec<TileRect> {
        let mut r = Vec::with_capacity((self.tiles_x * self.tiles_y) as usize);
        for ty in 0..self.tiles_y {
            for tx in 0..self.tiles_x {
                let (x0, y0) = (tx * self.tile, ty * self.tile);
                r.push(TileRect {
                    x0,
                    y0,
                    w: self.tile.min(self.vp.width - x0),
                    h: self.tile.min(self.vp.height - y0),
                });
            }
        }
        r
    }

    /// Calls `f` with every triangle binned to tile `t`, in submission order.
    #[inline]
    pub fn replay(&self, t: usize, draws: &[Draw<'_>], mut f: impl FnMut(&Tri)) {
        for chunk in &self.chunks {
            let list = &chunk.lists[t];
            if list.is_empty() {
                continue;
            }
            let draw = &draws[chunk.draw];
            for &e in list {
                if e & CLIPPED != 0 {
                    f(&chunk.clipped[(e & !CLIPPED) as usize]);
                } else {
                    let tri = chunk.first + e as usize;
                    let idx = &draw.indices[3 * tri..3 * tri + 3];
                    let s = [
                        draw.screen[idx[0] as usize],
                        draw.screen[idx[1] as usize],
                        draw.screen[idx[2] as usize],
                    ];
                    if let Some(tri) = setup(s, draw.cull, draw.first_id + tri as u32, self.vp) {
                        f(&tri);
                    }
                }
            }
        }
    }
}
