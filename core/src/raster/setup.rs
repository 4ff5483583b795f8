//! Triangle setup: three window-space vertices to edge functions, fill rule and depth plane.
//!
//! Edge functions are exact: 24.8 fixed-point coordinates, products in `i64`. With the sample
//! grid at most [`super::MAX_GRID`] wide and the guard band at ±[`super::GUARD`], coordinates
//! stay below 2^25 and products below 2^51. The triangle is reordered so that its doubled area
//! is positive (edge functions positive inside); the top-left rule then decides samples exactly
//! on an edge: an edge owns them if it is a *top* edge (horizontal, interior below) or a *left*
//! edge (interior to its right, in y-down window space).
//!
//! A set-up triangle is 40 bytes, stored once per tile it touches by [`super::bin`]; the depth
//! plane is kept relative to the first vertex, so f32 loses nothing that matters far from the
//! origin.

use super::{Cull, ONE, SUBPIXEL_BITS, ScreenVertex, TileRect, Viewport};

/// A set-up triangle, ready to walk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tri {
    /// Columns of the vertices, 24.8 fixed point, ordered for positive area.
    pub x: [i32; 3],
    /// Rows of the vertices, 24.8 fixed point.
    pub y: [i32; 3],
    /// Window depth at vertex 0.
    pub z: f32,
    /// Depth slope per sample along x.
    pub dzdx: f32,
    /// Depth slope per sample along y.
    pub dzdy: f32,
    /// Visibility id.
    pub id: u32,
}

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
pub fn sample_bbox(x: [i32; 3], y: [i32; 3], w: u32, h: u32) -> [i64; 4] {
    let (bx0, bx1) = sample_range(x[0].min(x[1]).min(x[2]), x[0].max(x[1]).max(x[2]), w - 1);
    let (by0, by1) = sample_range(y[0].min(y[1]).min(y[2]), y[0].max(y[1]).max(y[2]), h - 1);
    [bx0, by0, bx1, by1]
}

/// Sets up a triangle from its window-space vertices (in submission order). `None` when it is
/// culled, degenerate, or covers no sample centre of the viewport; else the triangle and its
/// inclusive sample bounding box `[x0, y0, x1, y1]`.
#[inline]
pub fn setup(v: [ScreenVertex; 3], cull: Cull, id: u32, vp: Viewport) -> Option<(Tri, [u32; 4])> {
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
    let b = sample_bbox(x, y, vp.width, vp.height);
    if b[0] > b[2] || b[1] > b[3] {
        return None;
    }
    // Depth plane through the three snapped vertices, in sample units, relative to vertex 0.
    let (ex1, ey1) = ((x[1] - x[0]) as f32, (y[1] - y[0]) as f32);
    let (ex2, ey2) = ((x[2] - x[0]) as f32, (y[2] - y[0]) as f32);
    let (dz1, dz2) = (v[1].z - v[0].z, v[2].z - v[0].z);
    let k = ONE as f32 / area as f32;
    let dzdx = (dz1 * ey2 - dz2 * ey1) * k;
    let dzdy = (ex1 * dz2 - ex2 * dz1) * k;
    let tri = Tri { x, y, z: v[0].z, dzdx, dzdy, id };
    Some((tri, [b[0] as u32, b[1] as u32, b[2] as u32, b[3] as u32]))
}

impl Tri {
    /// The three edge functions at the centre of sample (i, j), biased by the fill rule so that
    /// a sample is covered exactly when all three are ≥ 0. Edge `k` is opposite vertex `k`.
    #[inline(always)]
    pub fn edges_at(&self, i: u32, j: u32) -> [i64; 3] {
        let px = i as i64 * ONE + ONE / 2;
        let py = j as i64 * ONE + ONE / 2;
        let (x, y) = (self.x.map(|v| v as i64), self.y.map(|v| v as i64));
        let e = |a: usize, b: usize| {
            let (dx, dy) = (x[b] - x[a], y[b] - y[a]);
            dx * (py - y[a]) - dy * (px - x[a]) + top_left(dx, dy) - 1
        };
        [e(1, 2), e(2, 0), e(0, 1)]
    }

    /// Per-sample steps of the edge functions along x and along y.
    #[inline(always)]
    pub fn steps(&self) -> ([i64; 3], [i64; 3]) {
        let (x, y) = (self.x.map(|v| v as i64), self.y.map(|v| v as i64));
        let sx = |a: usize, b: usize| -(y[b] - y[a]) * ONE;
        let sy = |a: usize, b: usize| (x[b] - x[a]) * ONE;
        ([sx(1, 2), sx(2, 0), sx(0, 1)], [sy(1, 2), sy(2, 0), sy(0, 1)])
    }

    /// Window depth at the centre of sample (i, j).
    #[inline(always)]
    pub fn depth_at(&self, i: u32, j: u32) -> f32 {
        let s = 1.0 / ONE as f32;
        let dx = (i as i64 * ONE + ONE / 2 - self.x[0] as i64) as f32 * s;
        let dy = (j as i64 * ONE + ONE / 2 - self.y[0] as i64) as f32 * s;
        self.z + self.dzdx * dx + self.dzdy * dy
    }

    /// The inclusive sample bounding box within `rect`, `None` if they do not meet.
    #[inline(always)]
    pub fn bbox_in(&self, rect: TileRect) -> Option<[u32; 4]> {
        let b = sample_bbox(self.x, self.y, rect.x0 + rect.w, rect.y0 + rect.h);
        let x0 = b[0].max(rect.x0 as i64);
        let y0 = b[1].max(rect.y0 as i64);
        if x0 > b[2] || y0 > b[3] {
            return None;
        }
        Some([x0 as u32, y0 as u32, b[2] as u32, b[3] as u32])
    }
}
