//! The anisotropic filter: a pixel's footprint ellipse, tiled by area probes along its major axis.
//!
//! Takes `uv` and the pixel's derivatives `∂uv/∂x`, `∂uv/∂y`; gives linear RGBA with straight
//! alpha, the mean of [area probes](fn@super::area) at the centres of equal segments of the
//! ellipse's major axis (the module documentation of [`super`] gives the design). [`footprint`]
//! finds the ellipse, the probe count and each probe's box; [`Texture::anisotropic`] reads them.

use glam::{Vec2, Vec4};

use super::area::{ProbeBox, ceil_log2, probes_2x2_masked};
use super::gl::MaskedChain;
use super::{Lookup, Sampler, Wraps};
use crate::texture::Texture;
use crate::texture::wrap::{Wrap, reduce};

/// An anisotropic footprint ([`footprint`]): how many probes, along which axis, with which
/// box each, all in level-0 texels.
#[derive(Clone, Copy)]
struct Footprint {
    /// Probes along the major axis.
    n: u32,
    /// The whole major axis (`σ_max` times its direction), one pixel across.
    axis: Vec2,
    /// Each probe's box: `√((e_x·l)² + (e_y·σ_min)²)` by `√((e_y·l)² + (e_x·σ_min)²)`.
    ext: Vec2,
}

/// What a pixel's derivatives make of its footprint.
enum Shape {
    /// The ellipse, as probes.
    Ellipse(Footprint),
    /// A derivative is not finite: the caller falls back to trilinear.
    NonFinite,
    /// No extent at all (zero or NaN): the nearest texel.
    Empty,
}

/// The footprint of [`Texture::anisotropic`] (see the module documentation) from the pixel's
/// derivatives `duv_dx`, `duv_dy` scaled to level-0 texels by `size`, with at most `max_probes`
/// probes (`1..=16`).
#[inline(always)]
fn footprint(duv_dx: Vec2, duv_dy: Vec2, size: Vec2, max_probes: u32) -> Shape {
    let (w, h) = (size.x, size.y);
    // J = [[a, b], [c, d]]: rows s and t (texels), columns x and y (pixels).
    let (a, b, c, d) = (duv_dx.x * w, duv_dy.x * w, duv_dx.y * h, duv_dy.y * h);
    // J·Jᵀ, whose eigenvalues are σ².
    let (m00, m01, m11) = (a * a + b * b, a * c + b * d, c * c + d * d);
    if !(m00.is_finite() && m01.is_finite() && m11.is_finite()) {
        return Shape::NonFinite;
    }
    let half_trace = 0.5 * (m00 + m11);
    let disc = (0.25 * (m00 - m11) * (m00 - m11) + m01 * m01).sqrt();
    let big = half_trace + disc;
    let s_max = big.sqrt();
    if s_max.is_nan() || s_max <= 0.0 {
        return Shape::Empty;
    }
    // σ_min = |det J| / σ_max, which does not cancel as `half_trace − disc` would.
    let s_min = (a * d - b * c).abs() / s_max;
    let ratio = s_max / s_min;
    // One probe per two units of ratio (each probe's box may be 2:1). A ratio at most 0.001
    // above an even integer takes that many halves, so rounding never adds a probe.
    let n = if ratio.is_finite() {
        // ⌈·⌉ of a value in [1, 16] by truncation (no library call on baseline x86-64).
        let r = (ratio * 0.5 - 1e-3).clamp(1.0, max_probes as f32);
        let t = r as u32;
        if (t as f32) < r { t + 1 } else { t }
    } else {
        max_probes
    };
    // The major axis: an eigenvector of J·Jᵀ for σ_max², from whichever row of
    // (J·Jᵀ − σ²I) is better conditioned.
    let (e1, e2) = (Vec2::new(m01, big - m00), Vec2::new(big - m11, m01));
    let e = if e1.length_squared() >= e2.length_squared() { e1 } else { e2 };
    let e = e.try_normalize().unwrap_or(if m00 >= m11 { Vec2::X } else { Vec2::Y });
    // Each probe covers a 1/n-th of the major axis and all of the minor one: the box around
    // that rectangle, in level-0 texels.
    let along = s_max / n as f32;
    let ext = Vec2::new(
        ((e.x * along) * (e.x * along) + (e.y * s_min) * (e.y * s_min)).sqrt(),
        ((e.y * along) * (e.y * along) + (e.x * s_min) * (e.x * s_min)).sqrt(),
    );
    Shape::Ellipse(Footprint { n, axis: e * s_max, ext })
}

