//! Attribute interpolation: per-sample barycentric weights of the *original* triangle.
//!
//! **Perspective-correct** weights come straight from clip space. With the triangle's
//! homogeneous 2D vertices `c_i = (x_i, y_i, w_i)` as the columns of `M`, a point with
//! barycentrics `β` (in the triangle's own plane, where attributes are linear) projects to the
//! NDC point `p = (p_x, p_y, 1)` when `M β = λ p`; so `β = M⁻¹ p / Σ(M⁻¹ p)`, and the rows of
//! `M⁻¹` are (up to the determinant, which cancels) `c_1 × c_2`, `c_2 × c_0`, `c_0 × c_1`.
//! This is exactly the "undoing homogenization" weights `a_i = (b_i / w_i) / Σ_j (b_j / w_j)` of
//! the screen-space barycentrics `b_i`, and it stays exact for triangles that cross the near
//! plane (no clipped vertex is ever interpolated). Computed in f64: S1's plane spans 1000 units.
//!
//! **Affine** weights are the screen-space barycentrics `b_i = β_i w_i / Σ_j β_j w_j`, what a
//! rasterizer without the divide would do; for a triangle crossing the near plane they are
//! taken, like GL, over the clipped piece that contains the sample.
//!
//! **Flat** weights put everything on the last (provoking) vertex.

use glam::{DVec3, Vec4};

use super::project::{self, ProjectiveRow};
use crate::texture::Lookups;

/// How varyings are interpolated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Perspective-correct.
    #[default]
    Perspective,
    /// Screen-space (for comparison).
    Affine,
    /// The last vertex's value.
    Flat,
}

/// Largest NDC extent of a triangle shaded by the f32 screen-space path.
const SMALL_NDC: f32 = 1.0 / 16.0;

/// Barycentric weights at a point and their derivatives along NDC x and y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gradient {
    /// The weights (summing to 1).
    pub w: [f32; 3],
    /// `∂w/∂x` in NDC units (summing to 0).
    pub dx: [f32; 3],
    /// `∂w/∂y` in NDC units (summing to 0).
    pub dy: [f32; 3],
}

/// A two-component attribute (texture coordinates) of one triangle, interpolated
/// perspective-correctly as the ratio of linear functions of the NDC point:
/// `u = N_u·p / D·p`, `v = N_v·p / D·p` with `p = (x, y, 1)`, so that the value and its exact
/// screen-space derivatives (`∂u/∂x = (N_u.x − u D.x) / D·p`) cost three dot products and one
/// division per sample, with no per-sample weights or vertex reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane2 {
    nu: DVec3,
    nv: DVec3,
    d: DVec3,
}

impl Plane2 {
    /// The attribute with values `a` at the triangle's vertices, perspective-correct.
    pub fn new(setup: &TriSetup, a: [glam::Vec2; 3]) -> Self {
        let b = setup.numerators();
        let (u, v) = (a.map(|a| a.x as f64), a.map(|a| a.y as f64));
        Plane2 {
            nu: b[0] * u[0] + b[1] * u[1] + b[2] * u[2],
            nv: b[0] * v[0] + b[1] * v[1] + b[2] * v[2],
            d: b[0] + b[1] + b[2],
        }
    }

    /// The value at NDC (x, y) alone, exactly as [`Plane2::at`] gives it (`None` at the horizon).
    #[inline(always)]
    pub fn uv_at(&self, x: f64, y: f64) -> Option<glam::Vec2> {
        let p = DVec3::new(x, y, 1.0);
        let d = self.d.dot(p);
        let r = 1.0 / d;
        if !(r.is_finite() && d != 0.0) {
            return None;
        }
        Some(glam::Vec2::new((self.nu.dot(p) * r) as f32, (self.nv.dot(p) * r) as f32))
    }

    /// The value at NDC (x, y) and its derivatives per NDC unit along x and y, or `None` where
    /// the denominator vanishes (the horizon of the triangle's plane; callers fall back to the
    /// weights, which handle it).
    #[inline(always)]
    pub fn at(&self, x: f64, y: f64) -> Option<(glam::Vec2, glam::Vec2, glam::Vec2)> {
        let p = DVec3::new(x, y, 1.0);
        let d = self.d.dot(p);
        let r = 1.0 / d;
        if !(r.is_finite() && d != 0.0) {
            return None;
        }
        let (u, v) = (self.nu.dot(p) * r, self.nv.dot(p) * r);
        let dx =
            glam::Vec2::new(((self.nu.x - u * self.d.x) * r) as f32, ((self.nv.x - v * self.d.x) * r) as f32);
        let dy =
            glam::Vec2::new(((self.nu.y - u * self.d.y) * r) as f32, ((self.nv.y - v * self.d.y) * r) as f32);
        Some((glam::Vec2::new(u as f32, v as f32), dx, dy))
    }
}

