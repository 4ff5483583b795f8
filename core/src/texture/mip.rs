//! Mip chains: level 0 box-filtered down to 1×1, or an explicit chain checked level by level.
//!
//! Takes level 0 of a [`Texture`] (linear light, straight alpha); gives levels 1..n with the sizes
//! OpenGL uses: each side is `max(1, ⌊side / 2⌋)`, so a 5×3 map has levels 5×3, 2×1, 1×1.
//!
//! **The filter** is the exact box filter over each destination texel's area, in linear light,
//! separably along x and then y. Along an even side that is the 2-tap box (½, ½) — the 2×2 box of
//! the peers' chain `L[k+1] = (a+b+c+d+2) >> 2` without the 8-bit rounding. Along an odd side of
//! `2n + 1` texels (n ≥ 1) halved to `n`, destination texel `i` covers `(2n + 1)/n` source texels
//! and takes three of them, weighted by how much of each it covers:
//! `(n − i, n, i + 1) / (2n + 1)` for source texels `2i, 2i + 1, 2i + 2` (for 3 → 1, ⅓ each; for
//! 5 → 2, (0.4, 0.4, 0.2) and (0.2, 0.4, 0.4)). The odd texel is thus folded into its neighbours
//! rather than dropped or given to one side, every source texel carries the same total weight, and
//! so every level — the last 1×1 in particular — has exactly the mean of level 0 (up to `f32`
//! rounding). A side that is already 1 is copied.
//!
//! Alpha is filtered like the colour channels (straight, as GL's `glGenerateMipmap` does); maps
//! with transparent texels of a different colour may show that colour at a distance.

use super::{Level, Texture};
use crate::error::{DecodeErrorKind, Error, Result};

/// The side of the next mip level: `max(1, ⌊side / 2⌋)` (GL).
#[inline]
pub fn next_side(side: u32) -> u32 {
    (side / 2).max(1)
}

/// Source texels and weights of destination texel `i` along an axis from `src` to `next_side(src)`.
#[inline]
fn taps(src: u32, i: u32) -> ([(usize, f32); 3], usize) {
    let i = i as usize;
    if src <= 1 {
        ([(i, 1.0), (0, 0.0), (0, 0.0)], 1)
    } else if src.is_multiple_of(2) {
        ([(2 * i, 0.5), (2 * i + 1, 0.5), (0, 0.0)], 2)
    } else {
        let n = (src / 2) as f32;
        let d = src as f32;
        let fi = i as f32;
        ([(2 * i, (n - fi) / d), (2 * i + 1, n / d), (2 * i + 2, (fi + 1.0) / d)], 3)
    }
}

/// The next level of `src`: the box filter described in the module documentation.
///
/// Texels missing from an inconsistent level (fewer than `width * height`) read as transparent
/// black; nothing panics.
pub fn downsample(src: &Level) -> Level {
    let (sw, sh) = (src.width.max(1), src.height.max(1));
    let (dw, dh) = (next_side(sw), next_side(sh));
    let get = |x: usize, y: usize| src.texels.get(y * sw as usize + x).copied().unwrap_or([0.0; 4]);
    // Along x: dw × sh.
    let mut rows = Vec::with_capacity(dw as usize * sh as usize);
    for y in 0..sh as usize {
        for x in 0..dw {
            let (t, n) = taps(sw, x);
            let mut acc = [0.0f32; 4];
            for &(sx, w) in &t[..n] {
                let p = get(sx, y);
                for c in 0..4 {
                    acc[c] += w * p[c];
                }
            }
            rows.push(acc);
        }
    }
    // Along y: dw × dh.
    let mut texels = Vec::with_capacity(dw as usize * dh as usize);
    for y in 0..dh {
        let (t, n) = taps(sh, y);
        for x in 0..dw as usize {
            let mut acc = [0.0f32; 4];
            for &(sy, w) in &t[..n] {
                let p = rows[sy * dw as usize + x];
                for c in 0..4 {
                    acc[c] += w * p[c];
                }
            }
            texels.push(acc);
        }
    }
    Level { width: dw, height: dh, texels }
}

impl Texture {
    /// Builds the mip chain from level 0 down to 1×1, replacing any levels beyond level 0, and
    /// returns the number of levels in the chain, level 0 included (`1 + ⌊log2 max(w, h)⌋`;
    /// 0 for a texture without levels).
    ///
    /// The chain costs a third more memory than level 0.
    pub fn build_mips(&mut self) -> usize {
        self.forget_copies();
        self.levels.truncate(1);
        while let Some(last) = self.levels.last() {
            if last.width <= 1 && last.height <= 1 {
                break;
            }
            let next = downsample(last);
            self.levels.push(next);
        }
        self.levels.len()
    }

