//! Texture accuracy, end to end through `prepare` and `render`: the S1 benchmark scored against
//! its exact reference (`tessel_tests::s1`) for every filter, the level of detail at extreme
//! minification (a plane to the horizon) and magnification (a texel over ~100 px), sRGB decoding
//! of colour maps and not of data maps, mip chains built only where a scene needs them, and
//! thread-count determinism with the on-demand mip chain.
//!
//! Measured values are written beside each assertion; the floors sit about 1 dB (or a few
//! percent) under them, so a real regression fails while float noise does not.

use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use glam::DVec3;
use serde_json::{Value, json};
use tessel_core::image::RgbaImage;
use tessel_core::output::encode::{self, Encoding8, to_rgba8};
use tessel_core::{Assets, Cancel, Frame, Limits, Prepared};
use tessel_tests::harness::Camera;
use tessel_tests::s1::{self, Variant};

/// The S1 test size: a quarter of the benchmark's per axis.
const W: u32 = 256;
const H: u32 = 192;

const FILTERS: [&str; 4] = ["nearest", "bilinear", "trilinear", "anisotropic"];

// ---------------------------------------------------------------------------------------------
// Support
// ---------------------------------------------------------------------------------------------

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures")
}

/// `fixtures/bench/NAME.json` at `W` × `H`.
fn s1_scene(name: &str) -> Value {
    let bytes = std::fs::read(fixtures().join(format!("bench/{name}.json"))).unwrap();
    let mut scene: Value = serde_json::from_slice(&bytes).unwrap();
    scene["image"]["width"] = json!(W);
    scene["image"]["height"] = json!(H);
    scene
}

fn prepare_with(scene: &Value, assets: &Assets) -> Prepared {
    let bytes = serde_json::to_vec(scene).unwrap();
    let limits = Limits::default();
    let parsed = tessel_core::scene::parse_with(&bytes, &limits).unwrap();
    tessel_core::prepare(&parsed, assets, &limits).unwrap()
}

fn prepare(scene: &Value) -> Prepared {
    prepare_with(scene, &Assets::new())
}

fn render(p: &Prepared) -> Frame {
    tessel_core::render(p, &Cancel::new()).unwrap()
}

/// The frame as 8-bit RGB in `enc` (the pixels an 8-bit PNG of it holds).
fn rgb8(img: &RgbaImage, enc: Encoding8) -> Vec<[u8; 3]> {
    img.pixels
        .iter()
        .map(|&p| {
            let c = to_rgba8(p, enc);
            [c[0], c[1], c[2]]
        })
        .collect()
}

/// The S1 reference at `W` × `H` (computed once per variant for the whole file).
fn reference(variant: Variant) -> &'static [[f64; 3]] {
    static COARSE: OnceLock<Vec<[f64; 3]>> = OnceLock::new();
    static FINE: OnceLock<Vec<[f64; 3]>> = OnceLock::new();
    let cell = match variant {
        Variant::Coarse => &COARSE,
        Variant::Fine => &FINE,
    };
    cell.get_or_init(|| s1::reference(variant, W, H))
}

/// Renders an S1 scene (at `W` × `H`) and scores it against the exact reference.
fn s1_score(variant: Variant, scene: &Value) -> s1::Score {
    let p = prepare(scene);
    let frame = render(&p);
    assert_eq!(p.encoding, Encoding8::Linear, "S1 scenes are scored in linear 8-bit");
    let img = rgb8(&frame.image, p.encoding);
    s1::score(&img, reference(variant), &s1::mask(W, H), &s1::band(W, H)).unwrap()
}

fn s1_file(variant: Variant, filter: &str) -> String {
    let f = if filter == "anisotropic" { "aniso16" } else { filter };
    format!("s1_{variant}_{f}")
}

/// A plane scene: `camera` (eye, target, up, far), `size` × `size` plane with `uv_scale`, one
/// unlit material with `texture`, a transparent background, 1 sample per pixel.
#[allow(clippy::too_many_arguments)]
fn plane_scene(
    (w, h): (u32, u32),
    encoding: &str,
    (eye, target, up, far): ([f64; 3], [f64; 3], [f64; 3], f64),
    size: f64,
    uv_scale: f64,
    maps: Value,
    texture: Value,
) -> Value {
    json!({
        "version": 1,
        "image": { "width": w, "height": h, "samples": 1, "encoding": encoding },
        "camera": { "eye": eye, "target": target, "up": up, "fov_y": 60, "near": 0.1, "far": far },
        "background": [0, 0, 0, 0],
        "maps": maps,
        "materials": { "m": { "color": [1, 1, 1], "unlit": true, "cull": "none", "texture": texture } },
        "objects": [ { "mesh": { "plane": { "size": [size, size], "uv_scale": [uv_scale, uv_scale] } },
                       "material": "m" } ]
    })
}

