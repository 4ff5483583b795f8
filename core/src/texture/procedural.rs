//! Procedural maps: the checker, gradient and noise generators a scene declares under `maps`.
//!
//! Takes a [`Procedural`] (a scene's map definition, converted by
//! [`crate::passes::convert::procedural`]); gives a one-level [`Texture`] of `size × size` texels
//! (mips are built by the caller when the map is minified). Colours are linear RGB as written in
//! the scene, alpha 1, for both [`Usage`]s: there is no encoding to undo, so a generated map
//! means the same numbers whether it colours a surface or drives a bump.
//!
//! * **checker** — texel `(i, j)` is `a` when `⌊i·checks/size⌋ + ⌊j·checks/size⌋` is even, else
//!   `b`; with `checks` dividing `size` the checks sit on texel boundaries, so nearest sampling
//!   is the ideal checker (S1's reference relies on this).
//! * **gradient** — `from + t·(to − from)` with `t` taken at the texel centre: `(i + ½)/size`
//!   along columns (`horizontal`), rows (`vertical`, row 0 at `v = 0`), or the distance from the
//!   map's centre over the inscribed radius, capped at 1 (`radial`). Taking `t` at texel centres
//!   makes bilinear sampling at `u` return exactly `lerp(from, to, u)` inside the map.
//! * **noise** — fractal value noise: `octaves` layers, each at twice the frequency and half the
//!   amplitude of the one before, normalised to `0..1` by the total amplitude, then mapped to
//!   `low..high`. Lattice values come from an integer hash of (cell, octave, seed), interpolated
//!   with the quintic smoothstep `6t⁵ − 15t⁴ + 10t³` (continuous slope across cells). The first
//!   octave has `round(scale)` cells per side (at least 1, at most 2¹⁵) and every lattice wraps at
//!   its cell count, so the map tiles seamlessly; the same definition always gives the same texels.
//!
//! Sizes are not checked here: the scene's validation bounds `size` by the map limits, and a size
//! of 0 generates a 1×1 map rather than an empty one.

use super::{Level, Texture, Usage};

/// A generated map: which generator, with its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Procedural {
    /// A checkerboard.
    Checker(Checker),
    /// A linear or radial gradient.
    Gradient(Gradient),
    /// Fractal value noise.
    Noise(Noise),
}

/// A checkerboard of `checks` × `checks` squares, `a` in the corner at texel (0, 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checker {
    /// Side in texels (0 counts as 1).
    pub size: u32,
    /// Squares along each side (0 counts as 1).
    pub checks: u32,
    /// Linear RGB of the first squares.
    pub a: [f32; 3],
    /// Linear RGB of the other squares.
    pub b: [f32; 3],
}

/// A gradient from `from` to `to`, its `t` taken at texel centres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gradient {
    /// Side in texels (0 counts as 1).
    pub size: u32,
    /// Linear RGB at `t = 0`.
    pub from: [f32; 3],
    /// Linear RGB at `t = 1`.
    pub to: [f32; 3],
    /// Which way `t` runs.
    pub direction: Direction,
}

/// Which way a gradient's `t` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Along columns: 0 at the left edge, 1 at the right.
    Horizontal,
    /// Along rows: 0 at row 0 (`v = 0`), 1 at the last row.
    Vertical,
    /// The distance from the centre over the inscribed radius, capped at 1.
    Radial,
}

/// Fractal value noise between `low` and `high`, tiling seamlessly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Side in texels (0 counts as 1).
    pub size: u32,
    /// Noise cells along each side at the first octave (rounded, at least 1, at most 2¹⁵; 1 if
    /// not finite).
    pub scale: f32,
    /// Octaves summed, each at twice the frequency and half the amplitude (clamped to 1 to 16).
    pub octaves: u32,
    /// Random seed: the same seed gives the same map.
    pub seed: u32,
    /// Linear RGB where the noise is 0.
    pub low: [f32; 3],
    /// Linear RGB where the noise is 1.
    pub high: [f32; 3],
}

/// Generates the map `def` describes (see the module documentation). `usage` does not change the
/// texels: procedural colours are linear either way.
pub fn generate(def: &Procedural, usage: Usage) -> Texture {
    let _ = usage;
    let level = match def {
        Procedural::Checker(m) => checker(m),
        Procedural::Gradient(m) => gradient(m),
        Procedural::Noise(m) => noise(m),
    };
    Texture::from_level(level)
}

fn rgba(c: [f32; 3]) -> [f32; 4] {
    [c[0], c[1], c[2], 1.0]
}

fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 4] {
    rgba([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])])
}

fn fill(size: u32, f: impl Fn(u32, u32) -> [f32; 4]) -> Level {
    let size = size.max(1);
    let mut texels = Vec::with_capacity(size as usize * size as usize);
    for j in 0..size {
        for i in 0..size {
            texels.push(f(i, j));
        }
    }
    Level { width: size, height: size, texels }
}