    /// A texture from an explicit chain (uploaded or built elsewhere, e.g. a peer's 8-bit
    /// `(a+b+c+d+2) >> 2` chain converted to floats).
    ///
    /// Level 0 may have any size of at least 1×1; each further level must be exactly
    /// `max(1, ⌊w/2⌋) × max(1, ⌊h/2⌋)` of the one before, and hold that many texels. The chain may
    /// stop early (as GL's `TEXTURE_MAX_LEVEL` allows) but not continue past 1×1. A broken chain is
    /// a [`DecodeErrorKind::Malformed`] error for the asset "mip chain" naming the level.
    pub fn from_levels(levels: Vec<Level>) -> Result<Texture> {
        let bad = |msg: String| Error::decode("mip chain", DecodeErrorKind::Malformed, msg);
        let Some(first) = levels.first() else {
            return Err(bad("has no levels".into()));
        };
        for (k, level) in levels.iter().enumerate() {
            if !level.is_consistent() {
                return Err(bad(format!(
                    "level {k} is {}×{} but holds {} texels",
                    level.width,
                    level.height,
                    level.texels.len()
                )));
            }
            if k > 0 {
                let prev = &levels[k - 1];
                if prev.width == 1 && prev.height == 1 {
                    return Err(bad(format!("level {k} follows a 1×1 level")));
                }
                let want = (next_side(prev.width), next_side(prev.height));
                if (level.width, level.height) != want {
                    return Err(bad(format!(
                        "level {k} is {}×{}, expected {}×{} (half of level {}, rounded down)",
                        level.width,
                        level.height,
                        want.0,
                        want.1,
                        k - 1
                    )));
                }
            }
        }
        Ok(Texture::with_levels(first.width, first.height, levels))
    }
}

