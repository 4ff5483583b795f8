//! Shadow maps against exact shadows: a sphere floating over a plane under a directional light,
//! seen from above; each ground pixel's exact shadow found by casting a ray from its ground
//! point towards the light against the analytic sphere. Misclassified pixels as a fraction of
//! the exact shadow's area, for map sizes 512 to 4096 and each filter width.

use glam::DVec3;
use serde_json::{Value, json};
use tessel_core::{Assets, Cancel, Limits};

const N: u32 = 256;
/// The sphere: centre and radius.
const CENTRE: DVec3 = DVec3::new(0.3, 1.4, -0.2);
const RADIUS: f64 = 0.8;
/// The camera.
const EYE: DVec3 = DVec3::new(0.0, 9.0, 3.0);
const FOV_Y: f64 = 45.0;

/// Direction the light travels at `elevation` degrees above the horizon (from behind the
/// scene, as the camera sees it).
fn light_direction(elevation: f64) -> DVec3 {
    let e = elevation.to_radians();
    DVec3::new(0.6 * e.cos(), -e.sin(), 0.8 * e.cos())
}

/// The box sweep's light: from the camera's side, so the box's lit faces are seen.
fn front_light(elevation: f64) -> DVec3 {
    let e = elevation.to_radians();
    DVec3::new(0.6 * e.cos(), -e.sin(), -0.8 * e.cos())
}

fn scene(size: u32, pcf: u32, elevation: f64) -> Value {
    let d = light_direction(elevation);
    json!({
        "image": { "width": N, "height": N, "samples": 1, "encoding": "linear" },
        "camera": { "eye": EYE.to_array(), "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": FOV_Y, "near": 0.1, "far": 50 },
        "background": [0, 0, 0, 1],
        "ambient": [0.2, 0.2, 0.2],
        "lights": [ { "directional": { "direction": d.to_array(), "color": [1, 1, 1], "intensity": 0.8,
                      "shadow": { "size": size, "pcf": pcf } } } ],
        "materials": { "white": { "color": [1, 1, 1], "specular": 0 } },
        "objects": [
            { "mesh": { "plane": { "size": [12, 12] } }, "material": "white" },
            { "mesh": { "sphere": { "radius": RADIUS, "segments": 96, "rings": 48 } },
              "transform": { "translate": CENTRE.to_array() }, "material": "white" }
        ]
    })
}

fn render(doc: &Value) -> Vec<[f32; 4]> {
    let bytes = serde_json::to_vec(doc).unwrap();
    tessel_core::render_scene(&bytes, &Assets::new(), &Limits::default(), &Cancel::new())
        .expect("render")
        .image
        .pixels
}

/// The nearest positive hit of the ray `o + t·d` with the sphere, if any.
fn hit_sphere(o: DVec3, d: DVec3) -> Option<f64> {
    let oc = o - CENTRE;
    let (b, c) = (oc.dot(d), oc.length_squared() - RADIUS * RADIUS);
    let disc = b * b - c * d.length_squared();
    if disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / d.length_squared();
    (t > 1e-9).then_some(t)
}

/// The camera's ray (unit) through window position `(x, y)` of the N × N image.
fn camera_ray(x: f64, y: f64) -> DVec3 {
    let f = (DVec3::ZERO - EYE).normalize();
    let s = f.cross(DVec3::Y).normalize();
    let u = s.cross(f);
    let t = (FOV_Y.to_radians() / 2.0).tan();
    let (nx, ny) = ((2.0 * x / N as f64 - 1.0) * t, (1.0 - 2.0 * y / N as f64) * t);
    (f + s * nx + u * ny).normalize()
}

