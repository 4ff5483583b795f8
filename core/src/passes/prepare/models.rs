//! The models step: every drawn object's meshes (procedural ones built, each glTF file imported
//! once however many objects use it), placed, with its material, culling and program, under
//! the scene's triangle limit; and the layers in order of first use.

use std::collections::BTreeMap;
use std::sync::Arc;

use glam::{Mat3, Mat4, Vec2, Vec3};

use super::super::convert;
use super::super::view::View;
use super::maps::{MapTable, gltf_binding};
use super::materials::{surface, with_pointer};
use super::{Drawable, LayerPlan};
use crate::assets::Assets;
use crate::cancel::Cancel;
use crate::decode::gltf::{self, GltfMaterial, GltfTextureRef};
use crate::error::{Error, Result};
use crate::geometry::{Mesh, primitives, tangents, tessellate};
use crate::limits::Limits;
use crate::raster::Cull;
use crate::scene::{self, MeshSource, Scene};
use crate::shade::{BumpKind, BumpMap, MaterialMaps, Program, SurfaceMaterial};

/// A decoded glTF file: each primitive's mesh (shared by every object using the file), its
/// material, its node transform, and its maps' bindings.
type ImportedModel = Vec<(Arc<Mesh>, GltfMaterial, Mat4, MaterialMaps)>;

/// What the models step gives.
pub(super) struct Models {
    /// Every drawable, in scene order.
    pub objects: Vec<Drawable>,
    /// The layers, in order of first use, each with its drawables.
    pub layers: Vec<LayerPlan>,
    /// What the models ask for that is ignored although it changes the picture.
    pub warnings: Vec<String>,
    /// Triangles made by tessellation for displacement maps.
    pub tessellated: u64,
}

/// The inputs of the models step.
pub(super) struct ModelInputs<'s, 'b> {
    pub scene: &'s Scene,
    pub assets: &'s Assets,
    pub limits: &'s Limits,
    pub cancel: &'s Cancel,
    /// The camera's view (how finely a displaced mesh is tessellated).
    pub camera: &'s View,
    /// The maps of each used scene material ([`super::materials::bind_used`]).
    pub bound: &'b BTreeMap<&'s str, MaterialMaps>,
}

