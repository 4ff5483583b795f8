//! Tests of triangle setup and the tile walk against the implementation they replaced (kept
//! here verbatim as the oracle) and against a per-sample evaluation of the edge functions.
#![allow(dead_code, clippy::all)]

use crate::raster::setup::{SMALL_EXTENT, SetUp, Shape, Small, Tri, edges_at, setup};
use crate::raster::tile;
use crate::raster::{Cull, ONE, SUBPIXEL_BITS, ScreenVertex, TileRect, Viewport};

// ---- the original setup (before the i32 small-triangle path), verbatim -----------------------

#[inline(always)]
fn top_left(dx: i64, dy: i64) -> i64 {
    (dy < 0 || (dy == 0 && dx > 0)) as i64
}

/// Doubled signed area in y-down window space. GL's counter-clockwise (y up) front faces have
/// negative area here.
#[inline(always)]
fn area2(v: &[ScreenVertex; 3]) -> i64 {
    let (x0, y0) = (v[0].x as i64, v[0].y as i64);
    (v[1].x as i64 - x0) * (v[2].y as i64 - y0) - (v[1].y as i64 - y0) * (v[2].x as i64 - x0)
}

/// The inclusive range of sample centres in `[lo, hi]` (fixed point), clamped to `[0, max]`.
#[inline(always)]
fn sample_range(lo: i32, hi: i32, max: u32) -> (i64, i64) {
    let half = ONE / 2;
    let a = ((lo as i64 - half + ONE - 1) >> SUBPIXEL_BITS).max(0);
    let b = ((hi as i64 - half) >> SUBPIXEL_BITS).min(max as i64);
    (a, b)
}

/// The inclusive sample bounding box of a triangle within `[0, w) × [0, h)` given as
/// `[x0, y0, x1, y1]`; empty when x0 > x1 or y0 > y1.
#[inline(always)]
fn orig_sample_bbox(x: [i32; 3], y: [i32; 3], w: u32, h: u32) -> [i64; 4] {
    let (bx0, bx1) = sample_range(x[0].min(x[1]).min(x[2]), x[0].max(x[1]).max(x[2]), w - 1);
    let (by0, by1) = sample_range(y[0].min(y[1]).min(y[2]), y[0].max(y[1]).max(y[2]), h - 1);
    [bx0, by0, bx1, by1]
}

/// The three edge functions of the triangle `(x, y)` (positive area) at the centre of sample
/// (i, j), biased by the fill rule so that a sample is covered exactly when all three are ≥ 0.
/// Edge `k` is opposite vertex `k`.
#[inline(always)]
fn orig_edges_at(x: [i32; 3], y: [i32; 3], i: u32, j: u32) -> [i64; 3] {
    let px = i as i64 * ONE + ONE / 2;
    let py = j as i64 * ONE + ONE / 2;
    let (x, y) = (x.map(|v| v as i64), y.map(|v| v as i64));
    let e = |a: usize, b: usize| {
        let (dx, dy) = (x[b] - x[a], y[b] - y[a]);
        dx * (py - y[a]) - dy * (px - x[a]) + top_left(dx, dy) - 1
    };
    [e(1, 2), e(2, 0), e(0, 1)]
}

/// Per-sample steps of the edge functions of `(x, y)` along x and along y.
#[inline(always)]
fn orig_steps(x: [i32; 3], y: [i32; 3]) -> ([i64; 3], [i64; 3]) {
    let (x, y) = (x.map(|v| v as i64), y.map(|v| v as i64));
    let sx = |a: usize, b: usize| -(y[b] - y[a]) * ONE;
    let sy = |a: usize, b: usize| (x[b] - x[a]) * ONE;
    ([sx(1, 2), sx(2, 0), sx(0, 1)], [sy(1, 2), sy(2, 0), sy(0, 1)])
}

/// `!(e0 | e1 | e2) >> 31`: 1 when all three edge functions are ≥ 0 (the sample is covered).
#[inline(always)]
fn inside(e: [i32; 3]) -> u64 {
    (!(e[0] | e[1] | e[2]) as u32 >> 31) as u64
}

