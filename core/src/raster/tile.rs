//! The per-tile edge walk: a set-up triangle into a tile's visibility buffer.
//!
//! A small triangle ([`Shape::Small`]) brings its coverage mask: the tile visits its set bits
//! (restricted to the tile when the triangle straddles tiles). Any other triangle is walked:
//! for each sample centre of its bounding box within the tile, the three biased edge functions
//! are stepped incrementally (integer adds), and a sample is inside when all are ≥ 0 (one sign
//! test on their OR). Inside samples pass the depth test when nearer (LESS) than what the tile
//! holds, and then take the triangle's depth and id.
//!
//! Depth at a sample is computed the same way for both shapes: the plane at the start of the
//! sample's row within the tile ([`Tri::depth_at`] at the first column the triangle's box has in
//! the tile), plus `dzdx` times the column offset, clamped to [0, 1].

use super::setup::{Shape, Small, Tri, bbox_in, edges_at, steps};
use super::{ONE, TileRect};

/// Calls `f(i, j, z)` for every sample (column `i`, row `j` of the sample grid) of `rect` that
/// `t` covers, with the triangle's window depth there (clamped to [0, 1]), row by row.
#[inline(always)]
pub fn walk(t: &Tri, rect: TileRect, f: impl FnMut(u32, u32, f32)) {
    match t.shape {
        Shape::Small(s) => walk_small(t, s, rect, f),
        Shape::Big { x, y } => walk_big(t, x, y, rect, f),
    }
}

/// Bits `[lo, hi)` of a `u64` (none when `hi ≤ lo`); `lo, hi ≤ 64`.
#[inline(always)]
fn bits(lo: u32, hi: u32) -> u64 {
    if hi <= lo { 0 } else { (u64::MAX >> (64 - (hi - lo))) << lo }
}

/// The bits of a [`Small::mask`] with origin (`x0`, `y0`) that fall in `rect`.
#[inline(always)]
fn window(rect: TileRect, x0: u32, y0: u32) -> u64 {
    let c0 = rect.x0.saturating_sub(x0).min(8);
    let c1 = (rect.x0 + rect.w).saturating_sub(x0).min(8);
    let r0 = rect.y0.saturating_sub(y0).min(8);
    let r1 = (rect.y0 + rect.h).saturating_sub(y0).min(8);
    (bits(c0, c1) * 0x0101_0101_0101_0101) & bits(8 * r0, 8 * r1)
}

#[inline(always)]
fn walk_small(t: &Tri, s: Small, rect: TileRect, mut f: impl FnMut(u32, u32, f32)) {
    let (x0, y0) = (s.x0 as u32, s.y0 as u32);
    let mut m = s.mask;
    let inside = x0 >= rect.x0
        && y0 >= rect.y0
        && (s.x1 as u32) < rect.x0 + rect.w
        && (s.y1 as u32) < rect.y0 + rect.h;
    if !inside {
        m &= window(rect, x0, y0);
    }
    // The column where the walk of this tile would start its rows.
    let xs = x0.max(rect.x0);
    let dxs = s.dx0 as i64 + (xs - x0) as i64 * ONE;
    while m != 0 {
        let b = m.trailing_zeros();
        m &= m - 1;
        let (r, c) = (b >> 3, b & 7);
        let (i, j) = (x0 + c, y0 + r);
        let zrow = t.depth_at(dxs, s.dy0 as i64 + r as i64 * ONE);
        f(i, j, (zrow + t.dzdx * (i - xs) as f32).clamp(0.0, 1.0));
    }
}

#[inline(always)]
fn walk_big(t: &Tri, x: [i32; 3], y: [i32; 3], rect: TileRect, mut f: impl FnMut(u32, u32, f32)) {
    let Some([x0, y0, x1, y1]) = bbox_in(x, y, rect) else { return };
    let (sx, sy) = steps(x, y);
    let mut row = edges_at(x, y, x0, y0);
    let dx = x0 as i64 * ONE + ONE / 2 - x[0] as i64;
    for j in y0..=y1 {
        let mut e = row;
        let zrow = t.depth_at(dx, j as i64 * ONE + ONE / 2 - y[0] as i64);
        for (k, i) in (x0..=x1).enumerate() {
            if (e[0] | e[1] | e[2]) >= 0 {
                f(i, j, (zrow + t.dzdx * k as f32).clamp(0.0, 1.0));
            }
            e[0] += sx[0];
            e[1] += sx[1];
            e[2] += sx[2];
        }
        row[0] += sy[0];
        row[1] += sy[1];
        row[2] += sy[2];
    }
}

/// Rasterizes `t` into the tile buffers `depth` and `ids` (row-major, `rect.w` wide), depth
/// test LESS.
#[inline]
pub fn raster(t: &Tri, rect: TileRect, depth: &mut [f32], ids: &mut [u32]) {
    let w = rect.w as usize;
    walk(t, rect, |i, j, z| {
        let at = (j - rect.y0) as usize * w + (i - rect.x0) as usize;
        if z < depth[at] {
            depth[at] = z;
            ids[at] = t.id;
        }
    });
}
