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

use std::arch::x86_64::*;

use glam::Vec2;

use super::Lookups;
use super::area::{ProbeBox, probes_2x2_masked};
use super::gl::{FixedChain, MAGIC, MaskedChain};
use crate::texture::Texture;
use crate::texture::fixed::{self, Fixed};

/// Whether this CPU runs the kernels of this module.
#[inline]
pub(super) fn available() -> bool {
    crate::cpu::avx2()
}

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

/// ⌊x⌋ per lane for |x| < 2²², as `floor_small`.
#[inline]
#[target_feature(enable = "avx2")]
fn floor(x: __m256) -> __m256 {
    let m = _mm256_set1_ps(MAGIC);
    let r = _mm256_sub_ps(_mm256_add_ps(x, m), m);
    _mm256_sub_ps(r, _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(r, x), _mm256_set1_ps(1.0)))
}

/// One level's part of eight bilinear lookups: the texels' byte offsets in their level
/// (top-left, top-right, bottom-left, bottom-right) and the weights along x and y.
struct Corners {
    index: [[u32; 8]; 4],
    ax: [f32; 8],
    ay: [f32; 8],
}

/// [`super::gl::MaskedLevel::bilinear`]'s addressing in the levels `k` of the lanes, for the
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

/// One batch of eight trilinear lookups' level of detail, as [`MaskedChain::lambda`] and
/// [`Texture::trilinear_masked`] compute it.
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

/// [`Texture::trilinear_many`] through `chain` (repeat on both axes, levels addressed by
/// masks), eight lookups at a time, into `dst` (as long as `lookups`).
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn trilinear_many<'a>(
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

/// A 15-bit copy's level tables ([`Fixed`]): sizes, masks, stored row lengths and where
/// each level starts in the one texel array, 16 entries each, read from memory as needed (kept
/// in registers, as [`Levels`] keeps the float ones, they are twelve that the kernel then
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
#[inline]
#[target_feature(enable = "avx2")]
fn shuffle_bytes(a: __m256i, pattern: __m256i) -> __m256i {
    let out;
    // SAFETY: one AVX2 instruction on registers (the CPU has AVX2: this function's feature).
    unsafe {
        std::arch::asm!("vpshufb {o}, {a}, {p}", o = lateout(ymm_reg) out, a = in(ymm_reg) a, p = in(ymm_reg) pattern, options(pure, nomem, nostack, preserves_flags));
    }
    out
}

/// [`shuffle_bytes`] on 16 bytes.
#[inline]
#[target_feature(enable = "avx2")]
fn shuffle_bytes128(a: __m128i, pattern: __m128i) -> __m128i {
    let out;
    // SAFETY: one AVX instruction on registers.
    unsafe {
        std::arch::asm!("vpshufb {o}, {a}, {p}", o = lateout(xmm_reg) out, a = in(xmm_reg) a, p = in(xmm_reg) pattern, options(pure, nomem, nostack, preserves_flags));
    }
    out
}

/// [`Texture::trilinear_many`] through the 15-bit copy of `chain`, eight lookups at a time,
/// into `dst` (as long as `lookups`): the level of detail and the addressing on eight lanes as
/// in [`trilinear_many`], then two lookups at a time the texels and [`Fixed::trilinear`]'s lerps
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
/// (Hardware gathers of one texel per lane were tried first: fewer instructions, but 35 % slower
/// on the Xeon this was measured on.)
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn trilinear_fixed_many<'a>(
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

/// Eight anisotropic footprints ([`super::footprint`]) and their probes' level
/// ([`Texture::anisotropic_masked`]): per lane the probe count, the major axis, each probe's box
/// (level-0 texels) and the level.
struct Footprints {
    n: [u32; 8],
    axis_x: [f32; 8],
    axis_y: [f32; 8],
    ext_x: [f32; 8],
    ext_y: [f32; 8],
    level: [u32; 8],
}

