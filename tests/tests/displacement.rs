//! Displacement end to end: no cracks (no background pixel enclosed by the coverage) on a
//! displaced sphere from the side and over a pole and on a plane seen obliquely, where levels
//! meet; coverage follows the displaced geometry and a bump changes none; bumped normals agree
//! with the finely displaced surface's; the triangle count follows the pixels and the limit;
//! nothing degenerate makes a NaN.

use serde_json::{Value, json};
use tessel_core::{Assets, Cancel, Error, Limits};

const N: usize = 160;

/// A sphere of radius 1 over a magenta background, seen from `eye`, its material `material`.
fn scene(eye: [f32; 3], material: Value) -> Value {
    json!({
        "image": { "width": N, "height": N, "samples": 1, "encoding": "linear" },
        "camera": { "eye": eye, "target": [0, 0, 0], "up": [0.3, 1, 0.2], "fov_y": 50, "near": 0.1, "far": 20 },
        "background": [1, 0, 1, 1],
        "ambient": [0.2, 0.2, 0.2],
        "lights": [ { "directional": { "direction": [-0.3, -1, -0.5], "intensity": 1 } } ],
        "maps": { "rough": { "noise": { "size": 256, "scale": 24, "octaves": 3, "seed": 3, "low": [0, 0, 0], "high": [1, 1, 1] } } },
        "materials": { "m": material },
        "objects": [ { "mesh": { "sphere": { "radius": 1, "segments": 24, "rings": 12 } }, "material": "m" } ]
    })
}

fn render(doc: &Value, limits: &Limits) -> tessel_core::Result<tessel_core::Frame> {
    let bytes = serde_json::to_vec(doc).unwrap();
    tessel_core::render_scene(&bytes, &Assets::new(), limits, &Cancel::new())
}

fn is_background(p: [f32; 4]) -> bool {
    p == [1.0, 0.0, 1.0, 1.0]
}

/// Background pixels that no path of background pixels (eight-connected) joins to the image's
/// border: holes.
fn enclosed_background(px: &[[f32; 4]]) -> usize {
    let mut reached = vec![false; N * N];
    let mut todo: Vec<usize> = (0..N).flat_map(|i| [i, (N - 1) * N + i, i * N, i * N + N - 1]).collect();
    while let Some(k) = todo.pop() {
        if reached[k] || !is_background(px[k]) {
            continue;
        }
        reached[k] = true;
        let (x, y) = ((k % N) as i64, (k / N) as i64);
        // Eight neighbours: a notch of the silhouette closed only at a corner is outside.
        for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
            let (nx, ny) = (x + dx, y + dy);
            if (0..N as i64).contains(&nx) && (0..N as i64).contains(&ny) {
                todo.push(ny as usize * N + nx as usize);
            }
        }
    }
    (0..N * N).filter(|&k| is_background(px[k]) && !reached[k]).count()
}

fn coverage(px: &[[f32; 4]]) -> usize {
    px.iter().filter(|p| !is_background(**p)).count()
}

#[test]
fn a_strongly_displaced_sphere_has_no_cracks_from_the_side_or_over_a_pole() {
    let eyes = [[0.0f32, 0.0, 3.5], [0.0, 3.5, 0.01], [2.5, -2.0, 1.5], [0.0, -3.5, 0.01]];
    let displacements = [
        json!({ "map": "rough", "scale": 0.35, "level": 3 }),
        json!({ "map": "rough", "scale": 0.35, "max_edge_px": 3 }),
        json!({ "map": "rough", "scale": -0.3, "max_edge_px": 1.5 }),
    ];
    for eye in eyes {
        for d in &displacements {
            // Back faces culled, so that a crack shows the background, not the inside: a naive
            // build (each triangle at its own uniform level, T-junctions between them) shows
            // 2 to 9 such pixels over these four views.
            let material = json!({ "color": [1, 1, 1], "displacement": d });
            let frame = render(&scene(eye, material), &Limits::default()).unwrap();
            assert!(frame.stats.tessellated_triangles > 0);
            assert_eq!(
                enclosed_background(&frame.image.pixels),
                0,
                "eye {eye:?}, {d}: background seen through the surface"
            );
            assert!(frame.image.pixels.iter().all(|p| p.iter().all(|c| c.is_finite())));
        }
    }
}

