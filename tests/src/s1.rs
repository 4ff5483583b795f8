//! The S1 benchmark's ground truth and scoring (`../shared/peers/SCENES.md`, "S1 — grazing
//! plane").
//!
//! Takes a [`Variant`] (the check size) and an image size; gives the exact box-filtered mean of
//! the ideal checker over every pixel square ([`reference`]), the pixels lying entirely on the
//! plane ([`mask`]), their distance [`Band`]s ([`band`]), and the PSNR of an 8-bit image against
//! all three ([`score`]).
//!
//! **Conventions** (SCENES.md's): colours are 8-bit values as linear numbers, here as `f64` in
//! `0..=255`. Images are row-major, row 0 at the **top**. Pixel `(i, j)` covers NDC x in
//! `[2i/W − 1, 2(i+1)/W − 1]` and NDC y in `[1 − 2(j+1)/H, 1 − 2j/H]`. The camera is
//! gluLookAt from eye `(0, 1, 0)` pitched −10° (no roll or yaw) with gluPerspective fovy 60° and
//! aspect `W/H`, so a view ray through NDC `(x, y)` has the direction
//! `f + y·T·u + x·T·a·s` with `T = tan 30°`, `a = W/H`, `s = (1, 0, 0)`,
//! `f = (0, sin p, −cos p)` and `u = (0, cos p, sin p)` (`p = −10°`).
//!
//! **The ideal checker.** The texture has `u = x/10`, `v = z/10` and texel `(i, j)` (column
//! along s, row along t, row 0 at t = 0) is A when `⌊i/c⌋ + ⌊j/c⌋` is even. A check is therefore
//! `w = 10·c/1024` world units wide, and because a 1024-texel tile holds an even number of
//! checks, the repeated texture is the one infinite checker
//! `colour(x, z) = A if ⌊x/w⌋ + ⌊z/w⌋ is even, else B` on the quad `x, z ∈ [−500, 500]`.
//! Writing `s(t) = ±1` for the parity of `⌊t/w⌋`, it is `M + D·s(x)·s(z)` with `M = (A+B)/2` and
//! `D = (A−B)/2`, and the antiderivative of `s` is the triangle wave
//! `S(x) = w·(1 − |r − 1|)`, `r = (x/w) mod 2`.
//!
//! **The reference.** Along a screen row (fixed NDC y) the ground hit has constant `z` and
//! `x = nx·k(y)`, `k = T·a/q`, `q = −(sin p + y·T·cos p)`, `z = −(cos p − y·T·sin p)/q`. The
//! integral over a pixel's NDC x extent `[x₀, x₁]` is therefore closed-form:
//! `(1/k)·∫ colour dx` over the ground span `[x₀·k, x₁·k]`, clipped to `x ∈ [−500, 500]` (the
//! rest is sky). The integral over y
//! splits each pixel row at every y where `z` crosses a check boundary `m·w` or the far edge
//! `z = −500` (above it there is only sky) and takes 32 midpoint samples per piece; the check
//! parity of each piece comes from its index, not from evaluating `⌊z/w⌋`. The x edges are
//! shared between neighbouring pixels, so each sample evaluates `S` once per pixel edge.

use std::fmt;
use std::str::FromStr;

use rayon::prelude::*;

/// Colour A of the S1 checker (texel (0, 0)), 8-bit units.
pub const A: [f64; 3] = [240.0, 200.0, 60.0];
/// Colour B of the S1 checker, 8-bit units.
pub const B: [f64; 3] = [20.0, 40.0, 120.0];
/// The clear colour (sky), 8-bit units.
pub const SKY: [f64; 3] = [140.0, 170.0, 220.0];
/// Half the quad's side: the plane covers `x, z ∈ [−PLANE_HALF, PLANE_HALF]`.
pub const PLANE_HALF: f64 = 500.0;
/// World units per texture repeat (`u = x / TILE`, `v = z / TILE`).
pub const TILE: f64 = 10.0;
/// The texture's side in texels.
pub const TEX_SIZE: u32 = 1024;
/// Midpoint samples per piece of a pixel row, as SCENES.md prescribes.
pub const SAMPLES_PER_PIECE: usize = 32;
/// The benchmark's image size.
pub const WIDTH: u32 = 1024;
/// The benchmark's image height.
pub const HEIGHT: u32 = 768;

const PITCH_DEG: f64 = -10.0;
const FOVY_DEG: f64 = 60.0;
/// Pieces of one row handled by one parallel work item.
const PIECES_PER_ITEM: usize = 32;