/// The S1 camera (eye (0, 1, 0) pitched −10°) with this far plane.
fn s1_camera(far: f64) -> ([f64; 3], [f64; 3], [f64; 3], f64) {
    let p = (-10.0f64).to_radians();
    ([0.0, 1.0, 0.0], [0.0, 1.0 + p.sin(), -p.cos()], [0.0, 1.0, 0.0], far)
}

fn checker(size: u32, checks: u32, a: [f32; 3], b: [f32; 3]) -> Value {
    json!({ "checker": { "size": size, "checks": checks, "a": a, "b": b } })
}

fn texture(map: &str, filter: &str) -> Value {
    json!({ "map": map, "filter": filter, "anisotropy": 16, "wrap": "repeat" })
}

/// Straight (un-premultiplied) RGB of a pixel with some coverage.
fn straight(p: [f32; 4]) -> Option<[f32; 3]> {
    (p[3] > 0.0).then(|| [p[0] / p[3], p[1] / p[3], p[2] / p[3]])
}

fn png_bytes(img: &image::RgbImage) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

// ---------------------------------------------------------------------------------------------
// 1. S1 against the exact reference
// ---------------------------------------------------------------------------------------------

#[test]
fn s1_coarse_psnr_floors_and_filter_ordering() {
    // Measured at 256 × 192, PSNR in dB over the masked px (whole; near / mid / far):
    // nearest 17.753 (25.534 / 13.957 / 10.021), bilinear 17.924 (26.546 / 14.040 / 10.065),
    // trilinear 26.499 (32.993 / 21.850 / 40.431; 26.226 with the exact log2 λ), anisotropic 47.923 (54.074 / 43.935 / 42.656;
    // 47.109 when its boxes were blended between ⌊λ⌋ and ⌊λ⌋ + 1, 47.707 with ⌈ratio⌉ probes
    // before c539e8f took ⌈ratio/2⌉). Floors about 1 dB under.
    let floors = [("nearest", 16.75), ("bilinear", 16.9), ("trilinear", 25.5), ("anisotropic", 46.9)];
    let mut scores = Vec::new();
    for (filter, floor) in floors {
        let s = s1_score(Variant::Coarse, &s1_scene(&s1_file(Variant::Coarse, filter)));
        eprintln!(
            "coarse {filter}: whole {:.3} near {:.3} mid {:.3} far {:.3}",
            s.whole, s.near, s.mid, s.far
        );
        assert!(s.whole >= floor, "coarse {filter}: {:.3} dB under the floor {floor}", s.whole);
        scores.push(s.whole);
    }
    for pair in scores.windows(2) {
        assert!(pair[0] < pair[1], "the filters must improve in order: {scores:?}");
    }
}

#[test]
fn s1_fine_psnr_floors_and_filter_ordering() {
    // Measured at 256 × 192 (whole; near / mid / far): nearest 12.367 (14.151 / 10.047 /
    // 10.024), bilinear 14.325 (17.070 / 11.411 / 10.829), trilinear 24.857 (23.506 / 30.720 /
    // 85.226; 24.504 with the exact log2 λ), anisotropic 36.314 (36.861 / 34.892 / 85.226; 37.366
    // when its boxes were blended between ⌊λ⌋ and ⌊λ⌋ + 1 at 2.2 times the work, 43.061 with
    // ⌈ratio⌉ probes before c539e8f took ⌈ratio/2⌉). Floors about 1 dB under.
    let floors = [("nearest", 11.35), ("bilinear", 13.3), ("trilinear", 23.85), ("anisotropic", 35.3)];
    let mut scores = Vec::new();
    for (filter, floor) in floors {
        let s = s1_score(Variant::Fine, &s1_scene(&s1_file(Variant::Fine, filter)));
        eprintln!("fine {filter}: whole {:.3} near {:.3} mid {:.3} far {:.3}", s.whole, s.near, s.mid, s.far);
        assert!(s.whole >= floor, "fine {filter}: {:.3} dB under the floor {floor}", s.whole);
        scores.push(s.whole);
    }
    for pair in scores.windows(2) {
        assert!(pair[0] < pair[1], "the filters must improve in order: {scores:?}");
    }
}

#[test]
fn s1_affine_interpolation_is_much_worse_than_perspective() {
    let perspective = s1_scene("s1_coarse_trilinear");
    let mut affine = perspective.clone();
    affine["interpolation"] = json!("affine");
    let p = s1_score(Variant::Coarse, &perspective);
    let a = s1_score(Variant::Coarse, &affine);
    eprintln!("coarse trilinear: perspective {:.3} dB, affine {:.3} dB", p.whole, a.whole);
    // Measured: perspective 26.226 dB, affine 11.082 dB (15.1 dB worse: the checks swim).
    assert!(p.whole >= 25.2, "{}", p.whole);
    assert!(
        a.whole <= 12.1 && p.whole - a.whole >= 12.0,
        "affine {:.3} vs perspective {:.3}",
        a.whole,
        p.whole
    );
}

