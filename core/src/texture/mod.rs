//! Textures: mip chains, coordinate wrapping and filtered sampling of decoded or generated maps.
//!
//! **Takes** a [`Texture`]: level 0 at full size plus, optionally, its mip chain, every texel a
//! linear-light RGBA float with *straight* (not premultiplied) alpha, rows from v = 0. Maps come
//! from [`crate::decode::image`] (uploads) or [`procedural`] (generators under the scene's `maps`).
//! **Gives** one filtered RGBA value per lookup ([`Texture::sample`]), still linear and straight;
//! the shader multiplies by alpha when it composites.
//!
//! Coordinates follow OpenGL: `uv` is in texture space, one repeat per unit; texel `(i, j)` has its
//! centre at `((i + ½)/w, (j + ½)/h)`; row 0 is at `v = 0`. The filters are GL's
//! (`nearest` = NEAREST on level 0, `bilinear` = LINEAR on level 0, `trilinear` =
//! LINEAR_MIPMAP_LINEAR) plus an elliptical anisotropic filter built from trilinear probes, so the
//! peers' scenes (S1 in `shared/peers/SCENES.md`) can be compared texel for texel.
//!
//! Why floats: colour maps are sRGB-decoded once at load, so every filter averages linear light
//! (a 50 % black/white checker minifies to linear 0.5, i.e. sRGB 188, not 128) and EXR data needs no
//! second path. The cost is 16 bytes per texel, which is what [`crate::Limits::max_map_bytes`] is
//! checked against when a map is decoded. The trilinear filter, the one most used, reads a
//! 15-bit integer copy instead when every value of the map is in `[0, 1]` ([`fixed`]): half the
//! bytes per texel and integer lerps, within 2·10⁻⁴ of the floats.
//!
//! * [`wrap`](mod@wrap) — integer texel addressing for `repeat`, `clamp` and `mirror`.
//! * [`mip`] — the box-filtered mip chain and validation of uploaded chains.
//! * [`fixed`] — the 15-bit copy of a map's levels that the trilinear filter reads.
//! * [`sample`] — the [`Sampler`] and the four filters.
//! * [`procedural`] — checker, gradient and noise generators.

mod fixed;
pub mod mip;
pub mod procedural;
pub mod sample;
pub mod wrap;

use std::sync::OnceLock;

pub use sample::{ChainCache, Filter, Lookup, Lookups, Sampler};
pub use wrap::{Wrap, wrap};

/// How a map is used, which decides how 8- and 16-bit PNG/JPEG values are decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Usage {
    /// Colour: RGB is sRGB-encoded and is decoded to linear light (alpha stays linear).
    #[default]
    Color,
    /// Data (heights, normals, bump vectors): every channel is a linear number, `v / 255` or
    /// `v / 65535`.
    Data,
}

/// One level of a mip chain: `width × height` texels, row-major, row 0 at `v = 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// Width in texels (at least 1).
    pub width: u32,
    /// Height in texels (at least 1).
    pub height: u32,
    /// `width * height` texels: linear RGBA, straight alpha, row-major from row 0.
    pub texels: Vec<[f32; 4]>,
}

impl Level {
    /// A level of one colour.
    pub fn filled(width: u32, height: u32, texel: [f32; 4]) -> Self {
        Level { width, height, texels: vec![texel; width as usize * height as usize] }
    }

    /// The texel at column `x`, row `y`, or transparent black outside the level (never panics).
    #[inline]
    pub fn texel(&self, x: u32, y: u32) -> [f32; 4] {
        if x >= self.width || y >= self.height {
            return [0.0; 4];
        }
        self.texels.get(y as usize * self.width as usize + x as usize).copied().unwrap_or([0.0; 4])
    }

    /// Whether `texels` holds exactly `width * height` texels and neither side is 0.
    pub fn is_consistent(&self) -> bool {
        self.width > 0
            && self.height > 0
            && self.texels.len() as u64 == u64::from(self.width) * u64::from(self.height)
    }
}

/// A sampled map: level 0 at full size and, once [`Texture::build_mips`] ran (or the chain was
/// given to [`Texture::from_levels`]), its mip levels, each half the size of the one before.
///
/// A texture may instead make its chain **on demand** ([`Texture::mips_on_demand`]): the chain is
/// then built by the first lookup that is minified (level of detail above 0), once, whichever
/// thread gets there first, and a map that is never minified never gets one (SCENE.md: "mipmaps
/// are built only for maps that are minified somewhere").
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    /// Width of level 0 in texels.
    pub width: u32,
    /// Height of level 0 in texels.
    pub height: u32,
    /// Level 0 first, then each mip level (floor-halved sides, at least 1) down to at most 1×1.
    pub levels: Vec<Level>,
    /// Whether missing mip levels are built by the first minified lookup.
    on_demand: bool,
    /// Levels 1.. built on demand (only when `on_demand` and `levels` holds level 0 alone).
    built: OnceLock<Vec<Level>>,
    /// The 15-bit copy of `levels` for trilinear lookups ([`fixed`]), made by the first one;
    /// `None` inside when the map cannot have one.
    fixed_given: OnceLock<Option<fixed::Fixed>>,
    /// The 15-bit copy of `levels` and `built`, made by the first minified trilinear lookup of
    /// an on-demand chain.
    fixed_all: OnceLock<Option<fixed::Fixed>>,
    /// Whether every given texel's alpha is exactly 1 ([`Texture::is_opaque`]), found once.
    opaque: OnceLock<bool>,
}

