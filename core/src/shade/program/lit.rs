//! The lit program: a lit surface with no map, eight samples at a time.
//!
//! **Takes** a run with its triangle's setup (and, per light, the triangle's shadow set-up);
//! **gives** premultiplied colour per sample: what [`ShadeContext::finish`] gives (vertex
//! colour, Blinn-Phong under every light times what its shadow lets through, emission, alpha
//! mode), computed stage by stage on eight lanes of samples with AVX2. Each lane does the
//! operations of the scalar code in the same order ([`crate::shade::simd`]), so the result is
//! the general program's, bit for bit; where the CPU has no AVX2 the general program shades
//! the run. What has no lane-wise form here (point and spot lights, filters wider than one
//! texel, the highlight's power, the alpha mode) runs lane by lane through the scalar code.

use super::super::{ShadeContext, Span};

impl ShadeContext<'_> {
    /// One run of a lit surface with no map.
    #[inline(always)]
    pub(in crate::shade) fn lit_span(&self, s: &Span<'_, '_>, dst: &mut [[f32; 4]]) {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::avx2() {
            // SAFETY: the CPU has AVX2 (checked at run time).
            unsafe { avx2::lit(self, s, dst) };
            return;
        }
        self.general_span(s, None, dst);
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use glam::Vec3;

    use super::super::super::interp::Mode;
    use super::super::super::light::Light;
    use super::super::super::shadow::{LightShadow, ShadowTri};
    use super::super::super::simd::{LANES, V3, lanes, load, select};
    use super::super::super::{AlphaMode, ShadeContext, Span, SurfaceMaterial, premultiply};

    /// The run `s` into `dst`, eight samples at a time (the last group's lanes past the run
    /// are computed and dropped).
    #[target_feature(enable = "avx2")]
    pub(super) fn lit(ctx: &ShadeContext<'_>, s: &Span<'_, '_>, dst: &mut [[f32; 4]]) {
        let surface = s.surface;
        let (m, mesh, idx) = (&surface.material, surface.mesh, s.idx);
        let positions = idx.map(|i| mesh.positions[i]);
        let normals = idx.map(|i| mesh.normals[i]);
        let colours = (!mesh.colors.is_empty()).then(|| idx.map(|i| mesh.colors[i]));
        // Two-sided lighting, as `Surface::point_and_normal` has it.
        let flip = if s.setup.front == surface.mirrored {
            _mm256_castsi256_ps(_mm256_set1_epi32(-1))
        } else {
            _mm256_setzero_ps()
        };
        let base = m.color.extend(m.alpha);
        // The view direction is the highlight's alone; the point is that, a point or spot
        // light's, and a shadow's the triangle has no set-up for. Without them neither is
        // computed (nothing else reads them).
        let needs_v = m.specular > 0.0;
        let needs_p = needs_v
            || ctx.lights.iter().enumerate().any(|(i, l)| {
                let shadowed = matches!(ctx.shadows.get(i), Some(Some(_)));
                !matches!(l, Light::Directional { .. })
                    || (shadowed && !matches!(s.shadow.get(i), Some(Some(_))))
            });
        // NDC x of the samples, as `Row::x`: `(x0 + i)·sx + ½·sx − 1`.
        let sx = s.row.step[0];
        let (step, half_step) = (_mm256_set1_pd(sx), _mm256_set1_pd(0.5 * sx));
        let ndc = |col: u32| {
            let c = _mm256_cvtepi32_pd(_mm_add_epi32(_mm_set1_epi32(col as i32), _mm_setr_epi32(0, 1, 2, 3)));
            _mm256_sub_pd(_mm256_add_pd(_mm256_mul_pd(c, step), half_step), _mm256_set1_pd(1.0))
        };
        for (group, out) in dst.chunks_mut(LANES).enumerate() {
            let first = s.row.x0 + (s.span.start + group * LANES) as u32;
            let xs = [ndc(first), ndc(first + 4)];
            let wv = s.setup.weights_avx2(ctx.mode, xs, s.row.y);
            // Position is never flat: lighting needs where the sample really is.
            let wp = if ctx.mode == Mode::Flat {
                s.setup.weights_avx2(Mode::Perspective, xs, s.row.y)
            } else {
                wv
            };
            // The base colour: the material's, times the vertex colours.
            let mut albedo = V3::splat(base.truncate());
            let mut alpha = _mm256_set1_ps(base.w);
            if let Some(c) = colours {
                let at = |i: usize| {
                    let ab = _mm256_add_ps(
                        _mm256_mul_ps(_mm256_set1_ps(c[0][i]), wv[0]),
                        _mm256_mul_ps(_mm256_set1_ps(c[1][i]), wv[1]),
                    );
                    _mm256_add_ps(ab, _mm256_mul_ps(_mm256_set1_ps(c[2][i]), wv[2]))
                };
                albedo = V3 {
                    x: _mm256_mul_ps(albedo.x, at(0)),
                    y: _mm256_mul_ps(albedo.y, at(1)),
                    z: _mm256_mul_ps(albedo.z, at(2)),
                };
                alpha = _mm256_mul_ps(alpha, at(3));
            }
            let zero = V3::splat(Vec3::ZERO);
            let p = if needs_p { V3::lerp(positions, &wp).transform_point(&surface.model) } else { zero };
            let n =
                V3::lerp(normals, &wv).times(&surface.normal_matrix).normalize_or(Vec3::Y).negate_where(flip);
            let v = if needs_v { p.from(ctx.eye).normalize_or(Vec3::Z) } else { zero };
            let (diffuse, spec) = lights(ctx, s, (&p, &wp), &n, &v);
            let e = V3::splat(m.emissive);
            let rgb = V3 {
                x: _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(albedo.x, diffuse.x), spec.x), e.x),
                y: _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(albedo.y, diffuse.y), spec.y), e.y),
                z: _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(albedo.z, diffuse.z), spec.z), e.z),
            };
            store(out, rgb, alpha, m.alpha_mode);
        }
    }

    /// `premultiply(rgb.extend(alpha), mode)` per lane into `out` (its first lanes, up to
    /// eight). A blended lane whose alpha is not above 0 (or NaN) takes the scalar code for
    /// the whole group: there `f32::max` decides, which these vectors do not repeat.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn store(out: &mut [[f32; 4]], rgb: V3, alpha: __m256, mode: AlphaMode) {
        let one = _mm256_set1_ps(1.0);
        let a = match mode {
            AlphaMode::Opaque => one,
            AlphaMode::Mask(cutoff) => {
                _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(alpha, _mm256_set1_ps(cutoff)), one)
            }
            AlphaMode::Blend => {
                if _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(alpha, _mm256_setzero_ps())) != 0xff {
                    store_lanes(out, &rgb, alpha, mode);
                    return;
                }
                // Weights sum to 1 only to rounding: an opaque surface stays exactly opaque.
                select(_mm256_cmp_ps::<_CMP_GT_OQ>(alpha, _mm256_set1_ps(1.0 - 1e-6)), one, alpha)
            }
        };
        let (r, g, b) = (_mm256_mul_ps(rgb.x, a), _mm256_mul_ps(rgb.y, a), _mm256_mul_ps(rgb.z, a));
        // Eight lanes of r, g, b, a as eight pixels, two to a vector.
        let (t0, t1) = (_mm256_unpacklo_ps(r, g), _mm256_unpackhi_ps(r, g));
        let (t2, t3) = (_mm256_unpacklo_ps(b, a), _mm256_unpackhi_ps(b, a));
        let (u0, u1) = (_mm256_shuffle_ps::<0x44>(t0, t2), _mm256_shuffle_ps::<0xee>(t0, t2));
        let (u2, u3) = (_mm256_shuffle_ps::<0x44>(t1, t3), _mm256_shuffle_ps::<0xee>(t1, t3));
        let px = [
            _mm256_permute2f128_ps::<0x20>(u0, u1),
            _mm256_permute2f128_ps::<0x20>(u2, u3),
            _mm256_permute2f128_ps::<0x31>(u0, u1),
            _mm256_permute2f128_ps::<0x31>(u2, u3),
        ];
        if out.len() == LANES {
            let o = out.as_mut_ptr().cast::<f32>();
            for (k, v) in px.iter().enumerate() {
                // SAFETY: eight pixels of four floats: 32 floats, eight per store.
                unsafe { _mm256_storeu_ps(o.add(8 * k), *v) };
            }
            return;
        }
        let mut all = [[0.0f32; 4]; LANES];
        let o = all.as_mut_ptr().cast::<f32>();
        for (k, v) in px.iter().enumerate() {
            // SAFETY: as above, into an array of eight pixels.
            unsafe { _mm256_storeu_ps(o.add(8 * k), *v) };
        }
        out.copy_from_slice(&all[..out.len()]);
    }

    /// [`store`] lane by lane through `premultiply` (out of line, as the other paths below).
    #[inline(never)]
    #[target_feature(enable = "avx2")]
    fn store_lanes(out: &mut [[f32; 4]], rgb: &V3, alpha: __m256, mode: AlphaMode) {
        let (rgb, alpha) = (rgb.unpack(), lanes(alpha));
        for (k, o) in out.iter_mut().enumerate() {
            *o = premultiply(rgb[k].extend(alpha[k]), mode);
        }
    }

    /// Blinn-Phong's two sums per lane (`blinn_phong_with`): the diffuse one, from the
    /// ambient, and the specular one, at points `p` (position weights `wp`) with unit normals
    /// `n` and view directions `v`, each light times what its shadow lets through.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn lights(
        ctx: &ShadeContext<'_>,
        s: &Span<'_, '_>,
        (p, wp): (&V3, &[__m256; 3]),
        n: &V3,
        v: &V3,
    ) -> (V3, V3) {
        let m = &s.surface.material;
        let mut diffuse = V3::splat(ctx.ambient);
        let mut spec = V3::splat(Vec3::ZERO);
        for (i, light) in ctx.lights.iter().enumerate() {
            let shadow = match ctx.shadows.get(i) {
                Some(Some(sh)) => Some((sh, s.shadow.get(i).and_then(Option::as_ref))),
                _ => None,
            };
            let Light::Directional { to_light: l, radiance: e } = *light else {
                other_light(s, light, shadow, (p, wp, n, v), (&mut diffuse, &mut spec));
                continue;
            };
            let nl = n.dot(l);
            let zero = _mm256_setzero_ps();
            // `nl <= 0` skips the light (NaN does not).
            let facing = _mm256_cmp_ps::<_CMP_NLE_UQ>(nl, zero);
            if _mm256_movemask_ps(facing) == 0 {
                continue;
            }
            let seen = match shadow {
                Some((sh, Some(t))) => sh.visibility_avx2(t, wp, l),
                Some((sh, None)) => visibility_lanes(s, sh, p, l),
                None => _mm256_set1_ps(1.0),
            };
            let lit = _mm256_and_ps(facing, _mm256_cmp_ps::<_CMP_NLE_UQ>(seen, zero));
            // `e · seen` where `seen < 1`.
            let part = _mm256_cmp_ps::<_CMP_LT_OQ>(seen, _mm256_set1_ps(1.0));
            let ev = V3::splat(e);
            let inc = V3 {
                x: select(part, _mm256_mul_ps(ev.x, seen), ev.x),
                y: select(part, _mm256_mul_ps(ev.y, seen), ev.y),
                z: select(part, _mm256_mul_ps(ev.z, seen), ev.z),
            };
            diffuse = V3 {
                x: select(lit, _mm256_add_ps(diffuse.x, _mm256_mul_ps(inc.x, nl)), diffuse.x),
                y: select(lit, _mm256_add_ps(diffuse.y, _mm256_mul_ps(inc.y, nl)), diffuse.y),
                z: select(lit, _mm256_add_ps(diffuse.z, _mm256_mul_ps(inc.z, nl)), diffuse.z),
            };
            if m.specular > 0.0 {
                highlight(m, (l, &inc, _mm256_movemask_ps(lit)), (n, v), &mut spec);
            }
        }
        (diffuse, spec)
    }

    // What runs lane by lane is out of line: its lanes' unpacking must not be hoisted into the
    // vector path (which it would be, out of the loop over lights, as loop-invariant).

    /// A point or spot light's terms, lane by lane through the scalar code.
    #[inline(never)]
    #[target_feature(enable = "avx2")]
    fn other_light(
        s: &Span<'_, '_>,
        light: &Light,
        shadow: Option<(&LightShadow<'_>, Option<&ShadowTri>)>,
        (p, wp, n, v): (&V3, &[__m256; 3], &V3, &V3),
        (diffuse, spec): (&mut V3, &mut V3),
    ) {
        let m = &s.surface.material;
        let (ps, ns, vs) = (p.unpack(), n.unpack(), v.unpack());
        let w = wp.map(|v| lanes(v));
        let (mut d, mut sp) = (diffuse.unpack(), spec.unpack());
        for k in 0..LANES {
            let Some((l, e)) = light.incident(ps[k]) else { continue };
            let nl = ns[k].dot(l);
            if nl <= 0.0 {
                continue;
            }
            let seen = match shadow {
                Some((sh, Some(t))) => sh.visibility_at(t, [w[0][k], w[1][k], w[2][k]], l),
                Some((sh, None)) => sh.visibility(ps[k], world_triangle(s), l),
                None => 1.0,
            };
            if seen <= 0.0 {
                continue;
            }
            let e = if seen < 1.0 { e * seen } else { e };
            d[k] += e * nl;
            if m.specular > 0.0 {
                let h = (l + vs[k]).normalize_or_zero();
                let nh = ns[k].dot(h).max(0.0);
                sp[k] += e * (m.specular * nh.powf(m.shininess));
            }
        }
        *diffuse = pack(&d);
        *spec = pack(&sp);
    }

    /// A directional light's highlight in the lanes of mask `lit`, `inc` its incident
    /// radiance there.
    #[inline(never)]
    #[target_feature(enable = "avx2")]
    fn highlight(m: &SurfaceMaterial, (l, inc, lit): (Vec3, &V3, i32), (n, v): (&V3, &V3), spec: &mut V3) {
        let (ns, vs, inc) = (n.unpack(), v.unpack(), inc.unpack());
        let mut sp = spec.unpack();
        for k in (0..LANES).filter(|&k| lit >> k & 1 == 1) {
            let h = (l + vs[k]).normalize_or_zero();
            let nh = ns[k].dot(h).max(0.0);
            sp[k] += inc[k] * (m.specular * nh.powf(m.shininess));
        }
        *spec = pack(&sp);
    }

    /// A one-map light's visibility at points `p` of a triangle it has no set-up for.
    #[inline(never)]
    #[target_feature(enable = "avx2")]
    fn visibility_lanes(s: &Span<'_, '_>, sh: &LightShadow<'_>, p: &V3, l: Vec3) -> __m256 {
        let (tri, ps) = (world_triangle(s), p.unpack());
        load(&std::array::from_fn(|k| sh.visibility(ps[k], tri, l)))
    }

    /// The run's triangle in world space.
    fn world_triangle(s: &Span<'_, '_>) -> [Vec3; 3] {
        s.idx.map(|i| s.surface.model.transform_point3(s.surface.mesh.positions[i]))
    }

    /// Eight `Vec3`s as lanes.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn pack(v: &[Vec3; LANES]) -> V3 {
        V3 {
            x: load(&std::array::from_fn(|k| v[k].x)),
            y: load(&std::array::from_fn(|k| v[k].y)),
            z: load(&std::array::from_fn(|k| v[k].z)),
        }
    }
}
