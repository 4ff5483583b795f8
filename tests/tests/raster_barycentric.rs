//! Barycentric interpolation of a linear attribute is exact to 1e-5.
//!
//! Each triangle carries as vertex colour an affine function of its world position,
//! `colour = A·P + b`. Since the function is linear on the triangle's plane, perspective-correct
//! interpolation must reproduce it: at every covered pixel (one sample per pixel, float output,
//! background 0) the colour equals the function at the world point the pixel's ray hits on the
//! triangle's plane, to 1e-5. Triangles face the eye, lie obliquely (depth ratio ~9), and cross
//! the near plane (one vertex behind the eye).

use glam::{DMat3, DVec3, Mat4, Quat, Vec3, Vec4};
use tessel_core::shade::interp::Mode;
use tessel_tests::harness::{self, Camera, Object, RayCaster, intersect};

const W: u32 = 320;
const H: u32 = 240;

/// The attribute: a fixed affine map of world position, values of order 1.
fn attribute(p: DVec3) -> DVec3 {
    let a = DMat3::from_cols(
        DVec3::new(0.31, -0.17, 0.05),
        DVec3::new(0.12, 0.27, -0.21),
        DVec3::new(-0.08, 0.11, 0.19),
    );
    a * p + DVec3::new(0.5, 0.25, 0.75)
}

struct Stats {
    pixels: u64,
    max_err: f64,
    rms: f64,
}

/// A planar mesh in object space placed by `model`, its vertex colours the attribute of their
/// world positions; `outline` (world triangles in the mesh's plane) covers what it covers.
struct Case {
    name: &'static str,
    positions: Vec<Vec3>,
    indices: Vec<u32>,
    model: Mat4,
    outline: Option<Vec<[DVec3; 3]>>,
}

impl Case {
    fn triangle(name: &'static str, tri: [DVec3; 3], model: Mat4) -> Self {
        Case {
            name,
            positions: tri.iter().map(|p| p.as_vec3()).collect(),
            indices: vec![0, 1, 2],
            model,
            outline: None,
        }
    }
}

fn check(cam: &Camera, case: Case) -> Stats {
    let Case { name, positions, indices, model, outline } = case;
    let m = model.as_dmat4();
    let colors: Vec<Vec4> =
        positions.iter().map(|p| attribute(m.transform_point3(p.as_dvec3())).as_vec3().extend(1.0)).collect();
    let mesh = harness::mesh(positions, colors, indices);
    // The world plane of the f32 positions the renderer sees (of its first triangle).
    let plane = RayCaster::mesh_triangles(&mesh, model)[0];
    let caster = RayCaster::new(*cam, outline.unwrap_or_else(|| RayCaster::mesh_triangles(&mesh, model)));
    let obj = Object { model, ..Object::unlit(mesh) };
    let p = harness::prepared(cam, 1, Mode::Perspective, vec![obj]);
    let frame = harness::render(&p);
    let img = harness::layer0(&frame);
    let (mut pixels, mut max_err, mut sum2, mut ray_hits) = (0u64, 0.0f64, 0.0f64, 0u64);
    for j in 0..H {
        for i in 0..W {
            let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
            ray_hits += caster.cast(x, y).is_some() as u64;
            let px = img.get(i, j);
            assert!(px.iter().all(|c| c.is_finite()), "{name}: non-finite pixel ({i}, {j}) {px:?}");
            if px[3] == 0.0 {
                continue;
            }
            // Drawn: the attribute is defined on the whole plane, so compare even where the
            // centre is a hair outside the triangle (an edge sample the fill rule kept).
            let hit = intersect(cam.eye, cam.ray(x, y), plane)
                .unwrap_or_else(|| panic!("{name}: pixel ({i}, {j}) drawn but its ray misses the plane"));
            let expect = attribute(hit.point);
            for (ch, e) in expect.to_array().iter().enumerate() {
                let err = (px[ch] as f64 - e).abs();
                max_err = max_err.max(err);
                sum2 += err * err;
            }
            pixels += 1;
        }
    }
    let rms = (sum2 / (3 * pixels.max(1)) as f64).sqrt();
    eprintln!(
        "{name}: {pixels} pixels drawn ({ray_hits} by the ray cast), max error {max_err:.2e}, RMS {rms:.2e}, \
         clipped {}",
        frame.stats.triangles_clipped
    );
    assert!(pixels.abs_diff(ray_hits) * 50 <= ray_hits, "{name}: coverage far from the ray cast's");
    Stats { pixels, max_err, rms }
}