impl Texture {
    /// A texture of one level (no mips yet), taking its size from the level.
    pub fn from_level(level: Level) -> Self {
        Texture::with_levels(level.width, level.height, vec![level])
    }

    /// A texture of `width × height` with exactly these `levels` (not checked: see
    /// [`Texture::from_levels`] for the checked form). Every lookup tolerates inconsistent levels.
    pub fn with_levels(width: u32, height: u32, levels: Vec<Level>) -> Self {
        Texture {
            width,
            height,
            levels,
            on_demand: false,
            built: OnceLock::new(),
            fixed_given: OnceLock::new(),
            fixed_all: OnceLock::new(),
            opaque: OnceLock::new(),
        }
    }

    /// A one-level texture of `width × height` texels (row-major, row 0 at `v = 0`).
    ///
    /// Returns `None` if `texels` does not hold exactly `width * height` texels or a side is 0
    /// (the fallible pair of [`Texture::from_level`]).
    pub fn from_texels(width: u32, height: u32, texels: Vec<[f32; 4]>) -> Option<Self> {
        let level = Level { width, height, texels };
        level.is_consistent().then(|| Texture::from_level(level))
    }

    /// Level 0 (full size), or `None` for a texture without levels.
    pub fn base(&self) -> Option<&Level> {
        self.levels.first()
    }

    /// Whether the texture has a mip chain beyond level 0 (given, or built on demand by now).
    pub fn has_mips(&self) -> bool {
        self.levels.len() > 1 || self.built.get().is_some_and(|b| !b.is_empty())
    }

    /// Makes the chain on demand: if the texture has level 0 only, the first lookup that needs
    /// level 1 or below builds the whole box-filtered chain ([`mip::downsample`]). A texture
    /// with levels already (an uploaded chain) keeps them.
    pub fn mips_on_demand(&mut self) {
        self.on_demand = self.levels.len() == 1;
        self.forget_copies();
    }

    /// Drops the 15-bit copies, after the levels changed.
    fn forget_copies(&mut self) {
        self.fixed_given = OnceLock::new();
        self.fixed_all = OnceLock::new();
        self.opaque = OnceLock::new();
    }

    /// Whether every texel of the given levels has alpha exactly 1, so that every filtered
    /// lookup's alpha is 1 to rounding (a built level averages level 0's texels). Found by the
    /// first call.
    pub fn is_opaque(&self) -> bool {
        *self.opaque.get_or_init(|| self.levels.iter().all(|l| l.texels.iter().all(|t| t[3] == 1.0)))
    }

    /// The 15-bit copy ([`fixed`]) holding at least levels `0..=k`, made the first time it is
    /// asked for (building an on-demand chain when `k` needs it); `None` if the map cannot have
    /// one or has no level `k`. Whether a map has one depends on its given levels alone.
    pub(crate) fn fixed(&self, k: usize) -> Option<&fixed::Fixed> {
        if let Some(all) = self.fixed_all.get() {
            return all.as_ref().filter(|f| k < f.levels.len());
        }
        if k < self.levels.len() {
            return self.fixed_given.get_or_init(|| fixed::Fixed::new(&self.levels, &[])).as_ref();
        }
        self.level(k)?;
        let built = self.built.get().map_or(&[][..], Vec::as_slice);
        self.fixed_all
            .get_or_init(|| fixed::Fixed::new(&self.levels, built))
            .as_ref()
            .filter(|f| k < f.levels.len())
    }

    /// Whether an on-demand chain has been built (the renderer counts these).
    pub fn built_on_demand(&self) -> bool {
        self.built.get().is_some()
    }

    /// How many mip levels have been built on demand so far.
    pub fn levels_built(&self) -> usize {
        self.built.get().map_or(0, Vec::len)
    }

    /// How many levels lookups may use: the given ones, or the whole chain an on-demand texture
    /// will have (`1 + ⌊log2 max(w, h)⌋`), without building it.
    #[inline]
    pub fn level_count(&self) -> usize {
        match self.levels.first() {
            Some(l0) if self.on_demand => 1 + (l0.width.max(l0.height).max(1)).ilog2() as usize,
            _ => self.levels.len(),
        }
    }

    /// Level `k`, building an on-demand chain the first time a level below 0 is asked for.
    #[inline]
    pub fn level(&self, k: usize) -> Option<&Level> {
        if k < self.levels.len() {
            return self.levels.get(k);
        }
        if !self.on_demand {
            return None;
        }
        self.built
            .get_or_init(|| {
                let mut chain: Vec<Level> = Vec::new();
                let mut last = self.levels.first();
                while let Some(l) = last {
                    if l.width <= 1 && l.height <= 1 {
                        break;
                    }
                    chain.push(mip::downsample(l));
                    last = chain.last();
                }
                chain
            })
            .get(k - self.levels.len())
    }
}
