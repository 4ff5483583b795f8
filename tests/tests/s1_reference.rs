//! The S1 reference itself (`tessel_tests::s1`): the mask and band counts SCENES.md gives, its
//! convergence to brute-force supersampling through an independent camera (the core's
//! gluLookAt/gluPerspective matrices, unprojected), its agreement with itself at 4× the samples,
//! a flat checker, and the scoring arithmetic.

use glam::{DMat4, DVec3, DVec4};
use tessel_core::geometry::camera;
use tessel_tests::s1::{self, Band, Checker, Variant};

/// The test size: a quarter of the benchmark's per axis.
const W: u32 = 256;
const H: u32 = 192;

#[test]
fn mask_and_bands_have_the_peer_counts_at_1024x768() {
    let mask = s1::mask(s1::WIDTH, s1::HEIGHT);
    let bands = s1::band(s1::WIDTH, s1::HEIGHT);
    assert_eq!(mask.len(), 1024 * 768);
    assert_eq!(mask.iter().filter(|&&m| m).count(), 510_976);
    // Whole rows: 269..=767 (the far edge lies in row 268, the horizon in row 266).
    for (j, row) in mask.chunks(1024).enumerate() {
        assert!(row.iter().all(|&m| m == (j >= 269)), "row {j}");
    }
    let count = |b: Band| mask.iter().zip(&bands).filter(|&(&m, &x)| m && x == b).count();
    assert_eq!(count(Band::Near), 345_088);
    assert_eq!(count(Band::Mid), 146_432);
    assert_eq!(count(Band::Far), 19_456);
}

/// An independent pinhole: the core's f64 matrices, inverted, and a ray–plane intersection.
struct Pinhole {
    eye: DVec3,
    inv_view_proj: DMat4,
}

impl Pinhole {
    fn new(width: u32, height: u32) -> Self {
        let eye = DVec3::new(0.0, 1.0, 0.0);
        let p = (-10.0f64).to_radians();
        let target = DVec3::new(0.0, 1.0 + p.sin(), -p.cos());
        let view = camera::look_at(eye, target, DVec3::Y).expect("a valid camera");
        let proj = camera::perspective(60.0, f64::from(width) / f64::from(height), 0.1, 1000.0);
        Pinhole { eye, inv_view_proj: (proj * view).inverse() }
    }

    /// The colour seen through NDC (nx, ny).
    fn colour(&self, checker: &Checker, nx: f64, ny: f64) -> [f64; 3] {
        let near = self.inv_view_proj * DVec4::new(nx, ny, -1.0, 1.0);
        let d = near.truncate() / near.w - self.eye;
        if d.y >= 0.0 {
            return s1::SKY;
        }
        let t = -self.eye.y / d.y;
        let (x, z) = (self.eye.x + t * d.x, self.eye.z + t * d.z);
        if x.abs() <= 500.0 && z.abs() <= 500.0 { checker.colour(x, z) } else { s1::SKY }
    }

    /// The mean of `sx` × `sy` stratified midpoint samples over pixel (i, j) of a W × H image.
    fn pixel(&self, checker: &Checker, i: u32, j: u32, sx: u32, sy: u32) -> [f64; 3] {
        let mut sum = [0.0; 3];
        for b in 0..sy {
            let py = f64::from(j) + (f64::from(b) + 0.5) / f64::from(sy);
            let ny = 1.0 - 2.0 * py / f64::from(H);
            for a in 0..sx {
                let px = f64::from(i) + (f64::from(a) + 0.5) / f64::from(sx);
                let c = self.colour(checker, 2.0 * px / f64::from(W) - 1.0, ny);
                for k in 0..3 {
                    sum[k] += c[k];
                }
            }
        }
        let n = f64::from(sx * sy);
        sum.map(|s| s / n)
    }
}

fn max_diff(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max)
}

/// Brute force on every `stride`-th pixel of `rows`, `sx` × `sy` samples each: the largest
/// channel difference from the reference.
fn brute_force_error(variant: Variant, reference: &[[f64; 3]], rows: &[u32], sx: u32, sy: u32) -> f64 {
    let pin = Pinhole::new(W, H);
    let checker = variant.checker();
    let mut worst: f64 = 0.0;
    for &j in rows {
        for i in (3..W).step_by(32) {
            let brute = pin.pixel(&checker, i, j, sx, sy);
            let e = max_diff(brute, reference[(j * W + i) as usize]);
            worst = worst.max(e);
        }
    }
    worst
}

#[test]
fn reference_converges_to_brute_force_supersampling() {
    let mask = s1::mask(W, H);
    let first = (0..H).find(|&j| mask[(j * W) as usize]).expect("some rows on the plane");
    assert_eq!(first, 68, "the far edge lies in row 67 at 256 × 192");
    // Edges of constant z are horizontal on screen, so a stratified brute force errs most along
    // y: 2048 rows of samples (16 384 beside the horizon, where a pixel spans hundreds of checks
    // in z) against 64 columns. Measured: at most 0.05 LSB off; 64 × 64 would be 1.5 LSB off
    // wherever one check edge crosses a pixel.
    for variant in Variant::ALL {
        let reference = s1::reference(variant, W, H);
        let near = brute_force_error(variant, &reference, &[H - 1, H - 8], 64, 2048);
        let middle = brute_force_error(variant, &reference, &[110, 130], 64, 2048);
        let horizon = brute_force_error(variant, &reference, &[first], 64, 16384);
        eprintln!(
            "{variant}: max |brute − reference| near {near:.3}, middle {middle:.3}, horizon {horizon:.3}"
        );
        assert!(near < 0.25 && middle < 0.25 && horizon < 0.25, "{variant}: {near} {middle} {horizon}");
    }
}

