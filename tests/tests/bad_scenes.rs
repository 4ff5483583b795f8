//! Scenes that must be refused, each with the right error variant at the exact JSON pointer,
//! plus SCENE.md's example (which must parse) and a no-panic sweep over mutated documents.

use tessel_core::assets::Assets;
use tessel_core::error::Error;
use tessel_core::limits::Limits;
use tessel_core::scene::{self, Scene, parse, parse_with, validate};

/// SCENE.md's example, verbatim.
const EXAMPLE: &str = include_str!("../../core/src/scene/example.json");

/// One box in the default layer, and whatever `extra` adds (a JSON fragment after a comma).
fn doc(extra: &str) -> String {
    let sep = if extra.is_empty() { "" } else { "," };
    format!(r#"{{ "objects": [ {{ "mesh": {{ "box": {{}} }} }} ]{sep} {extra} }}"#)
}

fn scene_error(json: &str) -> (String, String) {
    match parse(json.as_bytes()) {
        Err(Error::Scene { pointer, message }) => (pointer, message),
        other => panic!("expected Error::Scene for {json}, got {other:?}"),
    }
}

fn assert_scene_error(json: &str, pointer: &str) -> String {
    let (p, message) = scene_error(json);
    assert_eq!(p, pointer, "{message}");
    message
}

#[test]
fn malformed_json_gives_line_and_column() {
    let json = "{\n  \"objects\": [\n    { \"mesh\": { \"box\": {} } },\n  ]\n}";
    match parse(json.as_bytes()) {
        Err(Error::Json { line, column, .. }) => assert_eq!((line, column), (4, 3)),
        other => panic!("{other:?}"),
    }
    assert!(matches!(parse(b""), Err(Error::Json { line: 1, .. })));
    assert!(matches!(parse(br#"{ "objects": [] } trailing"#), Err(Error::Json { line: 1, column: 19, .. })));
}

#[test]
fn unknown_field_is_named_at_its_pointer() {
    let msg = assert_scene_error(
        &doc(r#""materials": { "ground": { "colour": [1, 1, 1] } }"#),
        "/materials/ground/colour",
    );
    assert!(msg.contains("unknown field `colour`") && msg.contains("`color`"), "{msg}");
    let msg = assert_scene_error(&doc(r#""camera": { "fov": 40 }"#), "/camera/fov");
    assert!(msg.contains("`fov_y`"), "{msg}");
}

#[test]
fn wrong_type_is_reported_at_the_value() {
    let msg = assert_scene_error(&doc(r#""image": { "width": "big" }"#), "/image/width");
    assert!(msg.contains("expected u32"), "{msg}");
    assert_scene_error(
        &doc(r#""lights": [ { "point": { "position": [1, 2] } } ]"#),
        "/lights/0/point/position",
    );
    assert_scene_error(r#"{ "objects": {} }"#, "/objects");
    assert_scene_error(r#"{ "image": {} }"#, "");
}

#[test]
fn unknown_variant_lists_the_expected_ones() {
    let msg = assert_scene_error(
        &doc(r#""materials": { "ground": { "texture": { "map": "a.png", "filter": "cubic" } } }"#),
        "/materials/ground/texture/filter",
    );
    assert!(msg.contains("unknown variant `cubic`"), "{msg}");
    for v in ["nearest", "bilinear", "trilinear", "anisotropic"] {
        assert!(msg.contains(v), "{msg}");
    }
    assert_scene_error(r#"{ "objects": [ { "mesh": { "cone": {} } } ] }"#, "/objects/0/mesh");
    assert_scene_error(&doc(r#""lights": [ { "point": {}, "spot": {} } ]"#), "/lights/0");
}

#[test]
fn negative_and_zero_sizes() {
    let msg = assert_scene_error(
        r#"{ "objects": [ { "mesh": { "plane": { "size": [-1, 10] } } } ] }"#,
        "/objects/0/mesh/plane/size",
    );
    assert!(msg.contains("greater than 0"), "{msg}");
    assert_scene_error(
        r#"{ "objects": [ { "mesh": { "box": { "size": [1, 1, 0] } } } ] }"#,
        "/objects/0/mesh/box/size",
    );
    assert_scene_error(
        r#"{ "objects": [ { "mesh": { "sphere": { "radius": -2 } } } ] }"#,
        "/objects/0/mesh/sphere/radius",
    );
    assert_scene_error(
        r#"{ "objects": [ { "mesh": { "sphere": { "segments": 2 } } } ] }"#,
        "/objects/0/mesh/sphere/segments",
    );
    // A negative count is a type error (u32), still at its pointer.
    assert_scene_error(&doc(r#""image": { "height": -5 }"#), "/image/height");
    assert_scene_error(&doc(r#""image": { "width": 0 }"#), "/image/width");
    assert_scene_error(
        r#"{ "objects": [ { "mesh": { "box": {} }, "transform": { "scale": [1, 0, 1] } } ] }"#,
        "/objects/0/transform/scale",
    );
}

#[test]
fn camera_ranges() {
    for fov in ["0", "180", "-10", "1e39"] {
        let msg = assert_scene_error(&doc(&format!(r#""camera": {{ "fov_y": {fov} }}"#)), "/camera/fov_y");
        assert!(msg.contains("fov_y"), "{msg}");
    }
    assert_scene_error(&doc(r#""camera": { "near": 10, "far": 10 }"#), "/camera/far");
    assert_scene_error(&doc(r#""camera": { "near": 5, "far": 1 }"#), "/camera/far");
    assert_scene_error(&doc(r#""camera": { "near": 0 }"#), "/camera/near");
    assert_scene_error(&doc(r#""camera": { "up": [0, 0, 0] }"#), "/camera/up");
    assert_scene_error(
        &doc(r#""camera": { "eye": [0, 5, 0], "target": [0, 0, 0], "up": [0, 2, 0] }"#),
        "/camera/up",
    );
    assert_scene_error(&doc(r#""camera": { "eye": [1, 2, 3], "target": [1, 2, 3] }"#), "/camera/target");
}

#[test]
fn huge_image_is_a_limit() {
    match parse(doc(r#""image": { "width": 100000, "height": 100000 }"#).as_bytes()) {
        Err(Error::Limit { pointer, what, actual, limit }) => {
            assert_eq!(
                (pointer.as_str(), what, actual, limit),
                ("/image/width", "image width", 100_000, 4096)
            );
        }
        other => panic!("{other:?}"),
    }
    let s: Scene =
        scene::parse_unvalidated(doc(r#""image": { "width": 100000, "height": 100000 }"#).as_bytes())
            .unwrap();
    let errors = validate(&s, &Limits::default());
    let pointers: Vec<_> = errors.iter().map(|e| e.pointer().unwrap()).collect();
    assert_eq!(pointers, ["/image/width", "/image/height"]);
}

#[test]
fn samples_must_be_a_square() {
    let msg = assert_scene_error(&doc(r#""image": { "samples": 3 }"#), "/image/samples");
    assert!(msg.contains("1, 4, 9, 16"), "{msg}");
    assert!(matches!(
        parse(doc(r#""image": { "samples": 25 }"#).as_bytes()),
        Err(Error::Limit { pointer, .. }) if pointer == "/image/samples"
    ));
}

#[test]
fn duplicate_object_names() {
    let json = r#"{ "objects": [ { "name": "a", "mesh": { "box": {} } }, { "name": "b", "mesh": { "box": {} } },
                                 { "name": "a", "mesh": { "box": {} } } ] }"#;
    let msg = assert_scene_error(json, "/objects/2/name");
    assert!(msg.contains("/objects/0"), "{msg}");
}

#[test]
fn duplicate_material_keys() {
    let msg = assert_scene_error(
        &doc(r#""materials": { "ground": { "color": [1, 0, 0] }, "ground": { "color": [0, 1, 0] } }"#),
        "/materials/ground",
    );
    assert!(msg.contains("duplicate"), "{msg}");
}

#[test]
fn dangling_material_name() {
    let json = r#"{ "materials": { "red": { "color": [1, 0, 0] } },
                    "objects": [ { "mesh": { "box": {} }, "material": "red" },
                                 { "mesh": { "box": {} }, "material": "green" } ] }"#;
    let msg = assert_scene_error(json, "/objects/1/material");
    assert!(msg.contains("\"green\"") && msg.contains("\"red\""), "{msg}");
}

#[test]
fn missing_assets_are_named_at_their_use() {
    let json = r#"{ "maps": { "check": { "checker": {} } },
                    "materials": { "m": { "texture": { "map": "check" } },
                                   "n": { "texture": { "map": "wood.png" } } },
                    "objects": [ { "mesh": { "box": {} }, "material": "m" }, { "gltf": "Duck.glb" } ] }"#;
    let s = parse(json.as_bytes()).unwrap();
    let mut assets = Assets::new();
    assets.insert("Duck.glb", vec![1u8, 2, 3]);
    match &scene::missing_assets(&s, &assets)[..] {
        [Error::MissingAsset { name, pointer }] => {
            assert_eq!((name.as_str(), pointer.as_str()), ("wood.png", "/materials/n/texture/map"));
        }
        other => panic!("{other:?}"),
    }
    assets.insert("wood.png", vec![0u8]);
    assert!(scene::missing_assets(&s, &assets).is_empty());
}

/// A composite `depth` operators deep: `{"over": [{"over": [... "main" ...], "main"]}, "main"]}`.
fn deep_composite(depth: usize) -> String {
    let mut c = String::from("\"main\"");
    for _ in 0..depth {
        c = format!(r#"{{ "over": [{c}, "main"] }}"#);
    }
    doc(&format!(r#""composite": {c}"#))
}

#[test]
fn deep_composite_over_the_limit() {
    let limits = Limits { max_composite_depth: 8, ..Limits::default() };
    assert!(parse_with(deep_composite(8).as_bytes(), &limits).is_ok());
    match parse_with(deep_composite(9).as_bytes(), &limits) {
        Err(Error::Limit { pointer, what, actual, limit }) => {
            assert_eq!((pointer.as_str(), what, actual, limit), ("/composite", "composite depth", 9, 8));
        }
        other => panic!("{other:?}"),
    }
    // Deeper than JSON nesting allows: a limit too, at the pointer where reading stopped.
    match parse(deep_composite(1000).as_bytes()) {
        Err(Error::Limit { pointer, what, .. }) => {
            assert!(pointer.starts_with("/composite/over/0/over/0/"), "{pointer}");
            assert_eq!(what, "JSON nesting depth");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_scene_md_example_parses() {
    let s = parse(EXAMPLE.as_bytes()).unwrap();
    assert!(validate(&s, &Limits::default()).is_empty());
    let features: Vec<String> = scene::unsupported(&s)
        .into_iter()
        .map(|e| match e {
            Error::Unsupported { feature, .. } => feature,
            other => panic!("{other:?}"),
        })
        .collect();
    // (Environment maps as the background have landed; reflections have not.)
    assert_eq!(features, ["reflections"]);
}

#[test]
fn json_schema_is_json_with_properties() {
    let schema = scene::json_schema();
    let text = serde_json::to_string(&schema).unwrap();
    let back: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(back["properties"].is_object());
    assert!(text.contains("\"properties\""));
}

/// Documents made from the example by truncating it and by replacing numbers.
fn mutations() -> Vec<String> {
    let mut out: Vec<String> = (0..EXAMPLE.len()).step_by(37).map(|n| EXAMPLE[..n].to_owned()).collect();
    let numbers: Vec<(usize, usize)> = number_spans(EXAMPLE);
    for (i, &(start, end)) in numbers.iter().enumerate() {
        let replacements = ["-1e39", "1e39", "\"x\"", "-1", "1e400", "0", "4294967296", "null", "[]", "{}"];
        for with in ["-1e39", replacements[i % 10], replacements[(i + 5) % 10]] {
            out.push(format!("{}{with}{}", &EXAMPLE[..start], &EXAMPLE[end..]));
        }
    }
    out
}

/// Byte spans of the JSON numbers in `s` (which has no digits inside its strings that matter:
/// a digit inside a string just makes another harmless mutation).
fn number_spans(s: &str) -> Vec<(usize, usize)> {
    let b = s.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && (i == 0 || !b[i - 1].is_ascii_alphanumeric()) {
            let start = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_digit() || b"-+.eE".contains(&b[i])) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

#[test]
fn no_input_panics() {
    let docs = mutations();
    assert!(docs.len() >= 200, "{}", docs.len());
    let assets = Assets::new();
    let mut accepted = 0;
    for d in &docs {
        if let Ok(s) = scene::parse_unvalidated(d.as_bytes()) {
            let _ = validate(&s, &Limits::default());
            let _ = scene::unsupported(&s);
            let _ = scene::missing_assets(&s, &assets);
            let _ = s.procedural_triangle_estimate();
            for o in &s.objects {
                let _ = o.transform.matrix();
            }
            let _ = serde_json::to_string(&s).unwrap();
        }
        if parse(d.as_bytes()).is_ok() {
            accepted += 1;
        }
    }
    // The sweep really does reach validation, and most mutations are refused.
    assert!(accepted > 0 && accepted < docs.len(), "{accepted} of {}", docs.len());
}
