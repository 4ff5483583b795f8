//! Tests of the filters: GL's semantics, robustness, and every fast path (masked, 15-bit,
//! SSE2, AVX2, batched) against the general one it stands for.

use super::area::{ProbeBox, ceil_log2, probes_2x2_masked, probes_2x2_masked_scalar};
use super::gl::{
    FixedChain, MaskedChain, MaskedLevel, bilinear_any, bilinear_pair, bilinear_repeat_pow2, fetch, floor,
    texture_unit_log2,
};
use super::*;
use crate::texture::Level;
use crate::texture::wrap::reduce;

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

    let rows: Vec<Vec<f32>> = (0..4).map(|y| (0..4).map(|x| (x + 4 * y) as f32 / 16.0).collect()).collect();
    let refs: Vec<&[f32]> = rows.iter().map(|r| r.as_slice()).collect();
    let t = grey(4, &refs);
    // u = 0.25 is halfway between columns 0 and 1; v = 0.625 is the centre of row 2.
    assert!(near(at(&t, Filter::Bilinear, Wrap::Repeat, 0.25, 0.625), (8.5) / 16.0));
    // u·4 − ½ = 1.25: columns 1 and 2 weighted ¾ and ¼; v = 0.125 is the centre of row 0.
    assert!(near(at(&t, Filter::Bilinear, Wrap::Clamp, 0.4375, 0.125), 1.25 / 16.0));
}

#[test]
fn the_power_of_two_repeat_paths_are_the_general_ones_bit_for_bit() {
    let mut next = crate::test_rng::xorshift(0x9e37_79b9_7f4a_7c15);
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
    let float =
        |k: f32| t.trilinear(uv, t.lambda(Vec2::new(k / 2.0, 0.0), Vec2::new(0.0, k / 2.0)), Wrap::Repeat)[0];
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
                        assert!(p.iter().all(|c| c.is_finite()), "{filter:?} {wrap:?} {a} {b} {d}: {p:?}");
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
    let mut bits = crate::test_rng::xorshift(0x2545_f491_4f6c_dd1d);
    let mut next = || (bits() >> 40) as f32 / (1u64 << 24) as f32;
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
    let mut rnd = crate::test_rng::lcg_signed(11);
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
    let mut rnd = crate::test_rng::lcg_signed(7);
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
    let mut rnd = crate::test_rng::lcg_signed(11);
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
    let mut rnd = crate::test_rng::lcg(5);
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

/// An anisotropic sampler of 16 probes and a trilinear one, both repeating.
fn aniso16_and_trilinear() -> (Sampler, Sampler) {
    let aniso =
        Sampler { filter: Filter::Anisotropic, wrap: Wrap::Repeat, wrap_v: Wrap::Repeat, anisotropy: 16 };
    (aniso, s(Filter::Trilinear, Wrap::Repeat))
}

#[test]
fn anisotropic_is_the_box_filter_under_magnification_and_no_worse_than_trilinear() {
    let t = checker(64, 4);
    let (aniso, tri) = aniso16_and_trilinear();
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
    let (aniso, tri) = aniso16_and_trilinear();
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
fn a_chain_cache_shared_by_batches_of_several_maps_changes_no_texel() {
    // Two float maps that cannot have a 15-bit copy (values outside [0, 1]) and one that can,
    // read in alternating batches through one cache, with repeat and with clamp: each batch as
    // an uncached one, bit for bit (a clamped batch must not make the cache skip the 15-bit
    // copy of the map that has one).
    let mut rnd = crate::test_rng::lcg_signed(13);
    let float = |n: u32, k: f32| {
        let texels = (0..n * n).map(|i| [i as f32 * k, -(i as f32), 2.0, 1.0]).collect();
        let mut t = Texture::from_texels(n, n, texels).unwrap();
        t.mips_on_demand();
        t
    };
    let maps = [float(64, 0.5), float(32, -3.0), checker(64, 4)];
    let batch = |len: usize, rnd: &mut dyn FnMut() -> f32| -> Lookups {
        (0..len)
            .map(|_| {
                let scale = 10f32.powf(rnd() * 2.0 - 1.0) / 64.0;
                Lookup {
                    uv: Vec2::new(rnd() * 9.0, rnd() * 9.0),
                    dx: Vec2::new(scale, 0.0),
                    dy: Vec2::new(0.0, scale),
                }
            })
            .collect()
    };
    let mut cache = ChainCache::new();
    for round in 0..60 {
        let t = &maps[round % 3];
        let wrap = if round % 4 == 3 { Wrap::Clamp } else { Wrap::Repeat };
        let sampler = s(Filter::Trilinear, wrap);
        let lookups = batch(1 + round % 11, &mut rnd);
        let (mut cached, mut plain) = (Vec::new(), Vec::new());
        t.sample_many_cached(&sampler, &lookups, &mut cached, &mut cache);
        t.sample_many(&sampler, &lookups, &mut plain);
        let bits = |v: &[[f32; 4]]| v.iter().map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&cached), bits(&plain), "round {round}");
    }
    // The map with a 15-bit copy, clamped and then repeated through the same cache.
    let t = &maps[2];
    let lookups = batch(9, &mut rnd);
    let (mut cached, mut plain) = (Vec::new(), Vec::new());
    t.sample_many_cached(&s(Filter::Trilinear, Wrap::Clamp), &lookups, &mut cached, &mut cache);
    t.sample_many_cached(&s(Filter::Trilinear, Wrap::Repeat), &lookups, &mut cached, &mut cache);
    t.sample_many(&s(Filter::Trilinear, Wrap::Repeat), &lookups, &mut plain);
    assert_eq!(cached, plain, "the 15-bit path after a clamped batch");
}
