//! Mesh decoding: a mesh index in, its drawn primitives out as triangle [`Mesh`]es with their
//! materials; also the declared counts that the limits are checked against before decoding.

use glam::{Vec2, Vec3, Vec4};
use gltf::json;
use json::accessor::Type;
use json::mesh::{Mode, Semantic};
use json::validation::Checked;

use super::accessors::FLOAT_OR_UNORM;
use super::{GltfMaterial, Importer, images};
use crate::error::{Error, Result};
use crate::geometry::mesh::Mesh;

impl<'a> Importer<'a> {
    // -------------------------------------------------------------------------------- counting

    fn mesh_json(&self, mesh: usize) -> Result<&'a json::Mesh> {
        self.root.meshes.get(mesh).ok_or_else(|| self.malformed(format!("mesh {mesh} does not exist")))
    }

    fn mode(&self, mesh: usize, p: usize, prim: &json::mesh::Primitive) -> Result<Mode> {
        match prim.mode {
            Checked::Valid(mode) => Ok(mode),
            Checked::Invalid => Err(self.malformed(format!("mesh {mesh} primitive {p} has an invalid mode"))),
        }
    }

    fn position_index(&self, mesh: usize, p: usize, prim: &json::mesh::Primitive) -> Result<usize> {
        prim.attributes
            .get(&Checked::Valid(Semantic::Positions))
            .map(|a| a.value())
            .ok_or_else(|| self.malformed(format!("mesh {mesh} primitive {p} has no POSITION")))
    }

    /// Upper bounds on the (triangles, vertices) one instance of `mesh` draws, from the
    /// declared counts alone.
    pub(super) fn mesh_counts(&self, mesh: usize) -> Result<(u64, u64)> {
        let (mut triangles, mut vertices) = (0u64, 0u64);
        for (p, prim) in self.mesh_json(mesh)?.primitives.iter().enumerate() {
            let position = self.accessor_json(self.position_index(mesh, p, prim)?, "POSITION")?;
            let vertex_count = position.count.0;
            let element_count = match &prim.indices {
                Some(i) => self.accessor_json(i.value(), "indices")?.count.0,
                None => vertex_count,
            };
            let (t, decoded) = match self.mode(mesh, p, prim)? {
                Mode::Triangles => (element_count / 3, true),
                Mode::TriangleStrip | Mode::TriangleFan => (element_count.saturating_sub(2), true),
                Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => (0, false),
            };
            // A triangle primitive's POSITION is decoded even if it draws no triangles. Without
            // a bufferView (a sparse accessor over zeros) no bytes of the file bound its count,
            // only this limit does: count its vertices too.
            if t > 0 || (decoded && position.buffer_view.is_none()) {
                triangles = triangles.saturating_add(t);
                vertices = vertices.saturating_add(vertex_count);
            }
        }
        Ok((triangles, vertices))
    }

    // -------------------------------------------------------------------------------- decoding

    /// Decodes every drawn primitive of `mesh` with its material, noting the images the
    /// materials use in `uses`.
    pub(super) fn mesh(
        &self,
        mesh: usize,
        uses: &mut images::ImageUses,
    ) -> Result<Vec<(Mesh, GltfMaterial)>> {
        let mut out = Vec::new();
        for (p, prim) in self.mesh_json(mesh)?.primitives.iter().enumerate() {
            let mode = self.mode(mesh, p, prim)?;
            if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
                continue;
            }
            let decoded = self.primitive(mode, prim).map_err(|e| match e {
                Error::Decode { name, kind, message } => {
                    Error::Decode { name, kind, message: format!("mesh {mesh} primitive {p}: {message}") }
                }
                other => other,
            })?;
            if let Some(mut decoded) = decoded {
                let material = self.material(prim, uses)?;
                // The second texture coordinate set, only when a texture that is drawn reads it.
                let drawn = [material.base_color_texture, material.emissive_texture];
                if drawn.iter().flatten().any(|t| t.tex_coord == 1) {
                    decoded.uvs1 = self.second_uv_set(mesh, p, prim, decoded.positions.len())?;
                }
                out.push((decoded, material));
            }
        }
        Ok(out)
    }

    /// `TEXCOORD_1` of primitive `p` of `mesh`, which a texture of its material reads.
    fn second_uv_set(
        &self,
        mesh: usize,
        p: usize,
        prim: &json::mesh::Primitive,
        vertices: usize,
    ) -> Result<Vec<Vec2>> {
        let Some(i) = prim.attributes.get(&Checked::Valid(Semantic::TexCoords(1))).map(|a| a.value()) else {
            return Err(self.malformed(format!(
                "mesh {mesh} primitive {p}: a texture of its material reads TEXCOORD_1, which it does not have"
            )));
        };
        let acc = self.accessor(i, "TEXCOORD_1")?;
        Ok(self
            .floats::<2>(&acc, "TEXCOORD_1", vertices, self.texcoord_components())?
            .into_iter()
            .map(Vec2::from_array)
            .collect())
    }

    /// Decodes one triangle primitive; `None` if it has no triangles.
    fn primitive(&self, mode: Mode, prim: &json::mesh::Primitive) -> Result<Option<Mesh>> {
        let attribute =
            |semantic: Semantic| prim.attributes.get(&Checked::Valid(semantic)).map(|a| a.value());

        let position_index =
            attribute(Semantic::Positions).ok_or_else(|| self.malformed("no POSITION attribute"))?;
        let positions = self.accessor(position_index, "POSITION")?;
        let vertices = positions.count;
        if u32::try_from(vertices).is_err() {
            return Err(self.malformed(format!("{vertices} vertices is more than 2^32")));
        }
        let mut mesh = Mesh {
            positions: self
                .floats::<3>(&positions, "POSITION", vertices, self.position_components())?
                .into_iter()
                .map(Vec3::from_array)
                .collect(),
            ..Mesh::default()
        };

        let elements = match &prim.indices {
            Some(i) => self.indices(i.value(), vertices)?,
            None => (0..vertices as u32).collect(),
        };
        mesh.indices = triangulate(mode, elements).map_err(|m| self.malformed(m))?;
        if mesh.indices.is_empty() {
            return Ok(None);
        }

        match attribute(Semantic::Normals) {
            Some(i) => {
                let acc = self.accessor(i, "NORMAL")?;
                mesh.normals = self
                    .floats::<3>(&acc, "NORMAL", vertices, self.direction_components())?
                    .into_iter()
                    .map(|n| Vec3::from_array(n).normalize_or(Vec3::Y))
                    .collect();
            }
            None => mesh.generate_normals(),
        }
        if let Some(i) = attribute(Semantic::TexCoords(0)) {
            let acc = self.accessor(i, "TEXCOORD_0")?;
            mesh.uvs = self
                .floats::<2>(&acc, "TEXCOORD_0", vertices, self.texcoord_components())?
                .into_iter()
                .map(Vec2::from_array)
                .collect();
        }
        if let Some(i) = attribute(Semantic::Tangents) {
            let acc = self.accessor(i, "TANGENT")?;
            mesh.tangents = self
                .floats::<4>(&acc, "TANGENT", vertices, self.direction_components())?
                .into_iter()
                .map(|t| {
                    let xyz = Vec3::new(t[0], t[1], t[2]).normalize_or(Vec3::X);
                    xyz.extend(if t[3] < 0.0 { -1.0 } else { 1.0 })
                })
                .collect();
        }
        if let Some(i) = attribute(Semantic::Colors(0)) {
            let acc = self.accessor(i, "COLOR_0")?;
            mesh.colors = if acc.ty == Type::Vec3 {
                self.floats::<3>(&acc, "COLOR_0", vertices, FLOAT_OR_UNORM)?
                    .into_iter()
                    .map(|c| Vec3::from_array(c).extend(1.0))
                    .collect()
            } else {
                self.floats::<4>(&acc, "COLOR_0", vertices, FLOAT_OR_UNORM)?
                    .into_iter()
                    .map(Vec4::from_array)
                    .collect()
            };
        }
        mesh.check().map_err(|m| self.malformed(m))?;
        Ok(Some(mesh))
    }
}

/// Converts a primitive's element list to a triangle list (see the module docs).
fn triangulate(mode: Mode, elements: Vec<u32>) -> std::result::Result<Vec<u32>, String> {
    let degenerate = |t: &[u32; 3]| t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
    match mode {
        Mode::Triangles => {
            if !elements.len().is_multiple_of(3) {
                return Err(format!("{} triangle-list indices is not a multiple of 3", elements.len()));
            }
            Ok(elements)
        }
        Mode::TriangleStrip => Ok(elements
            .windows(3)
            .enumerate()
            .filter_map(|(i, w)| match *w {
                [a, b, c] if i % 2 == 0 => Some([a, b, c]),
                [a, b, c] => Some([b, a, c]),
                _ => None,
            })
            .filter(|t| !degenerate(t))
            .flatten()
            .collect()),
        Mode::TriangleFan => {
            let Some((&first, rest)) = elements.split_first() else {
                return Ok(Vec::new());
            };
            Ok(rest
                .windows(2)
                .filter_map(|w| match *w {
                    [a, b] => Some([first, a, b]),
                    _ => None,
                })
                .filter(|t| !degenerate(t))
                .flatten()
                .collect())
        }
        Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip => Ok(Vec::new()),
    }
}
