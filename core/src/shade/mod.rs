//! # Shading: a visibility buffer in, premultiplied linear colour per sample out
//!
//! For every covered sample of a tile, the triangle id of the visibility buffer names a
//! surface (an object's mesh and material) and a triangle; [`interp`] gives the barycentric
//! weights of the sample on the original triangle (perspective-correct, affine or flat), the
//! vertex attributes are interpolated with them, and [`light`] lights the result. Colour is
//! linear RGB, premultiplied by alpha; an uncovered sample is transparent black.
//!
//! Consecutive samples usually hit the same triangle, so the per-triangle setup is cached.

pub mod interp;
pub mod light;
pub mod project;

use glam::{Affine2, Mat3, Mat4, Vec2, Vec3, Vec4};

use crate::composite::over_row;
use crate::geometry::Mesh;
use crate::raster::{EMPTY, Viewport, VisTile};
use crate::texture::{Lookups, Sampler, Texture};
use interp::{Mode, Plane2, PlaneRow, RowWeights, TriSetup};
use light::{Light, SurfaceParams, blinn_phong};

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
    /// A colour map multiplying the base colour (RGB and alpha), through the mesh's UVs.
    pub texture: Option<TextureBinding>,
    /// Linear emitted colour, added to the lit colour (not to an unlit one).
    pub emissive: Vec3,
    /// A colour map multiplying [`SurfaceMaterial::emissive`].
    pub emissive_texture: Option<TextureBinding>,
    /// What the final alpha means.
    pub alpha_mode: AlphaMode,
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
    /// Index into [`ShadeContext::maps`].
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
    /// Whether its model matrix mirrors: its front faces are clockwise on screen.
    pub mirrored: bool,
    /// Visibility id of its first triangle.
    pub first_id: u32,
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
    /// The decoded maps that materials' [`TextureBinding`]s index.
    pub maps: &'a [Texture],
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
    lookups: Lookups,
    texels: Vec<[f32; 4]>,
    /// A run of a recently seen triangle per `id % RECENT` (possibly stale, from an earlier
    /// tile: checked against `ids` before use).
    recent: Vec<u32>,
}

