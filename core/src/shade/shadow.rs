//! The shadow stage of the lit programs: how much of a light reaches a shaded point, from the
//! light's depth map (or, for a point light, the cube of six).
//!
//! **Takes** the world-space point, its triangle (world-space vertices, so its face normal and
//! its plane), the direction to the light, and the light's [`LightShadow`]: each map's world →
//! clip matrix and its window depths (`z/w·½ + ½`, 1 where nothing was drawn, texel `(i, j)` at
//! the centre `(i + ½, j + ½)`, row 0 at the top, as the rasterizer writes them); **gives** the
//! fraction of the light that is not blocked, in [0, 1].
//!
//! * **Receiver plane.** The depth compared at each texel the filter reads is the receiver's
//!   own plane (the triangle's, in the map's window space, where a plane's depth is affine in
//!   x and y for orthographic and perspective maps alike) at that texel's centre, not the
//!   point's depth: a plane lit at any angle compares equal to itself, so slope-scaled bias is
//!   not needed against acne (the map's texel holds the same plane's depth at the same centre).
//!   The plane is found from three points of it around the shaded point (so a large triangle
//!   that reaches behind the light has one too); where it cannot be (a triangle edge-on to the
//!   light) the point's own depth is compared.
//! * **Bias**, in texels of the map at the receiver (`T`, the world size of a texel there):
//!   the receiver is moved towards the light by `(bias + slope_bias · tan θ) · T` (tan θ at
//!   most 8) and along its face normal by `normal_offset · sin θ · T`, θ the angle between the
//!   face normal (turned towards the light) and the light.
//! * **Filter** (`pcf`): 1 compares the nearest texel; k ≥ 2 weighs the compares of the texels
//!   under a box of k − 1 texels centred on the point by the area each covers (2 is GL's
//!   bilinear-weighted LINEAR compare). Texels outside the map are lit (a map is fitted to
//!   what can cast a shadow on what is seen).
//! * **Cube** (a point light): the face is the major axis of the direction from the light, as
//!   for a cube map; each face's frustum reaches a few texels past its 90°, so a filter near a
//!   face's edge reads that face alone and no seam shows.

use glam::{Mat4, Vec3, Vec4};

/// How a light's maps are compared.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowParams {
    /// Texels towards the light.
    pub bias: f32,
    /// Texels towards the light per unit of tan θ.
    pub slope_bias: f32,
    /// Texels along the face normal per unit of sin θ.
    pub normal_offset: f32,
    /// Filter width in texels (1: nearest).
    pub pcf: u32,
}

/// The largest tan θ the slope-scaled bias uses (about 83°).
const MAX_TAN: f32 = 8.0;

/// One depth map of a light.
#[derive(Debug, Clone, Copy)]
pub struct ShadowFace<'a> {
    /// World → the map's clip space.
    pub clip: Mat4,
    /// Side in texels.
    pub size: u32,
    /// Window depths, row 0 at the top (`size²` of them).
    pub depth: &'a [f32],
    /// `2 / (size · |row 0 of clip|)`: times the clip `w` of a point, a texel's world size there.
    pub texel: f32,
    /// Per tile of `2^tile_shift` texels square, row by row (`tiles_x` a row), whether
    /// anything was drawn into it: a tile of 0 holds only the clear's 1s, which the vector
    /// lookups then take without reading the map. Empty: every tile may hold anything.
    pub drawn: &'a [u32],
    /// log₂ of the tiles' side.
    pub tile_shift: u32,
    /// Tiles per row.
    pub tiles_x: u32,
}

impl<'a> ShadowFace<'a> {
    /// The face for `clip` and its `depth` map of side `size`.
    pub fn new(clip: Mat4, size: u32, depth: &'a [f32]) -> Self {
        let row0 = Vec3::new(clip.x_axis.x, clip.y_axis.x, clip.z_axis.x);
        ShadowFace {
            clip,
            size,
            depth,
            texel: 2.0 / (size as f32 * row0.length()),
            drawn: &[],
            tile_shift: 0,
            tiles_x: 0,
        }
    }

    /// The face with `drawn`, per tile of `tile` texels square (a power of two), whether
    /// anything was drawn into it (a tile of 0 holds only 1s). Ignored unless it has one entry
    /// per tile.
    pub fn with_drawn(self, drawn: &'a [u32], tile: u32) -> Self {
        let tiles = self.size.div_ceil(tile.max(1)) as usize;
        if !tile.is_power_of_two() || drawn.len() != tiles * tiles {
            return self;
        }
        ShadowFace { drawn, tile_shift: tile.trailing_zeros(), tiles_x: tiles as u32, ..self }
    }

