//! Perspective row projection: the texture coordinates of a row of samples and their footprints.
//!
//! **Takes** a [`ProjectiveRow`]: the three planes of a triangle's `u·w`, `v·w` and `w` (up to a
//! common factor) at a row's first sample, and what one sample along the row, along x and along y
//! adds to them. **Gives** the row's [`Lookups`] (the batch input of [`Texture::sample_many`]):
//! per sample `uv` and its derivatives along one sample step in x and y, written through
//! [`Lookups::resize`]. The AVX2 kernel ([`crate::cpu::avx2`] decides whether it runs) does the
//! scalar arithmetic on eight samples at a time, so both give the same values bit for bit.
//!
//! [`Texture::sample_many`]: crate::texture::Texture::sample_many

use std::ops::Range;

use glam::DVec3;

use crate::texture::Lookups;

#[cfg(target_arch = "x86_64")]
mod avx2;

/// Texture coordinates along a row of samples that are a ratio of planes (perspective-correct
/// interpolation): at sample `k`, `p = at + k·step` and `uv = (p.x, p.y) / p.z`; moving one
/// sample along x adds `dx` to `p`, along y `dy`, so the derivatives of `uv` are
/// `((dx.x, dx.y) − uv·dx.z) / p.z` and the same with `dy`. `p` and `uv` are computed in `f64`
/// (the coordinates need it far from the origin), the derivatives from them in `f32` (they set
/// the level of detail and the footprint, for which `f32`'s precision is ample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectiveRow {
    /// `p` at the first sample.
    pub at: DVec3,
    /// What one sample along the row adds to `p`.
    pub step: DVec3,
    /// What one sample along x adds to `p` (the footprint's x side).
    pub dx: DVec3,
    /// What one sample along y adds to `p`.
    pub dy: DVec3,
}

/// The first `n` lookups of `row` (and their derivatives when `derivatives`, else zeros):
/// afterwards `out` holds exactly these. False if a sample lies on the row's horizon
/// (`p.z` zero, or so small its reciprocal overflows), and the lookups are then unspecified.
pub fn project(out: &mut Lookups, row: &ProjectiveRow, n: usize, derivatives: bool) -> bool {
    let cols = out.resize(n);
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::avx2() {
        // SAFETY: the CPU has AVX2 (checked at run time).
        return unsafe { avx2::project(cols, row, n, derivatives) };
    }
    project_into(cols, row, 0..n, derivatives)
}

/// [`project`] into the columns `[u, v, ∂u/∂x, ∂v/∂x, ∂u/∂y, ∂v/∂y]` of a batch, so that many
/// runs' lookups are one: the `n` of `row` at the columns' start, then possibly a few more (the
/// AVX2 kernel projects whole groups of eight where the columns are that long, so its vector
/// loop has no scalar tail), which the next run's lookups overwrite. False if one of the `n`
/// samples lies on the row's horizon, or one of the few past them does.
///
/// # Panics
/// If a column is shorter than `n`.
pub fn project_into_batch(cols: [&mut [f32]; 6], row: &ProjectiveRow, n: usize, derivatives: bool) -> bool {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::avx2() {
        let whole = n.next_multiple_of(8);
        let n = if cols.iter().all(|c| c.len() >= whole) { whole } else { n };
        // SAFETY: the CPU has AVX2 (checked at run time).
        return unsafe { avx2::project(cols, row, n, derivatives) };
    }
    project_into(cols, row, 0..n, derivatives)
}

/// [`project`] as plain arithmetic (the AVX2 build does the same operations on vectors, so it
/// gives the same values).
#[cfg(test)]
fn project_with(out: &mut Lookups, row: &ProjectiveRow, n: usize, derivatives: bool) -> bool {
    project_into(out.resize(n), row, 0..n, derivatives)
}

/// Samples `range` of `row` into the columns `[u, v, ∂u/∂x, ∂v/∂x, ∂u/∂y, ∂v/∂y]` (each at least
/// `range.end` long), as [`project`] describes; false if one lies on the horizon. Each
/// sample's `p` is computed from `at`, not summed, so the loop has no carried dependency.
///
/// # Panics
/// If a column is shorter than `range.end`.
#[inline(always)]
fn project_into(cols: [&mut [f32]; 6], row: &ProjectiveRow, range: Range<usize>, derivatives: bool) -> bool {
    let [u, v, dudx, dvdx, dudy, dvdy] = cols;
    let (u, v) = (&mut u[range.clone()], &mut v[range.clone()]);
    let (dudx, dvdx) = (&mut dudx[range.clone()], &mut dvdx[range.clone()]);
    let (dudy, dvdy) = (&mut dudy[range.clone()], &mut dvdy[range.clone()]);
    let ProjectiveRow { at: a, step: s, dx: x, dy: y } = *row;
    let (x, y) = (x.as_vec3(), y.as_vec3());
    let mut ok = true;
    for (j, k) in range.enumerate() {
        let kf = k as f64;
        let (px, py, pz) = (a.x + s.x * kf, a.y + s.y * kf, a.z + s.z * kf);
        let r = 1.0 / pz;
        ok &= r.is_finite() & (pz != 0.0);
        let (uk, vk) = ((px * r) as f32, (py * r) as f32);
        u[j] = uk;
        v[j] = vk;
        if derivatives {
            let r = r as f32;
            dudx[j] = (x.x - uk * x.z) * r;
            dvdx[j] = (x.y - vk * x.z) * r;
            dudy[j] = (y.x - uk * y.z) * r;
            dvdy[j] = (y.y - vk * y.z) * r;
        } else {
            (dudx[j], dvdx[j], dudy[j], dvdy[j]) = (0.0, 0.0, 0.0, 0.0);
        }
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn the_avx2_kernel_is_the_scalar_path_bit_for_bit() {
        if !crate::cpu::avx2() {
            eprintln!("no AVX2 on this CPU: its kernel is never used, nothing to compare");
            return;
        }
        let mut rnd = crate::test_rng::lcg_signed(11);
        // The rows this comparison had when it ended the texture kernels' test, after 4003
        // lookups of seven draws each: the same generator, advanced as far.
        for _ in 0..4003 * 7 {
            rnd();
        }
        // Projection: rows towards and across the horizon, with and without derivatives.
        for case in 0..400 {
            let mut v = |s: f64| DVec3::new(rnd() as f64 * s, rnd() as f64 * s, rnd() as f64 * s);
            let row = ProjectiveRow { at: v(10.0), step: v(0.3), dx: v(0.3), dy: v(0.3) };
            let n = 1 + case % 70;
            let (mut a, mut b) = (Lookups::default(), Lookups::default());
            let ok = project_with(&mut a, &row, n, case % 3 != 0);
            // SAFETY: the CPU has AVX2 (checked above).
            assert_eq!(unsafe { avx2::project(b.resize(n), &row, n, case % 3 != 0) }, ok);
            if ok {
                let bits =
                    |l: &Lookups| l.columns().map(|c| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
                assert_eq!(bits(&a), bits(&b), "row {case}");
            }
        }
    }
}