#[test]
fn four_times_the_samples_change_little() {
    let mask = s1::mask(W, H);
    for variant in Variant::ALL {
        let a = s1::reference(variant, W, H);
        let b = s1::reference_for(&variant.checker(), W, H, 4 * s1::SAMPLES_PER_PIECE);
        let (mut se, mut n, mut worst) = (0.0, 0, 0.0f64);
        for ((p, q), &m) in a.iter().zip(&b).zip(&mask) {
            if m {
                for k in 0..3 {
                    se += (p[k] - q[k]).powi(2);
                    n += 1;
                }
                worst = worst.max(max_diff(*p, *q));
            }
        }
        let rmse = (se / f64::from(n)).sqrt();
        eprintln!("{variant}: 32 vs 128 samples per piece: RMSE {rmse:.4}, max {worst:.3}");
        assert!(rmse < 0.03 && worst < 0.5, "{variant}: RMSE {rmse}, max {worst}");
    }
}

#[test]
fn a_flat_checker_gives_its_colour_everywhere_on_the_mask() {
    let mask = s1::mask(W, H);
    for variant in Variant::ALL {
        let flat = Checker { a: s1::A, b: s1::A, ..variant.checker() };
        let reference = s1::reference_for(&flat, W, H, s1::SAMPLES_PER_PIECE);
        for (p, &m) in reference.iter().zip(&mask) {
            if m {
                assert!(max_diff(*p, s1::A) < 1e-9, "{variant}: {p:?}");
            }
        }
        // Above the horizon there is only sky.
        assert!(reference[..(60 * W) as usize].iter().all(|p| max_diff(*p, s1::SKY) < 1e-9));
    }
}

#[test]
fn rows_straddling_the_far_edge_mix_plane_and_sky() {
    // Row 67 holds the far edge: its pixels are partly sky, partly a flat plane.
    let flat = Checker { check: 0.625, a: [0.0; 3], b: [0.0; 3] };
    let reference = s1::reference_for(&flat, W, H, s1::SAMPLES_PER_PIECE);
    let p = reference[(67 * W + W / 2) as usize];
    // The sky fraction is the part of the row above the far edge (row ≈ 67.02), projected here
    // through the core's matrices.
    let pin = Pinhole::new(W, H);
    let clip = pin.inv_view_proj.inverse() * DVec4::new(0.0, 0.0, -500.0, 1.0);
    let far_row = (1.0 - clip.y / clip.w) * f64::from(H) / 2.0;
    assert!((67.0..67.1).contains(&far_row), "{far_row}");
    let sky_fraction = far_row - 67.0;
    for k in 0..3 {
        assert!((p[k] - s1::SKY[k] * sky_fraction).abs() < 1e-6, "{p:?} vs {sky_fraction}");
    }
}

#[test]
fn scoring_arithmetic() {
    let reference = s1::reference(Variant::Coarse, W, H);
    let (mask, bands) = (s1::mask(W, H), s1::band(W, H));
    // The exactly rounded reference: at least 10·log10(255² · 12) ≈ 58.9 dB (uniform rounding
    // errors), more where whole pixels lie inside one check and round without error.
    let rounded: Vec<[u8; 3]> = reference.iter().map(|p| p.map(|c| c.round() as u8)).collect();
    let s = s1::score(&rounded, &reference, &mask, &bands).expect("sizes agree");
    for psnr in [s.whole, s.near, s.mid, s.far] {
        assert!((58.0..80.0).contains(&psnr), "{s:?}");
    }
    // A uniform error of 5 in every channel: 10·log10(255² / 25).
    let off: Vec<[u8; 3]> = reference.iter().map(|p| p.map(|c| c.round() as u8)).collect();
    let exact: Vec<[f64; 3]> = off.iter().map(|p| p.map(|c| f64::from(c) + 5.0)).collect();
    let s = s1::score(&off, &exact, &mask, &bands).expect("sizes agree");
    let want = 10.0 * (255.0f64 * 255.0 / 25.0).log10();
    for psnr in [s.whole, s.near, s.mid, s.far] {
        assert!((psnr - want).abs() < 1e-9, "{s:?}");
    }
    // Exact equality is infinite; an empty band is NaN; sizes must agree.
    let ints: Vec<[f64; 3]> = off.iter().map(|p| p.map(f64::from)).collect();
    assert_eq!(s1::score(&off, &ints, &mask, &bands).map(|s| s.whole), Ok(f64::INFINITY));
    let near_only = vec![Band::Near; bands.len()];
    assert!(s1::score(&off, &ints, &mask, &near_only).expect("sizes agree").far.is_nan());
    assert!(s1::score(&off[1..], &ints, &mask, &bands).is_err());
}