    /// Lanes of `read` (texel `(i, j)` in the map) whose tile anything was drawn into.
    ///
    /// # Safety
    /// Every lane of `read` must be a texel of the map.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn drawn_avx2(
        &self,
        read: std::arch::x86_64::__m256,
        (i, j): (std::arch::x86_64::__m256i, std::arch::x86_64::__m256i),
    ) -> std::arch::x86_64::__m256 {
        use std::arch::x86_64::*;
        if self.drawn.is_empty() {
            return read;
        }
        let shift = _mm_cvtsi32_si128(self.tile_shift as i32);
        let tile = _mm256_add_epi32(
            _mm256_mullo_epi32(_mm256_srl_epi32(j, shift), _mm256_set1_epi32(self.tiles_x as i32)),
            _mm256_srl_epi32(i, shift),
        );
        // SAFETY: a texel's tile is one of `drawn`'s (`with_drawn` checked its length); the
        // lanes not read read nothing.
        let d = unsafe {
            _mm256_mask_i32gather_epi32::<4>(
                _mm256_setzero_si256(),
                self.drawn.as_ptr().cast(),
                tile,
                _mm256_castps_si256(read),
            )
        };
        _mm256_and_ps(read, _mm256_castsi256_ps(_mm256_cmpgt_epi32(d, _mm256_setzero_si256())))
    }
}

/// A light's shadow: one map (directional, spot), or a cube of six around `position` (point),
/// each face then at its GL index (+x, −x, +y, −y, +z, −z) or absent where nothing it would
/// see is visible.
#[derive(Debug, Clone)]
pub struct LightShadow<'a> {
    /// How the maps are compared.
    pub params: ShadowParams,
    /// The maps.
    pub faces: Vec<Option<ShadowFace<'a>>>,
    /// For a cube, the light's position.
    pub cube: Option<Vec3>,
    /// For a directional light, the unit direction towards it (then a triangle's bias and
    /// plane are the same at every sample: [`LightShadow::triangle`]).
    pub to_light: Option<Vec3>,
}

/// A triangle as a one-map light (directional or spot) sees it, set up once per run of its
/// samples: its vertices in the map's clip space (a sample's clip coordinates are their sum
/// weighted by its position's weights, clip space being linear in world space), moved by the
/// bias where the bias is the same all over the triangle (a directional light's), and the
/// gradient of its plane's window depth (constant over a plane, orthographic or perspective).
#[derive(Debug, Clone, Copy)]
pub struct ShadowTri {
    clip: [Vec4; 3],
    gradient: Option<(f32, f32)>,
    /// Where the bias changes along the triangle (a spot light's): its face normal, for the bias
    /// found at each sample.
    normal: Option<Vec3>,
}