/// [`super::footprint`] on eight lanes, the same operations in the same order; false unless
/// every lane is an ellipse (finite `J·Jᵀ`, `σ_max > 0`) with coordinates in the masked range.
#[inline]
#[target_feature(enable = "avx2")]
fn footprints(chain: &MaskedChain<'_>, max_probes: u32, c: [__m256; 6], out: &mut Footprints) -> bool {
    let [u, v, dudx, dvdx, dudy, dvdy] = c;
    let zero = _mm256_setzero_ps();
    let one = _mm256_set1_ps(1.0);
    let abs = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff));
    let limit = _mm256_set1_ps(4_194_304.0);
    let inf = _mm256_set1_ps(f32::INFINITY);
    let lt = |a: __m256, b: __m256| _mm256_cmp_ps::<_CMP_LT_OQ>(a, b);
    let mut ok = _mm256_and_ps(lt(_mm256_and_ps(u, abs), limit), lt(_mm256_and_ps(v, abs), limit));
    let (w, h) = (_mm256_set1_ps(chain.size.x), _mm256_set1_ps(chain.size.y));
    let (a, b) = (_mm256_mul_ps(dudx, w), _mm256_mul_ps(dudy, w));
    let (cc, d) = (_mm256_mul_ps(dvdx, h), _mm256_mul_ps(dvdy, h));
    let mul = _mm256_mul_ps;
    let add = _mm256_add_ps;
    let sub = _mm256_sub_ps;
    let m00 = add(mul(a, a), mul(b, b));
    let m01 = add(mul(a, cc), mul(b, d));
    let m11 = add(mul(cc, cc), mul(d, d));
    // Finite: |m| < ∞ (false for NaN).
    for m in [m00, m01, m11] {
        ok = _mm256_and_ps(ok, lt(_mm256_and_ps(m, abs), inf));
    }
    let half_trace = mul(_mm256_set1_ps(0.5), add(m00, m11));
    let diff = sub(m00, m11);
    let disc = _mm256_sqrt_ps(add(mul(mul(_mm256_set1_ps(0.25), diff), diff), mul(m01, m01)));
    let big = add(half_trace, disc);
    let s_max = _mm256_sqrt_ps(big);
    ok = _mm256_and_ps(ok, _mm256_cmp_ps::<_CMP_GT_OQ>(s_max, zero));
    if _mm256_movemask_ps(ok) != 0xff {
        return false;
    }
    let s_min = _mm256_div_ps(_mm256_and_ps(sub(mul(a, d), mul(b, cc)), abs), s_max);
    let ratio = _mm256_div_ps(s_max, s_min);
    let maxp = _mm256_set1_ps(max_probes as f32);
    let r =
        _mm256_min_ps(_mm256_max_ps(sub(mul(ratio, _mm256_set1_ps(0.5)), _mm256_set1_ps(1e-3)), one), maxp);
    let t = _mm256_cvttps_epi32(r);
    let up = _mm256_castps_si256(lt(_mm256_cvtepi32_ps(t), r));
    let n = _mm256_sub_epi32(t, up);
    let finite = _mm256_castps_si256(lt(_mm256_and_ps(ratio, abs), inf));
    let n = _mm256_blendv_epi8(_mm256_set1_epi32(max_probes as i32), n, finite);
    // The major axis: the better conditioned row of (J·Jᵀ − σ²I), normalised as
    // `Vec2::try_normalize` does (times the reciprocal length), else x or y.
    let (e1x, e1y) = (m01, sub(big, m00));
    let (e2x, e2y) = (sub(big, m11), m01);
    let first =
        _mm256_cmp_ps::<_CMP_GE_OQ>(add(mul(e1x, e1x), mul(e1y, e1y)), add(mul(e2x, e2x), mul(e2y, e2y)));
    let ex = _mm256_blendv_ps(e2x, e1x, first);
    let ey = _mm256_blendv_ps(e2y, e1y, first);
    let rcp = _mm256_div_ps(one, _mm256_sqrt_ps(add(mul(ex, ex), mul(ey, ey))));
    let normal = _mm256_and_ps(lt(_mm256_and_ps(rcp, abs), inf), _mm256_cmp_ps::<_CMP_GT_OQ>(rcp, zero));
    let x_axis = _mm256_cmp_ps::<_CMP_GE_OQ>(m00, m11);
    let ex = _mm256_blendv_ps(_mm256_and_ps(x_axis, one), mul(ex, rcp), normal);
    let ey = _mm256_blendv_ps(_mm256_andnot_ps(x_axis, one), mul(ey, rcp), normal);
    let along = _mm256_div_ps(s_max, _mm256_cvtepi32_ps(n));
    let (xa, ys) = (mul(ex, along), mul(ey, s_min));
    let (ya, xs) = (mul(ey, along), mul(ex, s_min));
    let ext_x = _mm256_sqrt_ps(add(mul(xa, xa), mul(ys, ys)));
    let ext_y = _mm256_sqrt_ps(add(mul(ya, ya), mul(xs, xs)));
    // ⌈log2⌉ of the longer side (0 at or below 1), clamped to the last level, as `ceil_log2`.
    let longer = _mm256_max_ps(ext_x, ext_y);
    let bits = _mm256_castps_si256(longer);
    let e = _mm256_sub_epi32(_mm256_srli_epi32::<23>(bits), _mm256_set1_epi32(127));
    let frac = _mm256_and_si256(bits, _mm256_set1_epi32(0x007f_ffff));
    let exact = _mm256_cmpeq_epi32(frac, _mm256_setzero_si256());
    let k = _mm256_add_epi32(e, _mm256_andnot_si256(exact, _mm256_set1_epi32(1)));
    let above = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GT_OQ>(longer, one));
    let k = _mm256_min_epi32(_mm256_and_si256(k, above), _mm256_set1_epi32(chain.last as i32));
    // SAFETY: eight-lane stores into arrays of eight.
    unsafe {
        _mm256_storeu_si256(out.n.as_mut_ptr().cast(), n);
        _mm256_storeu_ps(out.axis_x.as_mut_ptr(), mul(ex, s_max));
        _mm256_storeu_ps(out.axis_y.as_mut_ptr(), mul(ey, s_max));
        _mm256_storeu_ps(out.ext_x.as_mut_ptr(), ext_x);
        _mm256_storeu_ps(out.ext_y.as_mut_ptr(), ext_y);
        _mm256_storeu_si256(out.level.as_mut_ptr().cast(), k);
    }
    true
}