/// Per pixel: `None` where the camera's ray misses the ground or meets the sphere first (or
/// comes within a pixel of its outline), else whether the ground point is in the exact shadow.
fn exact(elevation: f64) -> Vec<Option<bool>> {
    let to_light = -light_direction(elevation);
    let ray = camera_ray;
    let mut out = Vec::with_capacity((N * N) as usize);
    for j in 0..N {
        for i in 0..N {
            let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
            let d = ray(x, y);
            // Near the sphere's outline on screen: not scored.
            let near_outline = [(-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0)]
                .iter()
                .any(|&(dx, dy)| hit_sphere(EYE, ray(x + dx, y + dy)).is_some());
            if hit_sphere(EYE, d).is_some() || near_outline || d.y >= 0.0 {
                out.push(None);
                continue;
            }
            let g = EYE + d * (-EYE.y / d.y);
            if g.x.abs() > 5.5 || g.z.abs() > 5.5 {
                out.push(None);
                continue;
            }
            out.push(Some(hit_sphere(g, to_light).is_some()));
        }
    }
    out
}

/// Misclassified ground pixels over the exact shadow's pixels (a pixel is in shadow where its
/// light is under half the lit value).
fn misclassified(px: &[[f32; 4]], want: &[Option<bool>], elevation: f64) -> (f64, usize) {
    let lit = 0.2 + 0.8 * elevation.to_radians().sin() as f32;
    let threshold = 0.2 + 0.5 * (lit - 0.2);
    let (mut wrong, mut area) = (0usize, 0usize);
    for (p, w) in px.iter().zip(want) {
        let Some(shadowed) = *w else { continue };
        assert!(p.iter().all(|c| c.is_finite()));
        area += usize::from(shadowed);
        wrong += usize::from((p[0] < threshold) != shadowed);
    }
    (wrong as f64 / area.max(1) as f64, area)
}

#[test]
fn a_floating_sphere_s_shadow_against_the_ray_cast_one() {
    let elevation = 55.0;
    let want = exact(elevation);
    // The map over the whole ground (not fitted to the sphere's shadow alone), so that its
    // texels are the size a scene's whole view would give them.
    let whole = |size, pcf| {
        let mut doc = scene(size, pcf, elevation);
        doc["lights"][0]["directional"]["shadow"]["bounds"] =
            json!({ "min": [-6, 0, -6], "max": [6, 2.5, 6] });
        doc
    };
    let mut at_2048 = Vec::new();
    let mut first_last = Vec::new();
    for size in [512, 1024, 2048, 4096] {
        for pcf in [1, 2, 3, 5] {
            let (f, area) = misclassified(&render(&whole(size, pcf)), &want, elevation);
            eprintln!("map {size} pcf {pcf}: {:.4} of {area} shadow pixels misclassified", f);
            assert!(area > 2000, "the exact shadow covers {area} pixels");
            if size == 2048 {
                at_2048.push((pcf, f));
            }
            if pcf == 1 && (size == 512 || size == 4096) {
                first_last.push(f);
            }
        }
    }
    // The map's texel size counts (512: 25 pixels wrong, 4096: 6, at the sphere's facets).
    assert!(first_last[1] < first_last[0] / 2.0, "a larger map is sharper: {first_last:?}");
    // Measured at 2048: 0.0009 (pcf 1), 0.0018 (2), 0.0009 (3), 0.0009 (5) of 2220 pixels.
    for (pcf, f) in at_2048 {
        let bound = 0.003;
        assert!(f < bound, "map 2048, pcf {pcf}: {f} of the shadow misclassified");
    }
}

/// A box resting on the ground: its lowest and highest corners.
type Cuboid = (DVec3, DVec3);

/// The boxes of the sweep: a block, and a slab 2 cm thick (which shows any gap between a
/// contact edge and its shadow: a thick caster's shadow starts at its far side's lit faces).
const BOXES: [Cuboid; 2] = [
    (DVec3::new(-0.6, 0.0, -0.8), DVec3::new(1.0, 1.0, 0.4)),
    (DVec3::new(-0.6, 0.0, -0.8), DVec3::new(1.0, 0.02, 0.4)),
];

