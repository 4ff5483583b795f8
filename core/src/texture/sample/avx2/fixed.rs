//! The AVX2 kernel of the trilinear filter on a map's 15-bit copy ([`crate::texture::fixed`]).
//!
//! Takes a texture's [`FixedChain`] and [`Lookups`]; gives each lookup's RGBA, what
//! [`Texture::trilinear_fixed`] gives for it, bit for bit: the level of detail and the addressing
//! on eight lanes, then the texels and the integer lerps on 16-bit lanes, two lookups at a time,
//! through the level tables and byte shuffles below.

use std::arch::x86_64::*;

use super::super::Lookups;
use super::super::gl::{FixedChain, MaskedChain};
use super::{LodScale, floor, lod};
use crate::texture::Texture;
use crate::texture::fixed::{self, Fixed};

/// A 15-bit copy's level tables ([`Fixed`]): sizes, masks, stored row lengths and where
/// each level starts in the one texel array, 16 entries each, read from memory as needed (kept
/// in registers, as `Levels` keeps the float ones, they are twelve that the kernel then
/// spills); and the copy's level count in every lane.
struct FixedTables<'f> {
    t: &'f [[f32; MaskedChain::MAX_LEVELS]; 6],
    count: __m256i,
}

impl<'f> FixedTables<'f> {
    #[inline]
    #[target_feature(enable = "avx2")]
    fn new(f: &'f Fixed) -> Self {
        FixedTables { t: &f.tables, count: _mm256_set1_epi32(f.levels.len() as i32) }
    }

    /// Whether the copy holds every lane's level `k`.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn holds(&self, k: __m256i) -> bool {
        _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpgt_epi32(self.count, k))) == 0xff
    }
}

/// One level's entries of the [`FixedTables`] per lane.
struct LevelEntries {
    w: __m256,
    h: __m256,
    mw: __m256i,
    mh: __m256i,
    stride: __m256i,
    offset: __m256i,
}

impl LevelEntries {
    /// Each lane's level `k` (0 to 15): one broadcast per table when every lane has the same
    /// level (neighbouring lookups mostly do), else two permutes and a blend per table.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn of(tb: &FixedTables<'_>, k: __m256i) -> Self {
        let k0 = _mm256_cvtsi256_si32(k);
        let same =
            _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(k, _mm256_set1_epi32(k0)))) == 0xff;
        let at: [__m256; 6] = if same {
            let k0 = k0 as usize % MaskedChain::MAX_LEVELS;
            std::array::from_fn(|c| _mm256_set1_ps(tb.t[c][k0]))
        } else {
            let high = _mm256_castsi256_ps(_mm256_cmpgt_epi32(k, _mm256_set1_epi32(7)));
            std::array::from_fn(|c| {
                // SAFETY: two eight-float reads of a sixteen-float table.
                let (lo, hi) =
                    unsafe { (_mm256_loadu_ps(tb.t[c].as_ptr()), _mm256_loadu_ps(tb.t[c].as_ptr().add(8))) };
                _mm256_blendv_ps(_mm256_permutevar8x32_ps(lo, k), _mm256_permutevar8x32_ps(hi, k), high)
            })
        };
        let i = _mm256_castps_si256;
        LevelEntries { w: at[0], h: at[1], mw: i(at[2]), mh: i(at[3]), stride: i(at[4]), offset: i(at[5]) }
    }
}

/// One level's part of eight bilinear lookups in a 15-bit copy: per lane the index of the top
/// pair's first texel and of the bottom pair's.
struct FixedCorners {
    top: [u32; 8],
    bottom: [u32; 8],
}

impl FixedCorners {
    const ZERO: FixedCorners = FixedCorners { top: [0; 8], bottom: [0; 8] };
}

/// [`fixed::weight`] per lane.
#[inline]
#[target_feature(enable = "avx2")]
fn weights(a: __m256) -> __m256i {
    let w = _mm256_cvttps_epi32(_mm256_mul_ps(a, _mm256_set1_ps(32768.0)));
    _mm256_min_epi32(w, _mm256_set1_epi32(fixed::ONE))
}

