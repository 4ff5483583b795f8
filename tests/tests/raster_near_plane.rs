//! Near-plane crossing: triangles with one or two vertices behind the eye (w < 0), through the
//! full pipeline (unlit, vertex colours as a linear attribute, float output, one sample per
//! pixel), against an analytic ray cast of the same triangle from the same camera: a ray
//! through each pixel centre, intersected with the triangle's plane, inside test, near/far
//! range, barycentric colour.
//!
//! Coverage must match except at pixels whose centre is within 1/256 pixel of an edge (where
//! snapping to the 24.8 grid may decide either way); colour error below 1e-3; no NaN; nothing
//! drawn where the ray cast sees nothing (no mirrored or inverted triangle). A triangle swept
//! through the near plane in small steps changes its covered area smoothly.

use glam::{DVec3, Vec3, Vec4};
use tessel_core::shade::interp::Mode;
use tessel_tests::harness::{self, Camera, Object, RayCaster};

const W: u32 = 256;
const H: u32 = 192;
/// Within this many pixels of an edge, coverage may go either way.
const EDGE_EPS: f64 = 1.0 / 256.0;

const RED: Vec4 = Vec4::new(1.0, 0.0, 0.0, 1.0);
const GREEN: Vec4 = Vec4::new(0.0, 1.0, 0.0, 1.0);
const BLUE: Vec4 = Vec4::new(0.0, 0.0, 1.0, 1.0);

#[derive(Debug, Default)]
struct Comparison {
    /// Pixels both cover.
    both: u64,
    /// Pixels the ray cast covers.
    ray: u64,
    /// Pixels the render covers.
    drawn: u64,
    /// Coverage disagreements at pixels within EDGE_EPS of an edge.
    edge_mismatch: u64,
    /// Drawn where the ray cast sees nothing, away from any edge.
    spurious: u64,
    /// Not drawn where the ray cast sees the triangle, away from any edge.
    missing: u64,
    /// Largest colour error over pixels both cover.
    max_color_err: f64,
    /// Pixels with a non-finite channel or alpha neither 0 nor 1.
    bad_pixels: u64,
    clipped: u64,
}

/// Renders `tris` (one mesh, vertex colours) with `cam` and compares with the ray cast.
fn compare(cam: &Camera, tris: &[[DVec3; 3]], colors: &[[Vec4; 3]]) -> Comparison {
    let positions: Vec<Vec3> = tris.iter().flatten().map(|p| p.as_vec3()).collect();
    let cols: Vec<Vec4> = colors.iter().flatten().copied().collect();
    let n = positions.len() as u32;
    let mesh = harness::mesh(positions, cols, (0..n).collect());
    // The caster sees exactly the f32 positions the renderer gets.
    let caster = RayCaster::new(*cam, RayCaster::mesh_triangles(&mesh, glam::Mat4::IDENTITY));
    let p = harness::prepared(cam, 1, Mode::Perspective, vec![Object::unlit(mesh)]);
    let frame = harness::render(&p);
    let img = harness::layer0(&frame);
    let mut c = Comparison { clipped: frame.stats.triangles_clipped, ..Default::default() };
    for j in 0..cam.height {
        for i in 0..cam.width {
            let px = img.get(i, j);
            let d = frame.layers[0].depth.depth[(j * cam.width + i) as usize];
            if !px.iter().all(|v| v.is_finite())
                || !d.is_finite()
                || !(px[3] == 0.0 || (px[3] - 1.0).abs() < 1e-6)
            {
                c.bad_pixels += 1;
                continue;
            }
            let drawn = px[3] > 0.0;
            let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
            let hit = caster.cast(x, y);
            c.drawn += drawn as u64;
            c.ray += hit.is_some() as u64;
            match (drawn, hit) {
                (true, Some((k, h))) => {
                    c.both += 1;
                    let col = colors[k];
                    for ch in 0..3 {
                        let expect: f64 = (0..3).map(|v| h.bary[v] * col[v][ch] as f64).sum();
                        c.max_color_err = c.max_color_err.max((px[ch] as f64 - expect).abs());
                    }
                }
                (false, None) => {}
                (drawn, _) => {
                    if caster.near_edge(x, y, EDGE_EPS) {
                        c.edge_mismatch += 1;
                    } else if drawn {
                        c.spurious += 1;
                        if c.spurious <= 5 {
                            eprintln!("  drawn at ({i}, {j}) where the ray cast sees nothing: {px:?}");
                        }
                    } else {
                        c.missing += 1;
                        if c.missing <= 5 {
                            eprintln!("  not drawn at ({i}, {j}) where the ray cast sees the triangle");
                        }
                    }
                }
            }
        }
    }
    c
}