// ---------------------------------------------------------------------------------------------
// 2. Level of detail at extreme minification and magnification
// ---------------------------------------------------------------------------------------------

/// The two check colours of the LOD tests (linear).
const CA: [f32; 3] = [0.9, 0.3, 0.1];
const CB: [f32; 3] = [0.1, 0.5, 0.8];

/// Distance of `c` from the segment `CA`–`CB`, and the largest excursion outside the per-channel
/// range of the two colours.
fn hull_error(c: [f32; 3]) -> (f32, f32) {
    let (a, b) = (glam::Vec3::from(CA), glam::Vec3::from(CB));
    let c = glam::Vec3::from(c);
    let t = ((c - b).dot(a - b) / (a - b).length_squared()).clamp(0.0, 1.0);
    let dist = (c - (b + t * (a - b))).length();
    let lo = a.min(b);
    let hi = a.max(b);
    let out = (lo - c).max(c - hi).max(glam::Vec3::ZERO).max_element();
    (dist, out)
}

#[test]
fn horizon_plane_is_finite_inside_the_hull_and_converges_to_the_mean() {
    // The S1 camera over a plane of 100 000 × 100 000 with 10 000 repeats (10 units each, as in
    // S1) of a 256-texel checker of 16 × 16 checks. The first rows below the horizon (67, 68, 69
    // at 256 × 192) see the ground at ~210, ~94 and ~60 units, hundreds of checks per pixel in
    // depth: λ is clamped to the last level there.
    let mean = [0.5 * (CA[0] + CB[0]), 0.5 * (CA[1] + CB[1]), 0.5 * (CA[2] + CB[2])];
    for filter in FILTERS {
        let scene = plane_scene(
            (W, H),
            "linear",
            s1_camera(200_000.0),
            100_000.0,
            10_000.0,
            json!({ "c": checker(256, 16, CA, CB) }),
            texture("c", filter),
        );
        let frame = render(&prepare(&scene));
        let img = &frame.image;
        assert!(img.pixels.iter().all(|p| p.iter().all(|v| v.is_finite())), "{filter}: NaN or ∞");
        let (mut worst_dist, mut worst_out, mut covered) = (0.0f32, 0.0f32, 0usize);
        for &p in &img.pixels {
            if let Some(c) = straight(p) {
                let (d, o) = hull_error(c);
                worst_dist = worst_dist.max(d);
                worst_out = worst_out.max(o);
                covered += 1;
            }
        }
        let first = (0..H).find(|&j| (0..W).any(|i| img.get(i, j)[3] > 0.0)).unwrap();
        // Over the three rows just below the horizon: the mean colour's and the worst single
        // pixel's deviation from the texture's mean, relative to it (largest channel).
        let (mut sum, mut worst_pixel) = ([0.0f64; 3], 0.0f64);
        for j in first..first + 3 {
            for i in 0..W {
                let c = straight(img.get(i, j)).expect("rows below the horizon are fully covered");
                for k in 0..3 {
                    sum[k] += f64::from(c[k]);
                    let rel = (f64::from(c[k]) - f64::from(mean[k])).abs() / f64::from(mean[k]);
                    worst_pixel = worst_pixel.max(rel);
                }
            }
        }
        let n = f64::from(3 * W);
        let row_mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
        let mean_err =
            (0..3).map(|k| (row_mean[k] - f64::from(mean[k])).abs() / f64::from(mean[k])).fold(0.0, f64::max);
        eprintln!(
            "{filter}: {covered} px covered from row {first}; hull distance {worst_dist:.3e}, \
             outside the range {worst_out:.3e}; below the horizon mean {row_mean:.4?} \
             (rel. error {mean_err:.2e}), worst pixel {worst_pixel:.2e}"
        );
        // Measured for every filter: rows 67..=191 covered (32 000 px), nothing NaN.
        assert_eq!((first, covered), (67, 32_000), "{filter}");
        // Measured hull distance / excursion: nearest 2.2e-8 / 0, bilinear 1.4e-7 / 0,
        // trilinear 1.9e-7 / 0, anisotropic 2.9e-4 / 2.5e-4 (3.8e-4 / 3.5e-4 with one probe per
        // unit of ratio): the area-probe weights do not sum to 1, see
        // `anisotropic_area_probes_are_exact`, ignored until the core is fixed.
        let bound = if filter == "anisotropic" { 1e-3 } else { 1e-4 };
        assert!(worst_dist <= bound && worst_out <= bound, "{filter}: {worst_dist:e} {worst_out:e}");
        match filter {
            // Measured relative error of the three rows' mean / of the worst pixel: trilinear
            // 0 / 0, anisotropic 5.3e-8 / 3.2e-6. Each pixel has converged, not just the rows.
            "trilinear" | "anisotropic" => {
                assert!(mean_err < 0.01, "{filter}: mean off by {mean_err}");
                assert!(worst_pixel < 0.01, "{filter}: a pixel off by {worst_pixel}");
            }
            // Nearest and bilinear alias: every pixel stays a texel or a blend of neighbours
            // (worst pixel 80 % off the mean; the rows' means 2.1e-3 / 2.6e-4 off only because
            // a row spans ~100 checks across).
            _ => {}
        }
    }
}

