//! # Passes: what a scene needs, and nothing more
//!
//! [`prepare`] turns a validated scene and its assets into a [`Prepared`] render: meshes built
//! or imported (each glTF decoded once), materials and lights resolved, and the frame planned
//! as a [`PassGraph`]. That is the untimed setup of a benchmark. [`render`] then runs the graph,
//! stage by stage ([`graph`]):
//!
//! - one [`layer`] pass per layer, rendering the camera's [`View`] of the layer's objects
//!   (vertex stage, raster, shade, resolve), the layers in parallel;
//! - the [`composite`] of the layers over the background.
//!
//! A pass that writes a map (a shadow map, a face of a cube map: [`view::Writes::DepthMap`])
//! runs in an earlier stage than the passes that sample it; what it writes lives for the frame
//! ([`crate::shade::Maps`]) and its memory is kept for the next ([`targets`]). Each pass is
//! timed on its own.

pub mod composite;
pub mod convert;
pub mod frame;
pub mod graph;
pub mod layer;
pub mod prepare;
pub mod targets;
pub mod view;

pub use frame::{Frame, FrameStats, LayerImage, PassTiming, ShadowImage};
pub use graph::{Compose, Pass, PassGraph, PassKind, Target, TargetId, TargetKind};
pub use prepare::{Drawable, LayerPlan, Prepared, prepare, prepare_with};
pub use view::{FaceCulling, View, Writes};

use std::time::Instant;

use rayon::prelude::*;

use crate::cancel::Cancel;
use crate::composite::Operator;
use crate::error::{Error, Result};
use crate::image::RgbaImage;
use crate::raster::RasterStats;
use crate::shade::Maps;
use crate::texture::Texture;
use layer::{LayerTarget, ViewImage};

/// What a render keeps besides the final image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Outputs {
    /// Every layer's colour and depth (else `Frame::layers` is empty and the final composite
    /// reuses the layers' memory).
    pub layers: bool,
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs { layers: true }
    }
}

/// Renders one frame of a prepared scene, keeping every output.
pub fn render(p: &Prepared, cancel: &Cancel) -> Result<Frame> {
    render_with(p, cancel, Outputs::default())
}