/// A [`Plane2`] along one row of samples: its three numerators at the current sample, stepped
/// by one sample spacing at a time (additions instead of dot products), and the constants of the
/// derivatives pre-multiplied by the spacing. Values differ from [`Plane2::at`]'s by the
/// rounding of the steps (a few ulps of `f64`).
#[derive(Debug, Clone, Copy)]
pub struct PlaneRow {
    /// `(nu·p, nv·p, d·p)` at the current sample.
    at: DVec3,
    /// What one step adds to `at`.
    step: DVec3,
    /// `(nu.x, nv.x, d.x)` times the x spacing.
    x: DVec3,
    /// `(nu.y, nv.y, d.y)` times the y spacing.
    y: DVec3,
}

impl PlaneRow {
    /// The row of samples at NDC `x0, x0 + sx, …` and height `y`, with sample spacing
    /// `[sx, sy]` (the footprint's derivatives are per sample).
    pub fn new(plane: &Plane2, x0: f64, y: f64, [sx, sy]: [f64; 2]) -> Self {
        let p = DVec3::new(x0, y, 1.0);
        let dx = DVec3::new(plane.nu.x, plane.nv.x, plane.d.x);
        let dy = DVec3::new(plane.nu.y, plane.nv.y, plane.d.y);
        PlaneRow {
            at: DVec3::new(plane.nu.dot(p), plane.nv.dot(p), plane.d.dot(p)),
            step: dx * sx,
            x: dx * sx,
            y: dy * sy,
        }
    }

    /// The lookups of the next `n` samples (coordinates, and their derivatives per sample when
    /// `derivatives`, else zeros) into `out`, which then holds exactly these; false if a sample
    /// lies on the plane's horizon (`out` is then unspecified). See [`project::project`].
    #[inline]
    pub fn lookups(&mut self, n: usize, derivatives: bool, out: &mut Lookups) -> bool {
        let row = ProjectiveRow { at: self.at, step: self.step, dx: self.x, dy: self.y };
        self.at += self.step * n as f64;
        project::project(out, &row, n, derivatives)
    }

    /// [`PlaneRow::lookups`] into the columns of a batch: see [`project::project_into_batch`].
    #[inline]
    pub fn lookups_into_batch(&mut self, n: usize, derivatives: bool, cols: [&mut [f32]; 6]) -> bool {
        let row = ProjectiveRow { at: self.at, step: self.step, dx: self.x, dy: self.y };
        self.at += self.step * n as f64;
        project::project_into_batch(cols, &row, n, derivatives)
    }
}

/// Per-triangle setup for barycentrics.
///
/// Two exact formulations, chosen per triangle: a triangle wholly in front of the eye and small
/// on screen uses screen-space barycentrics `b_i` (edge functions relative to its first vertex,
/// in f32, well conditioned because it is small) and the divide `a_i = (b_i/w_i) / Σ(b_j/w_j)`;
/// any other triangle (large, or crossing the near plane) uses the adjugate rows in f64.
///
/// The small kind is 48 bytes, stored inline; the general one is boxed, so that a tile's worth
/// of setups stays small in cache.
#[derive(Debug, Clone)]
pub struct TriSetup {
    kind: Kind,
    /// `det M > 0`: counter-clockwise in NDC, a front face.
    pub front: bool,
}

/// The general setup: adjugate rows, and the clip-space vertices for affine weights.
#[derive(Debug, Clone)]
struct General {
    rows: [DVec3; 3],
    /// Clip-space w of the three vertices.
    w: [f64; 3],
    /// Clip-space vertices (for the rare affine-over-clipped-piece case).
    clip: [Vec4; 3],
}

#[derive(Debug, Clone)]
enum Kind {
    /// Small and in front: NDC position of vertex 0, edges to vertices 1 and 2, 1/(2·area), 1/w.
    Small { p0: [f64; 2], e1: [f32; 2], e2: [f32; 2], inv_area: f32, q: [f32; 3] },
    /// The adjugate rows of `M`.
    General(Box<General>),
}

