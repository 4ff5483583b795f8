//! The view pass: one [`View`]'s objects to premultiplied colour and depth (a layer), or to
//! depth alone (a map that later passes sample).
//!
//! Vertex stage (object → clip space → fixed-point window space, in parallel per mesh), then
//! [`crate::raster::rasterize`] with a per-tile closure that shades the tile's samples
//! ([`crate::shade`]) and resolves them to pixels ([`crate::output::resolve`]) while the tile is
//! hot in cache. Only the resolved pixels are ever stored at frame size.

use glam::Vec4;

use super::prepare::Prepared;
use super::view::{FaceCulling, View, Writes};
use crate::cancel::Cancel;
use crate::error::Result;
use crate::image::{DepthImage, RgbaImage};
use crate::output::resolve::{self, Dest, box_filter};
use crate::raster::{self, Draw, RasterStats, Viewport, vertex};
use crate::shade::shadow::LightShadow;
use crate::shade::{Maps, ShadeContext, Surface, TileOut};
use crate::texture::{Level, Texture};

/// Tile side in samples, before rounding to whole pixels.
const TILE_SAMPLES: u32 = 64;

/// How a view pass that writes a layer stores it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerTarget {
    /// Composite the layer over this premultiplied colour as it is written (a one-layer frame
    /// whose layer is not an output), instead of storing the bare layer.
    pub over: Option<[f32; 4]>,
    /// Store depth (else the depth image is empty).
    pub depth: bool,
}

/// What a view pass wrote.
#[derive(Debug)]
pub enum ViewImage {
    /// Colour and depth ([`Writes::ColorDepth`]).
    Layer(RgbaImage, DepthImage),
    /// Depth as a one-level map ([`Writes::DepthMap`]).
    Map(Box<Texture>),
    /// Depth alone, a float a texel ([`Writes::ShadowDepth`]).
    Shadow(ShadowDepth),
}

/// A shadow pass's depth map, and which of its tiles anything was drawn into.
#[derive(Debug)]
pub struct ShadowDepth {
    /// The depths (1 where nothing was drawn).
    pub image: DepthImage,
    /// Per tile of [`SHADOW_TILE`]² texels, row by row, 1 where a triangle reached it; a tile
    /// of 0 holds nothing but 1s ([`crate::shade::shadow::ShadowFace`] reads none of it).
    pub drawn: Vec<u32>,
}

/// The tile side of a shadow pass, in texels ([`ShadowDepth::drawn`]).
pub const SHADOW_TILE: u32 = TILE_SAMPLES;

