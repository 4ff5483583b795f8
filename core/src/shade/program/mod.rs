//! Shading programs: what a surface's samples compute, decided once per surface in prepare.
//!
//! **Takes** a surface's material and mesh; **gives** its [`Program`], which picks the kernel
//! that shades its runs of samples (one file each):
//!
//! * [`vertex_colour`] — unlit, no colour map, vertex colours: the colours' weighted sum times
//!   the material; a tile of these alone is shaded by its own loop.
//! * [`unlit_textured`] — unlit, a colour map, no vertex colours: the texel times the material,
//!   the run's texels looked up in one batch.
//! * [`textured`] — a colour map read in one batch per run, the rest of each sample (vertex
//!   colour, light, alpha) by [`general`]'s last stage.
//! * [`bumped`] — lit with a bump map and no other map: the run's bump texels in one batch,
//!   each sample finished with its normal bumped.
//! * [`lit`] — lit, no map: vertex colour, light and shadows, emission, alpha, eight samples
//!   at a time; the same bits as [`general`]'s last stage.
//! * [`general`] — anything, sample by sample: weights, every map, vertex colour, light,
//!   emission, alpha. Every other kernel falls back to it where its shortcut does not hold
//!   (affine or flat interpolation, a run of one sample, a plane's horizon in the run).
//!
//! Adding a per-sample term (a bumped normal, a shadow lookup, a reflection) is a stage of
//! [`general`] (and of [`textured`] through it) or a program of its own, with a case in
//! [`Program::of`]; the kernels above it need no edit.

pub mod bumped;
pub mod general;
pub mod lit;
pub mod textured;
pub mod unlit_textured;
pub mod vertex_colour;

use super::SurfaceMaterial;
use crate::geometry::Mesh;

/// What a surface's samples compute (see the module's list).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Program {
    /// Unlit vertex colour.
    VertexColour,
    /// Unlit, a colour map, no vertex colours.
    UnlitTextured,
    /// A colour map (and no emission map), lit or with vertex colours.
    Textured,
    /// Lit, a bump map, no colour or emission map.
    Bumped,
    /// Lit, no map.
    Lit,
    /// Anything else.
    #[default]
    General,
}

impl Program {
    /// The program of a surface with `material` and `mesh`.
    pub fn of(material: &SurfaceMaterial, mesh: &Mesh) -> Program {
        let m = material;
        let colours = !mesh.colors.is_empty();
        if m.maps.bump.is_some() && !m.unlit {
            // A bump map alone is read in batches; with other maps, the general program reads
            // them all at each sample's footprint.
            return match (m.maps.color, m.maps.emission) {
                (None, None) => Program::Bumped,
                _ => Program::General,
            };
        }
        match (m.maps.color, m.maps.emission) {
            (None, _) if m.unlit && colours => Program::VertexColour,
            // An emission map needs its own lookup per sample: the general program.
            (Some(_), None) if m.unlit && !colours => Program::UnlitTextured,
            (Some(_), None) => Program::Textured,
            (None, None) if !m.unlit && m.maps.bump.is_none() => Program::Lit,
            _ => Program::General,
        }
    }
}
