//! The layer pass: one layer's objects to premultiplied colour and depth.
//!
//! Vertex stage (object → clip space → fixed-point window space, in parallel per mesh), then
//! [`crate::raster::rasterize`] with a per-tile closure that shades the tile's samples
//! ([`crate::shade`]) and resolves them to pixels ([`crate::output::resolve`]) while the tile is
//! hot in cache. Only the resolved pixels are ever stored at frame size.

use glam::Vec4;

use super::frame::LayerImage;
use super::prepare::{LayerPlan, Prepared};
use crate::cancel::Cancel;
use crate::error::Result;
use crate::image::{DepthImage, RgbaImage};
use crate::output::resolve::{self, Dest, box_filter};
use crate::raster::{self, Draw, RasterStats, Viewport, vertex};
use crate::shade::{ShadeContext, Surface, TileOut};

/// Tile side in samples, before rounding to whole pixels.
const TILE_SAMPLES: u32 = 64;

/// How a layer pass stores its result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerTarget {
    /// Composite the layer over this premultiplied colour as it is written (a one-layer frame
    /// whose layer is not an output), instead of storing the bare layer.
    pub over: Option<[f32; 4]>,
    /// Store depth (else the depth image is empty).
    pub depth: bool,
}

/// Renders `plan`'s objects.
pub fn render_layer(
    p: &Prepared,
    plan: &LayerPlan,
    target: LayerTarget,
    cancel: &Cancel,
) -> Result<(LayerImage, RasterStats)> {
    let s = p.samples_per_axis;
    let grid = Viewport { width: p.width * s, height: p.height * s };
    let objects: Vec<_> = plan.objects.iter().map(|&o| &p.objects[o]).collect();
    let (clips, screens): (Vec<Vec<Vec4>>, Vec<_>) = objects
        .iter()
        .map(|o| {
            let mvp = (p.view_proj * o.model.as_dmat4()).as_mat4();
            vertex::transform_and_project(&o.mesh.positions, mvp, grid)
        })
        .unzip();
    let mut draws = Vec::with_capacity(objects.len());
    let mut surfaces = Vec::with_capacity(objects.len());
    let mut first_id = 0u32;
    for (k, o) in objects.iter().enumerate() {
        draws.push(Draw {
            clip: &clips[k],
            screen: &screens[k],
            indices: &o.mesh.indices,
            cull: o.cull,
            first_id,
        });
        surfaces.push(Surface {
            mesh: &o.mesh,
            clip: &clips[k],
            model: o.model,
            normal_matrix: o.normal_matrix,
            material: o.material,
            mirrored: o.mirrored,
            first_id,
        });
        first_id += o.mesh.triangle_count() as u32;
    }
    let ctx = ShadeContext {
        surfaces: &surfaces,
        lights: &p.lights,
        ambient: p.ambient,
        eye: p.eye,
        mode: p.mode,
        grid,
        maps: &p.maps,
    };
    let tile = (TILE_SAMPLES / s).max(1) * s;
    let (w, h) = (p.width as usize, p.height as usize);
    // The last frame's buffers where it handed them back: every element is written below.
    let mut color = p.targets.color(w * h);
    let mut depth = if target.depth { p.targets.depth(w * h) } else { Vec::new() };
    // Each band of tiles owns its rows of the layer's colour and depth.
    let band_px = (tile / s) as usize * w;
    let band_count = color.len().div_ceil(band_px);
    let depth_bands: Vec<&mut [f32]> = if target.depth {
        depth.chunks_mut(band_px).collect()
    } else {
        (0..band_count).map(|_| <&mut [f32]>::default()).collect()
    };
    let mut scratch = p.targets.bands(band_count);
    let bands: Vec<_> = color
        .chunks_mut(band_px)
        .zip(depth_bands)
        .zip(scratch.iter_mut())
        .map(|((c, d), b)| (&mut b.tile, (c, d, &mut b.shade, &mut b.samples)))
        .collect();
    let stats =
        raster::rasterize(&draws, grid, tile, cancel, bands, |vis, (band_c, band_d, scratch, samples)| {
            let x0 = (vis.rect.x0 / s) as usize;
            if s == 1 {
                // One sample per pixel: shaded (and composited) where the pixels go, no tile
                // buffer and no copy.
                let out = TileOut { buf: &mut band_c[x0..], stride: w, over: target.over };
                ctx.shade_tile(vis, scratch, out);
                let depth = if target.depth { Some(&mut **band_d) } else { None };
                let dst = Dest { color: band_c, depth, stride: w, x0, over: None };
                resolve::in_place(vis.depth, vis.rect.w, vis.rect.h, dst);
                return;
            }
            samples.resize((vis.rect.w * vis.rect.h) as usize, [0.0; 4]);
            let out = TileOut { buf: &mut samples[..], stride: vis.rect.w as usize, over: None };
            ctx.shade_tile(vis, scratch, out);
            let depth = if target.depth { Some(&mut **band_d) } else { None };
            let dst = Dest { color: band_c, depth, stride: w, x0, over: target.over };
            box_filter(samples, vis.depth, vis.rect.w, vis.rect.h, s, dst);
        });
    p.targets.give_bands(scratch);
    let stats = stats?;
    let color = RgbaImage { width: p.width, height: p.height, pixels: color };
    let depth = DepthImage { width: p.width, height: p.height, depth };
    Ok((LayerImage { name: plan.name.clone(), color, depth }, stats))
}
