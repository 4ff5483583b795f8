//! The AVX2 kernel of the anisotropic filter through a [`MaskedChain`].
//!
//! Takes a texture's chain of mask-addressed levels, [`Lookups`] and the most probes; gives each
//! lookup's RGBA, what [`Texture::anisotropic_masked`] gives for it, bit for bit: the footprints
//! (the ellipse, the probe count, the boxes and their level) eight at a time, then each lookup's
//! probes through `probes_2x2_masked`.

use std::arch::x86_64::*;

use glam::Vec2;

use super::super::Lookups;
use super::super::area::{ProbeBox, probes_2x2_masked};
use super::super::gl::MaskedChain;
use crate::texture::Texture;

/// Eight anisotropic footprints ([`super::super::footprint`]) and their probes' level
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

/// [`super::super::footprint`] on eight lanes, the same operations in the same order; false unless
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
pub(in crate::texture::sample) unsafe fn anisotropic_many<'a>(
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