impl LightShadow<'_> {
    /// The set-up of triangle `tri` (world space) for a light with one map (directional or
    /// spot): the same bias, plane and compare as [`LightShadow::visibility`], found once for
    /// the triangle where it can be; `None` for a cube.
    pub fn triangle(&self, tri: [Vec3; 3]) -> Option<ShadowTri> {
        if self.cube.is_some() {
            return None;
        }
        let face = self.faces.first().copied().flatten()?;
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize_or_zero();
        let Some(l) = self.to_light else {
            // A spot light: the plane's gradient from three points around the centroid (in
            // front of the light, where its samples are), the bias per sample.
            let centre = (tri[0] + tri[1] + tri[2]) / 3.0;
            let c = face.clip * centre.extend(1.0);
            let t = face.texel * c.w.abs().max(1e-6);
            let e1 = (tri[1] - tri[0]).normalize_or_zero() * (4.0 * t);
            let plane = Plane::through(&face, [centre, centre + e1, centre + n.cross(e1)]);
            return Some(ShadowTri {
                clip: tri.map(|v| face.clip * v.extend(1.0)),
                gradient: plane.map(|p| (p.a, p.b)),
                normal: Some(n),
            });
        };
        let offset = self.offset(n, l, face.texel);
        let moved = tri.map(|v| v + offset);
        let gradient = Plane::through(&face, moved).map(|p| (p.a, p.b));
        Some(ShadowTri { clip: moved.map(|v| face.clip * v.extend(1.0)), gradient, normal: None })
    }

    /// The fraction of the light reaching the point of weights `w` (its position's) on the
    /// triangle set up as `t`, `l` the unit direction from it to the light.
    #[inline]
    pub fn visibility_at(&self, t: &ShadowTri, w: [f32; 3], l: Vec3) -> f32 {
        let Some(face) = self.faces.first().copied().flatten() else { return 1.0 };
        let mut c = t.clip[0] * w[0] + t.clip[1] * w[1] + t.clip[2] * w[2];
        if let Some(n) = t.normal {
            if c.w.is_nan() || c.w <= 0.0 {
                return 1.0;
            }
            c += face.clip * self.offset(n, l, face.texel * c.w).extend(0.0);
        }
        let Some((x, y, z)) = window_of(&face, c) else { return 1.0 };
        let (a, b) = t.gradient.unwrap_or((0.0, 0.0));
        filter(&face, self.params.pcf, x, y, (z, a, b))
    }

    /// [`LightShadow::visibility_at`] at eight points of the triangle, of position weights
    /// `w` (lane `k` of `w[i]` the point's weight `i`), lane by lane the same operations, so the
    /// same bits: the window positions and, for the nearest texel, the compare as vectors; a
    /// wider filter, or a spot light's bias per point, point by point.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(crate) fn visibility_avx2(
        &self,
        t: &ShadowTri,
        w: &[std::arch::x86_64::__m256; 3],
        l: Vec3,
    ) -> std::arch::x86_64::__m256 {
        use super::simd::{finite, select};
        use std::arch::x86_64::*;
        let Some(face) = self.faces.first().copied().flatten() else { return _mm256_set1_ps(1.0) };
        if t.normal.is_some() {
            return self.visibility_lanes(t, w, l);
        }
        // The clip coordinates `clip[0]·w0 + clip[1]·w1 + clip[2]·w2` (as `Vec4` orders
        // them), then the window position, as `window_of`.
        let c = t.clip;
        let at = |i: usize| {
            let ab = _mm256_add_ps(
                _mm256_mul_ps(_mm256_set1_ps(c[0][i]), w[0]),
                _mm256_mul_ps(_mm256_set1_ps(c[1][i]), w[1]),
            );
            _mm256_add_ps(ab, _mm256_mul_ps(_mm256_set1_ps(c[2][i]), w[2]))
        };
        let cw = at(3);
        let (half, s) = (_mm256_set1_ps(0.5), _mm256_set1_ps(face.size as f32));
        let x = _mm256_mul_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_div_ps(at(0), cw), half), half), s);
        let y = _mm256_mul_ps(_mm256_sub_ps(half, _mm256_mul_ps(_mm256_div_ps(at(1), cw), half)), s);
        let z = _mm256_add_ps(_mm256_mul_ps(_mm256_div_ps(at(2), cw), half), half);
        let valid = _mm256_and_ps(
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(cw, _mm256_setzero_ps()), finite(x)),
            _mm256_and_ps(finite(y), finite(z)),
        );
        let (a, b) = t.gradient.unwrap_or((0.0, 0.0));
        let one = _mm256_set1_ps(1.0);
        let n = face.size as usize;
        if face.depth.len() >= n * n && self.params.pcf > 1 {
            // SAFETY: the map holds its `n²` texels.
            return unsafe { box_avx2(&face, self.params.pcf, (x, y, z), (a, b), valid) };
        }
        if face.depth.len() < n * n {
            return filter_lanes(&face, self.params.pcf, (x, y, z), (a, b), valid);
        }
        // `filter`'s nearest texel: in the map where `floor` is in [0, n), and then it is the
        // texel's index, exactly, as an `f32`.
        let (fx, fy) = (_mm256_floor_ps(x), _mm256_floor_ps(y));
        let (zero, size) = (_mm256_setzero_ps(), _mm256_set1_ps(face.size as f32));
        let inside = _mm256_and_ps(
            _mm256_and_ps(
                valid,
                _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(fx, zero), _mm256_cmp_ps::<_CMP_GE_OQ>(fy, zero)),
            ),
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(fx, size), _mm256_cmp_ps::<_CMP_LT_OQ>(fy, size)),
        );
        if _mm256_movemask_ps(inside) == 0 {
            return one;
        }
        // `z + a·(i + ½ − x) + b·(j + ½ − y)`.
        let zr = _mm256_add_ps(
            _mm256_add_ps(z, _mm256_mul_ps(_mm256_set1_ps(a), _mm256_sub_ps(_mm256_add_ps(fx, half), x))),
            _mm256_mul_ps(_mm256_set1_ps(b), _mm256_sub_ps(_mm256_add_ps(fy, half), y)),
        );
        let (i, j) =
            (_mm256_cvttps_epi32(_mm256_and_ps(fx, inside)), _mm256_cvttps_epi32(_mm256_and_ps(fy, inside)));
        let index = _mm256_add_epi32(_mm256_mullo_epi32(j, _mm256_set1_epi32(face.size as i32)), i);
        // SAFETY: the lanes of `inside` are texels of the map.
        let read = unsafe { face.drawn_avx2(inside, (i, j)) };
        // SAFETY: the lanes gathered are inside the map (`j·n + i < n² ≤ depth.len()`); the
        // others read nothing, and take the clear's 1 that their tile holds.
        let d = if _mm256_movemask_ps(read) == 0 {
            one
        } else {
            unsafe { _mm256_mask_i32gather_ps::<4>(one, face.depth.as_ptr(), index, read) }
        };
        let lit = _mm256_or_ps(
            _mm256_cmp_ps::<_CMP_LE_OQ>(zr, d),
            _mm256_xor_ps(inside, _mm256_castsi256_ps(_mm256_set1_epi32(-1))),
        );
        select(lit, one, zero)
    }

    /// [`LightShadow::visibility_at`] lane by lane (out of line: its lanes' unpacking is not
    /// to be hoisted into the vector path).
    #[cfg(target_arch = "x86_64")]
    #[inline(never)]
    #[target_feature(enable = "avx2")]
    fn visibility_lanes(
        &self,
        t: &ShadowTri,
        w: &[std::arch::x86_64::__m256; 3],
        l: Vec3,
    ) -> std::arch::x86_64::__m256 {
        use super::simd::{lanes, load};
        let w = w.map(|v| lanes(v));
        load(&std::array::from_fn(|k| self.visibility_at(t, [w[0][k], w[1][k], w[2][k]], l)))
    }

    /// The bias's offset of a receiver with face normal `n` (unit, either side), `l` towards
    /// the light, `t` the world size of a texel there.
    #[inline]
    fn offset(&self, n: Vec3, l: Vec3, t: f32) -> Vec3 {
        let n = if n.dot(l) < 0.0 { -n } else { n };
        let cos = n.dot(l).clamp(0.0, 1.0);
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let tan = if cos > 0.0 { (sin / cos).min(MAX_TAN) } else { MAX_TAN };
        let q = &self.params;
        l * ((q.bias + q.slope_bias * tan) * t) + n * (q.normal_offset * sin * t)
    }

    /// The fraction of the light reaching `p` on the triangle `tri` (world space), `l` the unit
    /// direction from `p` to the light.
    pub fn visibility(&self, p: Vec3, tri: [Vec3; 3], l: Vec3) -> f32 {
        let face = match self.cube {
            Some(c) => self.faces.get(cube_face(p - c)).copied().flatten(),
            None => self.faces.first().copied().flatten(),
        };
        let Some(face) = face else { return 1.0 };
        let c = face.clip * p.extend(1.0);
        if c.w.is_nan() || c.w <= 0.0 {
            // Behind the light's eye: nothing there shadows it.
            return 1.0;
        }
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize_or_zero();
        let t = face.texel * c.w;
        let q = p + self.offset(n, l, t);
        let Some((x, y, z)) = window(&face, q) else { return 1.0 };
        // The plane through three points of it around the (moved) point, a few texels apart:
        // all in front of the light wherever the point is, however large the triangle.
        let e1 = (tri[1] - tri[0]).normalize_or_zero() * (4.0 * t);
        let e2 = n.cross(e1);
        let plane = Plane::through(&face, [q, q + e1, q + e2]);
        // Relative to the point: its own depth, and the plane's gradient.
        let (a, b) = plane.map_or((0.0, 0.0), |p| (p.a, p.b));
        filter(&face, self.params.pcf, x, y, (z, a, b))
    }
}