/// A run's surface, vertex indices and setup.
type RunSetup = (u32, [u32; 3], TriSetup);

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
        let ShadeScratch { slot, ids, uniform, setups, tris, clips, cols, planes, lookups, texels, recent } =
            scratch;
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
        let colours_alone = self.surfaces.iter().all(Self::colours_alone);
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
            self.mode == Mode::Perspective && self.surfaces.iter().any(|s| s.material.texture.is_some());
        planes.extend(setups.iter().filter(|_| any_textured).map(|(sk, idx, setup)| {
            let s = &self.surfaces[*sk as usize];
            let uvs = s.material.texture.map_or(&[][..], |t| s.mesh.uv_set(t.uv_set));
            let transform = s.material.texture.and_then(|t| t.uv_transform);
            (self.mode == Mode::Perspective && !uvs.is_empty()).then(|| {
                let uv = |i: u32| {
                    let uv = uvs.get(i as usize).copied().unwrap_or_default();
                    transform.map_or(uv, |a| a.transform_point2(uv))
                };
                Plane2::new(setup, [uv(idx[0]), uv(idx[1]), uv(idx[2])])
            })
        }));
        let (sx, sy) = (2.0 / self.grid.width as f64, 2.0 / self.grid.height as f64);
        if colours_alone {
            let out = TileOut { buf: out, stride, over };
            self.shade_colours(vis.rect, [sx, sy], slot, uniform, (setups, cols), out);
            return;
        }
        let out = TileOut { buf: out, stride, over };
        self.shade_runs(vis.rect, [sx, sy], (slot, uniform), (setups, planes), (lookups, texels), out);
    }

    /// Pass 3 of [`ShadeContext::shade_tile`], the general one: each row's runs with their
    /// setups and texture-coordinate planes.
    #[allow(clippy::type_complexity)]
    fn shade_runs(
        &self,
        r: crate::raster::TileRect,
        [sx, sy]: [f64; 2],
        (slot, uniform): (&[u32], &[bool]),
        (setups, planes): (&[RunSetup], &[Option<Plane2>]),
        (lookups, texels): (&mut Lookups, &mut Vec<[f32; 4]>),
        out: TileOut<'_>,
    ) {
        let (w, stride, over) = (r.w as usize, out.stride, out.over);
        let out = out.buf;
        // 3. Shade, run by run along each row. A run of a textured triangle whose coordinates
        // are planes looks its texels up in one batch first (see [`Texture::sample_many`]): a
        // tight loop whose fetches are independent, so their cache misses overlap.
        let ndc_x = |i: u32| (r.x0 + i) as f64 * sx + 0.5 * sx - 1.0;
        for j in 0..r.h {
            let y = 1.0 - (r.y0 + j) as f64 * sy - 0.5 * sy;
            let row = (j * r.w) as usize;
            let orow = j as usize * stride;
            let line = &slot[row..row + w];
            // The row's samples from the first span that is not final to the end of the last
            // one: what `over` composites once the row is done (the final spans between are
            // opaque, which it leaves as they are).
            let (mut lo, mut hi) = (w, 0);
            let mut i0 = 0usize;
            while i0 < w {
                let run = line[i0];
                let len = if uniform[j as usize] {
                    w
                } else {
                    line[i0..].iter().position(|&s| s != run).unwrap_or(w - i0)
                };
                let (i1, span) = (i0 + len, i0..i0 + len);
                i0 = i1;
                // Whether the span is final: opaque, so that `over` would leave it as it is.
                let (start, end) = (span.start, span.end);
                let done = 'span: {
                    let Some((sk, idx, setup)) = setups.get(run as usize) else {
                        out[orow + span.start..orow + span.end].fill([0.0; 4]);
                        break 'span false;
                    };
                    let surface = &self.surfaces[*sk as usize];
                    let idx = idx.map(|i| i as usize);
                    let plane = planes.get(run as usize).and_then(Option::as_ref);
                    let batch = match (surface.material.texture, plane) {
                        // An emission map needs its own lookup: the general path.
                        (Some(t), Some(plane)) if len > 1 && surface.material.emissive_texture.is_none() => {
                            self.maps.get(t.map as usize).map(|map| (t, map, plane))
                        }
                        _ => None,
                    };
                    let Some((t, map, plane)) = batch else {
                        let m = &surface.material;
                        if m.unlit && m.texture.is_none() && !surface.mesh.colors.is_empty() {
                            // Vertex colours alone (`finish` for an unlit, untextured surface): the
                            // three colours read once per run, the same arithmetic per sample.
                            let c = &surface.mesh.colors;
                            let cols = [c[idx[0]], c[idx[1]], c[idx[2]]];
                            let base = m.color.extend(m.alpha);
                            for i in span {
                                let w = setup.weights(self.mode, ndc_x(i as u32), y);
                                let b = base * (cols[0] * w[0] + cols[1] * w[1] + cols[2] * w[2]);
                                out[orow + i] = premultiply(b.truncate().extend(b.w), m.alpha_mode);
                            }
                            break 'span false;
                        }
                        for i in span {
                            let x = ndc_x(i as u32);
                            out[orow + i] = self.shade_sample(surface, idx, setup, plane, [x, y], [sx, sy]);
                        }
                        break 'span false;
                    };
                    // Nearest and bilinear read level 0 whatever the footprint: no derivatives.
                    let mut row = PlaneRow::new(plane, ndc_x(span.start as u32), y, [sx, sy]);
                    if !row.lookups(len, t.sampler.needs_mips(), lookups) {
                        // The plane's horizon runs through this run: the general path handles it.
                        for i in span {
                            let x = ndc_x(i as u32);
                            out[orow + i] = self.shade_sample(surface, idx, setup, None, [x, y], [sx, sy]);
                        }
                        break 'span false;
                    }
                    map.sample_many(&t.sampler, lookups, texels);
                    let color = surface.material.color.extend(surface.material.alpha);
                    let dst = &mut out[orow + span.start..orow + span.end];
                    if surface.material.unlit && surface.mesh.colors.is_empty() {
                        // Nothing but the texel times the material: no weights, no light.
                        let alpha = surface.material.alpha_mode;
                        // Blending an opaque map under an opaque material: every sample's alpha is
                        // 1 to rounding, above `premultiply`'s threshold, so it is opaque too.
                        let opaque_blend = alpha == AlphaMode::Blend && color.w >= 1.0 && map.is_opaque();
                        if alpha == AlphaMode::Opaque || opaque_blend {
                            // `premultiply` with α = 1, which `over` leaves as it is.
                            tint_opaque(dst, texels, color);
                            break 'span true;
                        }
                        for (o, texel) in dst.iter_mut().zip(texels.iter()) {
                            *o = premultiply(color * Vec4::from_array(*texel), alpha);
                        }
                        break 'span false;
                    }
                    for ((o, i), texel) in dst.iter_mut().zip(span).zip(texels.iter()) {
                        let base = color * Vec4::from_array(*texel);
                        let emitted = surface.material.emissive;
                        *o = self.finish(surface, idx, setup, [ndc_x(i as u32), y], base, None, emitted);
                    }
                    false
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

    /// Whether a surface's colour is its vertex colours alone (times the material): unlit and
    /// untextured, with colours.
    fn colours_alone(s: &Surface<'_>) -> bool {
        s.material.unlit && s.material.texture.is_none() && !s.mesh.colors.is_empty()
    }

    /// Pass 3 of [`ShadeContext::shade_tile`] for a tile whose every surface is
    /// [`ShadeContext::colours_alone`], with each run's setup and colours: the general pass's
    /// vertex-colour branch without the per-run tests of the others, the weights' row-constant
    /// terms done once per run ([`TriSetup::row`]) and the alpha mode's test once per run. The
    /// same operations per sample, so the same colours.
    fn shade_colours(
        &self,
        r: crate::raster::TileRect,
        [sx, sy]: [f64; 2],
        slot: &[u32],
        uniform: &[bool],
        (setups, cols): (&[RunSetup], &[[Vec4; 3]]),
        out: TileOut<'_>,
    ) {
        let w = r.w as usize;
        let ndc_x = |i: u32| (r.x0 + i) as f64 * sx + 0.5 * sx - 1.0;
        for (j, (line, &one)) in slot.chunks_exact(w).zip(uniform).enumerate() {
            let y = 1.0 - (r.y0 + j as u32) as f64 * sy - 0.5 * sy;
            let dst_row = &mut out.buf[j * out.stride..j * out.stride + w];
            let mut i0 = 0usize;
            while i0 < w {
                let run = line[i0];
                let len = if one { w } else { line[i0..].iter().position(|&s| s != run).unwrap_or(w - i0) };
                let dst = &mut dst_row[i0..i0 + len];
                let x0 = i0 as u32;
                i0 += len;
                let (Some((sk, _, setup)), Some(cols)) = (setups.get(run as usize), cols.get(run as usize))
                else {
                    dst.fill([0.0; 4]);
                    continue;
                };
                let m = &self.surfaces[*sk as usize].material;
                let base = m.color.extend(m.alpha);
                let colour = |w: [f32; 3]| base * (cols[0] * w[0] + cols[1] * w[1] + cols[2] * w[2]);
                // One loop per alpha mode, for the common weights (and one for any other).
                let row = setup.row(self.mode, y);
                macro_rules! fill {
                    ($weights:expr, $alpha:expr) => {
                        for (i, o) in (x0..).zip(dst.iter_mut()) {
                            *o = premultiply(colour($weights(ndc_x(i))), $alpha);
                        }
                    };
                }
                match (row, m.alpha_mode) {
                    (RowWeights::Small(row), AlphaMode::Opaque) => fill!(|x| row.at(x), AlphaMode::Opaque),
                    (RowWeights::Small(row), AlphaMode::Blend) => fill!(|x| row.at(x), AlphaMode::Blend),
                    (row, alpha) => fill!(|x| row.at(x), alpha),
                }
            }
            if let Some(bg) = out.over {
                over_row(dst_row, bg);
            }
        }
    }

    /// One sample through the general path: weights, attributes, texture, light.
    #[inline(always)]
    fn shade_sample(
        &self,
        s: &Surface<'_>,
        idx: [usize; 3],
        setup: &TriSetup,
        plane: Option<&Plane2>,
        [x, y]: [f64; 2],
        step: [f64; 2],
    ) -> [f32; 4] {
        let m = &s.material;
        let mut base = m.color.extend(m.alpha);
        // An emission map is looked up at the sample's footprint, computed once for both maps.
        let emission_map = m.emissive_texture.filter(|_| m.emissive != Vec3::ZERO && !m.unlit);
        let footprint = emission_map.map(|_| setup.weights_with_derivatives(self.mode, x, y, step));
        let emitted = match (emission_map, &footprint) {
            (Some(e), Some(g)) => self
                .lookup(s.mesh, idx, g, step, e)
                .map_or(m.emissive, |t| m.emissive * Vec4::from_array(t).truncate()),
            _ => m.emissive,
        };
        let Some(t) = m.texture else { return self.finish(s, idx, setup, [x, y], base, None, emitted) };
        if let Some((uv, du, dv)) = plane.and_then(|p| p.at(x, y)) {
            if let Some(map) = self.maps.get(t.map as usize) {
                let (duv_dx, duv_dy) = (du * step[0] as f32, dv * step[1] as f32);
                base *= Vec4::from_array(map.sample(&t.sampler, uv, duv_dx, duv_dy));
            }
            return self.finish(s, idx, setup, [x, y], base, None, emitted);
        }
        // One sample's footprint: the derivatives per NDC unit times the sample spacing
        // `step` (screen y runs down while NDC y runs up; the footprint does not mind).
        let g = footprint.unwrap_or_else(|| setup.weights_with_derivatives(self.mode, x, y, step));
        if let Some(texel) = self.lookup(s.mesh, idx, &g, step, t) {
            base *= Vec4::from_array(texel);
        }
        self.finish(s, idx, setup, [x, y], base, Some(g.w), emitted)
    }

    /// The texel of `t` at a sample with weights and derivatives `g` (its coordinate set,
    /// transform and footprint), or `None` when the mesh has no such set or the map is missing.
    #[inline(always)]
    fn lookup(
        &self,
        mesh: &Mesh,
        idx: [usize; 3],
        g: &interp::Gradient,
        step: [f64; 2],
        t: TextureBinding,
    ) -> Option<[f32; 4]> {
        let uvs = mesh.uv_set(t.uv_set);
        if uvs.is_empty() {
            return None;
        }
        let mut uv: Vec2 = lerp3(uvs, idx, g.w);
        let mut duv_dx = lerp3(uvs, idx, g.dx) * step[0] as f32;
        let mut duv_dy = lerp3(uvs, idx, g.dy) * step[1] as f32;
        if let Some(a) = t.uv_transform {
            (uv, duv_dx, duv_dy) =
                (a.transform_point2(uv), a.transform_vector2(duv_dx), a.transform_vector2(duv_dy));
        }
        Some(self.maps.get(t.map as usize)?.sample(&t.sampler, uv, duv_dx, duv_dy))
    }

    /// The rest of a sample once its base colour (material × texture) is known: vertex colour,
    /// lighting (plus `emitted`), alpha mode. `wv` are the sample's weights if the caller has
    /// them.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn finish(
        &self,
        s: &Surface<'_>,
        idx: [usize; 3],
        setup: &TriSetup,
        [x, y]: [f64; 2],
        mut base: Vec4,
        wv: Option<[f32; 3]>,
        emitted: Vec3,
    ) -> [f32; 4] {
        let mesh = s.mesh;
        let m = &s.material;
        let weights = || wv.unwrap_or_else(|| setup.weights(self.mode, x, y));
        if !mesh.colors.is_empty() {
            base *= lerp3(&mesh.colors, idx, weights());
        }
        let rgb = if m.unlit {
            base.truncate()
        } else {
            let wv = weights();
            // Position is never flat: lighting needs where the sample really is.
            let wp = if self.mode == Mode::Flat { setup.perspective(x, y) } else { wv };
            let p = s.model.transform_point3(lerp3(&mesh.positions, idx, wp));
            let mut n = (s.normal_matrix * lerp3(&mesh.normals, idx, wv)).normalize_or(Vec3::Y);
            // Two-sided lighting: a back face is lit as seen from its side. A mirrored mesh's
            // front faces are clockwise on screen.
            if setup.front == s.mirrored {
                n = -n;
            }
            let v = (self.eye - p).normalize_or(Vec3::Z);
            let params =
                SurfaceParams { albedo: base.truncate(), specular: m.specular, shininess: m.shininess };
            blinn_phong(self.lights, self.ambient, &params, p, n, v) + emitted
        };
        premultiply(rgb.extend(base.w), m.alpha_mode)
    }
}

/// `dst[k] = color · texels[k]` with alpha 1: an opaque textured sample, unlit (as many as
/// both hold). Two samples at a time where the CPU has AVX2 (the same products, so the same
/// values).
fn tint_opaque(dst: &mut [[f32; 4]], texels: &[[f32; 4]], color: Vec4) {
    let n = dst.len().min(texels.len());
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::avx2() {
        // SAFETY: the CPU has AVX2 (checked at run time).
        done = unsafe { tint_opaque_avx2(&mut dst[..n], &texels[..n], color) };
    }
    for (o, texel) in dst[done..n].iter_mut().zip(&texels[done..n]) {
        let mut c = color * Vec4::from_array(*texel);
        c.w = 1.0;
        *o = c.to_array();
    }
}

/// [`tint_opaque`]'s first `2·⌊n/2⌋` samples (`n` the length of both); returns how many.
///
/// # Safety
/// The CPU must have AVX2; `dst` and `texels` must be equally long.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn tint_opaque_avx2(dst: &mut [[f32; 4]], texels: &[[f32; 4]], color: Vec4) -> usize {
    use std::arch::x86_64::*;
    let c = color.to_array();
    let c = _mm256_setr_ps(c[0], c[1], c[2], c[3], c[0], c[1], c[2], c[3]);
    let one = _mm256_set1_ps(1.0);
    let pairs = dst.len() / 2;
    let (o, t) = (dst.as_mut_ptr().cast::<f32>(), texels.as_ptr().cast::<f32>());
    for k in 0..pairs {
        // SAFETY: samples `2k` and `2k + 1` of both (`2k + 2 ≤ len`), eight floats each.
        unsafe {
            let v = _mm256_mul_ps(c, _mm256_loadu_ps(t.add(8 * k)));
            _mm256_storeu_ps(o.add(8 * k), _mm256_blend_ps::<0b1000_1000>(v, one));
        }
    }
    2 * pairs
}

