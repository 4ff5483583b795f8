//! Filtered lookups: a [`Sampler`] (filter, wrap, anisotropy) applied at one texture coordinate.
//!
//! Takes `uv` in texture space (one repeat per unit, texel centres at `(i + ½)/w`, row 0 at
//! `v = 0`) and the screen-space derivatives `∂uv/∂x`, `∂uv/∂y` of one pixel; gives linear RGBA
//! with straight alpha. All arithmetic is `f32`. The filters, as in the peers' scene S1:
//!
//! * `nearest` — GL NEAREST on level 0 (MIN = MAG = NEAREST): texel `⌊u·w⌋, ⌊v·h⌋`, wrapped.
//! * `bilinear` — GL LINEAR on level 0 only: the four texels around `u·w − ½, v·h − ½`.
//! * `trilinear` — GL LINEAR_MIPMAP_LINEAR with MAG = LINEAR: `λ = log2 ρ` (as texture units
//!   take it: exponent plus mantissa fraction, [`texture_unit_log2`]),
//!   `ρ = max(|∂(uv·size)/∂x|, |∂(uv·size)/∂y|)` (lengths in level-0 texels, GL's eq. 8.7);
//!   `λ ≤ 0` is magnification (bilinear on level 0), otherwise `λ` is clamped to the last level
//!   and bilinear lookups in levels `⌊λ⌋` and `⌊λ⌋ + 1` are blended by `fract λ`. Maps whose
//!   values are all in `[0, 1]`, with `repeat` and power-of-two levels, are read from their
//!   15-bit copy with integer lerps (`super::fixed`; within 2·10⁻⁴ of the float filter, which
//!   [`Texture::trilinear`] is and which every other map keeps).
//! * `anisotropic` — a footprint filter that is exact where it can be. The pixel's footprint is
//!   the ellipse that the Jacobian `J = ∂(s,t)/∂(x,y)` (in level-0 texels) makes of the unit disc:
//!   its semi-axes are the singular values `σ_max ≥ σ_min` of `J` and its major axis is the first
//!   left singular vector. It takes `N = min(⌈σ_max/(2σ_min)⌉, anisotropy)` probes at the centres of
//!   `N` equal segments of the major axis (offsets `((k + ½)/N − ½)·σ_max`, the footprint's extent
//!   being one pixel) and averages them with equal (box) weights. Each probe is an **area probe**
//!   ([`area`], [`Texture::area_mip`]): the exact mean of the nearest-texel reconstruction over an
//!   axis-aligned box the size of its `σ_max/N × σ_min` segment (sides `√((e_x·l)² + (e_y·σ_min)²)`,
//!   its second moments), in the one mip level `⌈λ⌉` where the box's longer side is half a texel
//!   to one texel, so it overlaps at most 2 × 2 texels (level 0 when magnified). On S1 that
//!   scores 53.1 / 44.6 dB where blending `⌊λ⌋` and `⌊λ⌋ + 1` with boxes of one to two texels
//!   (3 × 3 texels each) scored 52.9 / 44.7 at 2.2 times the work. A box may be twice as long as
//!   it is wide, which is why half as many probes as GL's suffice: on S1, ⌈ratio/2⌉ probes score
//!   53.1 / 44.6 dB, ⌈ratio/3⌉ 52.2 / 39.0 and ⌈ratio/4⌉ 51.2 / 35.5, at 586, 522 and 491 M
//!   instructions a frame. Box weights and boxes, not GL's tents, because the truth is the box-filtered pixel
//!   (S1 scores against `∬ c dA / area`): under magnification an area probe *is* that integral,
//!   where bilinear's tent blurs every texel edge by a texel; and the probes tile the footprint
//!   rather than overlap. The ellipse, rather than GL's "longer of the two columns of `J`", keeps
//!   the axis and the ratio right for rotated and sheared footprints. On S1 this scores 53 / 45 dB
//!   (coarse / fine) where GL's scheme is modelled at 35.5 / 25.1 (BENCHMARKS.md).
//!
//! **Robustness:** a NaN coordinate samples at 0 (∞ too, except under `clamp`, where it is the
//! edge); a NaN derivative counts as 0 (so a footprint of only NaN is magnification, level 0) and
//! an infinite one selects the last level; `λ` is always clamped to `[0, levels − 1]`; every texel
//! index is wrapped into its level and fetched with a checked read, so nothing indexes out of
//! bounds and no lookup turns finite texels into NaN.

use glam::{Vec2, Vec4};

use super::fixed::Fixed;
use super::wrap::{reduce, wrap};
use super::{Level, Texture};
use crate::scene::{Filter, TextureRef, Wrap};

#[cfg(target_arch = "x86_64")]
mod avx2;

/// How a texture is read: the filter, what lies outside `0..1`, and the most probes along the
/// major axis of an anisotropic footprint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampler {
    /// Which filter ([`Filter`]).
    pub filter: Filter,
    /// What lies outside `u` 0 to 1 ([`Wrap`]), and outside `v` too unless `wrap_v` differs.
    pub wrap: Wrap,
    /// What lies outside `v` 0 to 1 (glTF's `wrapT`; the scene format has one `wrap` for both).
    pub wrap_v: Wrap,
    /// Most trilinear probes per lookup for [`Filter::Anisotropic`]; clamped to
    /// `1..=`[`Sampler::MAX_ANISOTROPY`] when used.
    pub anisotropy: u32,
}

impl Default for Sampler {
    fn default() -> Self {
        Sampler {
            filter: Filter::default(),
            wrap: Wrap::default(),
            wrap_v: Wrap::default(),
            anisotropy: Self::MAX_ANISOTROPY,
        }
    }
}

impl From<&TextureRef> for Sampler {
    fn from(t: &TextureRef) -> Self {
        Sampler { filter: t.filter, wrap: t.wrap, wrap_v: t.wrap, anisotropy: t.anisotropy }
    }
}

impl Sampler {
    /// The most probes an anisotropic lookup takes (GL's usual `MAX_TEXTURE_MAX_ANISOTROPY`).
    pub const MAX_ANISOTROPY: u32 = 16;

    /// A sampler with `filter` and `wrap` and the full anisotropy of 16.
    pub fn new(filter: Filter, wrap: Wrap) -> Self {
        Sampler { filter, wrap, wrap_v: wrap, ..Sampler::default() }
    }

    /// The wrap modes along `u` and `v`.
    #[inline]
    pub fn wraps(&self) -> Wraps {
        Wraps { u: self.wrap, v: self.wrap_v }
    }

    /// Whether this sampler reads mip levels (so the texture needs [`Texture::build_mips`]).
    pub fn needs_mips(&self) -> bool {
        matches!(self.filter, Filter::Trilinear | Filter::Anisotropic)
    }
}

/// Wrap modes per axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Wraps {
    /// Along `u` (texel columns).
    pub u: Wrap,
    /// Along `v` (texel rows).
    pub v: Wrap,
}

impl From<Wrap> for Wraps {
    fn from(w: Wrap) -> Self {
        Wraps { u: w, v: w }
    }
}

#[inline(always)]
fn lerp4(a: [f32; 4], b: [f32; 4], t: f32) -> [f32; 4] {
    // a + t·(b − a): exact at t = 0 and for equal inputs (a flat region stays exactly flat).
    let (a, b) = (Vec4::from_array(a), Vec4::from_array(b));
    (a + (b - a) * t).to_array()
}

/// `⌊x⌋` for the bounded coordinates the filters use (|x| < 2³¹, or NaN → 0), without the
/// library call that `f32::floor` is on baseline x86-64.
#[inline(always)]
fn floor(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x { t - 1.0 } else { t }
}

/// `log2 ρ` as texture units compute the level of detail: the exponent of `ρ` plus its
/// mantissa read as a linear fraction (`ρ = 2^e·m`, `m ∈ [1, 2)` gives `e + m − 1`). Exact at
/// powers of two, at most 0.086 below `log2` in between (GL allows approximating the level of
/// detail); it blends towards the sharper level, which suits box-filtered truth: on S1 it
/// scores 28.40 / 22.76 dB where the exact logarithm scores 28.16 / 22.62 (llvmpipe 28.29 /
/// 22.69). Non-positive or NaN `ρ` is −∞ (magnification), `∞` stays `∞`; subnormals are
/// magnification anyway and read as −∞ too.
#[inline(always)]
pub(crate) fn texture_unit_log2(rho: f32) -> f32 {
    if rho.is_nan() || rho < f32::MIN_POSITIVE {
        return f32::NEG_INFINITY;
    }
    if rho == f32::INFINITY {
        return rho;
    }
    let bits = rho.to_bits();
    let e = ((bits >> 23) & 0xff) as i32 - 127;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    e as f32 + (m - 1.0)
}

/// `⌈log2 x⌉` for `x > 1` from the bits (exact: the exponent, plus one unless the mantissa is
/// 1); 0 for `x ≤ 1` or NaN (magnification), a large value for `∞` (the caller clamps it).
#[inline(always)]
fn ceil_log2(x: f32) -> usize {
    if x.is_nan() || x <= 1.0 {
        return 0;
    }
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xff) as usize - 127;
    e + usize::from(bits & 0x007f_ffff != 0)
}

#[inline(always)]
fn fetch(level: &Level, x: i64, y: i64, mode: Wraps) -> [f32; 4] {
    let (x, y) = (wrap(x, level.width, mode.u), wrap(y, level.height, mode.v));
    let i = y as usize * level.width as usize + x as usize;
    level.texels.get(i).copied().unwrap_or([0.0; 4])
}

/// GL NEAREST in one level.
#[inline(always)]
pub fn nearest(level: &Level, u: f32, v: f32, mode: impl Into<Wraps>) -> [f32; 4] {
    let mode = mode.into();
    if mode.u == Wrap::Repeat
        && mode.v == Wrap::Repeat
        && level.width.is_power_of_two()
        && level.height.is_power_of_two()
        && u.abs() < 4_194_304.0
        && v.abs() < 4_194_304.0
    {
        // As in `bilinear_repeat_pow2`: reduced into [0, 1], floored, wrapped by a mask.
        let (w, h) = (level.width, level.height);
        let ix = int_small(floor_small((u - floor_small(u)) * w as f32)) & (w as i32 - 1);
        let iy = int_small(floor_small((v - floor_small(v)) * h as f32)) & (h as i32 - 1);
        return level.texels.get(iy as usize * w as usize + ix as usize).copied().unwrap_or([0.0; 4]);
    }
    let x = floor(reduce(u, mode.u) * level.width as f32) as i64;
    let y = floor(reduce(v, mode.v) * level.height as f32) as i64;
    fetch(level, x, y, mode)
}

/// GL LINEAR in one level.
#[inline(always)]
pub fn bilinear(level: &Level, u: f32, v: f32, mode: impl Into<Wraps>) -> [f32; 4] {
    let mode = mode.into();
    if mode.u == Wrap::Repeat
        && mode.v == Wrap::Repeat
        && level.width.is_power_of_two()
        && level.height.is_power_of_two()
        && let Some(c) = bilinear_repeat_pow2(level, u, v)
    {
        return c;
    }
    bilinear_any(level, u, v, mode)
}

/// [`bilinear`] for any wrap modes and level sizes.
#[inline]
fn bilinear_any(level: &Level, u: f32, v: f32, mode: Wraps) -> [f32; 4] {
    let x = reduce(u, mode.u) * level.width as f32 - 0.5;
    let y = reduce(v, mode.v) * level.height as f32 - 0.5;
    let (fx, fy) = (floor(x), floor(y));
    let (ax, ay) = (x - fx, y - fy);
    let (x0, y0) = (fx as i64, fy as i64);
    let top = lerp4(fetch(level, x0, y0, mode), fetch(level, x0 + 1, y0, mode), ax);
    let bottom = lerp4(fetch(level, x0, y0 + 1, mode), fetch(level, x0 + 1, y0 + 1, mode), ax);
    lerp4(top, bottom, ay)
}