/// The nearest positive hit of `o + t·d` with box `bx` and the outward normal there.
fn hit_box(bx: Cuboid, o: DVec3, d: DVec3) -> Option<(f64, DVec3)> {
    let (lo, hi) = bx;
    let (mut t0, mut t1, mut n) = (1e-9, f64::INFINITY, DVec3::ZERO);
    for k in 0..3 {
        let (a, b) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
        let (near, far) = if a < b { (a, b) } else { (b, a) };
        if near > t0 {
            t0 = near;
            n = DVec3::ZERO;
            n[k] = -d[k].signum();
        }
        t1 = t1.min(far);
    }
    (t0 <= t1 && n != DVec3::ZERO).then_some((t0, n))
}

/// What each pixel of the box scene should be: off the scene (`None`), ground in or out of the
/// exact shadow, or a box face and its normal.
#[derive(Clone, Copy)]
enum Exact {
    Ground { shadowed: bool },
    Face { normal: DVec3 },
}

fn exact_box(bx: Cuboid, elevation: f64) -> Vec<Option<Exact>> {
    let to_light = -front_light(elevation);
    let ray = camera_ray;
    let mut out = Vec::with_capacity((N * N) as usize);
    for j in 0..N {
        for i in 0..N {
            let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
            let d = ray(x, y);
            let hit = hit_box(bx, EYE, d);
            // Within a pixel of an outline or an edge of the box: not scored.
            let around = [(-1.0, 0.0), (1.0, 0.0), (0.0, -1.0), (0.0, 1.0)]
                .map(|(dx, dy)| hit_box(bx, EYE, ray(x + dx, y + dy)).map(|h| h.1));
            if around.iter().any(|a| *a != hit.map(|h| h.1)) {
                out.push(None);
                continue;
            }
            if let Some((_, normal)) = hit {
                out.push(Some(Exact::Face { normal }));
                continue;
            }
            let g = EYE + d * (-EYE.y / d.y);
            if d.y >= 0.0 || g.x.abs() > 5.5 || g.z.abs() > 5.5 {
                out.push(None);
                continue;
            }
            out.push(Some(Exact::Ground { shadowed: hit_box(bx, g, to_light).is_some() }));
        }
    }
    out
}

#[test]
fn the_default_shadow_has_no_acne_and_no_gap_from_overhead_to_grazing() {
    // A box resting on the plane, `"shadow": {}`: acne = lit pixels wrongly dark, on the
    // ground and on the box's faces that face the light; a gap = ground the box shadows that
    // is lit (peter-panning shows as a lit band along the contact edge).
    for (bx, elevation) in BOXES
        .iter()
        .flat_map(|&b| [89.0, 75.0, 60.0, 45.0, 30.0, 20.0, 10.0, 5.0, 3.0, 2.0, 1.0].map(|e| (b, e)))
    {
        let want = exact_box(bx, elevation);
        let mut doc = scene(2048, 3, elevation);
        doc["lights"][0]["directional"]["shadow"] = json!({});
        doc["lights"][0]["directional"]["direction"] = json!(front_light(elevation).to_array());
        let (lo, hi) = bx;
        let size = hi - lo;
        doc["objects"][1] = json!({ "mesh": { "box": { "size": size.to_array() } },
            "transform": { "translate": ((lo + hi) * 0.5).to_array() }, "material": "white" });
        let px = render(&doc);
        let l = -front_light(elevation);
        let (mut acne, mut lit_px, mut gaps, mut dark_px, mut face_acne, mut face_px) = (0, 0, 0, 0, 0, 0);
        for (p, w) in px.iter().zip(&want) {
            assert!(p.iter().all(|c| c.is_finite()), "elevation {elevation}: not finite");
            let half = |cos: f64| 0.2 + 0.4 * cos as f32;
            match *w {
                Some(Exact::Ground { shadowed: false }) => {
                    lit_px += 1;
                    acne += usize::from(p[0] < half(l.y));
                }
                Some(Exact::Ground { shadowed: true }) => {
                    dark_px += 1;
                    gaps += usize::from(p[0] >= half(l.y));
                }
                Some(Exact::Face { normal }) if normal.dot(l) > 0.2 => {
                    face_px += 1;
                    face_acne += usize::from(p[0] < half(normal.dot(l)));
                }
                _ => {}
            }
        }
        eprintln!(
            "box {:.2} high, elevation {elevation}: ground acne {acne} of {lit_px}, gaps {gaps} of {dark_px}, face acne {face_acne} of {face_px}",
            hi.y
        );
        // Measured: no acne anywhere, gaps of at most 3 pixels (the shadow's outline); a band
        // along the slab's edge a pixel wide would be dozens.
        assert!(
            acne <= 2 && face_acne == 0,
            "{:.2} high, elevation {elevation}: acne {acne} + {face_acne}",
            hi.y
        );
        assert!(gaps <= 6, "{:.2} high, elevation {elevation}: {gaps} shadowed pixels lit", hi.y);
        assert!(lit_px > 50_000 && px.iter().any(|p| p[0] > 0.25), "elevation {elevation}: the frame is lit");
    }
}

