//! 15-bit texels for the trilinear filter of maps whose values all lie in `[0, 1]`.
//!
//! A trilinear lookup reads eight texels and blends them with seven lerps. On floats that is
//! 128 bytes of texels and seven 4-wide float lerps a lookup; here a texel is four `u16` holding
//! `round(x · 32767)` (8 bytes), and the lerps are 16-bit integer ones,
//! `a + round((b − a) · w / 2¹⁵)` with the weight `w` in `0..2¹⁵` (what x86's `pmulhrsw` computes,
//! so eight 16-bit lanes blend two texels in one instruction). That is how GPUs filter 8-bit
//! textures, with twice their precision: the texel step is 1/32767 and a weight's step 2⁻¹⁵, so
//! a lookup is within about 2·10⁻⁴ of the float filter's value (the tests bound it), under a
//! twentieth of an 8-bit output step (and under a tenth of one at the darkest sRGB codes, where
//! the encoding's slope is steepest).
//!
//! **Which maps:** those whose given levels all hold values in `[0, 1]` (every 8- and 16-bit PNG
//! or JPEG, every procedural map; not an EXR with values above 1), whose levels all have
//! power-of-two sides (the masked addressing of `sample`), sampled with `repeat` on both axes.
//! The decision depends only on the map, never on which lookups came first, so images stay the
//! same whatever the thread count. Other maps keep the float filter.
//!
//! **What it costs:** the copy is made when a trilinear lookup first reads the map: level 0 alone
//! while no lookup is minified, the whole chain (a second copy, level 0 included, so that every
//! level is one array with one base) once one is. At most 8 + 8·4/3 bytes a texel
//! of level 0 next to the floats' 16·4/3 (and a repeated row and column per level).

use super::Level;

/// The largest texel value: `1.0` is stored as this.
pub(crate) const ONE: i32 = 32767;

/// What one texel step is as a float (`q as f32 * SCALE`).
pub(crate) const SCALE: f32 = 1.0 / ONE as f32;

/// Most levels a copy holds (as [`super::sample`]'s masked chains).
pub(crate) const MAX_LEVELS: usize = 16;

/// Where one level lies in [`Fixed::texels`] and how it is addressed.
///
/// A level of `w × h` texels is stored as `(w + 1) × (h + 1)`: column `w` repeats column 0 and
/// row `h` repeats row 0, so the 2 × 2 texels of a bilinear lookup are always two pairs of
/// neighbours, `i, i + 1` and `i + stride, i + stride + 1`, however the `repeat` wrap falls:
/// two 16-byte reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct FixedLevel {
    /// Index of its first texel.
    pub offset: u32,
    /// Width and height, powers of two.
    pub w: u32,
    pub h: u32,
    /// Texels per stored row, `w + 1`.
    pub stride: u32,
}

/// The 15-bit copy of some of a texture's levels, from level 0 on, in one array.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Fixed {
    /// Every level's texels, level after level (each with its repeated column and row, see
    /// [`FixedLevel`]), RGBA in `0..=ONE`.
    pub texels: Vec<[u16; 4]>,
    /// The levels held, from level 0 on (at least one).
    pub levels: Vec<FixedLevel>,
    /// The same per level as 32-bit lanes for vector table lookups, made once here rather than
    /// by every batch of lookups: width and height as floats, then `w − 1`, `h − 1`, `stride`
    /// and `offset` as integers (their bits in the `f32`s); unused levels zero.
    pub tables: [[f32; MAX_LEVELS]; 6],
}

/// `x ∈ [0, 1]` (clamped) to `0..=ONE`, rounded to nearest.
#[inline]
fn quantize(x: f32) -> u16 {
    (x.clamp(0.0, 1.0) * ONE as f32 + 0.5) as u16
}

