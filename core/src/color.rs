//! Colour encodings: linear light to and from sRGB, and exact rounding to 8 bits.
//!
//! All shading and compositing happens in linear light on premultiplied floats; only the
//! edges of the pipeline (decoding colour maps, encoding output) see sRGB.

use std::sync::OnceLock;

/// sRGB transfer function, decoded: code value in [0, 1] to linear light.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// sRGB transfer function, encoded: linear light in [0, 1] to code value.
pub fn linear_to_srgb(l: f32) -> f32 {
    if l <= 0.003_130_8 { l * 12.92 } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 }
}

/// Linear float to an 8-bit code value, `round(255·c)` clamped (the peers' convention).
#[inline]
pub fn linear_to_u8(c: f32) -> u8 {
    // NaN maps to 0 through the saturating cast.
    (c * 255.0 + 0.5).clamp(0.0, 255.0) as u8
}

/// The decision thresholds of the exactly rounded sRGB encoder: code `k` is chosen for linear
/// values in `[T[k-1], T[k])`, where `T[k]` is the linear value of code `k + ½`.
fn srgb_thresholds() -> &'static [f32; 255] {
    static T: OnceLock<[f32; 255]> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = [0.0f32; 255];
        for (k, v) in t.iter_mut().enumerate() {
            *v = srgb_to_linear_f64((k as f64 + 0.5) / 255.0) as f32;
        }
        t
    })
}

fn srgb_to_linear_f64(c: f64) -> f64 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// Linear float to the exactly rounded 8-bit sRGB code (`round(255·srgb(l))`), by binary
/// search over the 255 decision thresholds: no `powf` per pixel.
#[inline]
pub fn linear_to_srgb_u8(l: f32) -> u8 {
    let t = srgb_thresholds();
    // Count thresholds <= l (NaN counts as 0).
    let mut lo = 0usize;
    let mut len = 255usize;
    while len > 0 {
        let half = len / 2;
        let mid = lo + half;
        if t[mid] <= l {
            lo = mid + 1;
            len -= half + 1;
        } else {
            len = half;
        }
    }
    lo as u8
}

/// 8-bit sRGB code to linear light, by table.
#[inline]
pub fn srgb_u8_to_linear(c: u8) -> f32 {
    static T: OnceLock<[f32; 256]> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = [0.0f32; 256];
        for (k, v) in t.iter_mut().enumerate() {
            *v = srgb_to_linear_f64(k as f64 / 255.0) as f32;
        }
        t
    })[c as usize]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoder_matches_powf_for_every_code_boundary() {
        for i in 0..=100_000 {
            let l = i as f32 / 100_000.0;
            let exact = (linear_to_srgb_f64(l as f64) * 255.0).round() as u8;
            assert_eq!(linear_to_srgb_u8(l), exact, "l = {l}");
        }
    }

    fn linear_to_srgb_f64(l: f64) -> f64 {
        if l <= 0.003_130_8 { l * 12.92 } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 }
    }

    #[test]
    fn half_linear_is_188() {
        assert_eq!(linear_to_srgb_u8(0.5), 188);
        assert_eq!(linear_to_u8(0.5), 128);
        assert_eq!(linear_to_srgb_u8(f32::NAN), 0);
        assert_eq!(linear_to_srgb_u8(7.0), 255);
        assert_eq!(linear_to_srgb_u8(-1.0), 0);
    }

    #[test]
    fn decode_round_trips() {
        for c in 0..=255u8 {
            assert_eq!(linear_to_srgb_u8(srgb_u8_to_linear(c)), c);
        }
    }
}
