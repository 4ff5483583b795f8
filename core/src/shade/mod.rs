//! # Shading: a visibility buffer in, premultiplied linear colour per sample out
//!
//! For every covered sample of a tile, the triangle id of the visibility buffer names a
//! surface (an object's mesh and material) and a triangle; [`interp`] gives the barycentric
//! weights of the sample on the original triangle (perspective-correct, affine or flat), the
//! vertex attributes are interpolated with them, and [`light`] lights the result. Colour is
//! linear RGB, premultiplied by alpha; an uncovered sample is transparent black.
//!
//! Consecutive samples usually hit the same triangle, so the per-triangle setup is done once per
//! tile and triangle. What a sample computes is its surface's [`Program`], chosen once in
//! prepare; each program's kernel is a file of [`program`].

pub mod bump;
pub mod environment;
pub mod interp;
pub mod light;
pub mod maps;
pub mod program;
pub mod project;
pub mod shadow;
#[cfg(target_arch = "x86_64")]
pub(crate) mod simd;

pub use bump::{BumpKind, BumpMap};
pub use maps::Maps;
pub use program::Program;

use std::ops::Range;

use glam::{Affine2, Mat3, Mat4, Vec3, Vec4};

use crate::composite::over_row;
use crate::geometry::Mesh;
use crate::raster::{EMPTY, TileRect, Viewport, VisTile};
use crate::texture::{ChainCache, Lookups, Sampler};
use bump::{HeightFrame, TriFrame};
use interp::{Mode, Plane2, PlaneRow, TriSetup};
use light::Light;
use program::textured::Batch;
use shadow::ShadowTri;

/// A material, resolved for shading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceMaterial {
    /// Linear base colour (already multiplied by any glTF base colour factor).
    pub color: Vec3,
    /// Opacity.
    pub alpha: f32,
    /// Specular strength.
    pub specular: f32,
    /// Blinn-Phong exponent.
    pub shininess: f32,
    /// Unlit: the base colour (times vertex colour) is the output.
    pub unlit: bool,
    /// Linear emitted colour, added to the lit colour (not to an unlit one).
    pub emissive: Vec3,
    /// What the final alpha means.
    pub alpha_mode: AlphaMode,
    /// The maps it reads, each through its own sampler.
    pub maps: MaterialMaps,
}

/// The maps of a material, one slot per use (bump, displacement and reflection maps are
/// further slots).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MaterialMaps {
    /// A colour map multiplying the base colour (RGB and alpha), through the mesh's UVs.
    pub color: Option<TextureBinding>,
    /// A colour map multiplying [`SurfaceMaterial::emissive`].
    pub emission: Option<TextureBinding>,
    /// A bump map perturbing the shading normal of a lit surface.
    pub bump: Option<BumpMap>,
}

/// How a surface's alpha (material × texture × vertex colour) becomes coverage (glTF's
/// `alphaMode`). The renderer keeps the nearest surface per sample, so a transparent sample
/// shows what lies behind the *layer* (the background, or the layers under it), not other
/// surfaces of the same layer: put see-through objects in a layer of their own.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum AlphaMode {
    /// Alpha is ignored: the surface is opaque.
    Opaque,
    /// Alpha at or above the cutoff is opaque, below it fully transparent.
    Mask(f32),
    /// Alpha is coverage, premultiplied into the colour (scene materials).
    #[default]
    Blend,
}

/// A map bound to a material: which of the pass's maps, read how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TextureBinding {
    /// Index into [`ShadeContext::maps`] (the scene's maps, then the frame's).
    pub map: u32,
    /// Filter, wrap and anisotropy.
    pub sampler: Sampler,
    /// The mesh's texture coordinate set it reads ([`Mesh::uv_set`]).
    pub uv_set: u8,
    /// An affine map of the texture coordinates before the lookup (glTF's
    /// `KHR_texture_transform`). Affine maps commute with interpolation, so it is applied to
    /// the vertices' coordinates (and to the footprint's derivatives, its linear part).
    pub uv_transform: Option<Affine2>,
}

