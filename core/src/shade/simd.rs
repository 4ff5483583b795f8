//! What the AVX2 shading kernels share: eight lanes of `f32` as vectors of three, with glam's
//! scalar operations done lane by lane in glam's order (IEEE adds, multiplies, divisions and
//! square roots, no fused multiply-add), so that each lane is the scalar result bit for bit.
//!
//! Every function needs AVX2; the kernels that call them run only where [`crate::cpu::avx2`]
//! says the CPU has it.

use std::arch::x86_64::*;

use glam::{Mat3, Mat4, Vec3};

/// Samples per vector.
pub(crate) const LANES: usize = 8;

/// Three vectors of lanes: a `Vec3` per lane.
#[derive(Debug, Clone, Copy)]
pub(crate) struct V3 {
    pub x: __m256,
    pub y: __m256,
    pub z: __m256,
}

/// `f32::is_finite` per lane, as a mask.
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn finite(v: __m256) -> __m256 {
    let abs = _mm256_and_ps(v, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff)));
    _mm256_cmp_ps::<_CMP_LT_OQ>(abs, _mm256_set1_ps(f32::INFINITY))
}

/// The lanes of `v`.
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn lanes(v: __m256) -> [f32; LANES] {
    let mut out = [0.0; LANES];
    // SAFETY: eight floats into an array of eight.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), v) };
    out
}

/// A vector of `a`'s lanes.
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn load(a: &[f32; LANES]) -> __m256 {
    // SAFETY: eight floats from an array of eight.
    unsafe { _mm256_loadu_ps(a.as_ptr()) }
}

/// Lanes where `mask` is set from `yes`, the others from `no`.
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn select(mask: __m256, yes: __m256, no: __m256) -> __m256 {
    _mm256_blendv_ps(no, yes, mask)
}

impl V3 {
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn splat(v: Vec3) -> V3 {
        V3 { x: _mm256_set1_ps(v.x), y: _mm256_set1_ps(v.y), z: _mm256_set1_ps(v.z) }
    }

    /// Lane `k`.
    #[cfg(test)]
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn lane(&self, k: usize) -> Vec3 {
        Vec3::new(lanes(self.x)[k], lanes(self.y)[k], lanes(self.z)[k])
    }

