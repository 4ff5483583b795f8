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
        let frame = TriFrame::new(s.surface, &b, s.idx);
        let base = m.color.extend(m.alpha);
        // A height map's stage, inline: its triangle's derivatives found once for the run.
        let height = frame.and_then(|f| f.height()).filter(|_| b.kind == BumpKind::Height);
        for ((o, i), texel) in dst.iter_mut().zip(s.span.clone()).zip(texels.iter()) {
            let x = s.row.x(i as u32);
            *o = match (height, frame) {
                (Some(h), _) => {
                    let bump = |n: Vec3, _| h.bump(n, b.scale * texel[0], b.scale * texel[1]).unwrap_or(n);
                    self.finish(s.surface, s.idx, s.setup, [x, s.row.y], base, None, m.emissive, bump)
                }
                (None, frame) => {
                    let at = frame.map(|frame| BumpAt { idx: s.idx, frame, texel: BumpTexel::Given(*texel) });
                    let bump = |n, wv| at.map_or(n, |at| s.surface.bumped(&self.maps, &b, &at, n, wv));
                    self.finish(s.surface, s.idx, s.setup, [x, s.row.y], base, None, m.emissive, bump)
                }
            };
        }
    }
}