/// Builds the drawables of every object `drawn` accepts, adding glTF images to `maps`.
pub(super) fn build(
    inputs: ModelInputs<'_, '_>,
    drawn: impl Fn(&scene::Object) -> bool,
    maps: &mut MapTable<'_>,
) -> Result<Models> {
    let ModelInputs { scene, assets, limits, cancel, camera, bound } = inputs;
    let mut gltf_cache: BTreeMap<&str, Arc<ImportedModel>> = BTreeMap::new();
    let mut warnings = Vec::new();
    let mut objects = Vec::new();
    let mut layers: Vec<LayerPlan> = Vec::new();
    let mut total = 0u64;
    let mut tangent_cache: BTreeMap<*const Mesh, Arc<Mesh>> = BTreeMap::new();
    let mut tessellated = 0u64;
    for (i, obj) in scene.objects.iter().enumerate() {
        if !drawn(obj) {
            continue;
        }
        cancel.check()?;
        let pointer = format!("/objects/{i}");
        let model = obj.transform.matrix();
        let scene_material = obj.material.as_ref().and_then(|m| scene.materials.get(m));
        let scene_maps = obj.material.as_deref().and_then(|m| bound.get(m).copied()).unwrap_or_default();
        let mut placed: Vec<(Arc<Mesh>, Mat4, SurfaceMaterial, Cull)> = Vec::new();
        if let Some(src) = &obj.mesh {
            let mesh = match src {
                MeshSource::Plane(p) => primitives::plane(p.size, p.uv_scale),
                MeshSource::Sphere(s) => primitives::uv_sphere(s.radius, s.segments, s.rings),
                MeshSource::Box(b) => primitives::cuboid(b.size),
            };
            let m = scene_material.cloned().unwrap_or_default();
            placed.push((
                Arc::new(mesh),
                model,
                surface(&m, Vec3::ONE, 1.0, scene_maps),
                convert::cull(m.cull),
            ));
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
                    let first = maps.add_model_images(name, model.images);
                    let prims: Vec<_> = model
                        .primitives
                        .into_iter()
                        .map(|p| {
                            let mut bind = |t: GltfTextureRef| gltf_binding(maps, first, t);
                            let color = p.material.base_color_texture.map(&mut bind);
                            let emission = p.material.emissive_texture.map(&mut bind);
                            // A normal map of scale 0 changes nothing: not bound.
                            let normal =
                                p.material.normal_texture.filter(|t| t.scale != 0.0 && !p.material.unlit);
                            let bump = normal.map(|t| BumpMap {
                                kind: BumpKind::Normal,
                                map: bind(t),
                                scale: t.scale,
                            });
                            (
                                Arc::new(p.mesh),
                                p.material,
                                p.transform,
                                MaterialMaps { color, emission, bump },
                            )
                        })
                        .collect();
                    let prims = Arc::new(prims);
                    gltf_cache.insert(name, prims.clone());
                    prims
                }
            };
            for (mesh, gm, transform, gltf_maps) in prims.iter() {
                let (m, c) = match scene_material {
                    // A scene material replaces the file's.
                    Some(m) => (surface(m, Vec3::ONE, 1.0, scene_maps), convert::cull(m.cull)),
                    None => {
                        let base = scene::Material { unlit: gm.unlit, ..Default::default() };
                        let c = if gm.double_sided { Cull::None } else { Cull::Back };
                        let mut m = surface(&base, gm.base_color.truncate(), gm.base_color.w, *gltf_maps);
                        m.emissive = gm.emissive;
                        m.alpha_mode = convert::alpha_mode(gm.alpha_mode);
                        (m, c)
                    }
                };
                placed.push((mesh.clone(), model * *transform, m, c));
            }
        }
        let displacement = scene_material.and_then(|m| m.displacement.as_ref()).filter(|d| d.scale != 0.0);
        for (mesh, model, material, cull) in placed {
            // A map read through texture coordinates the mesh lacks is not applied: said, once.
            let mut unapplied = |what: &str, set: u8| {
                let w = format!(
                    "{pointer}: the mesh has no texture coordinates (set {set}), so its {what} is not applied"
                );
                if !warnings.contains(&w) {
                    warnings.push(w);
                }
            };
            let convex = obj.mesh.is_some() && (displacement.is_none() || mesh.uvs.is_empty());
            let closed = convex && !matches!(obj.mesh, Some(MeshSource::Plane(_)));
            let mesh = match displacement {
                Some(_) if mesh.uvs.is_empty() => {
                    unapplied("displacement map", 0);
                    mesh
                }
                Some(d) => {
                    let map_pointer = format!(
                        "/materials/{}/displacement/map",
                        obj.material.as_deref().unwrap_or_default()
                    );
                    let room = limits.max_triangles.saturating_sub(total);
                    let pointers = [pointer.as_str(), map_pointer.as_str()];
                    let (mesh, made) = displaced(&mesh, model, d, camera, maps, room, pointers, cancel)?;
                    tessellated += made;
                    mesh
                }
                None => mesh,
            };
            let mesh = with_needed_tangents(mesh, &material, &mut tangent_cache);
            if let Some(b) = material.maps.bump
                && mesh.uv_set(b.map.uv_set).is_empty()
            {
                unapplied("bump map", b.map.uv_set);
            }
            total += mesh.triangle_count() as u64;
            if total > limits.max_triangles {
                return Err(Error::Limit {
                    pointer: pointer.clone(),
                    what: "triangles",
                    actual: total,
                    limit: limits.max_triangles,
                });
            }
            let k = objects.len();
            objects.push(drawable(mesh, model, material, (cull, convex, closed), pointer.clone()));
            match layers.iter_mut().find(|l| l.name == obj.layer) {
                Some(l) => l.objects.push(k),
                None => layers.push(LayerPlan { name: obj.layer.clone(), objects: vec![k] }),
            }
        }
    }
    Ok(Models { objects, layers, warnings, tessellated })
}