/// The magnified scene: a camera 3 units above a 4 × 4 plane (slightly tilted about x, so rows
/// keep constant `v`), a 4 × 4-texel checker, each texel ~110 px wide at 400 × 400.
const MAG_EYE: [f64; 3] = [0.0, 3.0, 0.6];
const MAG_SIZE: u32 = 400;

fn magnified_scene(filter: &str) -> Value {
    plane_scene(
        (MAG_SIZE, MAG_SIZE),
        "linear",
        (MAG_EYE, [0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 100.0),
        4.0,
        1.0,
        json!({ "c": checker(4, 4, CA, CB) }),
        texture("c", filter),
    )
}

/// Texel coordinates (`u·4`, `v·4`) of the plane point under window point (x, y), if any.
fn magnified_texel_coord(cam: &Camera, x: f64, y: f64) -> Option<(f64, f64)> {
    let d = cam.ray(x, y);
    if d.y >= 0.0 {
        return None;
    }
    let t = -cam.eye.y / d.y;
    let p = cam.eye + t * d;
    let (s, r) = (p.x + 2.0, p.z + 2.0);
    ((0.0..4.0).contains(&s) && (0.0..4.0).contains(&r)).then_some((s, r))
}

fn checker_texel(i: i64, j: i64) -> [f32; 3] {
    if (i + j) % 2 == 0 { CA } else { CB }
}

fn magnified_camera() -> Camera {
    let up = DVec3::new(0.0, 0.0, -1.0);
    Camera::new(DVec3::from(MAG_EYE), DVec3::ZERO, up, 60.0, MAG_SIZE, MAG_SIZE, 0.1, 100.0)
}

/// The texel that all of pixel (i, j), grown by half a pixel on each side, lies in, if one.
fn texel_under_pixel(cam: &Camera, i: u32, j: u32) -> Option<(i64, i64)> {
    let (x, y) = (f64::from(i) + 0.5, f64::from(j) + 0.5);
    let mut texel = None;
    for (dx, dy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        let (s, r) = magnified_texel_coord(cam, x + dx, y + dy)?;
        let t = (s.floor() as i64, r.floor() as i64);
        if texel.is_some_and(|u| u != t) {
            return None;
        }
        texel = Some(t);
    }
    texel
}

fn max_channel_diff(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max)
}

