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

/// Per-triangle setup for barycentrics: the rows of the adjugate of `M`.
#[derive(Debug, Clone, Copy)]
pub struct TriSetup {
    rows: [DVec3; 3],
    /// Clip-space w of the three vertices.
    w: [f64; 3],
    /// Clip-space vertices (for the rare affine-over-clipped-piece case).
    clip: [Vec4; 3],
    /// `det M > 0`: counter-clockwise in NDC, a front face.
    pub front: bool,
}

impl TriSetup {
    /// Sets up the triangle with clip-space vertices `c`.
    #[inline]
    pub fn new(c: [Vec4; 3]) -> Self {
        let h = |v: Vec4| DVec3::new(v.x as f64, v.y as f64, v.w as f64);
        let (c0, c1, c2) = (h(c[0]), h(c[1]), h(c[2]));
        let rows = [c1.cross(c2), c2.cross(c0), c0.cross(c1)];
        let det = c0.dot(rows[0]);
        TriSetup { rows, w: [c0.z, c1.z, c2.z], clip: c, front: det > 0.0 }
    }

    /// Perspective-correct barycentrics at NDC point (x, y). Always finite, summing to 1.
    #[inline]
    pub fn perspective(&self, x: f64, y: f64) -> [f64; 3] {
        let p = DVec3::new(x, y, 1.0);
        let b = [self.rows[0].dot(p), self.rows[1].dot(p), self.rows[2].dot(p)];
        let s = b[0] + b[1] + b[2];
        if s != 0.0 && s.is_finite() {
            let r = 1.0 / s;
            [b[0] * r, b[1] * r, b[2] * r]
        } else {
            [1.0 / 3.0; 3]
        }
    }

    /// The weights for `mode` at NDC point (x, y).
    #[inline]
    pub fn weights(&self, mode: Mode, x: f64, y: f64) -> [f64; 3] {
        match mode {
            Mode::Perspective => self.perspective(x, y),
            Mode::Flat => [0.0, 0.0, 1.0],
            Mode::Affine => self.affine(x, y),
        }
    }

    fn affine(&self, x: f64, y: f64) -> [f64; 3] {
        let beta = self.perspective(x, y);
        if self.w.iter().all(|&w| w > 0.0) {
            let s = [beta[0] * self.w[0], beta[1] * self.w[1], beta[2] * self.w[2]];
            let t = s[0] + s[1] + s[2];
            if t > 0.0 {
                return [s[0] / t, s[1] / t, s[2] / t];
            }
            return beta;
        }
        self.affine_clipped(x, y).unwrap_or(beta)
    }

    /// Affine weights over the piece of the near-clipped triangle that contains (x, y).
    fn affine_clipped(&self, x: f64, y: f64) -> Option<[f64; 3]> {
        // Clip in barycentric space: corner k of the polygon is a β triple.
        let d = |b: [f64; 3]| -> f64 {
            let c = self.clip;
            (0..3).map(|i| b[i] * (c[i].z as f64 + c[i].w as f64)).sum()
        };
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
            let c = self.clip;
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
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> [Vec4; 3] {
        [Vec4::new(-1.0, -1.0, 0.0, 1.0), Vec4::new(2.0, -2.0, 1.0, 2.0), Vec4::new(0.0, 3.0, 2.0, 3.0)]
    }

    #[test]
    fn weights_reproduce_the_vertices() {
        let s = TriSetup::new(tri());
        for (i, c) in tri().iter().enumerate() {
            let b = s.perspective((c.x / c.w) as f64, (c.y / c.w) as f64);
            for (k, v) in b.iter().enumerate() {
                assert!((v - if k == i { 1.0 } else { 0.0 }).abs() < 1e-12, "{b:?}");
            }
            let a = s.weights(Mode::Affine, (c.x / c.w) as f64, (c.y / c.w) as f64);
            assert!((a[i] - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn perspective_weights_project_back_to_the_point() {
        let s = TriSetup::new(tri());
        let c = tri();
        let (x, y) = (0.1, 0.2);
        let b = s.perspective(x, y);
        let p: Vec4 = c[0] * b[0] as f32 + c[1] * b[1] as f32 + c[2] * b[2] as f32;
        assert!(((p.x / p.w) as f64 - x).abs() < 1e-6 && ((p.y / p.w) as f64 - y).abs() < 1e-6);
    }

    #[test]
    fn ccw_is_front() {
        assert!(TriSetup::new(tri()).front);
        let t = tri();
        assert!(!TriSetup::new([t[0], t[2], t[1]]).front);
    }
}
