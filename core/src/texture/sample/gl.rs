//! GL's filters: NEAREST and LINEAR in one level, LINEAR_MIPMAP_LINEAR between two, and the level
//! of detail that picks them.
//!
//! Takes a level (or a texture's chain), `uv` and, for trilinear, `λ` or the pixel's derivatives;
//! gives linear RGBA with straight alpha. Besides the general paths (any wrap, any size) it
//! holds the fast ones that `repeat` on power-of-two levels allows, with the same arithmetic:
//! [`MaskedLevel`] (a level addressed by masks), [`MaskedChain`] (a texture's levels as those,
//! resolved once for a batch) and [`FixedChain`] (the 15-bit copy, [`crate::texture::fixed`]).

use glam::{Vec2, Vec4};

use super::{Lookup, Wraps};
use crate::texture::fixed::Fixed;
use crate::texture::wrap::{Wrap, reduce, wrap};
use crate::texture::{Level, Texture};

#[inline(always)]
fn lerp4(a: [f32; 4], b: [f32; 4], t: f32) -> [f32; 4] {
    // a + t·(b − a): exact at t = 0 and for equal inputs (a flat region stays exactly flat).
    let (a, b) = (Vec4::from_array(a), Vec4::from_array(b));
    (a + (b - a) * t).to_array()
}

/// `⌊x⌋` for the bounded coordinates the filters use (|x| < 2³¹, or NaN → 0), without the
/// library call that `f32::floor` is on baseline x86-64.
#[inline(always)]
pub(super) fn floor(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x { t - 1.0 } else { t }
}

/// `log2 ρ` as texture units compute the level of detail: the exponent of `ρ` plus its
/// mantissa read as a linear fraction (`ρ = 2^e·m`, `m ∈ [1, 2)` gives `e + m − 1`). Exact at
/// powers of two, at most 0.086 below `log2` in between (GL allows approximating the level of
/// detail); it blends towards the sharper level, which suits box-filtered truth: on S1 it
/// scores above the exact logarithm, and above llvmpipe (measured in BENCHMARKS.md,
/// "Trilinear level of detail"). Non-positive or NaN `ρ` is −∞ (magnification), `∞` stays `∞`;
/// subnormals are magnification anyway and read as −∞ too.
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

#[inline(always)]
pub(super) fn fetch(level: &Level, x: i64, y: i64, mode: Wraps) -> [f32; 4] {
    let (x, y) = (wrap(x, level.width, mode.u), wrap(y, level.height, mode.v));
    let i = y as usize * level.width as usize + x as usize;
    level.texels.get(i).copied().unwrap_or([0.0; 4])
}

/// Whether `level` repeats along both axes with power-of-two sides, so that a texel index
/// wraps by a mask.
#[inline(always)]
fn repeats_pow2(level: &Level, mode: Wraps) -> bool {
    mode.u == Wrap::Repeat
        && mode.v == Wrap::Repeat
        && level.width.is_power_of_two()
        && level.height.is_power_of_two()
}