/// One drawn mesh, as shading sees it.
#[derive(Debug, Clone, Copy)]
pub struct Surface<'a> {
    /// The mesh in object space.
    pub mesh: &'a Mesh,
    /// Its clip-space positions.
    pub clip: &'a [Vec4],
    /// Object to world.
    pub model: Mat4,
    /// Object-to-world matrix for normals (inverse transpose).
    pub normal_matrix: Mat3,
    /// Material.
    pub material: SurfaceMaterial,
    /// What its samples compute ([`Program::of`] its material and mesh).
    pub program: Program,
    /// Whether its model matrix mirrors: its front faces are clockwise on screen.
    pub mirrored: bool,
    /// Visibility id of its first triangle.
    pub first_id: u32,
}

impl Surface<'_> {
    /// The map its program reads in batches, whose coordinates are set up per run as a plane
    /// (for the general program, its colour map, read at the plane's point sample by sample).
    #[inline]
    pub(crate) fn batched_map(&self) -> Option<TextureBinding> {
        match self.program {
            Program::Bumped => self.material.maps.bump.map(|b| b.map),
            _ => self.material.maps.color,
        }
    }

    /// The lit programs' geometry stage: the world position of the point of triangle `idx`
    /// with weights `wp`, and its shading normal (the vertex normals with weights `wv`, through
    /// `bump` in object space, turned to the side the point is seen from: `front` if the
    /// triangle faces the view).
    #[inline(always)]
    pub(crate) fn point_and_normal(
        &self,
        idx: [usize; 3],
        wp: [f32; 3],
        wv: [f32; 3],
        front: bool,
        bump: impl FnOnce(Vec3, [f32; 3]) -> Vec3,
    ) -> (Vec3, Vec3) {
        let p = self.model.transform_point3(lerp3(&self.mesh.positions, idx, wp));
        let mut n = (self.normal_matrix * bump(lerp3(&self.mesh.normals, idx, wv), wv)).normalize_or(Vec3::Y);
        // Two-sided lighting: a back face is lit as seen from its side. A mirrored mesh's
        // front faces are clockwise on screen.
        if front == self.mirrored {
            n = -n;
        }
        (p, n)
    }
}

/// Everything constant across a pass.
#[derive(Debug, Clone)]
pub struct ShadeContext<'a> {
    /// Surfaces in increasing `first_id` order.
    pub surfaces: &'a [Surface<'a>],
    /// Lights in world space.
    pub lights: &'a [Light],
    /// Ambient light.
    pub ambient: Vec3,
    /// Eye position in world space.
    pub eye: Vec3,
    /// Interpolation mode of varyings.
    pub mode: Mode,
    /// The sample grid.
    pub grid: Viewport,
    /// The maps that materials' [`TextureBinding`]s index: the scene's, then the frame's.
    pub maps: Maps<'a>,
    /// Per light (in the order of `lights`), its shadow maps, if it has any; empty when no light
    /// casts shadows.
    pub shadows: &'a [Option<shadow::LightShadow<'a>>],
}

/// Where [`ShadeContext::shade_tile`] writes a tile: sample `(i, j)` at `buf[j · stride + i]`
/// (a tile-sized buffer with `stride` = its width, or the tile's place in a frame-sized one).
#[derive(Debug)]
pub struct TileOut<'a> {
    /// The samples, from the tile's first.
    pub buf: &'a mut [[f32; 4]],
    /// Distance between rows.
    pub stride: usize,
    /// Composite every sample over this premultiplied colour as its row is finished (while
    /// the row is in cache), rather than store the bare surface.
    pub over: Option<[f32; 4]>,
}

