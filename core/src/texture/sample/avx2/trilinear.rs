//! The AVX2 kernel of the float trilinear filter through a [`MaskedChain`].
//!
//! Takes a texture's chain of mask-addressed levels and [`Lookups`]; gives each lookup's RGBA,
//! what [`Texture::trilinear_masked`] gives for it, bit for bit: the level of detail and the
//! texel addresses eight lookups at a time, then each lookup's texels blended with both levels
//! in one register.

use std::arch::x86_64::*;

use super::super::Lookups;
use super::super::gl::MaskedChain;
use super::{LodScale, floor, lod};
use crate::texture::Texture;

/// Per level, as eight-lane tables for `_mm256_permutevar8x32`: levels 0–7 in `lo`, 8–15 in `hi`.
struct Table {
    lo: __m256,
    hi: __m256,
}

impl Table {
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new(values: &[f32; MaskedChain::MAX_LEVELS]) -> Self {
        // SAFETY: reads 8 + 8 floats of a 16-float array.
        unsafe { Table { lo: _mm256_loadu_ps(values.as_ptr()), hi: _mm256_loadu_ps(values.as_ptr().add(8)) } }
    }

    /// The entry of each lane's level `k` (0 to 15).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn at(&self, k: __m256i) -> __m256 {
        let high = _mm256_castsi256_ps(_mm256_cmpgt_epi32(k, _mm256_set1_epi32(7)));
        _mm256_blendv_ps(_mm256_permutevar8x32_ps(self.lo, k), _mm256_permutevar8x32_ps(self.hi, k), high)
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    fn at_i(&self, k: __m256i) -> __m256i {
        _mm256_castps_si256(self.at(k))
    }
}

/// The level tables of a chain's resolved levels: sizes, masks and row shifts, and where each
/// level's texels start.
struct Levels {
    w: Table,
    h: Table,
    mw: Table,
    mh: Table,
    shift: Table,
    base: [*const u8; MaskedChain::MAX_LEVELS],
}

impl Levels {
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new(chain: &MaskedChain<'_>) -> Self {
        let mut t = [[0f32; MaskedChain::MAX_LEVELS]; 5];
        let mut base = [chain.levels[0].0.texels.as_ptr().cast::<u8>(); MaskedChain::MAX_LEVELS];
        for (k, (l, _)) in chain.levels.iter().enumerate().take(chain.count) {
            base[k] = l.texels.as_ptr().cast();
            t[0][k] = l.size.x;
            t[1][k] = l.size.y;
            t[2][k] = f32::from_bits(l.mask[0] as u32);
            t[3][k] = f32::from_bits(l.mask[1] as u32);
            t[4][k] = f32::from_bits(l.shift);
        }
        Levels {
            w: Table::new(&t[0]),
            h: Table::new(&t[1]),
            mw: Table::new(&t[2]),
            mh: Table::new(&t[3]),
            shift: Table::new(&t[4]),
            base,
        }
    }
}

/// One level's part of eight bilinear lookups: the texels' byte offsets in their level
/// (top-left, top-right, bottom-left, bottom-right) and the weights along x and y.
struct Corners {
    index: [[u32; 8]; 4],
    ax: [f32; 8],
    ay: [f32; 8],
}

/// [`super::super::gl::MaskedLevel::bilinear`]'s addressing in the levels `k` of the lanes, for the
/// coordinates' fractions `fu`, `fv` (`u − ⌊u⌋`).
#[inline]
#[target_feature(enable = "avx2")]
fn corners(levels: &Levels, k: __m256i, fu: __m256, fv: __m256, out: &mut Corners) {
    // SAFETY: the stores write eight lanes into arrays of eight.
    unsafe {
        let half = _mm256_set1_ps(0.5);
        let x = _mm256_sub_ps(_mm256_mul_ps(fu, levels.w.at(k)), half);
        let y = _mm256_sub_ps(_mm256_mul_ps(fv, levels.h.at(k)), half);
        let (fx, fy) = (floor(x), floor(y));
        _mm256_storeu_ps(out.ax.as_mut_ptr(), _mm256_sub_ps(x, fx));
        _mm256_storeu_ps(out.ay.as_mut_ptr(), _mm256_sub_ps(y, fy));
        // Whole values in [−1, 2²²): the conversion is exact.
        let (ix, iy) = (_mm256_cvttps_epi32(fx), _mm256_cvttps_epi32(fy));
        let one = _mm256_set1_epi32(1);
        let (mw, mh, shift) = (levels.mw.at_i(k), levels.mh.at_i(k), levels.shift.at_i(k));
        let c0 = _mm256_and_si256(ix, mw);
        let c1 = _mm256_and_si256(_mm256_add_epi32(ix, one), mw);
        let r0 = _mm256_sllv_epi32(_mm256_and_si256(iy, mh), shift);
        let r1 = _mm256_sllv_epi32(_mm256_and_si256(_mm256_add_epi32(iy, one), mh), shift);
        // Byte offsets: the caller checked that level 0's bytes fit in 32 bits.
        let store = |i: &mut [u32; 8], v: __m256i| {
            _mm256_storeu_si256(i.as_mut_ptr().cast(), _mm256_slli_epi32::<4>(v))
        };
        store(&mut out.index[0], _mm256_add_epi32(r0, c0));
        store(&mut out.index[1], _mm256_add_epi32(r0, c1));
        store(&mut out.index[2], _mm256_add_epi32(r1, c0));
        store(&mut out.index[3], _mm256_add_epi32(r1, c1));
    }
}