fn assert_matches(name: &str, c: &Comparison, min_pixels: u64) {
    eprintln!(
        "{name}: ray {} drawn {} both {} | edge mismatches {} spurious {} missing {} | max colour error \
         {:.2e} | bad pixels {} | clipped {}",
        c.ray,
        c.drawn,
        c.both,
        c.edge_mismatch,
        c.spurious,
        c.missing,
        c.max_color_err,
        c.bad_pixels,
        c.clipped
    );
    assert_eq!(c.bad_pixels, 0, "{name}: NaN, infinite or fractional-alpha pixels");
    assert_eq!(c.spurious, 0, "{name}: drawn where the triangle is not (mirrored or inverted?)");
    assert_eq!(c.missing, 0, "{name}: holes where the triangle is");
    assert!(c.max_color_err < 1e-3, "{name}: colour error {}", c.max_color_err);
    assert!(c.ray >= min_pixels, "{name}: the test triangle covers only {} pixels", c.ray);
    // Edge disagreements are a thin fringe at most.
    assert!(c.edge_mismatch * 100 <= c.ray.max(1), "{name}: {} edge mismatches", c.edge_mismatch);
}

fn ground_camera() -> Camera {
    Camera::new(DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.0, 0.8, -5.0), DVec3::Y, 60.0, W, H, 0.1, 100.0)
}

#[test]
fn one_vertex_behind_the_eye() {
    let cam = ground_camera();
    // A ground triangle whose third vertex is 4 m behind the eye (w < 0).
    let tri = [DVec3::new(-3.0, 0.0, -8.0), DVec3::new(3.5, 0.0, -6.0), DVec3::new(0.5, 0.0, 4.0)];
    assert!(cam.clip(tri[2]).w < 0.0);
    let c = compare(&cam, &[tri], &[[RED, GREEN, BLUE]]);
    assert_matches("one behind (ground)", &c, 5_000);
    assert!(c.clipped >= 1, "the triangle should have gone through the clipper");

    // A slanted triangle (not through the eye's height), one vertex behind and to the side.
    let tri = [DVec3::new(-2.0, 2.5, -6.0), DVec3::new(1.5, -0.5, -4.0), DVec3::new(2.2, 1.3, 3.0)];
    assert!(cam.clip(tri[2]).w < 0.0);
    let c = compare(&cam, &[tri], &[[BLUE, RED, GREEN]]);
    assert_matches("one behind (slanted)", &c, 5_000);
}

#[test]
fn two_vertices_behind_the_eye() {
    let cam = ground_camera();
    let tri = [DVec3::new(0.3, 0.0, -7.0), DVec3::new(-4.0, 0.0, 3.0), DVec3::new(5.0, 0.5, 2.5)];
    assert!(cam.clip(tri[1]).w < 0.0 && cam.clip(tri[2]).w < 0.0);
    let c = compare(&cam, &[tri], &[[RED, GREEN, BLUE]]);
    assert_matches("two behind (ground)", &c, 5_000);
    assert!(c.clipped >= 1);

    // Slanted, the visible vertex up and to the left, both others behind and below.
    let tri = [DVec3::new(-1.5, 2.0, -5.0), DVec3::new(3.0, -1.0, 2.0), DVec3::new(-0.5, -2.0, 1.0)];
    assert!(cam.clip(tri[1]).w < 0.0 && cam.clip(tri[2]).w < 0.0);
    let c = compare(&cam, &[tri], &[[GREEN, BLUE, RED]]);
    assert_matches("two behind (slanted)", &c, 2_000);
}

