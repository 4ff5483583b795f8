//! The vertex-colour program: unlit, no colour map; each sample is the material's colour times
//! the weighted sum of its triangle's three vertex colours.
//!
//! **Takes** a run (or a whole tile of such surfaces) with its triangle's setup; **gives**
//! premultiplied colour per sample.

use glam::Vec4;

use super::super::interp::RowWeights;
use super::super::{AlphaMode, RunSetup, ShadeContext, Span, TileOut, premultiply};
use crate::composite::over_row;
use crate::raster::TileRect;

impl ShadeContext<'_> {
    /// One run: the three colours read once, the same arithmetic per sample.
    #[inline(always)]
    pub(in crate::shade) fn vertex_colour_span(&self, s: &Span<'_, '_>, dst: &mut [[f32; 4]]) {
        let (m, idx) = (&s.surface.material, s.idx);
        let c = &s.surface.mesh.colors;
        let cols = [c[idx[0]], c[idx[1]], c[idx[2]]];
        let base = m.color.extend(m.alpha);
        for (o, i) in dst.iter_mut().zip(s.span.clone()) {
            let w = s.setup.weights(self.mode, s.row.x(i as u32), s.row.y);
            let b = base * (cols[0] * w[0] + cols[1] * w[1] + cols[2] * w[2]);
            *o = premultiply(b.truncate().extend(b.w), m.alpha_mode);
        }
    }

    /// Pass 3 of [`ShadeContext::shade_tile`] for a tile whose every surface has this program,
    /// with each run's setup and colours: [`ShadeContext::vertex_colour_span`] without the
    /// per-run dispatch, the weights' row-constant terms done once per run ([`TriSetup::row`])
    /// and the alpha mode's test once per run. The same operations per sample, so the same
    /// colours.
    ///
    /// [`TriSetup::row`]: super::super::interp::TriSetup::row
    pub(in crate::shade) fn vertex_colour_tile(
        &self,
        r: TileRect,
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
}
