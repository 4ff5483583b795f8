//! The triangle mesh every geometry source produces: indexed triangle lists in object space.

use glam::{Vec2, Vec3, Vec4};

/// An indexed triangle mesh in object space.
///
/// `positions` and `normals` always have one entry per vertex; `uvs`, `colors` and `tangents`
/// are either empty (the attribute is absent) or one entry per vertex. `indices` is a triangle
/// list whose every entry is `< positions.len()` (checked by whoever builds the mesh).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals.
    pub normals: Vec<Vec3>,
    /// Texture coordinates (TEXCOORD_0), or empty.
    pub uvs: Vec<Vec2>,
    /// The second set (glTF's TEXCOORD_1), or empty: imported only when a texture the
    /// renderer samples refers to it.
    pub uvs1: Vec<Vec2>,
    /// Linear RGBA vertex colours (COLOR_0), or empty.
    pub colors: Vec<Vec4>,
    /// Tangents with handedness in w (glTF convention), or empty.
    pub tangents: Vec<Vec4>,
    /// Triangle list, three indices per triangle.
    pub indices: Vec<u32>,
}

impl Mesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Area-weighted smooth normals from the triangles (for sources that have none).
    pub fn generate_normals(&mut self) {
        let mut n = vec![Vec3::ZERO; self.positions.len()];
        for t in self.indices.chunks_exact(3) {
            let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
            let face = (self.positions[b] - self.positions[a]).cross(self.positions[c] - self.positions[a]);
            n[a] += face;
            n[b] += face;
            n[c] += face;
        }
        self.normals = n.into_iter().map(|v| v.try_normalize().unwrap_or(Vec3::Y)).collect();
    }

    /// The texture coordinate set `set` (0: [`Mesh::uvs`], 1: [`Mesh::uvs1`]); empty for any other.
    pub fn uv_set(&self, set: u8) -> &[Vec2] {
        match set {
            0 => &self.uvs,
            1 => &self.uvs1,
            _ => &[],
        }
    }

    /// Checks the invariants above; `Err` names the first broken one.
    pub fn check(&self) -> Result<(), String> {
        let n = self.positions.len();
        if self.normals.len() != n {
            return Err(format!("{} normals for {n} positions", self.normals.len()));
        }
        for (what, len) in [
            ("uvs", self.uvs.len()),
            ("uvs1", self.uvs1.len()),
            ("colors", self.colors.len()),
            ("tangents", self.tangents.len()),
        ] {
            if len != 0 && len != n {
                return Err(format!("{len} {what} for {n} positions"));
            }
        }
        if !self.indices.len().is_multiple_of(3) {
            return Err(format!("{} indices is not a multiple of 3", self.indices.len()));
        }
        if let Some(&i) = self.indices.iter().find(|&&i| i as usize >= n) {
            return Err(format!("index {i} out of range for {n} vertices"));
        }
        Ok(())
    }
}
