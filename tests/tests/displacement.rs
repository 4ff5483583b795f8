//! Displacement end to end: a displaced sphere has no cracks (no background pixel enclosed by
//! its coverage, from the side and over a pole, at fixed and adaptive levels), its silhouette
//! grows where a bump map's does not, scale 0 is the plain sphere, and the triangle limit is
//! checked before tessellating.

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
            // Both sides drawn: a surface displaced this far folds over itself in places, and a
            // fold's back faces are surface too (a crack would show the background either way).
            let material = json!({ "color": [1, 1, 1], "cull": "none", "displacement": d });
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