/// A finely tessellated oblique rectangle (triangles from ~0.1 NDC near the eye to a few
/// pixels far away): mostly small triangles, the shading setup's small-triangle path. It is
/// horizontal, so that its f32 vertices are exactly coplanar and the reference plane is exact.
fn patch() -> Case {
    let n = 80;
    let y = -0.6f32 as f64;
    let corner = |u: f64, v: f64| DVec3::new(-2.2 + 4.4 * u, y, -1.0 - 11.0 * v);
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            positions.push(corner(i as f64 / n as f64, j as f64 / n as f64).as_vec3());
        }
    }
    let mut indices = Vec::new();
    let v = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            indices.extend_from_slice(&[
                v(i, j),
                v(i + 1, j),
                v(i + 1, j + 1),
                v(i, j),
                v(i + 1, j + 1),
                v(i, j + 1),
            ]);
        }
    }
    let (a, b, c, d) = (corner(0.0, 0.0), corner(1.0, 0.0), corner(1.0, 1.0), corner(0.0, 1.0));
    Case {
        name: "tessellated oblique patch (12 800 triangles)",
        positions,
        indices,
        model: Mat4::IDENTITY,
        outline: Some(vec![[a, b, c], [a, c, d]]),
    }
}

#[test]
fn linear_attribute_is_reproduced_to_1e5() {
    let cam =
        Camera::new(DVec3::new(0.5, 1.2, 2.0), DVec3::new(0.0, 0.0, -3.0), DVec3::Y, 55.0, W, H, 0.1, 100.0);
    let placed = Mat4::from_scale_rotation_translation(
        Vec3::new(2.6, 1.9, 2.2),
        Quat::from_euler(glam::EulerRot::XYZ, 0.4, -0.9, 0.2),
        Vec3::new(0.2, -0.3, -3.5),
    );
    let cases = [
        Case::triangle(
            "facing the eye",
            [DVec3::new(-1.2, -0.4, -3.5), DVec3::new(1.4, -0.7, -2.2), DVec3::new(0.1, 1.5, -4.1)],
            Mat4::IDENTITY,
        ),
        Case::triangle(
            "oblique, depth ratio ~9",
            [DVec3::new(-2.0, -0.5, -0.5), DVec3::new(2.0, -0.6, -1.0), DVec3::new(0.3, -0.4, -12.0)],
            Mat4::IDENTITY,
        ),
        Case::triangle(
            "crossing the near plane",
            [DVec3::new(-1.5, -0.8, -4.0), DVec3::new(1.5, -0.9, -5.0), DVec3::new(0.2, -1.0, 6.0)],
            Mat4::IDENTITY,
        ),
        Case::triangle(
            "placed by a model matrix",
            [DVec3::new(-1.0, -0.6, 0.1), DVec3::new(1.2, -0.2, -0.3), DVec3::new(0.0, 1.1, 0.4)],
            placed,
        ),
        patch(),
    ];
    let mut worst = 0.0f64;
    for case in cases {
        let name = case.name;
        let s = check(&cam, case);
        assert!(s.pixels > 3_000, "{name}: only {} pixels", s.pixels);
        assert!(s.max_err < 1e-5, "{name}: max error {:.3e} (RMS {:.3e})", s.max_err, s.rms);
        worst = worst.max(s.max_err);
    }
    eprintln!("worst error over all cases: {worst:.2e} (bound 1e-5)");
}
