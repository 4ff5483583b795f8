//! Texel addressing: an integer texel coordinate, possibly outside the level, to one inside it.
//!
//! Takes a texel index along one axis (any `i64`, negative included) and the level's side; gives
//! an index in `0..size`. The semantics are OpenGL's (4.6 core, §8.14.2, table 8.20):
//!
//! * `repeat` (REPEAT): `i mod size`, with the mathematical (Euclidean) modulo, so −1 → size − 1.
//! * `clamp` (CLAMP_TO_EDGE): `clamp(i, 0, size − 1)`.
//! * `mirror` (MIRRORED_REPEAT): `(size − 1) − mirror((i mod 2·size) − size)` with
//!   `mirror(a) = a ≥ 0 ? a : −(1 + a)`: the tile is repeated, every other copy flipped, and the
//!   edge texels are doubled at each seam (… 1 0 | 0 1 2 3 | 3 2 …), so −1 → 0 and −2 → 1.

/// What lies outside a level: how a texel index past its edge is brought back into it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wrap {
    /// GL's REPEAT: the level tiles.
    #[default]
    Repeat,
    /// GL's CLAMP_TO_EDGE: the edge texels extend.
    Clamp,
    /// GL's MIRRORED_REPEAT: the level tiles, every other copy flipped.
    Mirror,
}

/// The texel index that `coord` addresses along an axis of `size` texels under `mode`.
///
/// Never panics: `size == 0` gives 0 (there is no texel; the caller's fetch sees an empty level),
/// and every `i64` is accepted, `i64::MIN` and `i64::MAX` included.
#[inline]
pub fn wrap(coord: i64, size: u32, mode: Wrap) -> u32 {
    let s = i64::from(size);
    // Inside the level every mode is the identity: the common case, without a division.
    if (0..s).contains(&coord) {
        return coord as u32;
    }
    if size == 0 {
        return 0;
    }
    // Coordinates within one period of the level (what reduced coordinates and filter
    // neighbours give) wrap by one addition; only far ones pay for the division.
    let modulo = |c: i64, m: i64| {
        if (0..m).contains(&c) {
            c
        } else if (-m..0).contains(&c) {
            c + m
        } else if (m..2 * m).contains(&c) {
            c - m
        } else {
            c.rem_euclid(m)
        }
    };
    match mode {
        Wrap::Repeat => modulo(coord, s) as u32,
        Wrap::Clamp => coord.clamp(0, s - 1) as u32,
        Wrap::Mirror => {
            // (i mod 2s) in 0..2s: the first half is the tile, the second its reflection. This is
            // GL's formula unfolded: (s − 1) − mirror(t − s) = t for t < s, 2s − 1 − t otherwise.
            let t = modulo(coord, 2 * s);
            (if t < s { t } else { 2 * s - 1 - t }) as u32
        }
    }
}

