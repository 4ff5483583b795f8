//! The per-tile edge walk: a set-up triangle into a tile's visibility buffer.
//!
//! For each sample centre of the triangle's bounding box within the tile, the three biased edge
//! functions are stepped incrementally (integer adds); a sample is inside when all are ≥ 0
//! (one sign test on their OR). Inside samples pass the depth test when nearer (LESS) than what
//! the tile holds, and then take the triangle's depth and id.

use super::TileRect;
use super::setup::Tri;

/// Calls `f(i, j, z)` for every sample (column `i`, row `j` of the sample grid) of `rect` that
/// `t` covers, with the triangle's window depth there (clamped to [0, 1]).
#[inline(always)]
pub fn walk(t: &Tri, rect: TileRect, mut f: impl FnMut(u32, u32, f32)) {
    let Some([x0, y0, x1, y1]) = t.bbox_in(rect) else { return };
    let (sx, sy) = t.steps();
    let mut row = t.edges_at(x0, y0);
    for j in y0..=y1 {
        let mut e = row;
        let zrow = t.depth_at(x0, j);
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
