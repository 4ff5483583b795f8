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

use super::composite::{self, CompositePlan};
use super::convert;
use super::frame::Frame;
use super::targets::Targets;
use crate::assets::Assets;
use crate::cancel::Cancel;
use crate::decode::gltf::{self, AlphaMode, GltfMaterial, GltfTextureRef};
use crate::decode::image::decode_image;
use crate::error::{Error, Result};
use crate::geometry::{Mesh, camera, primitives};
use crate::limits::Limits;
use crate::output::encode::Encoding8;
use crate::raster::Cull;
use crate::scene::{self, Encoding, Interpolation, Light as SceneLight, MeshSource, Scene};
use crate::shade::interp::Mode;
use crate::shade::light::Light;
use crate::shade::{SurfaceMaterial, TextureBinding};
use crate::texture::{Sampler, Texture, Usage, procedural};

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
    /// Face culling, in screen space: already swapped for a mirrored model.
    pub cull: Cull,
    /// Whether the model matrix mirrors (negative determinant): the mesh's front faces, counter-
    /// clockwise in object space, are clockwise on screen (glTF 2.0, "Transformations").
    pub mirrored: bool,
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
    /// Every map a material samples, decoded or generated once per (name, usage); a map read
    /// with a mip-mapped filter builds its chain on its first minified lookup.
    pub maps: Vec<Texture>,
    /// The name of each of [`Prepared::maps`].
    pub map_names: Vec<String>,
    /// The scene's composite expression, resolved (else the layers stack with `over`).
    pub composite: Option<CompositePlan>,
    /// Frame buffers handed back by [`Prepared::recycle`], for the next frame.
    pub targets: Targets,
    /// What the scene's models ask for that is ignored although it changes the picture, each
    /// prefixed with the pointer of the first object that uses the model.
    pub warnings: Vec<String>,
}

impl Prepared {
    /// How many maps have built a mip chain so far (on demand, by a minified lookup).
    pub fn mip_chains_built(&self) -> usize {
        self.maps.iter().filter(|m| m.built_on_demand()).count()
    }

    /// Hands a finished frame's buffers back, for the next frame of this scene to render into
    /// (as a framebuffer is reused from frame to frame) instead of allocating its own.
    pub fn recycle(&self, frame: Frame) {
        self.targets.give_color(frame.image.pixels);
        frame.layers.into_iter().for_each(|l| self.targets.give_layer(l));
    }

    /// Triangles the scene draws.
    pub fn triangle_count(&self) -> u64 {
        self.objects.iter().map(|o| o.mesh.triangle_count() as u64).sum()
    }
}

/// A decoded glTF file: each primitive's mesh (shared by every object using the file), its
/// material and its node transform.
type ImportedModel = Vec<(Arc<Mesh>, GltfMaterial, Mat4, [Option<TextureBinding>; 2])>;

/// The binding of a glTF texture reference whose image is map `first + t.image`: its sampler,
/// coordinate set (0 or 1: the importer refuses others) and transform.
fn gltf_binding(maps: &mut MapTable<'_>, first: u32, t: GltfTextureRef) -> TextureBinding {
    let sampler =
        Sampler { filter: t.filter, wrap: t.wrap_s, wrap_v: t.wrap_t, anisotropy: Sampler::MAX_ANISOTROPY };
    TextureBinding {
        uv_set: t.tex_coord.min(1) as u8,
        uv_transform: t.uv_transform,
        ..maps.binding(first + t.image as u32, sampler)
    }
}

/// The maps of a render, each decoded once per name and usage.
struct MapTable<'s> {
    scene: &'s Scene,
    assets: &'s Assets,
    limits: &'s Limits,
    index: BTreeMap<(String, bool), u32>,
    maps: Vec<Texture>,
    names: Vec<String>,
}