/// `1.5·2²³`: added to and subtracted from an `f32` of magnitude under 2²², it rounds to an
/// integer; its bit pattern then holds that integer in the low bits.
const MAGIC: f32 = 12_582_912.0;

/// `⌊x⌋` for `|x| < 2²²` in four float instructions (no integer conversion).
#[inline(always)]
pub(super) fn floor_small(x: f32) -> f32 {
    let r = (x + MAGIC) - MAGIC;
    if r > x { r - 1.0 } else { r }
}

/// The integer value of a whole `f32` `k` with `|k| ≤ 2²²`, from the bits of `k + MAGIC`.
#[inline(always)]
pub(super) fn int_small(k: f32) -> i32 {
    (k + MAGIC).to_bits() as i32 - MAGIC.to_bits() as i32
}

/// [`bilinear`] for the common case of `repeat` on both axes of a level whose sides are powers
/// of two (and coordinates under 2²² in magnitude, else the general path): see
/// [`MaskedLevel::bilinear`].
#[inline(always)]
fn bilinear_repeat_pow2(level: &Level, u: f32, v: f32) -> Option<[f32; 4]> {
    if !(u.abs() < 4_194_304.0 && v.abs() < 4_194_304.0) {
        return None;
    }
    Some(MaskedLevel::new(level)?.bilinear(u, v).to_array())
}

/// A level addressed by masks: power-of-two sides read with `repeat` on both axes, holding
/// exactly `w·h` texels (checked once, when made), so a lookup needs no wrap, range or bounds
/// test of its own.
#[derive(Clone, Copy)]
struct MaskedLevel<'a> {
    texels: &'a [[f32; 4]],
    w: u32,
    h: u32,
    /// `w` and `h` as floats.
    size: Vec2,
    /// `w − 1` and `h − 1`.
    mask: [i32; 2],
    /// `log2 w`: a row's first texel is `row << shift`.
    shift: u32,
}

impl<'a> MaskedLevel<'a> {
    /// `None` unless both sides are powers of two and the level is consistent.
    #[inline(always)]
    fn new(level: &'a Level) -> Option<Self> {
        let (w, h) = (level.width, level.height);
        (w.is_power_of_two() && h.is_power_of_two() && level.texels.len() == w as usize * h as usize).then(
            || MaskedLevel {
                texels: &level.texels,
                w,
                h,
                size: Vec2::new(w as f32, h as f32),
                mask: [w as i32 - 1, h as i32 - 1],
                shift: w.trailing_zeros(),
            },
        )
    }

    /// GL LINEAR at `(u, v)`, `|u|, |v| < 2²²` (the caller checks): the coordinate reduced into
    /// `[0, 1]`, so the four texels are `x₀ ∈ [−1, w − 1]` and `x₀ + 1`, wrapped by a mask, with no
    /// range tests, no division and no saturating conversion.
    #[inline(always)]
    fn bilinear(&self, u: f32, v: f32) -> Vec4 {
        let x = (u - floor_small(u)) * self.size.x - 0.5;
        let y = (v - floor_small(v)) * self.size.y - 0.5;
        let (fx, fy) = (floor_small(x), floor_small(y));
        let (ax, ay) = (x - fx, y - fy);
        let (ix, iy) = (int_small(fx), int_small(fy));
        let [mx, my] = self.mask;
        let (c0, c1) = ((ix & mx) as u32, ((ix + 1) & mx) as u32);
        let (r0, r1) = (((iy & my) as u32) << self.shift, (((iy + 1) & my) as u32) << self.shift);
        let t = self.texels;
        // SAFETY: every index is `row + col` with `col ≤ w − 1` and `row ≤ (h − 1)·w` (masks),
        // so below `w·h`, which `new` checked is `t.len()`.
        let at = |i: u32| Vec4::from_array(unsafe { *t.get_unchecked(i as usize) });
        let (a, b) = (at(r0 + c0), at(r0 + c1));
        let top = a + (b - a) * ax;
        let (c, d) = (at(r1 + c0), at(r1 + c1));
        let bottom = c + (d - c) * ax;
        top + (bottom - top) * ay
    }
}

/// [`MaskedLevel::bilinear`] at `(u, v)` in two levels at once (the two of a trilinear lookup;
/// the same level twice for one): the same arithmetic, so the same values.
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn bilinear_pair(a: &MaskedLevel<'_>, b: &MaskedLevel<'_>, u: f32, v: f32) -> (Vec4, Vec4) {
    (a.bilinear(u, v), b.bilinear(u, v))
}

/// [`MaskedLevel::bilinear`] at `(u, v)` in two levels at once (the two of a trilinear lookup;
/// the same level twice for one), with SSE2 (part of x86-64): both levels' `x` and `y` in one
/// register through the floors, fractions, masks and row offsets, then the eight fetches and
/// the three lerps per level as [`MaskedLevel::bilinear`] does them, so the same values.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn bilinear_pair(a: &MaskedLevel<'_>, b: &MaskedLevel<'_>, u: f32, v: f32) -> (Vec4, Vec4) {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 is part of the x86-64 baseline, so every target of this `cfg` has it; the
    // texel reads are in bounds as said where they are made.
    unsafe {
        // ⌊x⌋ per lane for |x| < 2²², as `floor_small`.
        let floor = |x: __m128| {
            let m = _mm_set1_ps(MAGIC);
            let r = _mm_sub_ps(_mm_add_ps(x, m), m);
            _mm_sub_ps(r, _mm_and_ps(_mm_cmpgt_ps(r, x), _mm_set1_ps(1.0)))
        };
        let uv = _mm_setr_ps(u, v, u, v);
        let size = _mm_setr_ps(a.size.x, a.size.y, b.size.x, b.size.y);
        let xy = _mm_sub_ps(_mm_mul_ps(_mm_sub_ps(uv, floor(uv)), size), _mm_set1_ps(0.5));
        let fl = floor(xy);
        let frac = std::mem::transmute::<__m128, [f32; 4]>(_mm_sub_ps(xy, fl));
        // Whole values in [−1, 2²²): the conversion is exact.
        let i = _mm_cvttps_epi32(fl);
        let mask = _mm_setr_epi32(a.mask[0], a.mask[1], b.mask[0], b.mask[1]);
        let lo = _mm_and_si128(i, mask);
        let hi = _mm_and_si128(_mm_add_epi32(i, _mm_set1_epi32(1)), mask);
        // Per level [x₀, x₁, y₀, y₁]; then [y₀·w + x₀, y₀·w + x₁, y₁·w + x₀, y₁·w + x₁].
        let index = |p: __m128i, shift: u32| {
            let cols = _mm_shuffle_epi32::<0b01_00_01_00>(p);
            let rows = _mm_shuffle_epi32::<0b11_11_10_10>(p);
            let rows = _mm_sll_epi32(rows, _mm_cvtsi32_si128(shift as i32));
            std::mem::transmute::<__m128i, [u32; 4]>(_mm_add_epi32(rows, cols))
        };
        let ia = index(_mm_unpacklo_epi32(lo, hi), a.shift);
        let ib = index(_mm_unpackhi_epi32(lo, hi), b.shift);
        let blend = |t: &[[f32; 4]], i: [u32; 4], ax: f32, ay: f32| {
            // Every index is `row·w + col` with `col ≤ w − 1` and `row ≤ h − 1` (masks), so below
            // `w·h`, which `MaskedLevel::new` checked is `t.len()`.
            let at = |k: usize| Vec4::from_array(*t.get_unchecked(i[k] as usize));
            let (p, q) = (at(0), at(1));
            let top = p + (q - p) * ax;
            let (r, s) = (at(2), at(3));
            let bottom = r + (s - r) * ax;
            top + (bottom - top) * ay
        };
        (blend(a.texels, ia, frac[0], frac[1]), blend(b.texels, ib, frac[2], frac[3]))
    }
}

/// Every level of a texture as [`MaskedLevel`]s, resolved once for a batch of lookups: level 0
/// at first, the rest (building an on-demand chain) when a lookup first needs them.
struct MaskedChain<'a> {
    /// Levels `0..count`, each with its size over level 0's per axis (the rest unused).
    levels: [(MaskedLevel<'a>, Vec2); MaskedChain::MAX_LEVELS],
    /// Levels resolved so far.
    count: usize,
    /// Level 0's size.
    size: Vec2,
    /// The last level lookups may use ([`Texture::level_count`] − 1).
    last: usize,
}

impl<'a> MaskedChain<'a> {
    /// Most levels a chain holds: a side of 2¹⁵ (a texture with more levels takes the general
    /// path; decoded maps are at most [`crate::Limits::max_map_side`] = 8192).
    const MAX_LEVELS: usize = 16;

    /// Level 0 resolved, `None` if it cannot be addressed by masks.
    #[inline]
    fn new(t: &'a Texture) -> Option<Self> {
        let base = MaskedLevel::new(t.levels.first()?)?;
        let last = t.level_count().saturating_sub(1);
        if last >= Self::MAX_LEVELS {
            return None;
        }
        let levels = [(base, Vec2::ONE); Self::MAX_LEVELS];
        Some(MaskedChain { levels, count: 1, size: base.size, last })
    }

    /// Resolves the levels up to `k` (at most `last`); false if one is missing or cannot be
    /// addressed by masks.
    #[cold]
    fn resolve(&mut self, t: &'a Texture, k: usize) -> bool {
        while self.count <= k.min(self.last) {
            let Some(l) = t.level(self.count).and_then(MaskedLevel::new) else { return false };
            self.levels[self.count] = (l, l.size / self.size);
            self.count += 1;
        }
        k < self.count
    }

    /// [`Texture::lambda`], with the constants resolved.
    #[inline(always)]
    fn lambda(&self, duv_dx: Vec2, duv_dy: Vec2) -> f32 {
        lambda_of(self.size, self.last, duv_dx, duv_dy)
    }
}

/// [`Texture::lambda`] for a level 0 of `size` and `last` the last level.
#[inline(always)]
fn lambda_of(size: Vec2, last: usize, duv_dx: Vec2, duv_dy: Vec2) -> f32 {
    let (x, y) = ((duv_dx * size).length_squared(), (duv_dy * size).length_squared());
    let lambda = texture_unit_log2(x.max(y).max(0.0).sqrt());
    if lambda > 0.0 { lambda.min(last as f32) } else { 0.0 }
}

/// A texture's 15-bit copy ([`super::fixed`]) for a batch of trilinear lookups with `repeat`:
/// the copy holding the levels resolved so far (level 0 at first, the whole chain once a
/// lookup is minified), with the constants of the level of detail.
struct FixedChain<'a> {
    fixed: &'a Fixed,
    /// Level 0's size.
    size: Vec2,
    /// The last level lookups may use ([`Texture::level_count`] − 1).
    last: usize,
}

impl<'a> FixedChain<'a> {
    /// `None` unless `t` has a 15-bit copy.
    #[inline]
    fn new(t: &'a Texture) -> Option<Self> {
        let fixed = t.fixed(0)?;
        let l0 = fixed.levels[0];
        let last = t.level_count().saturating_sub(1);
        (last < super::fixed::MAX_LEVELS).then(|| FixedChain {
            fixed,
            size: Vec2::new(l0.w as f32, l0.h as f32),
            last,
        })
    }

    /// Makes the copy hold level `k` (at most `last`); false if it cannot.
    #[inline]
    fn resolve(&mut self, t: &'a Texture, k: usize) -> bool {
        if k < self.fixed.levels.len() {
            return true;
        }
        match t.fixed(k.min(self.last)) {
            Some(f) => {
                self.fixed = f;
                k < f.levels.len()
            }
            None => false,
        }
    }
}