#[inline(always)]
fn add3(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// The coverage mask (see [`Small::mask`]) of the small triangle `(x, y)` over the sample box
/// `b` (inclusive, at most 8 × 8, inside the viewport): the per-tile walk's edge tests, once.
///
/// Coordinates are taken relative to the centre of the box's first sample; they are then
/// below 2^12 in magnitude, so the edge functions (the same integers as [`edges_at`]'s) and
/// their steps over the box fit in `i32`. A sample outside the triangle's vertex bounding box
/// is outside the triangle, so some edge function is negative there: evaluating a 2 × 2
/// block, or rows of 4, for a smaller box sets no extra bit, as long as they stay in the
/// viewport.
#[inline(always)]
fn coverage(x: [i32; 3], y: [i32; 3], b: [i64; 4], vp: Viewport) -> u64 {
    let (ox, oy) = ((b[0] * ONE + ONE / 2) as i32, (b[1] * ONE + ONE / 2) as i32);
    let (x, y) = (x.map(|v| v - ox), y.map(|v| v - oy));
    // Edge a → b at the origin: dx·(0 − ya) − dy·(0 − xa) = xa·yb − xb·ya, biased by the fill
    // rule. Top-left (dy < 0, or dy = 0 and dx > 0) is `dy·2^14 − dx < 0`, as |dx| < 2^13.
    let edge = |a: usize, b: usize| {
        let (dx, dy) = (x[b] - x[a], y[b] - y[a]);
        let bias = !(((dy << 14) - dx) >> 31);
        (x[a] * y[b] - x[b] * y[a] + bias, -dy * ONE as i32, dx * ONE as i32)
    };
    let (e1, e2, e0) = (edge(1, 2), edge(2, 0), edge(0, 1));
    let (e, sx, sy) = ([e1.0, e2.0, e0.0], [e1.1, e2.1, e0.1], [e1.2, e2.2, e0.2]);
    let (w, h) = ((b[2] - b[0]) as u32 + 1, (b[3] - b[1]) as u32 + 1);
    if w <= 2 && h <= 2 && b[0] + 1 < vp.width as i64 && b[1] + 1 < vp.height as i64 {
        let (e10, e01) = (add3(e, sx), add3(e, sy));
        return inside(e) | inside(e10) << 1 | inside(e01) << 8 | inside(add3(e01, sx)) << 9;
    }
    let mut mask = 0u64;
    let mut row = e;
    if w <= 4 && h <= 4 && b[0] + 3 < vp.width as i64 {
        // Rows of four columns, unrolled (a loop over rows gets vectorized across rows, at a
        // cost far above these few samples).
        let (sx2, sx3) = (add3(sx, sx), add3(add3(sx, sx), sx));
        let bits = |row: [i32; 3]| {
            inside(row)
                | inside(add3(row, sx)) << 1
                | inside(add3(row, sx2)) << 2
                | inside(add3(row, sx3)) << 3
        };
        mask = bits(row);
        if h > 1 {
            row = add3(row, sy);
            mask |= bits(row) << 8;
            if h > 2 {
                row = add3(row, sy);
                mask |= bits(row) << 16;
                if h > 3 {
                    mask |= bits(add3(row, sy)) << 24;
                }
            }
        }
        return mask;
    }
    for r in 0..h {
        let mut v = row;
        for c in 0..w {
            mask |= inside(v) << (8 * r + c);
            v = add3(v, sx);
        }
        row = add3(row, sy);
    }
    mask
}

/// What [`setup`] makes of a triangle that survives culling and covers a part of the viewport.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OrigSetUp {
    /// The triangle, with its inclusive sample bounding box `[x0, y0, x1, y1]`.
    Tri(Tri, [u32; 4]),
    /// A small triangle that covers no sample centre: nothing to draw.
    Empty,
}