/// [`Texture::trilinear_many`] through `chain` (repeat on both axes, levels addressed by
/// masks), eight lookups at a time, into `dst` (as long as `lookups`).
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(in crate::texture::sample) unsafe fn trilinear_many<'a>(
    t: &'a Texture,
    chain: &mut MaskedChain<'a>,
    lookups: &Lookups,
    dst: &mut [[f32; 4]],
) {
    let n = lookups.len().min(dst.len());
    let cols = lookups.columns();
    let mut levels = Levels::new(chain);
    let mut resolved = chain.count;
    let (mut near, mut far) = (
        Corners { index: [[0; 8]; 4], ax: [0.0; 8], ay: [0.0; 8] },
        Corners { index: [[0; 8]; 4], ax: [0.0; 8], ay: [0.0; 8] },
    );
    let (mut ks, mut tops, mut ts) = ([0u32; 8], [0u32; 8], [0f32; 8]);
    // Byte offsets into level 0 (the largest) must fit in 32 bits, else lookup by lookup.
    let full = if chain.levels[0].0.texels.len() < 1 << 28 { n / 8 * 8 } else { 0 };
    let scale = LodScale::new(chain.size, chain.last);
    let mut i = 0;
    while i < full {
        // SAFETY: `i + 8 ≤ n`, the length of every column.
        let batch = unsafe { lod(&scale, &cols, i) };
        let fast = match batch {
            Some(b) if b.highest() < resolved || chain.resolve(t, b.highest()) => {
                if chain.count != resolved {
                    resolved = chain.count;
                    levels = Levels::new(chain);
                }
                // SAFETY: eight-lane stores into arrays of eight.
                unsafe {
                    _mm256_storeu_si256(ks.as_mut_ptr().cast(), b.k);
                    _mm256_storeu_si256(tops.as_mut_ptr().cast(), b.top);
                    _mm256_storeu_ps(ts.as_mut_ptr(), b.frac);
                }
                let fu = _mm256_sub_ps(b.u, floor(b.u));
                let fv = _mm256_sub_ps(b.v, floor(b.v));
                corners(&levels, b.k, fu, fv, &mut near);
                if b.any_up {
                    corners(&levels, b.top, fu, fv, &mut far);
                }
                true
            }
            _ => false,
        };
        if fast {
            for (j, o) in dst[i..i + 8].iter_mut().enumerate() {
                if ts[j] <= 0.0 {
                    // One level (magnified, or λ whole): its bilinear lookup alone.
                    let a = levels.base[ks[j] as usize & 15];
                    // SAFETY: as below, for level `k`.
                    unsafe {
                        let texel = |c: usize| _mm_loadu_ps(a.add(near.index[c][j] as usize).cast());
                        let (ax, ay) = (_mm_broadcast_ss(&near.ax[j]), _mm_broadcast_ss(&near.ay[j]));
                        let (p, q) = (texel(0), texel(1));
                        let top = _mm_add_ps(p, _mm_mul_ps(_mm_sub_ps(q, p), ax));
                        let (r, s) = (texel(2), texel(3));
                        let bottom = _mm_add_ps(r, _mm_mul_ps(_mm_sub_ps(s, r), ax));
                        _mm_storeu_ps(
                            o.as_mut_ptr(),
                            _mm_add_ps(top, _mm_mul_ps(_mm_sub_ps(bottom, top), ay)),
                        );
                    }
                    continue;
                }
                let (a, b) = (levels.base[ks[j] as usize & 15], levels.base[tops[j] as usize & 15]);
                // SAFETY: every offset is 16·(`row·w + col`) in its level with `col ≤ w − 1` and
                // `row ≤ h − 1` (masks), so below `w·h` texels, which `MaskedLevel::new` checked
                // is the level's texel count; both levels are resolved (`top ≤ highest < count`,
                // `k ≤ top`), so their bases are theirs.
                unsafe {
                    let texel = |c: usize| {
                        let (p, q) = (a.add(near.index[c][j] as usize), b.add(far.index[c][j] as usize));
                        _mm256_loadu2_m128(q.cast(), p.cast())
                    };
                    let pair = |x: &[f32; 8], y: &[f32; 8]| {
                        _mm256_set_m128(_mm_broadcast_ss(&y[j]), _mm_broadcast_ss(&x[j]))
                    };
                    let (ax, ay) = (pair(&near.ax, &far.ax), pair(&near.ay, &far.ay));
                    let (p, q) = (texel(0), texel(1));
                    let top = _mm256_add_ps(p, _mm256_mul_ps(_mm256_sub_ps(q, p), ax));
                    let (r, s) = (texel(2), texel(3));
                    let bottom = _mm256_add_ps(r, _mm256_mul_ps(_mm256_sub_ps(s, r), ax));
                    let both = _mm256_add_ps(top, _mm256_mul_ps(_mm256_sub_ps(bottom, top), ay));
                    let (lo, hi) = (_mm256_castps256_ps128(both), _mm256_extractf128_ps::<1>(both));
                    let c = _mm_add_ps(lo, _mm_mul_ps(_mm_sub_ps(hi, lo), _mm_set1_ps(ts[j])));
                    _mm_storeu_ps(o.as_mut_ptr(), c);
                }
            }
        } else {
            for (j, o) in dst[i..i + 8].iter_mut().enumerate() {
                *o = t.trilinear_masked(chain, lookups.get(i + j));
            }
            if chain.count != resolved {
                resolved = chain.count;
                levels = Levels::new(chain);
            }
        }
        i += 8;
    }
    for (j, o) in dst.iter_mut().enumerate().skip(full) {
        *o = t.trilinear_masked(chain, lookups.get(j));
    }
}