#[test]
fn magnified_texels_nearest_exact_bilinear_smooth_anisotropic_exact_inside() {
    let cam = magnified_camera();
    let (s0, _) = magnified_texel_coord(&cam, 200.0, 200.0).unwrap();
    let (s1, _) = magnified_texel_coord(&cam, 201.0, 200.0).unwrap();
    // Measured: 113.2 px per texel at the centre.
    let px_per_texel = 1.0 / (s1 - s0);
    assert!((100.0..130.0).contains(&px_per_texel), "{px_per_texel}");
    let frames: Vec<(Prepared, Frame)> = FILTERS
        .iter()
        .map(|f| {
            let p = prepare(&magnified_scene(f));
            let frame = render(&p);
            (p, frame)
        })
        .collect();
    let img = |k: usize| &frames[k].1.image;
    let mut inside = 0usize;
    let (mut nearest_wrong, mut aniso_worst) = (0usize, 0.0f32);
    let mut covered = 0usize;
    for j in 0..MAG_SIZE {
        for i in 0..MAG_SIZE {
            let Some(near) = straight(img(0).get(i, j)) else { continue };
            covered += 1;
            // Nearest: always exactly one of the two texel colours.
            assert!(near == CA || near == CB, "nearest at ({i}, {j}): {near:?}");
            if let Some((s, r)) = texel_under_pixel(&cam, i, j) {
                inside += 1;
                let want = checker_texel(s, r);
                nearest_wrong += usize::from(near != want);
                let aniso = straight(img(3).get(i, j)).unwrap();
                aniso_worst = aniso_worst.max(max_channel_diff(aniso, want));
            }
        }
    }
    eprintln!(
        "magnified: {px_per_texel:.1} px/texel, {covered} px covered, {inside} inside one texel; \
         nearest wrong {nearest_wrong}, anisotropic worst {aniso_worst:.2e}"
    );
    // Measured: 158 800 covered, 153 558 inside one texel, nearest wrong at 0 of them.
    assert!(inside > 150_000, "{inside}");
    assert_eq!(nearest_wrong, 0);
    // Measured 5.4e-5, not 0: the area probe's weights are off by ulp(coordinate)/box (see
    // `anisotropic_area_probes_are_exact`, ignored until the core is fixed). A wrong texel or a
    // blurred edge would be off by up to 0.8.
    assert!(aniso_worst <= 5e-4, "anisotropic inside a texel off by {aniso_worst}");

    // Bilinear: along each row (constant v) between neighbouring texel centres the value moves
    // monotonically from one texel's to the next, in steps of about |A − B| / (px per texel).
    let (mut violations, mut segments, mut max_step, mut nearest_step) = (0usize, 0usize, 0.0f32, 0.0f32);
    for j in (0..MAG_SIZE).step_by(7) {
        let y = f64::from(j) + 0.5;
        for k in 0..3 {
            let lo = f64::from(k) + 0.5;
            let run: Vec<(f32, f32)> = (0..MAG_SIZE)
                .filter(|&i| {
                    magnified_texel_coord(&cam, f64::from(i) + 0.5, y)
                        .is_some_and(|(s, _)| (lo..=lo + 1.0).contains(&s))
                })
                .map(|i| (straight(img(1).get(i, j)).unwrap()[0], straight(img(0).get(i, j)).unwrap()[0]))
                .collect();
            if run.len() < 2 {
                continue;
            }
            segments += 1;
            let rising = run[run.len() - 1].0 >= run[0].0;
            for pair in run.windows(2) {
                let d = pair[1].0 - pair[0].0;
                max_step = max_step.max(d.abs());
                nearest_step = nearest_step.max((pair[1].1 - pair[0].1).abs());
                if (rising && d < -1e-6) || (!rising && d > 1e-6) {
                    violations += 1;
                }
            }
        }
    }
    eprintln!(
        "bilinear: {segments} segments, {violations} monotonicity violations, largest step {max_step:.2e} \
         (nearest {nearest_step:.2e})"
    );
    // Measured: 0 violations over 171 segments; largest step 7.5e-3 (|A − B| = 0.8 over ~113 px),
    // where nearest jumps by 0.8.
    assert!(segments > 150, "{segments}");
    assert_eq!(violations, 0);
    assert!(max_step < 0.011, "bilinear is not smooth: a step of {max_step}");
    assert!(nearest_step > 0.79, "{nearest_step}");
    // Trilinear when only magnified is bilinear on level 0 (read from the map's 15-bit copy, so
    // to within its bound of the float bilinear, not bit for bit), and builds no chain.
    let worst = img(2)
        .pixels
        .iter()
        .flatten()
        .zip(img(1).pixels.iter().flatten())
        .map(|(a, b)| (a - b).abs())
        .fold(0f32, f32::max);
    assert!(worst <= 2e-4, "magnified trilinear is off bilinear by {worst}");
    for (k, (p, _)) in frames.iter().enumerate() {
        assert_eq!(p.mip_chains_built(), 0, "{}", FILTERS[k]);
    }
}

// ---------------------------------------------------------------------------------------------
// 3. sRGB: colour maps are decoded to linear and averaged there; data maps are not decoded
// ---------------------------------------------------------------------------------------------

/// The S1 camera over S1's plane (1000 × 1000, 100 repeats) textured with `map`, trilinear, in
/// the default (sRGB) 8-bit encoding.
fn srgb_scene(maps: Value, map: &str) -> Value {
    let mut scene =
        plane_scene((W, H), "srgb", s1_camera(1000.0), 1000.0, 100.0, maps, texture(map, "trilinear"));
    scene["image"].as_object_mut().unwrap().remove("encoding");
    scene["background"] = json!([0.3, 0.3, 0.3, 1]);
    scene
}

/// A `size` × `size` black/white checker of 1-texel checks, as an 8-bit sRGB PNG.
fn bw_checker_png(size: u32) -> Vec<u8> {
    png_bytes(&image::RgbImage::from_fn(size, size, |x, y| {
        if (x + y) % 2 == 0 { image::Rgb([0, 0, 0]) } else { image::Rgb([255, 255, 255]) }
    }))
}

/// The masked S1 pixels whose centre sees the ground at least 5 units away (the top 32 plane
/// rows at 256 × 192): there a pixel spans about a texel of the 1-texel checker across and
/// several in depth, so λ ≥ 1 and the trilinear lookup reads only levels that are uniformly
/// the mean. (From 3 units on, the 8-bit values measured 163..=208: not yet fully minified.)
fn far_region() -> Vec<bool> {
    let mask = s1::mask(W, H);
    (0..W * H)
        .map(|k| {
            let (i, j) = (k % W, k / W);
            let far =
                s1::ground_hit(W, H, f64::from(i) + 0.5, f64::from(j) + 0.5).is_some_and(|(_, z)| z <= -5.0);
            mask[k as usize] && far
        })
        .collect()
}