/// Renders one frame of a prepared scene, keeping what `outputs` asks for.
///
/// Runs [`Prepared::graph`] stage by stage: the view passes of a stage in parallel (each
/// deterministic, so the frame is too), then its composite, each pass timed on its own.
pub fn render_with(p: &Prepared, cancel: &Cancel, outputs: Outputs) -> Result<Frame> {
    cancel.check()?;
    let graph = &p.graph;
    let mut stats = FrameStats {
        width: p.width,
        height: p.height,
        threads: rayon::current_num_threads() as u32,
        tessellated_triangles: p.tessellated_triangles,
        ..Default::default()
    };
    let mut passes = Vec::with_capacity(graph.passes().len());
    let mut layers: Vec<Option<LayerImage>> = (0..graph.targets().len()).map(|_| None).collect();
    let mut frame_maps: Vec<Option<Texture>> = (0..graph.map_slots()).map(|_| None).collect();
    let mut frame_shadows: Vec<Option<layer::ShadowDepth>> =
        (0..graph.shadow_slots()).map(|_| None).collect();
    // A lone layer that is not an output goes over the background as it is written, and the
    // composite takes it as it is.
    let fused = match graph.composite() {
        // (Not over an environment: its background is a lookup per pixel, in the composite.)
        Some((c, Compose::Stack)) if !outputs.layers && c.reads.len() == 1 && p.environment.is_none() => {
            Some(c.reads[0])
        }
        _ => None,
    };
    let mut image = None;
    for stage in graph.stages() {
        let views: Vec<usize> =
            stage.iter().copied().filter(|&k| matches!(graph.passes()[k].kind, PassKind::View(_))).collect();
        let maps = Maps::new(&p.maps, &frame_maps);
        let shadows = p.light_shadows(&frame_shadows);
        let rendered: Vec<Result<(ViewImage, RasterStats, PassTiming)>> = views
            .par_iter()
            .map(|&k| {
                let pass = &graph.passes()[k];
                let PassKind::View(view) = &pass.kind else { unreachable!("filtered to views") };
                let t = Instant::now();
                let over = (fused == Some(pass.writes)).then_some(p.background);
                let target = LayerTarget { over, depth: outputs.layers };
                let (image, rs) = layer::render_view(p, view, (maps, &shadows), target, cancel)?;
                Ok((image, rs, PassTiming::since(pass.name.clone(), t)))
            })
            .collect();
        for (&k, r) in views.iter().zip(rendered) {
            let (out, rs, timing) = r?;
            passes.push(timing);
            stats.triangles_in += rs.triangles_in;
            stats.triangles_rasterized += rs.triangles_rasterized;
            stats.triangles_clipped += rs.triangles_clipped;
            let pass = &graph.passes()[k];
            match (out, graph.target(pass.writes).kind) {
                (ViewImage::Layer(color, depth), TargetKind::Layer) => {
                    let name = graph.target(pass.writes).name.clone();
                    layers[pass.writes.0 as usize] = Some(LayerImage { name, color, depth });
                }
                (ViewImage::Map(texture), TargetKind::Map { slot }) => {
                    frame_maps[slot as usize] = Some(*texture)
                }
                (ViewImage::Shadow(depth), TargetKind::Shadow { slot }) => {
                    frame_shadows[slot as usize] = Some(depth)
                }
                _ => return Err(Error::Internal(format!("pass `{}` wrote the wrong kind", pass.name))),
            }
        }
        cancel.check()?;
        for &k in stage {
            let pass = &graph.passes()[k];
            let PassKind::Composite(compose) = &pass.kind else { continue };
            stats.mip_levels_built = p.maps.iter().map(|m| m.levels_built() as u64).sum();
            let t = Instant::now();
            let read: Vec<LayerImage> =
                pass.reads.iter().filter_map(|t| layers[t.0 as usize].take()).collect();
            let (composited, kept) = composite_pass(p, compose, read, outputs, fused.is_some());
            passes.push(PassTiming::since(pass.name.clone(), t));
            if pass.writes == graph.output() {
                image = Some((composited, kept));
            }
        }
    }
    // The frame's maps are not outputs: the next frame renders into their memory.
    for m in frame_maps.into_iter().flatten() {
        m.levels.into_iter().for_each(|l| p.targets.give_color(l.texels));
    }
    let (image, layers) = image.ok_or_else(|| Error::Internal("no pass wrote the frame's image".into()))?;
    let mut shadow_maps = Vec::new();
    for t in graph.targets() {
        let TargetKind::Shadow { slot } = t.kind else { continue };
        let Some(map) = frame_shadows[slot as usize].take() else { continue };
        if outputs.layers {
            let name = t.name.strip_prefix("shadow:").unwrap_or(&t.name).to_string();
            shadow_maps.push(ShadowImage { name, depth: map.image });
        } else {
            p.targets.give_depth(map.image.depth);
        }
    }
    Ok(Frame { image, layers, shadow_maps, passes, stats })
}