impl TriSetup {
    /// Sets up the triangle with clip-space vertices `c`.
    #[inline(always)]
    pub fn new(c: [Vec4; 3]) -> Self {
        let w = [c[0].w as f64, c[1].w as f64, c[2].w as f64];
        if c[0].w > 0.0 && c[1].w > 0.0 && c[2].w > 0.0 {
            // Vertex positions in NDC, relative to vertex 0 (in f64 for the subtraction).
            let wp = w[0] * w[1] * w[2];
            let xy = |i: usize, o: [f64; 2]| {
                let (a, b) = ([1, 0, 0][i], [2, 2, 1][i]);
                let k = w[a] * w[b];
                // x_i / w_i = x_i · (w_a w_b) / (w_0 w_1 w_2): one division for all three.
                [c[i].x as f64 * k - o[0], c[i].y as f64 * k - o[1]]
            };
            let p0w = xy(0, [0.0, 0.0]);
            let (e1w, e2w) = (xy(1, p0w), xy(2, p0w));
            // Everything above is scaled by w_0 w_1 w_2; area by its square. The extent is a
            // plain maximum (no NaN handling): when the test below passes, the area is finite,
            // so every coordinate is (a NaN or an infinity in one makes the area NaN or
            // infinite), and then it is `f64::max`'s.
            let max = |a: f64, b: f64| if a > b { a } else { b };
            let extent = max(max(e1w[0].abs(), e1w[1].abs()), max(e2w[0].abs(), e2w[1].abs()));
            let area_w = e1w[0] * e2w[1] - e1w[1] * e2w[0];
            if extent < SMALL_NDC as f64 * wp && area_w != 0.0 && area_w.is_finite() {
                let inv = 1.0 / (wp * area_w);
                let s = area_w * inv; // 1 / (w_0 w_1 w_2)
                let e1 = [(e1w[0] * s) as f32, (e1w[1] * s) as f32];
                let e2 = [(e2w[0] * s) as f32, (e2w[1] * s) as f32];
                let kind = Kind::Small {
                    p0: [p0w[0] * s, p0w[1] * s],
                    e1,
                    e2,
                    inv_area: (wp * wp * wp * inv) as f32,
                    q: [(w[1] * w[2] * s) as f32, (w[0] * w[2] * s) as f32, (w[0] * w[1] * s) as f32],
                };
                return TriSetup { kind, front: area_w > 0.0 };
            }
        }
        let h = |v: Vec4| DVec3::new(v.x as f64, v.y as f64, v.w as f64);
        let (c0, c1, c2) = (h(c[0]), h(c[1]), h(c[2]));
        let rows = [c1.cross(c2), c2.cross(c0), c0.cross(c1)];
        let det = c0.dot(rows[0]);
        TriSetup { kind: Kind::General(Box::new(General { rows, w, clip: c })), front: det > 0.0 }
    }

    /// The setup of a triangle none of whose weights depend on where the sample is (flat
    /// weights on an unlit surface): nothing reads it. Were it read, its weights would be
    /// finite ([1, 0, 0]).
    #[inline(always)]
    pub fn unused() -> Self {
        let kind = Kind::Small { p0: [0.0; 2], e1: [0.0; 2], e2: [0.0; 2], inv_area: 0.0, q: [0.0; 3] };
        TriSetup { kind, front: true }
    }

    /// Screen-space barycentrics of the small path.
    #[inline(always)]
    fn screen(p0: [f64; 2], e1: [f32; 2], e2: [f32; 2], inv_area: f32, x: f64, y: f64) -> [f32; 3] {
        let (dx, dy) = ((x - p0[0]) as f32, (y - p0[1]) as f32);
        let l1 = (dx * e2[1] - dy * e2[0]) * inv_area;
        let l2 = (e1[0] * dy - e1[1] * dx) * inv_area;
        [1.0 - l1 - l2, l1, l2]
    }

    /// Perspective-correct barycentrics at NDC point (x, y). Always finite, summing to 1.
    #[inline]
    pub fn perspective(&self, x: f64, y: f64) -> [f32; 3] {
        match self.kind {
            Kind::Small { p0, e1, e2, inv_area, q } => {
                let l = Self::screen(p0, e1, e2, inv_area, x, y);
                let b = [l[0] * q[0], l[1] * q[1], l[2] * q[2]];
                let r = 1.0 / (b[0] + b[1] + b[2]);
                if r.is_finite() { [b[0] * r, b[1] * r, b[2] * r] } else { l }
            }
            Kind::General(ref g) => {
                let rows = g.rows;
                let p = DVec3::new(x, y, 1.0);
                let b = [rows[0].dot(p), rows[1].dot(p), rows[2].dot(p)];
                let s = b[0] + b[1] + b[2];
                if s != 0.0 && s.is_finite() {
                    let r = 1.0 / s;
                    [(b[0] * r) as f32, (b[1] * r) as f32, (b[2] * r) as f32]
                } else {
                    [1.0 / 3.0; 3]
                }
            }
        }
    }

