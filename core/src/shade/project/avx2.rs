//! The AVX2 kernel of [`super::project`]: eight samples per step, the scalar arithmetic on
//! vectors (IEEE adds, multiplies, divisions and conversions, no fused multiply-add, no
//! approximate reciprocal), so the same values bit for bit; the tests check it.
//!
//! Used only when the CPU reports AVX2 at run time ([`crate::cpu::avx2`]).

use std::arch::x86_64::*;

use super::ProjectiveRow;

/// [`super::project`] on eight samples at a time: the same operations in the same order
/// (`a + s·k`, one division and the coordinates in `f64`, on two halves of four; the
/// derivatives in `f32`, on all eight), so the same values; the last `n mod 8` samples through
/// [`super::project_into`].
///
/// # Safety
/// The CPU must have AVX2.
///
/// # Panics
/// If a column of `cols` is shorter than `n`.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn project(
    cols: [&mut [f32]; 6],
    row: &ProjectiveRow,
    n: usize,
    derivatives: bool,
) -> bool {
    assert!(cols.iter().all(|c| c.len() >= n), "columns shorter than {n}");
    let [u, v, dudx, dvdx, dudy, dvdy] = cols;
    let ProjectiveRow { at: a, step: s, dx: x, dy: y } = *row;
    let set = _mm256_set1_pd;
    let (ax, ay, az, sx, sy, sz) = (set(a.x), set(a.y), set(a.z), set(s.x), set(s.y), set(s.z));
    let (x, y) = (x.as_vec3(), y.as_vec3());
    let setf = _mm256_set1_ps;
    let (xx, xy, xz, yx, yy, yz) = (setf(x.x), setf(x.y), setf(x.z), setf(y.x), setf(y.y), setf(y.z));
    let (one, inf, abs) = (set(1.0), set(f64::INFINITY), _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX)));
    // The sample indices as f64 (whole numbers far below 2⁵³, so the sums are exact).
    let mut k = _mm256_setr_pd(0.0, 1.0, 2.0, 3.0);
    let four = set(4.0);
    let mut ok = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
    let full = n / 8 * 8;
    let store = |c: &mut [f32], i: usize, q: __m256| {
        // SAFETY: `i + 8 ≤ full ≤ n`, at most the length of every column (asserted).
        unsafe { _mm256_storeu_ps(c.as_mut_ptr().add(i), q) }
    };
    // Four samples' coordinates and reciprocal denominators, rounded to f32.
    let mut four_samples = || {
        let px = _mm256_add_pd(ax, _mm256_mul_pd(sx, k));
        let py = _mm256_add_pd(ay, _mm256_mul_pd(sy, k));
        let pz = _mm256_add_pd(az, _mm256_mul_pd(sz, k));
        k = _mm256_add_pd(k, four);
        let r = _mm256_div_pd(one, pz);
        // `r` finite (false for NaN) also means `pz ≠ 0`.
        ok = _mm256_and_pd(ok, _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_and_pd(r, abs), inf));
        let f = _mm256_cvtpd_ps;
        (f(_mm256_mul_pd(px, r)), f(_mm256_mul_pd(py, r)), f(r))
    };
    for i in (0..full).step_by(8) {
        let (u0, v0, r0) = four_samples();
        let (u1, v1, r1) = four_samples();
        let eight = |a: __m128, b: __m128| _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(a), b);
        let (uk, vk) = (eight(u0, u1), eight(v0, v1));
        store(u, i, uk);
        store(v, i, vk);
        if derivatives {
            let r = eight(r0, r1);
            let d = |c: __m256, w: __m256, z: __m256| _mm256_mul_ps(_mm256_sub_ps(c, _mm256_mul_ps(w, z)), r);
            store(dudx, i, d(xx, uk, xz));
            store(dvdx, i, d(xy, vk, xz));
            store(dudy, i, d(yx, uk, yz));
            store(dvdy, i, d(yy, vk, yz));
        }
    }
    if !derivatives {
        for c in [&mut *dudx, &mut *dvdx, &mut *dudy, &mut *dvdy] {
            c[..full].fill(0.0);
        }
    }
    let tail = super::project_into([u, v, dudx, dvdx, dudy, dvdy], row, full..n, derivatives);
    _mm256_movemask_pd(ok) == 0xf && tail
}