/// The room of the point-light test: its half-extents (centred at the origin) and light.
const ROOM: DVec3 = DVec3::new(3.0, 2.0, 4.0);
const BULB: DVec3 = DVec3::new(0.1, 0.4, -0.2);
/// The occluder, placed so its shadow falls where three cube faces meet (the light's (1, −1, 1)
/// diagonal).
const BALL: (DVec3, f64) = (DVec3::new(1.0, -0.5, 1.1), 0.35);

fn hit_ball(o: DVec3, d: DVec3) -> Option<f64> {
    let (c, r) = BALL;
    let oc = o - c;
    let (a, b, cc) = (d.length_squared(), oc.dot(d), oc.length_squared() - r * r);
    let disc = b * b - a * cc;
    (disc >= 0.0).then(|| (-b - disc.sqrt()) / a).filter(|&t| t > 1e-9)
}

#[test]
fn a_point_light_s_cube_has_no_seam_against_the_ray_cast_shadow() {
    let (w, h) = (320u32, 240u32);
    let eye = DVec3::new(-2.2, 1.2, 3.3);
    let target = DVec3::new(0.8, -1.2, 0.0);
    let (ambient, intensity) = (0.05, 3.0);
    for pcf in [1, 3] {
        let doc = json!({
            "image": { "width": w, "height": h, "samples": 1, "encoding": "linear" },
            "camera": { "eye": eye.to_array(), "target": target.to_array(), "up": [0, 1, 0], "fov_y": 80, "near": 0.05, "far": 20 },
            "background": [1, 0, 1, 1],
            "ambient": [ambient, ambient, ambient],
            "lights": [ { "point": { "position": BULB.to_array(), "color": [1, 1, 1], "intensity": intensity,
                          "shadow": { "size": 1024, "pcf": pcf } } } ],
            "materials": { "wall": { "color": [1, 1, 1], "specular": 0, "cull": "none" },
                           "ball": { "color": [1, 1, 1], "specular": 0 } },
            "objects": [
                { "mesh": { "box": { "size": (ROOM * 2.0).to_array() } }, "material": "wall" },
                { "mesh": { "sphere": { "radius": BALL.1, "segments": 64, "rings": 32 } },
                  "transform": { "translate": BALL.0.to_array() }, "material": "ball" }
            ]
        });
        let px = render(&doc);
        // The exact image's walls: each pixel's ray from inside the room to the wall it meets.
        let f = (target - eye).normalize();
        let s = f.cross(DVec3::Y).normalize();
        let u = s.cross(f);
        let t = 40f64.to_radians().tan();
        let aspect = w as f64 / h as f64;
        let ray = |x: f64, y: f64| {
            let (nx, ny) = ((2.0 * x / w as f64 - 1.0) * t * aspect, (1.0 - 2.0 * y / h as f64) * t);
            (f + s * nx + u * ny).normalize()
        };
        let wall = |d: DVec3| -> (DVec3, DVec3) {
            // Leaving the box: the nearest of the three planes ahead.
            let mut best = (f64::INFINITY, DVec3::ZERO);
            for k in 0..3 {
                let t = (ROOM[k] * d[k].signum() - eye[k]) / d[k];
                if t > 0.0 && t < best.0 {
                    let mut n = DVec3::ZERO;
                    n[k] = -d[k].signum();
                    best = (t, n);
                }
            }
            (eye + d * best.0, best.1)
        };
        let (mut wrong, mut area, mut scored) = (0, 0, 0);
        for j in 0..h {
            for i in 0..w {
                let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
                let d = ray(x, y);
                let around =
                    [(0.0, 0.0), (-1.5, 0.0), (1.5, 0.0), (0.0, -1.5), (0.0, 1.5)].map(|(dx, dy)| {
                        let d = ray(x + dx, y + dy);
                        (hit_ball(eye, d).is_some(), wall(d).1)
                    });
                // Off the walls, or within a pixel and a half of the ball's outline or a room
                // edge: not scored.
                if around.iter().any(|a| *a != around[0]) || around[0].0 {
                    continue;
                }
                let (g, n) = wall(d);
                let to = BULB - g;
                let cos = n.dot(to.normalize());
                if cos < 0.15 {
                    continue;
                }
                let e = intensity * cos / to.length_squared();
                let shadowed = hit_ball(g, to).is_some_and(|t| t < 1.0);
                scored += 1;
                area += usize::from(shadowed);
                let dark = (px[(j * w + i) as usize][0] as f64) < ambient + 0.5 * e;
                wrong += usize::from(dark != shadowed);
            }
        }
        let frac = wrong as f64 / area.max(1) as f64;
        eprintln!(
            "point light, pcf {pcf}: {wrong} misclassified of {scored} wall pixels ({area} in shadow): {frac:.4}"
        );
        assert!(area > 1500, "the ball's shadow covers {area} scored pixels");
        // Measured: 9 (pcf 1) and 6 (pcf 3) of 3557; a seam or a face that misses part of the
        // ball shows as hundreds.
        assert!(frac < 0.006, "pcf {pcf}: {frac} of the shadow misclassified");
    }
}