/// Reduces a texture coordinate by whole periods of the wrap mode before it is scaled to texels,
/// so that far-away repeats keep the precision of the first one (an `f32` `u` of 50 scaled by
/// 1024 texels would otherwise lose 6 bits of the fraction).
///
/// `repeat` has period 1 and `mirror` period 2 in `uv`; `u − ⌊u⌋` (into `[0, 1)`, so the texel
/// index needs no wrapping) and `u − 2·⌊u/2⌋` are computed without rounding for every
/// `|u| < 2²³` except tiny negative `u`, which rounds to the period itself: still the same texel
/// after integer wrapping. `clamp` is not periodic: `u`
/// is only bounded to ±4 (past which every lookup is an edge texel) so that scaling cannot
/// overflow the integer texel index; ±∞ clamps to the edge. NaN gives 0, and so does ±∞ under
/// `repeat` and `mirror`: no non-finite coordinate reaches the sampler's arithmetic.
#[inline]
pub(crate) fn reduce(u: f32, mode: Wrap) -> f32 {
    if u.is_nan() {
        return 0.0;
    }
    match mode {
        // ⌊u/2⌋ by truncation where that is exact and cheap (no library call on baseline x86-64).
        // `repeat` by its own period 1, so the texel index lands in the level (no wrapping).
        Wrap::Repeat if u.abs() < 8_388_608.0 => {
            let t = u as i32 as f32;
            u - if t > u { t - 1.0 } else { t }
        }
        Wrap::Mirror if u.abs() < 8_388_608.0 => {
            let h = u * 0.5;
            let t = h as i32 as f32;
            u - 2.0 * if t > h { t - 1.0 } else { t }
        }
        Wrap::Repeat | Wrap::Mirror if u.is_finite() => u - 2.0 * (u * 0.5).floor(),
        Wrap::Repeat | Wrap::Mirror => 0.0,
        Wrap::Clamp => u.clamp(-4.0, 4.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GL's MIRRORED_REPEAT written exactly as the specification does, to check the unfolded form.
    fn gl_mirrored_repeat(i: i64, size: i64) -> i64 {
        let mirror = |a: i64| if a >= 0 { a } else { -(1 + a) };
        (size - 1) - mirror(i.rem_euclid(2 * size) - size)
    }

    #[test]
    fn the_one_period_fast_path_agrees_with_the_modulo() {
        for size in [1u32, 3, 16] {
            let s = size as i64;
            for c in -3 * s - 2..3 * s + 2 {
                assert_eq!(wrap(c, size, Wrap::Repeat) as i64, c.rem_euclid(s), "repeat {c} {size}");
                assert_eq!(wrap(c, size, Wrap::Mirror) as i64, gl_mirrored_repeat(c, s), "mirror {c} {size}");
            }
        }
    }

    #[test]
    fn repeat_wraps_both_ways() {
        let got: Vec<u32> = (-6..=6).map(|i| wrap(i, 4, Wrap::Repeat)).collect();
        assert_eq!(got, [2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2]);
        assert_eq!(wrap(-1, 3, Wrap::Repeat), 2);
        assert_eq!(wrap(3, 3, Wrap::Repeat), 0);
    }

    #[test]
    fn clamp_holds_the_edge_texels() {
        let got: Vec<u32> = (-3..=6).map(|i| wrap(i, 4, Wrap::Clamp)).collect();
        assert_eq!(got, [0, 0, 0, 0, 1, 2, 3, 3, 3, 3]);
    }

    #[test]
    fn mirror_matches_gl_at_negative_coordinates() {
        // The hand-computed sequence for size 4: ... 3 2 1 0 | 0 1 2 3 | 3 2 1 0 | 0 ...
        let got: Vec<u32> = (-9..=9).map(|i| wrap(i, 4, Wrap::Mirror)).collect();
        assert_eq!(got, [0, 0, 1, 2, 3, 3, 2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0, 0, 1]);
        assert_eq!(wrap(-1, 4, Wrap::Mirror), 0);
        assert_eq!(wrap(-2, 4, Wrap::Mirror), 1);
        for size in 1..=5i64 {
            for i in -25..25 {
                assert_eq!(i64::from(wrap(i, size as u32, Wrap::Mirror)), gl_mirrored_repeat(i, size));
            }
        }
    }

    #[test]
    fn extremes_and_empty_sizes_do_not_panic() {
        for mode in [Wrap::Repeat, Wrap::Clamp, Wrap::Mirror] {
            for c in [i64::MIN, i64::MIN + 1, -1, 0, i64::MAX] {
                assert!(wrap(c, 7, mode) < 7);
                assert_eq!(wrap(c, 0, mode), 0);
                assert_eq!(wrap(c, 1, mode), 0);
            }
            assert!(wrap(i64::MAX, u32::MAX, mode) < u32::MAX);
        }
    }

    #[test]
    fn reduction_keeps_the_texel() {
        for mode in [Wrap::Repeat, Wrap::Mirror] {
            for k in -200..200 {
                let u = k as f32 * 0.37 + 0.01;
                let r = reduce(u, mode);
                assert!((0.0..=2.0).contains(&r), "{u} → {r}");
                // Same texel of a 16-texel axis, far from texel boundaries.
                let t = |x: f32| wrap((x * 16.0).floor() as i64, 16, mode);
                assert_eq!(t(u), t(r), "u = {u}");
            }
        }
        assert_eq!(reduce(f32::NAN, Wrap::Repeat), 0.0);
        assert_eq!(reduce(f32::INFINITY, Wrap::Mirror), 0.0);
        assert_eq!(reduce(f32::NAN, Wrap::Clamp), 0.0);
        assert_eq!(reduce(f32::NEG_INFINITY, Wrap::Clamp), -4.0);
        assert_eq!(reduce(1e30, Wrap::Clamp), 4.0);
        assert_eq!(reduce(-2.75, Wrap::Repeat), 0.25);
        assert_eq!(reduce(-2.75, Wrap::Mirror), 1.25);
        // Repeat lands in [0, 1], so a texel index needs no wrapping (1.0 only for tiny negatives).
        for k in -2000..2000 {
            let r = reduce(k as f32 * 0.0137 + 0.001, Wrap::Repeat);
            assert!((0.0..1.0).contains(&r), "{r}");
        }
        assert_eq!(reduce(-1e-10, Wrap::Repeat), 1.0);
    }
}