/// The cube face (GL order) of direction `d`: its major axis.
pub fn cube_face(d: Vec3) -> usize {
    let a = d.abs();
    if a.x >= a.y && a.x >= a.z {
        usize::from(d.x < 0.0)
    } else if a.y >= a.z {
        2 + usize::from(d.y < 0.0)
    } else {
        4 + usize::from(d.z < 0.0)
    }
}

/// `p` in `face`'s window space (x, y in texels from the top left, z the window depth), or
/// `None` behind the light or not finite.
#[inline]
fn window(face: &ShadowFace<'_>, p: Vec3) -> Option<(f32, f32, f32)> {
    window_of(face, face.clip * p.extend(1.0))
}

/// Clip coordinates `c` of `face` in its window space, as [`window`].
#[inline]
fn window_of(face: &ShadowFace<'_>, c: Vec4) -> Option<(f32, f32, f32)> {
    if c.w.is_nan() || c.w <= 0.0 {
        return None;
    }
    let s = face.size as f32;
    let (x, y, z) = (c.x / c.w, c.y / c.w, c.z / c.w);
    let out = ((x * 0.5 + 0.5) * s, (0.5 - y * 0.5) * s, z * 0.5 + 0.5);
    (out.0.is_finite() && out.1.is_finite() && out.2.is_finite()).then_some(out)
}

