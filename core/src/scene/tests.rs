//! Unit tests of the scene stage: defaults, pointers, the hand-written serde code, validation
//! order, queries and the unsupported list. Whole-document error cases are in
//! `tests/tests/bad_scenes.rs`.

use glam::{Mat4, Vec3};

use super::*;
use crate::assets::Assets;
use crate::error::Error;
use crate::limits::Limits;

/// SCENE.md's example, verbatim.
const EXAMPLE: &str = include_str!("example.json");

fn scene(json: &str) -> Scene {
    parse_unvalidated(json.as_bytes()).unwrap_or_else(|e| panic!("{e}"))
}

fn pointers(errors: &[Error]) -> Vec<&str> {
    errors.iter().map(|e| e.pointer().unwrap_or("<none>")).collect()
}

#[test]
fn minimal_scene_takes_every_default() {
    let s = parse(br#"{ "objects": [] }"#).unwrap();
    assert_eq!(s.version, 1);
    assert_eq!(s.image, ImageSpec::default());
    assert_eq!((s.image.width, s.image.height, s.image.samples), (1024, 768, 1));
    assert_eq!(s.camera, Camera::default());
    assert_eq!(s.interpolation, Interpolation::Perspective);
    assert_eq!(s.background, [0.0; 4]);
    assert_eq!(s.ambient, [0.05; 3]);
    assert!(s.lights.is_empty() && s.maps.is_empty() && s.materials.is_empty());
    assert!(s.environment.is_none() && s.composite.is_none());
}

#[test]
fn nested_defaults_fill_missing_fields() {
    let s = scene(
        r#"{ "objects": [ { "mesh": { "sphere": { "radius": 2 } } } ],
             "lights": [ { "spot": { "shadow": {} } } ],
             "materials": { "m": { "texture": { "map": "a.png" } } } }"#,
    );
    let o = &s.objects[0];
    assert_eq!(o.layer, "main");
    assert!(o.cast_shadows);
    assert_eq!(o.mesh, Some(MeshSource::Sphere(SphereMesh { radius: 2.0, segments: 32, rings: 16 })));
    let Light::Spot(spot) = &s.lights[0] else { panic!("not a spot") };
    assert_eq!((spot.cone_angle, spot.penumbra), (30.0, 5.0));
    assert_eq!(spot.shadow, Some(Shadow::default()));
    let t = s.materials["m"].texture.as_ref().unwrap();
    assert_eq!((t.filter, t.wrap, t.anisotropy, t.data), (Filter::Trilinear, Wrap::Repeat, 16, false));
}

#[test]
fn example_parses_validates_and_round_trips() {
    let s = parse(EXAMPLE.as_bytes()).unwrap();
    assert_eq!(s.objects.len(), 3);
    assert_eq!(s.layers(), ["back", "front"]);
    let text = serde_json::to_string(&s).unwrap();
    assert_eq!(parse(text.as_bytes()).unwrap(), s);
}

#[test]
fn pointers_escape_tilde_and_slash() {
    assert_eq!(pointer::join("/materials", "a/b~c"), "/materials/a~1b~0c");
    assert_eq!(pointer::field("/materials/a~1b~0c"), "a/b~c");
    assert_eq!(pointer::field("/environment/cube/5"), "cube[5]");
    let e = parse_unvalidated(br#"{ "objects": [], "materials": { "a/b": { "colour": 1 } } }"#).unwrap_err();
    assert_eq!(e.pointer(), Some("/materials/a~1b/colour"));
}

#[test]
fn duplicate_map_keys_are_rejected_at_the_second() {
    let e = parse_unvalidated(
        br#"{ "objects": [], "maps": { "c": { "checker": {} }, "d": { "noise": {} }, "c": { "noise": {} } } }"#,
    )
    .unwrap_err();
    assert!(
        matches!(&e, Error::Scene { pointer, message } if pointer == "/maps/c" && message.contains("`c`"))
    );
}

#[test]
fn transform_is_scale_then_x_y_z_then_translate() {
    let t = Transform {
        translate: [1.0, 2.0, 3.0],
        rotate_x: 90.0,
        rotate_y: 90.0,
        rotate_z: 0.0,
        scale: Scale::PerAxis([2.0, 1.0, 1.0]),
    };
    // x → scaled to (2,0,0); Rx keeps it; Ry(90°) takes +x to −z; then translated.
    let p = t.matrix().transform_point3(Vec3::X);
    assert!((p - Vec3::new(1.0, 2.0, 1.0)).length() < 1e-5, "{p}");
    // y → Rx(90°) takes +y to +z; Ry(90°) takes +z to +x.
    let q = t.matrix().transform_vector3(Vec3::Y);
    assert!((q - Vec3::X).length() < 1e-5, "{q}");
    assert_eq!(Transform::default().matrix(), Mat4::IDENTITY);
}

#[test]
fn scale_is_a_number_or_three() {
    let s = scene(
        r#"{ "objects": [ { "mesh": { "box": {} }, "transform": { "scale": 2 } },
                          { "mesh": { "box": {} }, "transform": { "scale": [1, 2, 3] } } ] }"#,
    );
    assert_eq!(s.objects[0].transform.scale, Scale::Uniform(2.0));
    assert_eq!(s.objects[1].transform.scale, Scale::PerAxis([1.0, 2.0, 3.0]));
}

