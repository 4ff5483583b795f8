//! Triangle setup: three window-space vertices to edge functions, fill rule and depth plane.
//!
//! Edge functions are exact: 24.8 fixed-point coordinates, products in `i64`. With the sample
//! grid at most [`super::MAX_GRID`] wide and the guard band at ±[`super::GUARD`], coordinates
//! stay below 2^25 and products below 2^51. The triangle is reordered so that its doubled area
//! is positive (edge functions positive inside); the top-left rule then decides samples exactly
//! on an edge: an edge owns them if it is a *top* edge (horizontal, interior below) or a *left*
//! edge (interior to its right, in y-down window space).
//!
//! Most triangles of a dense mesh cover a sample or two. A triangle whose vertices span less
//! than [`SMALL_EXTENT`] on both axes is *small*: its sample bounding box has at most 8 × 8
//! samples, and setup evaluates its edge functions at all of them at once, keeping a coverage
//! mask ([`Small`]); tiles then visit the mask's bits and never see the edge functions. Other
//! triangles keep their vertices ([`Shape::Big`]) and are walked per tile (see [`super::tile`]).
//! Both give the same samples: the mask is the walk, done once.
//!
//! The depth plane is kept relative to the first vertex, so f32 loses nothing that matters far
//! from the origin. Depth is evaluated the same way for both shapes (see [`Tri::depth_at`]).

use super::{Cull, ONE, SUBPIXEL_BITS, ScreenVertex, TileRect, Viewport};

/// Vertex extent (24.8 fixed point, on each axis) below which a triangle is *small*: its
/// sample centres then lie in at most 8 consecutive columns and 8 consecutive rows.
pub const SMALL_EXTENT: i32 = 8 * ONE as i32;

/// A set-up triangle, ready to walk (48 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tri {
    /// Visibility id.
    pub id: u32,
    /// Window depth at vertex 0.
    pub z: f32,
    /// Depth slope per sample along x.
    pub dzdx: f32,
    /// Depth slope per sample along y.
    pub dzdy: f32,
    /// Coverage: precomputed, or the vertices to walk.
    pub shape: Shape,
}

/// How a set-up triangle's coverage is found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A small triangle with its coverage computed at setup.
    Small(Small),
    /// Any other triangle: columns and rows of the vertices, 24.8 fixed point, ordered for
    /// positive area (vertex 0 is the depth plane's origin).
    Big {
        /// Columns.
        x: [i32; 3],
        /// Rows.
        y: [i32; 3],
    },
}

/// The coverage of a small triangle within its sample bounding box (at most 8 × 8 samples,
/// inside the viewport).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Small {
    /// Bit `8·r + c` is set when sample (`x0 + c`, `y0 + r`) is covered (fill rule applied).
    /// Never zero.
    pub mask: u64,
    /// First column of the bounding box.
    pub x0: u16,
    /// First row of the bounding box.
    pub y0: u16,
    /// Last column of the bounding box (inclusive).
    pub x1: u16,
    /// Last row of the bounding box (inclusive).
    pub y1: u16,
    /// Centre of sample (`x0`, `y0`) minus vertex 0, along x, 24.8 fixed point.
    pub dx0: i16,
    /// The same along y.
    pub dy0: i16,
}

