//! # Passes: what a scene needs, and nothing more
//!
//! [`prepare`] turns a validated scene and its assets into a [`Prepared`] render: meshes built
//! or imported (each glTF decoded once), materials and lights resolved, layers planned. That is
//! the untimed setup of a benchmark. [`render`] then runs the passes a frame needs:
//!
//! - one [`layer`] pass per layer (vertex stage, raster, shade, resolve), in layer order;
//! - the composite of the layers over the background.
//!
//! Passes that later work adds (shadow maps, dynamic cube maps) are further entries of the
//! same plan, run before the passes that read them; each reports its own timing.

pub mod composite;
pub mod convert;
pub mod frame;
pub mod layer;
pub mod prepare;
pub mod targets;

pub use frame::{Frame, FrameStats, LayerImage, PassTiming};
pub use prepare::{Drawable, LayerPlan, Prepared, prepare, prepare_with};

use std::time::Instant;

use rayon::prelude::*;

use crate::cancel::Cancel;
use crate::composite::Operator;
use crate::error::Result;
use crate::image::RgbaImage;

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
pub fn render_with(p: &Prepared, cancel: &Cancel, outputs: Outputs) -> Result<Frame> {
    cancel.check()?;
    let mut passes = Vec::new();
    let mut layers = Vec::with_capacity(p.layers.len());
    let mut stats = FrameStats {
        width: p.width,
        height: p.height,
        threads: rayon::current_num_threads() as u32,
        ..Default::default()
    };
    // A lone layer that is not an output goes over the background as it is written.
    let fused = !outputs.layers && p.layers.len() == 1 && p.composite.is_none();
    let target = layer::LayerTarget { over: fused.then_some(p.background), depth: outputs.layers };
    // Layers do not depend on each other: they render in parallel (each deterministic, so the
    // frame is too), each pass timed on its own.
    let rendered: Vec<_> = p
        .layers
        .par_iter()
        .map(|plan| {
            let t = Instant::now();
            let r = layer::render_layer(p, plan, target, cancel);
            r.map(|(image, rs)| (image, rs, PassTiming::since(plan.name.clone(), t)))
        })
        .collect();
    for r in rendered {
        let (image, rs, timing) = r?;
        passes.push(timing);
        stats.triangles_in += rs.triangles_in;
        stats.triangles_rasterized += rs.triangles_rasterized;
        stats.triangles_clipped += rs.triangles_clipped;
        layers.push(image);
    }
    cancel.check()?;
    stats.mip_levels_built = p.maps.iter().map(|m| m.levels_built() as u64).sum();
    let t = Instant::now();
    if let Some(plan) = &p.composite {
        let colours: Vec<&RgbaImage> = layers.iter().map(|l| &l.color).collect();
        let w = p.width as usize;
        // Every pixel is written: a kept buffer needs no clearing.
        let mut pixels = p.targets.color(w * p.height as usize);
        pixels.par_chunks_mut(w.max(1)).enumerate().for_each(|(y, row)| {
            for (x, c) in row.iter_mut().enumerate() {
                let k = y * w + x;
                *c = Operator::Over.pixel(plan.pixel(&colours, x as u32, y as u32, k), p.background);
            }
        });
        passes.push(PassTiming::since("composite".into(), t));
        let image = RgbaImage { width: p.width, height: p.height, pixels };
        if !outputs.layers {
            // Not an output: the next frame renders its layers into them.
            layers.drain(..).for_each(|l| p.targets.give_layer(l));
        }
        return Ok(Frame { image, layers, passes, stats });
    }
    // Layers stack in the order listed: the first at the bottom, each next one over it;
    // the stack goes over the background.
    let stack = |k: usize, bottom: [f32; 4], rest: &[LayerImage]| {
        let c = Operator::Over.pixel(bottom, p.background);
        rest.iter().fold(c, |below, l| Operator::Over.pixel(l.color.pixels[k], below))
    };
    let image = if fused {
        layers.pop().expect("one layer").color
    } else if outputs.layers {
        let n = (p.width * p.height) as usize;
        let mut pixels = p.targets.color(n);
        pixels
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(k, c)| *c = stack(k, layers[0].color.pixels[k], &layers[1..]));
        RgbaImage { width: p.width, height: p.height, pixels }
    } else {
        // Composite in place, into the bottom layer's memory.
        let mut rest = std::mem::take(&mut layers);
        let mut bottom = rest.remove(0).color;
        bottom
            .pixels
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(k, c)| *c = stack(k, *c, &rest));
        rest.into_iter().for_each(|l| p.targets.give_layer(l));
        bottom
    };
    passes.push(PassTiming::since("composite".into(), t));
    Ok(Frame { image, layers, passes, stats })
}