/// Sets up a triangle from its window-space vertices (in submission order). `None` when it is
/// culled, degenerate, or its bounding box holds no sample centre of the viewport.
#[inline(always)]
pub fn orig_setup(v: [ScreenVertex; 3], cull: Cull, id: u32, vp: Viewport) -> Option<OrigSetUp> {
    let area = area2(&v);
    let front = area < 0;
    let culled = match cull {
        Cull::None => false,
        Cull::Back => !front,
        Cull::Front => front,
    };
    if area == 0 || culled {
        return None;
    }
    let (v, area) = if area > 0 { ([v[0], v[1], v[2]], area) } else { ([v[0], v[2], v[1]], -area) };
    let x = [v[0].x, v[1].x, v[2].x];
    let y = [v[0].y, v[1].y, v[2].y];
    let (lo_x, hi_x) = (x[0].min(x[1]).min(x[2]), x[0].max(x[1]).max(x[2]));
    let (lo_y, hi_y) = (y[0].min(y[1]).min(y[2]), y[0].max(y[1]).max(y[2]));
    let (bx0, bx1) = sample_range(lo_x, hi_x, vp.width - 1);
    let (by0, by1) = sample_range(lo_y, hi_y, vp.height - 1);
    if bx0 > bx1 || by0 > by1 {
        return None;
    }
    let b = [bx0, by0, bx1, by1];
    let shape = if hi_x - lo_x < SMALL_EXTENT && hi_y - lo_y < SMALL_EXTENT {
        let mask = coverage(x, y, b, vp);
        if mask == 0 {
            return Some(OrigSetUp::Empty);
        }
        // Sample centres of the box are within [lo, hi], vertex 0 too, and hi − lo < 2^11;
        // the box is inside the viewport (< 2^15): all fit.
        Shape::Small(Small {
            mask,
            x0: bx0 as u16,
            y0: by0 as u16,
            x1: bx1 as u16,
            y1: by1 as u16,
            dx0: (bx0 * ONE + ONE / 2 - x[0] as i64) as i16,
            dy0: (by0 * ONE + ONE / 2 - y[0] as i64) as i16,
        })
    } else {
        Shape::Big { x, y }
    };
    // Depth plane through the three snapped vertices, in sample units, relative to vertex 0.
    let (ex1, ey1) = ((x[1] - x[0]) as f32, (y[1] - y[0]) as f32);
    let (ex2, ey2) = ((x[2] - x[0]) as f32, (y[2] - y[0]) as f32);
    let (dz1, dz2) = (v[1].z - v[0].z, v[2].z - v[0].z);
    let k = ONE as f32 / area as f32;
    let dzdx = (dz1 * ey2 - dz2 * ey1) * k;
    let dzdy = (ex1 * dz2 - ex2 * dz1) * k;
    let tri = Tri { id, z: v[0].z, dzdx, dzdy, shape };
    Some(OrigSetUp::Tri(tri, [bx0 as u32, by0 as u32, bx1 as u32, by1 as u32]))
}

// ---- the original tile walk, verbatim --------------------------------------------------------

/// Calls `f(i, j, z)` for every sample (column `i`, row `j` of the sample grid) of `rect` that
/// `t` covers, with the triangle's window depth there (clamped to [0, 1]), row by row.
#[inline(always)]
pub fn orig_walk(t: &Tri, rect: TileRect, f: impl FnMut(u32, u32, f32)) {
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
        let zrow = orig_depth_at(t, dxs, s.dy0 as i64 + r as i64 * ONE);
        f(i, j, (zrow + t.dzdx * (i - xs) as f32).clamp(0.0, 1.0));
    }
}

