//! Batched lookups: many lookups of one texture through one sampler, the filter chosen once.
//!
//! Takes [`Lookups`] (coordinates and footprints as a structure of arrays, as shading's row
//! projection writes them) and a [`Sampler`]; gives one linear RGBA value per lookup, each the
//! value [`Texture::sample`] gives for it, bit for bit. Where the wrap and the level sizes allow,
//! the trilinear and anisotropic loops go through resolved chains ([`super::gl`]) and, on CPUs
//! with AVX2, through the kernels of `super::avx2`.

use glam::Vec2;

use super::gl::{FixedChain, MaskedChain, bilinear, nearest};
use super::{Filter, Sampler, Wraps};
use crate::texture::Texture;
use crate::texture::wrap::Wrap;

#[cfg(target_arch = "x86_64")]
use super::avx2;

/// One lookup of [`Texture::sample_many`]: where, and the footprint of the sample (the
/// derivatives of `uv` along one sample step in x and in y).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Lookup {
    /// Texture coordinates.
    pub uv: Vec2,
    /// `∂uv/∂x` times the sample spacing.
    pub dx: Vec2,
    /// `∂uv/∂y` times the sample spacing.
    pub dy: Vec2,
}

/// Many lookups by component (a structure of arrays), so a vector unit reads eight of each
/// at once. Every component holds [`Lookups::len`] values.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Lookups {
    u: Vec<f32>,
    v: Vec<f32>,
    dudx: Vec<f32>,
    dvdx: Vec<f32>,
    dudy: Vec<f32>,
    dvdy: Vec<f32>,
}

impl Lookups {
    /// How many lookups.
    #[inline]
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// Whether there are none.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }

    /// Appends one lookup.
    pub fn push(&mut self, l: Lookup) {
        self.u.push(l.uv.x);
        self.v.push(l.uv.y);
        self.dudx.push(l.dx.x);
        self.dvdx.push(l.dx.y);
        self.dudy.push(l.dy.x);
        self.dvdy.push(l.dy.y);
    }

    /// Lookup `i`.
    ///
    /// # Panics
    /// If `i ≥ len`.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Lookup {
        Lookup {
            uv: Vec2::new(self.u[i], self.v[i]),
            dx: Vec2::new(self.dudx[i], self.dvdx[i]),
            dy: Vec2::new(self.dudy[i], self.dvdy[i]),
        }
    }

    /// The lookups in order.
    pub fn iter(&self) -> impl Iterator<Item = Lookup> + '_ {
        (0..self.len()).map(|i| self.get(i))
    }

    /// Exactly `n` lookups (new ones zero), as the components `[u, v, ∂u/∂x, ∂v/∂x, ∂u/∂y, ∂v/∂y]`
    /// to write.
    pub fn resize(&mut self, n: usize) -> [&mut [f32]; 6] {
        let Lookups { u, v, dudx, dvdx, dudy, dvdy } = self;
        let mut columns = [u, v, dudx, dvdx, dudy, dvdy];
        // The columns are always equally long: one test for the usual case, a run as long as
        // the last.
        if columns[0].len() != n {
            for c in columns.iter_mut() {
                c.resize(n, 0.0);
            }
        }
        columns.map(Vec::as_mut_slice)
    }

    /// The components `[u, v, ∂u/∂x, ∂v/∂x, ∂u/∂y, ∂v/∂y]`, each [`Lookups::len`] long.
    #[inline]
    pub fn columns(&self) -> [&[f32]; 6] {
        [&self.u, &self.v, &self.dudx, &self.dvdx, &self.dudy, &self.dvdy]
    }
}

impl FromIterator<Lookup> for Lookups {
    fn from_iter<I: IntoIterator<Item = Lookup>>(iter: I) -> Self {
        let mut out = Lookups::default();
        for l in iter {
            out.push(l);
        }
        out
    }
}

/// The masked chain of the texture a batch of lookups last read, kept for the next batch of the
/// same texture (a run of a few samples pays for setting up a chain as much as for reading it):
/// the levels it resolved stay resolved.
#[derive(Default)]
pub struct ChainCache<'a> {
    masked: Option<(&'a Texture, MaskedChain<'a>)>,
}

impl<'a> ChainCache<'a> {
    /// An empty cache.
    pub fn new() -> Self {
        ChainCache { masked: None }
    }

    /// Whether it holds `t`'s masked chain (so `t` had no 15-bit copy when it was made).
    fn holds(&self, t: &Texture) -> bool {
        matches!(&self.masked, Some((c, _)) if std::ptr::eq(*c, t))
    }

    /// The masked chain of `t`: the cached one if it is `t`'s, else a new one (cached).
    fn masked(&mut self, t: &'a Texture) -> Option<&mut MaskedChain<'a>> {
        if !self.holds(t) {
            self.masked = MaskedChain::new(t).map(|c| (t, c));
        }
        self.masked.as_mut().map(|(_, c)| c)
    }
}

impl Texture {
    /// [`Texture::sample`] for many lookups at once, into `out` (cleared first). The filter is
    /// chosen once and each filter's loop is tight, so the texel fetches of neighbouring
    /// lookups, which are independent, are in flight together.
    pub fn sample_many(&self, s: &Sampler, lookups: &Lookups, out: &mut Vec<[f32; 4]>) {
        self.sample_many_cached(s, lookups, out, &mut ChainCache::new());
    }