/// The texels a box of width `e` (texels, clamped to at most 2) centred at `c` overlaps, as the
/// first texel and the fraction of the box over it and the next two (`e → 0` is nearest
/// sampling: all the weight on the texel under `c`).
#[inline(always)]
fn overlap(c: f32, e: f32) -> (i64, [f32; 3]) {
    let e = e.clamp(0.0, 2.0);
    let ci = floor(c);
    if e <= 1e-6 {
        return (ci as i64, [1.0, 0.0, 0.0]);
    }
    // In a frame local to the texel under `c`, so that a narrow box keeps its precision however
    // large `c` is: the box starts at `lo` in [0, 1) of texel `base`.
    let (mut lo, mut base) = (c - ci - 0.5 * e, ci);
    if lo < 0.0 {
        lo += 1.0;
        base -= 1.0;
    }
    let hi = lo + e;
    let w = [1f32.min(hi) - lo, (2f32.min(hi) - 1.0).max(0.0), (hi - 2.0).max(0.0)];
    // Normalised by their sum, so the weights add up to 1 to rounding whatever `e`'s rounding.
    let r = 1.0 / (w[0] + w[1] + w[2]);
    (base as i64, [w[0] * r, w[1] * r, w[2] * r])
}

/// The exact mean of one level's nearest-texel reconstruction over an axis-aligned box of
/// `ext` texels (each side clamped to at most two texels, so it overlaps at most 3×3 texels)
/// centred at `(u, v)`. Unlike bilinear's tent this is right under magnification: a pixel that
/// lies inside one texel gets that texel exactly, and one across an edge gets the two texels in
/// proportion to its area on each.
#[inline]
pub fn area(level: &Level, u: f32, v: f32, ext: Vec2, mode: impl Into<Wraps>) -> [f32; 4] {
    let mode = mode.into();
    let x = reduce(u, mode.u) * level.width as f32;
    let y = reduce(v, mode.v) * level.height as f32;
    let (x0, wx) = overlap(x, ext.x);
    let (y0, wy) = overlap(y, ext.y);
    // The three columns and rows wrapped once each, not once per texel.
    let w = level.width as usize;
    // (Written out: `array::map` costs a closure call and a drain per element here.)
    let col = |i: i64| wrap(x0 + i, level.width, mode.u) as usize;
    let row = |j: i64| wrap(y0 + j, level.height, mode.v) as usize * w;
    let cols = [col(0), col(1), col(2)];
    let rows = [row(0), row(1), row(2)];
    let t = &level.texels;
    let mut acc = Vec4::ZERO;
    for (&r, &wj) in rows.iter().zip(&wy) {
        if wj == 0.0 {
            continue;
        }
        let mut row = Vec4::ZERO;
        for (&c, &wi) in cols.iter().zip(&wx) {
            if wi != 0.0 {
                row += wi * Vec4::from_array(t.get(r + c).copied().unwrap_or([0.0; 4]));
            }
        }
        acc += wj * row;
    }
    acc.to_array()
}

/// The box of one footprint's area probes in the level they read: its sides in the level's
/// texels, the level's size over level 0's, and the normalisation of the fast path's weights.
#[derive(Clone, Copy)]
struct ProbeBox {
    ext: Vec2,
    /// This level's size over level 0's, per axis.
    scale: Vec2,
    /// `e_x·e_y` (a side of 0 counting as 1, as in [`overlap`]): the fast path's weights are
    /// the box's lengths over each texel, normalised by this once.
    area: f32,
}

impl ProbeBox {
    #[inline(always)]
    fn new(ext: Vec2, scale: Vec2) -> Self {
        let side = |e: f32| if e <= 1e-6 { 1.0 } else { e };
        ProbeBox { ext, scale, area: side(ext.x) * side(ext.y) }
    }

    /// Both sides at most one texel, so the box overlaps at most 2 × 2 texels.
    #[inline(always)]
    fn small(&self) -> bool {
        self.ext.x <= 1.0 && self.ext.y <= 1.0
    }
}

/// The level one footprint's area probes read ([`Texture::area_mip`]), chosen once per
/// lookup, with their box; `masked` when the level is addressed by masks.
#[derive(Clone, Copy)]
struct AreaLevel<'a> {
    level: &'a Level,
    masked: Option<MaskedLevel<'a>>,
    probe: ProbeBox,
}

impl AreaLevel<'_> {
    #[inline(always)]
    fn at(&self, uv: Vec2, mode: Wraps) -> Vec4 {
        // One probe of the stepped path, at the centre.
        if let Some(level) = self.masked
            && self.probe.small()
            && uv.x.abs() < 4_194_304.0
            && uv.y.abs() < 4_194_304.0
        {
            return probes_2x2_masked(level, &self.probe, uv, Vec2::ZERO, 1, 1.0);
        }
        Vec4::from_array(area(self.level, uv.x, uv.y, self.probe.ext, mode))
    }
}

/// [`overlap`] for a box at most one texel wide (`0 ≤ e ≤ 1`, `|c| < 2²²`), without the
/// normalisation and without branches on the position: the first of the two texels it
/// overlaps, and its lengths over them (`[1, 0]` for a point).
#[inline(always)]
fn overlap_lengths(c: f32, e: f32) -> (i32, [f32; 2]) {
    let ci = floor_small(c);
    if e <= 1e-6 {
        return (int_small(ci), [1.0, 0.0]);
    }
    let d = c - ci - 0.5 * e;
    let back = if d < 0.0 { 1.0 } else { 0.0 };
    let first = (1.0 - (d + back)).min(e);
    // The second as what is left of `e`: the two sum to `e` to an ulp of `e`.
    (int_small(ci - back), [first, e - first])
}

/// The `n` probes of [`Texture::anisotropic`] along `axis0` (level-0 texels, one pixel across;
/// `step` is `1/n`) around `uv`, averaged, for a level addressed by masks whose boxes `b` fit in
/// 2 × 2 texels: the centre is reduced and scaled to texels once and the probes stepped from it
/// (the masks wrap them), so a probe costs its four texels and their weights. The caller checks
/// `|uv| < 2²²` per axis.
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
#[inline(always)]
fn probes_2x2_masked_scalar(
    level: MaskedLevel<'_>,
    b: &ProbeBox,
    uv: Vec2,
    axis0: Vec2,
    n: u32,
    step: f32,
) -> Vec4 {
    let (w, h) = (level.w, level.h);
    let wu = w as usize;
    let t = level.texels;
    let (wf, hf) = (w as f32, h as f32);
    let (xc, yc) = ((uv.x - floor_small(uv.x)) * wf, (uv.y - floor_small(uv.y)) * hf);
    // The axis in this level's texels: at most `n` of them, as each probe's box fits in one.
    let (sx, sy) = (axis0.x * b.scale.x, axis0.y * b.scale.y);
    let (mx, my) = (w as i32 - 1, h as i32 - 1);
    // SAFETY: every index is `row + col` with `col ≤ w − 1`, `row ≤ (h − 1)·w`, so below
    // `w·h`, which `MaskedLevel::new` checked is `t.len()`.
    let at = |i: usize| Vec4::from_array(unsafe { *t.get_unchecked(i) });
    let mut acc = Vec4::ZERO;
    for k in 0..n {
        let o = (k as f32 + 0.5) * step - 0.5;
        let (x, y) = (xc + o * sx, yc + o * sy);
        let (x0, wx) = overlap_lengths(x, b.ext.x);
        let (y0, wy) = overlap_lengths(y, b.ext.y);
        let (c0, c1) = ((x0 & mx) as usize, ((x0 + 1) & mx) as usize);
        let (r0, r1) = ((y0 & my) as usize * wu, ((y0 + 1) & my) as usize * wu);
        let top = wx[0] * at(r0 + c0) + wx[1] * at(r0 + c1);
        let bottom = wx[0] * at(r1 + c0) + wx[1] * at(r1 + c1);
        acc += wy[0] * top + wy[1] * bottom;
    }
    acc * (step / b.area)
}

/// [`probes_2x2_masked_scalar`] everywhere but on x86-64.
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn probes_2x2_masked(level: MaskedLevel<'_>, b: &ProbeBox, uv: Vec2, axis0: Vec2, n: u32, step: f32) -> Vec4 {
    probes_2x2_masked_scalar(level, b, uv, axis0, n, step)
}

/// [`probes_2x2_masked_scalar`] with SSE2 (part of x86-64): a probe's `x` and `y` in one
/// register through [`overlap_lengths`]' arithmetic (the same operations, so the same values).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn probes_2x2_masked(level: MaskedLevel<'_>, b: &ProbeBox, uv: Vec2, axis0: Vec2, n: u32, step: f32) -> Vec4 {
    use std::arch::x86_64::*;
    let t = level.texels;
    let (xc, yc) = ((uv.x - floor_small(uv.x)) * level.size.x, (uv.y - floor_small(uv.y)) * level.size.y);
    let (sx, sy) = (axis0.x * b.scale.x, axis0.y * b.scale.y);
    // SAFETY: SSE2 is part of the x86-64 baseline, so every target of this `cfg` has it. Every
    // texel index is `row·w + col` with `col ≤ w − 1`, `row ≤ h − 1` (masks), so below `w·h`,
    // which `MaskedLevel::new` checked is `t.len()`.
    unsafe {
        let at = |i: usize| Vec4::from_array(*t.get_unchecked(i));
        let (zero, one) = (_mm_setzero_ps(), _mm_set1_ps(1.0));
        let c = _mm_setr_ps(xc, yc, 0.0, 0.0);
        let s = _mm_setr_ps(sx, sy, 0.0, 0.0);
        let e = _mm_setr_ps(b.ext.x, b.ext.y, 0.0, 0.0);
        let half_e = _mm_mul_ps(_mm_set1_ps(0.5), e);
        // A side of (almost) 0 is a point: all its weight on the texel under it.
        let point = _mm_cmple_ps(e, _mm_set1_ps(1e-6));
        let mask = _mm_setr_epi32(level.mask[0], level.mask[1], 0, 0);
        let magic = _mm_set1_ps(MAGIC);
        let mut acc = Vec4::ZERO;
        for k in 0..n {
            let o = (k as f32 + 0.5) * step - 0.5;
            let p = _mm_add_ps(c, _mm_mul_ps(_mm_set1_ps(o), s));
            let r = _mm_sub_ps(_mm_add_ps(p, magic), magic);
            let ci = _mm_sub_ps(r, _mm_and_ps(_mm_cmpgt_ps(r, p), one));
            let d = _mm_sub_ps(_mm_sub_ps(p, ci), half_e);
            let back = _mm_andnot_ps(point, _mm_and_ps(_mm_cmplt_ps(d, zero), one));
            let first = _mm_min_ps(_mm_sub_ps(one, _mm_add_ps(d, back)), e);
            let second = _mm_andnot_ps(point, _mm_sub_ps(e, first));
            let first = _mm_or_ps(_mm_and_ps(point, one), _mm_andnot_ps(point, first));
            // Whole values under 2²² in magnitude: the conversion is exact.
            let i = _mm_cvttps_epi32(_mm_sub_ps(ci, back));
            let lo = std::mem::transmute::<__m128i, [i32; 4]>(_mm_and_si128(i, mask));
            let hi = std::mem::transmute::<__m128i, [i32; 4]>(_mm_and_si128(
                _mm_add_epi32(i, _mm_set1_epi32(1)),
                mask,
            ));
            let (w0, w1) = (
                std::mem::transmute::<__m128, [f32; 4]>(first),
                std::mem::transmute::<__m128, [f32; 4]>(second),
            );
            let (c0, c1) = (lo[0] as usize, hi[0] as usize);
            let (r0, r1) = ((lo[1] as usize) << level.shift, (hi[1] as usize) << level.shift);
            let top = w0[0] * at(r0 + c0) + w1[0] * at(r0 + c1);
            let bottom = w0[0] * at(r1 + c0) + w1[0] * at(r1 + c1);
            acc += w0[1] * top + w1[1] * bottom;
        }
        acc * (step / b.area)
    }
}

/// An anisotropic footprint ([`footprint`]): how many probes, along which axis, with which
/// box each, all in level-0 texels.
#[derive(Clone, Copy)]
struct Footprint {
    /// Probes along the major axis.
    n: u32,
    /// The whole major axis (`σ_max` times its direction), one pixel across.
    axis: Vec2,
    /// Each probe's box: `√((e_x·l)² + (e_y·σ_min)²)` by `√((e_y·l)² + (e_x·σ_min)²)`.
    ext: Vec2,
}

