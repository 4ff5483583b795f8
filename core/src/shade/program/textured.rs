//! The textured program: a colour map read in one batch per run, then each sample finished by
//! [`ShadeContext::finish`] (vertex colour, light, alpha).
//!
//! **Takes** a run whose colour map's coordinates are a plane (perspective-correct
//! interpolation); **gives** the run's texels ([`ShadeContext::batch`], shared with
//! [`super::unlit_textured`]) and premultiplied colour per sample. The batch is a tight loop of
//! independent fetches ([`crate::texture::Texture::sample_many`]), so their cache misses overlap.

use glam::Vec4;

use super::super::interp::{Plane2, PlaneRow};
use super::super::{ShadeContext, Span, TextureBinding};
use crate::texture::{ChainCache, Lookups, Texture};

/// What [`ShadeContext::batch`] did.
pub(in crate::shade) enum Batch<'m, 'p> {
    /// The run's texels are in `texels`, read from this map.
    Texels(&'m Texture),
    /// No batch for this run: shade it with the general program, with these coordinates.
    General(Option<&'p Plane2>),
}

impl<'a> ShadeContext<'a> {
    /// Looks up the run's texels of map `t` (the one the run's plane of coordinates is for) in
    /// one batch, where the run has that plane, more than one sample and a map to read.
    #[inline(always)]
    pub(in crate::shade) fn batch<'p>(
        &self,
        s: &Span<'_, 'p>,
        t: Option<TextureBinding>,
        lookups: &mut Lookups,
        texels: &mut Vec<[f32; 4]>,
        chains: &mut ChainCache<'a>,
    ) -> Batch<'a, 'p> {
        let (Some(t), Some(plane)) = (t, s.plane) else {
            return Batch::General(s.plane);
        };
        let len = s.span.len();
        let Some(map) = self.maps.get(t.map).filter(|_| len > 1) else { return Batch::General(s.plane) };
        // Nearest and bilinear read level 0 whatever the footprint: no derivatives.
        let mut row = PlaneRow::new(plane, s.row.x(s.span.start as u32), s.row.y, s.row.step);
        if !row.lookups(len, t.sampler.needs_mips(), lookups) {
            // The plane's horizon runs through this run: the general path handles it.
            return Batch::General(None);
        }
        map.sample_many_cached(&t.sampler, lookups, texels, chains);
        Batch::Texels(map)
    }

    /// One run whose `texels` are looked up: each sample finished as the general program does.
    #[inline(always)]
    pub(in crate::shade) fn textured_span(
        &self,
        s: &Span<'_, '_>,
        texels: &[[f32; 4]],
        dst: &mut [[f32; 4]],
    ) {
        let m = &s.surface.material;
        let color = m.color.extend(m.alpha);
        for ((o, i), texel) in dst.iter_mut().zip(s.span.clone()).zip(texels.iter()) {
            let base = color * Vec4::from_array(*texel);
            *o = self.finish_run(s, i, base, |n, _| n);
        }
    }
}