impl MapTable<'_> {
    /// Map `k` read through `sampler` (with texture coordinate set 0, untransformed): a
    /// mip-mapped filter lets its chain be built on demand.
    fn binding(&mut self, k: u32, sampler: Sampler) -> TextureBinding {
        if sampler.needs_mips()
            && let Some(m) = self.maps.get_mut(k as usize)
        {
            m.mips_on_demand();
        }
        TextureBinding { map: k, sampler, uv_set: 0, uv_transform: None }
    }

    /// The binding for a scene material's texture: the map's index (decoding or generating it
    /// the first time), and its sampler.
    fn bind(&mut self, t: &scene::TextureRef) -> Result<TextureBinding> {
        let usage = if t.data { Usage::Data } else { Usage::Color };
        let sampler = convert::sampler(t);
        let key = (t.map.clone(), t.data);
        let k = match self.index.get(&key) {
            Some(&k) => k,
            None => {
                let texture = if let Some(scene::MapDef::Levels(files)) = self.scene.maps.get(&t.map) {
                    let mut levels = Vec::with_capacity(files.len());
                    for file in files {
                        let bytes = self.assets.get(file).ok_or_else(|| Error::MissingAsset {
                            name: file.clone(),
                            pointer: format!("/maps/{}/levels", t.map),
                        })?;
                        let decoded = decode_image(file, bytes, usage, self.limits)?;
                        levels.extend(decoded.levels.into_iter().take(1));
                    }
                    Texture::from_levels(levels).map_err(|e| match e {
                        Error::Decode { kind, message, .. } => {
                            Error::Decode { name: format!("mip chain `{}`", t.map), kind, message }
                        }
                        e => e,
                    })?
                } else if let Some(def) = self.scene.maps.get(&t.map).and_then(convert::procedural) {
                    procedural::generate(&def, usage)
                } else {
                    let bytes = self
                        .assets
                        .get(&t.map)
                        .ok_or_else(|| Error::MissingAsset { name: t.map.clone(), pointer: String::new() })?;
                    decode_image(&t.map, bytes, usage, self.limits)?
                };
                let k = self.maps.len() as u32;
                self.maps.push(texture);
                self.names.push(t.map.clone());
                self.index.insert(key, k);
                k
            }
        };
        Ok(self.binding(k, sampler))
    }
}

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

/// The problems of the glTF models `scene` uses that show without reading their buffers or
/// images ([`gltf::check_model`]: framing, JSON, required extensions, hierarchy, declared counts),
/// each model once. For a validation that must not decode; [`prepare`] finds these and more.
pub fn model_problems(scene: &Scene, assets: &Assets, limits: &Limits) -> Vec<Error> {
    let mut seen = std::collections::BTreeSet::new();
    scene
        .used_model_names()
        .into_iter()
        .filter(|(name, _)| seen.insert(name.clone()))
        .filter_map(|(name, _)| gltf::check_model(&name, assets.get(&name)?, limits).err())
        .collect()
}

/// Prepares `scene` for rendering (the untimed setup).
pub fn prepare(scene: &Scene, assets: &Assets, limits: &Limits) -> Result<Prepared> {
    prepare_with(scene, assets, limits, &Cancel::new())
}