#[inline(always)]
fn walk_big(t: &Tri, x: [i32; 3], y: [i32; 3], rect: TileRect, mut f: impl FnMut(u32, u32, f32)) {
    let Some([x0, y0, x1, y1]) = orig_bbox_in(x, y, rect) else { return };
    let (sx, sy) = orig_steps(x, y);
    let mut row = orig_edges_at(x, y, x0, y0);
    let dx = x0 as i64 * ONE + ONE / 2 - x[0] as i64;
    for j in y0..=y1 {
        let mut e = row;
        let zrow = orig_depth_at(t, dx, j as i64 * ONE + ONE / 2 - y[0] as i64);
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

/// The inclusive sample bounding box of the triangle `(x, y)` within `rect`, `None` if they do
/// not meet.
#[inline(always)]
fn orig_bbox_in(x: [i32; 3], y: [i32; 3], rect: TileRect) -> Option<[u32; 4]> {
    let b = orig_sample_bbox(x, y, rect.x0 + rect.w, rect.y0 + rect.h);
    let x0 = b[0].max(rect.x0 as i64);
    let y0 = b[1].max(rect.y0 as i64);
    if x0 > b[2] || y0 > b[3] {
        return None;
    }
    Some([x0 as u32, y0 as u32, b[2] as u32, b[3] as u32])
}

fn orig_depth_at(t: &Tri, dx: i64, dy: i64) -> f32 {
    let s = 1.0 / ONE as f32;
    t.z + t.dzdx * (dx as f32 * s) + t.dzdy * (dy as f32 * s)
}

// ---- the tests ---------------------------------------------------------------------------------

/// A small deterministic generator (xorshift64*).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in `[lo, hi]`.
    fn range(&mut self, lo: i64, hi: i64) -> i64 {
        lo + (self.next() % (hi - lo + 1) as u64) as i64
    }
}

/// A random triangle on a `vp` grid: `kind` picks small ones, ones about the small threshold,
/// big ones, ones with vertices on sample centres (so edges run through sample centres), and
/// ones reaching past the viewport.
fn random_tri(r: &mut Rng, vp: Viewport, kind: u64) -> [ScreenVertex; 3] {
    let (w, h) = (vp.width as i64 * ONE, vp.height as i64 * ONE);
    let z = |r: &mut Rng| (r.range(0, 1 << 20) as f32) / (1 << 20) as f32;
    let (cx, cy) = (r.range(-4 * ONE, w + 4 * ONE), r.range(-4 * ONE, h + 4 * ONE));
    let ext = match kind % 5 {
        0 => r.range(1, 3 * ONE),
        1 => r.range(1, 8 * ONE),
        2 => r.range(7 * ONE, 9 * ONE),
        3 => r.range(1, w.max(h) * 2),
        _ => r.range(1, 6) * ONE / 2,
    };
    let snap = kind % 7 == 0 || kind % 5 == 4;
    let mut v = [ScreenVertex::default(); 3];
    for p in &mut v {
        let (mut x, mut y) = (cx + r.range(-ext, ext), cy + r.range(-ext, ext));
        if snap {
            // Sample centres (or sample corners): edges through sample centres.
            let q = if kind % 2 == 0 { ONE / 2 } else { ONE };
            x = x.div_euclid(ONE) * ONE + q;
            y = y.div_euclid(ONE) * ONE + q;
        }
        *p = ScreenVertex { x: x as i32, y: y as i32, z: z(r), out: 0 };
    }
    if kind % 11 == 0 {
        // Axis-aligned edges (top and left edges exactly).
        v[1].y = v[0].y;
        v[2].x = v[0].x;
    }
    v
}

fn walk_list(t: &Tri, rect: TileRect, orig: bool) -> Vec<(u32, u32, u32)> {
    let mut out = Vec::new();
    let f = |i, j, z: f32| out.push((i, j, z.to_bits()));
    if orig {
        orig_walk(t, rect, f)
    } else {
        tile::walk(t, rect, f)
    }
    out
}

/// The original `tile::raster`: the walk with the depth test.
fn orig_raster(t: &Tri, rect: TileRect, depth: &mut [f32], ids: &mut [u32]) {
    let w = rect.w as usize;
    orig_walk(t, rect, |i, j, z| {
        let at = (j - rect.y0) as usize * w + (i - rect.x0) as usize;
        if z < depth[at] {
            depth[at] = z;
            ids[at] = t.id;
        }
    });
}

/// `tile::raster` and the original on a tile already holding random depths.
fn check_raster(r: &mut Rng, t: &Tri, rect: TileRect) {
    let n = (rect.w * rect.h) as usize;
    let depth: Vec<f32> = (0..n).map(|_| r.range(0, 1 << 12) as f32 / (1 << 12) as f32).collect();
    let ids: Vec<u32> = (0..n as u32).map(|k| k + 1_000_000).collect();
    let (mut d1, mut i1, mut d2, mut i2) = (depth.clone(), ids.clone(), depth.clone(), ids);
    let mut d3 = depth.clone();
    tile::raster(t, rect, &mut d1, &mut i1);
    orig_raster(t, rect, &mut d2, &mut i2);
    // The depth-only pass's raster: the same depths.
    tile::raster_depth(t, rect, &mut d3);
    assert_eq!(i1, i2, "{t:?} in {rect:?}");
    let bits = |d: &[f32]| d.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&d1), bits(&d2));
    assert_eq!(bits(&d3), bits(&d2), "depth alone: {t:?} in {rect:?}");
}