#[test]
fn triangle_entirely_behind_the_eye_draws_nothing() {
    let cam = ground_camera();
    // Directly behind: a naive divide by the negative w would mirror it onto the screen.
    let tri = [DVec3::new(-2.0, 0.0, 4.0), DVec3::new(2.0, 0.5, 5.0), DVec3::new(0.0, 2.5, 6.0)];
    let naive = tri.map(|p| {
        let c = cam.clip(p);
        (c.x / c.w, c.y / c.w)
    });
    assert!(
        naive.iter().all(|&(x, y)| x.abs() < 1.0 && y.abs() < 1.0),
        "the naive projection should be on screen"
    );
    let c = compare(&cam, &[tri], &[[RED, GREEN, BLUE]]);
    eprintln!("behind the eye: drawn {} (naive projection {naive:?})", c.drawn);
    assert_eq!(c.drawn, 0);
    assert_eq!(c.bad_pixels, 0);
    // Between the eye and the near plane: nothing either.
    let tri = [DVec3::new(-0.02, 0.99, -0.05), DVec3::new(0.02, 0.99, -0.05), DVec3::new(0.0, 1.02, -0.06)];
    let c = compare(&cam, &[tri], &[[RED, GREEN, BLUE]]);
    assert_eq!(c.drawn, 0, "a triangle nearer than the near plane was drawn");
}

#[test]
fn sweep_through_the_near_plane_changes_area_smoothly() {
    let (w, h) = (128, 96);
    // A larger near distance puts the near plane's cut through the triangle on screen.
    let cam = Camera::new(DVec3::ZERO, DVec3::new(0.0, 0.0, -1.0), DVec3::Y, 60.0, w, h, 0.5, 50.0);
    // A long triangle reaching away from the eye, a little below it: the near plane sweeps
    // along it from the apex to the far edge, and its cut is on screen.
    let base = [DVec3::new(-1.6, -0.15, -4.0), DVec3::new(1.9, -0.1, -4.5), DVec3::new(0.05, -0.12, -0.6)];
    let steps = 200;
    let mut areas = Vec::with_capacity(steps + 1);
    let mut worst = Comparison::default();
    let mut edge = 0;
    for s in 0..=steps {
        // From wholly in front of the near plane to wholly behind the eye.
        let z0 = 5.0 * s as f64 / steps as f64;
        let tri = base.map(|p| p + DVec3::new(0.0, 0.0, z0));
        let c = compare(&cam, &[tri], &[[RED, GREEN, BLUE]]);
        assert_eq!(c.bad_pixels, 0, "step {s} (z0 = {z0}): NaN or bad alpha");
        assert_eq!(c.spurious, 0, "step {s} (z0 = {z0}): drawn where the triangle is not");
        assert_eq!(c.missing, 0, "step {s} (z0 = {z0}): holes");
        assert!(c.max_color_err < 1e-3, "step {s}: colour error {}", c.max_color_err);
        worst.max_color_err = worst.max_color_err.max(c.max_color_err);
        worst.clipped += c.clipped;
        edge += c.edge_mismatch;
        areas.push((z0, c.drawn, c.ray));
    }
    for (k, (z0, drawn, ray)) in areas.iter().enumerate() {
        if k % 20 == 0 {
            eprintln!("  z0 = {z0:+.2}: drawn {drawn:5} ray cast {ray:5}");
        }
    }
    let max_jump = areas.windows(2).map(|p| p[0].1.abs_diff(p[1].1)).max().unwrap();
    let max_ray_jump = areas.windows(2).map(|p| p[0].2.abs_diff(p[1].2)).max().unwrap();
    let peak = areas.iter().map(|a| a.1).max().unwrap();
    eprintln!(
        "sweep: {} steps, peak area {peak} px, largest step-to-step change {max_jump} px (ray cast {max_ray_jump}), \
         edge mismatches {edge}, clipped triangles {}, max colour error {:.2e}",
        steps, worst.clipped, worst.max_color_err
    );
    assert!(peak > (w * h) as u64 / 8, "the sweep should fill a good part of the screen");
    assert!(worst.clipped > 20, "the sweep should clip at many steps");
    // Smooth: no step changes the area by more than 10 % of its peak, nor by much more than
    // the ray cast's own change.
    assert!(max_jump * 10 <= peak, "area jumped by {max_jump} pixels in one step");
    assert!(max_jump <= max_ray_jump + 16, "area jumped by {max_jump} px, the ray cast by {max_ray_jump}");
    // It starts fully visible, ends fully behind the eye.
    assert!(areas[0].1 > 0);
    assert_eq!(areas[steps].1, 0, "a triangle wholly behind the eye was drawn");
}