/// The gradient of a plane's window depth in window x and y: `z = a·x + b·y + c`.
#[derive(Debug, Clone, Copy)]
struct Plane {
    a: f32,
    b: f32,
}

impl Plane {
    /// The plane through the points `tri` in `face`'s window space, or `None` where one is
    /// behind the light or they are edge-on to it (their window-space area vanishes).
    fn through(face: &ShadowFace<'_>, tri: [Vec3; 3]) -> Option<Plane> {
        let [p0, p1, p2] = [window(face, tri[0])?, window(face, tri[1])?, window(face, tri[2])?];
        let (x1, y1, z1) = (p1.0 - p0.0, p1.1 - p0.1, p1.2 - p0.2);
        let (x2, y2, z2) = (p2.0 - p0.0, p2.1 - p0.1, p2.2 - p0.2);
        let det = x1 * y2 - x2 * y1;
        // Less than a hundredth of a texel's area: edge-on.
        if det.is_nan() || det.abs() <= 1e-2 {
            return None;
        }
        let a = (z1 * y2 - z2 * y1) / det;
        let b = (x1 * z2 - x2 * z1) / det;
        (a.is_finite() && b.is_finite()).then_some(Plane { a, b })
    }
}

/// The filtered compare at window position `(x, y)` of `face`, the receiver's depth at a
/// texel centre `(cx, cy)` being `z + a·(cx − x) + b·(cy − y)` (relative to the point, so that
/// the steps stay small however far the point is from the map's corner): 1 lit, 0 in shadow.
#[inline]
fn filter(face: &ShadowFace<'_>, pcf: u32, x: f32, y: f32, (z, a, b): (f32, f32, f32)) -> f32 {
    let n = face.size as i64;
    let at = |i: i64, j: i64| z + a * (i as f32 + 0.5 - x) + b * (j as f32 + 0.5 - y);
    if pcf <= 1 {
        let (i, j) = (x.floor() as i64, y.floor() as i64);
        if i < 0 || j < 0 || i >= n || j >= n {
            return 1.0;
        }
        return if at(i, j) <= face.depth[(j * n + i) as usize] { 1.0 } else { 0.0 };
    }
    // A box of `w` texels centred on (x, y); each texel weighted by the part of it under the
    // box: at most `pcf` texels along each axis, from `(i0, j0)`.
    let k = pcf.min(MAX_TAPS as u32) as usize;
    let w = (pcf - 1) as f32;
    let (x0, y0) = (x - w / 2.0, y - w / 2.0);
    let (i0, j0) = (x0.floor() as i64, y0.floor() as i64);
    let weights = |lo: f32, first: i64| {
        let mut out = [0.0f32; MAX_TAPS];
        for (t, o) in out.iter_mut().enumerate().take(k) {
            let c = (first + t as i64) as f32;
            *o = ((lo + w).min(c + 1.0) - lo.max(c)).max(0.0);
        }
        out
    };
    let (wx, wy) = (weights(x0, i0), weights(y0, j0));
    let inside = i0 >= 0 && j0 >= 0 && i0 + k as i64 <= n && j0 + k as i64 <= n;
    let mut sum = 0.0;
    for (u, &wv) in wy.iter().enumerate().take(k) {
        let j = j0 + u as i64;
        let mut row = 0.0;
        if inside {
            let texels = &face.depth[(j * n + i0) as usize..][..k];
            let z = at(i0, j);
            for (t, (&d, &wu)) in texels.iter().zip(&wx).enumerate() {
                row += if z + a * t as f32 <= d { wu } else { 0.0 };
            }
        } else {
            for (t, &wu) in wx.iter().enumerate().take(k) {
                let i = i0 + t as i64;
                let lit = i < 0 || j < 0 || i >= n || j >= n || at(i, j) <= face.depth[(j * n + i) as usize];
                row += if lit { wu } else { 0.0 };
            }
        }
        sum += wv * row;
    }
    (sum / (w * w)).clamp(0.0, 1.0)
}

