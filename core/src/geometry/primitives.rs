//! Procedural primitives: a plane, a UV sphere and a cuboid, as [`Mesh`]es in object space.
//!
//! Takes sizes and tessellation counts; gives indexed triangle lists with unit normals, texture
//! coordinates and tangents. All three are centred on the object-space origin. The world is
//! right-handed with +y up (SCENES.md); every triangle is counter-clockwise seen from outside
//! (for the plane: from +y), which is the front face after projection.
//!
//! Texture coordinates follow the GL convention the textures use: `v = 0` is texture row 0.
//! Tangents point along +u and carry the glTF handedness in `w`: `bitangent = w · normal ×
//! tangent.xyz` points along −v, towards row 0, up the image, which is where a glTF normal map's
//! +Y points (as for MikkTSpace tangents, `geometry::tangents`).
//!
//! The UV sphere is the one of SCENES.md S2, computed in `f64` exactly as `scenes.py` does
//! (`numpy.linspace` angles) and rounded to `f32` once, so our vertices match the peer's
//! bit for bit wherever the platform's `sin`/`cos` agree with numpy's.
//!
//! These functions do not fail and do not check sizes: callers bound the tessellation first
//! ([`uv_sphere_triangles`] gives the count without building anything).

use glam::{Vec2, Vec3, Vec4};

use super::mesh::Mesh;

/// The smallest segment count [`uv_sphere`] uses; fewer are raised to this.
pub const MIN_SPHERE_SEGMENTS: u32 = 3;
/// The smallest ring count [`uv_sphere`] uses; fewer are raised to this.
pub const MIN_SPHERE_RINGS: u32 = 2;

/// A flat rectangle in the plane y = 0, facing +y: two triangles.
///
/// It spans x in `±size[0]/2` and z in `±size[1]/2`. The normal is +y. Texture coordinates run
/// linearly from `(0, 0)` at the corner (−x, −z) to `uv_scale` at the corner (+x, +z): u grows
/// along +x and v along +z, so `uv_scale = [n, m]` repeats a texture n times along x and m times
/// along z. Tangent +x, handedness w = −1 (v grows along +z = −(normal × tangent)).
///
/// Vertices, in order: (−x, +z), (+x, +z), (+x, −z), (−x, −z); triangles (0, 1, 2), (0, 2, 3),
/// both counter-clockwise seen from +y (the S1/S2 ground of SCENES.md).
pub fn plane(size: [f32; 2], uv_scale: [f32; 2]) -> Mesh {
    let (hx, hz) = (size[0] * 0.5, size[1] * 0.5);
    let corners = [(-1.0f32, 1.0f32), (1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)];
    let mut mesh = Mesh::default();
    for (sx, sz) in corners {
        mesh.positions.push(Vec3::new(sx * hx, 0.0, sz * hz));
        mesh.normals.push(Vec3::Y);
        mesh.uvs.push(Vec2::new((sx + 1.0) * 0.5 * uv_scale[0], (sz + 1.0) * 0.5 * uv_scale[1]));
        mesh.tangents.push(Vec4::new(1.0, 0.0, 0.0, 1.0));
    }
    mesh.indices = vec![0, 1, 2, 0, 2, 3];
    mesh
}

/// Triangles of [`uv_sphere`] with these counts (after raising them to the minimums):
/// `2 · segments · (rings − 1)`.
pub fn uv_sphere_triangles(segments: u32, rings: u32) -> u64 {
    let (s, r) = (u64::from(segments.max(MIN_SPHERE_SEGMENTS)), u64::from(rings.max(MIN_SPHERE_RINGS)));
    2 * s * (r - 1)
}

/// Vertices of [`uv_sphere`] with these counts: `(segments + 1) · (rings + 1)`.
pub fn uv_sphere_vertices(segments: u32, rings: u32) -> u64 {
    let (s, r) = (u64::from(segments.max(MIN_SPHERE_SEGMENTS)), u64::from(rings.max(MIN_SPHERE_RINGS)));
    (s + 1) * (r + 1)
}