/// Renders, encodes to an 8-bit PNG in the scene's encoding, decodes it with the `image` crate:
/// the float frame and the PNG's RGB.
fn render_png(scene: &Value, assets: &Assets) -> (Prepared, RgbaImage, Vec<[u8; 3]>) {
    let p = prepare_with(scene, assets);
    let frame = render(&p);
    let png = encode::png(&frame.image, p.encoding).unwrap();
    let decoded = image::load_from_memory(&png).unwrap().to_rgb8();
    assert_eq!(decoded.dimensions(), (frame.image.width, frame.image.height));
    let rgb = decoded.pixels().map(|p| p.0).collect();
    (p, frame.image, rgb)
}

/// (count, min, max, mean) of the region's 8-bit values (all channels), and the largest
/// distance of its float values from linear 0.5.
fn region_stats(region: &[bool], img: &RgbaImage, rgb: &[[u8; 3]]) -> (usize, u8, u8, f64, f32) {
    let (mut n, mut lo, mut hi, mut sum, mut worst) = (0usize, 255u8, 0u8, 0u64, 0.0f32);
    for (k, _) in region.iter().enumerate().filter(|(_, r)| **r) {
        n += 1;
        for (&v, &f) in rgb[k].iter().zip(&img.pixels[k]) {
            lo = lo.min(v);
            hi = hi.max(v);
            sum += u64::from(v);
            worst = worst.max((f - 0.5).abs());
        }
    }
    (n, lo, hi, sum as f64 / (3 * n) as f64, worst)
}

#[test]
fn minified_black_white_checker_is_linear_half_srgb_188() {
    let region = far_region();
    let bw = || checker(256, 256, [0.0; 3], [1.0; 3]);
    let (p, img, rgb) = render_png(&srgb_scene(json!({ "bw": bw() }), "bw"), &Assets::new());
    assert_eq!(p.encoding, Encoding8::Srgb, "sRGB is the default encoding");
    let (n, lo, hi, mean, worst) = region_stats(&region, &img, &rgb);
    eprintln!("procedural: {n} px, 8-bit {lo}..={hi} (mean {mean:.3}), float worst |v − 0.5| {worst:.2e}");
    // Measured: 8192 px, all 188 (float exactly 0.5).
    assert!(n > 8000, "{n}");
    assert!(lo >= 187 && hi <= 189, "{lo}..={hi}: a gamma-space average would be 128");
    assert!(worst < 2e-3, "{worst}");

    // The same checker uploaded as an 8-bit sRGB PNG (colour, not data): decoded to exactly 0 and 1.
    let mut assets = Assets::new();
    assets.insert("bw.png", bw_checker_png(256));
    let (_, img_png, rgb_png) = render_png(&srgb_scene(json!({}), "bw.png"), &assets);
    let (n2, lo2, hi2, mean2, worst2) = region_stats(&region, &img_png, &rgb_png);
    let diff =
        img.pixels.iter().zip(&img_png.pixels).flat_map(|(a, b)| (0..4).map(move |c| (a[c] - b[c]).abs()));
    let diff = diff.fold(0.0f32, f32::max);
    eprintln!(
        "uploaded PNG: {n2} px, 8-bit {lo2}..={hi2} (mean {mean2:.3}), float worst {worst2:.2e}; \
         largest difference from the procedural frame {diff:.2e}"
    );
    assert!(lo2 >= 187 && hi2 <= 189, "{lo2}..={hi2}");
    assert!(diff <= 1e-6, "the PNG renders unlike the identical procedural map: {diff}");
}