    /// [`TriSetup::weights`] for `mode` at the eight NDC points `(x[k], y)` (lanes 0–3 of `x`
    /// in `x[0]`, 4–7 in `x[1]`): weight `i` of lane `k` is lane `k` of the `i`-th vector.
    /// Perspective weights with the operations of [`TriSetup::perspective`] in the same order,
    /// lane by lane (so the same bits); affine ones point by point.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn weights_avx2(
        &self,
        mode: Mode,
        x: [std::arch::x86_64::__m256d; 2],
        y: f64,
    ) -> [std::arch::x86_64::__m256; 3] {
        use super::simd::{finite, load, select};
        use std::arch::x86_64::*;
        let f32s = |v: [__m256d; 2]| _mm256_set_m128(_mm256_cvtpd_ps(v[1]), _mm256_cvtpd_ps(v[0]));
        match (mode, &self.kind) {
            (Mode::Flat, _) => [_mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_set1_ps(1.0)],
            (Mode::Perspective, &Kind::Small { p0, e1, e2, inv_area, q }) => {
                let dy = (y - p0[1]) as f32;
                let p0x = _mm256_set1_pd(p0[0]);
                let dx = f32s([_mm256_sub_pd(x[0], p0x), _mm256_sub_pd(x[1], p0x)]);
                let ia = _mm256_set1_ps(inv_area);
                // `l1 = (dx·e2y − dy·e2x)·ia`, `l2 = (e1x·dy − e1y·dx)·ia`, `l0 = 1 − l1 − l2`.
                let l1 = _mm256_mul_ps(
                    _mm256_sub_ps(_mm256_mul_ps(dx, _mm256_set1_ps(e2[1])), _mm256_set1_ps(dy * e2[0])),
                    ia,
                );
                let l2 = _mm256_mul_ps(
                    _mm256_sub_ps(_mm256_set1_ps(e1[0] * dy), _mm256_mul_ps(_mm256_set1_ps(e1[1]), dx)),
                    ia,
                );
                let l0 = _mm256_sub_ps(_mm256_sub_ps(_mm256_set1_ps(1.0), l1), l2);
                let b = [
                    _mm256_mul_ps(l0, _mm256_set1_ps(q[0])),
                    _mm256_mul_ps(l1, _mm256_set1_ps(q[1])),
                    _mm256_mul_ps(l2, _mm256_set1_ps(q[2])),
                ];
                let r = _mm256_div_ps(_mm256_set1_ps(1.0), _mm256_add_ps(_mm256_add_ps(b[0], b[1]), b[2]));
                let ok = finite(r);
                [
                    select(ok, _mm256_mul_ps(b[0], r), l0),
                    select(ok, _mm256_mul_ps(b[1], r), l1),
                    select(ok, _mm256_mul_ps(b[2], r), l2),
                ]
            }
            (Mode::Perspective, Kind::General(g)) => {
                let rows = g.rows;
                // Per row, `r.x·x + (r.y·y + r.z·1)` where the constant part is the same for
                // every lane: `rows[i].dot((x, y, 1))`, as `DVec3::dot` orders it.
                let (rx, ry, rz) = (rows.map(|r| r.x), rows.map(|r| r.y * y), rows.map(|r| r.z * 1.0));
                let third = _mm256_set1_pd((1.0f32 / 3.0) as f64);
                let half = |x: __m256d| {
                    let dot = |i: usize| {
                        let b = _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(rx[i]), x), _mm256_set1_pd(ry[i]));
                        _mm256_add_pd(b, _mm256_set1_pd(rz[i]))
                    };
                    let (b0, b1, b2) = (dot(0), dot(1), dot(2));
                    let s = _mm256_add_pd(_mm256_add_pd(b0, b1), b2);
                    let abs = _mm256_andnot_pd(_mm256_set1_pd(-0.0), s);
                    let ok = _mm256_and_pd(
                        _mm256_cmp_pd::<_CMP_NEQ_UQ>(s, _mm256_setzero_pd()),
                        _mm256_cmp_pd::<_CMP_LT_OQ>(abs, _mm256_set1_pd(f64::INFINITY)),
                    );
                    let r = _mm256_div_pd(_mm256_set1_pd(1.0), s);
                    let w = |b: __m256d| _mm256_blendv_pd(third, _mm256_mul_pd(b, r), ok);
                    (w(b0), w(b1), w(b2))
                };
                let (lo, hi) = (half(x[0]), half(x[1]));
                [f32s([lo.0, hi.0]), f32s([lo.1, hi.1]), f32s([lo.2, hi.2])]
            }
            (Mode::Affine, _) => {
                let mut xs = [0.0f64; 8];
                // SAFETY: four doubles each into an array of eight.
                unsafe {
                    _mm256_storeu_pd(xs.as_mut_ptr(), x[0]);
                    _mm256_storeu_pd(xs.as_mut_ptr().add(4), x[1]);
                }
                let w = xs.map(|x| self.affine(x, y));
                [0, 1, 2].map(|i| load(&std::array::from_fn(|k| w[k][i])))
            }
        }
    }

    /// [`TriSetup::weights`] along the row of samples at NDC height `y`, for samples of a run
    /// (see [`RowWeights`]).
    #[inline(always)]
    pub fn row(&self, mode: Mode, y: f64) -> RowWeights<'_> {
        match (mode, &self.kind) {
            (Mode::Perspective, &Kind::Small { p0, e1, e2, inv_area, q }) => {
                let dy = (y - p0[1]) as f32;
                RowWeights::Small(SmallRow {
                    p0x: p0[0],
                    e1y: e1[1],
                    e2y: e2[1],
                    dy_e2x: dy * e2[0],
                    e1x_dy: e1[0] * dy,
                    inv_area,
                    q,
                })
            }
            _ => RowWeights::Other { setup: self, mode, y },
        }
    }

    /// The weights for `mode` at NDC point (x, y).
    #[inline]
    pub fn weights(&self, mode: Mode, x: f64, y: f64) -> [f32; 3] {
        match mode {
            Mode::Perspective => self.perspective(x, y),
            Mode::Flat => [0.0, 0.0, 1.0],
            Mode::Affine => self.affine(x, y),
        }
    }

    /// The weights for `mode` at NDC point (x, y) and their exact derivatives along NDC x and y:
    /// what texture filtering needs for the footprint of a sample. `step` is the sample spacing
    /// in NDC (used only by the rare affine weights over a near-clipped piece, which are
    /// differenced over one sample).
    ///
    /// Perspective-correct weights are `β = b / Σb` with `b` linear in (x, y) (the adjugate rows
    /// of `M`, or `b_i = l_i / w_i` with the screen-space barycentrics `l`), so
    /// `∂β_i/∂x = (∂b_i/∂x − β_i Σ_j ∂b_j/∂x) / Σb`: analytic per sample, no 2×2-quad differences,
    /// so the footprint is right at grazing angles and across a triangle. Flat weights are
    /// constant (zero derivatives).
    pub fn weights_with_derivatives(&self, mode: Mode, x: f64, y: f64, step: [f64; 2]) -> Gradient {
        match mode {
            Mode::Flat => Gradient { w: [0.0, 0.0, 1.0], dx: [0.0; 3], dy: [0.0; 3] },
            Mode::Perspective => self.perspective_gradient(x, y),
            Mode::Affine => match self.kind {
                Kind::Small { p0, e1, e2, inv_area, .. } => {
                    let (dl_dx, dl_dy) = Self::screen_gradient(e1, e2, inv_area);
                    Gradient { w: Self::screen(p0, e1, e2, inv_area, x, y), dx: dl_dx, dy: dl_dy }
                }
                Kind::General(_) => {
                    let w = self.affine(x, y);
                    let (hx, hy) = (0.5 * step[0], 0.5 * step[1]);
                    let diff = |a: [f32; 3], b: [f32; 3], h: f64| {
                        [0, 1, 2].map(|i| ((a[i] - b[i]) as f64 / (2.0 * h)) as f32)
                    };
                    let dx = diff(self.affine(x + hx, y), self.affine(x - hx, y), hx);
                    let dy = diff(self.affine(x, y + hy), self.affine(x, y - hy), hy);
                    Gradient { w, dx, dy }
                }
            },
        }
    }

    /// `∂l/∂x`, `∂l/∂y` of the small path's screen-space barycentrics (constant per triangle).
    #[inline(always)]
    fn screen_gradient(e1: [f32; 2], e2: [f32; 2], inv_area: f32) -> ([f32; 3], [f32; 3]) {
        let (l1x, l1y) = (e2[1] * inv_area, -e2[0] * inv_area);
        let (l2x, l2y) = (-e1[1] * inv_area, e1[0] * inv_area);
        ([-l1x - l2x, l1x, l2x], [-l1y - l2y, l1y, l2y])
    }

    fn perspective_gradient(&self, x: f64, y: f64) -> Gradient {
        match self.kind {
            Kind::Small { p0, e1, e2, inv_area, q } => {
                let l = Self::screen(p0, e1, e2, inv_area, x, y);
                let (lx, ly) = Self::screen_gradient(e1, e2, inv_area);
                let b = [l[0] * q[0], l[1] * q[1], l[2] * q[2]];
                let r = 1.0 / (b[0] + b[1] + b[2]);
                if !r.is_finite() {
                    return Gradient { w: l, dx: lx, dy: ly };
                }
                let w = [b[0] * r, b[1] * r, b[2] * r];
                let bx = [lx[0] * q[0], lx[1] * q[1], lx[2] * q[2]];
                let by = [ly[0] * q[0], ly[1] * q[1], ly[2] * q[2]];
                let (sx, sy) = (bx[0] + bx[1] + bx[2], by[0] + by[1] + by[2]);
                let dx = [0, 1, 2].map(|i| (bx[i] - w[i] * sx) * r);
                let dy = [0, 1, 2].map(|i| (by[i] - w[i] * sy) * r);
                Gradient { w, dx, dy }
            }
            Kind::General(ref g) => {
                let rows = g.rows;
                let p = DVec3::new(x, y, 1.0);
                let b = [rows[0].dot(p), rows[1].dot(p), rows[2].dot(p)];
                let s = b[0] + b[1] + b[2];
                if !(s != 0.0 && s.is_finite()) {
                    return Gradient { w: [1.0 / 3.0; 3], dx: [0.0; 3], dy: [0.0; 3] };
                }
                let r = 1.0 / s;
                let w = b.map(|v| v * r);
                let (sx, sy) = (rows[0].x + rows[1].x + rows[2].x, rows[0].y + rows[1].y + rows[2].y);
                let dx = [0, 1, 2].map(|i| ((rows[i].x - w[i] * sx) * r) as f32);
                let dy = [0, 1, 2].map(|i| ((rows[i].y - w[i] * sy) * r) as f32);
                Gradient { w: w.map(|v| v as f32), dx, dy }
            }
        }
    }

    /// The perspective weights' unnormalised numerators `b_i(x, y) = r_i · (x, y, 1)` as three
    /// linear functions of the NDC point (`β_i = b_i / Σ b_j`), for either kind of setup.
    fn numerators(&self) -> [DVec3; 3] {
        match self.kind {
            Kind::Small { p0, e1, e2, inv_area, q } => {
                // l_1 = ((x − p0x) e2y − (y − p0y) e2x) / 2A, l_2 = ((y − p0y) e1x − (x − p0x) e1y) / 2A.
                let ia = inv_area as f64;
                let (e1, e2) = ([e1[0] as f64, e1[1] as f64], [e2[0] as f64, e2[1] as f64]);
                let l1 = DVec3::new(e2[1] * ia, -e2[0] * ia, (p0[1] * e2[0] - p0[0] * e2[1]) * ia);
                let l2 = DVec3::new(-e1[1] * ia, e1[0] * ia, (p0[0] * e1[1] - p0[1] * e1[0]) * ia);
                let l0 = DVec3::Z - l1 - l2;
                [l0 * q[0] as f64, l1 * q[1] as f64, l2 * q[2] as f64]
            }
            Kind::General(ref g) => g.rows,
        }
    }

    fn affine(&self, x: f64, y: f64) -> [f32; 3] {
        let g = match &self.kind {
            Kind::Small { p0, e1, e2, inv_area, .. } => return Self::screen(*p0, *e1, *e2, *inv_area, x, y),
            Kind::General(g) => g,
        };
        let beta = self.perspective(x, y);
        if g.w.iter().all(|&w| w > 0.0) {
            let s = [0, 1, 2].map(|i| beta[i] as f64 * g.w[i]);
            let t = s[0] + s[1] + s[2];
            if t > 0.0 {
                return [(s[0] / t) as f32, (s[1] / t) as f32, (s[2] / t) as f32];
            }
            return beta;
        }
        affine_clipped(g.clip, x, y).map(|w| w.map(|v| v as f32)).unwrap_or(beta)
    }
}