#[test]
fn composite_forms_and_aliases() {
    let s = scene(
        r#"{ "objects": [ { "mesh": { "box": {} }, "layer": "a" } ],
             "composite": { "outside": [ { "atop": [ "a", { "offset": [3, -4], "image": "logo.png" } ] }, "bg.png" ] } }"#,
    );
    let c = s.composite.as_ref().unwrap();
    let Composite::Op { op: Operator::Out, a, b, alias: true } = c else { panic!("{c:?}") };
    assert_eq!(**b, Composite::Name("bg.png".into()));
    let Composite::Op { op: Operator::Atop, b: logo, .. } = &**a else { panic!("{a:?}") };
    assert_eq!(**logo, Composite::Image { image: "logo.png".into(), offset: [3, -4] });
    assert_eq!(c.depth(), 2);
    // Layer leaves are not maps; image leaves are, at pointers that follow the alias.
    let used = s.used_map_names();
    assert_eq!(
        used,
        [
            ("logo.png".to_owned(), "/composite/outside/0/atop/1/image".to_owned()),
            ("bg.png".to_owned(), "/composite/outside/1".to_owned()),
        ]
    );
    // Serialization keeps the alias.
    let json = serde_json::to_value(c).unwrap();
    assert!(json.get("outside").is_some(), "{json}");
}