/// The two S1 textures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variant {
    /// Checks of 64 texels (16 × 16 per tile; 0.625 world units).
    Coarse,
    /// Checks of 4 texels (256 × 256 per tile; 0.0390625 world units).
    Fine,
}

impl Variant {
    /// Both variants, coarse first.
    pub const ALL: [Variant; 2] = [Variant::Coarse, Variant::Fine];

    /// The check's side `c` in texels.
    pub fn check_texels(self) -> u32 {
        match self {
            Variant::Coarse => 64,
            Variant::Fine => 4,
        }
    }

    /// Checks along each side of the 1024-texel tile (the `checks` of a Tessel checker map).
    pub fn checks_per_tile(self) -> u32 {
        TEX_SIZE / self.check_texels()
    }

    /// The check's side in world units, `10·c/1024`.
    pub fn check_world(self) -> f64 {
        TILE * f64::from(self.check_texels()) / f64::from(TEX_SIZE)
    }

    /// The lower-case name used in file and scene names (`coarse`, `fine`).
    pub fn name(self) -> &'static str {
        match self {
            Variant::Coarse => "coarse",
            Variant::Fine => "fine",
        }
    }

    /// The variant's ideal checker with the benchmark's colours.
    pub fn checker(self) -> Checker {
        Checker { check: self.check_world(), a: A, b: B }
    }
}

impl fmt::Display for Variant {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Variant {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "coarse" => Ok(Variant::Coarse),
            "fine" => Ok(Variant::Fine),
            other => Err(format!("unknown S1 variant {other:?} (expected coarse or fine)")),
        }
    }
}

/// An ideal checker on the plane: `a` where `⌊x/check⌋ + ⌊z/check⌋` is even, else `b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checker {
    /// Side of one check in world units: greater than 0, and not so small that the quad holds
    /// more checks than can be integrated (the work grows as `1000 / check` pieces per column;
    /// S1's smallest is 0.0390625).
    pub check: f64,
    /// Colour of the even checks (the one at the origin's +x, +z corner), 8-bit units.
    pub a: [f64; 3],
    /// Colour of the odd checks, 8-bit units.
    pub b: [f64; 3],
}

impl Checker {
    /// The colour at ground point `(x, z)` (ignoring the quad's extent).
    pub fn colour(&self, x: f64, z: f64) -> [f64; 3] {
        let parity = ((x / self.check).floor() + (z / self.check).floor()).rem_euclid(2.0);
        if parity == 0.0 { self.a } else { self.b }
    }
}

/// The triangle wave `1 − |r − 1|`, `r = y mod 2` (the integral from 0 to `y` of the unit
/// square wave that is +1 on `[0, 1)` and −1 on `[1, 2)`), as `|y − 2·round(y/2)|`.
///
/// It runs once per pixel edge per sample, so it avoids library calls (`f64::rem_euclid`, and
/// `f64::round` without SSE4.1): rounding to nearest is the classic `(h + 1.5·2⁵²) − 1.5·2⁵²`,
/// exact for `|h| < 2⁵¹`. Ties do not matter, as both neighbours give `|y − 2m| = 1`.
#[inline]
fn triangle(y: f64) -> f64 {
    const ROUND: f64 = 6_755_399_441_055_744.0; // 1.5 · 2⁵²
    let half = 0.5 * y;
    let nearest = (half + ROUND) - ROUND;
    (y - 2.0 * nearest).abs()
}

/// The S1 camera over a `width` × `height` window: ray–ground geometry in closed form.
#[derive(Debug, Clone, Copy)]
struct View {
    /// `T = tan(fovy / 2)`.
    t: f64,
    /// `W / H`.
    aspect: f64,
    sin_p: f64,
    cos_p: f64,
    width: usize,
    height: usize,
}

impl View {
    fn new(width: u32, height: u32) -> Self {
        let (sin_p, cos_p) = PITCH_DEG.to_radians().sin_cos();
        View {
            t: (FOVY_DEG.to_radians() / 2.0).tan(),
            aspect: f64::from(width) / f64::from(height.max(1)),
            sin_p,
            cos_p,
            width: width as usize,
            height: height as usize,
        }
    }

    /// `q = −d_y` of the ray through NDC y; the ray hits the ground iff `q > 0`.
    fn q(&self, ny: f64) -> f64 {
        -(self.sin_p + ny * self.t * self.cos_p)
    }

    /// `x = nx · k(ny)` along the row at NDC y (`q > 0`).
    fn k(&self, ny: f64) -> f64 {
        self.t * self.aspect / self.q(ny)
    }

    /// The ground hit's `z` along the row at NDC y (`q > 0`).
    fn z(&self, ny: f64) -> f64 {
        -(self.cos_p - ny * self.t * self.sin_p) / self.q(ny)
    }

