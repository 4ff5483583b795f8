//! The resolve: a tile of samples to a tile of pixels.
//!
//! Each pixel is the plain mean of its s × s samples (a box filter over the pixel square), in
//! premultiplied linear light; an uncovered sample counts as transparent black, so alpha is the
//! covered fraction. Depth keeps the nearest sample (1 where nothing was drawn).

use crate::composite::Operator;

/// Where a resolved tile goes: rows of `dst_c` / `dst_d` (`stride` pixels apart), starting at
/// column `x0` of row 0.
pub struct Dest<'a> {
    /// Colour rows.
    pub color: &'a mut [[f32; 4]],
    /// Depth rows, if depth is kept.
    pub depth: Option<&'a mut [f32]>,
    /// Pixels per row.
    pub stride: usize,
    /// First column.
    pub x0: usize,
    /// Composite every pixel over this premultiplied colour as it is stored.
    pub over: Option<[f32; 4]>,
}

/// Box-filters `samples` (`sw` × `sh`, row-major) with `s` × `s` samples per pixel into
/// `(sw / s) × (sh / s)` pixels of `dst`; `depth` likewise by minimum.
pub fn box_filter(samples: &[[f32; 4]], depth: &[f32], sw: u32, sh: u32, s: u32, mut dst: Dest<'_>) {
    let (pw, ph) = ((sw / s) as usize, (sh / s) as usize);
    let over = |c: [f32; 4]| match dst.over {
        Some(bg) => Operator::Over.pixel(c, bg),
        None => c,
    };
    if s == 1 {
        for row in 0..ph {
            let d = row * dst.stride + dst.x0;
            dst.color[d..d + pw].copy_from_slice(&samples[row * pw..(row + 1) * pw]);
        }
        return in_place(depth, sw, sh, dst);
    }
    let inv = 1.0 / (s * s) as f32;
    for py in 0..ph {
        for px in 0..pw {
            let mut acc = [0.0f32; 4];
            let mut d = 1.0f32;
            for j in 0..s as usize {
                let row = (py * s as usize + j) * sw as usize + px * s as usize;
                for i in 0..s as usize {
                    let c = samples[row + i];
                    acc[0] += c[0];
                    acc[1] += c[1];
                    acc[2] += c[2];
                    acc[3] += c[3];
                    d = d.min(depth[row + i]);
                }
            }
            let k = py * dst.stride + dst.x0 + px;
            dst.color[k] = over(acc.map(|v| v * inv));
            if let Some(dd) = dst.depth.as_deref_mut() {
                dd[k] = d;
            }
        }
    }
}

/// The resolve of a tile shaded at one sample per pixel straight into `dst` (its `w × h`
/// pixels at column `x0` of `dst.color`'s rows): composites them over `dst.over` in place, and
/// copies the tile's depth.
pub fn in_place(depth: &[f32], w: u32, h: u32, mut dst: Dest<'_>) {
    let (w, h) = (w as usize, h as usize);
    for row in 0..h {
        let d = row * dst.stride + dst.x0;
        if let Some(bg) = dst.over {
            crate::composite::over_row(&mut dst.color[d..d + w], bg);
        }
        if let Some(dd) = dst.depth.as_deref_mut() {
            dd[d..d + w].copy_from_slice(&depth[row * w..(row + 1) * w]);
        }
    }
}

/// [`depth`] of a tile no triangle reached (every sample 1): its `(sw / s) × (sh / s)` pixels
/// of `dst` set to 1, the samples unread.
pub fn depth_clear(sw: u32, sh: u32, s: u32, dst: &mut [f32], stride: usize, x0: usize) {
    let (pw, ph) = ((sw / s) as usize, (sh / s) as usize);
    for py in 0..ph {
        dst[py * stride + x0..][..pw].fill(1.0);
    }
}

/// The depth of a tile of `sw × sh` samples with `s × s` per pixel, nearest sample per pixel,
/// into rows of `dst` (`stride` pixels apart) from column `x0` (a pass that writes depth alone).
pub fn depth(depth: &[f32], sw: u32, sh: u32, s: u32, dst: &mut [f32], stride: usize, x0: usize) {
    let (pw, ph, s, sw) = ((sw / s) as usize, (sh / s) as usize, s as usize, sw as usize);
    if s == 1 {
        // Every sample's depth is in [0, 1] (or the clear's 1), so the minimum with 1 is the
        // sample itself: the rows as they are.
        for py in 0..ph {
            dst[py * stride + x0..][..pw].copy_from_slice(&depth[py * sw..][..pw]);
        }
        return;
    }
    for py in 0..ph {
        for px in 0..pw {
            let mut d = 1.0f32;
            for j in 0..s {
                let row = (py * s + j) * sw + px * s;
                d = depth[row..row + s].iter().fold(d, |d, &x| d.min(x));
            }
            dst[py * stride + x0 + px] = d;
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn depth_alone_keeps_the_nearest_sample_per_pixel() {
        let samples = [0.5, 1.0, 0.7, 0.9, 0.25, 1.0, 1.0, 1.0];
        let mut d = vec![9.0; 3];
        super::depth(&samples, 4, 2, 2, &mut d, 3, 1);
        assert_eq!(d, vec![9.0, 0.25, 0.7]);
    }

    #[test]
    fn half_covered_pixel_has_half_alpha() {
        let s = [[1.0, 1.0, 1.0, 1.0], [0.0; 4], [1.0, 1.0, 1.0, 1.0], [0.0; 4]];
        let (mut c, mut d) = (vec![[9.0; 4]; 2], vec![9.0; 2]);
        let dst = super::Dest { color: &mut c, depth: Some(&mut d), stride: 2, x0: 1, over: None };
        super::box_filter(&s, &[0.5, 1.0, 0.25, 1.0], 2, 2, 2, dst);
        assert_eq!(c, vec![[9.0; 4], [0.5, 0.5, 0.5, 0.5]]);
        assert_eq!(d, vec![9.0, 0.25]);
    }
}
