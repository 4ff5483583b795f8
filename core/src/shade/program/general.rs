//! The general program: any surface, sample by sample.
//!
//! **Takes** a run with its triangle's setup (and, for perspective-correct interpolation, its
//! colour map's coordinates as a plane); **gives** premultiplied colour per sample, in stages:
//! the weights and their derivatives where a map needs a footprint, the emission map, the
//! colour map ([`ShadeContext::lookup`]), then [`ShadeContext::finish`]: vertex colour, light
//! (plus emission), alpha mode. The other programs end in `finish` too.

use glam::{Vec2, Vec3, Vec4};

use super::super::bump::{BumpAt, BumpMap, BumpTexel, TriFrame};
use super::super::interp::{self, Gradient, Mode, Plane2, TriSetup};
use super::super::light::{SurfaceParams, blinn_phong, blinn_phong_with};
use super::super::shadow::ShadowTri;
use super::super::{ShadeContext, Span, Surface, TextureBinding, lerp3, premultiply};
use crate::geometry::Mesh;

impl ShadeContext<'_> {
    /// One run, every sample through [`ShadeContext::shade_sample`] (with `plane` as the colour
    /// map's coordinates, if given).
    #[inline(always)]
    pub(in crate::shade) fn general_span(
        &self,
        s: &Span<'_, '_>,
        plane: Option<&Plane2>,
        dst: &mut [[f32; 4]],
    ) {
        let m = &s.surface.material;
        // A surface with no map at all: nothing but `finish` per sample.
        if m.maps.color.is_none() && m.maps.emission.is_none() && m.maps.bump.is_none() {
            let base = m.color.extend(m.alpha);
            for (o, i) in dst.iter_mut().zip(s.span.clone()) {
                *o = self.finish_run(s, i, base, |n, _| n);
            }
            return;
        }
        // A bump map's view of the triangle, once per run.
        let frame = m.maps.bump.filter(|_| !m.unlit).and_then(|b| TriFrame::new(s.surface, &b, s.idx));
        for (o, i) in dst.iter_mut().zip(s.span.clone()) {
            let x = s.row.x(i as u32);
            *o = self.shade_sample(
                s.surface,
                (s.idx, s.shadow),
                s.setup,
                plane,
                [x, s.row.y],
                s.row.step,
                frame,
            );
        }
    }

    /// One sample: weights, attributes, maps, light (`frame`: the triangle as its bump map
    /// sees it).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn shade_sample(
        &self,
        s: &Surface<'_>,
        (idx, shadow): ([usize; 3], &[Option<ShadowTri>]),
        setup: &TriSetup,
        plane: Option<&Plane2>,
        [x, y]: [f64; 2],
        step: [f64; 2],
        frame: Option<TriFrame>,
    ) -> [f32; 4] {
        let m = &s.material;
        let mut base = m.color.extend(m.alpha);
        // An emission or bump map is looked up at the sample's footprint, computed once for all
        // of its maps.
        let emission_map = m.maps.emission.filter(|_| m.emissive != Vec3::ZERO && !m.unlit);
        // A bump map applies where the triangle has its coordinates.
        let bump = frame.and(m.maps.bump).filter(|_| !m.unlit);
        let footprint = (emission_map.is_some() || bump.is_some())
            .then(|| setup.weights_with_derivatives(self.mode, x, y, step));
        let at = |g: &Gradient| frame.map(|frame| BumpAt { idx, frame, texel: BumpTexel::At(*g, step) });
        let emitted = match (emission_map, &footprint) {
            (Some(e), Some(g)) => self
                .lookup(s.mesh, idx, g, step, e)
                .map_or(m.emissive, |t| m.emissive * Vec4::from_array(t).truncate()),
            _ => m.emissive,
        };
        let bumped = footprint.as_ref().filter(|_| bump.is_some()).and_then(at);
        let Some(t) = m.maps.color else {
            return self.finish_bumped(s, (idx, shadow), setup, [x, y], base, None, emitted, bumped);
        };
        if let Some((uv, du, dv)) = plane.and_then(|p| p.at(x, y)) {
            if let Some(map) = self.maps.get(t.map) {
                let (duv_dx, duv_dy) = (du * step[0] as f32, dv * step[1] as f32);
                base *= Vec4::from_array(map.sample(&t.sampler, uv, duv_dx, duv_dy));
            }
            return self.finish_bumped(s, (idx, shadow), setup, [x, y], base, None, emitted, bumped);
        }
        // One sample's footprint: the derivatives per NDC unit times the sample spacing
        // `step` (screen y runs down while NDC y runs up; the footprint does not mind).
        let g = footprint.unwrap_or_else(|| setup.weights_with_derivatives(self.mode, x, y, step));
        if let Some(texel) = self.lookup(s.mesh, idx, &g, step, t) {
            base *= Vec4::from_array(texel);
        }
        let bumped = bump.and_then(|_| at(&g));
        self.finish_bumped(s, (idx, shadow), setup, [x, y], base, Some(g.w), emitted, bumped)
    }

    /// [`Self::finish`] with the bump stage of a sample at `bumped`; without one, the same
    /// code as a program that has no bump stage at all.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn finish_bumped(
        &self,
        s: &Surface<'_>,
        (idx, shadow): ([usize; 3], &[Option<ShadowTri>]),
        setup: &TriSetup,
        xy: [f64; 2],
        base: Vec4,
        wv: Option<[f32; 3]>,
        emitted: Vec3,
        bumped: Option<BumpAt>,
    ) -> [f32; 4] {
        match (s.material.maps.bump.as_ref(), bumped) {
            (Some(b), Some(at)) => {
                self.finish_with_bump(s, (idx, shadow), setup, xy, base, wv, emitted, b, &at)
            }
            _ => self.finish(s, (idx, shadow), setup, xy, base, wv, emitted, |n, _| n),
        }
    }

    /// [`Self::finish`] with bump map `b` at `at`, out of line: the code of the samples without
    /// a bump stays as small as if there were none.
    #[inline(never)]
    #[allow(clippy::too_many_arguments)]
    fn finish_with_bump(
        &self,
        s: &Surface<'_>,
        (idx, shadow): ([usize; 3], &[Option<ShadowTri>]),
        setup: &TriSetup,
        xy: [f64; 2],
        base: Vec4,
        wv: Option<[f32; 3]>,
        emitted: Vec3,
        b: &BumpMap,
        at: &BumpAt,
    ) -> [f32; 4] {
        let bump = |n, wv| s.bumped(&self.maps, b, at, n, wv);
        self.finish(s, (idx, shadow), setup, xy, base, wv, emitted, bump)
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
        Some(self.maps.get(t.map)?.sample(&t.sampler, uv, duv_dx, duv_dy))
    }

    /// [`Self::finish`] of sample `i` of run `s` with base colour `base`, the material's
    /// emission and `bump`: what a program that has no weights of its own calls per sample.
    #[inline(always)]
    pub(in crate::shade) fn finish_run(
        &self,
        s: &Span<'_, '_>,
        i: usize,
        base: Vec4,
        bump: impl FnOnce(Vec3, [f32; 3]) -> Vec3,
    ) -> [f32; 4] {
        let xy = [s.row.x(i as u32), s.row.y];
        self.finish(s.surface, (s.idx, s.shadow), s.setup, xy, base, None, s.surface.material.emissive, bump)
    }

    /// The last stage of every lit program, once a sample's base colour (material × maps) is
    /// known: vertex colour, lighting (plus `emitted`), alpha mode. `wv` are the sample's
    /// weights if the caller has them; `bump` the bump stage (the interpolated object-space
    /// normal and the weights in, the bumped normal out: the identity where there is no bump).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(in crate::shade) fn finish(
        &self,
        s: &Surface<'_>,
        (idx, shadow): ([usize; 3], &[Option<ShadowTri>]),
        setup: &TriSetup,
        [x, y]: [f64; 2],
        mut base: Vec4,
        wv: Option<[f32; 3]>,
        emitted: Vec3,
        bump: impl FnOnce(Vec3, [f32; 3]) -> Vec3,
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
            let (p, n) = s.point_and_normal(idx, wp, wv, setup.front, bump);
            self.light(s, (idx, shadow), (p, wp), n, base.truncate()) + emitted
        };
        premultiply(rgb.extend(base.w), m.alpha_mode)
    }

    /// The lit programs' lighting stage: Blinn-Phong of `albedo` at world point `p` (on
    /// triangle `idx`) with normal `n`, seen from the view's eye, under its lights and ambient,
    /// each light times the fraction of it its shadow maps let through.
    #[inline(always)]
    fn light(
        &self,
        s: &Surface<'_>,
        tri: ([usize; 3], &[Option<ShadowTri>]),
        (p, wp): (Vec3, [f32; 3]),
        n: Vec3,
        albedo: Vec3,
    ) -> Vec3 {
        let m = &s.material;
        let v = (self.eye - p).normalize_or(Vec3::Z);
        let params = SurfaceParams { albedo, specular: m.specular, shininess: m.shininess };
        if self.shadows.is_empty() {
            return blinn_phong(self.lights, self.ambient, &params, p, n, v);
        }
        self.light_shadowed(s, tri, (p, wp), (n, v), &params)
    }

    /// [`Self::light`] with shadows, out of line: a light whose map has set the triangle up
    /// ([`ShadowTri`]) is looked up at the sample's position weights `wp`, a cube from the
    /// sample's point and its triangle.
    #[inline(never)]
    fn light_shadowed(
        &self,
        s: &Surface<'_>,
        (idx, shadow): ([usize; 3], &[Option<ShadowTri>]),
        (p, wp): (Vec3, [f32; 3]),
        (n, v): (Vec3, Vec3),
        params: &SurfaceParams,
    ) -> Vec3 {
        let tri = || idx.map(|i| s.model.transform_point3(s.mesh.positions[i]));
        let seen = |i: usize, l: Vec3| {
            let Some(Some(sh)) = self.shadows.get(i) else { return 1.0 };
            match shadow.get(i) {
                Some(Some(t)) => sh.visibility_at(t, wp, l),
                _ => sh.visibility(p, tri(), l),
            }
        };
        blinn_phong_with(self.lights, self.ambient, params, p, n, v, seen)
    }
}
