//! The per-tile walk: a set-up triangle into a tile's visibility buffer.
//!
//! A small triangle ([`Shape::Small`]) brings its coverage mask: the tile visits its set bits
//! (restricted to the tile when the triangle straddles tiles). Any other triangle is filled
//! span by span: for each sample row of its bounding box within the tile, the covered columns
//! are one interval (the triangle is convex), found from the three biased edge functions at
//! the row's ends (see [`spans_big`]); the samples of the interval are then filled without
//! per-sample edge tests. Both give exactly the samples at whose centres all three edge
//! functions are ≥ 0. Covered samples pass the depth test when nearer (LESS) than what the
//! tile holds, and then take the triangle's depth and id.
//!
//! Depth at a sample is computed the same way for both shapes: the plane at the start of the
//! sample's row within the tile ([`Tri::depth_at`] at the first column the triangle's box has in
//! the tile), plus `dzdx` times the column offset, clamped to [0, 1].

use super::setup::{Shape, Small, Tri, bbox_in, edges_at, steps};
use super::{ONE, TileRect};

/// Calls `f(i, j, z)` for every sample (column `i`, row `j` of the sample grid) of `rect` that
/// `t` covers, with the triangle's window depth there (clamped to [0, 1]), row by row.
#[inline(always)]
pub fn walk(t: &Tri, rect: TileRect, mut f: impl FnMut(u32, u32, f32)) {
    match t.shape {
        Shape::Small(s) => walk_small(t, s, rect, f),
        Shape::Big { x, y } => spans_big(t, x, y, rect, |j, x0, a, b, zrow| {
            for i in a..=b {
                f(i, j, (zrow + t.dzdx * (i - x0) as f32).clamp(0.0, 1.0));
            }
        }),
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

/// The bits of `s.mask` that fall in `rect` (all of them when its box lies inside).
#[inline(always)]
fn in_tile(s: Small, rect: TileRect) -> u64 {
    let (x0, y0) = (s.x0 as u32, s.y0 as u32);
    let inside = x0 >= rect.x0
        && y0 >= rect.y0
        && (s.x1 as u32) < rect.x0 + rect.w
        && (s.y1 as u32) < rect.y0 + rect.h;
    if inside { s.mask } else { s.mask & window(rect, x0, y0) }
}

#[inline(always)]
fn walk_small(t: &Tri, s: Small, rect: TileRect, mut f: impl FnMut(u32, u32, f32)) {
    let (x0, y0) = (s.x0 as u32, s.y0 as u32);
    let mut m = in_tile(s, rect);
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

/// [`raster`] of a small triangle: [`walk_small`] with the depth test, the row-independent
/// part of the depth plane computed once (the same operations in the same order, so the same
/// depths) and the tile index of each bit found from that of the mask's origin.
#[inline(always)]
fn raster_small(t: &Tri, s: Small, rect: TileRect, depth: &mut [f32], ids: &mut [u32]) {
    let (x0, y0) = (s.x0 as u32, s.y0 as u32);
    let mut m = in_tile(s, rect);
    let xs = x0.max(rect.x0);
    let dxs = s.dx0 as i64 + (xs - x0) as i64 * ONE;
    // `depth_at(dxs, dy)` is `(z + dzdx·(dxs/ONE)) + dzdy·(dy/ONE)`.
    let sc = 1.0 / ONE as f32;
    let zx = t.z + t.dzdx * (dxs as f32 * sc);
    let cx = (xs - x0) as i32;
    // The tile index of bit (r, c) is `base + r·w + c`; the mask's origin may lie before the
    // tile (bits outside it are masked off), so `base` is signed.
    let w = rect.w as isize;
    let base = (y0 as isize - rect.y0 as isize) * w + (x0 as isize - rect.x0 as isize);
    while m != 0 {
        let b = m.trailing_zeros();
        m &= m - 1;
        let (r, c) = (b >> 3, b & 7);
        let zrow = zx + t.dzdy * ((s.dy0 as i64 + r as i64 * ONE) as f32 * sc);
        let z = (zrow + t.dzdx * (c as i32 - cx) as f32).clamp(0.0, 1.0);
        let at = (base + r as isize * w + c as isize) as usize;
        if z < depth[at] {
            depth[at] = z;
            ids[at] = t.id;
        }
    }
}

/// The covered samples of row offsets `0..=n` of one edge function that is `r` at offset 0 and
/// steps by `s` (so `r + n·s` at offset `n`): the inclusive range of offsets where it is ≥ 0,
/// narrowing `(lo, hi)`; `lo > hi` when there is none. Exact: integer ceiling and floor
/// quotients of non-negative operands.
#[inline(always)]
fn narrow(r: i64, s: i64, end: i64, (lo, hi): (i64, i64)) -> (i64, i64) {
    match (r >= 0, end >= 0) {
        (true, true) => (lo, hi),
        (false, false) => (1, 0),
        // Rising through zero (s > 0): the first offset with r + k·s ≥ 0 is ⌈−r / s⌉.
        (false, true) => (lo.max((s - 1 - r) / s), hi),
        // Falling through zero (s < 0): the last one is ⌊r / −s⌋.
        (true, false) => (lo, hi.min(r / -s)),
    }
}

/// Calls `span(j, x0, a, b, zrow)` for every sample row `j` of `rect` in which the big triangle
/// `(x, y)` covers samples: exactly columns `a..=b` of the row, with `x0` the first column of
/// the triangle's bounding box within the tile and `zrow` the (unclamped) depth plane at
/// `(x0, j)`, as [`Tri::depth_at`] gives it.
///
/// An edge function is linear along the row, so it is ≥ 0 on an interval of it, found from its
/// values at the row's two ends; the covered columns are the intersection of the three.
#[inline(always)]
fn spans_big(
    t: &Tri,
    x: [i32; 3],
    y: [i32; 3],
    rect: TileRect,
    mut span: impl FnMut(u32, u32, u32, u32, f32),
) {
    let Some([x0, y0, x1, y1]) = bbox_in(x, y, rect) else { return };
    let (sx, sy) = steps(x, y);
    let mut row = edges_at(x, y, x0, y0);
    let n = (x1 - x0) as i64;
    let across = [n * sx[0], n * sx[1], n * sx[2]];
    let dx = x0 as i64 * ONE + ONE / 2 - x[0] as i64;
    for j in y0..=y1 {
        let mut lh = (0, n);
        lh = narrow(row[0], sx[0], row[0] + across[0], lh);
        lh = narrow(row[1], sx[1], row[1] + across[1], lh);
        lh = narrow(row[2], sx[2], row[2] + across[2], lh);
        if lh.0 <= lh.1 {
            let zrow = t.depth_at(dx, j as i64 * ONE + ONE / 2 - y[0] as i64);
            span(j, x0, x0 + lh.0 as u32, x0 + lh.1 as u32, zrow);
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
    match t.shape {
        Shape::Small(s) => raster_small(t, s, rect, depth, ids),
        Shape::Big { x, y } => {
            #[cfg(target_arch = "x86_64")]
            let avx2 = crate::cpu::avx2();
            spans_big(t, x, y, rect, |j, x0, a, b, zrow| {
                let row = (j - rect.y0) as usize * w;
                let (a, b, k0) =
                    (row + (a - rect.x0) as usize, row + (b - rect.x0) as usize, (a - x0) as i32);
                let (depth, ids) = (&mut depth[a..=b], &mut ids[a..=b]);
                #[cfg(target_arch = "x86_64")]
                if avx2 {
                    // SAFETY: the CPU has AVX2 (checked at run time).
                    unsafe { span_avx2(t, zrow, k0, depth, ids) };
                    return;
                }
                span(t, zrow, k0, depth, ids);
            })
        }
    }
}

/// [`raster`] for a pass that keeps depth alone: the same depths, no ids.
#[inline]
pub fn raster_depth(t: &Tri, rect: TileRect, depth: &mut [f32]) {
    let w = rect.w as usize;
    match t.shape {
        Shape::Small(s) => {
            // `raster_small`'s depths, without its ids.
            let (x0, y0) = (s.x0 as u32, s.y0 as u32);
            let mut m = in_tile(s, rect);
            let xs = x0.max(rect.x0);
            let dxs = s.dx0 as i64 + (xs - x0) as i64 * ONE;
            let sc = 1.0 / ONE as f32;
            let zx = t.z + t.dzdx * (dxs as f32 * sc);
            let cx = (xs - x0) as i32;
            let base = (y0 as isize - rect.y0 as isize) * w as isize + (x0 as isize - rect.x0 as isize);
            while m != 0 {
                let b = m.trailing_zeros();
                m &= m - 1;
                let (r, c) = (b >> 3, b & 7);
                let zrow = zx + t.dzdy * ((s.dy0 as i64 + r as i64 * ONE) as f32 * sc);
                let z = (zrow + t.dzdx * (c as i32 - cx) as f32).clamp(0.0, 1.0);
                let at = (base + r as isize * w as isize + c as isize) as usize;
                if z < depth[at] {
                    depth[at] = z;
                }
            }
        }
        Shape::Big { x, y } => {
            #[cfg(target_arch = "x86_64")]
            let avx2 = crate::cpu::avx2();
            spans_big(t, x, y, rect, |j, x0, a, b, zrow| {
                let row = (j - rect.y0) as usize * w;
                let (a, b, k0) =
                    (row + (a - rect.x0) as usize, row + (b - rect.x0) as usize, (a - x0) as i32);
                let depth = &mut depth[a..=b];
                #[cfg(target_arch = "x86_64")]
                if avx2 {
                    // SAFETY: the CPU has AVX2 (checked at run time).
                    unsafe { span_depth_avx2(t, zrow, k0, depth) };
                    return;
                }
                span_depth(t, zrow, k0, depth);
            })
        }
    }
}

/// [`span`] without ids.
#[inline(always)]
fn span_depth(t: &Tri, zrow: f32, k0: i32, depth: &mut [f32]) {
    for (k, d) in depth.iter_mut().enumerate() {
        let z = (zrow + t.dzdx * (k0 + k as i32) as f32).clamp(0.0, 1.0);
        *d = if z < *d { z } else { *d };
    }
}

/// [`span_depth`] eight samples at a time: [`span_avx2`] without ids.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn span_depth_avx2(t: &Tri, zrow: f32, k0: i32, depth: &mut [f32]) {
    // SAFETY: the CPU has AVX2 (the caller's promise).
    unsafe { span_lanes::<false>(t, zrow, k0, depth, &mut []) }
}

/// The depth test along one span of a big triangle: sample `k` of `depth` and `ids` is column
/// `k0 + k` of the triangle's box, at depth `zrow + dzdx·(k0 + k)` clamped to [0, 1].
#[inline(always)]
fn span(t: &Tri, zrow: f32, k0: i32, depth: &mut [f32], ids: &mut [u32]) {
    for (k, (d, id)) in depth.iter_mut().zip(ids).enumerate() {
        let z = (zrow + t.dzdx * (k0 + k as i32) as f32).clamp(0.0, 1.0);
        let nearer = z < *d;
        *d = if nearer { z } else { *d };
        *id = if nearer { t.id } else { *id };
    }
}

/// [`span`] eight samples at a time (the same operations, so the same depths and ids; the
/// clamp's operands are ordered so that NaN stays NaN and −0 stays −0, as `f32::clamp` has it),
/// the last `len mod 8` as one masked group.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn span_avx2(t: &Tri, zrow: f32, k0: i32, depth: &mut [f32], ids: &mut [u32]) {
    // SAFETY: the CPU has AVX2 (the caller's promise).
    unsafe { span_lanes::<true>(t, zrow, k0, depth, ids) }
}

/// The kernel of [`span_avx2`] (`IDS`) and [`span_depth_avx2`] (not: `ids` unused), eight
/// samples a group and the last `len mod 8` as one masked group.
///
/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn span_lanes<const IDS: bool>(t: &Tri, zrow: f32, k0: i32, depth: &mut [f32], ids: &mut [u32]) {
    use std::arch::x86_64::*;
    let n = if IDS { depth.len().min(ids.len()) } else { depth.len() };
    let full = n / 8 * 8;
    let (zr, dz) = (_mm256_set1_ps(zrow), _mm256_set1_ps(t.dzdx));
    let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
    let id = _mm256_castsi256_ps(_mm256_set1_epi32(t.id as i32));
    let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let (dp, ip) = (depth.as_mut_ptr(), ids.as_mut_ptr().cast::<f32>());
    // The depths of the group from column `i`, clamped as `f32::clamp` (NaN stays NaN).
    let z_at = |i: usize| {
        let col = _mm256_add_epi32(_mm256_set1_epi32(k0 + i as i32), lane);
        _mm256_min_ps(one, _mm256_max_ps(zero, _mm256_add_ps(zr, _mm256_mul_ps(dz, _mm256_cvtepi32_ps(col)))))
    };
    for i in (0..full).step_by(8) {
        let z = z_at(i);
        // SAFETY: `i + 8 ≤ full ≤` the lengths written.
        unsafe {
            let d = _mm256_loadu_ps(dp.add(i));
            let nearer = _mm256_cmp_ps::<_CMP_LT_OQ>(z, d);
            _mm256_storeu_ps(dp.add(i), _mm256_blendv_ps(d, z, nearer));
            if IDS {
                let old = _mm256_loadu_ps(ip.add(i));
                _mm256_storeu_ps(ip.add(i), _mm256_blendv_ps(old, id, nearer));
            }
        }
    }
    let rem = (n - full) as i32;
    if rem > 0 {
        let mask = _mm256_cmpgt_epi32(_mm256_set1_epi32(rem), lane);
        let z = z_at(full);
        // SAFETY: the lanes of `mask` are `full..n`; the others are neither read nor written.
        unsafe {
            let d = _mm256_maskload_ps(dp.add(full), mask);
            let nearer = _mm256_cmp_ps::<_CMP_LT_OQ>(z, d);
            _mm256_maskstore_ps(dp.add(full), mask, _mm256_blendv_ps(d, z, nearer));
            if IDS {
                let old = _mm256_maskload_ps(ip.add(full), mask);
                _mm256_maskstore_ps(ip.add(full), mask, _mm256_blendv_ps(old, id, nearer));
            }
        }
    }
}
