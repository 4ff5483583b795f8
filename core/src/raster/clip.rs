//! Homogeneous clipping (Sutherland–Hodgman in clip space).
//!
//! Only triangles with a vertex outside the near or far plane or the guard band come here
//! (rare: the guard band is wide). Clipping happens before the homogeneous divide, so a vertex
//! behind the eye (w < 0) is handled exactly: the visible part of the triangle is what remains
//! inside `−w ≤ z ≤ w` and `|x|, |y| ≤ GUARD·w`. The result is a convex polygon of at most
//! 3 + 6 vertices, in the original winding.
//!
//! Clipping changes which part of a triangle is rasterized, never how it is shaded: shading
//! recovers perspective-correct barycentrics of the *original* triangle per sample.

use glam::Vec4;

use super::GUARD;
use super::vertex::{OUT_BOTTOM, OUT_FAR, OUT_LEFT, OUT_NEAR, OUT_RIGHT, OUT_TOP};

/// Most vertices a clipped triangle can have.
pub const MAX_VERTS: usize = 9;

/// A convex polygon in clip space.
#[derive(Debug, Clone, Copy)]
pub struct Polygon {
    /// Vertices (the first `len` are valid).
    pub v: [Vec4; MAX_VERTS],
    /// Number of vertices.
    pub len: usize,
}

/// The signed distance of `c` to the plane with outcode bit `plane` (≥ 0 inside).
#[inline]
fn distance(plane: u8, c: Vec4) -> f32 {
    match plane {
        OUT_NEAR => c.z + c.w,
        OUT_FAR => c.w - c.z,
        OUT_LEFT => c.x + GUARD * c.w,
        OUT_RIGHT => GUARD * c.w - c.x,
        OUT_BOTTOM => c.y + GUARD * c.w,
        _ => GUARD * c.w - c.y, // OUT_TOP
    }
}

/// Clips triangle `t` against the planes whose bits are set in `planes`.
/// Returns a polygon with fewer than 3 vertices when nothing is left.
#[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must count as outside
pub fn clip_triangle(t: [Vec4; 3], planes: u8) -> Polygon {
    let mut cur = Polygon { v: [Vec4::ZERO; MAX_VERTS], len: 3 };
    cur.v[..3].copy_from_slice(&t);
    for plane in [OUT_NEAR, OUT_FAR, OUT_LEFT, OUT_RIGHT, OUT_BOTTOM, OUT_TOP] {
        if planes & plane == 0 {
            continue;
        }
        let mut next = Polygon { v: [Vec4::ZERO; MAX_VERTS], len: 0 };
        for i in 0..cur.len {
            let a = cur.v[i];
            let b = cur.v[(i + 1) % cur.len];
            let da = distance(plane, a);
            let db = distance(plane, b);
            let a_in = da >= 0.0;
            let b_in = db >= 0.0;
            if a_in && next.len < MAX_VERTS {
                next.v[next.len] = a;
                next.len += 1;
            }
            if a_in != b_in && next.len < MAX_VERTS {
                let s = da / (da - db);
                if s.is_finite() {
                    next.v[next.len] = a + (b - a) * s;
                    next.len += 1;
                }
            }
        }
        cur = next;
        if cur.len < 3 {
            break;
        }
    }
    // The near plane gives w ≥ −z ≥ … but w can still be 0 at a degenerate corner.
    if cur.v[..cur.len].iter().any(|v| !(v.w > 0.0) || !v.is_finite()) {
        cur.len = 0;
    }
    cur
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_inside_is_unchanged() {
        let t = [Vec4::new(0.0, 0.0, 0.0, 1.0), Vec4::new(1.0, 0.0, 0.0, 1.0), Vec4::new(0.0, 1.0, 0.0, 1.0)];
        let p = clip_triangle(t, OUT_NEAR);
        assert_eq!(p.len, 3);
        assert_eq!(&p.v[..3], &t);
    }

    #[test]
    fn one_vertex_behind_the_eye_gives_a_quad_in_front() {
        // z = -w is the near plane; the third vertex has w < 0.
        let t =
            [Vec4::new(0.0, 0.0, 0.5, 1.0), Vec4::new(1.0, 0.0, 0.5, 1.0), Vec4::new(0.0, 1.0, -2.0, -1.0)];
        let p = clip_triangle(t, OUT_NEAR);
        assert_eq!(p.len, 4);
        for v in &p.v[..4] {
            assert!(v.z + v.w >= -1e-6 && v.w > 0.0, "{v}");
        }
    }

    #[test]
    fn two_vertices_behind_gives_a_triangle() {
        let t =
            [Vec4::new(0.0, 0.0, 0.5, 1.0), Vec4::new(1.0, 0.0, -2.0, -1.0), Vec4::new(0.0, 1.0, -2.0, -1.0)];
        let p = clip_triangle(t, OUT_NEAR);
        assert_eq!(p.len, 3);
    }

    #[test]
    fn nan_vertices_clip_to_nothing() {
        let t = [Vec4::NAN, Vec4::new(1.0, 0.0, 0.5, 1.0), Vec4::new(0.0, 1.0, 0.5, 1.0)];
        let p = clip_triangle(t, OUT_NEAR | OUT_FAR | OUT_LEFT);
        assert!(p.len < 3 || p.v[..p.len].iter().all(|v| v.is_finite()));
    }
}
