//! Setup: a validated scene and its assets to a [`Prepared`] render.
//!
//! Builds exactly what the scene uses (model no more than a scene needs): each procedural mesh
//! once per object, each glTF file decoded once however many objects use it, materials and
//! lights resolved to world-space shading parameters, and the layers in order of first use.
//! Refuses before any work: an invalid scene, a feature not built yet, a missing asset, or a
//! scene over its triangle limit.

mod camera;
mod environment;
mod maps;
mod materials;
mod models;
pub mod shadows;

use std::sync::Arc;

use glam::{DMat4, Mat3, Mat4, Vec3};

use super::composite;
use super::convert;
use super::frame::Frame;
use super::graph::{Compose, PassGraph};
use super::targets::Targets;
use super::view::View;
use crate::assets::Assets;
use crate::cancel::Cancel;
use crate::decode::gltf;
use crate::error::{Error, Result};
use crate::geometry::Mesh;
use crate::limits::Limits;
use crate::output::encode::Encoding8;
use crate::raster::Cull;
use crate::scene::{self, Scene};
use crate::shade::light::Light;
use crate::shade::shadow::{LightShadow, ShadowFace};
use crate::shade::{Program, SurfaceMaterial};
use crate::texture::Texture;
use maps::MapTable;
use shadows::ShadowPlan;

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
    /// What its samples compute, from its material and mesh ([`Program::of`]).
    pub program: Program,
    /// Face culling, in screen space: already swapped for a mirrored model.
    pub cull: Cull,
    /// Whether the model matrix mirrors (negative determinant): the mesh's front faces, counter-
    /// clockwise in object space, are clockwise on screen (glTF 2.0, "Transformations").
    pub mirrored: bool,
    /// JSON pointer of the scene object it comes from.
    pub pointer: String,
    /// Whether no part of it can shadow another part (a procedural plane, box or sphere not
    /// displaced): its shadow maps then need not cover it for its own sake.
    pub convex: bool,
    /// Whether it is a closed surface (a procedural sphere or box not displaced): from a light
    /// outside it, its faces turned away from the light are hidden behind the others, and its
    /// shadow maps skip them.
    pub closed: bool,
}