/// `mesh` (placed by `model`) tessellated for `view` and displaced as `d` says, and how many
/// triangles that made (0, and the mesh as it was, when the view cannot see it); refused (at
/// the object's pointer) before a tessellation pass allocates more than `room` triangles.
/// `pointers`: the object's and the displacement map's.
#[allow(clippy::too_many_arguments)]
fn displaced(
    mesh: &Arc<Mesh>,
    model: Mat4,
    d: &scene::Displacement,
    view: &View,
    maps: &mut MapTable<'_>,
    room: u64,
    [pointer, map_pointer]: [&str; 2],
    cancel: &Cancel,
) -> Result<(Arc<Mesh>, u64)> {
    let t = scene::TextureRef {
        map: d.map.clone(),
        filter: scene::Filter::Trilinear,
        anisotropy: 16,
        wrap: scene::Wrap::Repeat,
        data: true,
    };
    let binding = maps.bind(&t).map_err(|e| with_pointer(e, map_pointer))?;
    let texture = maps.maps.get(binding.map as usize);
    // How far the displacement can move a vertex: the frustum test's margin.
    let highest = texture
        .and_then(|t| t.levels.first())
        .map_or(0.0, |l| l.texels.iter().map(|t| t[0].abs()).filter(|h| h.is_finite()).fold(0.0, f32::max));
    let object_view = tessellate::ObjectView::new(
        (view.view_proj * model.as_dmat4()).as_mat4(),
        model.inverse().transform_point3(view.eye).extend(1.0),
        Vec2::new(view.width as f32, view.height as f32),
        d.scale.abs() * highest,
    );
    let refine = match d.level {
        Some(level) => tessellate::Refine::Levels(level.min(8)),
        None => tessellate::Refine::MaxEdgePx(d.max_edge_px),
    };
    let Some(fine) = tessellate::tessellate(mesh, &object_view, refine, room, cancel)
        .map_err(|e| with_pointer(e, pointer))?
    else {
        return Ok((mesh.clone(), 0));
    };
    let made = fine.mesh.triangle_count() as u64;
    let Some(texture) = texture else { return Ok((Arc::new(fine.mesh), made)) };
    // The map is read at the level of detail of the final edges around each vertex.
    let height = |uv: Vec2, footprint: f32| {
        let (dx, dy) = (Vec2::new(footprint, 0.0), Vec2::new(0.0, footprint));
        texture.sample(&binding.sampler, uv, dx, dy)[0]
    };
    Ok((Arc::new(fine.displace(height, d.scale)), made))
}

/// `mesh`, with MikkTSpace tangents if `material` has a tangent-space normal map and the mesh
/// has no tangents (each shared mesh once, through `cache`).
fn with_needed_tangents(
    mesh: Arc<Mesh>,
    material: &SurfaceMaterial,
    cache: &mut BTreeMap<*const Mesh, Arc<Mesh>>,
) -> Arc<Mesh> {
    let Some(b) = material.maps.bump.filter(|b| b.kind == BumpKind::Normal && mesh.tangents.is_empty())
    else {
        return mesh;
    };
    cache
        .entry(Arc::as_ptr(&mesh))
        .or_insert_with(|| tangents::with_tangents(&mesh, b.map.uv_set).map_or(mesh.clone(), Arc::new))
        .clone()
}

/// A mesh placed by `model` with `material`, culled by `cull` in object space.
fn drawable(
    mesh: Arc<Mesh>,
    model: Mat4,
    material: SurfaceMaterial,
    (cull, convex, closed): (Cull, bool, bool),
    pointer: String,
) -> Drawable {
    let linear = Mat3::from_mat4(model);
    let normal_matrix = linear.inverse().transpose();
    let normal_matrix = if normal_matrix.is_finite() { normal_matrix } else { Mat3::IDENTITY };
    // Only the sign counts (a model scaled down a thousandfold has a tiny determinant).
    let mirrored = linear.determinant() < 0.0;
    let cull = if mirrored { cull.mirrored() } else { cull };
    Drawable {
        program: Program::of(&material, &mesh),
        mesh,
        model,
        normal_matrix,
        material,
        cull,
        mirrored,
        pointer,
        convex,
        closed,
    }
}
