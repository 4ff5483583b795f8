//! The AVX2 kernels against the scalar ones: the benchmark scenes rendered with each (the
//! scalar paths forced through `tessel_core::cpu::force_scalar`) are the same frames, bit for
//! bit. A test binary of its own, since the switch is process-wide. On a CPU without AVX2 both
//! renders take the scalar paths and the test says so.

use tessel_core::{Assets, Cancel, Limits, Outputs};

const BENCH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/bench");

/// Every float of `scene`'s image and layers (colour and depth), as bits.
fn frame_bits(scene: &str) -> Vec<u32> {
    let json = std::fs::read(format!("{BENCH}/{scene}")).unwrap();
    let mut assets = Assets::new();
    assets.insert("s4_mesh.glb", std::fs::read(format!("{BENCH}/s4_mesh.glb")).unwrap());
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
