//! Filtered lookups: a [`Sampler`] (filter, wrap, anisotropy) applied at one texture coordinate.
//!
//! Takes `uv` in texture space (one repeat per unit, texel centres at `(i + ½)/w`, row 0 at
//! `v = 0`) and the screen-space derivatives `∂uv/∂x`, `∂uv/∂y` of one pixel; gives linear RGBA
//! with straight alpha. All arithmetic is `f32`. The filters, as in the peers' scene S1:
//!
//! * `nearest` — GL NEAREST on level 0 (MIN = MAG = NEAREST): texel `⌊u·w⌋, ⌊v·h⌋`, wrapped.
//! * `bilinear` — GL LINEAR on level 0 only: the four texels around `u·w − ½, v·h − ½`.
//! * `trilinear` — GL LINEAR_MIPMAP_LINEAR with MAG = LINEAR: `λ = log2 ρ` (as texture units
//!   take it: exponent plus mantissa fraction, [`texture_unit_log2`](gl::texture_unit_log2)),
//!   `ρ = max(|∂(uv·size)/∂x|, |∂(uv·size)/∂y|)` (lengths in level-0 texels, GL's eq. 8.7);
//!   `λ ≤ 0` is magnification (bilinear on level 0), otherwise `λ` is clamped to the last level
//!   and bilinear lookups in levels `⌊λ⌋` and `⌊λ⌋ + 1` are blended by `fract λ`. Maps whose
//!   values are all in `[0, 1]`, with `repeat` and power-of-two levels, are read from their
//!   15-bit copy with integer lerps (`super::fixed`; within 2·10⁻⁴ of the float filter, which
//!   [`Texture::trilinear`] is and which every other map keeps).
//! * `anisotropic` — a footprint filter that is exact where it can be. The pixel's footprint is
//!   the ellipse that the Jacobian `J = ∂(s,t)/∂(x,y)` (in level-0 texels) makes of the unit disc:
//!   its semi-axes are the singular values `σ_max ≥ σ_min` of `J` and its major axis is the first
//!   left singular vector. It takes `N = min(⌈σ_max/(2σ_min)⌉, anisotropy)` probes at the centres of
//!   `N` equal segments of the major axis (offsets `((k + ½)/N − ½)·σ_max`, the footprint's extent
//!   being one pixel) and averages them with equal (box) weights. Each probe is an **area probe**
//!   ([`area`](fn@area), [`Texture::area_mip`]): the exact mean of the nearest-texel
//!   reconstruction over an axis-aligned box the size of its `σ_max/N × σ_min` segment (sides
//!   `√((e_x·l)² + (e_y·σ_min)²)`, its second moments), in the one mip level `⌈λ⌉` where the
//!   box's longer side is half a texel to one texel, so it overlaps at most 2 × 2 texels (level 0
//!   when magnified). On S1 that one level scores about as well as blending `⌊λ⌋` and `⌊λ⌋ + 1`
//!   with boxes of one to two texels (3 × 3 texels each), for under half the work. A box may
//!   be twice as long as it is wide, which is why half as many probes as GL's suffice; fewer
//!   still (⌈ratio/3⌉, ⌈ratio/4⌉) save little work and lose much of the fine variant's score.
//!   Box weights and boxes, not GL's tents, because the truth is the box-filtered pixel (S1
//!   scores against `∬ c dA / area`): under magnification an area probe *is* that integral,
//!   where bilinear's tent blurs every texel edge by a texel; and the probes tile the footprint
//!   rather than overlap. The ellipse, rather than GL's "longer of the two columns of `J`", keeps
//!   the axis and the ratio right for rotated and sheared footprints. On S1 this scores well
//!   above GL's scheme as modelled, coarse and fine (measured in BENCHMARKS.md, "Anisotropic
//!   filter design").
//!
//! **Robustness:** a NaN coordinate samples at 0 (∞ too, except under `clamp`, where it is the
//! edge); a NaN derivative counts as 0 (so a footprint of only NaN is magnification, level 0) and
//! an infinite one selects the last level; `λ` is always clamped to `[0, levels − 1]`; every texel
//! index is wrapped into its level and fetched with a checked read, so nothing indexes out of
//! bounds and no lookup turns finite texels into NaN.
//!
//! The code, by concern:
//!
//! * `gl.rs` — GL's filters: nearest, bilinear and trilinear (with the level of detail), on any
//!   level or through mask-addressed levels and the 15-bit copy.
//! * `area.rs` — area probes: the exact mean of a level over a box, and the level it reads.
//! * `footprint.rs` — the anisotropic filter: the footprint ellipse and its probes.
//! * `batch.rs` — [`Lookups`], the batch input, and [`Texture::sample_many`].
//! * `avx2/` — the batch kernels for CPUs with AVX2.
//! * `tests.rs` — every fast path against the general one it stands for.