/// [`TriSetup::weights`] of one setup at a fixed NDC height: what a run of samples along a row
/// evaluates per sample.
#[derive(Debug, Clone, Copy)]
pub enum RowWeights<'a> {
    /// Perspective-correct weights of a small triangle, its row-constant terms done.
    Small(SmallRow),
    /// Any other case: the setup's own weights at (x, y).
    Other {
        /// The setup.
        setup: &'a TriSetup,
        /// Interpolation mode.
        mode: Mode,
        /// NDC height of the row.
        y: f64,
    },
}

/// The small path's perspective weights at a fixed height `y`: [`TriSetup::perspective`] with
/// the products of `dy = (y − p0y) as f32` done once. Each is the same operation on the same
/// operands, so the weights are the same bits as per-sample [`TriSetup::weights`] gives.
#[derive(Debug, Clone, Copy)]
pub struct SmallRow {
    p0x: f64,
    e1y: f32,
    e2y: f32,
    /// `dy · e2x`.
    dy_e2x: f32,
    /// `e1x · dy`.
    e1x_dy: f32,
    inv_area: f32,
    q: [f32; 3],
}

impl SmallRow {
    /// The weights at NDC x (on the row's height).
    #[inline(always)]
    pub fn at(&self, x: f64) -> [f32; 3] {
        let dx = (x - self.p0x) as f32;
        let l1 = (dx * self.e2y - self.dy_e2x) * self.inv_area;
        let l2 = (self.e1x_dy - self.e1y * dx) * self.inv_area;
        let l = [1.0 - l1 - l2, l1, l2];
        let q = self.q;
        let b = [l[0] * q[0], l[1] * q[1], l[2] * q[2]];
        let r = 1.0 / (b[0] + b[1] + b[2]);
        if r.is_finite() { [b[0] * r, b[1] * r, b[2] * r] } else { l }
    }
}

