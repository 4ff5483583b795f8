//! Setup: a validated scene and its assets to a [`Prepared`] render.
//!
//! Builds exactly what the scene uses (model no more than a scene needs): each procedural mesh
//! once per object, each glTF file decoded once however many objects use it, materials and
//! lights resolved to world-space shading parameters, and the layers in order of first use.
//! Refuses before any work: an invalid scene, a feature not built yet, a missing asset, or a
//! scene over its triangle limit.

use std::collections::BTreeMap;
use std::sync::Arc;

use glam::{DMat4, Mat3, Mat4, Vec3};

use crate::assets::Assets;
use crate::decode::gltf::{self, GltfMaterial};
use crate::error::{Error, Result};
use crate::geometry::{Mesh, camera, primitives};
use crate::limits::Limits;
use crate::output::encode::Encoding8;
use crate::raster::Cull;
use crate::scene::{self, Encoding, Interpolation, Light as SceneLight, MeshSource, Scene};
use crate::shade::SurfaceMaterial;
use crate::shade::interp::Mode;
use crate::shade::light::Light;

/// One mesh to draw, placed and with its material.
#[derive(Debug, Clone)]
pub struct Drawable {
    /// The mesh (shared between objects that use the same glTF file).
    pub mesh: Arc<Mesh>,
    /// Object to world.
    pub model: Mat4,
    /// Inverse transpose of the model's upper 3×3.
    pub normal_matrix: Mat3,
    /// Shading parameters.
    pub material: SurfaceMaterial,
    /// Face culling.
    pub cull: Cull,
    /// JSON pointer of the scene object it comes from.
    pub pointer: String,
}

/// One layer: a name and the drawables in it, in scene order.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerPlan {
    /// Layer name.
    pub name: String,
    /// Indices into [`Prepared::objects`].
    pub objects: Vec<usize>,
}

/// A scene ready to render any number of frames.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Supersampling grid per axis (samples per pixel = its square).
    pub samples_per_axis: u32,
    /// 8-bit output encoding.
    pub encoding: Encoding8,
    /// World to clip (f64: object matrices are multiplied in before the cast to f32).
    pub view_proj: DMat4,
    /// Eye position.
    pub eye: Vec3,
    /// Interpolation of varyings.
    pub mode: Mode,
    /// Premultiplied background.
    pub background: [f32; 4],
    /// Ambient light.
    pub ambient: Vec3,
    /// Lights.
    pub lights: Vec<Light>,
    /// Every drawable.
    pub objects: Vec<Drawable>,
    /// Layers in stacking order (bottom first).
    pub layers: Vec<LayerPlan>,
}

impl Prepared {
    /// Triangles the scene draws.
    pub fn triangle_count(&self) -> u64 {
        self.objects.iter().map(|o| o.mesh.triangle_count() as u64).sum()
    }
}

/// A decoded glTF file: each primitive's mesh (shared by every object using the file), its
/// material and its node transform.
type ImportedModel = Vec<(Arc<Mesh>, GltfMaterial, Mat4)>;

fn v3(a: [f32; 3]) -> Vec3 {
    Vec3::from_array(a)
}

/// Every problem that stops `scene` from rendering with `assets` under `limits`, in order:
/// validation, then features not built yet, then missing assets.
pub fn problems(scene: &Scene, assets: &Assets, limits: &Limits) -> Vec<Error> {
    let mut all = scene::validate(scene, limits);
    all.extend(scene::unsupported(scene));
    all.extend(scene::missing_assets(scene, assets));
    all
}

