//! Tessellation and displacement: the geometry stage that displacement maps need, before the
//! vertex stage.
//!
//! **Takes** an indexed mesh in object space; **gives** it subdivided ([`subdivide`]: each
//! triangle into four, `levels` times, an edge's midpoint shared by the triangles on both sides)
//! and displaced ([`displace`]: every vertex moved along the smoothed normal by `scale` × the
//! height the map gives at its texture coordinates), with the displaced surface's normals.
//!
//! **Crack-free.** Vertices at one position (a UV seam, a sphere's pole, a box's edges: one
//! place, several vertices with other coordinates or normals; "one" to 10⁻⁶ of the mesh's
//! extent) are welded for the displacement: each such group moves along one normal (the mean
//! of its vertices' normals) by one height (the mean of its vertices' heights) to one position,
//! the same bits for all of them, and gets one displaced normal. Midpoints are computed from
//! positions alone, so an edge split on one side of a seam is split at the same place on the
//! other. Nothing is moved apart that was together, so no crack opens.
//!
//! Prepare runs it for each drawable whose material has a displacement map
//! (`passes/prepare/models.rs`), at one level per object: the material's `level`, or the level
//! at which the object's longest edge in the camera's view is at most `max_edge_px` pixels.
//! Finer where the view needs it and coarser elsewhere (per edge, per view, culled outside the
//! frustum) is still to come.

use std::collections::HashMap;

use glam::{Vec2, Vec3};

use super::Mesh;

/// `mesh` with each triangle split into four, `levels` times (4^levels as many triangles).
/// Attributes are interpolated at edge midpoints (normals and tangents renormalised).
pub fn subdivide(mesh: &Mesh, levels: u32) -> Mesh {
    let mut m = mesh.clone();
    for _ in 0..levels {
        m = subdivide_once(&m);
    }
    m
}

fn subdivide_once(m: &Mesh) -> Mesh {
    let mut out = m.clone();
    out.indices = Vec::with_capacity(m.indices.len() * 4);
    let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
    let mut midpoint = |out: &mut Mesh, a: u32, b: u32| -> u32 {
        *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (i, j) = (a.min(b) as usize, a.max(b) as usize);
            out.positions.push((m.positions[i] + m.positions[j]) * 0.5);
            if let (Some(p), Some(q)) = (m.normals.get(i), m.normals.get(j)) {
                out.normals.push((*p + *q).normalize_or(*p));
            }
            let half2 = |v: &[Vec2], o: &mut Vec<Vec2>| {
                if let (Some(p), Some(q)) = (v.get(i), v.get(j)) {
                    o.push((*p + *q) * 0.5);
                }
            };
            half2(&m.uvs, &mut out.uvs);
            half2(&m.uvs1, &mut out.uvs1);
            if let (Some(p), Some(q)) = (m.colors.get(i), m.colors.get(j)) {
                out.colors.push((*p + *q) * 0.5);
            }
            if let (Some(p), Some(q)) = (m.tangents.get(i), m.tangents.get(j)) {
                let t = (p.truncate() + q.truncate()).normalize_or(p.truncate());
                out.tangents.push(t.extend(p.w));
            }
            (out.positions.len() - 1) as u32
        })
    };
    for t in m.indices.chunks_exact(3) {
        let (a, b, c) = (t[0], t[1], t[2]);
        let (ab, bc, ca) = (midpoint(&mut out, a, b), midpoint(&mut out, b, c), midpoint(&mut out, c, a));
        out.indices.extend_from_slice(&[a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca]);
    }
    out
}

/// The vertices of `mesh` grouped by position: for each vertex, its group, and how many groups.
/// Two vertices are one position when every coordinate differs by at most 10⁻⁶ of the mesh's
/// extent (a primitive's seam and pole vertices differ in the last bits, `sin π` not being 0).
fn weld(mesh: &Mesh) -> (Vec<usize>, usize) {
    let extent = mesh.positions.iter().fold(0.0f32, |m, p| m.max(p.abs().max_element()));
    let eps = (extent * 1e-6).max(f32::MIN_POSITIVE);
    let cell = |p: Vec3| (p / eps).floor().to_array().map(|c| c as i64);
    let mut cells: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut first: Vec<Vec3> = Vec::new();
    let mut group = Vec::with_capacity(mesh.positions.len());
    for &p in &mesh.positions {
        let c = cell(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for &g in cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]).into_iter().flatten() {
                        if (first[g] - p).abs().max_element() <= eps {
                            found = Some(g);
                            break 'search;
                        }
                    }
                }
            }
        }
        let g = found.unwrap_or_else(|| {
            first.push(p);
            cells.entry(c).or_default().push(first.len() - 1);
            first.len() - 1
        });
        group.push(g);
    }
    (group, first.len())
}