/// Reusable per-worker memory of [`ShadeContext::shade_tile`].
#[derive(Debug, Default)]
pub struct ShadeScratch {
    slot: Vec<u32>,
    ids: Vec<u32>,
    /// Per row of the tile, whether one id covers all of it.
    uniform: Vec<bool>,
    setups: Vec<RunSetup>,
    tris: Vec<(u32, [u32; 3])>,
    clips: Vec<[Vec4; 3]>,
    /// Per run of a tile of vertex colours alone, its triangle's three colours.
    cols: Vec<[Vec4; 3]>,
    planes: Vec<Option<Plane2>>,
    /// Per run setup, its triangle's height-map stage (bumped surfaces with a height map).
    heights: Vec<Option<HeightFrame>>,
    /// Per run setup, per light, its triangle as the light's shadow map sees it (lit surfaces
    /// under directional and spot lights with shadows): `lights.len()` entries a run.
    shadow_tris: Vec<Option<ShadowTri>>,
    lookups: Lookups,
    texels: Vec<[f32; 4]>,
    /// A row's batch of lookups.
    row_batch: RowBatch,
    /// A run of a recently seen triangle per `id % RECENT` (possibly stale, from an earlier
    /// tile: checked against `ids` before use).
    recent: Vec<u32>,
}

/// A run's surface, vertex indices and setup.
type RunSetup = (u32, [u32; 3], TriSetup);

/// Where a row of a tile is in NDC: sample `i` of the row is at `x(i)`, the row at `y`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Row {
    /// The tile's first column, in samples.
    x0: u32,
    /// NDC y of the row.
    y: f64,
    /// NDC distance between samples along x and y.
    step: [f64; 2],
}

impl Row {
    /// NDC x of the row's sample `i`.
    #[inline(always)]
    fn x(&self, i: u32) -> f64 {
        (self.x0 + i) as f64 * self.step[0] + 0.5 * self.step[0] - 1.0
    }
}

/// One run of a row: samples `span` of the row, all of one triangle of `surface`.
pub(crate) struct Span<'s, 'p> {
    surface: &'s Surface<'s>,
    /// The triangle's vertex indices.
    idx: [usize; 3],
    setup: &'s TriSetup,
    /// Its colour map's texture coordinates as a plane (perspective-correct, textured).
    plane: Option<&'p Plane2>,
    /// Its triangle's height-map stage (a bumped surface with a height map).
    height: Option<&'p HeightFrame>,
    /// Per light, its triangle's shadow set-up (empty when no light casts shadows).
    shadow: &'p [Option<ShadowTri>],
    row: Row,
    span: Range<usize>,
}

/// Entries of [`ShadeScratch::recent`] (a power of two).
const RECENT: usize = 1024;

impl<'a> ShadeContext<'a> {
    /// The index of the surface holding triangle `id`.
    fn surface_of(&self, id: u32) -> usize {
        self.surfaces.partition_point(|s| s.first_id <= id).saturating_sub(1)
    }