/// Prepares `scene` for rendering (the untimed setup).
pub fn prepare(scene: &Scene, assets: &Assets, limits: &Limits) -> Result<Prepared> {
    if let Some(e) = problems(scene, assets, limits).into_iter().next() {
        return Err(e);
    }
    let img = &scene.image;
    let cam = &scene.camera;
    let d3 = |a: [f32; 3]| v3(a).as_dvec3();
    let view = camera::look_at(d3(cam.eye), d3(cam.target), d3(cam.up))
        .ok_or_else(|| Error::scene("/camera/up", "the view direction is zero or parallel to `up`"))?;
    let proj = camera::perspective(
        cam.fov_y as f64,
        img.width as f64 / img.height as f64,
        cam.near as f64,
        cam.far as f64,
    );
    let lights = scene.lights.iter().map(resolve_light).collect();

    // Triangle budget first, from what can be counted without decoding.
    let procedural: u64 =
        scene.objects.iter().filter_map(|o| o.mesh.as_ref()).map(|m| m.triangle_count()).sum();
    if procedural > limits.max_triangles {
        return Err(Error::Limit {
            pointer: "/objects".into(),
            what: "triangles",
            actual: procedural,
            limit: limits.max_triangles,
        });
    }

    let mut gltf_cache: BTreeMap<&str, Arc<ImportedModel>> = BTreeMap::new();
    let mut objects = Vec::new();
    let mut layers: Vec<LayerPlan> = Vec::new();
    let mut total = 0u64;
    for (i, obj) in scene.objects.iter().enumerate() {
        let pointer = format!("/objects/{i}");
        let model = obj.transform.matrix();
        let scene_material = obj.material.as_ref().and_then(|m| scene.materials.get(m));
        let mut placed: Vec<(Arc<Mesh>, Mat4, SurfaceMaterial, Cull)> = Vec::new();
        if let Some(src) = &obj.mesh {
            let mesh = match src {
                MeshSource::Plane(p) => primitives::plane(p.size, p.uv_scale),
                MeshSource::Sphere(s) => primitives::uv_sphere(s.radius, s.segments, s.rings),
                MeshSource::Box(b) => primitives::cuboid(b.size),
            };
            let m = scene_material.cloned().unwrap_or_default();
            placed.push((Arc::new(mesh), model, surface(&m, Vec3::ONE, 1.0), cull(m.cull)));
        } else if let Some(name) = &obj.gltf {
            let prims = match gltf_cache.get(name.as_str()) {
                Some(p) => p.clone(),
                None => {
                    let bytes = assets.get(name).ok_or_else(|| Error::MissingAsset {
                        name: name.clone(),
                        pointer: format!("{pointer}/gltf"),
                    })?;
                    let prims = gltf::import(name, bytes, assets, limits).map_err(|e| match e {
                        Error::Limit { what, actual, limit, .. } => {
                            Error::Limit { pointer: format!("{pointer}/gltf"), what, actual, limit }
                        }
                        e => e,
                    })?;
                    let prims: Vec<_> =
                        prims.into_iter().map(|p| (Arc::new(p.mesh), p.material, p.transform)).collect();
                    let prims = Arc::new(prims);
                    gltf_cache.insert(name, prims.clone());
                    prims
                }
            };
            for (mesh, gm, transform) in prims.iter() {
                let (m, c) = match scene_material {
                    // A scene material replaces the file's.
                    Some(m) => (surface(m, Vec3::ONE, 1.0), cull(m.cull)),
                    None => {
                        let base = scene::Material { unlit: gm.unlit, ..Default::default() };
                        let c = if gm.double_sided { Cull::None } else { Cull::Back };
                        (surface(&base, gm.base_color.truncate(), gm.base_color.w), c)
                    }
                };
                placed.push((mesh.clone(), model * *transform, m, c));
            }
        }
        for (mesh, model, material, cull) in placed {
            total += mesh.triangle_count() as u64;
            if total > limits.max_triangles {
                return Err(Error::Limit {
                    pointer: pointer.clone(),
                    what: "triangles",
                    actual: total,
                    limit: limits.max_triangles,
                });
            }
            let normal_matrix = Mat3::from_mat4(model).inverse().transpose();
            let normal_matrix = if normal_matrix.is_finite() { normal_matrix } else { Mat3::IDENTITY };
            let k = objects.len();
            objects.push(Drawable { mesh, model, normal_matrix, material, cull, pointer: pointer.clone() });
            match layers.iter_mut().find(|l| l.name == obj.layer) {
                Some(l) => l.objects.push(k),
                None => layers.push(LayerPlan { name: obj.layer.clone(), objects: vec![k] }),
            }
        }
    }
    if layers.is_empty() {
        layers.push(LayerPlan { name: "main".into(), objects: vec![] });
    }
    Ok(Prepared {
        width: img.width,
        height: img.height,
        samples_per_axis: (img.samples as f64).sqrt().round().max(1.0) as u32,
        encoding: match img.encoding {
            Encoding::Srgb => Encoding8::Srgb,
            Encoding::Linear => Encoding8::Linear,
        },
        view_proj: proj * view,
        eye: v3(cam.eye),
        mode: match scene.interpolation {
            Interpolation::Perspective => Mode::Perspective,
            Interpolation::Affine => Mode::Affine,
            Interpolation::Flat => Mode::Flat,
        },
        background: scene.background,
        ambient: v3(scene.ambient),
        lights,
        objects,
        layers,
    })
}

fn surface(m: &scene::Material, tint: Vec3, alpha: f32) -> SurfaceMaterial {
    SurfaceMaterial {
        color: v3(m.color) * tint,
        alpha: m.alpha * alpha,
        specular: m.specular,
        shininess: m.shininess,
        unlit: m.unlit,
    }
}

fn cull(c: scene::Cull) -> Cull {
    match c {
        scene::Cull::None => Cull::None,
        scene::Cull::Back => Cull::Back,
        scene::Cull::Front => Cull::Front,
    }
}

fn resolve_light(l: &SceneLight) -> Light {
    match l {
        SceneLight::Directional(d) => Light::Directional {
            to_light: -v3(d.direction).normalize_or(Vec3::NEG_Y),
            radiance: v3(d.color) * d.intensity,
        },
        SceneLight::Point(p) => {
            Light::Point { position: v3(p.position), radiance: v3(p.color) * p.intensity, range: p.range }
        }
        SceneLight::Spot(s) => Light::Spot {
            position: v3(s.position),
            direction: v3(s.direction).normalize_or(Vec3::NEG_Y),
            cos_outer: s.cone_angle.to_radians().cos(),
            cos_inner: (s.cone_angle - s.penumbra).max(0.0).to_radians().cos(),
            radiance: v3(s.color) * s.intensity,
        },
    }
}