/// Renders `view`'s objects, sampling `maps`, each light shadowed by its maps in `shadows`
/// (indexed by light; empty when no light casts shadows).
pub fn render_view(
    p: &Prepared,
    view: &View,
    (maps, shadows): (Maps<'_>, &[Option<LightShadow<'_>>]),
    target: LayerTarget,
    cancel: &Cancel,
) -> Result<(ViewImage, RasterStats)> {
    let s = view.samples_per_axis;
    let grid = Viewport { width: view.width * s, height: view.height * s };
    let objects: Vec<_> = view.objects.iter().map(|&o| &p.objects[o]).collect();
    let (clips, screens): (Vec<Vec<Vec4>>, Vec<_>) = objects
        .iter()
        .map(|o| {
            let mvp = (view.view_proj * o.model.as_dmat4()).as_mat4();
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
            cull: match &view.culling {
                FaceCulling::AsDrawn => o.cull,
                FaceCulling::All(c) if o.mirrored => c.mirrored(),
                FaceCulling::All(c) => *c,
                FaceCulling::Each(c) => c.get(k).copied().unwrap_or(o.cull),
            },
            first_id,
        });
        surfaces.push(Surface {
            mesh: &o.mesh,
            clip: &clips[k],
            model: o.model,
            normal_matrix: o.normal_matrix,
            material: o.material,
            program: o.program,
            mirrored: o.mirrored,
            first_id,
        });
        first_id += o.mesh.triangle_count() as u32;
    }
    let ctx = ShadeContext {
        surfaces: &surfaces,
        lights: &p.lights,
        ambient: p.ambient,
        eye: view.eye,
        mode: view.mode,
        grid,
        maps,
        shadows,
    };
    let tile = (TILE_SAMPLES / s).max(1) * s;
    let (w, h) = (view.width as usize, view.height as usize);
    let shaded = view.writes == Writes::ColorDepth;
    let keep_depth = target.depth || !shaded;
    // The last frame's buffers where it handed them back: every element is written below.
    let mut color = if shaded { p.targets.color(w * h) } else { Vec::new() };
    let mut depth = if keep_depth { p.targets.depth(w * h) } else { Vec::new() };
    // Each band of tiles owns its rows of the layer's colour and depth.
    let band_px = (tile / s) as usize * w;
    let band_count = (w * h).div_ceil(band_px);
    let depth_bands: Vec<&mut [f32]> = if keep_depth {
        depth.chunks_mut(band_px).collect()
    } else {
        (0..band_count).map(|_| <&mut [f32]>::default()).collect()
    };
    let color_bands: Vec<&mut [[f32; 4]]> = if shaded {
        color.chunks_mut(band_px).collect()
    } else {
        (0..band_count).map(|_| <&mut [[f32; 4]]>::default()).collect()
    };
    let mut scratch = p.targets.bands(band_count);
    // A shadow pass's drawn tiles, a band's row of them to each band.
    let shadow = view.writes == Writes::ShadowDepth;
    let tiles_x = grid.width.div_ceil(tile) as usize;
    let mut drawn = vec![0u32; if shadow { tiles_x * band_count } else { 0 }];
    let drawn_bands: Vec<&mut [u32]> = if shadow {
        drawn.chunks_mut(tiles_x).collect()
    } else {
        (0..band_count).map(|_| <&mut [u32]>::default()).collect()
    };
    let bands: Vec<_> = color_bands
        .into_iter()
        .zip(depth_bands)
        .zip(drawn_bands)
        .zip(scratch.iter_mut())
        .map(|(((c, d), t), b)| (&mut b.tile, (c, d, t, &mut b.shade, &mut b.samples)))
        .collect();
    let stats = raster::rasterize(
        &draws,
        grid,
        tile,
        shaded,
        cancel,
        bands,
        |vis, (band_c, band_d, band_t, scratch, samples)| {
            let x0 = (vis.rect.x0 / s) as usize;
            if !shaded {
                if vis.empty {
                    resolve::depth_clear(vis.rect.w, vis.rect.h, s, band_d, w, x0);
                } else {
                    resolve::depth(vis.depth, vis.rect.w, vis.rect.h, s, band_d, w, x0);
                }
                if let Some(t) = band_t.get_mut((vis.rect.x0 / tile) as usize) {
                    *t = u32::from(!vis.empty);
                }
                return;
            }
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
        },
    );
    p.targets.give_bands(scratch);
    let stats = stats?;
    let (width, height) = (view.width, view.height);
    if view.writes == Writes::ShadowDepth {
        return Ok((
            ViewImage::Shadow(ShadowDepth { image: DepthImage { width, height, depth }, drawn }),
            stats,
        ));
    }
    if !shaded {
        // Every channel the depth, alpha 1, in a kept colour buffer (every texel written).
        let mut texels = p.targets.color(w * h);
        texels.iter_mut().zip(&depth).for_each(|(t, &d)| *t = [d, d, d, 1.0]);
        p.targets.give_depth(depth);
        return Ok((ViewImage::Map(Box::new(Texture::from_level(Level { width, height, texels }))), stats));
    }
    let color = RgbaImage { width, height, pixels: color };
    let depth = DepthImage { width, height, depth };
    Ok((ViewImage::Layer(color, depth), stats))
}