#[test]
fn composite_objects_must_be_one_form() {
    for (doc, pointer) in [
        (r#"{ "over": ["a", "b"], "in": ["a", "b"] }"#, "/composite"),
        (r#"{ "image": "x.png", "over": ["a", "b"] }"#, "/composite"),
        (r#"{ "offset": [1, 2] }"#, "/composite"),
        (r#"{}"#, "/composite"),
        (r#"{ "over": ["a", { "under": ["b", "c"] }] }"#, "/composite/over/1"),
        (r#"{ "over": ["a", 7] }"#, "/composite/over/1"),
    ] {
        let json = format!(r#"{{ "objects": [], "composite": {doc} }}"#);
        let e = parse_unvalidated(json.as_bytes()).unwrap_err();
        assert!(matches!(e, Error::Scene { .. }), "{doc}: {e:?}");
        assert_eq!(e.pointer(), Some(pointer), "{doc}: {e}");
    }
}

#[test]
fn validate_reports_every_problem_in_document_order() {
    let s = scene(
        r#"{ "version": 2, "image": { "width": 0, "samples": 2 },
             "camera": { "fov_y": 200, "near": 0 },
             "ambient": [0, -1, 0],
             "materials": { "b": { "alpha": 2 }, "a": { "specular": -1 } },
             "objects": [ { "mesh": { "box": { "size": [1, 0, 1] } }, "material": "nope" } ] }"#,
    );
    let errors = validate(&s, &Limits::default());
    assert_eq!(
        pointers(&errors),
        [
            "/version",
            "/image/width",
            "/image/samples",
            "/camera/fov_y",
            "/camera/near",
            "/ambient",
            "/materials/a/specular",
            "/materials/b/alpha",
            "/objects/0/mesh/box/size",
            "/objects/0/material",
        ]
    );
    assert!(errors.iter().all(|e| matches!(e, Error::Scene { .. })), "{errors:?}");
}

#[test]
fn infinity_is_reported_once_at_its_field() {
    let s = scene(r#"{ "objects": [], "camera": { "fov_y": 1e39, "far": -1e39 } }"#);
    let errors = validate(&s, &Limits::default());
    assert_eq!(pointers(&errors), ["/camera/fov_y", "/camera/far"]);
    assert!(errors[0].to_string().contains("finite"), "{}", errors[0]);
}

#[test]
fn limits_are_the_ones_given() {
    let limits = Limits { max_width: 64, max_samples: 4, max_layers: 1, ..Limits::default() };
    let s = scene(
        r#"{ "image": { "width": 65, "samples": 9 },
             "objects": [ { "mesh": { "box": {} } }, { "mesh": { "box": {} }, "layer": "top" } ] }"#,
    );
    let errors = validate(&s, &limits);
    assert_eq!(pointers(&errors), ["/image/width", "/image/samples", "/objects/1/layer"]);
    assert!(errors.iter().all(|e| matches!(e, Error::Limit { .. })), "{errors:?}");
    let Error::Limit { what, actual, limit, .. } = &errors[2] else { unreachable!() };
    assert_eq!((*what, *actual, *limit), ("layers", 2, 1));
}

#[test]
fn exactly_one_source_rules() {
    let s = scene(
        r#"{ "environment": { "latlong": "sky.exr", "sphere": "s.png" },
             "materials": { "m": { "bump": { "scale": 2 } } },
             "objects": [ { "mesh": { "box": {} }, "gltf": "Duck.glb" }, {} ] }"#,
    );
    let errors = validate(&s, &Limits::default());
    assert_eq!(pointers(&errors), ["/environment", "/materials/m/bump", "/objects/0", "/objects/1"]);
}

#[test]
fn asset_names_stay_inside_the_maps_folder() {
    for bad in ["", "../x.png", "/etc/passwd", "a//b.png", "a/./b.png", "C:x.png", "a\\b.png", "x\u{0}.png"] {
        assert!(check_asset_name(bad).is_err(), "{bad:?}");
    }
    for good in ["rock.png", "textures/rock.png", "..rock.png", "Duck.glb"] {
        assert_eq!(check_asset_name(good), Ok(()), "{good:?}");
    }
    let s = scene(r#"{ "objects": [ { "gltf": "../secret.glb" } ] }"#);
    assert_eq!(pointers(&validate(&s, &Limits::default())), ["/objects/0/gltf"]);
    // A procedural name is no file name, so any name is fine for it.
    let s = scene(
        r#"{ "maps": { "../c": { "checker": {} } },
             "materials": { "m": { "texture": { "map": "../c" } } }, "objects": [] }"#,
    );
    assert!(validate(&s, &Limits::default()).is_empty());
}

#[test]
fn triangle_estimate_and_its_limit() {
    let s = scene(
        r#"{ "materials": { "d": { "displacement": { "map": "h.png", "level": 2 } } },
             "objects": [ { "mesh": { "plane": {} } }, { "mesh": { "box": {} } },
                          { "mesh": { "sphere": { "segments": 10, "rings": 5 } }, "material": "d" },
                          { "gltf": "Duck.glb" } ] }"#,
    );
    assert_eq!(s.procedural_triangle_estimate(), 2 + 12 + 2 * 10 * 4 * 16);
    let limits = Limits { max_triangles: 100, ..Limits::default() };
    let errors = validate(&s, &limits);
    assert!(
        matches!(&errors[..], [Error::Limit { pointer, actual: 1294, .. }] if pointer == "/objects/2"),
        "named at the displaced sphere, which makes most of them: {errors:?}"
    );
}

#[test]
fn used_names_and_missing_assets() {
    let s = parse(EXAMPLE.as_bytes()).unwrap();
    let used: Vec<String> = s.used_map_names().into_iter().map(|(_, p)| p).collect();
    assert_eq!(
        used,
        [
            "/environment/cube/0",
            "/environment/cube/1",
            "/environment/cube/2",
            "/environment/cube/3",
            "/environment/cube/4",
            "/environment/cube/5",
            "/materials/ground/texture/map",
            "/materials/orange/bump/height",
            "/materials/rock/texture/map",
            "/materials/rock/displacement/map",
        ]
    );
    assert_eq!(s.used_model_names(), [("Duck.glb".to_owned(), "/objects/2/gltf".to_owned())]);

    let mut assets = Assets::new();
    for name in ["px.png", "nx.png", "py.png", "ny.png", "pz.png", "nz.png", "dimples.png", "rock.png"] {
        assets.insert(name, vec![0u8]);
    }
    let missing = missing_assets(&s, &assets);
    let got: Vec<(&str, &str)> = missing
        .iter()
        .map(|e| match e {
            Error::MissingAsset { name, pointer } => (name.as_str(), pointer.as_str()),
            other => panic!("{other:?}"),
        })
        .collect();
    // `checker` is procedural, so never missing.
    assert_eq!(
        got,
        [("rock_height.exr", "/materials/rock/displacement/map"), ("Duck.glb", "/objects/2/gltf")]
    );
}

#[test]
fn unsupported_lists_the_examples_features() {
    let s = parse(EXAMPLE.as_bytes()).unwrap();
    let errors = unsupported(&s);
    assert!(errors.iter().all(|e| matches!(e, Error::Unsupported { .. })));
    assert_eq!(pointers(&errors), ["/materials/mirror/reflection"]);
    assert!(unsupported(&parse(br#"{ "objects": [ { "mesh": { "box": {} } } ] }"#).unwrap()).is_empty());
}

#[test]
fn schema_describes_the_format() {
    let schema = json_schema();
    let props = schema["properties"].as_object().expect("properties");
    for key in ["version", "image", "camera", "lights", "maps", "materials", "objects", "composite"] {
        assert!(props.contains_key(key), "{key}");
    }
    assert_eq!(schema["required"], serde_json::json!(["objects"]));
    assert_eq!(schema["additionalProperties"], false);
    let text = schema.to_string();
    assert!(text.contains("Vertical field of view in degrees"), "doc comments become descriptions");
    assert!(text.contains("\"inside\""), "composite aliases are in the schema");
    let ambient = &schema["properties"]["ambient"]["default"];
    assert_eq!(*ambient, serde_json::json!([0.05, 0.05, 0.05]), "f32 defaults as written");
}