/// One layer of the camera: a name and the drawables in it, in scene order.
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
    /// 8-bit output encoding.
    pub encoding: Encoding8,
    /// The scene's camera, drawing every drawable (each layer's pass draws its own).
    pub camera: View,
    /// Premultiplied background.
    pub background: [f32; 4],
    /// Ambient light.
    pub ambient: Vec3,
    /// Lights.
    pub lights: Vec<Light>,
    /// Every drawable.
    pub objects: Vec<Drawable>,
    /// Every map a material samples, decoded or generated once per (name, usage); a map read
    /// with a mip-mapped filter builds its chain on its first minified lookup.
    pub maps: Vec<Texture>,
    /// The name of each of [`Prepared::maps`].
    pub map_names: Vec<String>,
    /// The frame's passes: today one per layer (bottom first), then the composite (the
    /// scene's expression, else the layers stacked with `over`).
    pub graph: PassGraph,
    /// Frame buffers handed back by [`Prepared::recycle`], for the next frame.
    pub targets: Targets,
    /// What the scene's models ask for that is ignored although it changes the picture, each
    /// prefixed with the pointer of the first object that uses the model.
    pub warnings: Vec<String>,
    /// Triangles made by tessellation for displacement maps (in prepare, from the camera's view).
    pub tessellated_triangles: u64,
    /// The shadow maps of the lights that cast shadows on something the camera sees; their
    /// faces are the graph's shadow map slots, in order.
    pub shadows: Vec<ShadowPlan>,
    /// The scene's environment, the background where no layer covers a pixel.
    pub environment: Option<crate::shade::environment::Environment>,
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
        frame.shadow_maps.into_iter().for_each(|s| self.targets.give_depth(s.depth.depth));
    }

    /// Every planned shadow map face in slot order: its plan, its face index and its matrix
    /// and side.
    fn shadow_faces(&self) -> impl Iterator<Item = (usize, usize, &DMat4, u32)> + '_ {
        self.shadows.iter().enumerate().flat_map(|(i, s)| {
            s.faces.iter().enumerate().filter_map(move |(k, f)| f.as_ref().map(|(m, size)| (i, k, m, *size)))
        })
    }

    /// Per light, its shadow maps as the shading stage reads them (`frame_shadows` by slot);
    /// empty when no light casts shadows.
    pub(crate) fn light_shadows<'a>(
        &self,
        frame_shadows: &'a [Option<super::layer::ShadowDepth>],
    ) -> Vec<Option<LightShadow<'a>>> {
        if self.shadows.is_empty() {
            return Vec::new();
        }
        let mut out: Vec<Option<LightShadow<'a>>> = (0..self.lights.len()).map(|_| None).collect();
        for s in &self.shadows {
            let faces = s.faces.iter().map(|_| None).collect();
            let to_light = match self.lights.get(s.light) {
                Some(Light::Directional { to_light, .. }) => Some(*to_light),
                _ => None,
            };
            out[s.light] = Some(LightShadow { params: s.params, faces, cube: s.cube, to_light });
        }
        for (slot, (i, k, m, size)) in self.shadow_faces().enumerate() {
            let light = self.shadows[i].light;
            let (Some(Some(d)), Some(ls)) = (frame_shadows.get(slot), out[light].as_mut()) else { continue };
            let face = ShadowFace::new(m.as_mat4(), size, &d.image.depth);
            ls.faces[k] = Some(face.with_drawn(&d.drawn, super::layer::SHADOW_TILE));
        }
        out
    }

    /// The shadow passes' views, in slot order, with their pass names.
    fn shadow_views(&self) -> Vec<(String, View)> {
        self.shadow_faces()
            .map(|(i, k, m, size)| {
                let view = View {
                    view_proj: *m,
                    eye: self.shadows[i].cube.unwrap_or(Vec3::ZERO),
                    width: size,
                    height: size,
                    samples_per_axis: 1,
                    mode: crate::shade::interp::Mode::Perspective,
                    culling: super::view::FaceCulling::Each(self.shadows[i].culls.clone()),
                    objects: self.shadows[i].casters.clone(),
                    writes: super::view::Writes::ShadowDepth,
                };
                (self.shadows[i].face_name(k), view)
            })
            .collect()
    }

    /// The camera's layers stacked with `over` in this order (the first at the bottom), in
    /// place of the frame's passes: for a test or a tool that draws prepared objects its own way.
    ///
    /// # Errors
    /// [`Error::Internal`] if a layer names a drawable that does not exist.
    pub fn with_layers(mut self, layers: Vec<LayerPlan>) -> Result<Prepared> {
        if layers.iter().flat_map(|l| &l.objects).any(|&o| o >= self.objects.len()) {
            return Err(Error::Internal("a layer names a drawable that does not exist".into()));
        }
        let views = layers.into_iter().map(|l| (l.name, self.camera.with_objects(l.objects))).collect();
        self.graph = PassGraph::frame(self.shadow_views(), views, Compose::Stack)?;
        Ok(self)
    }

    /// The names of the layers the frame renders, in the order the composite reads them.
    pub fn layer_names(&self) -> Vec<&str> {
        self.graph.layer_passes().iter().map(|p| p.name.as_str()).collect()
    }

    /// Triangles the scene draws.
    pub fn triangle_count(&self) -> u64 {
        self.objects.iter().map(|o| o.mesh.triangle_count() as u64).sum()
    }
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
///
/// The steps, each a file of this module: check every problem first; the [`camera`] view; the
/// triangle budget of what can be counted without decoding; the [`materials`] that drawn
/// objects use, with their [`maps`]; the [`models`] (meshes, glTF files, drawables, layers);
/// then the frame's pass graph (a view per layer and the composite).
pub fn prepare_with(scene: &Scene, assets: &Assets, limits: &Limits, cancel: &Cancel) -> Result<Prepared> {
    cancel.check()?;
    if let Some(e) = problems(scene, assets, limits).into_iter().next() {
        return Err(e);
    }
    let camera = camera::camera_view(scene)?;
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
    // With a composite, only the layers it reads are rendered, so only their objects are built.
    let all_layers = scene.layers();
    let referenced = scene.composite.as_ref().map(|c| composite::referenced_layers(c, &all_layers));
    let drawn = |o: &scene::Object| referenced.as_ref().is_none_or(|r| r.contains(&o.layer.as_str()));
    let mut maps = MapTable::new(scene, assets, limits);
    let bound = materials::bind_used(scene, drawn, &mut maps, cancel)?;
    let inputs = models::ModelInputs { scene, assets, limits, cancel, camera: &camera, bound: &bound };
    let models::Models { objects, mut layers, mut warnings, tessellated } =
        models::build(inputs, drawn, &mut maps)?;
    if layers.is_empty() && scene.composite.is_none() {
        layers.push(LayerPlan { name: "main".into(), objects: vec![] });
    }
    let compose = match &scene.composite {
        Some(root) => {
            let names: Vec<&str> = layers.iter().map(|l| l.name.as_str()).collect();
            let size = (scene.image.width, scene.image.height);
            Compose::Expression(composite::plan(root, &names, assets, limits, size)?)
        }
        None => Compose::Stack,
    };
    let camera = View { objects: (0..objects.len()).collect(), ..camera };
    let views = layers.into_iter().map(|l| (l.name, camera.with_objects(l.objects))).collect();
    let shadows = shadows::plan(scene, &objects, &camera.view_proj);
    let environment = environment::environment(scene, assets, limits)?;
    if environment.is_some() && scene.background != [0.0; 4] {
        warnings.push("/background: not shown: the environment is the background".into());
    }
    // A shadow pass draws depth alone: a caster's coverage is its triangles, whatever its
    // alpha says. Said, not silently dropped.
    for plan in &shadows {
        for &c in &plan.casters {
            let o = &objects[c];
            let see_through = match o.material.alpha_mode {
                crate::shade::AlphaMode::Opaque => false,
                crate::shade::AlphaMode::Mask(_) => true,
                crate::shade::AlphaMode::Blend => o.material.alpha < 1.0,
            };
            let w = format!(
                "{}: its shadow (of /lights/{}) is opaque: shadow maps do not read alpha",
                o.pointer, plan.light
            );
            if see_through && !warnings.contains(&w) {
                warnings.push(w);
            }
        }
    }
    let mut p = Prepared {
        width: scene.image.width,
        height: scene.image.height,
        encoding: convert::encoding(scene.image.encoding),
        camera,
        background: scene.background,
        ambient: convert::vec3(scene.ambient),
        lights: scene.lights.iter().map(convert::light).collect(),
        objects,
        graph: PassGraph::layers(Vec::new(), Compose::Stack)?,
        maps: maps.maps,
        map_names: maps.names,
        targets: Targets::default(),
        warnings,
        tessellated_triangles: tessellated,
        shadows,
        environment,
    };
    p.graph = PassGraph::frame(p.shadow_views(), views, compose)?;
    Ok(p)
}