/// The floating-sphere scene with its one light replaced by `light`.
fn with_light(light: Value) -> Value {
    let mut doc = scene(512, 3, 45.0);
    doc["lights"] = json!([light]);
    doc
}

#[test]
fn awkward_lights_give_finite_frames_and_bad_sizes_are_refused() {
    let shadow = json!({ "size": 256, "pcf": 3 });
    let cases = [
        // Inside the sphere: everything outside it is in its shadow, the ground dark.
        (
            "a point light inside the sphere",
            json!({ "point": { "position": CENTRE.to_array(), "intensity": 20, "shadow": shadow } }),
        ),
        (
            "a point light at the camera",
            json!({ "point": { "position": EYE.to_array(), "intensity": 60, "shadow": shadow } }),
        ),
        (
            "a spot light under the ground looking up",
            json!({ "spot": { "position": [0, -1, 0], "direction": [0, 1, 0], "cone_angle": 40, "intensity": 20, "shadow": shadow } }),
        ),
        (
            "a wide spot light",
            json!({ "spot": { "position": [0, 4, 0], "direction": [0, -1, 0], "cone_angle": 85, "penumbra": 5, "intensity": 40, "shadow": shadow } }),
        ),
        (
            "a directional light from below",
            json!({ "directional": { "direction": [0, 1, 0], "shadow": shadow } }),
        ),
        (
            "a grazing directional light",
            json!({ "directional": { "direction": [1, -0.0001, 0], "shadow": shadow } }),
        ),
        (
            "bounds that miss everything",
            json!({ "directional": { "direction": [0.3, -1, 0.2], "shadow": { "size": 64, "bounds": { "min": [50, 50, 50], "max": [51, 51, 51] } } } }),
        ),
    ];
    for (what, light) in cases {
        let px = render(&with_light(light));
        assert!(px.iter().flatten().all(|c| c.is_finite()), "{what}: not finite");
        assert!(px.iter().any(|p| p[0] > 0.0), "{what}: all black");
    }
    // Inside the sphere, the ground is in its shadow: ambient alone.
    let inside = render(&with_light(cases_inside()));
    let ground = exact(45.0);
    let lit = inside.iter().zip(&ground).filter(|(p, g)| g.is_some() && p[0] > 0.2 + 1e-4).count();
    assert_eq!(lit, 0, "a light inside a closed caster lights nothing outside it");
    // Bounds on a point light would be ignored: refused by name.
    let mut doc = with_light(json!({ "point": { "position": [0, 3, 0],
        "shadow": { "bounds": { "min": [-1, -1, -1], "max": [1, 1, 1] } } } }));
    doc["lights"][0]["point"]["intensity"] = json!(5);
    let bytes = serde_json::to_vec(&doc).unwrap();
    let err = tessel_core::render_scene(&bytes, &Assets::new(), &Limits::default(), &Cancel::new())
        .expect_err("refused");
    assert!(err.to_string().contains("/lights/0/point/shadow/bounds"), "{err}");
    // Size 0 and over the limit: 422 with the pointer.
    for (size, what) in [(0, "size"), (8193, "size")] {
        let mut doc = scene(512, 3, 45.0);
        doc["lights"][0]["directional"]["shadow"]["size"] = json!(size);
        let bytes = serde_json::to_vec(&doc).unwrap();
        let err = tessel_core::render_scene(&bytes, &Assets::new(), &Limits::default(), &Cancel::new())
            .expect_err("refused");
        let text = err.to_string();
        assert!(text.contains("/lights/0/directional/shadow/size"), "{size}: {text}");
        assert!(text.contains(what));
    }
}