fn checker(m: &Checker) -> Level {
    let size = u64::from(m.size.max(1));
    let checks = u64::from(m.checks.max(1));
    let (a, b) = (rgba(m.a), rgba(m.b));
    fill(m.size, |i, j| {
        let cell = u64::from(i) * checks / size + u64::from(j) * checks / size;
        if cell % 2 == 0 { a } else { b }
    })
}

fn gradient(m: &Gradient) -> Level {
    let size = m.size.max(1) as f32;
    fill(m.size, |i, j| {
        let (x, y) = ((i as f32 + 0.5) / size, (j as f32 + 0.5) / size);
        let t = match m.direction {
            Direction::Horizontal => x,
            Direction::Vertical => y,
            Direction::Radial => (((x - 0.5) * (x - 0.5) + (y - 0.5) * (y - 0.5)).sqrt() * 2.0).min(1.0),
        };
        lerp3(m.from, m.to, t)
    })
}

/// murmur3's 32-bit finaliser: a bijection with full avalanche.
fn fmix(mut h: u32) -> u32 {
    h ^= h >> 16;
    h = h.wrapping_mul(0x85eb_ca6b);
    h ^= h >> 13;
    h = h.wrapping_mul(0xc2b2_ae35);
    h ^ (h >> 16)
}

/// The lattice value of cell `(x, y)` of `octave`, in `[0, 1)`.
fn lattice(x: u32, y: u32, octave: u32, seed: u32) -> f32 {
    let h = fmix(seed ^ fmix(octave.wrapping_add(0x9e37_79b9) ^ fmix(x ^ fmix(y.wrapping_add(0x7f4a_7c15)))));
    (h >> 8) as f32 / (1u32 << 24) as f32
}