#[test]
fn displacement_changes_the_silhouette_and_a_bump_does_not() {
    let eye = [0.0, 0.0, 3.5];
    let with = |extra: Value| {
        let mut material = json!({ "color": [1, 1, 1] });
        material.as_object_mut().unwrap().extend(extra.as_object().unwrap().clone());
        render(&scene(eye, material), &Limits::default()).unwrap()
    };
    let plain = with(json!({}));
    let bumped = with(json!({ "bump": { "height": "rough", "scale": 0.2 } }));
    let grown = with(json!({ "displacement": { "map": "rough", "scale": 0.2, "level": 3 } }));
    let (p, b, g) =
        (coverage(&plain.image.pixels), coverage(&bumped.image.pixels), coverage(&grown.image.pixels));
    assert_eq!(b, p, "a bump map changes no coverage");
    // Heights 0 to 1 times 0.2 push the surface out: a radius between 1 and 1.2.
    assert!(g > p + p / 20, "displaced coverage {g} against {p}");
    let zero = with(json!({ "displacement": { "map": "rough", "scale": 0, "level": 3 } }));
    assert_eq!(zero.image.pixels, plain.image.pixels, "scale 0 is no displacement");
    assert_eq!(zero.stats.tessellated_triangles, 0);
}

#[test]
fn tessellation_grows_with_resolution_and_stops_at_the_triangle_limit() {
    let d = json!({ "color": [1, 1, 1], "displacement": { "map": "rough", "scale": 0.1, "max_edge_px": 2 } });
    let count = |width: usize, eye: [f32; 3]| {
        let mut doc = scene(eye, d.clone());
        doc["image"]["width"] = json!(width);
        doc["image"]["height"] = json!(width);
        render(&doc, &Limits::default()).unwrap().stats.tessellated_triangles
    };
    let (small, large, far) =
        (count(64, [0.0, 0.0, 3.5]), count(512, [0.0, 0.0, 3.5]), count(512, [0.0, 0.0, 30.0]));
    assert!(large > small, "more pixels, more triangles: {small} → {large}");
    assert!(far < large, "farther, fewer triangles: {large} → {far}");
    // The sphere has 24 · 2 · 11 = 528 triangles; level 8 would make 528 · 4⁸.
    let limits = Limits { max_triangles: 10_000, ..Limits::default() };
    let fixed = json!({ "color": [1, 1, 1], "displacement": { "map": "rough", "scale": 0.1, "level": 5 } });
    match render(&scene([0.0, 0.0, 3.5], fixed), &limits) {
        Err(Error::Limit { pointer, what, actual, limit }) => {
            assert!(pointer == "/objects/0" || pointer == "/objects", "{pointer}");
            assert!(what.contains("triangles"), "{what}");
            assert!(actual > limit, "{actual} {limit}");
        }
        other => panic!("expected the triangle limit, got {:?}", other.map(|f| f.stats)),
    }
}

#[test]
fn a_displacement_map_on_a_mesh_without_texture_coordinates_is_a_warning() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/gltf/Box.gltf");
    let mut assets = Assets::new();
    assets.insert("Box.gltf", std::fs::read(path).expect("fixture"));
    let mut doc =
        scene([0.0, 0.0, 3.5], json!({ "displacement": { "map": "rough", "scale": 0.2, "level": 2 } }));
    doc["objects"] =
        json!([ { "gltf": "Box.gltf", "material": "m" }, { "mesh": { "box": {} }, "material": "m" } ]);
    let s = tessel_core::scene::parse(&serde_json::to_vec(&doc).unwrap()).unwrap();
    let p = tessel_core::prepare(&s, &assets, &Limits::default()).unwrap();
    assert_eq!(
        p.warnings,
        ["/objects/0: the mesh has no texture coordinates (set 0), so its displacement map is not applied"],
        "the procedural box has coordinates"
    );
    // Only the procedural box (12 triangles) is tessellated, two levels.
    assert_eq!(p.tessellated_triangles, 12 * 16);
}

/// Triangles tessellated and pixels covered for the sphere at `at`, seen at `width`² from `eye`
/// (looking at the origin), with edges of at most `px`.
fn tessellation_and_coverage(width: usize, eye: [f32; 3], px: f32, at: [f32; 3]) -> (u64, usize) {
    let material =
        json!({ "color": [1, 1, 1], "displacement": { "map": "rough", "scale": 0.05, "max_edge_px": px } });
    let mut doc = scene(eye, material);
    doc["objects"][0]["transform"] = json!({ "translate": at });
    doc["image"]["width"] = json!(width);
    doc["image"]["height"] = json!(width);
    let frame = render(&doc, &Limits::default()).unwrap();
    (frame.stats.tessellated_triangles, coverage(&frame.image.pixels))
}