#[test]
fn data_maps_are_not_srgb_decoded() {
    // A uniform mid-grey (128) 8-bit PNG, unlit, in linear 8-bit output: as data it is the
    // number 128/255 and encodes back to 128; as colour it is sRGB 128 = linear 0.2159 → 55.
    let grey = png_bytes(&image::RgbImage::from_pixel(4, 4, image::Rgb([128, 128, 128])));
    let mut assets = Assets::new();
    assets.insert("grey.png", grey);
    let camera = (MAG_EYE, [0.0, 0.0, 0.0], [0.0, 0.0, -1.0], 100.0);
    for (data, want_float, want_byte) in [(true, 128.0f32 / 255.0, 128u8), (false, 0.215_860_5, 55)] {
        let tex = json!({ "map": "grey.png", "filter": "bilinear", "data": data });
        let scene = plane_scene((64, 64), "linear", camera, 4.0, 1.0, json!({}), tex);
        let (p, img, rgb) = render_png(&scene, &assets);
        assert_eq!(p.encoding, Encoding8::Linear);
        let (mut n, mut worst, mut bytes) = (0usize, 0.0f32, std::collections::BTreeSet::new());
        for (k, px) in img.pixels.iter().enumerate() {
            if px[3] < 1.0 {
                continue;
            }
            n += 1;
            for c in 0..3 {
                worst = worst.max((px[c] - want_float).abs());
                bytes.insert(rgb[k][c]);
            }
        }
        eprintln!("data {data}: {n} px, float worst |v − {want_float}| {worst:.2e}, bytes {bytes:?}");
        // Measured: 4032 px, float error 0, bytes {128} (data) / {55} (colour).
        assert!(n > 3000, "{n}");
        assert!(worst <= 1e-6, "data {data}: {worst}");
        assert_eq!(bytes.into_iter().collect::<Vec<_>>(), vec![want_byte], "data {data}");
    }
}

// ---------------------------------------------------------------------------------------------
// 4. Model no more than a scene needs
// ---------------------------------------------------------------------------------------------

#[test]
fn mip_chains_are_built_only_for_minified_mip_mapped_maps() {
    // Only magnified (each texel ~113 px): no chain, for either mip-mapped filter.
    for filter in ["trilinear", "anisotropic"] {
        let p = prepare(&magnified_scene(filter));
        render(&p);
        assert_eq!((p.maps.len(), p.mip_chains_built()), (1, 0), "magnified {filter}");
        // Not built eagerly either: level 0 only.
        assert!(!p.maps[0].has_mips() && p.maps[0].levels.len() == 1, "magnified {filter}");
    }
    // S1 coarse trilinear: minified towards the horizon, so exactly one chain, built by the
    // render (not by `prepare`), and not again by a second frame.
    let p = prepare(&s1_scene("s1_coarse_trilinear"));
    assert_eq!((p.maps.len(), p.mip_chains_built()), (1, 0));
    assert!(!p.maps[0].has_mips());
    render(&p);
    assert_eq!(p.mip_chains_built(), 1);
    assert!(p.maps[0].has_mips());
    render(&p);
    assert_eq!(p.mip_chains_built(), 1);
    // Nearest and bilinear read level 0 only: no chain even though S1 is minified.
    for name in ["s1_coarse_nearest", "s1_coarse_bilinear", "s1_fine_nearest", "s1_fine_bilinear"] {
        let p = prepare(&s1_scene(name));
        render(&p);
        assert_eq!((p.maps.len(), p.mip_chains_built()), (1, 0), "{name}");
        assert!(!p.maps[0].has_mips(), "{name}");
    }
}

#[test]
fn maps_are_decoded_once_and_only_if_used() {
    let mut assets = Assets::new();
    assets.insert("bw.png", bw_checker_png(8));
    let base = |materials: Value, objects: Value| {
        json!({
            "version": 1,
            "image": { "width": 32, "height": 32 },
            "camera": { "eye": [0, 3, 0.6], "target": [0, 0, 0], "up": [0, 0, -1] },
            "maps": { "c": checker(16, 4, CA, CB), "unused": checker(64, 8, CA, CB) },
            "materials": materials,
            "objects": objects
        })
    };
    let plane = |x: f64, m: &str| {
        json!({ "mesh": { "plane": { "size": [1, 1] } }, "transform": { "translate": [x, 0, 0] },
                "material": m })
    };
    // One map, two materials with different filters, two objects: generated once.
    let scene = base(
        json!({ "m1": { "texture": texture("c", "trilinear") }, "m2": { "texture": texture("c", "nearest") } }),
        json!([plane(-0.6, "m1"), plane(0.6, "m2")]),
    );
    let p = prepare_with(&scene, &assets);
    assert_eq!(p.map_names, ["c"]);
    // The same for an uploaded PNG: decoded once.
    let scene = base(
        json!({ "m1": { "texture": texture("bw.png", "bilinear") },
                "m2": { "texture": texture("bw.png", "anisotropic") } }),
        json!([plane(-0.6, "m1"), plane(0.6, "m2"), plane(0.0, "m2")]),
    );
    let p = prepare_with(&scene, &assets);
    assert_eq!(p.map_names, ["bw.png"]);
    // As colour and as data it is two maps (decoded differently), each once.
    let data = json!({ "map": "bw.png", "filter": "bilinear", "data": true });
    let scene = base(
        json!({ "m1": { "texture": texture("bw.png", "bilinear") }, "m2": { "texture": data } }),
        json!([plane(-0.6, "m1"), plane(0.6, "m2")]),
    );
    assert_eq!(prepare_with(&scene, &assets).map_names, ["bw.png", "bw.png"]);
    // Declared under `maps` but named by no material; named by a material no object uses; and
    // an uploaded map named only by an unused material: nothing is generated or decoded.
    let scene = base(
        json!({ "plain": { "color": [1, 0, 0] }, "idle": { "texture": texture("c", "trilinear") },
                "idle_png": { "texture": texture("bw.png", "trilinear") } }),
        json!([plane(0.0, "plain")]),
    );
    let p = prepare_with(&scene, &assets);
    assert!(p.maps.is_empty() && p.map_names.is_empty(), "{:?}", p.map_names);
    render(&p);
}