/// [`Texture::anisotropic_many`] through `chain` (repeat on both axes, levels addressed by
/// masks; `max_probes` in `1..=16`): the footprints eight at a time, then each lookup's probes;
/// into `dst` (as long as `lookups`).
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn anisotropic_many<'a>(
    t: &'a Texture,
    chain: &mut MaskedChain<'a>,
    lookups: &Lookups,
    max_probes: u32,
    dst: &mut [[f32; 4]],
) {
    let n = lookups.len().min(dst.len());
    let cols = lookups.columns();
    let mut f = Footprints {
        n: [0; 8],
        axis_x: [0.0; 8],
        axis_y: [0.0; 8],
        ext_x: [0.0; 8],
        ext_y: [0.0; 8],
        level: [0; 8],
    };
    let full = n / 8 * 8;
    let mut i = 0;
    while i < full {
        // SAFETY: `i + 8 ≤ n`, the length of every column.
        let c = cols.map(|c| unsafe { _mm256_loadu_ps(c.as_ptr().add(i)) });
        let fast = footprints(chain, max_probes, c, &mut f) && {
            let highest = f.level.iter().copied().max().unwrap_or(0) as usize;
            highest < chain.count || chain.resolve(t, highest)
        };
        for (j, o) in dst[i..i + 8].iter_mut().enumerate() {
            let l = lookups.get(i + j);
            if fast {
                let (level, scale) = chain.levels[f.level[j] as usize & 15];
                let probe = ProbeBox::new(Vec2::new(f.ext_x[j], f.ext_y[j]) * scale, scale);
                if probe.small() {
                    let axis = Vec2::new(f.axis_x[j], f.axis_y[j]);
                    let n = f.n[j];
                    *o = probes_2x2_masked(level, &probe, l.uv, axis, n, 1.0 / n as f32).to_array();
                    continue;
                }
            }
            *o = t.anisotropic_masked(chain, l, max_probes);
        }
        i += 8;
    }
    for (j, o) in dst.iter_mut().enumerate().skip(full) {
        *o = t.anisotropic_masked(chain, lookups.get(j), max_probes);
    }
}