/// The composite pass: `layers` (in the order the pass reads them) combined as `compose` says,
/// over the background; gives the image and the layers to keep as outputs (the others handed
/// back to [`Prepared::targets`], or composited in place).
fn composite_pass(
    p: &Prepared,
    compose: &Compose,
    mut layers: Vec<LayerImage>,
    outputs: Outputs,
    fused: bool,
) -> (RgbaImage, Vec<LayerImage>) {
    let background = Background::of(p);
    let over_bg = |c: [f32; 4], k: usize| -> [f32; 4] {
        if c[3] >= 1.0 {
            // Opaque: nothing behind it shows (and no lookup is made).
            return Operator::Over.pixel(c, p.background);
        }
        Operator::Over.pixel(c, background.at(k))
    };
    if let Compose::Expression(plan) = compose {
        let colours: Vec<&RgbaImage> = layers.iter().map(|l| &l.color).collect();
        let w = p.width as usize;
        // Every pixel is written: a kept buffer needs no clearing.
        let mut pixels = p.targets.color(w * p.height as usize);
        pixels.par_chunks_mut(w.max(1)).enumerate().for_each(|(y, row)| {
            for (x, c) in row.iter_mut().enumerate() {
                let k = y * w + x;
                *c = over_bg(plan.pixel(&colours, x as u32, y as u32, k), k);
            }
        });
        let image = RgbaImage { width: p.width, height: p.height, pixels };
        if !outputs.layers {
            // Not an output: the next frame renders its layers into them.
            layers.drain(..).for_each(|l| p.targets.give_layer(l));
        }
        return (image, layers);
    }
    // Layers stack in the order listed: the first at the bottom, each next one over it;
    // the stack goes over the background.
    let stack = |k: usize, bottom: [f32; 4], rest: &[LayerImage]| {
        let c = over_bg(bottom, k);
        rest.iter().fold(c, |below, l| Operator::Over.pixel(l.color.pixels[k], below))
    };
    if fused && let Some(l) = layers.pop() {
        return (l.color, layers);
    }
    if layers.is_empty() {
        let n = p.width as usize * p.height as usize;
        let mut pixels = vec![p.background; n];
        if p.environment.is_some() {
            pixels.par_iter_mut().enumerate().with_min_len(4096).for_each(|(k, c)| *c = background.at(k));
        }
        return (RgbaImage { width: p.width, height: p.height, pixels }, layers);
    }
    if outputs.layers {
        let n = (p.width * p.height) as usize;
        let mut pixels = p.targets.color(n);
        pixels
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(k, c)| *c = stack(k, layers[0].color.pixels[k], &layers[1..]));
        return (RgbaImage { width: p.width, height: p.height, pixels }, layers);
    }
    // Composite in place, into the bottom layer's memory.
    let mut bottom = layers.remove(0).color;
    bottom.pixels.par_iter_mut().enumerate().with_min_len(4096).for_each(|(k, c)| *c = stack(k, *c, &layers));
    layers.into_iter().for_each(|l| p.targets.give_layer(l));
    (bottom, Vec::new())
}

/// What is behind every layer: the scene's background colour, or its environment looked up
/// along the camera's ray through each pixel's centre (opaque).
struct Background<'a> {
    p: &'a Prepared,
    /// The ray of NDC point (x, y), from its near plane's point to its far plane's: affine in
    /// x and y (each plane's points are, for a perspective or orthographic camera), so
    /// `origin + x·along_x + y·along_y`.
    origin: glam::DVec3,
    along_x: glam::DVec3,
    along_y: glam::DVec3,
}

impl<'a> Background<'a> {
    fn of(p: &'a Prepared) -> Self {
        let inverse = p.camera.view_proj.inverse();
        let ray = |x: f64, y: f64| {
            let near = inverse.project_point3(glam::DVec3::new(x, y, -1.0));
            inverse.project_point3(glam::DVec3::new(x, y, 1.0)) - near
        };
        let origin = ray(0.0, 0.0);
        Background { p, origin, along_x: ray(1.0, 0.0) - origin, along_y: ray(0.0, 1.0) - origin }
    }

    /// The background of pixel `k` (row-major).
    fn at(&self, k: usize) -> [f32; 4] {
        let Some(env) = &self.p.environment else { return self.p.background };
        let (w, h) = (self.p.width.max(1) as usize, self.p.height.max(1) as usize);
        let (x, y) = ((k % w) as f64 + 0.5, (k / w) as f64 + 0.5);
        let (nx, ny) = (2.0 * x / w as f64 - 1.0, 1.0 - 2.0 * y / h as f64);
        let rgb = env.radiance((self.origin + self.along_x * nx + self.along_y * ny).as_vec3());
        [rgb.x, rgb.y, rgb.z, 1.0]
    }
}