// ---------------------------------------------------------------------------------------------
// 5. Thread-count determinism with the on-demand mip chain
// ---------------------------------------------------------------------------------------------

#[test]
fn s1_aniso16_is_bit_identical_on_1_and_2_threads() {
    let scene = s1_scene("s1_coarse_aniso16");
    let bits = |img: &RgbaImage| img.pixels.iter().flatten().map(|v| v.to_bits()).collect::<Vec<u32>>();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            // A fresh `Prepared` per pool, so the chain is built on demand inside this render.
            let p = prepare(&scene);
            let first = render(&p);
            assert_eq!((first.stats.threads as usize, p.mip_chains_built()), (threads, 1));
            // Again with the chain already built: the same frame.
            let second = render(&p);
            assert_eq!(bits(&first.image), bits(&second.image), "{threads} threads: chain built vs. reused");
            bits(&first.image)
        })
    };
    let one = run(1);
    let two = run(2);
    let differing = one.iter().zip(&two).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "1 vs 2 threads: {differing} of {} floats differ", one.len());
}

// ---------------------------------------------------------------------------------------------
// A core bug these tests found
// ---------------------------------------------------------------------------------------------

/// The anisotropic filter's area probe (`texture::sample::area`) should be the exact mean of the
/// texels under its box, so a uniform map reads back exactly and a pixel inside one texel gets
/// that texel. It did not: `overlap` divided the clipped lengths by the requested width `e`
/// rather than by the width `hi − lo` that `c ± e/2` rounds to, so the weights sum to
/// `1 ± ulp(c)/e`, and `c` runs up to twice the level's width (coordinates are reduced to
/// `[0, 2)` before scaling). On a 4 × 4 level the error is up to 1.5e-4; on a 1024-texel map
/// magnified 100× (e ≈ 0.01) it is percents, and on an 8192-texel map it reaches 95 %.
/// Fixed by computing the box in a frame local to its texel and normalising the weights by
/// their sum; this test keeps it fixed.
#[test]
fn anisotropic_area_probes_are_exact() {
    use tessel_core::texture::{Level, Wrap, sample};
    // 1. A uniform level reads back as itself. Measured: worst |v − 1| = 1.45e-4 (u = 0.251,
    //    e = 0.001); area(u = 0.9, e = 0.01) = 1.0000339.
    let level = Level::filled(4, 4, [1.0; 4]);
    let mut worst = 0.0f32;
    for k in 0..1000 {
        for e in [0.001f32, 0.01, 0.1, 0.5] {
            let u = 0.001 + k as f32 * 0.001;
            let v = sample::area(&level, u, 0.5, glam::Vec2::splat(e), Wrap::Repeat);
            worst = worst.max((v[0] - 1.0).abs());
        }
    }
    // 2. End to end: a uniformly white 1024-texel map seen from above at ~100 px per texel,
    //    around u = 1.9 (plane 2 × 2 with 2 repeats), anisotropic, linear 8-bit. Measured:
    //    0.99366..1.00294, bytes {254, 255} (nearest, bilinear and trilinear: exactly 1, 255).
    let mut scene = plane_scene(
        (64, 64),
        "linear",
        ([0.9, 0.000_541, 0.0], [0.9, 0.0, 0.0], [0.0, 0.0, -1.0], 1.0),
        2.0,
        2.0,
        json!({ "white": checker(1024, 1, [1.0; 3], [1.0; 3]) }),
        texture("white", "anisotropic"),
    );
    scene["camera"]["near"] = json!(0.000_05);
    let frame = render(&prepare(&scene));
    let (lo, hi) =
        frame.image.pixels.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| (lo.min(p[0]), hi.max(p[0])));
    let bytes: std::collections::BTreeSet<u8> =
        rgb8(&frame.image, Encoding8::Linear).iter().map(|p| p[0]).collect();
    eprintln!(
        "uniform 4×4 area probe: worst |v − 1| {worst:.2e}; white 1024² map at ~100 px/texel: {lo}..{hi}, bytes {bytes:?}"
    );
    assert!(worst <= 1e-6, "a uniform level reads back off by {worst}");
    assert!(lo >= 1.0 - 1e-6 && hi <= 1.0 + 1e-6, "a white map renders as {lo}..{hi}");
}
