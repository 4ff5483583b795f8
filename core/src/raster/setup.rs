//! Triangle setup: three window-space vertices to edge functions, fill rule and depth plane.
//!
//! Edge functions are exact: 24.8 fixed-point coordinates, products in `i64`. With the sample
//! grid at most [`super::MAX_GRID`] wide and the guard band at ±[`super::GUARD`], coordinates stay
//! below 2^25 and products below 2^51. The triangle is reordered so that its doubled area is
//! positive (edge functions positive inside); the top-left rule then decides samples exactly on
//! an edge: an edge owns them if it is a *top* edge (horizontal, interior below) or a *left*
//! edge (interior to its right, in y-down window space).

use super::{Cull, ONE, ScreenVertex, Viewport};

/// A set-up triangle, ready to walk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tri {
    /// Vertices in 24.8 fixed point, ordered for positive area.
    pub x: [i64; 3],
    /// Rows, 24.8 fixed point.
    pub y: [i64; 3],
    /// 1 for edges that own their samples (top-left), else 0; edge `k` is opposite vertex `k`.
    pub bias: [i64; 3],
    /// Depth at sample-grid position (0, 0) — the plane `z = z0 + dzdx·x + dzdy·y`, x and y in
    /// samples (f64 so that evaluation far from the origin keeps its precision).
    pub z0: f64,
    /// Depth slope per sample along x.
    pub dzdx: f64,
    /// Depth slope per sample along y.
    pub dzdy: f64,
    /// Inclusive bounding box of the sample centres it may cover, clamped to the viewport.
    pub bbox: [u32; 4],
    /// Visibility id.
    pub id: u32,
}

#[inline]
fn top_left(dx: i64, dy: i64) -> i64 {
    (dy < 0 || (dy == 0 && dx > 0)) as i64
}

/// Sets up a triangle from its window-space vertices (in submission order). `None` when it is
/// culled, degenerate, or covers no sample centre of the viewport.
#[inline]
pub fn setup(v: [ScreenVertex; 3], cull: Cull, id: u32, vp: Viewport) -> Option<Tri> {
    let (x0, y0) = (v[0].x as i64, v[0].y as i64);
    let (x1, y1) = (v[1].x as i64, v[1].y as i64);
    let (x2, y2) = (v[2].x as i64, v[2].y as i64);
    // Doubled signed area in y-down window space. GL's counter-clockwise (y up) front faces
    // have negative area here.
    let area = (x1 - x0) * (y2 - y0) - (y1 - y0) * (x2 - x0);
    if area == 0 {
        return None;
    }
    let front = area < 0;
    match cull {
        Cull::Back if !front => return None,
        Cull::Front if front => return None,
        _ => {}
    }
    // Bounding box of sample centres: sample i is at i·ONE + ONE/2.
    let min_x = x0.min(x1).min(x2);
    let max_x = x0.max(x1).max(x2);
    let min_y = y0.min(y1).min(y2);
    let max_y = y0.max(y1).max(y2);
    let half = ONE / 2;
    let bx0 = (min_x - half + ONE - 1).div_euclid(ONE).max(0);
    let bx1 = (max_x - half).div_euclid(ONE).min(vp.width as i64 - 1);
    let by0 = (min_y - half + ONE - 1).div_euclid(ONE).max(0);
    let by1 = (max_y - half).div_euclid(ONE).min(vp.height as i64 - 1);
    if bx0 > bx1 || by0 > by1 {
        return None;
    }
    let (v, area) = if area > 0 { ([v[0], v[1], v[2]], area) } else { ([v[0], v[2], v[1]], -area) };
    let x = [v[0].x as i64, v[1].x as i64, v[2].x as i64];
    let y = [v[0].y as i64, v[1].y as i64, v[2].y as i64];
    // Edge k runs from vertex k+1 to vertex k+2.
    let bias = [
        top_left(x[2] - x[1], y[2] - y[1]),
        top_left(x[0] - x[2], y[0] - y[2]),
        top_left(x[1] - x[0], y[1] - y[0]),
    ];
    // Depth plane through the three snapped vertices, in sample units.
    let s = 1.0 / ONE as f64;
    let (fx0, fy0) = (x[0] as f64 * s, y[0] as f64 * s);
    let (ex1, ey1) = ((x[1] - x[0]) as f64 * s, (y[1] - y[0]) as f64 * s);
    let (ex2, ey2) = ((x[2] - x[0]) as f64 * s, (y[2] - y[0]) as f64 * s);
    let (dz1, dz2) = ((v[1].z - v[0].z) as f64, (v[2].z - v[0].z) as f64);
    let a = area as f64 * s * s;
    let dzdx = (dz1 * ey2 - dz2 * ey1) / a;
    let dzdy = (ex1 * dz2 - ex2 * dz1) / a;
    let z0 = v[0].z as f64 - dzdx * fx0 - dzdy * fy0;
    Some(Tri { x, y, bias, z0, dzdx, dzdy, bbox: [bx0 as u32, by0 as u32, bx1 as u32, by1 as u32], id })
}

impl Tri {
    /// The three edge functions at the centre of sample (i, j), biased by the fill rule so that
    /// a sample is covered exactly when all three are ≥ 0.
    #[inline]
    pub fn edges_at(&self, i: u32, j: u32) -> [i64; 3] {
        let px = i as i64 * ONE + ONE / 2;
        let py = j as i64 * ONE + ONE / 2;
        let e = |a: usize, b: usize, k: usize| {
            (self.x[b] - self.x[a]) * (py - self.y[a]) - (self.y[b] - self.y[a]) * (px - self.x[a])
                + self.bias[k]
                - 1
        };
        [e(1, 2, 0), e(2, 0, 1), e(0, 1, 2)]
    }

    /// Per-sample steps of the edge functions along x and along y.
    #[inline]
    pub fn steps(&self) -> ([i64; 3], [i64; 3]) {
        let sx = |a: usize, b: usize| -(self.y[b] - self.y[a]) * ONE;
        let sy = |a: usize, b: usize| (self.x[b] - self.x[a]) * ONE;
        ([sx(1, 2), sx(2, 0), sx(0, 1)], [sy(1, 2), sy(2, 0), sy(0, 1)])
    }

    /// Window depth at the centre of sample (i, j).
    #[inline]
    pub fn depth_at(&self, i: u32, j: u32) -> f64 {
        self.z0 + self.dzdx * (i as f64 + 0.5) + self.dzdy * (j as f64 + 0.5)
    }
}
