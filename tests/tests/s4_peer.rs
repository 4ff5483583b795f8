//! S4 (a million small triangles) against the llvmpipe peer's own images, rendered by
//! `../shared/peers/llvmpipe.sh --only s4 --save DIR` and kept in fixtures/reference/:
//! the same coverage to the pixel (no holes, nothing extra), and the same colours within the
//! 1 LSB that float rounding order allows.

use std::path::{Path, PathBuf};

use tessel_core::output::encode::to_rgba8;
use tessel_core::{Assets, Cancel, Limits};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures")
}

fn render(variant: &str) -> (u32, u32, Vec<[u8; 3]>) {
    let json = std::fs::read(fixtures().join(format!("bench/s4_{variant}.json"))).unwrap();
    let mut assets = Assets::new();
    assets.insert("s4_mesh.glb", std::fs::read(fixtures().join("bench/s4_mesh.glb")).unwrap());
    let scene = tessel_core::scene::parse(&json).unwrap();
    let prepared = tessel_core::prepare(&scene, &assets, &Limits::default()).unwrap();
    let frame = tessel_core::render(&prepared, &Cancel::new()).unwrap();
    let px = frame.image.pixels.iter().map(|&p| {
        let c = to_rgba8(p, prepared.encoding);
        [c[0], c[1], c[2]]
    });
    (frame.image.width, frame.image.height, px.collect())
}

fn compare(variant: &str, max_over_1: usize, max_diff: u8) {
    let peer =
        image::open(fixtures().join(format!("reference/s4_{variant}_llvmpipe.png"))).unwrap().to_rgb8();
    let (w, h, ours) = render(variant);
    assert_eq!((w, h), peer.dimensions());
    let clear = [26u8, 26, 31];
    let (mut holes, mut extra, mut covered, mut differ, mut over_1, mut worst) = (0, 0, 0, 0, 0, 0u8);
    for (o, p) in ours.iter().zip(peer.pixels()) {
        let (a, b) = (*o != clear, p.0 != clear);
        holes += (b && !a) as usize;
        extra += (a && !b) as usize;
        covered += a as usize;
        let d = (0..3).map(|k| o[k].abs_diff(p.0[k])).max().unwrap();
        differ += (d > 0) as usize;
        over_1 += (d > 1) as usize;
        worst = worst.max(d);
    }
    eprintln!(
        "s4_{variant}: covered {covered}, holes {holes}, extra {extra}, differing {differ}, >1 LSB {over_1}, max {worst}"
    );
    assert_eq!(covered, 1_291_318, "SCENES.md gives the coverage");
    assert_eq!(holes, 0);
    assert_eq!(extra, 0);
    assert!(over_1 <= max_over_1 && worst <= max_diff, "{over_1} pixels over 1 LSB, max {worst}");
    assert!(differ < 500, "{differ} pixels differ");
}

#[test]
fn gouraud_matches_the_peer() {
    compare("gouraud", 0, 1);
}

#[test]
fn flat_matches_the_peer() {
    // Flat colour jumps between triangles, so a depth tie resolved the other way shows as a
    // few LSB on a handful of pixels.
    compare("flat", 80, 6);
}