    /// Every lane, as `Vec3`s.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn unpack(&self) -> [Vec3; LANES] {
        let (x, y, z) = (lanes(self.x), lanes(self.y), lanes(self.z));
        std::array::from_fn(|k| Vec3::new(x[k], y[k], z[k]))
    }

    /// `v[0]·w[0] + v[1]·w[1] + v[2]·w[2]` per lane, as `lerp3` orders it.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn lerp(v: [Vec3; 3], w: &[__m256; 3]) -> V3 {
        let c = |a: f32, b: f32, c: f32| {
            let ab =
                _mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(a), w[0]), _mm256_mul_ps(_mm256_set1_ps(b), w[1]));
            _mm256_add_ps(ab, _mm256_mul_ps(_mm256_set1_ps(c), w[2]))
        };
        V3 { x: c(v[0].x, v[1].x, v[2].x), y: c(v[0].y, v[1].y, v[2].y), z: c(v[0].z, v[1].z, v[2].z) }
    }

    /// `m.transform_point3(p)` per lane: `((a·x + b·y) + c·z) + d` for m's columns a, b, c, d.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn transform_point(&self, m: &Mat4) -> V3 {
        let row = |a: f32, b: f32, c: f32, d: f32| {
            let ab = _mm256_add_ps(
                _mm256_mul_ps(_mm256_set1_ps(a), self.x),
                _mm256_mul_ps(_mm256_set1_ps(b), self.y),
            );
            _mm256_add_ps(_mm256_add_ps(ab, _mm256_mul_ps(_mm256_set1_ps(c), self.z)), _mm256_set1_ps(d))
        };
        let (a, b, c, d) = (m.x_axis, m.y_axis, m.z_axis, m.w_axis);
        V3 { x: row(a.x, b.x, c.x, d.x), y: row(a.y, b.y, c.y, d.y), z: row(a.z, b.z, c.z, d.z) }
    }

    /// `m * v` per lane: `(a·x + b·y) + c·z` for m's columns a, b, c.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn times(&self, m: &Mat3) -> V3 {
        let row = |a: f32, b: f32, c: f32| {
            let ab = _mm256_add_ps(
                _mm256_mul_ps(_mm256_set1_ps(a), self.x),
                _mm256_mul_ps(_mm256_set1_ps(b), self.y),
            );
            _mm256_add_ps(ab, _mm256_mul_ps(_mm256_set1_ps(c), self.z))
        };
        let (a, b, c) = (m.x_axis, m.y_axis, m.z_axis);
        V3 { x: row(a.x, b.x, c.x), y: row(a.y, b.y, c.y), z: row(a.z, b.z, c.z) }
    }

    /// `v.dot(l)` per lane: `(x·l.x + y·l.y) + z·l.z`.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn dot(&self, l: Vec3) -> __m256 {
        let xy = _mm256_add_ps(
            _mm256_mul_ps(self.x, _mm256_set1_ps(l.x)),
            _mm256_mul_ps(self.y, _mm256_set1_ps(l.y)),
        );
        _mm256_add_ps(xy, _mm256_mul_ps(self.z, _mm256_set1_ps(l.z)))
    }

    /// `v.normalize_or(fallback)` per lane: `v · (1 / √(v·v))` where that reciprocal is finite
    /// and positive, else `fallback`.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn normalize_or(&self, fallback: Vec3) -> V3 {
        let d = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(self.x, self.x), _mm256_mul_ps(self.y, self.y)),
            _mm256_mul_ps(self.z, self.z),
        );
        let rcp = _mm256_div_ps(_mm256_set1_ps(1.0), _mm256_sqrt_ps(d));
        let ok = _mm256_and_ps(finite(rcp), _mm256_cmp_ps::<_CMP_GT_OQ>(rcp, _mm256_setzero_ps()));
        let f = V3::splat(fallback);
        V3 {
            x: select(ok, _mm256_mul_ps(self.x, rcp), f.x),
            y: select(ok, _mm256_mul_ps(self.y, rcp), f.y),
            z: select(ok, _mm256_mul_ps(self.z, rcp), f.z),
        }
    }

    /// `-v` per lane where `mask` is set.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn negate_where(&self, mask: __m256) -> V3 {
        let sign = _mm256_and_ps(mask, _mm256_set1_ps(-0.0));
        V3 { x: _mm256_xor_ps(self.x, sign), y: _mm256_xor_ps(self.y, sign), z: _mm256_xor_ps(self.z, sign) }
    }

    /// `a − v` per lane.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn from(&self, a: Vec3) -> V3 {
        V3 {
            x: _mm256_sub_ps(_mm256_set1_ps(a.x), self.x),
            y: _mm256_sub_ps(_mm256_set1_ps(a.y), self.y),
            z: _mm256_sub_ps(_mm256_set1_ps(a.z), self.z),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_are_glam_bit_for_bit() {
        if !crate::cpu::avx2() {
            return;
        }
        // SAFETY: the CPU has AVX2.
        unsafe { check() };
    }

    #[target_feature(enable = "avx2")]
    fn check() {
        let m = Mat4::from_cols_array(&[
            0.9, 0.1, -0.3, 0.0, -0.2, 1.1, 0.4, 0.0, 0.35, -0.6, 0.8, 0.0, 1.5, -2.0, 0.25, 1.0,
        ]);
        let n = Mat3::from_mat4(m).inverse().transpose();
        let v = [Vec3::new(0.3, -1.2, 2.5), Vec3::new(-4.0, 0.7, 0.01), Vec3::new(1e-3, 3.0, -0.5)];
        let w0: [f32; LANES] = std::array::from_fn(|k| 0.1 * k as f32);
        let w1: [f32; LANES] = std::array::from_fn(|k| 0.37 - 0.03 * k as f32);
        let w2: [f32; LANES] = std::array::from_fn(|k| 1.0 - w0[k] - w1[k]);
        let l = V3::lerp(v, &[load(&w0), load(&w1), load(&w2)]);
        let (p, q) = (l.transform_point(&m), l.times(&n).normalize_or(Vec3::Y));
        let d = Vec3::new(0.2, 0.5, -0.8);
        let (dots, e) = (lanes(q.dot(d)), p.from(d).normalize_or(Vec3::Z));
        for k in 0..LANES {
            let s = v[0] * w0[k] + v[1] * w1[k] + v[2] * w2[k];
            assert_eq!(l.lane(k), s);
            assert_eq!(p.lane(k), m.transform_point3(s));
            assert_eq!(q.lane(k), (n * s).normalize_or(Vec3::Y));
            assert_eq!(dots[k], q.lane(k).dot(d));
            assert_eq!(e.lane(k), (d - m.transform_point3(s)).normalize_or(Vec3::Z));
        }
        // The fallbacks: a zero vector, an infinite one, NaN.
        let odd = V3 {
            x: load(&[0.0, f32::INFINITY, f32::NAN, 1e-30, 1e30, -0.0, 3.0, 1.0]),
            y: _mm256_setzero_ps(),
            z: _mm256_setzero_ps(),
        };
        let u = odd.normalize_or(Vec3::Y).unpack();
        for (k, x) in lanes(odd.x).iter().enumerate() {
            assert_eq!(u[k], Vec3::new(*x, 0.0, 0.0).normalize_or(Vec3::Y), "lane {k}");
        }
    }
}