/// What a pixel's derivatives make of its footprint.
enum Shape {
    /// The ellipse, as probes.
    Ellipse(Footprint),
    /// A derivative is not finite: the caller falls back to trilinear.
    NonFinite,
    /// No extent at all (zero or NaN): the nearest texel.
    Empty,
}

/// The footprint of [`Texture::anisotropic`] (see the module documentation) from the pixel's
/// derivatives `duv_dx`, `duv_dy` scaled to level-0 texels by `size`, with at most `max_probes`
/// probes (`1..=16`).
#[inline(always)]
fn footprint(duv_dx: Vec2, duv_dy: Vec2, size: Vec2, max_probes: u32) -> Shape {
    let (w, h) = (size.x, size.y);
    // J = [[a, b], [c, d]]: rows s and t (texels), columns x and y (pixels).
    let (a, b, c, d) = (duv_dx.x * w, duv_dy.x * w, duv_dx.y * h, duv_dy.y * h);
    // J·Jᵀ, whose eigenvalues are σ².
    let (m00, m01, m11) = (a * a + b * b, a * c + b * d, c * c + d * d);
    if !(m00.is_finite() && m01.is_finite() && m11.is_finite()) {
        return Shape::NonFinite;
    }
    let half_trace = 0.5 * (m00 + m11);
    let disc = (0.25 * (m00 - m11) * (m00 - m11) + m01 * m01).sqrt();
    let big = half_trace + disc;
    let s_max = big.sqrt();
    if s_max.is_nan() || s_max <= 0.0 {
        return Shape::Empty;
    }
    // σ_min = |det J| / σ_max, which does not cancel as `half_trace − disc` would.
    let s_min = (a * d - b * c).abs() / s_max;
    let ratio = s_max / s_min;
    // One probe per two units of ratio (each probe's box may be 2:1). A ratio at most 0.001
    // above an even integer takes that many halves, so rounding never adds a probe.
    let n = if ratio.is_finite() {
        // ⌈·⌉ of a value in [1, 16] by truncation (no library call on baseline x86-64).
        let r = (ratio * 0.5 - 1e-3).clamp(1.0, max_probes as f32);
        let t = r as u32;
        if (t as f32) < r { t + 1 } else { t }
    } else {
        max_probes
    };
    // The major axis: an eigenvector of J·Jᵀ for σ_max², from whichever row of
    // (J·Jᵀ − σ²I) is better conditioned.
    let (e1, e2) = (Vec2::new(m01, big - m00), Vec2::new(big - m11, m01));
    let e = if e1.length_squared() >= e2.length_squared() { e1 } else { e2 };
    let e = e.try_normalize().unwrap_or(if m00 >= m11 { Vec2::X } else { Vec2::Y });
    // Each probe covers a 1/n-th of the major axis and all of the minor one: the box around
    // that rectangle, in level-0 texels.
    let along = s_max / n as f32;
    let ext = Vec2::new(
        ((e.x * along) * (e.x * along) + (e.y * s_min) * (e.y * s_min)).sqrt(),
        ((e.y * along) * (e.y * along) + (e.x * s_min) * (e.x * s_min)).sqrt(),
    );
    Shape::Ellipse(Footprint { n, axis: e * s_max, ext })
}

/// One lookup of [`Texture::sample_many`]: where, and the footprint of the sample (the
/// derivatives of `uv` along one sample step in x and in y).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Lookup {
    /// Texture coordinates.
    pub uv: Vec2,
    /// `∂uv/∂x` times the sample spacing.
    pub dx: Vec2,
    /// `∂uv/∂y` times the sample spacing.
    pub dy: Vec2,
}

/// Many lookups by component (a structure of arrays), so a vector unit reads eight of each
/// at once. Every component holds [`Lookups::len`] values.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Lookups {
    u: Vec<f32>,
    v: Vec<f32>,
    dudx: Vec<f32>,
    dvdx: Vec<f32>,
    dudy: Vec<f32>,
    dvdy: Vec<f32>,
}

impl Lookups {
    /// How many lookups.
    #[inline]
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// Whether there are none.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }

    /// Appends one lookup.
    pub fn push(&mut self, l: Lookup) {
        self.u.push(l.uv.x);
        self.v.push(l.uv.y);
        self.dudx.push(l.dx.x);
        self.dvdx.push(l.dx.y);
        self.dudy.push(l.dy.x);
        self.dvdy.push(l.dy.y);
    }

    /// Lookup `i`.
    ///
    /// # Panics
    /// If `i ≥ len`.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Lookup {
        Lookup {
            uv: Vec2::new(self.u[i], self.v[i]),
            dx: Vec2::new(self.dudx[i], self.dvdx[i]),
            dy: Vec2::new(self.dudy[i], self.dvdy[i]),
        }
    }

    /// The lookups in order.
    pub fn iter(&self) -> impl Iterator<Item = Lookup> + '_ {
        (0..self.len()).map(|i| self.get(i))
    }

    /// Exactly `n` lookups (new ones zero), as the components `[u, v, ∂u/∂x, ∂v/∂x, ∂u/∂y, ∂v/∂y]`
    /// to write.
    pub fn resize(&mut self, n: usize) -> [&mut [f32]; 6] {
        let Lookups { u, v, dudx, dvdx, dudy, dvdy } = self;
        let mut columns = [u, v, dudx, dvdx, dudy, dvdy];
        // The columns are always equally long: one test for the usual case, a run as long as
        // the last.
        if columns[0].len() != n {
            for c in columns.iter_mut() {
                c.resize(n, 0.0);
            }
        }
        columns.map(Vec::as_mut_slice)
    }

    /// The components `[u, v, ∂u/∂x, ∂v/∂x, ∂u/∂y, ∂v/∂y]`, each [`Lookups::len`] long.
    #[inline]
    pub fn columns(&self) -> [&[f32]; 6] {
        [&self.u, &self.v, &self.dudx, &self.dvdx, &self.dudy, &self.dvdy]
    }
}

impl FromIterator<Lookup> for Lookups {
    fn from_iter<I: IntoIterator<Item = Lookup>>(iter: I) -> Self {
        let mut out = Lookups::default();
        for l in iter {
            out.push(l);
        }
        out
    }
}

impl Texture {
    /// An [`area`] lookup of a box `ext0` level-0 texels wide, in the mip level(s) where it is
    /// about one texel: level 0 when it fits in a texel there, else levels `⌊λ⌋` and `⌊λ⌋ + 1`
    /// (`λ = log2` of the longer side) blended by the fraction, the box scaled to each.
    pub fn area_mip(&self, uv: Vec2, ext0: Vec2, mode: impl Into<Wraps>) -> [f32; 4] {
        let mode = mode.into();
        match self.area_plan(ext0, mode, true) {
            Some(plan) => plan.at(uv, mode).to_array(),
            None => [0.0; 4],
        }
    }