/// [`filter`] lane by lane at eight window positions `(x, y, z)`, lanes not `valid` lit.
#[cfg(target_arch = "x86_64")]
#[inline(never)]
#[target_feature(enable = "avx2")]
fn filter_lanes(
    face: &ShadowFace<'_>,
    pcf: u32,
    (x, y, z): (std::arch::x86_64::__m256, std::arch::x86_64::__m256, std::arch::x86_64::__m256),
    (a, b): (f32, f32),
    valid: std::arch::x86_64::__m256,
) -> std::arch::x86_64::__m256 {
    use super::simd::{lanes, load};
    let (x, y, z, valid) = (lanes(x), lanes(y), lanes(z), std::arch::x86_64::_mm256_movemask_ps(valid));
    load(&std::array::from_fn(|k| {
        if valid >> k & 1 == 1 { filter(face, pcf, x[k], y[k], (z[k], a, b)) } else { 1.0 }
    }))
}

/// [`filter`]'s box (`pcf` ≥ 2) at eight window positions `(x, y, z)` at once, lanes not
/// `valid` lit: each lane the same operations in the same order (the same weights, the same
/// compare, inside the map and at its edges), so the same bits.
///
/// # Safety
/// `face.depth` must hold `face.size²` texels.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn box_avx2(
    face: &ShadowFace<'_>,
    pcf: u32,
    (x, y, z): (std::arch::x86_64::__m256, std::arch::x86_64::__m256, std::arch::x86_64::__m256),
    (a, b): (f32, f32),
    valid: std::arch::x86_64::__m256,
) -> std::arch::x86_64::__m256 {
    use super::simd::select;
    use std::arch::x86_64::*;
    let k = pcf.min(MAX_TAPS as u32) as usize;
    let w = (pcf - 1) as f32;
    let (zero, one, half) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0), _mm256_set1_ps(0.5));
    let (av, bv, n) = (_mm256_set1_ps(a), _mm256_set1_ps(b), _mm256_set1_ps(face.size as f32));
    let wv = _mm256_set1_ps(w);
    let (x0, y0) = (_mm256_sub_ps(x, _mm256_set1_ps(w / 2.0)), _mm256_sub_ps(y, _mm256_set1_ps(w / 2.0)));
    let (i0, j0) = (_mm256_floor_ps(x0), _mm256_floor_ps(y0));
    let kf = _mm256_set1_ps(k as f32);
    // `i0 ≥ 0 && j0 ≥ 0 && i0 + k ≤ n && j0 + k ≤ n`.
    let inside = _mm256_and_ps(
        _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(i0, zero), _mm256_cmp_ps::<_CMP_GE_OQ>(j0, zero)),
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_LE_OQ>(_mm256_add_ps(i0, kf), n),
            _mm256_cmp_ps::<_CMP_LE_OQ>(_mm256_add_ps(j0, kf), n),
        ),
    );
    // Tap `t`'s weight along an axis: `((lo + w).min(c + 1) − lo.max(c)).max(0)`, `c = first + t`.
    let weight = |lo: __m256, c: __m256| {
        let hi = _mm256_min_ps(_mm256_add_ps(lo, wv), _mm256_add_ps(c, one));
        _mm256_max_ps(_mm256_sub_ps(hi, _mm256_max_ps(lo, c)), zero)
    };
    // The receiver's depth at texel centre (i, j): `z + a·(i + ½ − x) + b·(j + ½ − y)`.
    let at = |i: __m256, j: __m256| {
        let ax = _mm256_mul_ps(av, _mm256_sub_ps(_mm256_add_ps(i, half), x));
        _mm256_add_ps(_mm256_add_ps(z, ax), _mm256_mul_ps(bv, _mm256_sub_ps(_mm256_add_ps(j, half), y)))
    };
    let in_map = |i: __m256, j: __m256| {
        _mm256_and_ps(
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(i, zero), _mm256_cmp_ps::<_CMP_GE_OQ>(j, zero)),
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(i, n), _mm256_cmp_ps::<_CMP_LT_OQ>(j, n)),
        )
    };
    let size = _mm256_set1_epi32(face.size as i32);
    // The lanes whose box may read a tile anything was drawn into: a box inside the map and
    // inside one tile reads that tile's texels alone; any other reads as it would.
    let may_read = if face.drawn.is_empty() {
        _mm256_castsi256_ps(_mm256_set1_epi32(-1))
    } else {
        let whole = _mm256_and_ps(valid, inside);
        let (ii, jj) =
            (_mm256_cvttps_epi32(_mm256_and_ps(i0, whole)), _mm256_cvttps_epi32(_mm256_and_ps(j0, whole)));
        let (m, last) = (_mm256_set1_epi32((1 << face.tile_shift) - 1), _mm256_set1_epi32(k as i32 - 1));
        let side = _mm256_set1_epi32(1 << face.tile_shift);
        let fits = |c: __m256i| _mm256_cmpgt_epi32(side, _mm256_add_epi32(_mm256_and_si256(c, m), last));
        let one_tile = _mm256_and_ps(whole, _mm256_castsi256_ps(_mm256_and_si256(fits(ii), fits(jj))));
        // SAFETY: the lanes of `one_tile` are texels of the map.
        let drawn = unsafe { face.drawn_avx2(one_tile, (ii, jj)) };
        _mm256_or_ps(drawn, _mm256_xor_ps(one_tile, _mm256_castsi256_ps(_mm256_set1_epi32(-1))))
    };
    // Where every valid lane's box is inside the map, a 2-wide box reads each row's two
    // texels as one 64-bit pair: half the gathered elements.
    let pairs = k == 2 && _mm256_movemask_ps(_mm256_andnot_ps(inside, valid)) == 0;
    let mut sum = zero;
    for u in 0..k {
        let j = _mm256_add_ps(j0, _mm256_set1_ps(u as f32));
        let wy = weight(y0, j);
        let z_row = at(i0, j);
        let mut row = zero;
        if pairs {
            let texel = _mm256_and_ps(valid, inside);
            let read = _mm256_and_ps(texel, may_read);
            let d = if _mm256_movemask_ps(read) == 0 {
                [one, one]
            } else {
                let (ii, jj) = (
                    _mm256_cvttps_epi32(_mm256_and_ps(i0, read)),
                    _mm256_cvttps_epi32(_mm256_and_ps(j, read)),
                );
                let index = _mm256_add_epi32(_mm256_mullo_epi32(jj, size), ii);
                // SAFETY: for the lanes read, texels `index` and `index + 1` are in the map (the
                // box is inside it); the others read nothing.
                unsafe { pair_gather(face.depth, index, read) }
            };
            for (t, d) in d.into_iter().enumerate() {
                let tf = _mm256_set1_ps(t as f32);
                let wx = weight(x0, _mm256_add_ps(i0, tf));
                let receiver = _mm256_add_ps(z_row, _mm256_mul_ps(av, tf));
                let not_read = _mm256_xor_ps(texel, _mm256_castsi256_ps(_mm256_set1_epi32(-1)));
                let lit = _mm256_or_ps(not_read, _mm256_cmp_ps::<_CMP_LE_OQ>(receiver, d));
                row = _mm256_add_ps(row, _mm256_and_ps(lit, wx));
            }
            sum = _mm256_add_ps(sum, _mm256_mul_ps(wy, row));
            continue;
        }
        for t in 0..k {
            let tf = _mm256_set1_ps(t as f32);
            let i = _mm256_add_ps(i0, tf);
            let wx = weight(x0, i);
            // Inside the map every tap is `z_row + a·t`; at its edges each tap's own plane depth.
            let receiver = select(inside, _mm256_add_ps(z_row, _mm256_mul_ps(av, tf)), at(i, j));
            let texel = _mm256_and_ps(valid, in_map(i, j));
            let (ii, jj) =
                (_mm256_cvttps_epi32(_mm256_and_ps(i, texel)), _mm256_cvttps_epi32(_mm256_and_ps(j, texel)));
            let index = _mm256_add_epi32(_mm256_mullo_epi32(jj, size), ii);
            let read = _mm256_and_ps(texel, may_read);
            // SAFETY: the lanes gathered are texels of the map (`j·n + i < n²`, the caller's
            // promise); the others read nothing (a texel of a tile nothing was drawn into takes
            // the clear's 1 it holds).
            let d = if _mm256_movemask_ps(read) == 0 {
                one
            } else {
                unsafe { _mm256_mask_i32gather_ps::<4>(one, face.depth.as_ptr(), index, read) }
            };
            let not_read = _mm256_xor_ps(texel, _mm256_castsi256_ps(_mm256_set1_epi32(-1)));
            let lit = _mm256_or_ps(not_read, _mm256_cmp_ps::<_CMP_LE_OQ>(receiver, d));
            row = _mm256_add_ps(row, _mm256_and_ps(lit, wx));
        }
        sum = _mm256_add_ps(sum, _mm256_mul_ps(wy, row));
    }
    let v = _mm256_min_ps(_mm256_max_ps(_mm256_div_ps(sum, _mm256_set1_ps(w * w)), zero), one);
    select(valid, v, one)
}

