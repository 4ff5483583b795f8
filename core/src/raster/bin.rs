//! Binning: set-up triangles into the screen tiles their bounding boxes touch.
//!
//! Triangles are cut into fixed-size chunks (never a function of the thread count); chunks are
//! set up and binned in parallel, each into its own per-tile lists, and every tile later
//! replays the chunks in submission order. Each chunk keeps its set-up triangles (48 bytes each)
//! once, and per tile the indices of those touching it, so no triangle is set up twice.
//!
//! A chunk's lists are one array sorted by tile (a counting sort): setup counts the triangles
//! of each tile, a prefix sum gives each tile its range, and a second pass over the chunk's
//! tile spans fills the ranges in submission order.

use rayon::prelude::*;

use super::clip::clip_triangle;
use super::setup::{SetUp, Tri, setup};
use super::vertex::to_window;
use super::{Draw, RasterStats, TileRect, Viewport};
use crate::cancel::Cancel;
use crate::error::Result;

/// Triangles per chunk.
const CHUNK: usize = 32768;

struct Chunk {
    /// The chunk's set-up triangles, in submission order.
    tris: Vec<Tri>,
    /// Per tile `t`, `list[start[t]..start[t + 1]]` are the indices into `tris` of the
    /// triangles touching it, ascending.
    start: Vec<usize>,
    /// The per-tile index lists, one after another.
    list: Vec<u32>,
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

/// Exact `x / d` for `x < 2^16`, `d ≤ 2^10`, by multiplication.
#[derive(Clone, Copy)]
struct Divider(u64);

impl Divider {
    fn new(d: u32) -> Self {
        Divider((1u64 << 32).div_ceil(d as u64))
    }
    #[inline(always)]
    fn div(self, x: u32) -> u32 {
        ((x as u64 * self.0) >> 32) as u32
    }
}

/// Sets up and bins every triangle of `draws`.
pub fn bin(draws: &[Draw<'_>], vp: Viewport, tile: u32, cancel: &Cancel) -> Result<Bins> {
    let tile = tile.clamp(1, 1024);
    let tiles_x = vp.width.div_ceil(tile);
    let tiles_y = vp.height.div_ceil(tile);
    let mut work = Vec::new();
    for (d, draw) in draws.iter().enumerate() {
        let n = draw.indices.len() / 3;
        for first in (0..n).step_by(CHUNK) {
            work.push((d, first, (first + CHUNK).min(n)));
        }
    }
    let grid = Grid { tiles_x, tiles: (tiles_x * tiles_y) as usize, div: Divider::new(tile) };
    let chunks: Vec<Option<Chunk>> = work
        .par_iter()
        .map(|&(d, first, end)| {
            if cancel.reason().is_some() {
                return None;
            }
            Some(bin_chunk(&draws[d], first, end, vp, grid))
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

#[derive(Clone, Copy)]
struct Grid {
    tiles_x: u32,
    tiles: usize,
    div: Divider,
}

/// Where a kept triangle goes: its tile, or [`MANY`] when it touches several.
type Home = u32;
/// The [`Home`] of a triangle touching more than one tile (found again from its box).
const MANY: Home = u32::MAX;

impl Grid {
    /// The tile of an inclusive sample box within one tile, else [`MANY`].
    #[inline(always)]
    fn home(&self, b: [u32; 4]) -> Home {
        let d = self.div;
        let (tx0, ty0, tx1, ty1) = (d.div(b[0]), d.div(b[1]), d.div(b[2]), d.div(b[3]));
        if tx0 == tx1 && ty0 == ty1 { ty0 * self.tiles_x + tx0 } else { MANY }
    }

    /// Calls `f` with every tile an inclusive sample box touches, row by row.
    #[inline(always)]
    fn for_each(&self, b: [u32; 4], mut f: impl FnMut(usize)) {
        let d = self.div;
        let tx = self.tiles_x as usize;
        for ty in d.div(b[1]) as usize..=d.div(b[3]) as usize {
            for tx0 in d.div(b[0]) as usize..=d.div(b[2]) as usize {
                f(ty * tx + tx0);
            }
        }
    }
}

/// Keeps a set-up triangle: counts it (and, if it covers something, each tile it touches) and
/// appends it to the chunk's triangles, with its home tile.
#[inline(always)]
fn keep(
    s: Option<SetUp>,
    grid: Grid,
    tris: &mut Vec<Tri>,
    homes: &mut Vec<Home>,
    count: &mut [usize],
    stats: &mut RasterStats,
) {
    match s {
        None => {}
        Some(SetUp::Empty) => stats.triangles_rasterized += 1,
        Some(SetUp::Tri(tri, b)) => {
            stats.triangles_rasterized += 1;
            let home = grid.home(b);
            if home != MANY {
                count[home as usize + 1] += 1;
            } else {
                grid.for_each(b, |t| count[t + 1] += 1);
            }
            tris.push(tri);
            homes.push(home);
        }
    }
}

/// Sets up and bins triangles `first..end` of `draw`.
fn bin_chunk(draw: &Draw<'_>, first: usize, end: usize, vp: Viewport, grid: Grid) -> Chunk {
    let mut tris = Vec::with_capacity(end - first);
    let mut homes: Vec<Home> = Vec::with_capacity(end - first);
    // `count[t + 1]` counts tile t's triangles; the prefix sum turns it into `start`.
    let mut count = vec![0usize; grid.tiles + 1];
    let mut stats = RasterStats { triangles_in: (end - first) as u64, ..Default::default() };
    for (t, idx) in draw.indices[3 * first..3 * end].chunks_exact(3).enumerate() {
        let t = first + t;
        let (a, b, c) = (idx[0] as usize, idx[1] as usize, idx[2] as usize);
        let s = [draw.screen[a], draw.screen[b], draw.screen[c]];
        let any = s[0].out | s[1].out | s[2].out;
        let id = draw.first_id + t as u32;
        if any == 0 {
            keep(setup(s, draw.cull, id, vp), grid, &mut tris, &mut homes, &mut count, &mut stats);
        } else if s[0].out & s[1].out & s[2].out == 0 {
            stats.triangles_clipped += 1;
            let poly = clip_triangle([draw.clip[a], draw.clip[b], draw.clip[c]], any);
            if poly.len < 3 {
                continue;
            }
            let p0 = to_window(poly.v[0], vp);
            for k in 1..poly.len - 1 {
                let piece = [p0, to_window(poly.v[k], vp), to_window(poly.v[k + 1], vp)];
                keep(setup(piece, draw.cull, id, vp), grid, &mut tris, &mut homes, &mut count, &mut stats);
            }
        }
    }
    for t in 0..grid.tiles {
        count[t + 1] += count[t];
    }
    let start = count;
    let mut next = start.clone();
    let mut list = vec![0u32; start[grid.tiles]];
    for (k, &home) in homes.iter().enumerate() {
        let mut put = |t: usize| {
            list[next[t]] = k as u32;
            next[t] += 1;
        };
        if home != MANY {
            put(home as usize);
        } else {
            grid.for_each(tris[k].sample_box(vp), put);
        }
    }
    Chunk { tris, start, list, stats }
}

impl Bins {
    /// Tiles per row.
    pub fn tiles_x(&self) -> u32 {
        self.tiles_x
    }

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
    pub fn replay(&self, t: usize, mut f: impl FnMut(&Tri)) {
        for chunk in &self.chunks {
            let (a, b) = (chunk.start[t], chunk.start[t + 1]);
            for &k in &chunk.list[a..b] {
                f(&chunk.tris[k as usize]);
            }
        }
    }
}