#[inline(always)]
fn top_left(dx: i64, dy: i64) -> i64 {
    (dy < 0 || (dy == 0 && dx > 0)) as i64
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
pub fn sample_bbox(x: [i32; 3], y: [i32; 3], w: u32, h: u32) -> [i64; 4] {
    let (bx0, bx1) = sample_range(x[0].min(x[1]).min(x[2]), x[0].max(x[1]).max(x[2]), w - 1);
    let (by0, by1) = sample_range(y[0].min(y[1]).min(y[2]), y[0].max(y[1]).max(y[2]), h - 1);
    [bx0, by0, bx1, by1]
}

/// The three edge functions of the triangle `(x, y)` (positive area) at the centre of sample
/// (i, j), biased by the fill rule so that a sample is covered exactly when all three are ≥ 0.
/// Edge `k` is opposite vertex `k`.
#[inline(always)]
pub fn edges_at(x: [i32; 3], y: [i32; 3], i: u32, j: u32) -> [i64; 3] {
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
pub fn steps(x: [i32; 3], y: [i32; 3]) -> ([i64; 3], [i64; 3]) {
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

/// `(e0 | e1 | e2) >> 31`: 1 when some edge function is negative (the sample is not covered).
#[inline(always)]
fn outside(e: [i32; 3]) -> u32 {
    (e[0] | e[1] | e[2]) as u32 >> 31
}

#[inline(always)]
fn add3(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// The coverage mask (see [`Small::mask`]) of a small triangle over the sample box `b`
/// (inclusive, at most 8 × 8, inside the viewport): the per-tile walk's edge tests, once. The
/// triangle is given by vertex 0 relative to the centre of the box's first sample, `p0`, and
/// vertices 1 and 2 relative to vertex 0, `e1` and `e2` (24.8 fixed point), with its doubled
/// area `area = e1 × e2 > 0`.
///
/// Relative to the centre of the box's first sample, vertices are below 2^12 in magnitude, so
/// the edge functions (the same integers as [`edges_at`]'s) and their steps over the box fit
/// in `i32`. A sample outside the triangle's vertex bounding box is outside the triangle, so
/// some edge function is negative there: evaluating a 2 × 2 block, or rows of 4, for a smaller
/// box sets no extra bit, as long as they stay in the viewport.
#[inline(always)]
fn coverage(p0: (i32, i32), e1: (i32, i32), e2: (i32, i32), area: i32, b: [i32; 4], vp: Viewport) -> u64 {
    // Edge a → b at the origin is dx·(0 − ya) − dy·(0 − xa). For the edges 2 → 0 and 0 → 1
    // that is e2 × p0 and p0 × e1; the three edge functions sum to the doubled area everywhere,
    // and their steps to zero.
    let c20 = e2.0 * p0.1 - p0.0 * e2.1;
    let c01 = p0.0 * e1.1 - e1.0 * p0.1;
    let c12 = area - c20 - c01;
    // Fill rule: an edge that is not top-left (dy < 0, or dy = 0 and dx > 0) loses the samples
    // on it, so its function is biased by −1. Top-left is `dy·2^14 − dx < 0`, as |dx| < 2^13.
    let bias = |(dx, dy): (i32, i32)| !(((dy << 14) - dx) >> 31);
    let e = [c12 + bias((e2.0 - e1.0, e2.1 - e1.1)), c20 + bias((-e2.0, -e2.1)), c01 + bias(e1)];
    let (sx20, sx01) = (e2.1 * ONE as i32, -e1.1 * ONE as i32);
    let (sy20, sy01) = (-e2.0 * ONE as i32, e1.0 * ONE as i32);
    let sx = [-(sx20 + sx01), sx20, sx01];
    let sy = [-(sy20 + sy01), sy20, sy01];
    let (cw, ch) = (b[2] - b[0], b[3] - b[1]);
    if (cw | ch) <= 1 && b[0] < vp.width as i32 - 1 && b[1] < vp.height as i32 - 1 {
        let (e10, e01) = (add3(e, sx), add3(e, sy));
        let out = outside(e) | outside(e10) << 1 | outside(e01) << 8 | outside(add3(e01, sx)) << 9;
        return (out ^ 0x303) as u64;
    }
    let (w, h) = (cw as u32 + 1, ch as u32 + 1);
    let mut mask = 0u64;
    let mut row = e;
    if w <= 4 && h <= 4 && b[0] + 3 < vp.width as i32 {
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
#[derive(Debug, Clone, Copy)]
pub enum SetUp {
    /// The triangle, with its inclusive sample bounding box `[x0, y0, x1, y1]`.
    Tri(Tri, [u32; 4]),
    /// A small triangle that covers no sample centre: nothing to draw.
    Empty,
}

/// Where [`setup_into`] puts what it makes of a triangle (nothing when it is culled,
/// degenerate, or its bounding box holds no sample centre of the viewport).
pub trait Keep {
    /// A triangle with its inclusive sample bounding box `[x0, y0, x1, y1]`.
    fn tri(&mut self, tri: Tri, b: [u32; 4]);
    /// A small triangle that covers no sample centre.
    fn empty(&mut self);
}

impl Keep for Option<SetUp> {
    fn tri(&mut self, tri: Tri, b: [u32; 4]) {
        *self = Some(SetUp::Tri(tri, b));
    }
    fn empty(&mut self) {
        *self = Some(SetUp::Empty);
    }
}

/// Whether `cull` discards a triangle of doubled signed area `area` (y-down window space, so
/// GL's counter-clockwise front faces have negative area), or it is degenerate.
#[inline(always)]
fn rejected(area: i64, cull: Cull) -> bool {
    let front = area < 0;
    let culled = match cull {
        Cull::None => false,
        Cull::Back => !front,
        Cull::Front => front,
    };
    area == 0 || culled
}

/// The depth plane through the three snapped vertices, ordered for positive doubled area
/// `area`, in sample units, relative to vertex 0: `(dz/dx, dz/dy)`. `e1`, `e2` are vertices 1 and
/// 2 minus vertex 0 (24.8 fixed point), `dz1`, `dz2` their depths minus vertex 0's.
#[inline(always)]
fn depth_plane(e1: (i32, i32), e2: (i32, i32), dz1: f32, dz2: f32, area: i64) -> (f32, f32) {
    let (ex1, ey1) = (e1.0 as f32, e1.1 as f32);
    let (ex2, ey2) = (e2.0 as f32, e2.1 as f32);
    let k = ONE as f32 / area as f32;
    ((dz1 * ey2 - dz2 * ey1) * k, (ex1 * dz2 - ex2 * dz1) * k)
}

/// Sets up a triangle from its window-space vertices (in submission order). `None` when it is
/// culled, degenerate, or its bounding box holds no sample centre of the viewport.
pub fn setup(v: [ScreenVertex; 3], cull: Cull, id: u32, vp: Viewport) -> Option<SetUp> {
    let mut out = None;
    setup_into(&v[0], &v[1], &v[2], cull, id, vp, &mut out);
    out
}

/// [`setup`] of the vertices `a`, `b`, `c`, into `keep`.
///
/// Coordinates are inside the guard band, so below 2^26 in magnitude, and their differences
/// fit `i32`.
#[inline(always)]
pub fn setup_into<K: Keep>(
    a: &ScreenVertex,
    b: &ScreenVertex,
    c: &ScreenVertex,
    cull: Cull,
    id: u32,
    vp: Viewport,
    keep: &mut K,
) {
    let (x, y) = ([a.x, b.x, c.x], [a.y, b.y, c.y]);
    let (lo_x, hi_x) = (x[0].min(x[1]).min(x[2]), x[0].max(x[1]).max(x[2]));
    let (lo_y, hi_y) = (y[0].min(y[1]).min(y[2]), y[0].max(y[1]).max(y[2]));
    if hi_x - lo_x < SMALL_EXTENT && hi_y - lo_y < SMALL_EXTENT {
        setup_small(x, y, [a.z, b.z, c.z], [lo_x, lo_y, hi_x, hi_y], cull, id, vp, keep);
    } else {
        setup_big(a, b, c, cull, id, vp, keep);
    }
}

/// [`setup_into`] of a triangle whose vertices span less than [`SMALL_EXTENT`] on both axes,
/// with its vertex bounding box `[lo_x, lo_y, hi_x, hi_y]`.
///
/// Everything here fits `i32`: vertex differences are below 2^11, so the doubled area is below
/// 2^22; see [`coverage`] for the edge functions.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn setup_small<K: Keep>(
    x: [i32; 3],
    y: [i32; 3],
    z: [f32; 3],
    lo_hi: [i32; 4],
    cull: Cull,
    id: u32,
    vp: Viewport,
    keep: &mut K,
) {
    let half = ONE as i32 / 2;
    let bx0 = ((lo_hi[0] + half - 1) >> SUBPIXEL_BITS).max(0);
    let by0 = ((lo_hi[1] + half - 1) >> SUBPIXEL_BITS).max(0);
    let bx1 = ((lo_hi[2] - half) >> SUBPIXEL_BITS).min(vp.width as i32 - 1);
    let by1 = ((lo_hi[3] - half) >> SUBPIXEL_BITS).min(vp.height as i32 - 1);
    if bx0 > bx1 || by0 > by1 {
        return;
    }
    let (e1, e2) = ((x[1] - x[0], y[1] - y[0]), (x[2] - x[0], y[2] - y[0]));
    let area = e1.0 * e2.1 - e1.1 * e2.0;
    if rejected(area as i64, cull) {
        return;
    }
    // Reorder for positive area: swap vertices 1 and 2 (vertex 0 stays the plane's origin).
    let neg = area < 0;
    let (e1, e2) = if neg { (e2, e1) } else { (e1, e2) };
    let (z1, z2) = if neg { (z[2], z[1]) } else { (z[1], z[2]) };
    let area = area.abs();
    // Vertex 0 relative to the centre of the box's first sample.
    let (ox, oy) = (bx0 * ONE as i32 + half, by0 * ONE as i32 + half);
    let p0 = (x[0] - ox, y[0] - oy);
    let mask = coverage(p0, e1, e2, area, [bx0, by0, bx1, by1], vp);
    if mask == 0 {
        keep.empty();
        return;
    }
    let (dzdx, dzdy) = depth_plane(e1, e2, z1 - z[0], z2 - z[0], area as i64);
    // Sample centres of the box are within [lo, hi], vertex 0 too, and hi − lo < 2^11; the box
    // is inside the viewport (< 2^15): all fit.
    let shape = Shape::Small(Small {
        mask,
        x0: bx0 as u16,
        y0: by0 as u16,
        x1: bx1 as u16,
        y1: by1 as u16,
        dx0: -p0.0 as i16,
        dy0: -p0.1 as i16,
    });
    let tri = Tri { id, z: z[0], dzdx, dzdy, shape };
    keep.tri(tri, [bx0 as u32, by0 as u32, bx1 as u32, by1 as u32]);
}

/// [`setup_into`] of any other triangle: products in `i64`.
#[inline(never)]
fn setup_big<K: Keep>(
    a: &ScreenVertex,
    b: &ScreenVertex,
    c: &ScreenVertex,
    cull: Cull,
    id: u32,
    vp: Viewport,
    keep: &mut K,
) {
    let (x, y, z) = ([a.x, b.x, c.x], [a.y, b.y, c.y], [a.z, b.z, c.z]);
    let (x0, y0) = (x[0] as i64, y[0] as i64);
    let area = (x[1] as i64 - x0) * (y[2] as i64 - y0) - (y[1] as i64 - y0) * (x[2] as i64 - x0);
    if rejected(area, cull) {
        return;
    }
    let (x, y, z, area) = if area > 0 {
        (x, y, z, area)
    } else {
        ([x[0], x[2], x[1]], [y[0], y[2], y[1]], [z[0], z[2], z[1]], -area)
    };
    let [bx0, by0, bx1, by1] = sample_bbox(x, y, vp.width, vp.height);
    if bx0 > bx1 || by0 > by1 {
        return;
    }
    let (dzdx, dzdy) =
        depth_plane((x[1] - x[0], y[1] - y[0]), (x[2] - x[0], y[2] - y[0]), z[1] - z[0], z[2] - z[0], area);
    let tri = Tri { id, z: z[0], dzdx, dzdy, shape: Shape::Big { x, y } };
    keep.tri(tri, [bx0 as u32, by0 as u32, bx1 as u32, by1 as u32]);
}

impl Tri {
    /// The inclusive sample bounding box `[x0, y0, x1, y1]` within the viewport, as [`setup`]
    /// gave it.
    pub fn sample_box(&self, vp: Viewport) -> [u32; 4] {
        match self.shape {
            Shape::Small(s) => [s.x0 as u32, s.y0 as u32, s.x1 as u32, s.y1 as u32],
            Shape::Big { x, y } => sample_bbox(x, y, vp.width, vp.height).map(|v| v as u32),
        }
    }

    /// Window depth at the centre of the sample `(dx, dy)` away from vertex 0 (24.8 fixed
    /// point), before clamping: `z + dzdx·dx + dzdy·dy`, in this order, in f32.
    #[inline(always)]
    pub fn depth_at(&self, dx: i64, dy: i64) -> f32 {
        let s = 1.0 / ONE as f32;
        self.z + self.dzdx * (dx as f32 * s) + self.dzdy * (dy as f32 * s)
    }
}

/// The inclusive sample bounding box of the triangle `(x, y)` within `rect`, `None` if they do
/// not meet.
#[inline(always)]
pub fn bbox_in(x: [i32; 3], y: [i32; 3], rect: TileRect) -> Option<[u32; 4]> {
    let b = sample_bbox(x, y, rect.x0 + rect.w, rect.y0 + rect.h);
    let x0 = b[0].max(rect.x0 as i64);
    let y0 = b[1].max(rect.y0 as i64);
    if x0 > b[2] || y0 > b[3] {
        return None;
    }
    Some([x0 as u32, y0 as u32, b[2] as u32, b[3] as u32])
}

#[cfg(test)]
#[path = "setup_tests.rs"]
mod tests;