/// Texels `index` and `index + 1` of `depth` in the lanes of `read` (1 in the others), as
/// two vectors: the first texels, then the second.
///
/// # Safety
/// For every lane of `read`, `index + 1` must be a texel of `depth`.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn pair_gather(
    depth: &[f32],
    index: std::arch::x86_64::__m256i,
    read: std::arch::x86_64::__m256,
) -> [std::arch::x86_64::__m256; 2] {
    use std::arch::x86_64::*;
    let ones = _mm256_castps_si256(_mm256_set1_ps(1.0));
    let mask = _mm256_castps_si256(read);
    let half = |lo: bool| {
        let (ix, m) = if lo {
            (_mm256_castsi256_si128(index), _mm256_castsi256_si128(mask))
        } else {
            (_mm256_extracti128_si256::<1>(index), _mm256_extracti128_si256::<1>(mask))
        };
        // SAFETY: the caller's promise: each lane read is two texels of `depth`.
        _mm256_castsi256_ps(unsafe {
            _mm256_mask_i32gather_epi64::<4>(ones, depth.as_ptr().cast(), ix, _mm256_cvtepi32_epi64(m))
        })
    };
    // Lanes 0–3 as (first, second) pairs, then 4–7: [a0 b0 a1 b1 | a2 b2 a3 b3], [a4 b4 … ].
    let (lo, hi) = (half(true), half(false));
    let first = _mm256_shuffle_ps::<0x88>(lo, hi);
    let second = _mm256_shuffle_ps::<0xdd>(lo, hi);
    // [a0 a1 a4 a5 | a2 a3 a6 a7] → a0 … a7.
    let order = |v: __m256| _mm256_castpd_ps(_mm256_permute4x64_pd::<0xd8>(_mm256_castps_pd(v)));
    [order(first), order(second)]
}

