//! Thread-count determinism: the same scene rendered on rayon pools of 1, 2 and 8 threads
//! gives bit-identical float images (final composite, every layer's colour and depth) and
//! byte-identical PNGs.
//!
//! The scene is meant to be where nondeterminism would show: ~38k triangles over several
//! binning chunks; 20k coplanar, heavily overlapping triangles (z-fighting) of which half are
//! exact duplicates of the other half with other colours (exact depth ties across chunks,
//! decided only by submission order); a lit UV sphere, a box and a ground plane that reaches
//! behind the eye; large triangles crossing the near plane in a half-transparent second layer;
//! 2 × 2 supersampling; three kinds of light.

use glam::{Mat4, Vec3, Vec4};
use tessel_core::assets::Assets;
use tessel_core::limits::Limits;
use tessel_core::output::encode;
use tessel_core::passes::{Frame, LayerPlan, PassKind, Prepared};
use tessel_core::raster::Cull;
use tessel_core::scene;
use tessel_tests::harness::{self, Object, hash01};

const SCENE: &str = r#"{
  "image": { "width": 320, "height": 240, "samples": 4, "encoding": "srgb" },
  "camera": { "eye": [0.3, 1.4, 3.0], "target": [0, 0.7, -2], "up": [0, 1, 0],
              "fov_y": 60, "near": 0.1, "far": 100 },
  "background": [0.1, 0.1, 0.15, 1],
  "ambient": [0.05, 0.05, 0.06],
  "lights": [
    { "directional": { "direction": [-0.4, -1, -0.5], "color": [1, 0.95, 0.9], "intensity": 2 } },
    { "point": { "position": [1.5, 2, 0.5], "color": [0.6, 0.8, 1], "intensity": 4, "range": 12 } },
    { "spot": { "position": [-2, 3, 1], "direction": [0.5, -1, -0.8], "cone_angle": 35, "penumbra": 8,
                "color": [1, 0.6, 0.3], "intensity": 6 } }
  ],
  "materials": {
    "ground": { "color": [0.7, 0.7, 0.65], "specular": 0.1, "shininess": 8 },
    "shiny": { "color": [0.9, 0.2, 0.1], "specular": 0.6, "shininess": 60 },
    "boxy": { "color": [0.2, 0.5, 0.9], "cull": "back" }
  },
  "objects": [
    { "mesh": { "plane": { "size": [24, 24] } }, "material": "ground" },
    { "mesh": { "sphere": { "radius": 1, "segments": 128, "rings": 64 } },
      "transform": { "translate": [0.6, 1, -2.5] }, "material": "shiny" },
    { "mesh": { "sphere": { "radius": 0.5, "segments": 48, "rings": 24 } },
      "transform": { "translate": [-1.6, 0.5, -1.5] } },
    { "mesh": { "box": { "size": [0.8, 1.2, 0.8] } },
      "transform": { "translate": [1.9, 0.6, -1.0], "rotate_y": 30 }, "material": "boxy" }
  ]
}"#;

/// Coplanar overlapping triangles in the plane z = −1.2, half of them exact duplicates (in
/// the second half, so in another binning chunk) of the first half with other colours.
fn zfight() -> Object {
    let n = 10_000;
    let mut positions = Vec::new();
    let mut colors = Vec::new();
    for k in 0..n as u64 {
        let (cx, cy) = (-2.2 + 4.4 * hash01(7 * k), 0.1 + 2.2 * hash01(7 * k + 1));
        for v in 0..3u64 {
            let a = std::f64::consts::TAU * (v as f64 / 3.0 + hash01(7 * k + 2) * 0.3);
            let r = 0.08 + 0.25 * hash01(7 * k + 3 + v);
            positions.push(Vec3::new((cx + r * a.cos()) as f32, (cy + r * a.sin()) as f32, -1.2));
        }
        let c = Vec4::new(hash01(11 * k) as f32, hash01(11 * k + 1) as f32, hash01(11 * k + 2) as f32, 1.0);
        colors.extend([c; 3]);
    }
    for k in 0..3 * n {
        positions.push(positions[k]);
        let c = colors[k];
        colors.push(Vec4::new(1.0 - c.x, c.z, c.y, 1.0));
    }
    let count = positions.len() as u32;
    Object {
        mesh: harness::mesh(positions, colors, (0..count).collect()),
        model: Mat4::IDENTITY,
        material: harness::lit(Vec3::ONE, 0.3, 20.0),
        cull: Cull::None,
    }
}

