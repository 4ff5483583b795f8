//! Questions asked of a parsed scene: which names it reads, which layers it has, how many
//! triangles its procedural meshes make, and which uploads are missing.
//!
//! A map or model name resolves to a procedural map declared under `maps`, or else to an
//! uploaded file ([`Assets`]). These functions say which names a render will look up, so the
//! caller can decode exactly those (and the command line can read exactly those files).

use std::collections::BTreeSet;

use super::composite::Composite;
use super::pointer::join;
use super::types::{CubeSource, Scene};
use crate::assets::Assets;
use crate::error::Error;

impl Scene {
    /// Every use of a map (image) name, as `(name, pointer)`, in document order: environment,
    /// then materials (texture, bump, displacement), then composite images. Procedural names
    /// are included; a name used twice appears twice. Composite leaves naming a layer are not maps.
    pub fn used_map_names(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        let mut push = |name: &str, pointer: String| out.push((name.to_owned(), pointer));
        if let Some(env) = &self.environment {
            match &env.cube {
                Some(CubeSource::Faces(faces)) => {
                    for (i, face) in faces.iter().enumerate() {
                        push(face, join("/environment/cube", i));
                    }
                }
                Some(CubeSource::Cross(name)) => push(name, "/environment/cube".into()),
                None => {}
            }
            if let Some(name) = &env.latlong {
                push(name, "/environment/latlong".into());
            }
            if let Some(name) = &env.sphere {
                push(name, "/environment/sphere".into());
            }
        }
        for (key, m) in &self.materials {
            let p = join("/materials", key);
            if let Some(t) = &m.texture {
                push(&t.map, join(&join(&p, "texture"), "map"));
            }
            if let Some(b) = &m.bump {
                for (field, name) in [("height", &b.height), ("vectors", &b.vectors), ("normal", &b.normal)] {
                    if let Some(name) = name {
                        push(name, join(&join(&p, "bump"), field));
                    }
                }
            }
            if let Some(d) = &m.displacement {
                push(&d.map, join(&join(&p, "displacement"), "map"));
            }
        }
        if let Some(root) = &self.composite {
            let layers: BTreeSet<&str> = self.layers().into_iter().collect();
            let mut stack = vec![(root, "/composite".to_owned())];
            while let Some((node, p)) = stack.pop() {
                match node {
                    Composite::Name(name) if layers.contains(name.as_str()) => {}
                    Composite::Name(name) => push(name, p),
                    Composite::Image { image, .. } => push(image, join(&p, "image")),
                    Composite::Op { op, a, b, alias } => {
                        let p = join(&p, op.key(*alias));
                        stack.push((b, join(&p, 1)));
                        stack.push((a, join(&p, 0)));
                    }
                }
            }
        }
        // A material's map may be an uploaded chain: its files are used too.
        let chains: Vec<(String, String)> = out
            .iter()
            .filter_map(|(name, _)| match self.maps.get(name) {
                Some(super::material::MapDef::Levels(files)) => Some((name.clone(), files.clone())),
                _ => None,
            })
            .flat_map(|(name, files)| {
                let p = join(&join("/maps", &name), "levels");
                files.into_iter().enumerate().map(move |(i, f)| (f, join(&p, i)))
            })
            .collect();
        out.extend(chains);
        out
    }

    /// Every use of a model (glTF/GLB) name, as `(name, pointer)`, in object order.
    pub fn used_model_names(&self) -> Vec<(String, String)> {
        let objects = self.objects.iter().enumerate();
        objects.filter_map(|(i, o)| Some((o.gltf.clone()?, join(&join("/objects", i), "gltf")))).collect()
    }

    /// The distinct layer names, in order of first use by `objects`.
    pub fn layers(&self) -> Vec<&str> {
        let mut seen = BTreeSet::new();
        self.objects.iter().map(|o| o.layer.as_str()).filter(|l| seen.insert(*l)).collect()
    }

    /// Triangles the procedural meshes make (plane 2, box 12, sphere 2 · segments · (rings − 1)),
    /// each multiplied by 4^level when its material asks for a fixed displacement `level`.
    /// glTF models are not counted (their size is known only once decoded).
    pub fn procedural_triangle_estimate(&self) -> u64 {
        self.procedural_triangles_by_object().map(|(_, n)| n).fold(0u64, u64::saturating_add)
    }

    /// [`Self::procedural_triangle_estimate`]'s terms: each procedural object's index and count.
    pub fn procedural_triangles_by_object(&self) -> impl Iterator<Item = (usize, u64)> + '_ {
        let level = |o: &super::object::Object| {
            let m = self.materials.get(o.material.as_deref()?)?;
            m.displacement.as_ref()?.level
        };
        self.objects.iter().enumerate().filter_map(move |(i, o)| {
            let base = o.mesh.as_ref()?.triangle_count();
            let factor = 4u64.checked_pow(level(o).unwrap_or(0)).unwrap_or(u64::MAX);
            Some((i, base.saturating_mul(factor)))
        })
    }
}

/// Every map or model name the scene uses that is neither declared under `maps` nor present in
/// `assets`, each once, at its first use ([`Error::MissingAsset`]).
pub fn missing_assets(scene: &Scene, assets: &Assets) -> Vec<Error> {
    let mut reported = BTreeSet::new();
    let uses = scene.used_map_names().into_iter().chain(scene.used_model_names());
    uses.filter(|(name, _)| !scene.maps.contains_key(name) && assets.get(name).is_none())
        .filter(|(name, _)| reported.insert(name.clone()))
        .map(|(name, pointer)| Error::MissingAsset { name, pointer })
        .collect()
}