/// The most texels a filter reads along an axis.
const MAX_TAPS: usize = 16;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_faces_follow_the_major_axis_in_gl_order() {
        let d = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
        for (k, d) in d.iter().enumerate() {
            assert_eq!(cube_face(*d + Vec3::splat(0.1)), k);
        }
    }

    #[test]
    fn the_box_filter_weighs_texels_by_area_and_two_is_bilinear() {
        // A 4 × 4 map, the left half nearer (0.2) than a receiver at 0.5, the right half clear.
        let depth: Vec<f32> = (0..16).map(|k| if k % 4 < 2 { 0.2 } else { 1.0 }).collect();
        let face = ShadowFace::new(Mat4::IDENTITY, 4, &depth);
        let at = (0.5, 0.0, 0.0);
        assert_eq!(filter(&face, 1, 1.9, 1.5, at), 0.0);
        assert_eq!(filter(&face, 1, 2.1, 1.5, at), 1.0);
        // Bilinear: at x = 2.0 the texels of centres 1.5 and 2.5 weigh a half each.
        assert!((filter(&face, 2, 2.0, 1.5, at) - 0.5).abs() < 1e-6);
        assert!((filter(&face, 2, 2.25, 1.5, at) - 0.75).abs() < 1e-6);
        // Width 3: a box of 2 texels, from 1.25 to 3.25: a quarter of it in shadow.
        assert!((filter(&face, 3, 2.25, 1.5, at) - 0.625).abs() < 1e-6);
        // Outside the map: lit.
        assert_eq!(filter(&face, 1, -3.0, 1.5, at), 1.0);
    }
}