impl Texture {
    /// The anisotropic filter of the module documentation, at most `max_probes` (clamped to
    /// `1..=16`) trilinear probes along the footprint's major axis.
    pub fn anisotropic(
        &self,
        uv: Vec2,
        duv_dx: Vec2,
        duv_dy: Vec2,
        max_probes: u32,
        mode: impl Into<Wraps>,
    ) -> [f32; 4] {
        self.anisotropic_with(uv, duv_dx, duv_dy, max_probes, mode.into(), true)
    }

    /// [`Texture::anisotropic`], through the mask-addressed fast paths where they apply when
    /// `fast` (the tests compare both ways).
    #[inline(always)]
    pub(super) fn anisotropic_with(
        &self,
        uv: Vec2,
        duv_dx: Vec2,
        duv_dy: Vec2,
        max_probes: u32,
        mode: Wraps,
        fast: bool,
    ) -> [f32; 4] {
        let Some(base) = self.levels.first() else { return [0.0; 4] };
        let max_probes = max_probes.clamp(1, Sampler::MAX_ANISOTROPY);
        let (w, h) = (base.width as f32, base.height as f32);
        let f = match footprint(duv_dx, duv_dy, Vec2::new(w, h), max_probes) {
            Shape::Ellipse(f) => f,
            Shape::NonFinite => return self.trilinear(uv, self.lambda(duv_dx, duv_dy), mode),
            Shape::Empty => return self.area_mip(uv, Vec2::ZERO, mode),
        };
        let Some(plan) = self.area_plan(f.ext, mode, fast) else { return [0.0; 4] };
        let (n, step) = (f.n, 1.0 / f.n as f32);
        if n <= 1 {
            return plan.at(uv, mode).to_array();
        }
        if let Some(level) = plan.masked
            && plan.probe.small()
            && uv.x.abs() < 4_194_304.0
            && uv.y.abs() < 4_194_304.0
        {
            return probes_2x2_masked(level, &plan.probe, uv, f.axis, n, step).to_array();
        }
        // The whole axis (one pixel across) in uv units.
        let axis = Vec2::new(f.axis.x / w, f.axis.y / h);
        // Offsets are added to coordinates reduced by whole periods, so they keep their precision.
        let reduced = |c: f32, m: Wrap| if m == Wrap::Clamp { c } else { reduce(c, m) };
        let centre = Vec2::new(reduced(uv.x, mode.u), reduced(uv.y, mode.v));
        let mut acc = Vec4::ZERO;
        for k in 0..n {
            let o = (k as f32 + 0.5) / n as f32 - 0.5;
            acc += plan.at(centre + o * axis, mode);
        }
        (acc / n as f32).to_array()
    }

    /// One lookup of [`Texture::anisotropic_many`] through `chain` (`max_probes` in `1..=16`):
    /// the masked 2 × 2 probes where they apply, else the general path.
    #[inline(always)]
    pub(super) fn anisotropic_masked<'a>(
        &'a self,
        chain: &mut MaskedChain<'a>,
        l: Lookup,
        max_probes: u32,
    ) -> [f32; 4] {
        let mut fast = || {
            if !(l.uv.x.abs() < 4_194_304.0 && l.uv.y.abs() < 4_194_304.0) {
                return None;
            }
            let Shape::Ellipse(f) = footprint(l.dx, l.dy, chain.size, max_probes) else { return None };
            let k = ceil_log2(f.ext.x.max(f.ext.y)).min(chain.last);
            if k >= chain.count && !chain.resolve(self, k) {
                return None;
            }
            let (level, scale) = chain.levels[k];
            let probe = ProbeBox::new(f.ext * scale, scale);
            probe.small().then(|| probes_2x2_masked(level, &probe, l.uv, f.axis, f.n, 1.0 / f.n as f32))
        };
        match fast() {
            Some(c) => c.to_array(),
            None => self.anisotropic_with(l.uv, l.dx, l.dy, max_probes, Wraps::from(Wrap::Repeat), true),
        }
    }
}