/// A shaded colour (linear RGB, and alpha as material × texture × vertex colour) as
/// premultiplied RGBA under `mode`.
#[inline(always)]
fn premultiply(c: Vec4, mode: AlphaMode) -> [f32; 4] {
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
fn lerp3<T>(v: &[T], idx: [usize; 3], w: [f32; 3]) -> T
where
    T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    v[idx[0]] * w[0] + v[idx[1]] * w[1] + v[idx[2]] * w[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tint_opaque_is_the_product_with_alpha_one_at_every_length() {
        let color = Vec4::new(0.3, 1.7, 0.9, 0.25);
        for n in 0..11 {
            let texels: Vec<[f32; 4]> =
                (0..n).map(|k| [k as f32 * 0.37, 1.0 / (k as f32 + 3.0), 0.1 + k as f32, 0.5]).collect();
            let mut got = vec![[f32::NAN; 4]; n + 1];
            tint_opaque(&mut got[..n], &texels, color);
            for (g, t) in got.iter().zip(&texels) {
                let c = color * Vec4::from_array(*t);
                assert_eq!(g.map(f32::to_bits), [c.x, c.y, c.z, 1.0].map(f32::to_bits), "length {n}");
            }
            assert!(got[n][0].is_nan(), "nothing past the samples is written");
        }
    }
}