fn cases_inside() -> Value {
    json!({ "point": { "position": CENTRE.to_array(), "intensity": 20, "shadow": { "size": 256 } } })
}

#[test]
fn a_shadow_that_can_fall_on_nothing_seen_has_no_pass() {
    let passes = |doc: &Value| -> Vec<String> {
        let bytes = serde_json::to_vec(doc).unwrap();
        let frame = tessel_core::render_scene(&bytes, &Assets::new(), &Limits::default(), &Cancel::new())
            .expect("render");
        frame.passes.iter().map(|p| p.name.clone()).collect()
    };
    // The floating sphere over the plane: one shadow pass.
    let doc = scene(512, 3, 45.0);
    assert_eq!(passes(&doc), ["shadow:light0", "main", "composite"]);
    // The plane alone (a plane cannot shadow itself): no caster, no pass.
    let mut alone = doc.clone();
    alone["objects"] = json!([doc["objects"][0]]);
    assert_eq!(passes(&alone), ["main", "composite"]);
    // The sphere out of sight behind the camera, the light overhead: its shadow falls out of
    // sight too.
    let mut away = doc.clone();
    away["objects"][1]["transform"]["translate"] = json!([0, 1, 30]);
    away["lights"][0]["directional"]["direction"] = json!([0, -1, 0]);
    assert_eq!(passes(&away), ["main", "composite"]);
}

/// A scene, prepared.
fn prepared(doc: &Value) -> tessel_core::Prepared {
    let bytes = serde_json::to_vec(doc).unwrap();
    let limits = Limits::default();
    let scene = tessel_core::scene::parse_with(&bytes, &limits).unwrap();
    tessel_core::prepare(&scene, &Assets::new(), &limits).unwrap()
}

