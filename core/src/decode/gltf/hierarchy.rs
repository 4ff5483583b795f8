//! The node hierarchy: the scene's nodes in, every (mesh, world transform) the scene draws
//! out, with cycles, depth and non-finite transforms refused.

use glam::{Mat4, Quat, Vec3};
use gltf::json;

use super::{Importer, MAX_NODE_DEPTH};
use crate::error::Result;

impl Importer<'_> {
    /// Every (mesh, world transform) the scene draws, depth-first, parents first.
    pub(super) fn instances(&self) -> Result<Vec<(usize, Mat4)>> {
        let nodes = &self.root.nodes;
        let roots: Vec<usize> = match (&self.root.scene, self.root.scenes.first()) {
            (Some(scene), _) => self
                .root
                .scenes
                .get(scene.value())
                .ok_or_else(|| self.malformed(format!("scene {} does not exist", scene.value())))?
                .nodes
                .iter()
                .map(|n| n.value())
                .collect(),
            (None, Some(first)) => first.nodes.iter().map(|n| n.value()).collect(),
            (None, None) => {
                let mut is_child = vec![false; nodes.len()];
                for child in nodes.iter().flat_map(|n| n.children.iter().flatten()) {
                    if let Some(flag) = is_child.get_mut(child.value()) {
                        *flag = true;
                    }
                }
                (0..nodes.len()).filter(|&n| !is_child.get(n).copied().unwrap_or(true)).collect()
            }
        };
        let mut visited = vec![false; nodes.len()];
        let mut stack: Vec<(usize, Mat4, usize)> =
            roots.iter().rev().map(|&n| (n, Mat4::IDENTITY, 1)).collect();
        let mut out = Vec::new();
        while let Some((index, parent, depth)) = stack.pop() {
            if depth > MAX_NODE_DEPTH {
                return Err(self.malformed(format!(
                    "the node hierarchy is deeper than {MAX_NODE_DEPTH} levels (at node {index})"
                )));
            }
            let (Some(node), Some(seen)) = (nodes.get(index), visited.get_mut(index)) else {
                return Err(self.malformed(format!("node {index} does not exist")));
            };
            if std::mem::replace(seen, true) {
                return Err(self.malformed(format!(
                    "node {index} is reached twice: the node hierarchy has a cycle, or a node \
                     with two parents"
                )));
            }
            let world = parent * self.local_transform(index, node)?;
            if !world.is_finite() {
                return Err(self.malformed(format!("node {index}'s world transform is not finite")));
            }
            if let Some(mesh) = &node.mesh {
                out.push((mesh.value(), world));
            }
            for child in node.children.iter().flatten().rev() {
                stack.push((child.value(), world, depth + 1));
            }
        }
        Ok(out)
    }

    fn local_transform(&self, index: usize, node: &json::scene::Node) -> Result<Mat4> {
        let local = match node.matrix {
            Some(m) => Mat4::from_cols_array(&m),
            None => {
                let rotation = Quat::from_array(node.rotation.map(|r| r.0).unwrap_or([0.0, 0.0, 0.0, 1.0]));
                let length = rotation.length();
                if !(length.is_finite() && length > 0.0) {
                    return Err(self.malformed(format!("node {index}'s rotation is not a unit quaternion")));
                }
                Mat4::from_scale_rotation_translation(
                    Vec3::from_array(node.scale.unwrap_or([1.0; 3])),
                    rotation / length,
                    Vec3::from_array(node.translation.unwrap_or([0.0; 3])),
                )
            }
        };
        if !local.is_finite() {
            return Err(self.malformed(format!("node {index}'s transform is not finite")));
        }
        Ok(local)
    }
}