/// The triangle count follows the pixels: measured 8.8 triangles per covered-pixels /
/// max_edge_px² for this sphere from 3.5 radii at 160² to 640² and 1 to 4 px, 9.0 from 8 radii,
/// 9.5 from 2 and 12.1 from 1.3 (close up, more of it near the silhouette, where triangles are
/// seen edge-on). Below 2.3 is impossible for edges of at most max_edge_px (a triangle with
/// such edges covers at most 0.43 max_edge_px², and the front alone covers every pixel).
#[test]
fn the_triangle_count_follows_the_pixels_and_is_zero_where_nothing_is_seen() {
    for (width, eye, px) in [
        (160, [0.0, 0.0, 3.5], 1.0),
        (320, [0.0, 0.0, 3.5], 4.0),
        (640, [0.0, 0.0, 8.0], 1.0),
        (320, [0.0, 0.0, 1.3], 2.0),
    ] {
        let (t, c) = tessellation_and_coverage(width, eye, px, [0.0, 0.0, 0.0]);
        let factor = t as f64 / (c as f64 / f64::from(px * px));
        assert!((2.3..14.0).contains(&factor), "{width}² from {eye:?} at {px} px: {t} triangles, {c} pixels");
    }
    // Off to the side, and behind the eye: nothing tessellated, nothing drawn.
    for (eye, at) in [([0.0, 0.0, 3.5], [30.0, 0.0, 0.0]), ([0.0, 0.0, -3.5], [0.0, 0.0, -7.5])] {
        assert_eq!(
            tessellation_and_coverage(160, eye, 1.0, at),
            (0, 0),
            "from {eye:?}, the sphere at {at:?}"
        );
    }
}

/// A displaced plane seen obliquely, from near to far: the tessellation is finest in front and
/// coarsest at the horizon, and no background shows through where levels meet.
#[test]
fn a_displaced_plane_seen_obliquely_has_no_cracks_where_levels_meet() {
    for (eye, px) in [([0.0f32, 0.6, 3.0], 2.0f32), ([1.0, 0.25, 2.6], 1.0), ([0.0, 3.0, 0.5], 3.0)] {
        let mut doc = scene(
            eye,
            json!({ "color": [1, 1, 1], "cull": "none", "displacement": { "map": "rough", "scale": 0.3, "max_edge_px": px } }),
        );
        doc["objects"] =
            json!([ { "mesh": { "plane": { "size": [4, 4], "uv_scale": [2, 2] } }, "material": "m" } ]);
        doc["camera"]["up"] = json!([0, 1, 0]);
        doc["camera"]["target"] = json!([0, 0, -0.5]);
        let frame = render(&doc, &Limits::default()).unwrap();
        let t = frame.stats.tessellated_triangles;
        // Two triangles, refined unevenly: no uniform level gives this count.
        assert!(t > 2 * 4u64.pow(3) && (0..12).all(|l| t != 2 * 4u64.pow(l)), "{t} triangles");
        assert_eq!(enclosed_background(&frame.image.pixels), 0, "from {eye:?} at {px} px");
    }
}

/// Bump ≈ displacement inside the silhouette: a smooth height field on a plane, bump-mapped and
/// finely displaced, lit from three directions in turn; the normals recovered from the three
/// images (photometric stereo, diffuse white, no ambient) agree, where the plain plane's do not.
#[test]
fn bumped_normals_agree_with_the_finely_displaced_surface() {
    let lights = [[0.5f32, -1.0, 0.2], [-0.4, -1.0, 0.5], [0.1, -1.0, -0.6]];
    let normals = |material: Value| -> Vec<Option<[f32; 3]>> {
        let images: Vec<Vec<[f32; 4]>> = lights
            .iter()
            .map(|&l| {
                // From straight above and far, so that a displaced point is seen where the
                // bumped one is (parallax under 2 pixels).
                let mut doc = scene([0.0, 12.0, 0.0], material.clone());
                doc["camera"]["up"] = json!([0, 0, -1]);
                doc["camera"]["fov_y"] = json!(9);
                doc["camera"]["far"] = json!(30);
                doc["ambient"] = json!([0, 0, 0]);
                doc["image"]["samples"] = json!(4);
                doc["lights"] = json!([ { "directional": { "direction": l, "intensity": 1 } } ]);
                doc["maps"]["smooth"] = json!({ "noise": { "size": 256, "scale": 3, "octaves": 1, "seed": 11, "low": [0, 0, 0], "high": [1, 1, 1] } });
                doc["objects"] = json!([ { "mesh": { "plane": { "size": [2, 2] } }, "material": "m" } ]);
                render(&doc, &Limits::default()).unwrap().image.pixels
            })
            .collect();
        // Intensity = n · (−l) for each light: solve the 3×3 system per pixel.
        let rows = lights.map(|l| {
            let v = glam::Vec3::from(l).normalize();
            -v
        });
        let inverse = glam::Mat3::from_cols(rows[0], rows[1], rows[2]).transpose().inverse();
        (0..N * N)
            .map(|k| {
                let px = [0, 1, 2].map(|i| images[i][k]);
                if px.iter().any(|p| is_background(*p)) {
                    return None;
                }
                let i = glam::Vec3::new(px[0][0], px[1][0], px[2][0]);
                Some((inverse * i).normalize().to_array())
            })
            .collect()
    };
    let (s, height) = (0.3, json!("smooth"));
    let plain = normals(json!({ "color": [1, 1, 1], "specular": 0 }));
    let bumped =
        normals(json!({ "color": [1, 1, 1], "specular": 0, "bump": { "height": height, "scale": s } }));
    let displaced = normals(
        json!({ "color": [1, 1, 1], "specular": 0, "displacement": { "map": height, "scale": s, "max_edge_px": 1 } }),
    );
    let mean_angle = |a: &[Option<[f32; 3]>], b: &[Option<[f32; 3]>]| {
        let (sum, n) = a.iter().zip(b).fold((0.0f64, 0u32), |(sum, n), (p, q)| match (p, q) {
            (Some(p), Some(q)) => {
                let c = glam::Vec3::from(*p).dot(glam::Vec3::from(*q)).clamp(-1.0, 1.0);
                (sum + f64::from(c.acos().to_degrees()), n + 1)
            }
            _ => (sum, n),
        });
        assert!(n as usize > N * N / 4, "{n} pixels compared");
        sum / f64::from(n)
    };
    let (bump_error, plain_error) = (mean_angle(&bumped, &displaced), mean_angle(&plain, &displaced));
    // Measured: 0.42° against the plain plane's 13.0°.
    assert!(
        bump_error < 1.0 && bump_error < plain_error / 10.0,
        "bump {bump_error:.2}°, plain {plain_error:.2}°"
    );
}

