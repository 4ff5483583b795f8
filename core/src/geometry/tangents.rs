//! Tangents for tangent-space normal maps, generated with MikkTSpace (as glTF 2.0 requires for
//! a mesh that has a normal map and no `TANGENT`).
//!
//! **Takes** an indexed mesh with normals and texture coordinates; **gives** the same mesh
//! with a tangent per vertex (`w` the bitangent's handedness), a vertex split where the
//! triangles around it need different tangents (a UV seam, a mirrored half). A mesh whose
//! positions, normals or coordinates are not all finite, or that MikkTSpace cannot take, is
//! given back without tangents, and the normal map then uses each triangle's `P_u`.

use std::collections::HashMap;

use glam::{Vec2, Vec4};

use super::Mesh;

struct Corners<'m> {
    mesh: &'m Mesh,
    uvs: &'m [Vec2],
    /// Per corner (3 per triangle), its tangent.
    tangents: Vec<Vec4>,
}

impl Corners<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.mesh.indices[3 * face + vert] as usize
    }
}

impl mikktspace::Geometry for Corners<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.indices.len() / 3
    }

    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.positions[self.vertex(face, vert)].to_array()
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.normals[self.vertex(face, vert)].to_array()
    }

    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.uvs[self.vertex(face, vert)].to_array()
    }

    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        // MikkTSpace's bitangent runs along +v; glTF's (`w · (n × t)`, the normal map's +Y)
        // along −v, up the image: the sign is negated, as glTF readers do.
        let [x, y, z, w] = tangent;
        self.tangents[3 * face + vert] = Vec4::new(x, y, z, -w);
    }
}

/// `mesh` with MikkTSpace tangents for texture coordinate set `uv_set` (see the module's docs),
/// or `None` if it cannot have them.
pub fn with_tangents(mesh: &Mesh, uv_set: u8) -> Option<Mesh> {
    let uvs = mesh.uv_set(uv_set);
    let n = mesh.positions.len();
    let finite = mesh.positions.iter().all(|p| p.is_finite())
        && mesh.normals.len() == n
        && mesh.normals.iter().all(|v| v.is_finite())
        && uvs.len() == n
        && uvs.iter().all(|v| v.is_finite());
    if !finite || mesh.indices.is_empty() || mesh.indices.iter().any(|&i| i as usize >= n) {
        return None;
    }
    let mut corners = Corners { mesh, uvs, tangents: vec![Vec4::ZERO; mesh.indices.len()] };
    // The port is of C code: should it panic on some input, the mesh keeps no tangents.
    let ok = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        mikktspace::generate_tangents(&mut corners)
    }))
    .unwrap_or(false);
    if !ok {
        return None;
    }
    // One vertex per (vertex, tangent) pair the corners use.
    let mut out = Mesh { indices: Vec::with_capacity(mesh.indices.len()), ..Mesh::default() };
    let mut seen: HashMap<(u32, [u32; 4]), u32> = HashMap::new();
    for (&v, t) in mesh.indices.iter().zip(&corners.tangents) {
        let t = if t.is_finite() { *t } else { Vec4::new(0.0, 0.0, 0.0, 1.0) };
        let key = (v, t.to_array().map(f32::to_bits));
        let k = *seen.entry(key).or_insert_with(|| {
            let i = v as usize;
            out.positions.push(mesh.positions[i]);
            out.normals.push(mesh.normals[i]);
            let copy = |a: &[Vec2], o: &mut Vec<Vec2>| {
                if let Some(x) = a.get(i) {
                    o.push(*x);
                }
            };
            copy(&mesh.uvs, &mut out.uvs);
            copy(&mesh.uvs1, &mut out.uvs1);
            if let Some(c) = mesh.colors.get(i) {
                out.colors.push(*c);
            }
            out.tangents.push(t);
            (out.positions.len() - 1) as u32
        });
        out.indices.push(k);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::primitives;

    #[test]
    fn a_sphere_gets_tangents_along_u_and_its_seam_splits() {
        let mut sphere = primitives::uv_sphere(1.0, 16, 8);
        let given = std::mem::take(&mut sphere.tangents);
        let m = with_tangents(&sphere, 0).expect("tangents");
        assert_eq!(m.indices.len(), sphere.indices.len());
        assert_eq!(m.tangents.len(), m.positions.len());
        // Away from the poles, MikkTSpace's tangent runs along the primitive's own (∂P/∂u).
        let mut checked = 0;
        for (k, t) in m.tangents.iter().enumerate() {
            let original = sphere.positions.iter().position(|p| *p == m.positions[k]).unwrap();
            if m.normals[k].y.abs() > 0.9 {
                continue;
            }
            let want = given[original];
            assert!(t.truncate().dot(want.truncate()) > 0.95, "vertex {k}: {t} against {want}");
            assert!((t.truncate().length() - 1.0).abs() < 1e-3);
            checked += 1;
        }
        assert!(checked > 50);
    }

    #[test]
    fn meshes_it_cannot_take_get_none() {
        let mut m = primitives::plane([1.0, 1.0], [1.0, 1.0]);
        m.tangents.clear();
        assert!(with_tangents(&m, 0).is_some());
        assert!(with_tangents(&m, 1).is_none(), "no second coordinate set");
        let mut bad = m.clone();
        bad.uvs[0].x = f32::NAN;
        assert!(with_tangents(&bad, 0).is_none());
        let mut bad = m.clone();
        bad.indices[0] = 99;
        assert!(with_tangents(&bad, 0).is_none());
    }
}