    /// Shades every sample of `vis` into `out`: premultiplied linear RGBA, sample `(i, j)` of
    /// the tile at `out.buf[j · out.stride + i]` (transparent black where no triangle is; every
    /// sample of the tile is written, nothing else).
    ///
    /// # Panics
    /// If `out.buf` is shorter than `(h − 1) · stride + w` for the tile's `w × h` (a caller's bug).
    ///
    /// Three passes over the tile, so that the per-triangle setups (long dependent chains with
    /// a division) are independent of one another and overlap in the CPU: find the runs of
    /// samples per triangle, set every run's triangle up, then shade the samples.
    pub fn shade_tile(&self, vis: &VisTile<'_>, scratch: &mut ShadeScratch, out: TileOut<'_>) {
        let r = vis.rect;
        let (w, stride, over) = (r.w as usize, out.stride, out.over);
        let out = out.buf;
        if self.surfaces.is_empty() || vis.empty {
            for j in 0..r.h as usize {
                out[j * stride..j * stride + w].fill(over.unwrap_or([0.0; 4]));
            }
            return;
        }
        // 1. Runs: `slot[k]` is the run of sample k; `ids[run]` its triangle. A triangle's
        // samples are one run wherever they are in the tile: a sample of the triangle of the
        // sample before it continues that run, any other finds its triangle's run, if it has
        // one, in `recent` (the mesh's neighbours have nearby ids, so it seldom misses). Each
        // triangle is then set up once per tile, not once per piece of it.
        let ShadeScratch {
            slot,
            ids,
            uniform,
            setups,
            tris,
            clips,
            cols,
            planes,
            heights,
            shadow_tris,
            lookups,
            texels,
            row_batch,
            recent,
        } = scratch;
        slot.clear();
        slot.resize(vis.ids.len(), u32::MAX);
        ids.clear();
        uniform.clear();
        recent.resize(RECENT, u32::MAX);
        let recent: &mut [u32; RECENT] = (&mut recent[..]).try_into().expect("resized to RECENT");
        let mut last = EMPTY;
        let mut last_run = u32::MAX;
        let mut run_of = |id: u32, ids: &mut Vec<u32>| -> u32 {
            if id == last {
                return last_run;
            }
            last = id;
            let r = &mut recent[id as usize % RECENT];
            if ids.get(*r as usize) != Some(&id) {
                *r = ids.len() as u32;
                ids.push(id);
            }
            last_run = *r;
            *r
        };
        for (line, sl) in vis.ids.chunks_exact(w).zip(slot.chunks_exact_mut(w)) {
            // A row of one id (inside a large triangle, or empty) is one slot throughout:
            // found with a test that compiles to vectors.
            let id0 = line[0];
            let one = line.iter().fold(0, |acc, &x| acc | (x ^ id0)) == 0;
            uniform.push(one);
            if one {
                if id0 != EMPTY {
                    sl.fill(run_of(id0, ids));
                }
                continue;
            }
            for (&id, s) in line.iter().zip(sl.iter_mut()) {
                if id != EMPTY {
                    *s = run_of(id, ids);
                }
            }
        }
        // 2. One setup per run. Gathering the indices, then the vertices (and colours), then
        // setting up, each in a loop of its own, keeps the (cache-missing) loads independent of
        // the setups' long dependent chains, so many of them are in flight at once.
        setups.clear();
        tris.clear();
        let mut sk = 0usize;
        let mut s_lo = self.surfaces[0].first_id;
        let mut s_hi = self.surfaces.get(1).map_or(u32::MAX, |s| s.first_id);
        let mut indices: &[u32] = &self.surfaces[0].mesh.indices;
        tris.extend(ids.iter().map(|&id| {
            if id < s_lo || id >= s_hi {
                sk = self.surface_of(id);
                s_lo = self.surfaces[sk].first_id;
                s_hi = self.surfaces.get(sk + 1).map_or(u32::MAX, |s| s.first_id);
                indices = &self.surfaces[sk].mesh.indices;
            }
            let t = (id - s_lo) as usize;
            let ix = &indices[3 * t..3 * t + 3];
            (sk as u32, [ix[0], ix[1], ix[2]])
        }));
        // The vertices of `idx` in a per-vertex array of surface `sk`.
        let gather = |v: for<'s> fn(&'s Surface<'a>) -> &'s [Vec4], (sk, idx): (u32, [u32; 3])| {
            let v = v(&self.surfaces[sk as usize]);
            [v[idx[0] as usize], v[idx[1] as usize], v[idx[2] as usize]]
        };
        let colours_alone = self.surfaces.iter().all(|s| s.program == Program::VertexColour);
        cols.clear();
        if colours_alone {
            cols.extend(tris.iter().map(|&t| gather(|s| &s.mesh.colors, t)));
        }
        clips.clear();
        // Flat weights are constant and an unlit surface is not lit from either side: such a
        // surface's triangles need no setup at all.
        let needs_setup = |sk: u32| !(self.mode == Mode::Flat && self.surfaces[sk as usize].material.unlit);
        if (0..self.surfaces.len() as u32).any(needs_setup) {
            clips.extend(tris.iter().map(|&t| gather(|s| s.clip, t)));
            setups.extend(tris.iter().zip(clips.iter()).map(|(&(sk, idx), &c)| {
                (sk, idx, if needs_setup(sk) { TriSetup::new(c) } else { TriSetup::unused() })
            }));
        } else {
            setups.extend(tris.iter().map(|&(sk, idx)| (sk, idx, TriSetup::unused())));
        }
        // Texture coordinates of perspective-correct textured surfaces as planes (see [`Plane2`]).
        planes.clear();
        let any_textured =
            self.mode == Mode::Perspective && self.surfaces.iter().any(|s| s.batched_map().is_some());
        planes.extend(setups.iter().filter(|_| any_textured).map(|(sk, idx, setup)| {
            let s = &self.surfaces[*sk as usize];
            let colour_map = s.batched_map();
            let uvs = colour_map.map_or(&[][..], |t| s.mesh.uv_set(t.uv_set));
            let transform = colour_map.and_then(|t| t.uv_transform);
            (self.mode == Mode::Perspective && !uvs.is_empty()).then(|| {
                let uv = |i: u32| {
                    let uv = uvs.get(i as usize).copied().unwrap_or_default();
                    transform.map_or(uv, |a| a.transform_point2(uv))
                };
                Plane2::new(setup, [uv(idx[0]), uv(idx[1]), uv(idx[2])])
            })
        }));
        // The height-map stage of bumped triangles, once per triangle rather than per run.
        heights.clear();
        let height_of = |s: &Surface<'_>| {
            s.material.maps.bump.filter(|b| s.program == Program::Bumped && b.kind == BumpKind::Height)
        };
        let any_height = self.surfaces.iter().any(|s| height_of(s).is_some());
        heights.extend(setups.iter().filter(|_| any_height).map(|(sk, idx, _)| {
            let s = &self.surfaces[*sk as usize];
            let idx = idx.map(|i| i as usize);
            let normals = idx.map(|i| s.mesh.normals.get(i).copied().unwrap_or(Vec3::ZERO));
            height_of(s).and_then(|b| TriFrame::new(s, &b, idx)).and_then(|f| f.height(normals))
        }));
        // The shadow set-up of lit triangles, once per triangle per light.
        shadow_tris.clear();
        if !self.shadows.is_empty() {
            for (sk, idx, _) in setups.iter() {
                let s = &self.surfaces[*sk as usize];
                let lit = !s.material.unlit;
                let p = &s.mesh.positions;
                let tri = idx.map(|i| s.model.transform_point3(p[i as usize]));
                shadow_tris.extend(
                    self.shadows.iter().map(|l| l.as_ref().filter(|_| lit).and_then(|l| l.triangle(tri))),
                );
            }
        }
        let (sx, sy) = (2.0 / self.grid.width as f64, 2.0 / self.grid.height as f64);
        let out = TileOut { buf: out, stride, over };
        if colours_alone {
            self.vertex_colour_tile(vis.rect, [sx, sy], slot, uniform, (setups, cols), out);
            return;
        }
        self.shade_runs(
            vis.rect,
            [sx, sy],
            (slot, uniform),
            (setups, planes, heights, shadow_tris),
            (lookups, texels, row_batch),
            out,
        );
    }

    /// Pass 3 of [`ShadeContext::shade_tile`], the general one: each row's runs, each shaded by
    /// its surface's program.
    ///
    /// The batched programs' runs of a row that read the row's first batched map through the
    /// same sampler are looked up in one batch for the row ([`RowBatch`]): a run is often a
    /// handful of samples, and one batch of them all pays the filter's set-up and its vector
    /// loop's scalar tail once, not per run. Any other batched run is looked up on its own.
    #[allow(clippy::type_complexity)]
    fn shade_runs(
        &self,
        r: TileRect,
        step: [f64; 2],
        (slot, uniform): (&[u32], &[bool]),
        (setups, planes, heights, shadow_tris): (
            &[RunSetup],
            &[Option<Plane2>],
            &[Option<HeightFrame>],
            &[Option<ShadowTri>],
        ),
        (lookups, texels, batch): (&mut Lookups, &mut Vec<[f32; 4]>, &mut RowBatch),
        out: TileOut<'_>,
    ) {
        let (w, stride, over) = (r.w as usize, out.stride, out.over);
        let out = out.buf;
        // The mip chain of the map last read in a batch, kept for the tile's next batches.
        let mut chains = ChainCache::new();
        let any_batched = !planes.is_empty();
        for j in 0..r.h {
            let row = Row { x0: r.x0, y: 1.0 - (r.y0 + j) as f64 * step[1] - 0.5 * step[1], step };
            let orow = j as usize * stride;
            let line = &slot[(j * r.w) as usize..(j * r.w) as usize + w];
            let uniform = uniform[j as usize];
            batch.clear();
            // (A row of one run is a batch of its own already.)
            if any_batched && !uniform {
                self.batch_row(row, (runs(line, uniform), w), (setups, planes), batch, &mut chains);
            }
            // The next run of the row's batch.
            let mut next_batched = 0usize;
            // The row's samples from the first span that is not final to the end of the last
            // one: what `over` composites once the row is done (the final spans between are
            // opaque, which it leaves as they are).
            let (mut lo, mut hi) = (w, 0);
            for (run, span) in runs(line, uniform) {
                let (start, end) = (span.start, span.end);
                let dst = &mut out[orow + start..orow + end];
                let Some((sk, idx, setup)) = setups.get(run as usize) else {
                    dst.fill([0.0; 4]);
                    (lo, hi) = (lo.min(start), end);
                    continue;
                };
                let surface = &self.surfaces[*sk as usize];
                let plane = planes.get(run as usize).and_then(Option::as_ref);
                let height = heights.get(run as usize).and_then(Option::as_ref);
                let nl = self.shadows.len();
                let shadow = shadow_tris.get(run as usize * nl..(run as usize + 1) * nl).unwrap_or(&[]);
                let s =
                    Span { surface, idx: idx.map(|i| i as usize), setup, plane, height, shadow, row, span };
                // Whether the span is final: opaque, so that `over` would leave it as it is.
                let done = match surface.program {
                    Program::VertexColour => {
                        self.vertex_colour_span(&s, dst);
                        false
                    }
                    Program::General => {
                        self.general_span(&s, plane, dst);
                        false
                    }
                    Program::Lit => {
                        self.lit_span(&s, dst);
                        false
                    }
                    // A map read in one batch (the row's, or the run's own); where the batch
                    // does not apply, the general program (a bumped surface has no colour map
                    // for its plane).
                    batched @ (Program::UnlitTextured | Program::Textured | Program::Bumped) => {
                        // This run's texels in the row's batch, if it is in it.
                        let in_batch = batch.runs.get(next_batched).filter(|&&(s, _)| s as usize == start);
                        let row_batch = in_batch.zip(batch.map.and_then(|m| self.maps.get(m)));
                        let looked_up = match row_batch {
                            Some((&(_, at), map)) => {
                                next_batched += 1;
                                Ok((map, &batch.texels[at as usize..at as usize + s.span.len()]))
                            }
                            None => match self.batch(&s, surface.batched_map(), lookups, texels, &mut chains)
                            {
                                Batch::Texels(map) => Ok((map, &texels[..])),
                                Batch::General(plane) => Err(plane),
                            },
                        };
                        match looked_up {
                            Ok((map, texels)) => match batched {
                                Program::UnlitTextured => self.unlit_textured_span(&s, map, texels, dst),
                                Program::Bumped => {
                                    self.bumped_span(&s, texels, dst);
                                    false
                                }
                                _ => {
                                    self.textured_span(&s, texels, dst);
                                    false
                                }
                            },
                            Err(plane) => {
                                self.general_span(&s, plane, dst);
                                false
                            }
                        }
                    }
                };
                if !done {
                    (lo, hi) = (lo.min(start), end);
                }
            }
            if let Some(bg) = over
                && lo < hi
            {
                over_row(&mut out[orow + lo..orow + hi], bg);
            }
        }
    }

    /// The row batch (cleared) of a row `width` samples long whose runs are `runs`: every run
    /// of a batched program with a plane of coordinates and more than one sample that reads the
    /// map (through the sampler) of the first such run, projected one after another and looked
    /// up at once. Out of line: the runs' loop stays as small as it was without it.
    #[inline(never)]
    fn batch_row(
        &self,
        row: Row,
        (runs, width): (impl Iterator<Item = (u32, Range<usize>)>, usize),
        (setups, planes): (&[RunSetup], &[Option<Plane2>]),
        batch: &mut RowBatch,
        chains: &mut ChainCache<'a>,
    ) {
        let mut binding: Option<(u32, Sampler)> = None;
        let mut n = 0usize;
        // Room for the whole row and a group of eight past it, made once per row.
        let mut cols = batch.lookups.resize(width + 8);
        for (run, span) in runs {
            let (Some((sk, ..)), Some(Some(plane))) = (setups.get(run as usize), planes.get(run as usize))
            else {
                continue;
            };
            let surface = &self.surfaces[*sk as usize];
            let batched =
                matches!(surface.program, Program::UnlitTextured | Program::Textured | Program::Bumped);
            let Some(t) = surface.batched_map().filter(|_| batched && span.len() > 1) else { continue };
            if *binding.get_or_insert((t.map, t.sampler)) != (t.map, t.sampler) {
                continue;
            }
            let mut pr = PlaneRow::new(plane, row.x(span.start as u32), row.y, row.step);
            let at = cols.each_mut().map(|c| &mut c[n..]);
            // A run the plane's horizon crosses is left out (the general program takes it).
            if pr.lookups_into_batch(span.len(), t.sampler.needs_mips(), at) {
                batch.runs.push((span.start as u32, n as u32));
                n += span.len();
            }
        }
        // The AVX2 kernels work in eights: a batch of whole eights has no scalar tail. The
        // padding (the last run's extra lookups, or earlier ones: any values, which the filters
        // take safely) gives texels no run reads.
        batch.lookups.resize(if crate::cpu::avx2() { n.next_multiple_of(8) } else { n });
        let Some((map, sampler)) = binding.filter(|_| n > 0) else { return };
        let Some(texture) = self.maps.get(map) else {
            batch.runs.clear();
            return;
        };
        texture.sample_many_cached(&sampler, &batch.lookups, &mut batch.texels, chains);
        batch.map = Some(map);
    }
}