/// Large triangles with vertices behind the eye (eye at z = 3), half transparent.
fn near_crossers() -> Object {
    let tris = [
        [Vec3::new(-3.0, 0.3, -4.0), Vec3::new(2.5, 0.5, -3.0), Vec3::new(0.2, 0.8, 6.0)],
        [Vec3::new(0.5, 2.5, -5.0), Vec3::new(-4.0, 1.0, 5.0), Vec3::new(4.0, 1.8, 5.5)],
        [Vec3::new(-1.0, 1.0, 2.95), Vec3::new(1.0, 1.9, 2.95), Vec3::new(0.1, 1.2, -6.0)],
    ];
    let positions: Vec<Vec3> = tris.iter().flatten().copied().collect();
    let colors = (0..positions.len())
        .map(|k| Vec4::new(hash01(k as u64 + 99) as f32, 0.5, hash01(k as u64 + 199) as f32, 1.0))
        .collect();
    let count = positions.len() as u32;
    let mut material = harness::lit(Vec3::ONE, 0.2, 10.0);
    material.alpha = 0.6;
    Object {
        mesh: harness::mesh(positions, colors, (0..count).collect()),
        model: Mat4::IDENTITY,
        material,
        cull: Cull::None,
    }
}

fn scene() -> Prepared {
    let s = scene::parse(SCENE.as_bytes()).expect("scene parses");
    let mut p = tessel_core::prepare(&s, &Assets::new(), &Limits::default()).expect("prepare");
    let first = p.objects.len();
    p.objects.push(harness::drawable(zfight(), "/custom/zfight"));
    p.objects.push(harness::drawable(near_crossers(), "/custom/near"));
    let mut main = p.graph.layer_passes()[0].clone();
    let PassKind::View(view) = &mut main.kind else { panic!("a layer is a view") };
    view.objects.push(first);
    let layers = vec![
        LayerPlan { name: main.name.clone(), objects: view.objects.clone() },
        LayerPlan { name: "front".into(), objects: vec![first + 1] },
    ];
    p.with_layers(layers).expect("layers of existing drawables")
}

fn bits(px: &[[f32; 4]]) -> Vec<u32> {
    px.iter().flat_map(|p| p.map(f32::to_bits)).collect()
}

fn render_on(threads: usize, p: &Prepared) -> (Frame, Vec<u8>) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
    pool.install(|| {
        let f = harness::render(p);
        let png = encode::png(&f.image, p.encoding).expect("png");
        (f, png)
    })
}

#[test]
fn frames_are_bit_identical_on_1_2_and_8_threads() {
    let p = scene();
    let tris = p.triangle_count();
    assert!(tris >= 30_000, "scene has only {tris} triangles");
    let t0 = std::time::Instant::now();
    let (reference, ref_png) = render_on(1, &p);
    eprintln!("1 thread: {:.2?}, {} triangles, stats {:?}", t0.elapsed(), tris, reference.stats);
    assert_eq!(reference.stats.threads, 1);
    assert!(reference.stats.triangles_clipped >= 3, "near-plane crossers should be clipped");
    // Nontrivial: most pixels covered by something, many distinct colours.
    let covered = reference.layers[0].color.pixels.iter().filter(|p| p[3] > 0.0).count();
    let mut distinct: Vec<u32> =
        reference.image.pixels.iter().map(|p| p[0].to_bits() ^ p[1].to_bits().rotate_left(11)).collect();
    distinct.sort_unstable();
    distinct.dedup();
    eprintln!(
        "covered {covered} of {} pixels, {} distinct colours, PNG {} bytes",
        320 * 240,
        distinct.len(),
        ref_png.len()
    );
    assert!(covered > 320 * 240 / 2 && distinct.len() > 10_000);
    for threads in [2, 8, 1] {
        let t = std::time::Instant::now();
        let (f, png) = render_on(threads, &p);
        assert_eq!(f.stats.threads as usize, threads);
        let same_image = bits(&f.image.pixels) == bits(&reference.image.pixels);
        let same_layers = f.layers.iter().zip(&reference.layers).all(|(a, b)| {
            bits(&a.color.pixels) == bits(&b.color.pixels)
                && a.depth.depth.iter().map(|d| d.to_bits()).eq(b.depth.depth.iter().map(|d| d.to_bits()))
        });
        let differing = f
            .image
            .pixels
            .iter()
            .zip(&reference.image.pixels)
            .filter(|(a, b)| bits(&[**a]) != bits(&[**b]))
            .count();
        eprintln!(
            "{threads} threads: {:.2?}, image identical {same_image} ({differing} pixels differ), layers identical \
             {same_layers}, PNG identical {}",
            t.elapsed(),
            png == ref_png
        );
        assert!(same_image, "{threads} threads: {differing} pixels differ from the 1-thread image");
        assert!(same_layers, "{threads} threads: a layer's colour or depth differs");
        assert!(png == ref_png, "{threads} threads: PNG bytes differ");
        let (mut a, mut b) = (f.stats.clone(), reference.stats.clone());
        a.threads = 0;
        b.threads = 0;
        assert_eq!(a, b, "{threads} threads: counters differ");
    }
}