/// [`prepare`], checking `cancel` before each map and each object is decoded or built, so that
/// a request whose time budget ran out (or whose client left) during set-up stops there.
pub fn prepare_with(scene: &Scene, assets: &Assets, limits: &Limits, cancel: &Cancel) -> Result<Prepared> {
    cancel.check()?;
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

    let mut maps =
        MapTable { scene, assets, limits, index: BTreeMap::new(), maps: Vec::new(), names: Vec::new() };
    let mut bound: BTreeMap<&str, Option<TextureBinding>> = BTreeMap::new();
    // With a composite, only the layers it reads are rendered, so only their objects are built.
    let all_layers = scene.layers();
    let referenced = scene.composite.as_ref().map(|c| composite::referenced_layers(c, &all_layers));
    let drawn = |o: &&scene::Object| referenced.as_ref().is_none_or(|r| r.contains(&o.layer.as_str()));
    for (name, m) in &scene.materials {
        // Only materials some drawn object uses read their maps.
        if !scene.objects.iter().filter(drawn).any(|o| o.material.as_deref() == Some(name.as_str())) {
            continue;
        }
        cancel.check()?;
        let binding = match &m.texture {
            Some(t) => {
                Some(maps.bind(t).map_err(|e| with_pointer(e, &format!("/materials/{name}/texture/map")))?)
            }
            None => None,
        };
        bound.insert(name, binding);
    }
    let mut gltf_cache: BTreeMap<&str, Arc<ImportedModel>> = BTreeMap::new();
    let mut warnings = Vec::new();
    let mut objects = Vec::new();
    let mut layers: Vec<LayerPlan> = Vec::new();
    let mut total = 0u64;
    for (i, obj) in scene.objects.iter().enumerate() {
        if !drawn(&obj) {
            continue;
        }
        cancel.check()?;
        let pointer = format!("/objects/{i}");
        let model = obj.transform.matrix();
        let scene_material = obj.material.as_ref().and_then(|m| scene.materials.get(m));
        let texture = obj.material.as_deref().and_then(|m| bound.get(m).copied().flatten());
        let mut placed: Vec<(Arc<Mesh>, Mat4, SurfaceMaterial, Cull)> = Vec::new();
        if let Some(src) = &obj.mesh {
            let mesh = match src {
                MeshSource::Plane(p) => primitives::plane(p.size, p.uv_scale),
                MeshSource::Sphere(s) => primitives::uv_sphere(s.radius, s.segments, s.rings),
                MeshSource::Box(b) => primitives::cuboid(b.size),
            };
            let m = scene_material.cloned().unwrap_or_default();
            placed.push((Arc::new(mesh), model, surface(&m, Vec3::ONE, 1.0, texture), cull(m.cull)));
        } else if let Some(name) = &obj.gltf {
            let prims = match gltf_cache.get(name.as_str()) {
                Some(p) => p.clone(),
                None => {
                    let bytes = assets.get(name).ok_or_else(|| Error::MissingAsset {
                        name: name.clone(),
                        pointer: format!("{pointer}/gltf"),
                    })?;
                    let model = gltf::import_model(name, bytes, assets, limits)
                        .map_err(|e| with_pointer(e, &format!("{pointer}/gltf")))?;
                    warnings.extend(model.warnings.iter().map(|w| format!("{pointer}/gltf: {name} {w}")));
                    // The model's images join the scene's maps (decoded once per file).
                    let first = maps.maps.len() as u32;
                    for (k, image) in model.images.into_iter().enumerate() {
                        maps.maps.push(image);
                        maps.names.push(format!("{name}#image{k}"));
                    }
                    let prims: Vec<_> = model
                        .primitives
                        .into_iter()
                        .map(|p| {
                            let mut bind =
                                |t: Option<GltfTextureRef>| t.map(|t| gltf_binding(&mut maps, first, t));
                            let textures =
                                [bind(p.material.base_color_texture), bind(p.material.emissive_texture)];
                            (Arc::new(p.mesh), p.material, p.transform, textures)
                        })
                        .collect();
                    let prims = Arc::new(prims);
                    gltf_cache.insert(name, prims.clone());
                    prims
                }
            };
            for (mesh, gm, transform, [gltf_texture, emissive_texture]) in prims.iter() {
                let (m, c) = match scene_material {
                    // A scene material replaces the file's.
                    Some(m) => (surface(m, Vec3::ONE, 1.0, texture), cull(m.cull)),
                    None => {
                        let base = scene::Material { unlit: gm.unlit, ..Default::default() };
                        let c = if gm.double_sided { Cull::None } else { Cull::Back };
                        let mut m = surface(&base, gm.base_color.truncate(), gm.base_color.w, *gltf_texture);
                        (m.emissive, m.emissive_texture) = (gm.emissive, *emissive_texture);
                        m.alpha_mode = match gm.alpha_mode {
                            AlphaMode::Opaque => crate::shade::AlphaMode::Opaque,
                            AlphaMode::Mask(cutoff) => crate::shade::AlphaMode::Mask(cutoff),
                            AlphaMode::Blend => crate::shade::AlphaMode::Blend,
                        };
                        (m, c)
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
            let linear = Mat3::from_mat4(model);
            let normal_matrix = linear.inverse().transpose();
            let normal_matrix = if normal_matrix.is_finite() { normal_matrix } else { Mat3::IDENTITY };
            // Only the sign counts (a model scaled down a thousandfold has a tiny determinant).
            let mirrored = linear.determinant() < 0.0;
            let cull = if mirrored { cull.mirrored() } else { cull };
            let k = objects.len();
            objects.push(Drawable {
                mesh,
                model,
                normal_matrix,
                material,
                cull,
                mirrored,
                pointer: pointer.clone(),
            });
            match layers.iter_mut().find(|l| l.name == obj.layer) {
                Some(l) => l.objects.push(k),
                None => layers.push(LayerPlan { name: obj.layer.clone(), objects: vec![k] }),
            }
        }
    }
    if layers.is_empty() && scene.composite.is_none() {
        layers.push(LayerPlan { name: "main".into(), objects: vec![] });
    }
    let composite = match &scene.composite {
        Some(root) => {
            let names: Vec<&str> = layers.iter().map(|l| l.name.as_str()).collect();
            Some(composite::plan(root, &names, assets, limits, (img.width, img.height))?)
        }
        None => None,
    };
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
        maps: maps.maps,
        map_names: maps.names,
        composite,
        targets: Targets::default(),
        warnings,
    })
}

/// Gives a pointer-less error (from a decoder) the pointer of the scene field that named it.
fn with_pointer(e: Error, pointer: &str) -> Error {
    match e {
        Error::Limit { pointer: p, what, actual, limit } if p.is_empty() => {
            Error::Limit { pointer: pointer.into(), what, actual, limit }
        }
        Error::MissingAsset { name, pointer: p } if p.is_empty() => {
            Error::MissingAsset { name, pointer: pointer.into() }
        }
        e => e,
    }
}

fn surface(m: &scene::Material, tint: Vec3, alpha: f32, texture: Option<TextureBinding>) -> SurfaceMaterial {
    SurfaceMaterial {
        color: v3(m.color) * tint,
        alpha: m.alpha * alpha,
        specular: m.specular,
        shininess: m.shininess,
        unlit: m.unlit,
        texture,
        emissive: Vec3::ZERO,
        emissive_texture: None,
        alpha_mode: crate::shade::AlphaMode::Blend,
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
