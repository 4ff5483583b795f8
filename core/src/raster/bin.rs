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
use super::setup::{Keep, Tri, setup_into};
use super::vertex::to_window;
use super::{Cull, Draw, RasterStats, TileRect, Viewport};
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

/// Exact `x / d` for `x < 2^16`, `d ≤ 2^10`, by multiplication; by a shift when `S` is not
/// zero (then `d` must be `2^S`).
#[derive(Clone, Copy)]
struct Divider<const S: u32>(u64);

impl<const S: u32> Divider<S> {
    fn new(d: u32) -> Self {
        debug_assert!(S == 0 || d == 1 << S);
        Divider((1u64 << 32).div_ceil(d as u64))
    }
    #[inline(always)]
    fn div(self, x: u32) -> u32 {
        if S != 0 { x >> S } else { ((x as u64 * self.0) >> 32) as u32 }
    }
}

/// The tile side whose division is a shift in the hot loop (the layers' tile).
const TILE_64: u32 = 64;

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
    let grid = Grid { tiles_x, tiles: (tiles_x * tiles_y) as usize, div: Divider::<0>::new(tile) };
    let grid64 = Grid { tiles_x, tiles: (tiles_x * tiles_y) as usize, div: Divider::<6>::new(TILE_64) };
    let chunks: Vec<Option<Chunk>> = work
        .par_iter()
        .map(|&(d, first, end)| {
            if cancel.reason().is_some() {
                return None;
            }
            Some(if tile == TILE_64 {
                bin_chunk(&draws[d], first, end, vp, grid64)
            } else {
                bin_chunk(&draws[d], first, end, vp, grid)
            })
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
struct Grid<const S: u32> {
    tiles_x: u32,
    tiles: usize,
    div: Divider<S>,
}

/// Where a kept triangle goes: its tile, or [`MANY`] when it touches several.
type Home = u32;
/// The [`Home`] of a triangle touching more than one tile (found again from its box).
const MANY: Home = u32::MAX;

impl<const S: u32> Grid<S> {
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

/// A chunk being binned: its set-up triangles with their home tiles, the per-tile counts and
/// the counters. Keeping a triangle counts it (and, if it covers something, each tile it
/// touches) and appends it with its home tile.
struct Sink<const S: u32> {
    grid: Grid<S>,
    tris: Vec<Tri>,
    homes: Vec<Home>,
    /// `count[t + 1]` counts tile t's triangles; the prefix sum turns it into `start`.
    count: Vec<usize>,
    stats: RasterStats,
}

impl<const S: u32> Keep for Sink<S> {
    #[inline(always)]
    fn tri(&mut self, tri: Tri, b: [u32; 4]) {
        self.stats.triangles_rasterized += 1;
        let home = self.grid.home(b);
        if home != MANY {
            self.count[home as usize + 1] += 1;
        } else {
            let count = &mut self.count;
            self.grid.for_each(b, |t| count[t + 1] += 1);
        }
        self.tris.push(tri);
        self.homes.push(home);
    }

    #[inline(always)]
    fn empty(&mut self) {
        self.stats.triangles_rasterized += 1;
    }
}

/// Clips a triangle with a vertex outside some plane (outcodes OR-ed in `any`) and keeps its
/// pieces.
#[cold]
#[inline(never)]
fn clipped<const S: u32>(
    draw: &Draw<'_>,
    [a, b, c]: [usize; 3],
    any: u8,
    id: u32,
    vp: Viewport,
    sink: &mut Sink<S>,
) {
    sink.stats.triangles_clipped += 1;
    let poly = clip_triangle([draw.clip[a], draw.clip[b], draw.clip[c]], any);
    if poly.len < 3 {
        return;
    }
    let p0 = to_window(poly.v[0], vp);
    for k in 1..poly.len - 1 {
        let (p1, p2) = (to_window(poly.v[k], vp), to_window(poly.v[k + 1], vp));
        setup_into(&p0, &p1, &p2, draw.cull, id, vp, sink);
    }
}

/// Sets up and bins triangles `first..end` of `draw`.
fn bin_chunk<const S: u32>(draw: &Draw<'_>, first: usize, end: usize, vp: Viewport, grid: Grid<S>) -> Chunk {
    // One copy of the loop per culling mode, so that the hot loop tests a constant.
    match draw.cull {
        Cull::None => bin_chunk_with::<CULL_NONE, S>(draw, first, end, vp, grid),
        Cull::Back => bin_chunk_with::<CULL_BACK, S>(draw, first, end, vp, grid),
        Cull::Front => bin_chunk_with::<CULL_FRONT, S>(draw, first, end, vp, grid),
    }
}

const CULL_NONE: u8 = 0;
const CULL_BACK: u8 = 1;
const CULL_FRONT: u8 = 2;

#[inline(always)]
const fn cull_of(c: u8) -> Cull {
    match c {
        CULL_BACK => Cull::Back,
        CULL_FRONT => Cull::Front,
        _ => Cull::None,
    }
}

/// [`bin_chunk`] with the culling mode `C` (a `CULL_*`).
fn bin_chunk_with<const C: u8, const S: u32>(
    draw: &Draw<'_>,
    first: usize,
    end: usize,
    vp: Viewport,
    grid: Grid<S>,
) -> Chunk {
    let cull = cull_of(C);
    let mut sink = Sink {
        grid,
        tris: Vec::with_capacity(end - first),
        homes: Vec::with_capacity(end - first),
        count: vec![0usize; grid.tiles + 1],
        stats: RasterStats { triangles_in: (end - first) as u64, ..Default::default() },
    };
    for (t, idx) in draw.indices[3 * first..3 * end].chunks_exact(3).enumerate() {
        let t = first + t;
        let (a, b, c) = (idx[0] as usize, idx[1] as usize, idx[2] as usize);
        let (p, q, r) = (&draw.screen[a], &draw.screen[b], &draw.screen[c]);
        let any = p.out | q.out | r.out;
        let id = draw.first_id + t as u32;
        if any == 0 {
            setup_into(p, q, r, cull, id, vp, &mut sink);
        } else if p.out & q.out & r.out == 0 {
            clipped(draw, [a, b, c], any, id, vp, &mut sink);
        }
    }
    let Sink { tris, homes, mut count, stats, .. } = sink;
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