    /// The NDC y whose ground hit has this `z` (the inverse of [`View::z`]).
    fn ny_of_z(&self, z: f64) -> f64 {
        (self.cos_p - z * self.sin_p) / (self.t * (self.sin_p + z * self.cos_p))
    }

    /// NDC y of the far edge `z = −500`: the plane is seen exactly below it.
    fn ny_far(&self) -> f64 {
        self.ny_of_z(-PLANE_HALF)
    }

    /// NDC y extent `(bottom, top)` of pixel row `j` (row 0 at the top).
    fn row(&self, j: usize) -> (f64, f64) {
        let h = self.height as f64;
        (1.0 - 2.0 * (j as f64 + 1.0) / h, 1.0 - 2.0 * j as f64 / h)
    }

    /// NDC x of pixel edge `i` (0..=W).
    fn edge_x(&self, i: usize) -> f64 {
        2.0 * i as f64 / self.width as f64 - 1.0
    }

    /// The ground hit `(x, z)` through NDC `(nx, ny)`, if the ray hits the plane `y = 0` (the
    /// quad's extent is not checked).
    fn hit(&self, nx: f64, ny: f64) -> Option<(f64, f64)> {
        (self.q(ny) > 0.0).then(|| (nx * self.k(ny), self.z(ny)))
    }
}

/// Where the ray through pixel coordinates `(px, py)` (in pixels, x right, y down from the top
/// left corner, so pixel `(i, j)`'s centre is `(i + ½, j + ½)`) of a `width` × `height` S1 image
/// meets the plane `y = 0`, as `(x, z)`; `None` if it misses (at or above the horizon). The
/// quad's extent is not checked.
pub fn ground_hit(width: u32, height: u32, px: f64, py: f64) -> Option<(f64, f64)> {
    let view = View::new(width, height);
    let nx = 2.0 * px / f64::from(width.max(1)) - 1.0;
    let ny = 1.0 - 2.0 * py / f64::from(height.max(1));
    view.hit(nx, ny)
}

/// The S1 reference of `variant` at `width` × `height`: the exact box-filtered mean of the ideal
/// checker over each pixel square, row-major from the top, in 8-bit units (see the module
/// documentation). Pixels with no plane are the sky colour; partly covered ones mix the two.
pub fn reference(variant: Variant, width: u32, height: u32) -> Vec<[f64; 3]> {
    reference_for(&variant.checker(), width, height, SAMPLES_PER_PIECE)
}

/// [`reference`] for any checker and any number of midpoint samples per piece (at least 1).
pub fn reference_for(checker: &Checker, width: u32, height: u32, samples_per_piece: usize) -> Vec<[f64; 3]> {
    let view = View::new(width, height);
    let (w, h) = (view.width, view.height);
    if w == 0 || h == 0 {
        return Vec::new();
    }
    let samples = samples_per_piece.max(1);
    // Every row's pieces, then fixed-size groups of them as independent work items, so the one
    // row beside the far edge (thousands of pieces for the fine checks) is spread over threads.
    // Each item's sums are kept and added in order: the result does not depend on scheduling.
    let pieces: Vec<Vec<Piece>> = (0..h).into_par_iter().map(|j| row_pieces(&view, checker, j)).collect();
    let items: Vec<(usize, &[Piece])> =
        pieces.iter().enumerate().flat_map(|(j, p)| p.chunks(PIECES_PER_ITEM).map(move |c| (j, c))).collect();
    let sums: Vec<RowSums> =
        items.par_iter().map(|&(_, chunk)| integrate(&view, checker, chunk, samples)).collect();

    let mut rows: Vec<RowSums> = (0..h).map(|_| RowSums::new(w)).collect();
    for (&(j, _), s) in items.iter().zip(&sums) {
        rows[j].add(s);
    }
    let m: [f64; 3] = std::array::from_fn(|c| 0.5 * (checker.a[c] + checker.b[c]));
    let d: [f64; 3] = std::array::from_fn(|c| 0.5 * (checker.a[c] - checker.b[c]));
    let pixel_area = (2.0 / w as f64) * (2.0 / h as f64);
    let mut out = Vec::with_capacity(w * h);
    for row in &rows {
        for i in 0..w {
            // on: the pixel's area on the plane; wave: ∬ s(x)·s(z) over it (NDC units).
            let (on, wave) = (row.on[i], row.wave[i]);
            let sky = (pixel_area - on).max(0.0);
            out.push(std::array::from_fn(|c| (m[c] * on + d[c] * wave + SKY[c] * sky) / pixel_area));
        }
    }
    out
}