/// A weight `a ∈ [0, 1]` in `0..2¹⁵` (truncated; 1 itself, which `x − ⌊x⌋` can round to, is the
/// largest weight below it).
#[inline(always)]
pub(crate) fn weight(a: f32) -> i32 {
    ((a * 32768.0) as i32).min(ONE)
}

/// `a + round((b − a) · w / 2¹⁵)` as `pmulhrsw` rounds it: `a`, `b` in `0..=ONE`, `w` in
/// `0..=ONE`. The result lies between `a` and `b`.
#[inline(always)]
pub(crate) fn lerp(a: i32, b: i32, w: i32) -> i32 {
    a + (((((b - a) * w) >> 14) + 1) >> 1)
}

impl Fixed {
    /// The copy of `given` (the texture's own levels) followed by `built` (levels made from
    /// them by the box filter): `None` unless every given value is in `[0, 1]` and every level
    /// is consistent with power-of-two sides. Built levels are clamped into `[0, 1]` (a box
    /// average of values in range is in range up to rounding).
    pub fn new(given: &[Level], built: &[Level]) -> Option<Fixed> {
        if given.is_empty() || given.len() + built.len() > MAX_LEVELS {
            return None;
        }
        let in_range = |l: &Level| l.texels.iter().all(|t| t.iter().all(|c| (0.0..=1.0).contains(c)));
        if !given.iter().all(in_range) {
            return None;
        }
        let mut levels = Vec::with_capacity(given.len() + built.len());
        let mut total = 0u64;
        for l in given.iter().chain(built) {
            if !(l.is_consistent() && l.width.is_power_of_two() && l.height.is_power_of_two()) {
                return None;
            }
            let (w, h) = (l.width, l.height);
            levels.push(FixedLevel { offset: total as u32, w, h, stride: w + 1 });
            total += u64::from(w + 1) * u64::from(h + 1);
            // Texel indices (and 8-byte offsets) stay well inside `i32`.
            if total >= 1 << 28 {
                return None;
            }
        }
        let mut texels = Vec::with_capacity(total as usize);
        for l in given.iter().chain(built) {
            let (w, h) = (l.width as usize, l.height as usize);
            for y in 0..=h {
                let row = &l.texels[y % h * w..][..w];
                texels.extend(row.iter().chain(&row[..1]).map(|t| t.map(quantize)));
            }
        }
        let mut tables = [[0f32; MAX_LEVELS]; 6];
        for (k, l) in levels.iter().enumerate() {
            tables[0][k] = l.w as f32;
            tables[1][k] = l.h as f32;
            tables[2][k] = f32::from_bits(l.w - 1);
            tables[3][k] = f32::from_bits(l.h - 1);
            tables[4][k] = f32::from_bits(l.stride);
            tables[5][k] = f32::from_bits(l.offset);
        }
        Some(Fixed { texels, levels, tables })
    }

    /// GL LINEAR in level `k` at `(u, v)` (`|u|, |v| < 2²²`), as [`super::sample`]'s masked
    /// float lookup addresses it, blended in 15 bits (each column along y, then the two
    /// columns along x): RGBA in `0..=ONE`.
    #[inline(always)]
    pub fn bilinear(&self, k: usize, u: f32, v: f32) -> [i32; 4] {
        use super::sample::{floor_small, int_small};
        let l = self.levels[k];
        let x = (u - floor_small(u)) * l.w as f32 - 0.5;
        let y = (v - floor_small(v)) * l.h as f32 - 0.5;
        let (fx, fy) = (floor_small(x), floor_small(y));
        let (wx, wy) = (weight(x - fx), weight(y - fy));
        let (ix, iy) = (int_small(fx), int_small(fy));
        let (c0, r0) = ((ix & (l.w as i32 - 1)) as u32, (iy & (l.h as i32 - 1)) as u32);
        let i = (l.offset + r0 * l.stride + c0) as usize;
        let at = |i: usize| self.texels[i].map(i32::from);
        let (p, q) = (at(i), at(i + 1));
        let (r, s) = (at(i + l.stride as usize), at(i + l.stride as usize + 1));
        std::array::from_fn(|c| lerp(lerp(p[c], r[c], wy), lerp(q[c], s[c], wy), wx))
    }

