//! The unlit textured program: each sample is its texel times the material, no weights and no
//! light.
//!
//! **Takes** a run's texels (looked up in one batch, [`ShadeContext::batch`]); **gives**
//! premultiplied colour per sample, and whether the run is opaque (so that compositing over a
//! background can leave it as it is).

use glam::Vec4;

use super::super::{AlphaMode, ShadeContext, Span, premultiply};
use crate::texture::Texture;

impl ShadeContext<'_> {
    /// One run with its `texels` from `map`; true if every sample written is opaque.
    #[inline(always)]
    pub(in crate::shade) fn unlit_textured_span(
        &self,
        s: &Span<'_, '_>,
        map: &Texture,
        texels: &[[f32; 4]],
        dst: &mut [[f32; 4]],
    ) -> bool {
        let m = &s.surface.material;
        let color = m.color.extend(m.alpha);
        let alpha = m.alpha_mode;
        // Blending an opaque map under an opaque material: every sample's alpha is 1 to
        // rounding, above `premultiply`'s threshold, so it is opaque too.
        let opaque_blend = alpha == AlphaMode::Blend && color.w >= 1.0 && map.is_opaque();
        if alpha == AlphaMode::Opaque || opaque_blend {
            // `premultiply` with α = 1, which `over` leaves as it is.
            tint_opaque(dst, texels, color);
            return true;
        }
        for (o, texel) in dst.iter_mut().zip(texels.iter()) {
            *o = premultiply(color * Vec4::from_array(*texel), alpha);
        }
        false
    }
}

/// `dst[k] = color · texels[k]` with alpha 1: an opaque textured sample, unlit (as many as
/// both hold). Two samples at a time where the CPU has AVX2 (the same products, so the same
/// values).
pub(in crate::shade) fn tint_opaque(dst: &mut [[f32; 4]], texels: &[[f32; 4]], color: Vec4) {
    let n = dst.len().min(texels.len());
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::avx2() {
        // SAFETY: the CPU has AVX2 (checked at run time).
        done = unsafe { tint_opaque_avx2(&mut dst[..n], &texels[..n], color) };
    }
    for (o, texel) in dst[done..n].iter_mut().zip(&texels[done..n]) {
        let mut c = color * Vec4::from_array(*texel);
        c.w = 1.0;
        *o = c.to_array();
    }
}

/// [`tint_opaque`]'s first `2·⌊n/2⌋` samples (`n` the length of both); returns how many.
///
/// # Safety
/// The CPU must have AVX2; `dst` and `texels` must be equally long.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn tint_opaque_avx2(dst: &mut [[f32; 4]], texels: &[[f32; 4]], color: Vec4) -> usize {
    use std::arch::x86_64::*;
    let c = color.to_array();
    let c = _mm256_setr_ps(c[0], c[1], c[2], c[3], c[0], c[1], c[2], c[3]);
    let one = _mm256_set1_ps(1.0);
    let pairs = dst.len() / 2;
    let (o, t) = (dst.as_mut_ptr().cast::<f32>(), texels.as_ptr().cast::<f32>());
    for k in 0..pairs {
        // SAFETY: samples `2k` and `2k + 1` of both (`2k + 2 ≤ len`), eight floats each.
        unsafe {
            let v = _mm256_mul_ps(c, _mm256_loadu_ps(t.add(8 * k)));
            _mm256_storeu_ps(o.add(8 * k), _mm256_blend_ps::<0b1000_1000>(v, one));
        }
    }
    2 * pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tint_opaque_is_the_product_with_alpha_one_at_every_length() {
        let color = Vec4::new(0.3, 1.7, 0.9, 0.25);
        for n in 0..11 {
            let texels: Vec<[f32; 4]> =
                (0..n).map(|k| [k as f32 * 0.37, 1.0 / (k as f32 + 3.0), 0.1 + k as f32, 0.5]).collect();
            let mut got = vec![[f32::NAN; 4]; n + 1];
            tint_opaque(&mut got[..n], &texels, color);
            for (g, t) in got.iter().zip(&texels) {
                let c = color * Vec4::from_array(*t);
                assert_eq!(g.map(f32::to_bits), [c.x, c.y, c.z, 1.0].map(f32::to_bits), "length {n}");
            }
            assert!(got[n][0].is_nan(), "nothing past the samples is written");
        }
    }
}