impl RowWeights<'_> {
    /// The weights at NDC x (on the row's height).
    #[inline(always)]
    pub fn at(&self, x: f64) -> [f32; 3] {
        match self {
            RowWeights::Small(s) => s.at(x),
            RowWeights::Other { setup, mode, y } => setup.weights(*mode, x, *y),
        }
    }
}

/// Affine weights over the piece of the near-clipped triangle that contains (x, y).
fn affine_clipped(c: [Vec4; 3], x: f64, y: f64) -> Option<[f64; 3]> {
    // Clip in barycentric space: corner k of the polygon is a β triple.
    let d = |b: [f64; 3]| -> f64 { (0..3).map(|i| b[i] * (c[i].z as f64 + c[i].w as f64)).sum() };
    let corners = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut poly: Vec<[f64; 3]> = Vec::with_capacity(4);
    for i in 0..3 {
        let (a, b) = (corners[i], corners[(i + 1) % 3]);
        let (da, db) = (d(a), d(b));
        if da >= 0.0 {
            poly.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let s = da / (da - db);
            poly.push([a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s, a[2] + (b[2] - a[2]) * s]);
        }
    }
    if poly.len() < 3 {
        return None;
    }
    // Project the polygon's corners to NDC.
    let ndc = |b: [f64; 3]| -> (f64, f64) {
        let v: [f64; 3] = [0, 1, 3].map(|k| (0..3).map(|i| b[i] * c[i][k] as f64).sum());
        (v[0] / v[2], v[1] / v[2])
    };
    let p0 = ndc(poly[0]);
    let mut best: Option<[f64; 3]> = None;
    for k in 1..poly.len() - 1 {
        let (p1, p2) = (ndc(poly[k]), ndc(poly[k + 1]));
        let area = (p1.0 - p0.0) * (p2.1 - p0.1) - (p2.0 - p0.0) * (p1.1 - p0.1);
        if area == 0.0 || !area.is_finite() {
            continue;
        }
        let l1 = ((x - p0.0) * (p2.1 - p0.1) - (p2.0 - p0.0) * (y - p0.1)) / area;
        let l2 = ((p1.0 - p0.0) * (y - p0.1) - (x - p0.0) * (p1.1 - p0.1)) / area;
        let l0 = 1.0 - l1 - l2;
        let w = [0, 1, 2].map(|i| l0 * poly[0][i] + l1 * poly[k][i] + l2 * poly[k + 1][i]);
        let inside = l0 >= -1e-9 && l1 >= -1e-9 && l2 >= -1e-9;
        if inside || best.is_none() {
            best = Some(w);
            if inside {
                break;
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    fn tri() -> [Vec4; 3] {
        [Vec4::new(-1.0, -1.0, 0.0, 1.0), Vec4::new(2.0, -2.0, 1.0, 2.0), Vec4::new(0.0, 3.0, 2.0, 3.0)]
    }

    /// A triangle small enough for the small (f32) setup.
    fn small_tri() -> [Vec4; 3] {
        [Vec4::new(0.30, 0.20, 0.5, 1.0), Vec4::new(0.64, 0.40, 0.9, 2.0), Vec4::new(0.93, 0.66, 2.0, 3.0)]
    }

    #[test]
    fn weights_reproduce_the_vertices() {
        let s = TriSetup::new(tri());
        for (i, c) in tri().iter().enumerate() {
            let b = s.perspective((c.x / c.w) as f64, (c.y / c.w) as f64);
            for (k, v) in b.iter().enumerate() {
                assert!((v - if k == i { 1.0 } else { 0.0 }).abs() < 1e-6, "{b:?}");
            }
            let a = s.weights(Mode::Affine, (c.x / c.w) as f64, (c.y / c.w) as f64);
            assert!((a[i] - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn perspective_weights_project_back_to_the_point() {
        let s = TriSetup::new(tri());
        let c = tri();
        let (x, y) = (0.1, 0.2);
        let b = s.perspective(x, y);
        let p: Vec4 = c[0] * b[0] + c[1] * b[1] + c[2] * b[2];
        assert!(((p.x / p.w) as f64 - x).abs() < 1e-6 && ((p.y / p.w) as f64 - y).abs() < 1e-6);
    }

    #[test]
    fn small_and_general_paths_agree() {
        // A small triangle far from the centre, with very different depths per vertex.
        let c = small_tri();
        let small = TriSetup::new(c);
        assert!(matches!(small.kind, Kind::Small { .. }));
        let h = |v: Vec4| DVec3::new(v.x as f64, v.y as f64, v.w as f64);
        let rows = [h(c[1]).cross(h(c[2])), h(c[2]).cross(h(c[0])), h(c[0]).cross(h(c[1]))];
        let w = [c[0].w as f64, c[1].w as f64, c[2].w as f64];
        let general =
            TriSetup { kind: Kind::General(Box::new(General { rows, w, clip: c })), front: small.front };
        for (x, y) in [(0.31, 0.205), (0.305, 0.202), (0.315, 0.21), (0.31, 0.215)] {
            let (a, b) = (small.perspective(x, y), general.perspective(x, y));
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 2e-6, "{a:?} vs {b:?}");
            }
        }
        assert_eq!(small.front, general.front);
    }

    #[test]
    fn derivatives_match_central_differences() {
        let h = 1e-4;
        let small = small_tri();
        for c in [tri(), small] {
            let s = TriSetup::new(c);
            for mode in [Mode::Perspective, Mode::Affine] {
                let (x, y) = (0.31, 0.205);
                let g = s.weights_with_derivatives(mode, x, y, [h, h]);
                assert_eq!(g.w, s.weights(mode, x, y));
                let fx = |x: f64, y: f64| s.weights(mode, x, y);
                for i in 0..3 {
                    let nx = (fx(x + h, y)[i] - fx(x - h, y)[i]) as f64 / (2.0 * h);
                    let ny = (fx(x, y + h)[i] - fx(x, y - h)[i]) as f64 / (2.0 * h);
                    let tol = 2e-3 * (1.0 + nx.abs().max(ny.abs()));
                    assert!((g.dx[i] as f64 - nx).abs() < tol, "{mode:?} dx {i}: {} vs {nx}", g.dx[i]);
                    assert!((g.dy[i] as f64 - ny).abs() < tol, "{mode:?} dy {i}: {} vs {ny}", g.dy[i]);
                }
            }
            let flat = s.weights_with_derivatives(Mode::Flat, 0.0, 0.0, [h, h]);
            assert_eq!((flat.dx, flat.dy), ([0.0; 3], [0.0; 3]));
        }
    }

    #[test]
    fn plane_matches_the_weights_and_their_derivatives() {
        let small = small_tri();
        let uv = [glam::Vec2::new(0.0, 0.0), glam::Vec2::new(4.0, -1.0), glam::Vec2::new(-2.0, 3.0)];
        for c in [tri(), small] {
            let s = TriSetup::new(c);
            let plane = Plane2::new(&s, uv);
            for (x, y) in [(0.31, 0.205), (0.1, 0.2), (0.305, 0.202)] {
                let g = s.weights_with_derivatives(Mode::Perspective, x, y, [1e-4, 1e-4]);
                let lerp = |w: [f32; 3]| uv[0] * w[0] + uv[1] * w[1] + uv[2] * w[2];
                let (at, dx, dy) = plane.at(x, y).expect("finite");
                assert_eq!(plane.uv_at(x, y), Some(at), "the value alone is the same value");
                for (a, b) in [(at, lerp(g.w)), (dx, lerp(g.dx)), (dy, lerp(g.dy))] {
                    assert!((a - b).length() < 1e-4 * (1.0 + b.length()), "{a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn a_plane_row_steps_to_the_plane_values() {
        let s = TriSetup::new(tri());
        let plane = Plane2::new(&s, [Vec2::new(0.0, 0.0), Vec2::new(3.0, -1.0), Vec2::new(0.5, 2.0)]);
        let (x0, y, step) = (0.1, 0.2, [1e-3, 2e-3]);
        for derivatives in [true, false] {
            let mut out = Lookups::default();
            assert!(PlaneRow::new(&plane, x0, y, step).lookups(200, derivatives, &mut out));
            assert_eq!(out.len(), 200);
            for (k, l) in out.iter().enumerate() {
                let (uv, du, dv) = plane.at(x0 + k as f64 * step[0], y).expect("finite");
                let close = |a: Vec2, b: Vec2| (a - b).length() <= 1e-6 * (1.0 + b.length());
                assert!(close(l.uv, uv), "{k}: {} vs {uv}", l.uv);
                if derivatives {
                    assert!(close(l.dx, du * step[0] as f32) && close(l.dy, dv * step[1] as f32), "{k}");
                } else {
                    assert_eq!((l.dx, l.dy), (Vec2::ZERO, Vec2::ZERO));
                }
            }
        }
        // A row that reaches the horizon (denominator y) stops there.
        let horizon = Plane2 { nu: DVec3::new(1.0, 0.0, 0.0), nv: DVec3::ZERO, d: DVec3::new(0.0, 1.0, 0.0) };
        assert!(!PlaneRow::new(&horizon, 0.0, 0.0, step).lookups(3, true, &mut Lookups::default()));
    }

    #[test]
    fn plane_refuses_its_horizon() {
        // Denominator D·p = y: the horizon is the line y = 0.
        let plane = Plane2 { nu: DVec3::new(1.0, 0.0, 0.0), nv: DVec3::ZERO, d: DVec3::new(0.0, 1.0, 0.0) };
        assert!(plane.at(0.5, 0.0).is_none());
        assert!(plane.at(0.5, -0.0).is_none());
        assert!(plane.at(0.5, 1e-320).is_none(), "1/D overflows");
        for y in [0.0, -0.0, 1e-320] {
            assert!(plane.uv_at(0.5, y).is_none());
        }
        let (uv, dx, dy) = plane.at(0.5, 0.25).expect("finite off the horizon");
        assert_eq!(
            (uv, dx, dy),
            (glam::Vec2::new(2.0, 0.0), glam::Vec2::new(4.0, 0.0), glam::Vec2::new(-8.0, 0.0))
        );
    }

    #[test]
    fn row_weights_are_the_weights() {
        let small = small_tri();
        for c in [tri(), small] {
            let s = TriSetup::new(c);
            for mode in [Mode::Perspective, Mode::Affine, Mode::Flat] {
                for y in [0.205, 0.2, -0.3] {
                    let row = s.row(mode, y);
                    for x in [0.31, 0.305, 0.1, -0.7] {
                        assert_eq!(row.at(x).map(f32::to_bits), s.weights(mode, x, y).map(f32::to_bits));
                    }
                }
            }
        }
    }

    #[test]
    fn ccw_is_front() {
        assert!(TriSetup::new(tri()).front);
        let t = tri();
        assert!(!TriSetup::new([t[0], t[2], t[1]]).front);
    }
}