use glam::Vec2;

use super::Texture;
use super::wrap::Wrap;

mod area;
mod batch;
mod footprint;
mod gl;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(test)]
mod tests;

pub use area::area;
pub use batch::{ChainCache, Lookup, Lookups};
use gl::FixedChain;
pub use gl::{bilinear, nearest};
pub(super) use gl::{floor_small, int_small};

/// Which filter a lookup uses (the module documentation gives each).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Filter {
    /// GL NEAREST on level 0: the texel under the coordinate.
    Nearest,
    /// GL LINEAR on level 0: the four texels around the coordinate, blended.
    Bilinear,
    /// GL LINEAR_MIPMAP_LINEAR: bilinear in the two levels around the level of detail, blended.
    #[default]
    Trilinear,
    /// The footprint filter: area probes along the footprint ellipse's major axis, at most
    /// [`Sampler::anisotropy`] of them.
    Anisotropic,
}

/// How a texture is read: the filter, what lies outside `0..1`, and the most probes along the
/// major axis of an anisotropic footprint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sampler {
    /// Which filter ([`Filter`]).
    pub filter: Filter,
    /// What lies outside `u` 0 to 1 ([`Wrap`]), and outside `v` too unless `wrap_v` differs.
    pub wrap: Wrap,
    /// What lies outside `v` 0 to 1 (glTF's `wrapT`; the scene format has one `wrap` for both).
    pub wrap_v: Wrap,
    /// Most trilinear probes per lookup for [`Filter::Anisotropic`]; clamped to
    /// `1..=`[`Sampler::MAX_ANISOTROPY`] when used.
    pub anisotropy: u32,
}

impl Default for Sampler {
    fn default() -> Self {
        Sampler {
            filter: Filter::default(),
            wrap: Wrap::default(),
            wrap_v: Wrap::default(),
            anisotropy: Self::MAX_ANISOTROPY,
        }
    }
}

impl Sampler {
    /// The most probes an anisotropic lookup takes (GL's usual `MAX_TEXTURE_MAX_ANISOTROPY`).
    pub const MAX_ANISOTROPY: u32 = 16;

    /// A sampler with `filter` and `wrap` and the full anisotropy of 16.
    pub fn new(filter: Filter, wrap: Wrap) -> Self {
        Sampler { filter, wrap, wrap_v: wrap, ..Sampler::default() }
    }

    /// The wrap modes along `u` and `v`.
    #[inline]
    pub fn wraps(&self) -> Wraps {
        Wraps { u: self.wrap, v: self.wrap_v }
    }

    /// Whether this sampler reads mip levels (so the texture needs [`Texture::build_mips`]).
    pub fn needs_mips(&self) -> bool {
        matches!(self.filter, Filter::Trilinear | Filter::Anisotropic)
    }
}

/// Wrap modes per axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Wraps {
    /// Along `u` (texel columns).
    pub u: Wrap,
    /// Along `v` (texel rows).
    pub v: Wrap,
}

impl From<Wrap> for Wraps {
    fn from(w: Wrap) -> Self {
        Wraps { u: w, v: w }
    }
}

impl Texture {
    /// One filtered lookup at `uv` for a pixel whose footprint has derivatives `duv_dx`, `duv_dy`
    /// (the module documentation gives each filter). Transparent black for a texture without
    /// levels; `trilinear` and `anisotropic` on a texture without mips read level 0 only.
    pub fn sample(&self, s: &Sampler, uv: Vec2, duv_dx: Vec2, duv_dy: Vec2) -> [f32; 4] {
        let Some(base) = self.levels.first() else { return [0.0; 4] };
        match s.filter {
            Filter::Nearest => nearest(base, uv.x, uv.y, s.wraps()),
            Filter::Bilinear => bilinear(base, uv.x, uv.y, s.wraps()),
            Filter::Trilinear => {
                let wraps = s.wraps();
                if wraps.u == Wrap::Repeat
                    && wraps.v == Wrap::Repeat
                    && let Some(mut chain) = FixedChain::new(self)
                {
                    // The 15-bit filter, as the batches read it.
                    return self.trilinear_fixed(&mut chain, Lookup { uv, dx: duv_dx, dy: duv_dy });
                }
                self.trilinear(uv, self.lambda(duv_dx, duv_dy), wraps)
            }
            Filter::Anisotropic => self.anisotropic(uv, duv_dx, duv_dy, s.anisotropy, s.wraps()),
        }
    }
}