/// One piece of a pixel row: NDC y from `lo` to `hi`, with `s(z) = sign` throughout.
#[derive(Debug, Clone, Copy)]
struct Piece {
    lo: f64,
    hi: f64,
    sign: f64,
}

/// Per-pixel sums over some pieces of one row, in NDC area units.
struct RowSums {
    /// `∬ [on the quad]`.
    on: Vec<f64>,
    /// `∬ [on the quad] · s(x) · s(z)`.
    wave: Vec<f64>,
}

impl RowSums {
    fn new(w: usize) -> Self {
        RowSums { on: vec![0.0; w], wave: vec![0.0; w] }
    }

    fn add(&mut self, other: &RowSums) {
        for (a, b) in self.on.iter_mut().zip(&other.on) {
            *a += b;
        }
        for (a, b) in self.wave.iter_mut().zip(&other.wave) {
            *a += b;
        }
    }
}

/// Splits the plane part of row `j` at every check boundary in z (the far edge bounds it).
fn row_pieces(view: &View, checker: &Checker, j: usize) -> Vec<Piece> {
    let (lo, hi) = view.row(j);
    let top = hi.min(view.ny_far());
    if top <= lo || view.q(top) <= 0.0 {
        return Vec::new();
    }
    let w = checker.check;
    let (z_lo, z_top) = (view.z(lo), view.z(top));
    // z decreases as NDC y rises. The check just below z_lo has index n = ⌈z_lo/w⌉ − 1; its
    // lower boundary n·w is the next split.
    let mut n = (z_lo / w).ceil() - 1.0;
    let mut pieces = Vec::new();
    let mut a = lo;
    loop {
        let boundary = n * w;
        let (b, last) =
            if boundary > z_top { (view.ny_of_z(boundary).clamp(a, top), false) } else { (top, true) };
        if b > a {
            let sign = if n.rem_euclid(2.0) == 0.0 { 1.0 } else { -1.0 };
            pieces.push(Piece { lo: a, hi: b, sign });
        }
        if last {
            break;
        }
        a = b;
        n -= 1.0;
    }
    pieces
}

/// Midpoint-rule sums of the closed-form x integrals over `pieces`.
fn integrate(view: &View, checker: &Checker, pieces: &[Piece], samples: usize) -> RowSums {
    let w = view.width;
    let mut sums = RowSums::new(w);
    let edges: Vec<f64> = (0..=w).map(|i| view.edge_x(i)).collect();
    let mut xs = vec![0.0; w + 1];
    let mut waves = vec![0.0; w + 1];
    let inv_check = 1.0 / checker.check;
    let pixel_width = 2.0 / w as f64;
    // The on-plane area of unclipped samples is the same for every pixel: summed once.
    let mut on_unclipped = 0.0;
    for piece in pieces {
        let step = (piece.hi - piece.lo) / samples as f64;
        for s in 0..samples {
            let ny = piece.lo + (s as f64 + 0.5) * step;
            let k = view.k(ny);
            // ∫ dnx over a pixel = (1/k) ∫ dx over its (clipped) ground span; S = check·triangle.
            let weight = step / k;
            let wave_weight = weight * piece.sign * checker.check;
            // |nx| ≤ 1, so the quad's sides clip the row only when k > 500.
            if k > PLANE_HALF {
                for ((x, wave), &e) in xs.iter_mut().zip(waves.iter_mut()).zip(&edges) {
                    *x = (e * k).clamp(-PLANE_HALF, PLANE_HALF);
                    *wave = triangle(*x * inv_check);
                }
                for i in 0..w {
                    sums.on[i] += weight * (xs[i + 1] - xs[i]);
                    sums.wave[i] += wave_weight * (waves[i + 1] - waves[i]);
                }
            } else {
                let k_checks = k * inv_check;
                for (wave, &e) in waves.iter_mut().zip(&edges) {
                    *wave = triangle(e * k_checks);
                }
                on_unclipped += step * pixel_width;
                for (acc, pair) in sums.wave.iter_mut().zip(waves.windows(2)) {
                    *acc += wave_weight * (pair[1] - pair[0]);
                }
            }
        }
    }
    for on in &mut sums.on {
        *on += on_unclipped;
    }
    sums
}