    /// [`Texture::sample_many`], reusing the chain `cache` holds when it is this texture's.
    pub fn sample_many_cached<'a>(
        &'a self,
        s: &Sampler,
        lookups: &Lookups,
        out: &mut Vec<[f32; 4]>,
        cache: &mut ChainCache<'a>,
    ) {
        let Some(base) = self.levels.first() else {
            out.clear();
            out.resize(lookups.len(), [0.0; 4]);
            return;
        };
        let wraps = s.wraps();
        match s.filter {
            Filter::Nearest => {
                let [u, v, ..] = lookups.columns();
                out.clear();
                out.extend(u.iter().zip(v).map(|(&u, &v)| nearest(base, u, v, wraps)));
            }
            Filter::Bilinear => {
                let [u, v, ..] = lookups.columns();
                out.clear();
                out.extend(u.iter().zip(v).map(|(&u, &v)| bilinear(base, u, v, wraps)));
            }
            Filter::Trilinear => self.trilinear_many(lookups, wraps, out, cache),
            Filter::Anisotropic => self.anisotropic_many(lookups, s.anisotropy, wraps, out),
        }
    }

    /// The trilinear filter at each lookup's level of detail, into `out`: with `repeat` on both
    /// axes through the 15-bit copy ([`FixedChain`]) when the map has one, else through a
    /// [`MaskedChain`] when every level is a power of two ([`Texture::trilinear`]'s arithmetic,
    /// so its values), else [`Texture::trilinear`] lookup by lookup.
    fn trilinear_many<'a>(
        &'a self,
        lookups: &Lookups,
        wraps: Wraps,
        out: &mut Vec<[f32; 4]>,
        cache: &mut ChainCache<'a>,
    ) {
        let repeat = wraps.u == Wrap::Repeat && wraps.v == Wrap::Repeat;
        if repeat
            && !cache.holds(self)
            && let Some(mut chain) = FixedChain::new(self)
        {
            #[cfg(target_arch = "x86_64")]
            if avx2::available() {
                // SAFETY: the CPU has AVX2 (checked at run time).
                kernel_fills(out, lookups.len(), |o| unsafe {
                    avx2::trilinear_fixed_many(self, &mut chain, lookups, o)
                });
                return;
            }
            return refill(out, lookups.iter().map(|l| self.trilinear_fixed(&mut chain, l)));
        }
        // (Only with repeat: a cached chain says the fixed path was tried and had no copy.)
        let Some(chain) = (if repeat { cache.masked(self) } else { None }) else {
            return refill(out, lookups.iter().map(|l| self.trilinear(l.uv, self.lambda(l.dx, l.dy), wraps)));
        };
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // SAFETY: the CPU has AVX2 (checked at run time).
            kernel_fills(out, lookups.len(), |o| unsafe { avx2::trilinear_many(self, chain, lookups, o) });
            return;
        }
        refill(out, lookups.iter().map(|l| self.trilinear_masked(chain, l)));
    }

    /// [`Texture::anisotropic`] for each lookup, into `out`: through a [`MaskedChain`] (levels
    /// and their scales resolved once) where the wrap is `repeat` on both axes, every level is a
    /// power of two and the probes' boxes fit in 2 × 2 texels (the same arithmetic, so the same
    /// values), else lookup by lookup.
    fn anisotropic_many(&self, lookups: &Lookups, max_probes: u32, wraps: Wraps, out: &mut Vec<[f32; 4]>) {
        let repeat = wraps.u == Wrap::Repeat && wraps.v == Wrap::Repeat;
        let Some(mut chain) = MaskedChain::new(self).filter(|_| repeat) else {
            out.clear();
            out.extend(
                lookups.iter().map(|l| self.anisotropic_with(l.uv, l.dx, l.dy, max_probes, wraps, true)),
            );
            return;
        };
        let max_probes = max_probes.clamp(1, Sampler::MAX_ANISOTROPY);
        #[cfg(target_arch = "x86_64")]
        if avx2::available() {
            // SAFETY: the CPU has AVX2 (checked at run time).
            let kernel = |o: &mut [[f32; 4]]| unsafe {
                avx2::anisotropic_many(self, &mut chain, lookups, max_probes, o)
            };
            kernel_fills(out, lookups.len(), kernel);
            return;
        }
        out.clear();
        out.reserve(lookups.len());
        out.extend(lookups.iter().map(|l| self.anisotropic_masked(&mut chain, l, max_probes)));
    }
}

/// `out` as `n` values written by `kernel`, which writes every one: resized, not cleared, so
/// only lengths `out` never had are filled first.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn kernel_fills(out: &mut Vec<[f32; 4]>, n: usize, kernel: impl FnOnce(&mut [[f32; 4]])) {
    out.resize(n, [0.0; 4]);
    kernel(out);
}

/// `out` as exactly `values` (an iterator of known length: one allocation at most).
#[inline(always)]
fn refill(out: &mut Vec<[f32; 4]>, values: impl Iterator<Item = [f32; 4]>) {
    out.clear();
    out.extend(values);
}
