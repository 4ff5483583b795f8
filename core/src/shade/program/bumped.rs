//! The bumped program: a lit surface with a bump map and no colour or emission map, its bump
//! texels read in one batch per run (as [`super::textured`] reads colour texels), then each
//! sample finished by [`ShadeContext::finish`] with its normal bumped by that texel
//! ([`crate::shade::bump`]).
//!
//! **Takes** a run whose bump map's coordinates are a plane (perspective-correct
//! interpolation) and its texels; **gives** premultiplied colour per sample.

use glam::Vec3;

use super::super::bump::{BumpAt, BumpKind, BumpTexel, TriFrame};
use super::super::{ShadeContext, Span};

impl ShadeContext<'_> {
    /// One run whose bump `texels` are looked up.
    #[inline(always)]
    pub(in crate::shade) fn bumped_span(&self, s: &Span<'_, '_>, texels: &[[f32; 4]], dst: &mut [[f32; 4]]) {
        let m = &s.surface.material;
        let Some(b) = m.maps.bump else { return };
        let base = m.color.extend(m.alpha);
        let samples = dst.iter_mut().zip(s.span.clone()).zip(texels.iter());
        // A height map's stage, inline: its triangle's derivatives found once for the triangle
        // (in the tile's setup).
        let height = s.height.copied().filter(|_| b.kind == BumpKind::Height);
        if let Some(h) = height {
            let scale = b.scale;
            for ((o, i), texel) in samples {
                let bump = |n: Vec3, _| h.bump(n, scale * texel[0], scale * texel[1]).unwrap_or(n);
                *o = self.finish_run(s, i, base, bump);
            }
            return;
        }
        let frame = TriFrame::new(s.surface, &b, s.idx);
        for ((o, i), texel) in samples {
            let at = frame.map(|frame| BumpAt { idx: s.idx, frame, texel: BumpTexel::Given(*texel) });
            let bump = |n, wv| at.map_or(n, |at| s.surface.bumped(&self.maps, &b, &at, n, wv));
            *o = self.finish_run(s, i, base, bump);
        }
    }
}