/// The slope map of a height map's level 0: each texel holds the height's derivatives along
/// `u` and `v` (per unit of texture coordinate, central differences of the first channel over
/// the two neighbours, wrapped by `wraps`) in its first two channels, alpha 1. A non-finite
/// height counts as 0. Mip-mapped like any map, its levels are the mean slopes over their
/// texels: the slopes of the box-filtered heights, so a minified bump map flattens rather than
/// aliases.
pub fn slopes(height: &Level, wraps: crate::texture::sample::Wraps) -> Level {
    let (w, h) = (height.width.max(1), height.height.max(1));
    let at = |x: i64, y: i64| {
        let (x, y) = (super::wrap(x, w, wraps.u), super::wrap(y, h, wraps.v));
        let v = height.texels.get(y as usize * w as usize + x as usize).map_or(0.0, |t| t[0]);
        if v.is_finite() { v } else { 0.0 }
    };
    let mut texels = Vec::with_capacity(w as usize * h as usize);
    for j in 0..i64::from(h) {
        for i in 0..i64::from(w) {
            let du = (at(i + 1, j) - at(i - 1, j)) * 0.5 * w as f32;
            let dv = (at(i, j + 1) - at(i, j - 1)) * 0.5 * h as f32;
            texels.push([du, dv, 0.0, 1.0]);
        }
    }
    Level { width: w, height: h, texels }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey(width: u32, height: u32, v: impl Fn(u32, u32) -> f32) -> Texture {
        let mut texels = Vec::new();
        for y in 0..height {
            for x in 0..width {
                let g = v(x, y);
                texels.push([g, g * 0.5, 1.0 - g, 1.0]);
            }
        }
        Texture::from_texels(width, height, texels).unwrap()
    }

    fn mean(t: &Texture) -> [f32; 4] {
        let l = &t.levels[0];
        let mut m = [0.0f64; 4];
        for p in &l.texels {
            for c in 0..4 {
                m[c] += f64::from(p[c]);
            }
        }
        m.map(|s| (s / l.texels.len() as f64) as f32)
    }

    fn close(a: [f32; 4], b: [f32; 4], tol: f32) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= tol)
    }

    #[test]
    fn four_by_four_is_the_2x2_box_down_to_the_mean() {
        let mut t = grey(4, 4, |x, y| (x + 4 * y) as f32 / 15.0);
        assert_eq!(t.build_mips(), 3);
        let l1 = &t.levels[1];
        assert_eq!((l1.width, l1.height), (2, 2));
        // Texel (0, 0) of level 1 averages level-0 texels 0, 1, 4, 5: (0+1+4+5)/4/15.
        assert!((l1.texel(0, 0)[0] - 2.5 / 15.0).abs() < 1e-6);
        assert!((l1.texel(1, 1)[0] - (10.0 + 11.0 + 14.0 + 15.0) / 4.0 / 15.0).abs() < 1e-6);
        let last = &t.levels[2];
        assert_eq!((last.width, last.height), (1, 1));
        assert!(close(last.texels[0], mean(&t), 1e-6), "{:?} vs {:?}", last.texels[0], mean(&t));
        assert!((last.texels[0][0] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn odd_sides_fold_the_odd_texel_in_and_keep_the_mean() {
        // 3×1: one level below, 1×1, weights ⅓ each.
        let mut t = grey(3, 1, |x, _| [0.0, 0.3, 0.9][x as usize]);
        assert_eq!(t.build_mips(), 2);
        assert!((t.levels[1].texels[0][0] - 0.4).abs() < 1e-6);

        // 5×3 → 2×1 → 1×1 (GL's floor sizes).
        let mut t = grey(5, 3, |x, y| ((x * 7 + y * 3) % 5) as f32 / 4.0);
        assert_eq!(t.build_mips(), 3);
        let sizes: Vec<_> = t.levels.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sizes, [(5, 3), (2, 1), (1, 1)]);
        // Hand-computed texel (0, 0) of level 1: x weights (0.4, 0.4, 0.2), y weights ⅓ each.
        let v = |x: u32, y: u32| ((x * 7 + y * 3) % 5) as f32 / 4.0;
        let mut want = 0.0;
        for y in 0..3 {
            want += (0.4 * v(0, y) + 0.4 * v(1, y) + 0.2 * v(2, y)) / 3.0;
        }
        assert!((t.levels[1].texels[0][0] - want).abs() < 1e-6);
        assert!(close(t.levels[2].texels[0], mean(&t), 1e-6));

        // Many odd and mixed sizes: the last level is the mean of level 0.
        for (w, h) in [(7, 7), (9, 2), (1, 13), (6, 5), (31, 17)] {
            let mut t = grey(w, h, |x, y| ((x * 31 + y * 17) % 11) as f32 / 10.0);
            let n = t.build_mips();
            assert_eq!(n as u32, 1 + 31 - w.max(h).leading_zeros(), "{w}×{h}");
            let last = t.levels.last().unwrap();
            assert_eq!((last.width, last.height), (1, 1));
            assert!(close(last.texels[0], mean(&t), 1e-5), "{w}×{h}");
        }
    }

    #[test]
    fn one_by_one_has_one_level_and_rebuilding_replaces_the_chain() {
        let mut t = grey(1, 1, |_, _| 0.25);
        assert_eq!(t.build_mips(), 1);
        let mut t = grey(8, 2, |x, _| x as f32);
        assert_eq!(t.build_mips(), 4);
        assert_eq!(t.build_mips(), 4);
        let sizes: Vec<_> = t.levels.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sizes, [(8, 2), (4, 1), (2, 1), (1, 1)]);
        assert!((t.levels[3].texels[0][0] - 3.5).abs() < 1e-6);
    }

    #[test]
    fn explicit_chains_must_halve() {
        let mut built = grey(5, 3, |x, y| (x + y) as f32);
        built.build_mips();
        let ok = Texture::from_levels(built.levels.clone()).unwrap();
        assert_eq!(ok, built);
        // Truncated chains are allowed.
        assert_eq!(Texture::from_levels(built.levels[..2].to_vec()).unwrap().levels.len(), 2);

        let err = |levels: Vec<Level>| match Texture::from_levels(levels) {
            Err(Error::Decode { kind: DecodeErrorKind::Malformed, message, .. }) => message,
            other => panic!("expected a malformed chain, got {other:?}"),
        };
        assert!(err(vec![]).contains("no levels"));
        let mut wrong = built.levels.clone();
        wrong[1] = Level::filled(3, 1, [0.0; 4]);
        assert!(err(wrong).contains("level 1 is 3×1, expected 2×1"));
        let mut short = built.levels.clone();
        short[2].texels.clear();
        assert!(err(short).contains("level 2 is 1×1 but holds 0 texels"));
        let mut long = built.levels.clone();
        long.push(Level::filled(1, 1, [0.0; 4]));
        assert!(err(long).contains("follows a 1×1"));
        assert!(err(vec![Level::filled(0, 4, [0.0; 4])]).contains("level 0 is 0×4"));
    }

    #[test]
    fn inconsistent_levels_do_not_panic() {
        let mut t = Texture::with_levels(4, 4, vec![Level { width: 4, height: 4, texels: vec![] }]);
        assert_eq!(t.build_mips(), 3);
        assert_eq!(t.levels[2].texels, [[0.0; 4]]);
        let mut empty = Texture::with_levels(0, 0, vec![]);
        assert_eq!(empty.build_mips(), 0);
    }
}
