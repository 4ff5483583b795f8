//! The command line, in-process: every subcommand, the exit codes of CONTRACT.md, the files it
//! writes, and that it reads nothing outside the maps folder.

use std::path::{Path, PathBuf};

use tessel_server::cli::run;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tessel-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tessel(args: &[&str]) -> i32 {
    run(std::iter::once("tessel").chain(args.iter().copied()))
}

#[test]
fn renders_the_default_scene_with_outputs_and_timings() {
    let out = tmp("default");
    let scene = fixtures().join("default/scene.json");
    let png = out.join("out.png");
    let timings = out.join("t.json");
    let code = tessel(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "--outputs",
        out.to_str().unwrap(),
        "--frames",
        "2",
        "--warm",
        "1",
        "--timings",
        timings.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (960, 540));
    // Not blank: many distinct colours.
    let mut colours: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    colours.sort();
    colours.dedup();
    assert!(colours.len() > 1000, "{} colours", colours.len());
    // The default scene is composited from two layers and an uploaded image: both layers are
    // outputs, with their depth.
    for layer in ["front", "back"] {
        assert!(out.join(format!("layer_{layer}.png")).is_file(), "{layer}");
        assert!(out.join(format!("depth_{layer}.exr")).is_file(), "{layer}");
    }
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&timings).unwrap()).unwrap();
    assert_eq!(t["frames_ms"].as_array().unwrap().len(), 2);
    for key in ["median_ms", "min_ms", "max_ms"] {
        assert!(t[key].as_f64().unwrap() > 0.0, "{key}");
    }
    assert!(t["passes_ms"]["front"].as_f64().unwrap() > 0.0);
    assert!(t["passes_ms"]["back"].as_f64().unwrap() > 0.0);
    assert!(t["passes_ms"]["composite"].as_f64().is_some());
    assert_eq!(t["stats"]["width"], 960);
    assert!(t["stats"]["triangles_in"].as_u64().unwrap() > 10_000);
}

#[test]
fn exr_output_is_float() {
    let out = tmp("exr");
    let scene = fixtures().join("default/scene.json");
    let exr = out.join("out.exr");
    assert_eq!(tessel(&["render", scene.to_str().unwrap(), "-o", exr.to_str().unwrap()]), 0);
    let bytes = std::fs::read(&exr).unwrap();
    assert_eq!(&bytes[..4], &[0x76, 0x2f, 0x31, 0x01], "EXR magic");
}

#[test]
fn exit_codes() {
    let out = tmp("codes");
    let bad_json = out.join("bad.json");
    std::fs::write(&bad_json, "{ not json").unwrap();
    let png = out.join("x.png");
    let p = png.to_str().unwrap();
    assert_eq!(tessel(&["render", bad_json.to_str().unwrap(), "-o", p]), 1);
    let huge = out.join("huge.json");
    std::fs::write(&huge, r#"{"image": {"width": 100000, "height": 100000}, "objects": []}"#).unwrap();
    assert_eq!(tessel(&["render", huge.to_str().unwrap(), "-o", p]), 3);
    assert_eq!(tessel(&["validate", huge.to_str().unwrap()]), 3);
    assert_eq!(tessel(&["render"]), 2, "usage");
    assert_eq!(tessel(&["frobnicate"]), 2, "usage");
    let missing = out.join("missing.json");
    std::fs::write(&missing, r#"{"objects": [{"gltf": "nowhere.glb"}]}"#).unwrap();
    assert_eq!(tessel(&["render", missing.to_str().unwrap(), "-o", p]), 1);
    assert_eq!(tessel(&["validate", missing.to_str().unwrap()]), 1);
    let ok = fixtures().join("default/scene.json");
    assert_eq!(tessel(&["validate", ok.to_str().unwrap()]), 0);
    assert_eq!(tessel(&["render", ok.to_str().unwrap(), "-o", out.join("x.tiff").to_str().unwrap()]), 2);
    assert_eq!(tessel(&["schema"]), 0);
    assert_eq!(tessel(&["default-scene"]), 0);
}

#[test]
fn names_never_leave_the_maps_folder() {
    // A secret next to (not inside) the maps folder: no scene name may reach it.
    let root = tmp("escape");
    let maps = root.join("maps");
    std::fs::create_dir_all(&maps).unwrap();
    std::fs::copy(fixtures().join("gltf/Duck.glb"), root.join("secret.glb")).unwrap();
    let png = root.join("x.png");
    for name in ["../secret.glb", "/etc/passwd", "maps/../../secret.glb", "..\\\\secret.glb"] {
        let scene = maps.join("scene.json");
        std::fs::write(&scene, format!(r#"{{"objects": [{{"gltf": "{name}"}}]}}"#)).unwrap();
        assert_eq!(tessel(&["render", scene.to_str().unwrap(), "-o", png.to_str().unwrap()]), 1, "{name}");
        assert!(!png.exists(), "{name} rendered");
    }
}

#[test]
fn the_embedded_default_scene_is_the_fixture() {
    let fixture = std::fs::read_to_string(fixtures().join("default/scene.json")).unwrap();
    assert_eq!(tessel_server::cli::DEFAULT_SCENE, fixture);
}

#[test]
fn the_default_scene_renders_from_embedded_assets_alone() {
    let json = tessel_server::cli::DEFAULT_SCENE.as_bytes();
    let assets = tessel_server::cli::default_assets();
    let scene = tessel_core::scene::parse(json).unwrap();
    assert!(tessel_core::scene::missing_assets(&scene, &assets).is_empty());
    let frame = tessel_core::render_scene(
        json,
        &assets,
        &tessel_core::Limits::default(),
        &tessel_core::Cancel::new(),
    )
    .unwrap();
    assert!(frame.stats.triangles_in > 10_000, "the duck is in");
}