fn smooth(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// Tiling value noise with `period` cells per side at `(x, y)` in `0..1`.
fn value_noise(x: f64, y: f64, period: u64, octave: u32, seed: u32) -> f64 {
    let (px, py) = (x * period as f64, y * period as f64);
    let (fx, fy) = (px.floor(), py.floor());
    let (tx, ty) = (smooth(px - fx), smooth(py - fy));
    let cell = |c: f64| (c as i64).rem_euclid(period as i64) as u64;
    let (x0, y0) = (cell(fx), cell(fy));
    let (x1, y1) = ((x0 + 1) % period, (y0 + 1) % period);
    // Periods stay below 2³¹, so the cell indices fit the hash's u32.
    let l = |x: u64, y: u64| f64::from(lattice(x as u32, y as u32, octave, seed));
    let top = l(x0, y0) + tx * (l(x1, y0) - l(x0, y0));
    let bottom = l(x0, y1) + tx * (l(x1, y1) - l(x0, y1));
    top + ty * (bottom - top)
}

fn noise(m: &Noise) -> Level {
    let size = f64::from(m.size.max(1));
    let cells = if m.scale.is_finite() { m.scale.round().clamp(1.0, 32768.0) as u64 } else { 1 };
    let octaves = m.octaves.clamp(1, 16);
    fill(m.size, |i, j| {
        let (x, y) = ((f64::from(i) + 0.5) / size, (f64::from(j) + 0.5) / size);
        let (mut sum, mut total, mut amp) = (0.0, 0.0, 1.0);
        for o in 0..octaves {
            sum += amp * value_noise(x, y, cells << o, o, m.seed);
            total += amp;
            amp *= 0.5;
        }
        lerp3(m.low, m.high, (sum / total) as f32)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(size: u32, checks: u32) -> Texture {
        generate(
            &Procedural::Checker(Checker { size, checks, a: [1.0, 0.5, 0.0], b: [0.0, 0.25, 1.0] }),
            Usage::Color,
        )
    }

    #[test]
    fn checker_follows_the_formula() {
        let t = check(8, 4);
        let l = &t.levels[0];
        assert_eq!((t.width, t.height, l.width, l.height, l.texels.len()), (8, 8, 8, 8, 64));
        let a = [1.0, 0.5, 0.0, 1.0];
        let b = [0.0, 0.25, 1.0, 1.0];
        // Checks of 2 texels: (0,0),(1,1) are a; (2,0),(0,2) are b; (2,2) is a.
        assert_eq!(l.texel(0, 0), a);
        assert_eq!(l.texel(1, 1), a);
        assert_eq!(l.texel(2, 0), b);
        assert_eq!(l.texel(0, 2), b);
        assert_eq!(l.texel(3, 3), a);
        assert_eq!(l.texel(7, 0), b);
        for j in 0..8 {
            for i in 0..8 {
                let even = (i * 4 / 8 + j * 4 / 8) % 2 == 0;
                assert_eq!(l.texel(i, j), if even { a } else { b });
            }
        }
        // A count that does not divide the size: 5 texels, 2 checks → boundaries at ⌊i·2/5⌋.
        let t = check(5, 2);
        let row: Vec<bool> = (0..5).map(|i| t.levels[0].texel(i, 0) == a).collect();
        assert_eq!(row, [true, true, true, false, false]);
        // Degenerate definitions still give a texture.
        assert_eq!(check(0, 0).levels[0].texels.len(), 1);
    }

    #[test]
    fn the_s1_fine_checker_goes_flat_at_level_3() {
        // S1's fine texture: 1024², checks of 4 texels. Scaled down: 64², checks of 4 texels.
        let mut t = check(64, 16);
        t.build_mips();
        let l2 = &t.levels[2];
        assert_ne!(l2.texel(0, 0), l2.texel(1, 0), "level 2 is still a checker");
        let l3 = &t.levels[3];
        assert!(l3.texels.iter().all(|p| p == &[0.5, 0.375, 0.5, 1.0]), "level 3 is flat");
    }

    #[test]
    fn gradients_run_from_to() {
        let g = |direction| {
            generate(
                &Procedural::Gradient(Gradient {
                    size: 4,
                    from: [0.0, 1.0, 0.0],
                    to: [1.0, 0.0, 0.5],
                    direction,
                }),
                Usage::Data,
            )
        };
        let h = g(Direction::Horizontal);
        let row: Vec<f32> = (0..4).map(|i| h.levels[0].texel(i, 2)[0]).collect();
        assert_eq!(row, [0.125, 0.375, 0.625, 0.875]);
        assert_eq!(h.levels[0].texel(0, 0), [0.125, 0.875, 0.0625, 1.0]);
        let v = g(Direction::Vertical);
        let col: Vec<f32> = (0..4).map(|j| v.levels[0].texel(3, j)[0]).collect();
        assert_eq!(col, [0.125, 0.375, 0.625, 0.875]);
        let r = g(Direction::Radial);
        // Texel (1, 1) is √2·⅛ from the centre over a radius of ½; corners are past the circle.
        let want = 2f32.sqrt() * 0.25;
        assert!((r.levels[0].texel(1, 1)[0] - want).abs() < 1e-6);
        assert_eq!(r.levels[0].texel(0, 0)[0], (0.75f32 * 2f32.sqrt()).min(1.0));
        // Bilinear sampling reproduces lerp(from, to, u) inside the map.
        let big = generate(
            &Procedural::Gradient(Gradient {
                size: 16,
                from: [0.0; 3],
                to: [1.0; 3],
                direction: Direction::Horizontal,
            }),
            Usage::Color,
        );
        let s = crate::texture::Sampler::new(crate::texture::Filter::Bilinear, crate::texture::Wrap::Clamp);
        for u in [0.1f32, 0.3, 0.5, 0.77, 0.9] {
            let p = big.sample(&s, glam::Vec2::new(u, 0.5), glam::Vec2::ZERO, glam::Vec2::ZERO);
            assert!((p[0] - u).abs() < 1e-6, "{u}: {}", p[0]);
        }
    }

    fn noise_map(seed: u32, octaves: u32) -> Texture {
        generate(
            &Procedural::Noise(Noise { size: 32, scale: 4.0, octaves, seed, low: [0.2; 3], high: [0.8; 3] }),
            Usage::Data,
        )
    }

    #[test]
    fn noise_is_deterministic_bounded_and_tiles() {
        let a = noise_map(7, 4);
        assert_eq!(a, noise_map(7, 4));
        assert_ne!(a, noise_map(8, 4));
        assert_ne!(a, noise_map(7, 1));
        let l = &a.levels[0];
        let vals: Vec<f32> = l.texels.iter().map(|p| p[0]).collect();
        assert!(vals.iter().all(|&v| (0.2..=0.8).contains(&v)));
        let (lo, hi) = vals.iter().fold((1.0f32, 0.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        assert!(hi - lo > 0.15, "noise has contrast: {lo}..{hi}");
        let mean = vals.iter().sum::<f32>() / vals.len() as f32;
        assert!((mean - 0.5).abs() < 0.1, "mean {mean}");
        // Seamless: the jump across the wrap seam is no bigger than jumps inside the map.
        let step =
            |x0: u32, x1: u32| (0..32).map(|j| (l.texel(x0, j)[0] - l.texel(x1, j)[0]).abs()).sum::<f32>();
        let inside = (0..31).map(|x| step(x, x + 1)).fold(0.0f32, f32::max);
        assert!(step(31, 0) <= inside * 1.01, "seam {} vs inside {}", step(31, 0), inside);
        let vstep =
            |y0: u32, y1: u32| (0..32).map(|i| (l.texel(i, y0)[0] - l.texel(i, y1)[0]).abs()).sum::<f32>();
        let vinside = (0..31).map(|y| vstep(y, y + 1)).fold(0.0f32, f32::max);
        assert!(vstep(31, 0) <= vinside * 1.01);
        // Pinned texels: a change to the hash, the lattice or the interpolation changes the maps
        // of existing scenes, and shows here.
        let pinned = noise_map(0, 2);
        assert!((pinned.levels[0].texel(5, 9)[0] - 0.420_708_24).abs() < 1e-6);
        assert!((pinned.levels[0].texel(20, 3)[1] - 0.626_129_45).abs() < 1e-6);
    }
}