    /// A trilinear lookup: levels `k` and `top` blended by `t` (`top = k` or `k + 1`), as floats.
    #[inline(always)]
    pub fn trilinear(&self, k: usize, top: usize, t: f32, u: f32, v: f32) -> [f32; 4] {
        let near = self.bilinear(k, u, v);
        let c = if t > 0.0 {
            let (far, w) = (self.bilinear(top, u, v), weight(t));
            std::array::from_fn(|c| lerp(near[c], far[c], w))
        } else {
            near
        };
        c.map(|q| q as f32 * SCALE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lerp_is_pmulhrsw_rounding_and_stays_between_its_ends() {
        for (a, b) in [(0, ONE), (ONE, 0), (123, 4567), (30000, 2), (7, 7)] {
            for w in [0, 1, 2, 16383, 16384, 16385, 32766, ONE] {
                let got = lerp(a, b, w);
                assert!(got >= a.min(b) && got <= a.max(b), "{a} {b} {w}: {got}");
                // Exact value a + (b − a)·w/2¹⁵, rounded half up: within ½.
                let exact = a as f64 + (b - a) as f64 * w as f64 / 32768.0;
                assert!((got as f64 - exact).abs() <= 0.5, "{a} {b} {w}: {got} vs {exact}");
            }
        }
        assert_eq!(lerp(10, 20, 0), 10);
        assert_eq!(weight(1.0), ONE);
        assert_eq!(weight(0.5), 16384);
        assert_eq!(quantize(1.0), ONE as u16);
        assert_eq!(quantize(-3.0), 0);
    }

    #[test]
    fn only_maps_in_range_with_power_of_two_levels_get_a_copy() {
        let level = |w: u32, h: u32, x: f32| Level::filled(w, h, [x, 0.0, 1.0, 1.0]);
        assert!(Fixed::new(&[level(4, 2, 0.5)], &[]).is_some());
        assert!(Fixed::new(&[level(4, 2, 1.5)], &[]).is_none(), "HDR");
        assert!(Fixed::new(&[level(4, 2, f32::NAN)], &[]).is_none());
        assert!(Fixed::new(&[level(3, 2, 0.5)], &[]).is_none(), "not a power of two");
        // A built level a rounding past 1 is clamped, not refused.
        let f = Fixed::new(&[level(4, 2, 1.0)], &[level(2, 1, 1.000_000_1)]).unwrap();
        assert_eq!(f.levels[1], FixedLevel { offset: 15, w: 2, h: 1, stride: 3 });
        assert_eq!(f.texels.len(), 15 + 6);
        assert!(f.texels.iter().all(|t| t[0] == ONE as u16));
        // The repeated column and row: a 2×2 level of values 0, 1/3, 2/3, 1 is stored 3×3.
        let ramp = Level { width: 2, height: 2, texels: [0.0, 1.0, 2.0, 3.0].map(|x| [x / 3.0; 4]).to_vec() };
        let f = Fixed::new(&[ramp], &[]).unwrap();
        let stored: Vec<u16> = f.texels.iter().map(|t| t[0]).collect();
        let q = |x: f32| quantize(x / 3.0);
        assert_eq!(stored, [q(0.0), q(1.0), q(0.0), q(2.0), q(3.0), q(2.0), q(0.0), q(1.0), q(0.0)]);
        // Which makes the lookup between texel centres (1, 1) and (0, 0) wrap as `repeat` does:
        // at the corner (0, 0) of the texture, the mean of all four.
        let c = f.bilinear(0, 0.0, 0.0)[0];
        assert!((c - (q(0.0) as i32 + q(1.0) as i32 + q(2.0) as i32 + q(3.0) as i32) / 4).abs() <= 1, "{c}");
    }
}