/// The drawables the first light's map draws, for a scene.
fn casters(doc: &Value) -> Vec<usize> {
    prepared(doc).shadows.first().map(|s| s.casters.clone()).unwrap_or_default()
}

#[test]
fn a_map_draws_only_what_can_shadow_something_seen() {
    // The sphere over the plane: the sphere shadows the plane; the plane, under everything,
    // shadows nothing (its box swept away from the light meets the sphere's nowhere).
    let doc = scene(512, 3, 45.0);
    assert_eq!(casters(&doc), [1]);
    // The light from below the plane: now the plane shadows the sphere, and the sphere's
    // shadow goes up, away from the plane.
    let mut below = doc.clone();
    below["lights"][0]["directional"]["direction"] = json!([0.3, 1, 0.2]);
    assert_eq!(casters(&below), [0]);
    // A point light over the sphere: the sphere shadows the plane; the plane nothing.
    let mut point = doc.clone();
    point["lights"] =
        json!([{ "point": { "position": [0, 4, 0], "intensity": 20, "shadow": { "size": 256 } } }]);
    assert_eq!(casters(&point), [1]);
    // A crate resting on the plane beside the sphere, touching it only at its base: the
    // plane still shadows nothing; the crate and the sphere each shadow the plane.
    let mut crate_ = doc.clone();
    crate_["objects"].as_array_mut().unwrap().push(json!({
        "mesh": { "box": { "size": [0.5, 0.5, 0.5] } }, "transform": { "translate": [1.5, 0.25, 0] }
    }));
    assert_eq!(casters(&crate_), [1, 2]);
}

#[test]
fn a_see_through_caster_s_opaque_shadow_is_said() {
    let warnings = |doc: &Value| prepared(doc).warnings;
    let doc = scene(64, 3, 45.0);
    assert_eq!(warnings(&doc), Vec::<String>::new());
    let mut glass = doc.clone();
    glass["materials"]["glass"] = json!({ "color": [1, 1, 1], "alpha": 0.4 });
    glass["objects"][1]["material"] = json!("glass");
    assert_eq!(
        warnings(&glass),
        ["/objects/1: its shadow (of /lights/0) is opaque: shadow maps do not read alpha"]
    );
    // Under the plane, a see-through plane casts nothing, and nothing is said.
    let mut under = doc.clone();
    under["materials"]["glass"] = json!({ "color": [1, 1, 1], "alpha": 0.4 });
    under["objects"][0]["material"] = json!("glass");
    assert_eq!(warnings(&under), Vec::<String>::new());
}

#[test]
fn a_closed_caster_s_far_faces_are_skipped_unless_the_light_is_inside_it() {
    // The sphere, lit from outside: its map skips the faces turned away from the light.
    let p = prepared(&scene(512, 3, 45.0));
    assert_eq!(p.shadows[0].culls, [tessel_core::raster::Cull::Back]);
    // A lamp: a point light inside a closed box over the plane. The box's inside faces are
    // the ones turned towards the light, so it is drawn as it is, and the plane, under the
    // box, gets none of the light (all of it at the ambient level).
    let mut lamp = scene(64, 1, 45.0);
    lamp["lights"] =
        json!([{ "point": { "position": [0, 1.5, 0], "intensity": 20, "shadow": { "size": 256 } } }]);
    lamp["objects"][1] = json!({ "mesh": { "box": { "size": [1, 1, 1] } }, "transform": { "translate": [0, 1.5, 0] }, "material": "white" });
    let p = prepared(&lamp);
    assert_eq!(p.shadows[0].casters, [1]);
    assert_eq!(p.shadows[0].culls, [tessel_core::raster::Cull::None]);
    // (The box's outside faces have the light behind them: ambient too.)
    let px = render(&lamp);
    let lit = px.iter().filter(|c| c[0] > 0.2 + 1e-4).count();
    assert_eq!(lit, 0, "{lit} of {} pixels lit through the lamp's box", px.len());
}