/// A UV sphere of `radius` around the origin, exactly as SCENES.md S2 builds it.
///
/// Ring k = 0..=R has polar angle θ = πk/R from +y; segment m = 0..=S has azimuth φ = 2πm/S
/// (both as `numpy.linspace` computes them). The vertex is n = (sinθ cosφ, cosθ, −sinθ sinφ),
/// position r·n, normal n, uv (m/S, k/R), i.e. u = φ/2π and v = θ/π (v = 0 at the north pole,
/// +y). The seam column m = S duplicates m = 0 with u = 1. Tangent ∂p/∂φ, normalised
/// (−sinφ, 0, −cosφ), handedness w = −1.
///
/// That is (S+1)(R+1) vertices. For a = k(S+1) + m and b = a + S + 1 it emits (a, b, a+1) if
/// k ≠ 0 and (a+1, b, b+1) if k ≠ R−1: 2·S·(R−1) triangles, counter-clockwise seen from outside
/// (64 × 32 gives 3 968). `segments` below 3 and `rings` below 2 are raised to those minimums.
pub fn uv_sphere(radius: f32, segments: u32, rings: u32) -> Mesh {
    let s = segments.max(MIN_SPHERE_SEGMENTS);
    let r = rings.max(MIN_SPHERE_RINGS);
    let radius = f64::from(radius);
    // numpy.linspace(0, stop, n + 1): i * (stop / n), with the last sample exactly `stop`.
    let linspace = |i: u32, n: u32, stop: f64| {
        if i == n { stop } else { f64::from(i) * (stop / f64::from(n)) }
    };
    let two_pi = 2.0 * std::f64::consts::PI;
    let vertex_count = (s as usize + 1) * (r as usize + 1);
    let mut mesh = Mesh {
        positions: Vec::with_capacity(vertex_count),
        normals: Vec::with_capacity(vertex_count),
        uvs: Vec::with_capacity(vertex_count),
        tangents: Vec::with_capacity(vertex_count),
        ..Mesh::default()
    };
    for k in 0..=r {
        let theta = linspace(k, r, std::f64::consts::PI);
        let (sin_t, cos_t) = theta.sin_cos();
        for m in 0..=s {
            let phi = linspace(m, s, two_pi);
            let (sin_p, cos_p) = phi.sin_cos();
            let n = [sin_t * cos_p, cos_t, -sin_t * sin_p];
            mesh.positions.push(Vec3::new(
                (radius * n[0]) as f32,
                (radius * n[1]) as f32,
                (radius * n[2]) as f32,
            ));
            mesh.normals.push(Vec3::new(n[0] as f32, n[1] as f32, n[2] as f32));
            mesh.uvs.push(Vec2::new((phi / two_pi) as f32, (theta / std::f64::consts::PI) as f32));
            mesh.tangents.push(Vec4::new(-sin_p as f32, 0.0, -cos_p as f32, 1.0));
        }
    }
    mesh.indices = Vec::with_capacity(uv_sphere_triangles(s, r) as usize * 3);
    for k in 0..r {
        for m in 0..s {
            let a = k * (s + 1) + m;
            let b = a + s + 1;
            if k != 0 {
                mesh.indices.extend_from_slice(&[a, b, a + 1]);
            }
            if k != r - 1 {
                mesh.indices.extend_from_slice(&[a + 1, b, b + 1]);
            }
        }
    }
    mesh
}