/// [`Fixed::bilinear`]'s addressing in the levels `k` of the lanes, for the coordinates'
/// fractions `fu`, `fv`; gives the weights (along x, along y) also as vectors.
#[inline]
#[target_feature(enable = "avx2")]
fn fixed_corners(
    tb: &FixedTables<'_>,
    k: __m256i,
    fu: __m256,
    fv: __m256,
    out: &mut FixedCorners,
) -> (__m256i, __m256i) {
    let e = LevelEntries::of(tb, k);
    let half = _mm256_set1_ps(0.5);
    let x = _mm256_sub_ps(_mm256_mul_ps(fu, e.w), half);
    let y = _mm256_sub_ps(_mm256_mul_ps(fv, e.h), half);
    let (fx, fy) = (floor(x), floor(y));
    // Whole values in [−1, 2²²): the conversion is exact.
    let c0 = _mm256_and_si256(_mm256_cvttps_epi32(fx), e.mw);
    let r0 = _mm256_and_si256(_mm256_cvttps_epi32(fy), e.mh);
    let top = _mm256_add_epi32(_mm256_add_epi32(_mm256_mullo_epi32(r0, e.stride), c0), e.offset);
    let store = |a: &mut [u32; 8], v: __m256i| {
        // SAFETY: eight lanes into an array of eight.
        unsafe { _mm256_storeu_si256(a.as_mut_ptr().cast(), v) }
    };
    store(&mut out.top, top);
    store(&mut out.bottom, _mm256_add_epi32(top, e.stride));
    (weights(_mm256_sub_ps(x, fx)), weights(_mm256_sub_ps(y, fy)))
}

/// `vpshufb` as written: the compiler sees through the intrinsic and, knowing the operand is a
/// broadcast, rewrites one byte shuffle as two or three word and lane shuffles, which compete
/// for the same execution port.
macro_rules! vpshufb {
    ($name:ident, $t:ty, $reg:ident, $doc:literal) => {
        #[doc = $doc]
        #[inline]
        #[target_feature(enable = "avx2")]
        fn $name(a: $t, pattern: $t) -> $t {
            let out;
            // SAFETY: one AVX2 instruction on registers (the CPU has AVX2: this function's
            // feature).
            unsafe {
                std::arch::asm!("vpshufb {o}, {a}, {p}", o = lateout($reg) out, a = in($reg) a, p = in($reg) pattern, options(pure, nomem, nostack, preserves_flags));
            }
            out
        }
    };
}
vpshufb!(shuffle_bytes, __m256i, ymm_reg, "`vpshufb` on 32 bytes.");
vpshufb!(shuffle_bytes128, __m128i, xmm_reg, "[`shuffle_bytes`] on 16 bytes.");