/// GL NEAREST in one level.
#[inline(always)]
pub fn nearest(level: &Level, u: f32, v: f32, mode: impl Into<Wraps>) -> [f32; 4] {
    let mode = mode.into();
    if repeats_pow2(level, mode) && u.abs() < 4_194_304.0 && v.abs() < 4_194_304.0 {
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
    if repeats_pow2(level, mode)
        && let Some(c) = bilinear_repeat_pow2(level, u, v)
    {
        return c;
    }
    bilinear_any(level, u, v, mode)
}

/// [`bilinear`] for any wrap modes and level sizes.
#[inline]
pub(super) fn bilinear_any(level: &Level, u: f32, v: f32, mode: Wraps) -> [f32; 4] {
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
pub(super) const MAGIC: f32 = 12_582_912.0;

/// `⌊x⌋` for `|x| < 2²²` in four float instructions (no integer conversion).
#[inline(always)]
pub(in crate::texture) fn floor_small(x: f32) -> f32 {
    let r = (x + MAGIC) - MAGIC;
    if r > x { r - 1.0 } else { r }
}

/// The integer value of a whole `f32` `k` with `|k| ≤ 2²²`, from the bits of `k + MAGIC`.
#[inline(always)]
pub(in crate::texture) fn int_small(k: f32) -> i32 {
    (k + MAGIC).to_bits() as i32 - MAGIC.to_bits() as i32
}

/// [`bilinear`] for the common case of `repeat` on both axes of a level whose sides are powers
/// of two (and coordinates under 2²² in magnitude, else the general path): see
/// [`MaskedLevel::bilinear`].
#[inline(always)]
pub(super) fn bilinear_repeat_pow2(level: &Level, u: f32, v: f32) -> Option<[f32; 4]> {
    if !(u.abs() < 4_194_304.0 && v.abs() < 4_194_304.0) {
        return None;
    }
    Some(MaskedLevel::new(level)?.bilinear(u, v).to_array())
}

/// A level addressed by masks: power-of-two sides read with `repeat` on both axes, holding
/// exactly `w·h` texels (checked once, when made), so a lookup needs no wrap, range or bounds
/// test of its own.
#[derive(Clone, Copy)]
pub(super) struct MaskedLevel<'a> {
    pub(super) texels: &'a [[f32; 4]],
    pub(super) w: u32,
    pub(super) h: u32,
    /// `w` and `h` as floats.
    pub(super) size: Vec2,
    /// `w − 1` and `h − 1`.
    pub(super) mask: [i32; 2],
    /// `log2 w`: a row's first texel is `row << shift`.
    pub(super) shift: u32,
}

impl<'a> MaskedLevel<'a> {
    /// `None` unless both sides are powers of two and the level is consistent.
    #[inline(always)]
    pub(super) fn new(level: &'a Level) -> Option<Self> {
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
    pub(super) fn bilinear(&self, u: f32, v: f32) -> Vec4 {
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
pub(super) fn bilinear_pair(a: &MaskedLevel<'_>, b: &MaskedLevel<'_>, u: f32, v: f32) -> (Vec4, Vec4) {
    (a.bilinear(u, v), b.bilinear(u, v))
}

/// [`MaskedLevel::bilinear`] at `(u, v)` in two levels at once (the two of a trilinear lookup;
/// the same level twice for one), with SSE2 (part of x86-64): both levels' `x` and `y` in one
/// register through the floors, fractions, masks and row offsets, then the eight fetches and
/// the three lerps per level as [`MaskedLevel::bilinear`] does them, so the same values.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) fn bilinear_pair(a: &MaskedLevel<'_>, b: &MaskedLevel<'_>, u: f32, v: f32) -> (Vec4, Vec4) {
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
pub(super) struct MaskedChain<'a> {
    /// Levels `0..count`, each with its size over level 0's per axis (the rest unused).
    pub(super) levels: [(MaskedLevel<'a>, Vec2); MaskedChain::MAX_LEVELS],
    /// Levels resolved so far.
    pub(super) count: usize,
    /// Level 0's size.
    pub(super) size: Vec2,
    /// The last level lookups may use ([`Texture::level_count`] − 1).
    pub(super) last: usize,
}

impl<'a> MaskedChain<'a> {
    /// Most levels a chain holds: a side of 2¹⁵ (a texture with more levels takes the general
    /// path; decoded maps are at most [`crate::Limits::max_map_side`] = 8192).
    pub(super) const MAX_LEVELS: usize = 16;

    /// Level 0 resolved, `None` if it cannot be addressed by masks.
    #[inline]
    pub(super) fn new(t: &'a Texture) -> Option<Self> {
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
    pub(super) fn resolve(&mut self, t: &'a Texture, k: usize) -> bool {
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

/// A texture's 15-bit copy ([`crate::texture::fixed`]) for a batch of trilinear lookups with
/// `repeat`: the copy holding the levels resolved so far (level 0 at first, the whole chain once
/// a lookup is minified), with the constants of the level of detail.
pub(super) struct FixedChain<'a> {
    pub(super) fixed: &'a Fixed,
    /// Level 0's size.
    pub(super) size: Vec2,
    /// The last level lookups may use ([`Texture::level_count`] − 1).
    pub(super) last: usize,
}

impl<'a> FixedChain<'a> {
    /// `None` unless `t` has a 15-bit copy.
    #[inline]
    pub(super) fn new(t: &'a Texture) -> Option<Self> {
        let fixed = t.fixed(0)?;
        let l0 = fixed.levels[0];
        let last = t.level_count().saturating_sub(1);
        (last < crate::texture::fixed::MAX_LEVELS).then(|| FixedChain {
            fixed,
            size: Vec2::new(l0.w as f32, l0.h as f32),
            last,
        })
    }

    /// Makes the copy hold level `k` (at most `last`); false if it cannot.
    #[inline]
    pub(super) fn resolve(&mut self, t: &'a Texture, k: usize) -> bool {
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

impl Texture {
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

    /// One lookup of [`Texture::trilinear_many`] through `chain` (resolving levels as needed),
    /// or through the general path when the coordinates are too large for the masked one or a
    /// level cannot be addressed by masks.
    #[inline(always)]
    pub(super) fn trilinear_masked<'a>(&'a self, chain: &mut MaskedChain<'a>, l: Lookup) -> [f32; 4] {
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
    pub(super) fn trilinear_fixed<'a>(&'a self, chain: &mut FixedChain<'a>, l: Lookup) -> [f32; 4] {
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
}