/// An axis-aligned box of `size` (full extents along x, y, z) centred on the origin.
///
/// 24 vertices (4 per face, so normals are flat) and 12 triangles, counter-clockwise seen from
/// outside. Each face maps the whole texture, (0, 0) to (1, 1), upright as seen from outside:
/// on the four side faces v grows along +y and u to the viewer's right; on the top face (+y)
/// u grows along +x and v along −z; on the bottom face (−y) u along +x and v along +z.
/// Tangents point along +u with handedness w = +1.
///
/// Faces in order: +x, −x, +y, −y, +z, −z; within a face the vertices are (u, v) = (0, 0),
/// (1, 0), (1, 1), (0, 1) and the triangles (0, 1, 2), (0, 2, 3).
pub fn cuboid(size: [f32; 3]) -> Mesh {
    let h = Vec3::from_array(size) * 0.5;
    // (outward normal, right = +u, up = +v); right × up = normal for each face.
    let faces = [
        (Vec3::X, Vec3::NEG_Z, Vec3::Y),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::X, Vec3::NEG_Z),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y),
    ];
    let mut mesh = Mesh::default();
    for (face, (n, right, up)) in faces.into_iter().enumerate() {
        let base = face as u32 * 4;
        for (su, sv) in [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            mesh.positions.push((n + right * su + up * sv) * h);
            mesh.normals.push(n);
            mesh.uvs.push(Vec2::new((su + 1.0) * 0.5, (sv + 1.0) * 0.5));
            mesh.tangents.push(right.extend(-1.0));
        }
        mesh.indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle's geometric normal (counter-clockwise winding) agrees with its vertex
    /// normals, and is not degenerate.
    fn assert_ccw_outward(mesh: &Mesh) {
        mesh.check().unwrap();
        for (t, tri) in mesh.indices.chunks_exact(3).enumerate() {
            let [a, b, c] = [0, 1, 2].map(|i| mesh.positions[tri[i] as usize]);
            let face = (b - a).cross(c - a);
            assert!(face.length() > 0.0, "triangle {t} is degenerate");
            for &i in tri {
                let d = face.normalize().dot(mesh.normals[i as usize]);
                assert!(d > 0.0, "triangle {t} faces inward at vertex {i}: {d}");
            }
        }
    }

    fn assert_unit_normals_and_tangents(mesh: &Mesh) {
        for (i, n) in mesh.normals.iter().enumerate() {
            assert!((n.length() - 1.0).abs() < 1e-6, "normal {i} is {n}");
        }
        for (i, t) in mesh.tangents.iter().enumerate() {
            assert!((t.truncate().length() - 1.0).abs() < 1e-6, "tangent {i} is {t}");
            assert!(t.w == 1.0 || t.w == -1.0);
            assert!(t.truncate().dot(mesh.normals[i]).abs() < 1e-6);
        }
    }

    /// Tangent space agrees with the texture coordinates: moving along +u within a triangle
    /// moves along the tangent, along −v (up the image) along the bitangent.
    fn assert_tangents_follow_uv(mesh: &Mesh) {
        for tri in mesh.indices.chunks_exact(3) {
            let [a, b, c] = [0, 1, 2].map(|i| tri[i] as usize);
            let (e1, e2) = (mesh.positions[b] - mesh.positions[a], mesh.positions[c] - mesh.positions[a]);
            let (d1, d2) = (mesh.uvs[b] - mesh.uvs[a], mesh.uvs[c] - mesh.uvs[a]);
            let det = d1.x * d2.y - d2.x * d1.y;
            if det.abs() < 1e-12 {
                continue;
            }
            let dp_du = (e1 * d2.y - e2 * d1.y) / det;
            let dp_dv = (e2 * d1.x - e1 * d2.x) / det;
            let t = mesh.tangents[a];
            let bitangent = mesh.normals[a].cross(t.truncate()) * t.w;
            assert!(dp_du.dot(t.truncate()) > 0.0, "tangent against +u");
            assert!(dp_dv.dot(bitangent) < 0.0, "bitangent against −v");
        }
    }

    #[test]
    fn plane_is_two_upward_triangles() {
        let m = plane([4.0, 2.0], [8.0, 3.0]);
        assert_eq!(m.triangle_count(), 2);
        assert_ccw_outward(&m);
        assert_unit_normals_and_tangents(&m);
        assert_tangents_follow_uv(&m);
        assert_eq!(m.positions[0], Vec3::new(-2.0, 0.0, 1.0));
        assert_eq!(m.positions[2], Vec3::new(2.0, 0.0, -1.0));
        // uv (0, 0) at (-x, -z), uv_scale at (+x, +z).
        assert_eq!(m.uvs[3], Vec2::new(0.0, 0.0));
        assert_eq!(m.uvs[1], Vec2::new(8.0, 3.0));
        assert!(m.normals.iter().all(|&n| n == Vec3::Y));
    }

    #[test]
    fn sphere_matches_s2() {
        let m = uv_sphere(1.5, 64, 32);
        assert_eq!(m.triangle_count(), 3968);
        assert_eq!(uv_sphere_triangles(64, 32), 3968);
        assert_eq!(m.positions.len() as u64, uv_sphere_vertices(64, 32));
        assert_eq!(m.positions.len(), 65 * 33);
        assert_ccw_outward(&m);
        assert_unit_normals_and_tangents(&m);
        assert_tangents_follow_uv(&m);
        for (p, n) in m.positions.iter().zip(&m.normals) {
            assert!((*p - *n * 1.5).length() < 1e-6);
        }
        // Ring 0 is the north pole, ring R the south pole; the seam column has u = 1.
        assert_eq!(m.positions[0], Vec3::new(0.0, 1.5, 0.0));
        assert_eq!(m.positions[32 * 65].y, -1.5);
        assert_eq!(m.uvs[64], Vec2::new(1.0, 0.0));
        assert_eq!(m.uvs[32 * 65 + 64], Vec2::new(1.0, 1.0));
        // Segment 16 of the equator is at φ = π/2: (0, 0, −1)·r.
        let v = m.positions[16 * 65 + 16];
        assert!((v - Vec3::new(0.0, 0.0, -1.5)).length() < 1e-6, "{v}");
        // The S2 index rule, verbatim, for the first quad rows.
        assert_eq!(&m.indices[..3], &[1, 65, 66]);
        assert_eq!(&m.indices[64 * 3..64 * 3 + 6], &[65, 130, 66, 66, 130, 131]);
        assert!(m.indices.iter().all(|&i| (i as usize) < m.positions.len()));
    }

    #[test]
    fn sphere_s3_count_and_minimums() {
        assert_eq!(uv_sphere(1.0, 128, 64).triangle_count(), 16128);
        let tiny = uv_sphere(1.0, 0, 0);
        assert_eq!(tiny.triangle_count(), 6);
        assert_ccw_outward(&tiny);
    }

    #[test]
    fn cuboid_has_flat_outward_faces() {
        let m = cuboid([2.0, 4.0, 6.0]);
        assert_eq!(m.positions.len(), 24);
        assert_eq!(m.triangle_count(), 12);
        assert_ccw_outward(&m);
        assert_unit_normals_and_tangents(&m);
        assert_tangents_follow_uv(&m);
        for (p, n) in m.positions.iter().zip(&m.normals) {
            // Every vertex lies on the face plane its normal names.
            assert_eq!(p.dot(*n).abs(), (*n * Vec3::new(1.0, 2.0, 3.0)).length());
        }
        assert!(m.indices.iter().all(|&i| i < 24));
    }
}
