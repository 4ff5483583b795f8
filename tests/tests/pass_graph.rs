//! The pass graph end to end: a pass that writes a depth map, a later pass that samples it
//! through a material's colour map (the same sampler code as an uploaded map), the map's memory
//! kept from frame to frame, and a pass whose output nothing reads never run.

use glam::{DMat4, DVec3, Vec2, Vec3, Vec4};
use tessel_core::passes::{
    Compose, FaceCulling, Pass, PassGraph, PassKind, Prepared, Target, TargetId, TargetKind, Writes,
};
use tessel_core::shade::TextureBinding;
use tessel_core::shade::interp::Mode;
use tessel_core::texture::{Filter, Sampler, Wrap};
use tessel_tests::harness::{self, Camera, Object};

const W: u32 = 48;
const H: u32 = 32;

/// A camera whose clip space is world space: NDC x, y and z are the world's.
fn clip_camera() -> Camera {
    Camera {
        eye: DVec3::new(0.0, 0.0, 10.0),
        view_proj: DMat4::IDENTITY,
        inv_view_proj: DMat4::IDENTITY,
        width: W,
        height: H,
    }
}

/// A triangle that slopes in depth (object 0), and a quad over the whole window whose texture
/// coordinates put texel (i, j) of a `W × H` map at pixel (i, j) (object 1).
fn objects(colour_map: Option<TextureBinding>) -> Vec<Object> {
    let occluder = harness::mesh(
        vec![Vec3::new(-0.8, -0.8, -0.5), Vec3::new(0.9, -0.6, 0.3), Vec3::new(0.1, 0.9, 0.8)],
        vec![Vec4::ONE; 3],
        vec![0, 1, 2],
    );
    let mut screen = harness::mesh(
        vec![
            Vec3::new(-1.0, -1.0, 0.5),
            Vec3::new(1.0, -1.0, 0.5),
            Vec3::new(1.0, 1.0, 0.5),
            Vec3::new(-1.0, 1.0, 0.5),
        ],
        vec![],
        vec![0, 1, 2, 0, 2, 3],
    );
    screen.uvs = vec![Vec2::new(0.0, 1.0), Vec2::new(1.0, 1.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 0.0)];
    let mut quad = Object::unlit(screen);
    quad.material.maps.color = colour_map;
    vec![Object::unlit(occluder), quad]
}

fn target(name: &str, kind: TargetKind) -> Target {
    Target { name: name.into(), kind }
}

/// The frame: `probe` (the occluder's depth, as frame map 0), `unused` (a map nothing reads),
/// `main` (the quad sampling the probe) and the composite of `main`.
fn graph_prepared() -> Prepared {
    let cam = clip_camera();
    let p = harness::prepared(&cam, 1, Mode::Perspective, vec![]);
    // Frame map 0 follows the scene's maps (there are none).
    let binding = TextureBinding {
        map: p.maps.len() as u32,
        sampler: Sampler::new(Filter::Nearest, Wrap::Clamp),
        uv_set: 0,
        uv_transform: None,
    };
    let mut p = harness::prepared(&cam, 1, Mode::Perspective, objects(Some(binding)));
    let depth_view = |objects: Vec<usize>| {
        let mut v = p.camera.with_objects(objects);
        v.writes = Writes::DepthMap;
        v.culling = FaceCulling::All(tessel_core::raster::Cull::None);
        v
    };
    let targets = vec![
        target("probe", TargetKind::Map { slot: 0 }),
        target("main", TargetKind::Layer),
        target("image", TargetKind::Image),
        target("unused", TargetKind::Map { slot: 1 }),
    ];
    let pass = |name: &str, kind, reads: &[u32], writes| Pass {
        name: name.into(),
        kind,
        reads: reads.iter().map(|&t| TargetId(t)).collect(),
        writes: TargetId(writes),
    };
    let passes = vec![
        pass("main", PassKind::View(p.camera.with_objects(vec![1])), &[0], 1),
        pass("unused", PassKind::View(depth_view(vec![0, 1])), &[], 3),
        pass("probe", PassKind::View(depth_view(vec![0])), &[], 0),
        pass("composite", PassKind::Composite(Compose::Stack), &[1], 2),
    ];
    p.graph = PassGraph::new(targets, passes, TargetId(2)).expect("a well-formed graph");
    p
}

/// The occluder's depth, rendered as a layer of its own.
fn occluder_depth() -> Vec<f32> {
    let p = harness::prepared(&clip_camera(), 1, Mode::Perspective, objects(None));
    let p = p
        .with_layers(vec![tessel_core::passes::LayerPlan { name: "occluder".into(), objects: vec![0] }])
        .expect("layers");
    harness::render(&p).layers[0].depth.depth.clone()
}

#[test]
fn a_later_pass_samples_the_depth_map_an_earlier_pass_wrote() {
    let want = occluder_depth();
    assert!(want.iter().any(|&d| d < 1.0) && want.contains(&1.0), "the occluder covers part of the window");
    let p = graph_prepared();
    let frame = harness::render(&p);
    let names: Vec<&str> = frame.passes.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["probe", "main", "composite"], "run after what it reads; `unused` never runs");
    let main = &frame.layers[0];
    assert_eq!(main.name, "main");
    for (k, (c, &d)) in main.color.pixels.iter().zip(&want).enumerate() {
        // Unlit white times the nearest texel: the depth in every colour channel, opaque.
        assert_eq!(*c, [d, d, d, 1.0], "pixel {k}");
    }
}

#[test]
fn a_frame_map_renders_into_the_last_frames_memory_with_the_same_result() {
    let p = graph_prepared();
    let first = harness::render(&p);
    let bits =
        |f: &tessel_core::Frame| f.image.pixels.iter().flat_map(|c| c.map(f32::to_bits)).collect::<Vec<_>>();
    let want = bits(&first);
    p.recycle(first);
    for _ in 0..3 {
        // Whatever the kept buffers hold is overwritten: poison some more.
        let n = (W * H) as usize;
        p.targets.give_color(vec![[f32::NAN; 4]; n]);
        p.targets.give_depth(vec![f32::NAN; n]);
        let f = harness::render(&p);
        assert_eq!(bits(&f), want);
        p.recycle(f);
    }
}