    /// The level and box of [`Texture::area_mip`] for a box `ext0` level-0 texels wide: the same
    /// for every probe of one footprint, so chosen once per lookup. `None` without levels.
    #[inline(always)]
    fn area_plan(&self, ext0: Vec2, mode: Wraps, fast: bool) -> Option<AreaLevel<'_>> {
        let base = self.levels.first()?;
        // ⌈λ⌉, λ = log2 of the longer side clamped to the levels: the level where that side is
        // half a texel to one texel.
        let last = self.level_count().saturating_sub(1);
        let level = self.level(ceil_log2(ext0.x.max(ext0.y)).min(last))?;
        let scale =
            Vec2::new(level.width as f32 / base.width as f32, level.height as f32 / base.height as f32);
        let repeat = mode.u == Wrap::Repeat && mode.v == Wrap::Repeat;
        let masked = if fast && repeat { MaskedLevel::new(level) } else { None };
        Some(AreaLevel { level, masked, probe: ProbeBox::new(ext0 * scale, scale) })
    }

    /// GL's scale factor `ρ`: the longer of the two pixel derivatives, in level-0 texels. NaN
    /// components are ignored (0 if both are NaN); may be infinite.
    pub fn rho(&self, duv_dx: Vec2, duv_dy: Vec2) -> f32 {
        let Some(base) = self.levels.first() else { return 0.0 };
        let size = Vec2::new(base.width as f32, base.height as f32);
        let (x, y) = ((duv_dx * size).length(), (duv_dy * size).length());
        // f32::max returns the other operand for NaN; NaN.max(0) is 0.
        x.max(y).max(0.0)
    }

    /// The level of detail `λ = log2 ρ` clamped to `[0, levels − 1]` (0 when magnified, or for NaN
    /// derivatives; the last level for infinite ones).
    #[inline(always)]
    pub fn lambda(&self, duv_dx: Vec2, duv_dy: Vec2) -> f32 {
        let Some(base) = self.levels.first() else { return 0.0 };
        let size = Vec2::new(base.width as f32, base.height as f32);
        let (x, y) = ((duv_dx * size).length_squared(), (duv_dy * size).length_squared());
        self.clamp_lambda(texture_unit_log2(x.max(y).max(0.0).sqrt()))
    }

    #[inline]
    fn clamp_lambda(&self, lambda: f32) -> f32 {
        let last = self.level_count().saturating_sub(1) as f32;
        // NaN fails the comparison and counts as magnification.
        if lambda > 0.0 { lambda.min(last) } else { 0.0 }
    }

    /// GL LINEAR_MIPMAP_LINEAR at level of detail `lambda` (clamped here): bilinear in levels
    /// `⌊λ⌋` and `⌊λ⌋ + 1`, blended by the fraction. Transparent black for a texture without levels.
    #[inline(always)]
    pub fn trilinear(&self, uv: Vec2, lambda: f32, mode: impl Into<Wraps>) -> [f32; 4] {
        let mode = mode.into();
        let l = self.clamp_lambda(lambda);
        let k = l as usize;
        let t = l - k as f32;
        let Some(a) = self.level(k) else { return [0.0; 4] };
        let near = bilinear(a, uv.x, uv.y, mode);
        if t <= 0.0 {
            return near;
        }
        match self.level(k + 1) {
            Some(b) => lerp4(near, bilinear(b, uv.x, uv.y, mode), t),
            None => near,
        }
    }

    /// The anisotropic filter of the module documentation, at most `max_probes` (clamped to
    /// `1..=16`) trilinear probes along the footprint's major axis.
    pub fn anisotropic(
        &self,
        uv: Vec2,
        duv_dx: Vec2,
        duv_dy: Vec2,
        max_probes: u32,
        mode: impl Into<Wraps>,
    ) -> [f32; 4] {
        self.anisotropic_with(uv, duv_dx, duv_dy, max_probes, mode.into(), true)
    }

    /// [`Texture::anisotropic`], through the mask-addressed fast paths where they apply when
    /// `fast` (the tests compare both ways).
    #[inline(always)]
    fn anisotropic_with(
        &self,
        uv: Vec2,
        duv_dx: Vec2,
        duv_dy: Vec2,
        max_probes: u32,
        mode: Wraps,
        fast: bool,
    ) -> [f32; 4] {
        let Some(base) = self.levels.first() else { return [0.0; 4] };
        let max_probes = max_probes.clamp(1, Sampler::MAX_ANISOTROPY);
        let (w, h) = (base.width as f32, base.height as f32);
        let f = match footprint(duv_dx, duv_dy, Vec2::new(w, h), max_probes) {
            Shape::Ellipse(f) => f,
            Shape::NonFinite => return self.trilinear(uv, self.lambda(duv_dx, duv_dy), mode),
            Shape::Empty => return self.area_mip(uv, Vec2::ZERO, mode),
        };
        let Some(plan) = self.area_plan(f.ext, mode, fast) else { return [0.0; 4] };
        let (n, step) = (f.n, 1.0 / f.n as f32);
        if n <= 1 {
            return plan.at(uv, mode).to_array();
        }
        if let Some(level) = plan.masked
            && plan.probe.small()
            && uv.x.abs() < 4_194_304.0
            && uv.y.abs() < 4_194_304.0
        {
            return probes_2x2_masked(level, &plan.probe, uv, f.axis, n, step).to_array();
        }
        // The whole axis (one pixel across) in uv units.
        let axis = Vec2::new(f.axis.x / w, f.axis.y / h);
        // Offsets are added to coordinates reduced by whole periods, so they keep their precision.
        let reduced = |c: f32, m: Wrap| if m == Wrap::Clamp { c } else { reduce(c, m) };
        let centre = Vec2::new(reduced(uv.x, mode.u), reduced(uv.y, mode.v));
        let mut acc = Vec4::ZERO;
        for k in 0..n {
            let o = (k as f32 + 0.5) / n as f32 - 0.5;
            acc += plan.at(centre + o * axis, mode);
        }
        (acc / n as f32).to_array()
    }

    /// [`Texture::anisotropic`] for each lookup, into `out`: through a [`MaskedChain`] (levels
    /// and their scales resolved once) where the wrap is `repeat` on both axes, every level is a
    /// power of two and the probes' boxes fit in 2 × 2 texels (the same arithmetic, so the same
    /// values), else lookup by lookup.
    fn anisotropic_many(&self, lookups: &Lookups, max_probes: u32, wraps: Wraps, out: &mut Vec<[f32; 4]>) {
        let repeat = wraps.u == Wrap::Repeat && wraps.v == Wrap::Repeat;
        let Some(mut chain) = MaskedChain::new(self).filter(|_| repeat) else {
            out.clear();
            out.extend(
                lookups.iter().map(|l| self.anisotropic_with(l.uv, l.dx, l.dy, max_probes, wraps, true)),
            );
            return;
        };
        let max_probes = max_probes.clamp(1, Sampler::MAX_ANISOTROPY);
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // As in `trilinear_many`: every value is written.
            out.resize(lookups.len(), [0.0; 4]);
            // SAFETY: the CPU has AVX2 (checked at run time).
            unsafe { avx2::anisotropic_many(self, &mut chain, lookups, max_probes, out) };
            return;
        }
        out.clear();
        out.reserve(lookups.len());
        out.extend(lookups.iter().map(|l| self.anisotropic_masked(&mut chain, l, max_probes)));
    }

    /// One lookup of [`Texture::anisotropic_many`] through `chain` (`max_probes` in `1..=16`):
    /// the masked 2 × 2 probes where they apply, else the general path.
    #[inline(always)]
    fn anisotropic_masked<'a>(&'a self, chain: &mut MaskedChain<'a>, l: Lookup, max_probes: u32) -> [f32; 4] {
        let mut fast = || {
            if !(l.uv.x.abs() < 4_194_304.0 && l.uv.y.abs() < 4_194_304.0) {
                return None;
            }
            let Shape::Ellipse(f) = footprint(l.dx, l.dy, chain.size, max_probes) else { return None };
            let k = ceil_log2(f.ext.x.max(f.ext.y)).min(chain.last);
            if k >= chain.count && !chain.resolve(self, k) {
                return None;
            }
            let (level, scale) = chain.levels[k];
            let probe = ProbeBox::new(f.ext * scale, scale);
            probe.small().then(|| probes_2x2_masked(level, &probe, l.uv, f.axis, f.n, 1.0 / f.n as f32))
        };
        match fast() {
            Some(c) => c.to_array(),
            None => self.anisotropic_with(l.uv, l.dx, l.dy, max_probes, Wraps::from(Wrap::Repeat), true),
        }
    }

    /// [`Texture::sample`] for many lookups at once, into `out` (cleared first). The filter is
    /// chosen once and each filter's loop is tight, so the texel fetches of neighbouring
    /// lookups, which are independent, are in flight together.
    pub fn sample_many(&self, s: &Sampler, lookups: &Lookups, out: &mut Vec<[f32; 4]>) {
        let Some(base) = self.levels.first() else {
            out.clear();
            out.resize(lookups.len(), [0.0; 4]);
            return;
        };
        let wraps = s.wraps();
        match s.filter {
            Filter::Nearest => {
                let [u, v, ..] = lookups.columns();
                out.clear();
                out.extend(u.iter().zip(v).map(|(&u, &v)| nearest(base, u, v, wraps)));
            }
            Filter::Bilinear => {
                let [u, v, ..] = lookups.columns();
                out.clear();
                out.extend(u.iter().zip(v).map(|(&u, &v)| bilinear(base, u, v, wraps)));
            }
            Filter::Trilinear => self.trilinear_many(lookups, wraps, out),
            Filter::Anisotropic => self.anisotropic_many(lookups, s.anisotropy, wraps, out),
        }
    }

    /// The trilinear filter at each lookup's level of detail, into `out`: with `repeat` on both
    /// axes through the 15-bit copy ([`FixedChain`]) when the map has one, else through a
    /// [`MaskedChain`] when every level is a power of two ([`Texture::trilinear`]'s arithmetic,
    /// so its values), else [`Texture::trilinear`] lookup by lookup.
    fn trilinear_many(&self, lookups: &Lookups, wraps: Wraps, out: &mut Vec<[f32; 4]>) {
        let repeat = wraps.u == Wrap::Repeat && wraps.v == Wrap::Repeat;
        if repeat && let Some(mut chain) = FixedChain::new(self) {
            #[cfg(target_arch = "x86_64")]
            if avx2::available() {
                // The kernel writes every value: resized, not cleared, so only lengths `out`
                // never had are filled first.
                out.resize(lookups.len(), [0.0; 4]);
                // SAFETY: the CPU has AVX2 (checked at run time).
                unsafe { avx2::trilinear_fixed_many(self, &mut chain, lookups, out) };
                return;
            }
            out.clear();
            out.extend(lookups.iter().map(|l| self.trilinear_fixed(&mut chain, l)));
            return;
        }
        let Some(mut chain) = MaskedChain::new(self).filter(|_| repeat) else {
            out.clear();
            out.extend(lookups.iter().map(|l| self.trilinear(l.uv, self.lambda(l.dx, l.dy), wraps)));
            return;
        };
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // The kernel writes every value: resized, not cleared, so only lengths `out` never
            // had are filled first.
            out.resize(lookups.len(), [0.0; 4]);
            // SAFETY: the CPU has AVX2 (checked at run time).
            unsafe { avx2::trilinear_many(self, &mut chain, lookups, out) };
            return;
        }
        out.clear();
        out.reserve(lookups.len());
        out.extend(lookups.iter().map(|l| self.trilinear_masked(&mut chain, l)));
    }

    /// One lookup of [`Texture::trilinear_many`] through `chain` (resolving levels as needed),
    /// or through the general path when the coordinates are too large for the masked one or a
    /// level cannot be addressed by masks.
    #[inline(always)]
    fn trilinear_masked<'a>(&'a self, chain: &mut MaskedChain<'a>, l: Lookup) -> [f32; 4] {
        let general = |l: Lookup| self.trilinear(l.uv, self.lambda(l.dx, l.dy), Wraps::from(Wrap::Repeat));
        let (u, v) = (l.uv.x, l.uv.y);
        if !(u.abs() < 4_194_304.0 && v.abs() < 4_194_304.0) {
            return general(l);
        }
        let lambda = chain.lambda(l.dx, l.dy);
        let k = lambda as usize;
        let t = lambda - k as f32;
        let top = k + usize::from(t > 0.0);
        if top >= chain.count && !chain.resolve(self, top) {
            return general(l);
        }
        let ((a, _), (b, _)) = (chain.levels[k], chain.levels[top]);
        let (near, far) = bilinear_pair(&a, &b, u, v);
        if t > 0.0 { near + (far - near) * t } else { near }.to_array()
    }

    /// One lookup of [`Texture::trilinear_many`] through the 15-bit copy of `chain` (the
    /// levels resolved as needed), or through the general (float) path when the coordinates
    /// are too large for the masked addressing or a level is missing.
    #[inline(always)]
    fn trilinear_fixed<'a>(&'a self, chain: &mut FixedChain<'a>, l: Lookup) -> [f32; 4] {
        let (u, v) = (l.uv.x, l.uv.y);
        if !(u.abs() < 4_194_304.0 && v.abs() < 4_194_304.0) {
            return self.trilinear(l.uv, self.lambda(l.dx, l.dy), Wraps::from(Wrap::Repeat));
        }
        let lambda = lambda_of(chain.size, chain.last, l.dx, l.dy);
        let k = lambda as usize;
        let t = lambda - k as f32;
        let top = k + usize::from(t > 0.0);
        if !chain.resolve(self, top) {
            return self.trilinear(l.uv, self.lambda(l.dx, l.dy), Wraps::from(Wrap::Repeat));
        }
        chain.fixed.trilinear(k, top, t, u, v)
    }

    /// One filtered lookup at `uv` for a pixel whose footprint has derivatives `duv_dx`, `duv_dy`
    /// (the module documentation gives each filter). Transparent black for a texture without
    /// levels; `trilinear` and `anisotropic` on a texture without mips read level 0 only.
    pub fn sample(&self, s: &Sampler, uv: Vec2, duv_dx: Vec2, duv_dy: Vec2) -> [f32; 4] {
        let Some(base) = self.levels.first() else { return [0.0; 4] };
        match s.filter {
            Filter::Nearest => nearest(base, uv.x, uv.y, s.wraps()),
            Filter::Bilinear => bilinear(base, uv.x, uv.y, s.wraps()),
            Filter::Trilinear => {
                let wraps = s.wraps();
                if wraps.u == Wrap::Repeat
                    && wraps.v == Wrap::Repeat
                    && let Some(mut chain) = FixedChain::new(self)
                {
                    // The 15-bit filter, as the batches read it.
                    return self.trilinear_fixed(&mut chain, Lookup { uv, dx: duv_dx, dy: duv_dy });
                }
                self.trilinear(uv, self.lambda(duv_dx, duv_dy), wraps)
            }
            Filter::Anisotropic => self.anisotropic(uv, duv_dx, duv_dy, s.anisotropy, s.wraps()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ZERO: Vec2 = Vec2::ZERO;

    /// A grey texture: texel (x, y) has value `v[y][x]` in RGB, alpha 1.
    fn grey(width: u32, rows: &[&[f32]]) -> Texture {
        let texels = rows.iter().flat_map(|r| r.iter().map(|&g| [g, g, g, 1.0])).collect();
        Texture::from_texels(width, rows.len() as u32, texels).unwrap()
    }

    fn s(filter: Filter, wrap: Wrap) -> Sampler {
        Sampler::new(filter, wrap)
    }

    fn at(t: &Texture, filter: Filter, wrap: Wrap, u: f32, v: f32) -> f32 {
        t.sample(&s(filter, wrap), Vec2::new(u, v), ZERO, ZERO)[0]
    }

    fn near(a: f32, b: f32) -> bool {
        (a - b).abs() <= 1e-6
    }

    #[test]
    fn the_fast_floor_is_exact() {
        for v in [-2.5f32, -2.0, -0.5, -0.0, 0.0, 0.3, 1.0, 7.9999, 8192.5, -8193.25] {
            assert_eq!(floor(v), v.floor(), "{v}");
        }
    }

    #[test]
    fn ceil_log2_is_exact() {
        for x in [1.0000001f32, 1.5, 2.0, 2.0000002, 3.0, 4.0, 1000.0, 1024.0, 1025.0, 1e30] {
            assert_eq!(ceil_log2(x), x.log2().ceil() as usize, "{x}");
        }
        for x in [1.0f32, 0.7, 0.0, -3.0, f32::NAN, f32::NEG_INFINITY] {
            assert_eq!(ceil_log2(x), 0, "{x}");
        }
        assert!(ceil_log2(f32::INFINITY) >= 128);
    }

    #[test]
    fn texture_unit_log2_is_exact_at_powers_of_two_and_close_between() {
        for k in -20..=40 {
            let p = 2f32.powi(k);
            assert_eq!(texture_unit_log2(p), k as f32);
        }
        let mut worst = 0f32;
        for i in 1..=10_000 {
            let x = 1.0 + i as f32 / 10_000.0 * 7.0;
            let d = x.log2() - texture_unit_log2(x);
            assert!(d >= -1e-6, "never above log2: {x}");
            worst = worst.max(d);
        }
        assert!(worst < 0.0861 && worst > 0.085, "{worst}");
        assert_eq!(texture_unit_log2(0.0), f32::NEG_INFINITY);
        assert_eq!(texture_unit_log2(-1.0), f32::NEG_INFINITY);
        assert_eq!(texture_unit_log2(f32::NAN), f32::NEG_INFINITY);
        assert_eq!(texture_unit_log2(f32::INFINITY), f32::INFINITY);
    }

    #[test]
    fn on_demand_mips_are_built_only_when_minified() {
        let mut t = grey(4, &[&[0.0, 1.0, 0.0, 1.0], &[1.0, 0.0, 1.0, 0.0]]);
        t.mips_on_demand();
        assert_eq!(t.level_count(), 3);
        let tri = s(Filter::Trilinear, Wrap::Repeat);
        let uv = Vec2::new(0.3, 0.6);
        // Magnified: level 0 only, nothing built.
        let _ = t.sample(&tri, uv, Vec2::new(0.01, 0.0), Vec2::new(0.0, 0.01));
        assert!(!t.built_on_demand() && !t.has_mips());
        // Minified: the chain appears, and reads as an eagerly built one.
        let d = Vec2::new(0.6, 0.0);
        let got = t.sample(&tri, uv, d, d.perp());
        assert!(t.built_on_demand() && t.has_mips());
        let mut eager = grey(4, &[&[0.0, 1.0, 0.0, 1.0], &[1.0, 0.0, 1.0, 0.0]]);
        eager.build_mips();
        assert_eq!(got, eager.sample(&tri, uv, d, d.perp()));
    }

    #[test]
    fn nearest_picks_the_texel_under_the_coordinate() {
        // 2×2:  row 0 (v = 0):  0.1 0.2 ;  row 1:  0.3 0.4
        let t = grey(2, &[&[0.1, 0.2], &[0.3, 0.4]]);
        let n = |w, u, v| at(&t, Filter::Nearest, w, u, v);
        // Texel centres.
        assert_eq!(n(Wrap::Repeat, 0.25, 0.25), 0.1);
        assert_eq!(n(Wrap::Repeat, 0.75, 0.25), 0.2);
        assert_eq!(n(Wrap::Repeat, 0.25, 0.75), 0.3);
        assert_eq!(n(Wrap::Repeat, 0.75, 0.75), 0.4);
        // Texel edges: [0, ½) is texel 0, ½ itself texel 1.
        assert_eq!(n(Wrap::Repeat, 0.4999, 0.0), 0.1);
        assert_eq!(n(Wrap::Repeat, 0.5, 0.0), 0.2);
        // Repeat: u = 1.25 is texel 0 again, u = −0.25 texel 1.
        assert_eq!(n(Wrap::Repeat, 1.25, 0.25), 0.1);
        assert_eq!(n(Wrap::Repeat, -0.25, 0.25), 0.2);
        assert_eq!(n(Wrap::Repeat, 50.75, -49.25), 0.4);
        // Clamp past the edges.
        assert_eq!(n(Wrap::Clamp, -0.3, 0.25), 0.1);
        assert_eq!(n(Wrap::Clamp, 1.7, 5.0), 0.4);
        // Mirror: −0.25 → index −1 → 0; −0.75 → index −2 → 1; 1.25 → index 2 → 1.
        assert_eq!(n(Wrap::Mirror, -0.25, 0.25), 0.1);
        assert_eq!(n(Wrap::Mirror, -0.75, 0.25), 0.2);
        assert_eq!(n(Wrap::Mirror, 1.25, 0.25), 0.2);
        assert_eq!(n(Wrap::Mirror, 1.75, 0.25), 0.1);
    }

    #[test]
    fn nearest_ignores_mips() {
        let mut t = grey(2, &[&[0.0, 1.0], &[1.0, 0.0]]);
        t.build_mips();
        let big = Vec2::splat(10.0);
        assert_eq!(t.sample(&s(Filter::Nearest, Wrap::Repeat), Vec2::new(0.25, 0.25), big, big)[0], 0.0);
        assert_eq!(t.sample(&s(Filter::Bilinear, Wrap::Repeat), Vec2::new(0.25, 0.25), big, big)[0], 0.0);
    }

    #[test]
    fn bilinear_on_3x1_centres_halfway_points_and_edges() {
        let t = grey(3, &[&[0.0, 0.3, 0.9]]);
        let b = |w, u| at(&t, Filter::Bilinear, w, u, 0.5);
        for w in [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror] {
            // Texel centres are exact.
            assert!(near(b(w, 0.5 / 3.0), 0.0));
            assert!(near(b(w, 1.5 / 3.0), 0.3));
            assert!(near(b(w, 2.5 / 3.0), 0.9));
            // Exactly halfway between texels 0 and 1 (u = 1/3) and 1 and 2 (u = 2/3).
            assert!(near(b(w, 1.0 / 3.0), 0.15), "{w:?}");
            assert!(near(b(w, 2.0 / 3.0), 0.6), "{w:?}");
        }
        // u = 0 lies halfway between texel 0 and the one to its left.
        assert!(near(b(Wrap::Repeat, 0.0), 0.45)); // texel 2
        assert!(near(b(Wrap::Clamp, 0.0), 0.0)); // texel 0 again
        assert!(near(b(Wrap::Mirror, 0.0), 0.0)); // index −1 mirrors to 0
        assert!(near(b(Wrap::Repeat, 1.0), 0.45));
        assert!(near(b(Wrap::Clamp, 1.0), 0.9));
        assert!(near(b(Wrap::Mirror, 1.0), 0.9));
        // Mirror at a negative coordinate: u = −1/3 is x = −1.5, between indices −2 (→ 1) and −1 (→ 0).
        assert!(near(b(Wrap::Mirror, -1.0 / 3.0), 0.15));
        // Repeat: the same place one tile left; clamp far past the edges.
        assert!(near(b(Wrap::Repeat, -1.0 / 3.0), 0.6));
        assert!(near(b(Wrap::Clamp, -5.0), 0.0));
        assert!(near(b(Wrap::Clamp, 7.0), 0.9));
        // A 1-texel-high map reads row 0 for any v.
        assert!(near(at(&t, Filter::Bilinear, Wrap::Repeat, 0.5, 0.0), 0.3));
        assert!(near(at(&t, Filter::Bilinear, Wrap::Mirror, 0.5, -3.3), 0.3));
    }

    #[test]
    fn bilinear_on_2x2_and_4x4() {
        let t = grey(2, &[&[0.1, 0.2], &[0.3, 0.4]]);
        // The centre of the map is halfway between all four texels.
        for w in [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror] {
            assert!(near(at(&t, Filter::Bilinear, w, 0.5, 0.5), 0.25));
            assert!(near(at(&t, Filter::Bilinear, w, 0.5, 0.25), 0.15));
        }
        // The corner: repeat wraps to all four; clamp and mirror see texel (0, 0) four times.
        assert!(near(at(&t, Filter::Bilinear, Wrap::Repeat, 0.0, 0.0), 0.25));
        assert!(near(at(&t, Filter::Bilinear, Wrap::Clamp, 0.0, 0.0), 0.1));
        assert!(near(at(&t, Filter::Bilinear, Wrap::Mirror, 0.0, 0.0), 0.1));

        let rows: Vec<Vec<f32>> =
            (0..4).map(|y| (0..4).map(|x| (x + 4 * y) as f32 / 16.0).collect()).collect();
        let refs: Vec<&[f32]> = rows.iter().map(|r| r.as_slice()).collect();
        let t = grey(4, &refs);
        // u = 0.25 is halfway between columns 0 and 1; v = 0.625 is the centre of row 2.
        assert!(near(at(&t, Filter::Bilinear, Wrap::Repeat, 0.25, 0.625), (8.5) / 16.0));
        // u·4 − ½ = 1.25: columns 1 and 2 weighted ¾ and ¼; v = 0.125 is the centre of row 0.
        assert!(near(at(&t, Filter::Bilinear, Wrap::Clamp, 0.4375, 0.125), 1.25 / 16.0));
    }

    #[test]
    fn the_power_of_two_repeat_paths_are_the_general_ones_bit_for_bit() {
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        for (w, h) in [(1u32, 1u32), (2, 8), (16, 4), (64, 64)] {
            let texels = (0..w * h).map(|i| [i as f32, (i * 7 % 13) as f32, 0.5, 1.0]).collect();
            let level = Level { width: w, height: h, texels };
            let mode = Wraps::from(Wrap::Repeat);
            for k in 0..20_000 {
                let r = |x: u64| (x >> 40) as f32 / (1u64 << 24) as f32;
                // Wide ranges, negatives, texel centres and edges, exact integers.
                let scale = [1.0, 3.0, 100.0, 5000.0][k % 4];
                let (mut u, mut v) = ((r(next()) - 0.5) * scale, (r(next()) - 0.5) * scale);
                if k % 7 == 0 {
                    u = (u * w as f32).round() / w as f32;
                }
                if k % 11 == 0 {
                    v = ((v * h as f32).floor() + 0.5) / h as f32;
                }
                let fast = bilinear_repeat_pow2(&level, u, v).expect("in range");
                let general = bilinear_any(&level, u, v, mode);
                assert_eq!(fast.map(f32::to_bits), general.map(f32::to_bits), "{w}×{h} at ({u}, {v})");
                // Nearest's fast path against the general texel address.
                let x = floor(reduce(u, Wrap::Repeat) * w as f32) as i64;
                let y = floor(reduce(v, Wrap::Repeat) * h as f32) as i64;
                assert_eq!(
                    nearest(&level, u, v, Wrap::Repeat),
                    fetch(&level, x, y, mode),
                    "nearest at ({u}, {v})"
                );
            }
            assert!(bilinear_repeat_pow2(&level, f32::NAN, 0.0).is_none());
            assert!(bilinear_repeat_pow2(&level, 1e7, 0.0).is_none());
        }
    }

    #[test]
    fn trilinear_blends_levels() {
        let mut t = grey(2, &[&[0.0, 0.2], &[0.4, 1.0]]);
        t.build_mips();
        let mean = 0.4;
        let sam = s(Filter::Trilinear, Wrap::Repeat);
        let uv = Vec2::new(0.25, 0.25);
        let tri = |k: f32| t.sample(&sam, uv, Vec2::new(k / 2.0, 0.0), Vec2::new(0.0, k / 2.0))[0];
        // These values are in [0, 1], so lookups read the 15-bit copy: to within a few of its
        // steps (1/32767) of the exact values.
        let close = |a: f32, b: f32| (a - b).abs() < 1e-4;
        // Magnified (ρ < 1): bilinear level 0, here texel (0, 0) exactly.
        assert_eq!(tri(0.5), 0.0);
        assert_eq!(tri(1.0), 0.0);
        // ρ = 1.5: λ = ½ as a texture unit takes it (mantissa fraction), halfway between
        // texel (0, 0) and the 1×1 level; ρ = √2 is λ = 0.414, not the exact 0.5.
        assert!(close(tri(1.5), 0.5 * mean), "{}", tri(1.5));
        assert!(close(tri(2f32.sqrt()), (2f32.sqrt() - 1.0) * mean), "{}", tri(2f32.sqrt()));
        // λ ≥ 1 is the last level, the mean; λ past the chain stays there.
        assert!(close(tri(2.0), mean));
        assert!(close(tri(1e6), mean));
        // The float filter (`Texture::trilinear`) gives them to rounding.
        let float = |k: f32| {
            t.trilinear(uv, t.lambda(Vec2::new(k / 2.0, 0.0), Vec2::new(0.0, k / 2.0)), Wrap::Repeat)[0]
        };
        assert!((float(1.5) - 0.5 * mean).abs() < 1e-6);
        assert!(near(float(2.0), mean));
        // The explicit λ entry point agrees.
        assert!((t.trilinear(uv, 0.5, Wrap::Repeat)[0] - 0.2).abs() < 1e-6);
        assert!(near(t.lambda(Vec2::new(1.0, 0.0), ZERO), 1.0));

        // 4×4, λ = 1.5: halfway between level 1 (2×2) and level 2 (1×1).
        let rows: Vec<Vec<f32>> = (0..4).map(|y| (0..4).map(|x| ((x + y) % 2) as f32).collect()).collect();
        let refs: Vec<&[f32]> = rows.iter().map(|r| r.as_slice()).collect();
        let mut t = grey(4, &refs);
        t.levels[0].texels[0] = [5.0, 5.0, 5.0, 1.0];
        t.build_mips();
        // Level 1 texel (0, 0) = (5 + 1 + 1 + 0)/4 = 1.75; level 2 = (8 + 5)/16 = 0.8125.
        let l1 = t.levels[1].texel(0, 0)[0];
        assert!(near(l1, 1.75));
        assert!(near(t.levels[2].texels[0][0], 0.8125));
        let got = t.trilinear(Vec2::new(0.25, 0.25), 1.5, Wrap::Clamp)[0];
        assert!(near(got, 0.5 * 1.75 + 0.5 * 0.8125), "{got}");
        // Without mips, trilinear is bilinear on level 0.
        let flat = grey(2, &[&[0.0, 0.2], &[0.4, 1.0]]);
        assert_eq!(flat.sample(&sam, uv, Vec2::splat(9.0), Vec2::splat(9.0))[0], 0.0);
    }

    #[test]
    fn non_finite_input_never_gives_nan_or_panics() {
        let mut t = grey(3, &[&[0.0, 0.3, 0.9]]);
        t.build_mips();
        let mean = t.levels.last().unwrap().texels[0][0];
        let odd = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30, -1e30, 0.3, f32::MIN_POSITIVE, 0.0];
        for filter in [Filter::Nearest, Filter::Bilinear, Filter::Trilinear, Filter::Anisotropic] {
            for wrap in [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror] {
                let sam = Sampler { filter, wrap, wrap_v: wrap, anisotropy: 99 };
                for &a in &odd {
                    for &b in &odd {
                        for &d in &odd {
                            let p = t.sample(&sam, Vec2::new(a, b), Vec2::new(d, a), Vec2::new(b, d));
                            assert!(
                                p.iter().all(|c| c.is_finite()),
                                "{filter:?} {wrap:?} {a} {b} {d}: {p:?}"
                            );
                        }
                    }
                }
            }
        }
        let sam = s(Filter::Trilinear, Wrap::Repeat);
        let uv = Vec2::new(0.5, 0.5);
        // NaN derivatives: level 0; infinite: the last level.
        assert_eq!(t.sample(&sam, uv, Vec2::NAN, Vec2::NAN)[0], 0.3);
        assert_eq!(t.sample(&sam, uv, Vec2::new(f32::INFINITY, 0.0), ZERO)[0], mean);
        assert_eq!(t.lambda(Vec2::NAN, Vec2::new(2.0 / 3.0, 0.0)), 1.0);
        // A texture without levels, or with a level missing its texels, reads transparent black.
        let empty = Texture::with_levels(0, 0, vec![]);
        assert_eq!(empty.sample(&sam, uv, ZERO, ZERO), [0.0; 4]);
        let broken = Texture::with_levels(4, 4, vec![Level { width: 4, height: 4, texels: vec![] }]);
        assert_eq!(broken.sample(&s(Filter::Bilinear, Wrap::Clamp), uv, ZERO, ZERO), [0.0; 4]);
    }

    /// A checker of `n` × `n` texels with checks of `c` texels, and its mip chain.
    #[test]
    fn the_anisotropic_fast_paths_are_the_general_one_to_rounding() {
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut t = checker(64, 4);
        // Texels that differ everywhere, so every weight shows.
        for (i, c) in t.levels[0].texels.iter_mut().enumerate() {
            *c = [c[0], (i % 7) as f32 / 7.0, (i % 64) as f32 / 64.0, 1.0];
        }
        t.levels.truncate(1);
        t.build_mips();
        let (mut worst, mut fast_probes) = (0f32, 0);
        for k in 0..20_000 {
            let uv = Vec2::new((next() - 0.5) * 40.0, (next() - 0.5) * 40.0);
            // Footprints from magnified to 16:1 and beyond, at every angle.
            let len = 2f32.powf(next() * 12.0 - 9.0);
            let (ang, ratio) = (next() * std::f32::consts::TAU, 1.0 + next() * 30.0);
            let major = Vec2::from_angle(ang) * len;
            let minor = major.perp() / ratio;
            let (dx, dy) = if k % 2 == 0 { (major, minor) } else { (minor + major * 0.3, major) };
            let fast = t.anisotropic_with(uv, dx, dy, 16, Wraps::from(Wrap::Repeat), true);
            let general = t.anisotropic_with(uv, dx, dy, 16, Wraps::from(Wrap::Repeat), false);
            for c in 0..4 {
                worst = worst.max((fast[c] - general[c]).abs());
            }
            fast_probes += usize::from(fast != general);
        }
        assert!(worst < 2e-5, "{worst}");
        // The fast paths ran (their rounding differs from the general path's somewhere).
        assert!(fast_probes > 1000, "{fast_probes}");
    }

    #[test]
    fn the_sse2_kernels_are_the_scalar_ones_bit_for_bit() {
        let t = checker(64, 4);
        let (a, b) = (MaskedLevel::new(&t.levels[2]).unwrap(), MaskedLevel::new(&t.levels[3]).unwrap());
        let mut seed = 11u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        };
        for _ in 0..20_000 {
            let uv = Vec2::new(rnd() * 300.0, rnd() * 300.0);
            assert_eq!(
                bilinear_pair(&a, &b, uv.x, uv.y),
                (a.bilinear(uv.x, uv.y), b.bilinear(uv.x, uv.y)),
                "{uv}"
            );
            // Boxes of 0 to 1 texel (a side of 0 too), up to 16 probes along any axis.
            let side = |r: f32| if r < -0.8 { 0.0 } else { r.abs() };
            let probe = ProbeBox::new(Vec2::new(side(rnd()), side(rnd())), Vec2::splat(0.25));
            let (axis, n) = (Vec2::new(rnd(), rnd()) * 40.0, 1 + (rnd().abs() * 15.0) as u32);
            let step = 1.0 / n as f32;
            let fast = probes_2x2_masked(a, &probe, uv, axis, n, step);
            assert_eq!(fast, probes_2x2_masked_scalar(a, &probe, uv, axis, n, step), "{uv} {axis} {n}");
        }
    }

    #[test]
    fn the_batched_paths_are_the_single_lookups_bit_for_bit() {
        // Random footprints from magnified to 1:200, at coordinates up to ±60 repeats: the
        // batches (masked chains, and SSE2 on x86-64) give exactly what single lookups give.
        let base = checker(64, 4).levels.swap_remove(0);
        let mut t = Texture::from_level(base);
        t.mips_on_demand();
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        };
        let lookups: Vec<Lookup> = (0..5000)
            .map(|_| {
                let uv = Vec2::new(rnd() * 60.0, rnd() * 60.0);
                let scale = 10f32.powf(rnd() * 2.5 - 1.0) / 64.0;
                let dx = Vec2::new(rnd(), rnd()) * scale;
                let dy = Vec2::new(rnd(), rnd()) * scale * 10f32.powf(rnd());
                Lookup { uv, dx, dy }
            })
            .collect();
        let soa: Lookups = lookups.iter().copied().collect();
        let mut out = Vec::new();
        for filter in [Filter::Trilinear, Filter::Anisotropic] {
            let sampler = s(filter, Wrap::Repeat);
            t.sample_many(&sampler, &soa, &mut out);
            assert_eq!(out.len(), lookups.len());
            for (l, got) in lookups.iter().zip(&out) {
                let want = t.sample(&sampler, l.uv, l.dx, l.dy);
                assert_eq!(*got, want, "{filter:?} at {l:?}");
            }
        }
        assert!(t.built_on_demand(), "minified lookups built the chain");
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_kernels_are_the_scalar_paths_bit_for_bit() {
        if !avx2::available() {
            eprintln!("no AVX2 on this CPU: its kernels are never used, nothing to compare");
            return;
        }
        let mut seed = 11u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        };
        // Trilinear: coordinates up to ±60 repeats with some past the masked range or NaN,
        // footprints from magnified to 1:1000 with some zero, NaN or infinite; a length that is
        // not a multiple of eight; an on-demand chain resolved level by level as lookups need it.
        let specials = [0.0, f32::NAN, f32::INFINITY, -f32::INFINITY, 1e-30, 5e6];
        let lookups: Lookups = (0..4003)
            .map(|i| {
                let mut c = [rnd() * 60.0, rnd() * 60.0, 0.0, 0.0, 0.0, 0.0];
                let scale = 10f32.powf(rnd() * 3.0 - 1.0) / 64.0;
                for d in &mut c[2..] {
                    *d = rnd() * scale;
                }
                if i % 37 == 0 {
                    c[(i / 37) % 6] = specials[(i / 7) % specials.len()];
                }
                Lookup { uv: Vec2::new(c[0], c[1]), dx: Vec2::new(c[2], c[3]), dy: Vec2::new(c[4], c[5]) }
            })
            .collect();
        for n in [64, 256] {
            let base = checker(n, 4).levels.swap_remove(0);
            let mut t = Texture::from_level(base);
            t.mips_on_demand();
            let mut chain = MaskedChain::new(&t).expect("a power of two");
            let want: Vec<[f32; 4]> = lookups.iter().map(|l| t.trilinear_masked(&mut chain, l)).collect();
            let mut chain = MaskedChain::new(&t).expect("a power of two");
            let mut got = vec![[9.0; 4]; lookups.len()];
            // SAFETY: the CPU has AVX2 (checked above).
            unsafe { avx2::trilinear_many(&t, &mut chain, &lookups, &mut got) };
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!(g.map(f32::to_bits), w.map(f32::to_bits), "{n}: lookup {k} {:?}", lookups.get(k));
            }
            // The 15-bit kernel against the 15-bit scalar path, the chain resolved as it goes.
            let mut chain = FixedChain::new(&t).expect("a checker of 0 and 1 has a 15-bit copy");
            let want: Vec<[f32; 4]> = lookups.iter().map(|l| t.trilinear_fixed(&mut chain, l)).collect();
            let mut t2 = Texture::from_level(t.levels[0].clone());
            t2.mips_on_demand();
            let mut chain = FixedChain::new(&t2).expect("a 15-bit copy");
            let mut got = vec![[9.0; 4]; lookups.len()];
            // SAFETY: the CPU has AVX2 (checked above).
            unsafe { avx2::trilinear_fixed_many(&t2, &mut chain, &lookups, &mut got) };
            assert!(t2.fixed_all.get().is_some_and(Option::is_some), "minified lookups made the whole copy");
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!(g.map(f32::to_bits), w.map(f32::to_bits), "15-bit {n}: {k} {:?}", lookups.get(k));
            }
            // Runs of every length up to two batches (the last batch padded).
            for len in 1..=17 {
                let first = 200 * len;
                let part: Lookups = lookups.iter().skip(first).take(len).collect();
                let mut got = vec![[9.0; 4]; len];
                // SAFETY: the CPU has AVX2 (checked above).
                unsafe { avx2::trilinear_fixed_many(&t2, &mut chain, &part, &mut got) };
                assert_eq!(got, want[first..first + len], "15-bit {n}, a run of {len}");
            }
            for max_probes in [1, 4, 16] {
                let mut chain = MaskedChain::new(&t).expect("a power of two");
                let want: Vec<[f32; 4]> =
                    lookups.iter().map(|l| t.anisotropic_masked(&mut chain, l, max_probes)).collect();
                let mut chain = MaskedChain::new(&t).expect("a power of two");
                let mut got = vec![[9.0; 4]; lookups.len()];
                // SAFETY: the CPU has AVX2 (checked above).
                unsafe { avx2::anisotropic_many(&t, &mut chain, &lookups, max_probes, &mut got) };
                for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                    let l = lookups.get(k);
                    assert_eq!(g.map(f32::to_bits), w.map(f32::to_bits), "{n}, {max_probes}: {k} {l:?}");
                }
            }
        }
    }

    #[test]
    fn the_15_bit_trilinear_filter_is_the_float_one_within_its_bound() {
        // Random values in [0, 1] (no texel sits on a 15-bit step), random footprints from
        // magnified to 1:300: every channel within 2·10⁻⁴ of the float filter, about three
        // 15-bit steps (quantized texels, truncated weights and three rounded lerps).
        let mut seed = 5u64;
        let mut rnd = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let texels = (0..128 * 64).map(|_| [rnd(), rnd(), rnd(), rnd()]).collect();
        let mut t = Texture::from_texels(128, 64, texels).unwrap();
        t.mips_on_demand();
        let sam = s(Filter::Trilinear, Wrap::Repeat);
        let (mut worst, mut sum, mut count) = (0f32, 0f64, 0);
        for _ in 0..20_000 {
            let uv = Vec2::new(rnd() * 40.0 - 20.0, rnd() * 40.0 - 20.0);
            let scale = 10f32.powf(rnd() * 3.5 - 1.0) / 128.0;
            let (dx, dy) = (Vec2::new(rnd(), rnd() * 0.2) * scale, Vec2::new(rnd() * 0.2, rnd()) * scale);
            let got = t.sample(&sam, uv, dx, dy);
            let want = t.trilinear(uv, t.lambda(dx, dy), Wrap::Repeat);
            for c in 0..4 {
                let e = (got[c] - want[c]).abs();
                worst = worst.max(e);
                sum += e as f64;
                count += 1;
            }
        }
        assert!(worst < 2e-4, "worst {worst}");
        // And it is not the float filter by accident: the mean difference is a fraction of a step.
        let mean = sum / count as f64;
        assert!(mean > 1e-6 && mean < 4e-5, "mean {mean}");
        assert!(t.fixed_all.get().is_some_and(Option::is_some));
        // A map with a value above 1 (HDR) keeps the float filter, bit for bit.
        let mut hdr = grey(2, &[&[0.0, 3.0], &[0.4, 1.0]]);
        hdr.build_mips();
        for k in [0.3f32, 1.5, 4.0] {
            let (uv, d) = (Vec2::new(0.3, 0.7), Vec2::new(k / 2.0, 0.1));
            let want = hdr.trilinear(uv, hdr.lambda(d, d.perp()), Wrap::Repeat);
            assert_eq!(hdr.sample(&sam, uv, d, d.perp()), want);
        }
        assert!(hdr.fixed(0).is_none());
        // So does a clamped one.
        let clamp = s(Filter::Trilinear, Wrap::Clamp);
        let (uv, d) = (Vec2::new(0.3, 0.7), Vec2::new(0.6, 0.1));
        assert_eq!(t.sample(&clamp, uv, d, d.perp()), t.trilinear(uv, t.lambda(d, d.perp()), Wrap::Clamp));
    }

    #[test]
    fn opaque_means_every_given_alpha_is_one() {
        let mut t = checker(8, 2);
        assert!(t.is_opaque());
        t.levels[0].texels[5][3] = 0.999;
        t.build_mips();
        assert!(!t.is_opaque(), "rebuilding forgets the answer");
    }

    #[test]
    fn a_magnified_trilinear_lookup_copies_level_0_alone() {
        let mut t = checker(64, 4);
        t.levels.truncate(1);
        t.mips_on_demand();
        let sam = s(Filter::Trilinear, Wrap::Repeat);
        let small = Vec2::new(0.1 / 64.0, 0.0);
        t.sample(&sam, Vec2::new(0.3, 0.2), small, small.perp());
        assert!(!t.built_on_demand(), "magnified: no chain");
        assert_eq!(t.fixed_given.get().and_then(Option::as_ref).map(|f| f.levels.len()), Some(1));
        assert!(t.fixed_all.get().is_none());
        let big = Vec2::new(8.0 / 64.0, 0.0);
        let got = t.sample(&sam, Vec2::new(0.3, 0.2), big, big.perp());
        assert!(t.built_on_demand());
        assert_eq!(t.fixed_all.get().and_then(Option::as_ref).map(|f| f.levels.len()), Some(7));
        // λ = 3 on a checker of 4-texel squares: level 3 is flat grey.
        assert!((got[0] - 0.5).abs() < 1e-4, "{got:?}");
    }

    fn checker(n: u32, c: u32) -> Texture {
        let texels = (0..n * n)
            .map(|k| {
                let g = ((k % n / c + k / n / c) % 2) as f32;
                [g, g, g, 1.0]
            })
            .collect();
        let mut t = Texture::from_texels(n, n, texels).unwrap();
        t.build_mips();
        t
    }

    #[test]
    fn anisotropic_is_the_box_filter_under_magnification_and_no_worse_than_trilinear() {
        let t = checker(64, 4);
        let aniso =
            Sampler { filter: Filter::Anisotropic, wrap: Wrap::Repeat, wrap_v: Wrap::Repeat, anisotropy: 16 };
        let tri = s(Filter::Trilinear, Wrap::Repeat);
        let (c, sn) = (30f32.to_radians().cos(), 30f32.to_radians().sin());
        for scale in [0.1f32, 0.3, 0.7, 2.7, 6.0] {
            let r = scale / 64.0;
            let axis = (Vec2::new(r, 0.0), Vec2::new(0.0, r));
            let rotated = (Vec2::new(c * r, sn * r), Vec2::new(-sn * r, c * r));
            for (k, (dx, dy)) in [axis, rotated].into_iter().enumerate() {
                let (e_a, e_t) = (rmse_against_box(&t, &aniso, dx, dy), rmse_against_box(&t, &tri, dx, dy));
                // Magnified and axis-aligned, the area probe is the box filter itself (what is
                // left is the truth's own sampling error); bilinear's tent blurs every edge.
                if scale < 1.0 && k == 0 {
                    assert!(e_a < 0.01 && e_a < 0.2 * e_t, "{scale}: aniso {e_a:.4} trilinear {e_t:.4}");
                }
                // Minified, the clamped box is a little sharper than the tents (measured 0.0396 vs
                // 0.0362 at 2.7 texels per pixel): close, never far worse.
                assert!(e_a <= e_t * 1.15, "{scale} {k}: aniso {e_a:.4} trilinear {e_t:.4}");
            }
        }
        // anisotropy 1 is one probe whatever the footprint: on a rotated 16:1 footprint it cannot
        // follow the ellipse and is worse than 16 probes.
        let one = Sampler { anisotropy: 1, ..aniso };
        let (c, sn) = (35f32.to_radians().cos(), 35f32.to_radians().sin());
        let (dx, dy) = (Vec2::new(c, sn) * (16.0 / 64.0), Vec2::new(-sn, c) * (1.0 / 64.0));
        let (e16, e1) = (rmse_against_box(&t, &aniso, dx, dy), rmse_against_box(&t, &one, dx, dy));
        assert!(e16 < 0.5 * e1, "16 probes {e16:.4}, one {e1:.4}");
    }

    /// RMSE of `filter` against the box-filtered truth over a grid of lookups, for a pixel whose
    /// footprint is the parallelogram `uv + x·dx + y·dy`, x and y in [−½, ½].
    fn rmse_against_box(t: &Texture, sampler: &Sampler, dx: Vec2, dy: Vec2) -> f64 {
        let base = &t.levels[0];
        let (sx, sy) = (128, 16);
        let mut sum = 0.0f64;
        let mut count = 0;
        for i in 0..23 {
            for j in 0..23 {
                let uv = Vec2::new(i as f32 / 23.0 + 0.013, j as f32 / 23.0 + 0.007);
                let mut truth = 0.0f64;
                for a in 0..sx {
                    for b in 0..sy {
                        let p = uv
                            + ((a as f32 + 0.5) / sx as f32 - 0.5) * dx
                            + ((b as f32 + 0.5) / sy as f32 - 0.5) * dy;
                        truth += f64::from(nearest(base, p.x, p.y, sampler.wrap)[0]);
                    }
                }
                truth /= f64::from(sx * sy);
                let got = f64::from(t.sample(sampler, uv, dx, dy)[0]);
                sum += (got - truth) * (got - truth);
                count += 1;
            }
        }
        (sum / count as f64).sqrt()
    }

    #[test]
    fn anisotropic_beats_trilinear_on_a_16_to_1_footprint() {
        // 128² checker of 16-texel checks: the nearest reconstruction is the ideal checker.
        let t = checker(128, 16);
        let aniso =
            Sampler { filter: Filter::Anisotropic, wrap: Wrap::Repeat, wrap_v: Wrap::Repeat, anisotropy: 16 };
        let tri = s(Filter::Trilinear, Wrap::Repeat);
        // 16 texels along u, 1 along v; then the same footprint rotated by 35°.
        let (c, sn) = (35f32.to_radians().cos(), 35f32.to_radians().sin());
        for (dx, dy) in [
            (Vec2::new(16.0 / 128.0, 0.0), Vec2::new(0.0, 1.0 / 128.0)),
            (Vec2::new(c, sn) * (16.0 / 128.0), Vec2::new(-sn, c) * (1.0 / 128.0)),
        ] {
            let e_tri = rmse_against_box(&t, &tri, dx, dy);
            let e_aniso = rmse_against_box(&t, &aniso, dx, dy);
            // Measured: trilinear 0.157 / 0.186, anisotropic 0.0028 / 0.0027 (axis-aligned / 35°).
            assert!(e_aniso < 0.1 * e_tri, "anisotropic {e_aniso:.4} vs trilinear {e_tri:.4}");
            assert!(e_aniso < 0.01, "anisotropic {e_aniso:.4}");
            // Fewer probes sit in between: the cap works and costs accuracy.
            let four = Sampler { anisotropy: 4, ..aniso };
            let e_four = rmse_against_box(&t, &four, dx, dy);
            assert!(e_aniso < e_four && e_four < e_tri, "{e_aniso:.4} < {e_four:.4} < {e_tri:.4}");
        }
        // The probes' weights sum to 1: a flat map stays exactly flat under any footprint.
        let flat = Texture::from_texels(8, 8, vec![[0.3, 0.6, 0.9, 1.0]; 64]).map(|mut t| {
            t.build_mips();
            t
        });
        let flat = flat.unwrap();
        for (dx, dy) in [
            (Vec2::new(16.0 / 8.0, 0.0), Vec2::new(0.0, 1.0 / 8.0)),
            (Vec2::new(0.7, 0.2), Vec2::new(0.01, 0.03)),
        ] {
            let p = flat.sample(&aniso, Vec2::new(0.37, 0.81), dx, dy);
            assert!(p.iter().zip([0.3, 0.6, 0.9, 1.0]).all(|(a, b)| (a - b).abs() < 1e-6), "{p:?}");
        }
    }

    #[test]
    fn sampler_from_scene_and_mip_needs() {
        let r = TextureRef {
            map: "m".into(),
            filter: Filter::Anisotropic,
            anisotropy: 8,
            wrap: Wrap::Mirror,
            data: false,
        };
        let sam = Sampler::from(&r);
        assert_eq!(
            sam,
            Sampler { filter: Filter::Anisotropic, wrap: Wrap::Mirror, wrap_v: Wrap::Mirror, anisotropy: 8 }
        );
        assert!(sam.needs_mips());
        assert!(!Sampler::new(Filter::Bilinear, Wrap::Clamp).needs_mips());
    }
}
