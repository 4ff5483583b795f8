//! Render targets kept across frames (`Prepared::recycle`): a frame rendered into the buffers
//! of an earlier one is bit for bit the frame rendered into fresh ones. The handed-back
//! buffers are poisoned with NaN first, so a pixel or depth that a pass forgot to write shows.
//! Each case also checks that the buffers were really taken again (else it proves nothing).

use std::collections::HashSet;

use serde_json::{Value, json};
use tessel_core::{Cancel, Frame, Limits, Outputs, Prepared};

fn prepare(scene: &Value, assets: &tessel_core::Assets) -> Prepared {
    let bytes = serde_json::to_vec(scene).unwrap();
    let limits = Limits::default();
    let parsed = tessel_core::scene::parse_with(&bytes, &limits).unwrap();
    tessel_core::prepare(&parsed, assets, &limits).unwrap()
}

fn render(p: &Prepared, outputs: Outputs) -> Frame {
    tessel_core::render_with(p, &Cancel::new(), outputs).unwrap()
}

/// Every float of the frame's image, layer colours and depths, as bits.
fn bits(f: &Frame) -> Vec<u32> {
    let mut v: Vec<u32> = f.image.pixels.iter().flat_map(|p| p.map(f32::to_bits)).collect();
    for l in &f.layers {
        v.extend(l.color.pixels.iter().flat_map(|p| p.map(f32::to_bits)));
        v.extend(l.depth.depth.iter().map(|d| d.to_bits()));
    }
    v
}

fn buffers(f: &Frame) -> HashSet<usize> {
    let mut s = HashSet::from([f.image.pixels.as_ptr() as usize]);
    for l in &f.layers {
        s.insert(l.color.pixels.as_ptr() as usize);
        if !l.depth.depth.is_empty() {
            s.insert(l.depth.depth.as_ptr() as usize);
        }
    }
    s
}

/// Renders `p` fresh; then, three times, a frame that keeps every buffer, poisons them all and
/// hands them back (and nothing else: the kept buffers are freed first), and a frame of
/// `outputs` into them.
fn check(name: &str, p: &Prepared, outputs: Outputs) {
    let expected = bits(&render(p, outputs));
    for round in 0..3 {
        p.targets.clear();
        let mut previous = render(p, Outputs { layers: true });
        let mut given = buffers(&previous);
        previous.image.pixels.fill([f32::NAN; 4]);
        for l in &mut previous.layers {
            l.color.pixels.fill([f32::NAN; 4]);
            l.depth.depth.fill(f32::NAN);
        }
        p.recycle(previous);
        let f = render(p, outputs);
        given.retain(|b| buffers(&f).contains(b));
        assert!(!given.is_empty(), "{name}, round {round}: no handed-back buffer was taken again");
        let got = bits(&f);
        let differing = got.iter().zip(&expected).filter(|(a, b)| a != b).count();
        eprintln!("{name}, round {round}: {} buffers reused, {differing} floats differ", given.len());
        assert_eq!(got.len(), expected.len());
        assert_eq!(differing, 0, "{name}, round {round}: a recycled buffer leaked into the frame");
    }
}

fn scene(samples: u32, layers: Value, composite: Option<Value>) -> Value {
    let mut s = json!({
        "image": { "width": 203, "height": 141, "samples": samples },
        "camera": { "eye": [0, 1.2, 3], "target": [0, 0.4, 0], "up": [0, 1, 0], "fov_y": 50, "near": 0.1, "far": 50 },
        "background": [0.2, 0.3, 0.5, 1],
        "lights": [ { "directional": { "direction": [-0.3, -1, -0.4], "color": [1, 1, 1], "intensity": 2 } } ],
        "maps": { "c": { "checker": { "size": 64, "checks": 8, "a": [0.9, 0.8, 0.2], "b": [0.1, 0.2, 0.6] } } },
        "materials": {
            "ground": { "color": [1, 1, 1], "texture": { "map": "c", "filter": "trilinear" } },
            "glass": { "color": [0.8, 0.3, 0.2], "alpha": 0.5 }
        },
        "objects": [
            { "mesh": { "plane": { "size": [6, 6], "uv_scale": [4, 4] } }, "material": "ground" },
            { "mesh": { "sphere": { "radius": 0.5 } }, "transform": { "translate": [0.3, 0.5, 0] },
              "material": "glass", "layer": "front" }
        ]
    });
    if layers == json!(1) {
        s["objects"][1].as_object_mut().unwrap().remove("layer");
    }
    if let Some(c) = composite {
        s["composite"] = c;
    }
    s
}

#[test]
fn a_frame_rendered_into_recycled_buffers_is_the_fresh_frame() {
    let none = tessel_core::Assets::new();
    let keep = Outputs { layers: true };
    let image_only = Outputs { layers: false };
    // One layer, one sample per pixel: shaded straight into the frame and composited over the
    // background there (the fused path), and with the layer kept.
    let one = prepare(&scene(1, json!(1), None), &none);
    check("one layer, fused", &one, image_only);
    check("one layer, kept", &one, keep);
    // Supersampled: tiles of samples box-filtered into the frame.
    let ss = prepare(&scene(4, json!(1), None), &none);
    check("one layer, 2×2 samples", &ss, image_only);
    // Two layers stacked over the background, kept and composited in place.
    let two = prepare(&scene(4, json!(2), None), &none);
    check("two layers, kept", &two, keep);
    check("two layers, in place", &two, image_only);
    // A composite expression (its own output buffer).
    let expr = json!({ "xor": ["front", "main"] });
    let comp = prepare(&scene(1, json!(2), Some(expr)), &none);
    check("composite expression", &comp, keep);
    check("composite expression, image only", &comp, image_only);
}
