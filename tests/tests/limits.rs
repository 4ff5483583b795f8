//! Limits past what the fixed-point rasterizer can represent are errors, not panics, even when
//! a caller raises the configurable limits.

use tessel_core::error::Error;
use tessel_core::{Assets, Cancel, Limits};

#[test]
fn a_sample_grid_wider_than_fixed_point_allows_is_a_limit_error() {
    let limits = Limits { max_width: 100_000, ..Limits::default() };
    let json = br#"{"image": {"width": 40000, "height": 2}, "objects": [
        {"mesh": {"plane": {"size": [1, 1]}}}]}"#;
    match tessel_core::render_scene(json, &Assets::new(), &limits, &Cancel::new()) {
        Err(Error::Limit { actual, limit, .. }) => assert!(actual > limit, "{actual} {limit}"),
        other => panic!("expected a limit error, got {other:?}"),
    }
}

#[test]
fn the_default_limits_match_the_contract() {
    let l = Limits::default();
    assert_eq!((l.max_width, l.max_height, l.max_samples), (4096, 4096, 16));
    assert_eq!((l.max_map_side, l.max_map_bytes), (8192, 256 << 20));
    assert_eq!(l.max_triangles, 8_000_000);
    assert_eq!((l.max_shadow_size, l.max_cube_face), (8192, 2048));
    assert_eq!((l.max_layers, l.max_composite_depth), (32, 64));
    assert_eq!(l.render_time.as_secs(), 30);
}

#[test]
fn the_largest_allowed_image_renders() {
    // 4096 × 4096 × 16 samples is the contract's maximum: it must fit the rasterizer.
    let json = br#"{"image": {"width": 4096, "height": 16, "samples": 16}, "objects": [
        {"mesh": {"plane": {"size": [1, 1]}}}]}"#;
    let frame = tessel_core::render_scene(json, &Assets::new(), &Limits::default(), &Cancel::new()).unwrap();
    assert_eq!(frame.image.width, 4096);
}

#[test]
fn a_cancelled_render_stops_with_an_error() {
    let cancel = Cancel::new();
    cancel.cancel();
    let json = br#"{"objects": [{"mesh": {"sphere": {}}}]}"#;
    assert!(matches!(
        tessel_core::render_scene(json, &Assets::new(), &Limits::default(), &cancel),
        Err(Error::Cancelled(tessel_core::error::CancelReason::Cancelled))
    ));
    let past = Cancel::with_deadline(std::time::Instant::now());
    assert!(matches!(
        tessel_core::render_scene(json, &Assets::new(), &Limits::default(), &past),
        Err(Error::Cancelled(tessel_core::error::CancelReason::Deadline))
    ));
}

#[test]
fn set_up_stops_at_a_cancelled_token() {
    // A map to generate and a mesh to build: the set-up that a deadline must be able to stop.
    let json = br#"{"maps": {"n": {"noise": {"size": 512}}},
        "materials": {"m": {"texture": {"map": "n"}}},
        "objects": [{"mesh": {"sphere": {"segments": 64, "rings": 32}}, "material": "m"}]}"#;
    let scene = tessel_core::scene::parse_with(json, &Limits::default()).unwrap();
    let assets = Assets::new();
    assert!(tessel_core::prepare_with(&scene, &assets, &Limits::default(), &Cancel::new()).is_ok());
    let past = Cancel::with_deadline(std::time::Instant::now());
    assert!(matches!(
        tessel_core::prepare_with(&scene, &assets, &Limits::default(), &past),
        Err(Error::Cancelled(tessel_core::error::CancelReason::Deadline))
    ));
}