fn tiles(vp: Viewport, side: u32) -> Vec<TileRect> {
    let mut r = Vec::new();
    for y0 in (0..vp.height).step_by(side as usize) {
        for x0 in (0..vp.width).step_by(side as usize) {
            r.push(TileRect { x0, y0, w: side.min(vp.width - x0), h: side.min(vp.height - y0) });
        }
    }
    r
}

/// Samples covered by the triangle as the exact per-sample edge test says, over the viewport.
fn per_sample(v: [ScreenVertex; 3], vp: Viewport) -> Vec<(u32, u32)> {
    let (x, y) = ([v[0].x, v[1].x, v[2].x], [v[0].y, v[1].y, v[2].y]);
    let a = area2(&v);
    let (x, y) = if a < 0 { ([x[0], x[2], x[1]], [y[0], y[2], y[1]]) } else { (x, y) };
    let mut out = Vec::new();
    if a == 0 {
        return out;
    }
    for j in 0..vp.height {
        for i in 0..vp.width {
            if edges_at(x, y, i, j).iter().all(|&e| e >= 0) {
                out.push((i, j));
            }
        }
    }
    out
}

#[test]
fn setup_and_walk_match_the_original_and_the_per_sample_test() {
    let mut r = Rng(0x9e37_79b9_7f4a_7c15);
    for (vp, n) in [
        (Viewport { width: 37, height: 23 }, 6000),
        (Viewport { width: 64, height: 64 }, 6000),
        (Viewport { width: 130, height: 67 }, 3000),
        (Viewport { width: 2, height: 1 }, 500),
        (Viewport { width: 1, height: 3 }, 500),
    ] {
        for k in 0..n {
            let v = random_tri(&mut r, vp, k);
            let cull = [Cull::None, Cull::Back, Cull::Front][(k % 3) as usize];
            let id = k as u32;
            let new = setup(v, cull, id, vp);
            let old = orig_setup(v, cull, id, vp);
            match (new, old) {
                (None, None) | (Some(SetUp::Empty), Some(OrigSetUp::Empty)) => {}
                (Some(SetUp::Tri(t, b)), Some(OrigSetUp::Tri(o, ob))) => {
                    assert_eq!((t, b), (o, ob), "{v:?}");
                    assert_eq!(t.sample_box(vp), b);
                    let mut all = Vec::new();
                    for side in [64, 16, 5] {
                        let mut cover = Vec::new();
                        for rect in tiles(vp, side) {
                            let got = walk_list(&t, rect, false);
                            assert_eq!(got, walk_list(&o, rect, true), "{v:?} in {rect:?}");
                            check_raster(&mut r, &t, rect);
                            cover.extend(got.iter().map(|&(i, j, _)| (i, j)));
                        }
                        cover.sort_unstable_by_key(|&(i, j)| (j, i));
                        if all.is_empty() {
                            all = cover;
                        } else {
                            assert_eq!(cover, all);
                        }
                    }
                    if vp.width * vp.height <= 64 * 64 {
                        assert_eq!(all, per_sample(v, vp), "{v:?}");
                    }
                }
                (n, o) => panic!("{v:?}: {n:?} vs {o:?}"),
            }
        }
    }
}
