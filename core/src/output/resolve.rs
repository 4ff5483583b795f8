//! The resolve: a tile of samples to a tile of pixels.
//!
//! Each pixel is the plain mean of its s × s samples (a box filter over the pixel square), in
//! premultiplied linear light; an uncovered sample counts as transparent black, so alpha is the
//! covered fraction. Depth keeps the nearest sample (1 where nothing was drawn).

/// Box-filters `samples` (`sw` × `sh`, row-major) with `s` × `s` samples per pixel into
/// `(sw / s) × (sh / s)` pixels; `depth` likewise by minimum.
pub fn box_filter(
    samples: Vec<[f32; 4]>,
    depth: &[f32],
    sw: u32,
    sh: u32,
    s: u32,
) -> (Vec<[f32; 4]>, Vec<f32>) {
    if s == 1 {
        return (samples, depth.to_vec());
    }
    let (pw, ph) = (sw / s, sh / s);
    let mut colour = vec![[0.0f32; 4]; (pw * ph) as usize];
    let mut near = vec![1.0f32; (pw * ph) as usize];
    let inv = 1.0 / (s * s) as f32;
    for py in 0..ph {
        for px in 0..pw {
            let mut acc = [0.0f32; 4];
            let mut d = 1.0f32;
            for j in 0..s {
                let row = ((py * s + j) * sw + px * s) as usize;
                for i in 0..s as usize {
                    let c = samples[row + i];
                    acc[0] += c[0];
                    acc[1] += c[1];
                    acc[2] += c[2];
                    acc[3] += c[3];
                    d = d.min(depth[row + i]);
                }
            }
            let k = (py * pw + px) as usize;
            colour[k] = acc.map(|v| v * inv);
            near[k] = d;
        }
    }
    (colour, near)
}

#[cfg(test)]
mod tests {
    #[test]
    fn half_covered_pixel_has_half_alpha() {
        let s = [[1.0, 1.0, 1.0, 1.0], [0.0; 4], [1.0, 1.0, 1.0, 1.0], [0.0; 4]];
        let (c, d) = super::box_filter(s.to_vec(), &[0.5, 1.0, 0.25, 1.0], 2, 2, 2);
        assert_eq!(c, vec![[0.5, 0.5, 0.5, 0.5]]);
        assert_eq!(d, vec![0.25]);
    }
}