/// [`Texture::trilinear_many`] through the 15-bit copy of `chain`, eight lookups at a time,
/// into `dst` (as long as `lookups`): the level of detail and the addressing on eight lanes as
/// in [`super::trilinear_many`], then two lookups at a time the texels and [`Fixed::trilinear`]'s lerps
/// on 16-bit lanes (`pmulhrsw`, whose rounding [`fixed::lerp`] is):
///
/// - along y, per lookup, both levels' top pairs in one register and their bottom pairs in
///   another (two 16-byte reads each);
/// - along x, the two lookups' left columns in one register and their right ones in another;
/// - between the levels, the two lookups' near results against their far ones;
///
/// so that the later lerps, which have fewer values, still fill the registers, and the two
/// results leave as one conversion to `f32` and one 32-byte store. The results are the scalar
/// path's bit for bit; the tests check it.
///
/// (Hardware gathers of one texel per lane were tried first: fewer instructions, but slower on
/// the Xeon this was measured on; measured in BENCHMARKS.md, "15-bit trilinear kernel: hardware
/// gathers".)
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(in crate::texture::sample) unsafe fn trilinear_fixed_many<'a>(
    t: &'a Texture,
    chain: &mut FixedChain<'a>,
    lookups: &Lookups,
    dst: &mut [[f32; 4]],
) {
    let n = lookups.len().min(dst.len());
    let cols = lookups.columns();
    let mut fixed = chain.fixed;
    let mut tables = FixedTables::new(fixed);
    let lod_scale = LodScale::new(chain.size, chain.last);
    let (mut near, mut far) = (FixedCorners::ZERO, FixedCorners::ZERO);
    // Per lookup its four bilinear weights as 16-bit words (near and far along y, near and far
    // along x; the far ones 0 in a one-level batch), and its weight between the levels.
    let (mut packed, mut between) = ([0u64; 8], [0u32; 8]);
    // Byte shuffles of two lookups' packed weights (a 16-byte read, in both halves of the
    // register) or weights between levels (an 8-byte read): word `w` of lookup `l` in every
    // 16-bit lane of a half, or of a quarter.
    let word = |l: i8, w: i8| [8 * l + 2 * w, 8 * l + 2 * w + 1];
    let halves = |lo: [i8; 2], hi: [i8; 2]| {
        _mm256_setr_epi8(
            lo[0], lo[1], lo[0], lo[1], lo[0], lo[1], lo[0], lo[1], lo[0], lo[1], lo[0], lo[1], lo[0], lo[1],
            lo[0], lo[1], hi[0], hi[1], hi[0], hi[1], hi[0], hi[1], hi[0], hi[1], hi[0], hi[1], hi[0], hi[1],
            hi[0], hi[1], hi[0], hi[1],
        )
    };
    let quarters = |a: [i8; 2], b: [i8; 2], c: [i8; 2], d: [i8; 2]| {
        _mm256_setr_epi8(
            a[0], a[1], a[0], a[1], a[0], a[1], a[0], a[1], b[0], b[1], b[0], b[1], b[0], b[1], b[0], b[1],
            c[0], c[1], c[0], c[1], c[0], c[1], c[0], c[1], d[0], d[1], d[0], d[1], d[0], d[1], d[0], d[1],
        )
    };
    // Two levels: each lookup's y weights (near | far); both lookups' x weights (near of the
    // first and second | far of the first and second); both lookups' weights between levels.
    let (y0, y1) = (halves(word(0, 0), word(0, 1)), halves(word(1, 0), word(1, 1)));
    let x01 = quarters(word(0, 2), word(1, 2), word(0, 3), word(1, 3));
    let t01 = _mm256_castsi256_si128(quarters([0, 1], [4, 5], [0, 1], [4, 5]));
    // One level: both lookups' y weights (first | second), their x weights (first, second).
    let one_y = halves(word(0, 0), word(1, 0));
    let one_x = _mm256_castsi256_si128(quarters(word(0, 2), word(1, 2), word(0, 2), word(1, 2)));
    let scale = _mm256_set1_ps(fixed::SCALE);
    let lerp = |a: __m256i, b: __m256i, w: __m256i| {
        _mm256_add_epi16(a, _mm256_mulhrs_epi16(_mm256_sub_epi16(b, a), w))
    };
    let lerp128 =
        |a: __m128i, b: __m128i, w: __m128i| _mm_add_epi16(a, _mm_mulhrs_epi16(_mm_sub_epi16(b, a), w));
    let pair = |a: __m128i, b: __m128i| _mm256_inserti128_si256::<1>(_mm256_castsi128_si256(a), b);
    // Two lookups' results (four 16-bit words each) as floats.
    let floats = |q: __m128i| _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(q)), scale);
    // The last batch, when shorter than eight: its lookups padded with copies of its last one
    // (each lane's result depends on its lookup alone), its results written here first.
    let (mut pad, mut pad_out) = ([[0f32; 8]; 6], [[0f32; 4]; 8]);
    let mut i = 0;
    while i < n {
        let m = (n - i).min(8);
        let (batch_cols, at) = if m == 8 {
            (cols, i)
        } else {
            for (p, c) in pad.iter_mut().zip(cols) {
                for (l, x) in p.iter_mut().enumerate() {
                    *x = c[i + l.min(m - 1)];
                }
            }
            (pad.each_ref().map(|p| &p[..]), 0)
        };
        // SAFETY: `at + 8` is within every column of `batch_cols` (`i + 8 ≤ n`, or the pad).
        let batch = unsafe { lod(&lod_scale, &batch_cols, at) };
        let Some(b) = batch.filter(|b| tables.holds(b.top) || chain.resolve(t, b.highest())) else {
            for (j, o) in dst[i..i + m].iter_mut().enumerate() {
                *o = t.trilinear_fixed(chain, lookups.get(i + j));
            }
            i += m;
            continue;
        };
        if !std::ptr::eq(chain.fixed, fixed) {
            fixed = chain.fixed;
            tables = FixedTables::new(fixed);
        }
        let fu = _mm256_sub_ps(b.u, floor(b.u));
        let fv = _mm256_sub_ps(b.v, floor(b.v));
        let (nwx, nwy) = fixed_corners(&tables, b.k, fu, fv, &mut near);
        let (fwx, fwy) = if b.any_up {
            // SAFETY: an eight-lane store into an array of eight.
            unsafe { _mm256_storeu_si256(between.as_mut_ptr().cast(), weights(b.frac)) };
            fixed_corners(&tables, b.top, fu, fv, &mut far)
        } else {
            (_mm256_setzero_si256(), _mm256_setzero_si256())
        };
        let y = _mm256_or_si256(nwy, _mm256_slli_epi32::<16>(fwy));
        let x = _mm256_or_si256(nwx, _mm256_slli_epi32::<16>(fwx));
        let (lo, hi) = (_mm256_unpacklo_epi32(y, x), _mm256_unpackhi_epi32(y, x));
        // SAFETY: two four-word stores into an array of eight.
        unsafe {
            _mm256_storeu_si256(packed.as_mut_ptr().cast(), _mm256_permute2x128_si256::<0x20>(lo, hi));
            _mm256_storeu_si256(packed.as_mut_ptr().add(4).cast(), _mm256_permute2x128_si256::<0x31>(lo, hi));
        }
        // The indices and weights are read back from memory, not taken out of the registers that
        // made them: an index by a volatile read instead of a lane extraction (which competes
        // with the shuffles below for one port), a pair's weights by one 16-byte broadcast read
        // instead of the lane shuffles the compiler otherwise derives from the registers.
        let (packed, between) = std::hint::black_box((&packed, &between));
        let at = |a: &[u32; 8], j: usize| {
            // SAFETY: a read of an initialised `u32` in a live array.
            unsafe { std::ptr::read_volatile(&a[j]) }
        };
        let base = fixed.texels.as_ptr();
        // SAFETY (the texel reads below): each index is `offset + row·stride + col` of a level
        // the copy holds (`k ≤ top <` its level count in every lane, which `holds` or `resolve`
        // checked), with `col ≤ w − 1`, `row ≤ h − 1` (masks), and the pair's second texel at
        // `col + 1 ≤ w`, the bottom pair at `row + 1 ≤ h`: inside the level's `(w + 1)·(h + 1)`
        // texels.
        let texels = |k: u32| unsafe { _mm_loadu_si128(base.add(k as usize).cast()) };
        let target: *mut [f32; 4] = if m == 8 {
            // SAFETY: `i + 8 ≤ n ≤ dst.len()`.
            unsafe { dst.as_mut_ptr().add(i) }
        } else {
            pad_out.as_mut_ptr()
        };
        // SAFETY (`weights_of`, `out`): `j + 1 < 8`, and `target` holds eight results
        // (`dst[i..i + 8]` or `pad_out`).
        let weights_of =
            |j: usize| unsafe { _mm256_broadcastsi128_si256(_mm_loadu_si128(packed.as_ptr().add(j).cast())) };
        let out = |j: usize, c: __m256| unsafe { _mm256_storeu_ps(target.add(j).cast(), c) };
        if b.any_up {
            for j in (0..8).step_by(2) {
                let w = weights_of(j);
                // Along y, lookup by lookup: [near left, near right | far left, far right].
                let col = |l: usize, wy: __m256i| {
                    let top = pair(texels(at(&near.top, l)), texels(at(&far.top, l)));
                    let bottom = pair(texels(at(&near.bottom, l)), texels(at(&far.bottom, l)));
                    lerp(top, bottom, shuffle_bytes(w, wy))
                };
                let (c0, c1) = (col(j, y0), col(j + 1, y1));
                // Along x: [near of both | far of both].
                let row =
                    lerp(_mm256_unpacklo_epi64(c0, c1), _mm256_unpackhi_epi64(c0, c1), shuffle_bytes(w, x01));
                // SAFETY: `j + 1 < 8`: two words of `between`.
                let wt = unsafe { _mm_loadl_epi64(between.as_ptr().add(j).cast()) };
                let (a, z) = (_mm256_castsi256_si128(row), _mm256_extracti128_si256::<1>(row));
                out(j, floats(lerp128(a, z, shuffle_bytes128(wt, t01))));
            }
        } else {
            for j in (0..8).step_by(2) {
                let w = weights_of(j);
                // Along y: [first left, first right | second left, second right].
                let top = pair(texels(at(&near.top, j)), texels(at(&near.top, j + 1)));
                let bottom = pair(texels(at(&near.bottom, j)), texels(at(&near.bottom, j + 1)));
                let col = lerp(top, bottom, shuffle_bytes(w, one_y));
                let (a, z) = (_mm256_castsi256_si128(col), _mm256_extracti128_si256::<1>(col));
                // Along x: [first, second].
                let wx = shuffle_bytes128(_mm256_castsi256_si128(w), one_x);
                out(j, floats(lerp128(_mm_unpacklo_epi64(a, z), _mm_unpackhi_epi64(a, z), wx)));
            }
        }
        if m < 8 {
            dst[i..i + m].copy_from_slice(&pad_out[..m]);
        }
        i += m;
    }
}
