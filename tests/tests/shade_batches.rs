//! A sample's colour is its own. Shading reads maps in batches (a run of a triangle's samples,
//! or every run of a row that reads the same map), so what is next to a sample decides which
//! batch its lookup is in; it must change no bit of its colour. A grid of small spheres of
//! every batched program (colour maps through several filters, height and normal bump maps,
//! and a plain surface), none overlapping another on screen, rendered together is exactly
//! each sphere rendered alone.

use serde_json::{Value, json};
use tessel_core::{Assets, Cancel, Limits};

const W: u32 = 320;
const H: u32 = 160;

/// The materials the spheres cycle through.
fn materials() -> Value {
    json!({
        "trilinear": { "color": [1, 1, 1], "texture": { "map": "fine", "filter": "trilinear" } },
        "bilinear": { "color": [1, 1, 1], "texture": { "map": "coarse", "filter": "bilinear" } },
        "aniso": { "color": [1, 1, 1], "texture": { "map": "fine", "filter": "anisotropic", "anisotropy": 8 } },
        "height": { "color": [0.9, 0.5, 0.2], "bump": { "height": "dimples", "scale": 0.05, "filter": "trilinear" } },
        "normal": { "color": [0.4, 0.7, 0.9], "bump": { "normal": "coarse", "scale": 0.8, "filter": "trilinear" } },
        "unlit": { "color": [1, 1, 1], "unlit": true, "texture": { "map": "coarse", "filter": "trilinear" } },
        "plain": { "color": [0.7, 0.7, 0.7] }
    })
}

/// Sphere `i` of the grid (8 × 4, radius 0.4, centres 1 apart).
fn sphere(i: usize) -> Value {
    let names = ["trilinear", "height", "bilinear", "normal", "aniso", "unlit", "plain"];
    let (x, y) = ((i % 8) as f32 - 3.5, (i / 8) as f32 - 1.5);
    json!({
        "mesh": { "sphere": { "radius": 0.4, "segments": 14, "rings": 7 } },
        "material": names[i % names.len()],
        "transform": { "translate": [x, y, 0], "rotate_y": 15.0 * i as f32, "rotate_x": 20 }
    })
}

fn scene(objects: Vec<Value>) -> Value {
    json!({
        "image": { "width": W, "height": H, "samples": 1, "encoding": "linear" },
        "camera": { "eye": [0, 0.3, 7], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 36, "near": 0.1, "far": 50 },
        "background": [0, 0, 0, 0],
        "ambient": [0.1, 0.1, 0.1],
        "lights": [ { "directional": { "direction": [-0.4, -0.6, -1], "color": [1, 1, 1], "intensity": 1 } } ],
        "maps": {
            "fine": { "checker": { "size": 256, "checks": 32, "a": [1, 0.8, 0.2], "b": [0.1, 0.2, 0.6] } },
            "coarse": { "checker": { "size": 64, "checks": 4, "a": [0.9, 0.3, 0.9], "b": [0.5, 0.5, 1] } },
            "dimples": { "noise": { "size": 256, "scale": 24, "octaves": 1, "seed": 3, "low": [0, 0, 0], "high": [1, 1, 1] } }
        },
        "materials": materials(),
        "objects": objects
    })
}

fn render(doc: &Value) -> Vec<[f32; 4]> {
    let bytes = serde_json::to_vec(doc).unwrap();
    tessel_core::render_scene(&bytes, &Assets::new(), &Limits::default(), &Cancel::new())
        .expect("render")
        .image
        .pixels
}

#[test]
fn neighbours_of_other_maps_and_programs_change_no_bit_of_a_sample() {
    let n = 32;
    let together = render(&scene((0..n).map(sphere).collect()));
    let alone: Vec<Vec<[f32; 4]>> = (0..n).map(|i| render(&scene(vec![sphere(i)]))).collect();
    let (mut covered, mut mixed_rows) = (0, 0);
    for (k, px) in together.iter().enumerate() {
        let mut owners = alone.iter().enumerate().filter(|(_, a)| a[k][3] > 0.0);
        let owner = owners.next();
        assert!(owners.next().is_none(), "pixel {k}: two spheres overlap on screen, the test is void");
        match owner {
            Some((i, a)) => {
                covered += 1;
                assert_eq!(px.map(f32::to_bits), a[k].map(f32::to_bits), "pixel {k} of sphere {i}");
            }
            None => assert_eq!(*px, [0.0; 4], "pixel {k}: background"),
        }
    }
    // Rows that cross spheres of different maps (what puts runs of several maps in one row).
    for j in 0..H as usize {
        let row = |i: usize| alone[i][j * W as usize..(j + 1) * W as usize].iter().any(|p| p[3] > 0.0);
        mixed_rows += usize::from((0..n).filter(|&i| row(i)).count() >= 4);
    }
    assert!(covered > 18_000, "the spheres cover {covered} pixels");
    assert!(mixed_rows > 100, "{mixed_rows} rows cross four spheres or more");
}