/// `mesh` displaced: each vertex moved along its group's smoothed normal by `scale` × its
/// group's mean `height` (a non-finite height counts as 0), then given the displaced surface's
/// normal (area-weighted over the group's triangles). Tangents are dropped (made again where a
/// normal map needs them). Texture coordinates and colours are kept.
pub fn displace(mesh: &Mesh, height: impl Fn(Vec2) -> f32, scale: f32) -> Mesh {
    let (group, count) = weld(mesh);
    let mut normal = vec![Vec3::ZERO; count];
    let mut sum = vec![0.0f64; count];
    let mut members = vec![0u32; count];
    for (k, &g) in group.iter().enumerate() {
        normal[g] += mesh.normals.get(k).copied().unwrap_or(Vec3::ZERO);
        let h = mesh.uvs.get(k).map_or(0.0, |&uv| height(uv));
        sum[g] += if h.is_finite() { f64::from(h) } else { 0.0 };
        members[g] += 1;
    }
    let mut out = mesh.clone();
    out.tangents.clear();
    // One displaced position per group, from its first vertex: every vertex of the group gets
    // the same bits, so no edge is split apart.
    let mut moved: Vec<Option<Vec3>> = vec![None; count];
    for (k, &g) in group.iter().enumerate() {
        let p = *moved[g].get_or_insert_with(|| {
            let n = normal[g].normalize_or_zero();
            let h = (sum[g] / f64::from(members[g].max(1))) as f32;
            let to = mesh.positions[k] + n * (scale * h);
            if to.is_finite() { to } else { mesh.positions[k] }
        });
        out.positions[k] = p;
    }
    // The displaced surface's normals, one per group.
    let mut face = vec![Vec3::ZERO; count];
    for t in out.indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|i| t[i] as usize);
        let n = (out.positions[b] - out.positions[a]).cross(out.positions[c] - out.positions[a]);
        for v in [a, b, c] {
            face[group[v]] += n;
        }
    }
    out.normals = group
        .iter()
        .enumerate()
        .map(|(k, &g)| {
            face[g].try_normalize().unwrap_or_else(|| mesh.normals.get(k).copied().unwrap_or(Vec3::Y))
        })
        .collect();
    out
}

/// Every undirected edge of `mesh` by its end positions (bit for bit), with how many triangles
/// use it: in a closed, crack-free mesh every count is 2.
pub fn edge_uses(mesh: &Mesh) -> HashMap<([u32; 3], [u32; 3]), u32> {
    let key = |v: u32| mesh.positions[v as usize].to_array().map(f32::to_bits);
    let mut edges = HashMap::new();
    for t in mesh.indices.chunks_exact(3) {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (ka, kb) = (key(a), key(b));
            *edges.entry(if ka < kb { (ka, kb) } else { (kb, ka) }).or_insert(0) += 1;
        }
    }
    edges
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::primitives;

    #[test]
    fn each_level_quadruples_the_triangles_and_shares_midpoints() {
        let plane = primitives::plane([2.0, 2.0], [1.0, 1.0]);
        for levels in 0..4 {
            let m = subdivide(&plane, levels);
            assert_eq!(m.triangle_count(), 2 * 4usize.pow(levels));
            m.check().expect("a valid mesh");
            // A (k + 1)² grid of vertices: every midpoint made once.
            let k = 1usize << levels;
            assert_eq!(m.positions.len(), (k + 1) * (k + 1), "level {levels}");
        }
        let m = subdivide(&plane, 1);
        // The diagonal's midpoint is the centre, with the mean coordinates.
        let centre = m.positions.iter().position(|p| *p == Vec3::ZERO).unwrap();
        assert_eq!(m.uvs[centre], Vec2::splat(0.5));
    }

    #[test]
    fn closed_meshes_stay_closed_when_displaced_across_seams_and_poles() {
        // A height that differs on the two sides of every seam (u = 0 against u = 1, and the
        // sphere's poles, where every vertex has another u).
        let bumpy = |uv: Vec2| (uv.x * 7.0).sin() * 0.5 + uv.y * uv.y;
        for mesh in [primitives::uv_sphere(1.0, 12, 6), primitives::cuboid([1.0, 2.0, 0.5])] {
            for levels in [0, 1, 3] {
                let d = displace(&subdivide(&mesh, levels), bumpy, 0.3);
                let uses = edge_uses(&d);
                assert!(
                    uses.values().all(|&n| n == 2),
                    "level {levels}: an edge not shared by two triangles"
                );
                assert!(d.positions.iter().all(|p| p.is_finite()));
                assert!(d.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-4));
            }
        }
    }

    #[test]
    fn a_constant_height_grows_the_sphere_and_zero_or_nan_moves_nothing() {
        let sphere = subdivide(&primitives::uv_sphere(1.0, 16, 8), 2);
        let grown = displace(&sphere, |_| 1.0, 0.25);
        for (p, q) in grown.positions.iter().zip(&sphere.positions) {
            // The smoothed normals of a sphere are radial: every radius grows by 0.25.
            assert!((p.length() - q.length() - 0.25).abs() < 1e-5, "{} from {}", p.length(), q.length());
        }
        // Welding moves vertices that were one position to the same bits, by at most 10⁻⁶ of
        // the extent; nothing else moves.
        let moved = |d: &Mesh| {
            d.positions
                .iter()
                .zip(&sphere.positions)
                .map(|(p, q)| (*p - *q).abs().max_element())
                .fold(0.0, f32::max)
        };
        for (h, name) in [(0.0f32, "zero"), (f32::NAN, "NaN"), (f32::INFINITY, "infinite")] {
            assert!(moved(&displace(&sphere, |_| h, 1.0)) <= 1e-6, "{name} height");
        }
        assert!(moved(&displace(&sphere, |_| 1.0, 0.0)) <= 1e-6, "scale 0");
    }
}