/// The runs of a tile's row of run slots `line` (one whole run if `uniform`): each run's slot
/// and its samples.
#[inline(always)]
fn runs(line: &[u32], uniform: bool) -> impl Iterator<Item = (u32, Range<usize>)> + '_ {
    let w = line.len();
    let mut i0 = 0usize;
    std::iter::from_fn(move || {
        if i0 >= w {
            return None;
        }
        let run = line[i0];
        let len = if uniform { w - i0 } else { line[i0..].iter().position(|&s| s != run).unwrap_or(w - i0) };
        let span = i0..i0 + len;
        i0 += len;
        Some((run, span))
    })
}

impl RowBatch {
    /// No run in the batch (each row's starts so: no run reads another row's texels).
    fn clear(&mut self) {
        self.runs.clear();
        self.map = None;
    }
}

/// A row's batch of lookups (see [`ShadeContext::shade_runs`]).
#[derive(Debug, Default)]
pub(crate) struct RowBatch {
    lookups: Lookups,
    texels: Vec<[f32; 4]>,
    /// Per run in the batch (in row order), its first sample in the row and its first lookup.
    runs: Vec<(u32, u32)>,
    /// The map the batch read (an index into [`ShadeContext::maps`]).
    map: Option<u32>,
}

/// A shaded colour (linear RGB, and alpha as material × texture × vertex colour) as
/// premultiplied RGBA under `mode`.
#[inline(always)]
pub(crate) fn premultiply(c: Vec4, mode: AlphaMode) -> [f32; 4] {
    let a = match mode {
        AlphaMode::Opaque => 1.0,
        AlphaMode::Mask(cutoff) => {
            if c.w >= cutoff {
                1.0
            } else {
                0.0
            }
        }
        // Weights sum to 1 only to rounding: an opaque surface must stay exactly opaque.
        AlphaMode::Blend if c.w > 1.0 - 1e-6 => 1.0,
        AlphaMode::Blend => c.w.max(0.0),
    };
    let mut p = c * a;
    p.w = a;
    p.to_array()
}

#[inline]
pub(crate) fn lerp3<T>(v: &[T], idx: [usize; 3], w: [f32; 3]) -> T
where
    T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    v[idx[0]] * w[0] + v[idx[1]] * w[1] + v[idx[2]] * w[2]
}
