//! A view: everything a render from one viewpoint needs.
//!
//! **Takes** nothing at render time but the prepared drawables it names; **gives** the
//! [`super::layer`] pass all it reads: where the viewpoint is (view-projection, eye), the sample
//! grid, how varyings are interpolated, how faces are culled, which objects are drawn and what is
//! written. The scene's camera is one view per layer (the same viewpoint, each layer's objects);
//! a light's shadow map or a face of a dynamic cube map is another view of the same drawables,
//! written to a target that a later pass samples ([`Writes::DepthMap`]).

use glam::{DMat4, Vec3};

use crate::raster::Cull;
use crate::shade::interp::Mode;

/// What a view's pass writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Writes {
    /// Premultiplied colour and the nearest depth per pixel: a layer of the frame.
    ColorDepth,
    /// The nearest window depth per pixel (1 where nothing is drawn) as a map that later passes
    /// sample (every channel the depth, alpha 1): nothing is shaded.
    DepthMap,
    /// The nearest window depth per pixel (1 where nothing is drawn), one float a texel: a
    /// light's shadow map, which shading compares against ([`crate::shade::shadow`]).
    ShadowDepth,
}

/// Which faces a view culls.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum FaceCulling {
    /// Each drawable's own (its material's, already swapped for a mirrored model).
    #[default]
    AsDrawn,
    /// The same rule for every drawable, in object space (swapped for a mirrored model as a
    /// material's is): a shadow map may draw back faces only, for instance.
    All(Cull),
    /// Per drawable of the view (in the order of [`View::objects`]), its culling in screen
    /// space (a mirrored model's already swapped): a shadow map skips the faces of a closed
    /// drawable that are turned away from the light.
    Each(Vec<Cull>),
}

/// One viewpoint and what to render from it.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// World to clip (f64: object matrices are multiplied in before the cast to f32).
    pub view_proj: DMat4,
    /// Eye position in world space (for specular highlights).
    pub eye: Vec3,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Supersampling grid per axis (samples per pixel = its square).
    pub samples_per_axis: u32,
    /// Interpolation of varyings.
    pub mode: Mode,
    /// Face culling.
    pub culling: FaceCulling,
    /// Indices into [`super::Prepared::objects`], drawn in this order.
    pub objects: Vec<usize>,
    /// What the pass writes.
    pub writes: Writes,
}

impl View {
    /// The same viewpoint, sample grid and interpolation, drawing `objects` (a layer of the
    /// camera).
    pub fn with_objects(&self, objects: Vec<usize>) -> View {
        View { objects, ..self.clone() }
    }

    /// Pixels of the view.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}