/// Coverage follows the displaced geometry: a constant height of 1 times 0.2 covers what a
/// plain sphere of radius 1.2 covers (to the pixels along its edge; a finely made one, since
/// tessellation rounds the sphere's 24 × 12 facets), where a bump by the same map covers what
/// the plain sphere of radius 1 does.
#[test]
fn a_constant_displacement_covers_the_grown_sphere() {
    let with = |radius: f32, material: Value| {
        let mut doc = scene([0.0, 0.0, 3.5], material);
        doc["maps"]["one"] = json!({ "noise": { "size": 4, "scale": 1, "octaves": 1, "seed": 1, "low": [1, 1, 1], "high": [1, 1, 1] } });
        doc["objects"][0]["mesh"]["sphere"]["radius"] = json!(radius);
        if radius > 1.0 {
            doc["objects"][0]["mesh"]["sphere"]["segments"] = json!(256);
            doc["objects"][0]["mesh"]["sphere"]["rings"] = json!(128);
        }
        coverage(&render(&doc, &Limits::default()).unwrap().image.pixels)
    };
    let grown = with(1.2, json!({ "color": [1, 1, 1] }));
    let displaced = with(
        1.0,
        json!({ "color": [1, 1, 1], "displacement": { "map": "one", "scale": 0.2, "max_edge_px": 2 } }),
    );
    // The sphere's edge is about 2π · 62 px long; the tessellated edge may differ by a pixel.
    // Measured: 12 310 pixels against 12 334.
    assert!(displaced.abs_diff(grown) < 120, "displaced {displaced}, sphere of 1.2 {grown}");
    assert!(displaced > with(1.0, json!({ "color": [1, 1, 1] })) + 2000);
}

/// Displacement at extreme and degenerate inputs: finite colours, no panic, no holes where the
/// surface is closed and smooth.
#[test]
fn no_displacement_input_makes_a_nan_or_a_hole() {
    let exr = |w: u32, h: u32, v: &[f32]| {
        let pixels =
            (0..(w * h) as usize).map(|k| [v[k % v.len()], v[k % v.len()], v[k % v.len()], 1.0]).collect();
        tessel_core::output::encode::exr(&tessel_core::image::RgbaImage { width: w, height: h, pixels })
            .unwrap()
    };
    let mut assets = Assets::new();
    assets
        .insert("wild.exr", exr(8, 8, &[f32::NAN, f32::INFINITY, -f32::INFINITY, 65504.0, 0.0, -3.0, 1e-30]));
    assets.insert("one.exr", exr(1, 1, &[0.5]));
    let limits = Limits::default();
    for map in ["wild.exr", "one.exr", "rough"] {
        for scale in [1e-6f32, -0.9, 40.0, 1e30] {
            let material = json!({ "color": [1, 1, 1], "cull": "none", "displacement": { "map": map, "scale": scale, "max_edge_px": 2 } });
            let bytes = serde_json::to_vec(&scene([0.0, 0.0, 3.5], material)).unwrap();
            let frame = tessel_core::render_scene(&bytes, &assets, &limits, &Cancel::new()).unwrap();
            assert!(frame.image.pixels.iter().all(|p| p.iter().all(|c| c.is_finite())), "{map} × {scale}");
            if map == "one.exr" || scale.abs() < 1.0 {
                assert_eq!(enclosed_background(&frame.image.pixels), 0, "{map} × {scale}");
            }
        }
    }
}
