//! AVX2 batch kernels: eight lookups per step, the same arithmetic as the scalar paths.
//!
//! [`trilinear_many`] computes, for eight lookups at once, what [`Texture::trilinear_masked`]
//! computes for one: the level of detail, the two levels, and in each the four texel indices and
//! the two bilinear weights. The texels are then read and blended lookup by lookup, both levels
//! in one 256-bit register. Every step is the scalar step on eight lanes (IEEE adds,
//! multiplies, square roots and conversions, no fused multiply-add, no approximate reciprocal),
//! so the results are the scalar ones bit for bit; the tests check it. A group of eight with a
//! coordinate the masked path cannot take, or that needs a level that cannot be resolved, goes
//! through the scalar path lookup by lookup.
//!
//! Used only when the CPU reports AVX2 at run time ([`available`]).
//!
//! One file per kernel: `trilinear.rs` ([`trilinear_many`], the float filter), `fixed.rs`
//! ([`trilinear_fixed_many`], the 15-bit copy) and `anisotropic.rs` ([`anisotropic_many`]); this
//! file holds what they share: [`available`], the vector floor and the level of detail ([`lod`]).
//!
//! [`Texture::trilinear_masked`]: crate::texture::Texture::trilinear_masked

use std::arch::x86_64::*;

use glam::Vec2;

use super::gl::MAGIC;

mod anisotropic;
mod fixed;
mod trilinear;

pub(super) use anisotropic::anisotropic_many;
pub(super) use fixed::trilinear_fixed_many;
pub(super) use trilinear::trilinear_many;

/// Whether this CPU runs the kernels of this module.
#[inline]
pub(super) fn available() -> bool {
    crate::cpu::avx2()
}

/// ⌊x⌋ per lane for |x| < 2²², as `floor_small`.
#[inline]
#[target_feature(enable = "avx2")]
fn floor(x: __m256) -> __m256 {
    let m = _mm256_set1_ps(MAGIC);
    let r = _mm256_sub_ps(_mm256_add_ps(x, m), m);
    _mm256_sub_ps(r, _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(r, x), _mm256_set1_ps(1.0)))
}

/// One batch of eight trilinear lookups' level of detail, as `MaskedChain::lambda` and
/// [`Texture::trilinear_masked`] compute it.
///
/// [`Texture::trilinear_masked`]: crate::texture::Texture::trilinear_masked
struct Lod {
    /// The coordinates.
    u: __m256,
    v: __m256,
    /// `⌊λ⌋`, the level above it when `fract λ > 0` (else `⌊λ⌋` again), and `fract λ`.
    k: __m256i,
    top: __m256i,
    frac: __m256,
    /// Whether any lane needs its `top` level.
    any_up: bool,
}

impl Lod {
    /// The highest `top`.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn highest(&self) -> usize {
        let mut tops = [0u32; 8];
        // SAFETY: eight lanes into an array of eight.
        unsafe { _mm256_storeu_si256(tops.as_mut_ptr().cast(), self.top) };
        tops.iter().copied().max().unwrap_or(0) as usize
    }
}

/// What [`lod`] needs of a chain, as vectors made once: level 0's size and the last level.
struct LodScale {
    w: __m256,
    h: __m256,
    last: __m256,
}

impl LodScale {
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new(size: Vec2, last: usize) -> Self {
        LodScale { w: _mm256_set1_ps(size.x), h: _mm256_set1_ps(size.y), last: _mm256_set1_ps(last as f32) }
    }
}

/// The [`Lod`] of lookups `i..i + 8`, or `None` when a coordinate is outside the masked range
/// (`|u|, |v| < 2²²`, false for NaN), which the scalar path takes.
///
/// # Safety
/// `i + 8` must not exceed the length of `cols`' columns.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn lod(scale: &LodScale, cols: &[&[f32]; 6], i: usize) -> Option<Lod> {
    let [u, v, dudx, dvdx, dudy, dvdy] = *cols;
    // SAFETY: `i + 8` is within every column (the caller's promise).
    let load = |c: &[f32]| unsafe { _mm256_loadu_ps(c.as_ptr().add(i)) };
    let (uu, vv) = (load(u), load(v));
    let abs = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff));
    let limit = _mm256_set1_ps(4_194_304.0);
    let ok = _mm256_and_ps(
        _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_and_ps(uu, abs), limit),
        _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_and_ps(vv, abs), limit),
    );
    if _mm256_movemask_ps(ok) != 0xff {
        return None;
    }
    // λ as `MaskedChain::lambda`: squared lengths in level-0 texels.
    let (sw, sh) = (scale.w, scale.h);
    let len2 = |a: __m256, b: __m256| {
        let (a, b) = (_mm256_mul_ps(a, sw), _mm256_mul_ps(b, sh));
        _mm256_add_ps(_mm256_mul_ps(a, a), _mm256_mul_ps(b, b))
    };
    let (x, y) = (len2(load(dudx), load(dvdx)), len2(load(dudy), load(dvdy)));
    // f32::max: the other operand where one is NaN; then NaN (both) → 0.
    let m = _mm256_max_ps(y, x);
    let m = _mm256_blendv_ps(m, y, _mm256_cmp_ps::<_CMP_UNORD_Q>(x, x));
    let rho = _mm256_sqrt_ps(_mm256_max_ps(m, _mm256_setzero_ps()));
    // `texture_unit_log2`: exponent plus mantissa fraction. Zero and subnormal ρ give about
    // −127, ∞ gives 128; the clamp below makes them 0 and the last level.
    let bits = _mm256_castps_si256(rho);
    let e = _mm256_sub_epi32(_mm256_srli_epi32::<23>(bits), _mm256_set1_epi32(127));
    let mant = _mm256_castsi256_ps(_mm256_or_si256(
        _mm256_and_si256(bits, _mm256_set1_epi32(0x007f_ffff)),
        _mm256_set1_epi32(0x3f80_0000),
    ));
    let l = _mm256_add_ps(_mm256_cvtepi32_ps(e), _mm256_sub_ps(mant, _mm256_set1_ps(1.0)));
    let lambda =
        _mm256_and_ps(_mm256_min_ps(l, scale.last), _mm256_cmp_ps::<_CMP_GT_OQ>(l, _mm256_setzero_ps()));
    let k = _mm256_cvttps_epi32(lambda);
    let frac = _mm256_sub_ps(lambda, _mm256_cvtepi32_ps(k));
    let up = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GT_OQ>(frac, _mm256_setzero_ps()));
    let top = _mm256_sub_epi32(k, up);
    let any_up = _mm256_movemask_ps(_mm256_castsi256_ps(up)) != 0;
    Some(Lod { u: uu, v: vv, k, top, frac, any_up })
}
