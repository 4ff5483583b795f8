//! Validation of `objects`: names, geometry sources, meshes, transforms, materials, layers and
//! the triangle budget (see `validate.rs`).

use std::collections::{BTreeMap, BTreeSet};

use super::check::Check;
use super::object::{MeshSource, Object, Scale};
use super::pointer::join;
use super::types::Scene;
use super::validate::MAX_SPHERE_VERTICES;

impl Check<'_> {
    pub(super) fn objects(&mut self, scene: &Scene) {
        let mut names: BTreeMap<&str, usize> = BTreeMap::new();
        let mut layers: BTreeSet<&str> = BTreeSet::new();
        let mut layers_reported = false;
        for (i, o) in scene.objects.iter().enumerate() {
            let p = &join("/objects", i);
            if let Some(name) = &o.name {
                if let Some(first) = names.get(name.as_str()) {
                    self.scene(
                        &join(p, "name"),
                        format!("duplicate object name {name:?} (also /objects/{first})"),
                    );
                } else {
                    names.insert(name, i);
                }
            }
            self.object(p, o, scene);
            if o.layer.is_empty() {
                self.scene(&join(p, "layer"), "`layer` must not be empty".into());
            }
            layers.insert(&o.layer);
            let limit = self.limits.max_layers;
            if layers.len() as u64 > u64::from(limit) && !layers_reported {
                layers_reported = true;
                let total = scene.objects.iter().map(|o| o.layer.as_str()).collect::<BTreeSet<_>>().len();
                self.limit(&join(p, "layer"), "layers", total as u64, limit.into());
            }
        }
        let triangles = scene.procedural_triangle_estimate();
        if triangles > self.limits.max_triangles {
            // Named at the object that makes the most of them.
            let biggest = scene.procedural_triangles_by_object().max_by_key(|&(_, n)| n).map(|(i, _)| i);
            let pointer = biggest.map_or_else(|| "/objects".to_owned(), |i| format!("/objects/{i}"));
            self.limit(&pointer, "triangles (procedural meshes)", triangles, self.limits.max_triangles);
        }
    }

    fn object(&mut self, p: &str, o: &Object, scene: &Scene) {
        match (&o.mesh, &o.gltf) {
            (Some(_), Some(_)) | (None, None) => {
                self.scene(p, "an object needs exactly one of `mesh` or `gltf`".into());
            }
            _ => {}
        }
        if let Some(mesh) = &o.mesh {
            self.mesh(&join(&join(p, "mesh"), mesh.kind()), mesh);
        }
        if let Some(name) = &o.gltf {
            let p = &join(p, "gltf");
            if scene.maps.contains_key(name) {
                self.scene(p, format!("`gltf` names {name:?}, a procedural map under `maps`, not a model"));
            } else {
                self.asset_name(p, name, scene);
            }
        }
        let t = &o.transform;
        let tp = &join(p, "transform");
        self.vec(&join(tp, "translate"), &t.translate);
        self.any(&join(tp, "rotate_x"), t.rotate_x);
        self.any(&join(tp, "rotate_y"), t.rotate_y);
        self.any(&join(tp, "rotate_z"), t.rotate_z);
        let sp = &join(tp, "scale");
        match t.scale {
            Scale::Uniform(s) => self.num(sp, s, |v| v != 0.0, "non-zero"),
            Scale::PerAxis(s) => self.nums(sp, &s, |v| v != 0.0, "non-zero"),
        };
        if let Some(name) = &o.material
            && !scene.materials.contains_key(name)
        {
            let known: Vec<String> = scene.materials.keys().map(|k| format!("{k:?}")).collect();
            let known = if known.is_empty() { "none is declared".to_owned() } else { known.join(", ") };
            self.scene(
                &join(p, "material"),
                format!("no material named {name:?} under `materials` ({known})"),
            );
        }
    }

    fn mesh(&mut self, p: &str, mesh: &MeshSource) {
        match mesh {
            MeshSource::Plane(m) => {
                self.nums(&join(p, "size"), &m.size, |v| v > 0.0, "greater than 0");
                self.vec(&join(p, "uv_scale"), &m.uv_scale);
            }
            MeshSource::Box(m) => {
                self.nums(&join(p, "size"), &m.size, |v| v > 0.0, "greater than 0");
            }
            MeshSource::Sphere(m) => {
                self.num(&join(p, "radius"), m.radius, |v| v > 0.0, "greater than 0");
                self.int(&join(p, "segments"), m.segments.into(), m.segments >= 3, "3 or more");
                self.int(&join(p, "rings"), m.rings.into(), m.rings >= 2, "2 or more");
                let vertices = (u64::from(m.segments) + 1) * (u64::from(m.rings) + 1);
                if vertices > MAX_SPHERE_VERTICES {
                    self.limit(
                        p,
                        "sphere vertices ((segments + 1) × (rings + 1))",
                        vertices,
                        MAX_SPHERE_VERTICES,
                    );
                }
            }
        }
    }
}
