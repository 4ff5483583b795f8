//! The AVX2 kernels against the scalar ones: the benchmark scenes rendered with each (the
//! scalar paths forced through `tessel_core::cpu::force_scalar`) are the same frames, bit for
//! bit. A test binary of its own, since the switch is process-wide. On a CPU without AVX2 both
//! renders take the scalar paths and the test says so. The lit program has no scalar kernel
//! of its own (the general program shades its runs without AVX2), so for it this is also the
//! check that it is the general program, bit for bit.

use tessel_core::{Assets, Cancel, Limits, Outputs};

const BENCH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/bench");
const GLTF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/gltf");

/// Every lit case of the lit program's kernel at once: specular highlights, partial alpha, a
/// mirrored model, vertex colours, a directional light's map filtered hard and wide, a spot
/// light's map, a point light's cube, a light with no shadow, and the light from behind;
/// interpolated perspective-correct, affine and flat.
fn lit_scene(interpolation: &str) -> Vec<u8> {
    serde_json::to_vec(&serde_json::json!({
        "image": { "width": 200, "height": 120, "samples": 1, "encoding": "linear" },
        "interpolation": interpolation,
        "camera": { "eye": [0, 3, 7], "target": [0, 0.5, 0], "up": [0, 1, 0], "fov_y": 45, "near": 0.1, "far": 50 },
        "background": [0.1, 0.1, 0.1, 1],
        "ambient": [0.05, 0.05, 0.05],
        "lights": [
            { "directional": { "direction": [0.4, -1, -0.3], "color": [1, 1, 1], "intensity": 0.7, "shadow": { "size": 256, "pcf": 1 } } },
            { "directional": { "direction": [-0.6, -0.5, 0.2], "color": [0.3, 0.4, 1], "intensity": 0.4, "shadow": { "size": 256, "pcf": 3 } } },
            { "spot": { "position": [2, 4, 2], "direction": [-0.4, -1, -0.4], "cone_angle": 35, "color": [1, 0.8, 0.5], "intensity": 12, "shadow": { "size": 256 } } },
            { "point": { "position": [-2, 2.5, 1], "color": [0.6, 1, 0.6], "intensity": 5, "shadow": { "size": 128, "pcf": 2 } } },
            { "directional": { "direction": [0, 1, 0], "color": [1, 0, 0], "intensity": 0.5 } }
        ],
        "materials": {
            "shiny": { "color": [0.8, 0.3, 0.2], "specular": 0.6, "shininess": 40 },
            "glass": { "color": [0.3, 0.6, 0.9], "alpha": 0.6, "specular": 0.3, "shininess": 12 },
            "floor": { "color": [0.7, 0.7, 0.7], "specular": 0 }
        },
        "objects": [
            { "mesh": { "plane": { "size": [10, 10] } }, "material": "floor" },
            { "mesh": { "sphere": { "radius": 0.8, "segments": 24, "rings": 12 } }, "material": "shiny", "transform": { "translate": [-1, 0.8, 0] } },
            { "mesh": { "box": { "size": [1, 1.2, 0.8] } }, "material": "glass", "transform": { "translate": [1.2, 0.6, 0.5], "rotate_y": 25, "scale": [-1, 1, 1] } },
            { "gltf": "BoxVertexColors.gltf", "transform": { "translate": [0, 1.8, -1], "rotate_x": 30, "scale": 0.8 } }
        ]
    }))
    .unwrap()
}

/// Every float of `scene`'s image and layers (colour and depth), as bits.
fn frame_bits(scene: &str) -> Vec<u32> {
    let json = match scene {
        "lit" => lit_scene("perspective"),
        "lit affine" => lit_scene("affine"),
        "lit flat" => lit_scene("flat"),
        _ => std::fs::read(format!("{BENCH}/{scene}")).unwrap(),
    };
    let mut assets = Assets::new();
    assets.insert("s4_mesh.glb", std::fs::read(format!("{BENCH}/s4_mesh.glb")).unwrap());
    assets.insert("BoxVertexColors.gltf", std::fs::read(format!("{GLTF}/BoxVertexColors.gltf")).unwrap());
    let limits = Limits::default();
    let parsed = tessel_core::scene::parse_with(&json, &limits).unwrap();
    let prepared = tessel_core::prepare(&parsed, &assets, &limits).unwrap();
    let f = tessel_core::render_with(&prepared, &Cancel::new(), Outputs { layers: true }).unwrap();
    let mut v: Vec<u32> = f.image.pixels.iter().flat_map(|p| p.map(f32::to_bits)).collect();
    for l in &f.layers {
        v.extend(l.color.pixels.iter().flat_map(|p| p.map(f32::to_bits)));
        v.extend(l.depth.depth.iter().map(|d| d.to_bits()));
    }
    v
}

#[test]
fn the_avx2_kernels_render_the_benchmark_scenes_bit_for_bit_as_the_scalar_ones() {
    let avx2 = tessel_core::cpu::avx2();
    if !avx2 {
        eprintln!("this CPU runs the scalar kernels only: both renders below take them");
    }
    for scene in [
        "s1_coarse_nearest.json",
        "s1_coarse_trilinear.json",
        "s1_fine_aniso16.json",
        "s4_gouraud.json",
        "s4_flat.json",
        // The lit program (its scalar path is the general program's).
        "s2_hard.json",
        "s2_pcf2x2.json",
        "lit",
        "lit affine",
        "lit flat",
    ] {
        tessel_core::cpu::force_scalar(false);
        assert_eq!(tessel_core::cpu::avx2(), avx2);
        let fast = frame_bits(scene);
        tessel_core::cpu::force_scalar(true);
        assert!(!tessel_core::cpu::avx2());
        let scalar = frame_bits(scene);
        tessel_core::cpu::force_scalar(false);
        assert_eq!(fast.len(), scalar.len(), "{scene}");
        let differing = fast.iter().zip(&scalar).filter(|(a, b)| a != b).count();
        assert_eq!(
            differing,
            0,
            "{scene}: {differing} of {} floats differ between the AVX2 and scalar kernels",
            fast.len()
        );
    }
}