/// The pixels lying entirely on the plane (row-major from the top): the whole pixel square is
/// below the far edge `z = −500`, and its ground span stays within `|x| ≤ 500`. 510 976 px at
/// 1024 × 768.
pub fn mask(width: u32, height: u32) -> Vec<bool> {
    let view = View::new(width, height);
    let ny_far = view.ny_far();
    let mut out = Vec::with_capacity(view.width * view.height);
    for j in 0..view.height {
        let (_, hi) = view.row(j);
        let row_on = hi <= ny_far && view.q(hi) > 0.0;
        for i in 0..view.width {
            let reach = view.edge_x(i).abs().max(view.edge_x(i + 1).abs());
            out.push(row_on && reach * view.k(hi) <= PLANE_HALF);
        }
    }
    out
}

/// A distance band of the S1 scoring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Band {
    /// Ground distance below 4 units.
    Near,
    /// Ground distance from 4 to 32 units.
    Mid,
    /// Ground distance of 32 units or more.
    Far,
}

/// The distance band of every pixel (row-major from the top), from its centre's ground hit.
///
/// The distance is the one the peer's band counts (345 088 / 146 432 / 19 456 px at
/// 1024 × 768, SCENES.md) imply: `−z`, the hit's distance from the camera's foot point *along
/// the ground direction of view*, constant along a row. (The Euclidean `√(x² + z²)` gives
/// 329 564 / 160 006 / 21 406 instead.) Pixels whose centre misses the ground are [`Band::Far`];
/// only masked pixels are scored anyway.
pub fn band(width: u32, height: u32) -> Vec<Band> {
    let view = View::new(width, height);
    let mut out = Vec::with_capacity(view.width * view.height);
    for j in 0..view.height {
        let (lo, hi) = view.row(j);
        let ny = 0.5 * (lo + hi);
        let b = if view.q(ny) > 0.0 {
            let d = -view.z(ny);
            if d < 4.0 {
                Band::Near
            } else if d < 32.0 {
                Band::Mid
            } else {
                Band::Far
            }
        } else {
            Band::Far
        };
        out.extend(std::iter::repeat_n(b, view.width));
    }
    out
}

/// PSNR in dB of an image against the reference: over the masked pixels, and per band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// All masked pixels.
    pub whole: f64,
    /// Masked pixels of [`Band::Near`].
    pub near: f64,
    /// Masked pixels of [`Band::Mid`].
    pub mid: f64,
    /// Masked pixels of [`Band::Far`].
    pub far: f64,
}

/// Why an image cannot be scored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SizeMismatch {
    /// Pixels in the image.
    pub image: usize,
    /// Pixels in the reference, the mask and the bands (if they agree).
    pub reference: usize,
}

impl fmt::Display for SizeMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "image has {} pixels but the reference {}", self.image, self.reference)
    }
}

impl std::error::Error for SizeMismatch {}

/// Scores `image` (8-bit RGB, row-major from the top, as a PNG stores it) against `reference`:
/// `PSNR = 10·log10(255² / MSE)`, the MSE over all 3 channels of the pixels where `mask` is
/// true, for all of them and for each [`Band`]. A PSNR is infinite when the error is 0 and NaN
/// when no pixel is in its set. All four slices must have the same length.
pub fn score(
    image: &[[u8; 3]],
    reference: &[[f64; 3]],
    mask: &[bool],
    bands: &[Band],
) -> Result<Score, SizeMismatch> {
    let n = reference.len();
    if image.len() != n || mask.len() != n || bands.len() != n {
        return Err(SizeMismatch { image: image.len(), reference: n });
    }
    // (sum of squared errors, channel values) for whole, near, mid, far.
    let mut acc = [(0.0f64, 0usize); 4];
    for (((px, r), &m), &b) in image.iter().zip(reference).zip(mask).zip(bands) {
        if !m {
            continue;
        }
        let se: f64 = (0..3).map(|c| (f64::from(px[c]) - r[c]).powi(2)).sum();
        let slot = match b {
            Band::Near => 1,
            Band::Mid => 2,
            Band::Far => 3,
        };
        for k in [0, slot] {
            acc[k].0 += se;
            acc[k].1 += 3;
        }
    }
    let psnr = |(se, count): (f64, usize)| {
        if count == 0 {
            f64::NAN
        } else {
            let mse = se / count as f64;
            if mse == 0.0 { f64::INFINITY } else { 10.0 * (255.0f64 * 255.0 / mse).log10() }
        }
    };
    Ok(Score { whole: psnr(acc[0]), near: psnr(acc[1]), mid: psnr(acc[2]), far: psnr(acc[3]) })
}

/// [`score`] for an `image::RgbImage`, computing the reference, mask and bands at its size.
pub fn score_rgb_image(variant: Variant, img: &image::RgbImage) -> Result<Score, SizeMismatch> {
    let (w, h) = img.dimensions();
    let pixels: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    score(&pixels, &reference(variant, w, h), &mask(w, h), &band(w, h))
}
