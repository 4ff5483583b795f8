//! Area probes: the exact mean of a level's nearest-texel reconstruction over an axis-aligned box.
//!
//! Takes a level (or a texture, which picks the level where the box is about a texel), a centre
//! `uv` and the box's sides in texels; gives linear RGBA with straight alpha. The anisotropic
//! filter ([`super::footprint`]) is made of these probes: [`ProbeBox`] is one footprint's box in
//! the level it reads, [`AreaLevel`] that level, and `probes_2x2_masked` the probes of a whole
//! footprint when the boxes fit in 2 × 2 texels of a mask-addressed level.

use glam::{Vec2, Vec4};

use super::Wraps;
use super::gl::{MAGIC, MaskedLevel, floor, floor_small, int_small};
use crate::texture::wrap::{Wrap, reduce, wrap};
use crate::texture::{Level, Texture};

/// `⌈log2 x⌉` for `x > 1` from the bits (exact: the exponent, plus one unless the mantissa is
/// 1); 0 for `x ≤ 1` or NaN (magnification), a large value for `∞` (the caller clamps it).
#[inline(always)]
pub(super) fn ceil_log2(x: f32) -> usize {
    if x.is_nan() || x <= 1.0 {
        return 0;
    }
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xff) as usize - 127;
    e + usize::from(bits & 0x007f_ffff != 0)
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
pub(super) struct ProbeBox {
    ext: Vec2,
    /// This level's size over level 0's, per axis.
    scale: Vec2,
    /// `e_x·e_y` (a side of 0 counting as 1, as in [`overlap`]): the fast path's weights are
    /// the box's lengths over each texel, normalised by this once.
    area: f32,
}

impl ProbeBox {
    #[inline(always)]
    pub(super) fn new(ext: Vec2, scale: Vec2) -> Self {
        let side = |e: f32| if e <= 1e-6 { 1.0 } else { e };
        ProbeBox { ext, scale, area: side(ext.x) * side(ext.y) }
    }

    /// Both sides at most one texel, so the box overlaps at most 2 × 2 texels.
    #[inline(always)]
    pub(super) fn small(&self) -> bool {
        self.ext.x <= 1.0 && self.ext.y <= 1.0
    }
}

/// The level one footprint's area probes read ([`Texture::area_mip`]), chosen once per
/// lookup, with their box; `masked` when the level is addressed by masks.
#[derive(Clone, Copy)]
pub(super) struct AreaLevel<'a> {
    level: &'a Level,
    pub(super) masked: Option<MaskedLevel<'a>>,
    pub(super) probe: ProbeBox,
}

impl AreaLevel<'_> {
    #[inline(always)]
    pub(super) fn at(&self, uv: Vec2, mode: Wraps) -> Vec4 {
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
pub(super) fn probes_2x2_masked_scalar(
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
pub(super) fn probes_2x2_masked(
    level: MaskedLevel<'_>,
    b: &ProbeBox,
    uv: Vec2,
    axis0: Vec2,
    n: u32,
    step: f32,
) -> Vec4 {
    probes_2x2_masked_scalar(level, b, uv, axis0, n, step)
}

/// [`probes_2x2_masked_scalar`] with SSE2 (part of x86-64): a probe's `x` and `y` in one
/// register through [`overlap_lengths`]' arithmetic (the same operations, so the same values).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(super) fn probes_2x2_masked(
    level: MaskedLevel<'_>,
    b: &ProbeBox,
    uv: Vec2,
    axis0: Vec2,
    n: u32,
    step: f32,
) -> Vec4 {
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
    pub(super) fn area_plan(&self, ext0: Vec2, mode: Wraps, fast: bool) -> Option<AreaLevel<'_>> {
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
}
