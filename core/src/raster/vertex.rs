//! Vertex projection: clip space to fixed-point window coordinates, with clip outcodes.
//!
//! Takes clip-space positions (`w` > 0 in front of the eye) and gives, per vertex, its window
//! position on the sample grid in 24.8 fixed point (y down), its window depth `z/w·½ + ½`, and
//! an outcode whose bits say which clip planes (near, far, the x/y guard band) it is outside.
//! Triangles whose three outcodes are zero never see [`super::clip`].

use glam::{Mat4, Vec3, Vec4};
use rayon::prelude::*;

use super::{GUARD, ONE, Viewport};

/// Outside the near plane (z < −w), or behind the eye.
pub const OUT_NEAR: u8 = 1;
/// Outside the far plane (z > w).
pub const OUT_FAR: u8 = 2;
/// Left of the guard band.
pub const OUT_LEFT: u8 = 4;
/// Right of the guard band.
pub const OUT_RIGHT: u8 = 8;
/// Below the guard band.
pub const OUT_BOTTOM: u8 = 16;
/// Above the guard band.
pub const OUT_TOP: u8 = 32;

/// A vertex in window space.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ScreenVertex {
    /// Column on the sample grid, 24.8 fixed point (valid only when `out == 0`).
    pub x: i32,
    /// Row on the sample grid from the top, 24.8 fixed point (valid only when `out == 0`).
    pub y: i32,
    /// Window depth in [0, 1] (valid only when `out == 0`).
    pub z: f32,
    /// Outcode bits (`OUT_*`).
    pub out: u8,
}

/// The outcode of one clip-space point. NaN coordinates count as outside every plane, hence
/// the negated comparisons.
#[inline]
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn outcode(c: Vec4) -> u8 {
    let mut o = 0;
    // `!(a >= b)` so that NaN counts as outside.
    if !(c.z >= -c.w) || !(c.w > 0.0) {
        o |= OUT_NEAR;
    }
    if !(c.z <= c.w) {
        o |= OUT_FAR;
    }
    let g = GUARD * c.w;
    if !(c.x >= -g) {
        o |= OUT_LEFT;
    }
    if !(c.x <= g) {
        o |= OUT_RIGHT;
    }
    if !(c.y >= -g) {
        o |= OUT_BOTTOM;
    }
    if !(c.y <= g) {
        o |= OUT_TOP;
    }
    o
}

/// Rounds a window coordinate (in samples) to 24.8 fixed point, halves upwards. Inside the
/// guard band |v·256| < 2^30, so the offset makes the truncating cast a floor (and avoids a
/// libm `round` call per vertex).
#[inline(always)]
fn snap(v: f64) -> i32 {
    const OFFSET: f64 = (1u64 << 30) as f64;
    ((v * ONE as f64 + 0.5 + OFFSET) as i64 - (1i64 << 30)) as i32
}

/// Projects one clip-space point that is inside every clip plane to window space.
#[inline]
pub fn to_window(c: Vec4, vp: Viewport) -> ScreenVertex {
    let inv_w = 1.0 / c.w as f64;
    let sx = (c.x as f64 * inv_w * 0.5 + 0.5) * vp.width as f64;
    let sy = (0.5 - c.y as f64 * inv_w * 0.5) * vp.height as f64;
    let z = (c.z as f64 * inv_w * 0.5 + 0.5) as f32;
    ScreenVertex { x: snap(sx), y: snap(sy), z: z.clamp(0.0, 1.0), out: 0 }
}

/// The window-space vertex of one clip-space point (outside some plane: only its outcode).
#[inline(always)]
fn screen_vertex(c: Vec4, vp: Viewport) -> ScreenVertex {
    let out = outcode(c);
    if out == 0 { to_window(c, vp) } else { ScreenVertex { out, ..Default::default() } }
}

/// Projects every vertex (in parallel for large meshes).
pub fn project(clip: &[Vec4], vp: Viewport) -> Vec<ScreenVertex> {
    let one = |&c: &Vec4| screen_vertex(c, vp);
    if clip.len() < 16_384 {
        clip.iter().map(one).collect()
    } else {
        clip.par_iter().with_min_len(8192).map(one).collect()
    }
}

/// The vertex stage in one pass: every object-space position through `mvp` to clip space,
/// and on to window space while it is still in registers (in parallel for large meshes).
/// The same as `project` of the transformed points, without reading them back.
pub fn transform_and_project(positions: &[Vec3], mvp: Mat4, vp: Viewport) -> (Vec<Vec4>, Vec<ScreenVertex>) {
    let one = |&p: &Vec3| {
        let c = mvp * p.extend(1.0);
        (c, screen_vertex(c, vp))
    };
    if positions.len() < 16_384 {
        positions.iter().map(one).unzip()
    } else {
        positions.par_iter().with_min_len(8192).map(one).unzip()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_one_pass_vertex_stage_is_transform_then_project() {
        use crate::geometry::camera::{look_at, perspective};
        let view = look_at(glam::DVec3::new(0.3, 2.0, 4.0), glam::DVec3::ZERO, glam::DVec3::Y).unwrap();
        let mvp = (perspective(60.0, 1.5, 0.1, 50.0) * view).as_mat4();
        let vp = Viewport { width: 640, height: 480 };
        // Serial and parallel sizes; points in front, behind the eye and far outside the band.
        for n in [100usize, 40_000] {
            let positions: Vec<Vec3> = (0..n)
                .map(|i| {
                    let t = i as f32 / n as f32;
                    Vec3::new((t * 91.0).sin() * 30.0, (t * 37.0).cos() * 3.0, (t * 53.0).sin() * 12.0)
                })
                .collect();
            let (clip, screen) = transform_and_project(&positions, mvp, vp);
            let expected: Vec<Vec4> = positions.iter().map(|p| mvp * p.extend(1.0)).collect();
            assert_eq!(clip, expected);
            assert_eq!(screen, project(&expected, vp));
            assert!(screen.iter().any(|s| s.out != 0) && screen.iter().any(|s| s.out == 0));
        }
    }
}
