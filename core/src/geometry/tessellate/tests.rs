use super::*;
use crate::geometry::camera::{look_at, perspective};
use crate::geometry::primitives;
use glam::DVec3;

/// A 256×256 view from `eye` looking at the origin, of a mesh at the origin.
fn view_from(eye: Vec3, reach: f32) -> ObjectView {
    let v = look_at(eye.as_dvec3(), DVec3::ZERO, DVec3::Y).unwrap();
    let clip = (perspective(50.0, 1.0, 0.1, 100.0) * v).as_mat4();
    ObjectView::new(clip, eye.extend(1.0), Vec2::splat(256.0), reach)
}

fn adaptive(mesh: &Mesh, view: &ObjectView, px: f32) -> Option<Tessellation> {
    tessellate(mesh, view, Refine::MaxEdgePx(px), u64::MAX, &Cancel::new()).unwrap()
}

#[test]
fn each_level_quadruples_the_triangles_and_shares_midpoints() {
    let plane = primitives::plane([2.0, 2.0], [1.0, 1.0]);
    for levels in 0..4 {
        let m = subdivide(&plane, levels);
        assert_eq!(m.triangle_count(), 2 * 4usize.pow(levels));
        m.check().expect("a valid mesh");
        // A (k + 1)² grid of vertices: every midpoint made once.
        let k = 1usize << levels;
        assert_eq!(m.positions.len(), (k + 1) * (k + 1), "level {levels}");
    }
    let m = subdivide(&plane, 1);
    // The diagonal's midpoint is the centre, with the mean coordinates.
    let centre = m.positions.iter().position(|p| *p == Vec3::ZERO).unwrap();
    assert_eq!(m.uvs[centre], Vec2::splat(0.5));
}

/// A height that differs on the two sides of every seam (u = 0 against u = 1, and the
/// sphere's poles, where every vertex has another u).
fn bumpy(uv: Vec2, _footprint: f32) -> f32 {
    (uv.x * 7.0).sin() * 0.5 + uv.y * uv.y
}

#[test]
fn closed_meshes_stay_closed_when_displaced_across_seams_and_poles() {
    for mesh in [primitives::uv_sphere(1.0, 12, 6), primitives::cuboid([1.0, 2.0, 0.5])] {
        let mut made = Vec::new();
        for levels in [0, 1, 3] {
            let t = tessellate(
                &mesh,
                &ObjectView::everywhere(),
                Refine::Levels(levels),
                u64::MAX,
                &Cancel::new(),
            );
            made.push((format!("level {levels}"), t.unwrap().unwrap()));
        }
        // Adaptive, close up and over an edge: the level varies across the mesh, from many
        // halvings in front to none behind.
        for (eye, px) in [(Vec3::new(0.3, 0.4, 2.2), 4.0), (Vec3::new(0.0, 2.5, 0.01), 2.0)] {
            made.push((format!("from {eye} at {px} px"), adaptive(&mesh, &view_from(eye, 0.3), px).unwrap()));
        }
        for (what, t) in &made {
            let d = t.clone().displace(bumpy, 0.3);
            d.check().expect("a valid mesh");
            let uses = edge_uses(&d);
            assert!(uses.values().all(|&n| n == 2), "{what}: an edge not shared by two triangles");
            assert!(d.positions.iter().all(|p| p.is_finite()));
            assert!(d.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-4));
        }
    }
}

#[test]
fn adaptive_edges_end_no_longer_than_asked_where_seen_and_coarser_behind() {
    let sphere = primitives::uv_sphere(1.0, 16, 8);
    let eye = Vec3::new(0.0, 0.5, 3.0);
    let view = view_from(eye, 0.0);
    let t = adaptive(&sphere, &view, 3.0).unwrap();
    let m = &t.mesh;
    let clip = |v: u32| view.clip * m.positions[v as usize].extend(1.0);
    let (mut front, mut back) = (0.0f32, 0.0f32);
    for tri in m.indices.chunks_exact(3) {
        for (a, b) in [(tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])] {
            let px = view.pixels(clip(a), clip(b));
            let faces =
                |v: u32| m.positions[v as usize].normalize().dot((eye - m.positions[v as usize]).normalize());
            if faces(a) > 0.0 || faces(b) > 0.0 {
                front = front.max(px);
            } else if faces(a) < AWAY && faces(b) < AWAY {
                back = back.max(px);
            }
        }
    }
    assert!(front <= 3.0, "a front edge of {front} px");
    assert!(back <= 3.0 * BACK_COARSER && back > 3.0, "behind, edges up to {back} px");
    // Uniform refinement to the same front edges would make several times as many.
    let uniform = subdivide(&sphere, (0..).find(|&l| subdivide_ok(&sphere, &view, l, 3.0)).unwrap());
    assert!(
        m.triangle_count() * 2 < uniform.triangle_count(),
        "{} against {}",
        m.triangle_count(),
        uniform.triangle_count()
    );
}

/// Whether `levels` uniform halvings leave no edge longer than `px` in `view`.
fn subdivide_ok(mesh: &Mesh, view: &ObjectView, levels: u32, px: f32) -> bool {
    let m = subdivide(mesh, levels);
    let clip = |v: u32| view.clip * m.positions[v as usize].extend(1.0);
    m.indices.chunks_exact(3).all(|t| {
        [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])].iter().all(|&(a, b)| view.pixels(clip(a), clip(b)) <= px)
    })
}

#[test]
fn a_mesh_the_view_cannot_see_is_not_tessellated() {
    let sphere = primitives::uv_sphere(1.0, 16, 8);
    // Behind the eye, and far off to the side.
    let behind = ObjectView::new(
        (perspective(50.0, 1.0, 0.1, 100.0)
            * look_at(DVec3::new(0.0, 0.0, -3.0), DVec3::new(0.0, 0.0, -10.0), DVec3::Y).unwrap())
        .as_mat4(),
        Vec4::new(0.0, 0.0, -3.0, 1.0),
        Vec2::splat(256.0),
        0.0,
    );
    assert!(adaptive(&sphere, &behind, 1.0).is_none());
    let aside = ObjectView::new(
        (perspective(50.0, 1.0, 0.1, 100.0)
            * look_at(DVec3::new(30.0, 0.0, 3.0), DVec3::new(30.0, 0.0, 0.0), DVec3::Y).unwrap())
        .as_mat4(),
        Vec4::new(30.0, 0.0, 3.0, 1.0),
        Vec2::splat(256.0),
        0.0,
    );
    assert!(adaptive(&sphere, &aside, 1.0).is_none());
    // The same, with a reach that brings it into view, is seen.
    let reaching = ObjectView { reach: 30.0, ..aside };
    assert!(adaptive(&sphere, &reaching, 1.0).is_some());
}

#[test]
fn a_pass_over_the_room_is_refused_before_it_allocates() {
    let sphere = primitives::uv_sphere(1.0, 16, 8);
    let n = sphere.triangle_count() as u64;
    let refuse =
        |room| tessellate(&sphere, &ObjectView::everywhere(), Refine::Levels(3), room, &Cancel::new());
    assert!(refuse(n * 64).unwrap().is_some());
    match refuse(n * 64 - 1) {
        Err(Error::Limit { actual, limit, .. }) => assert_eq!((actual, limit), (n * 64, n * 64 - 1)),
        other => panic!("{:?}", other.map(|t| t.map(|t| t.mesh.triangle_count()))),
    }
    let cancel = Cancel::new();
    cancel.cancel();
    assert!(matches!(
        tessellate(&sphere, &ObjectView::everywhere(), Refine::Levels(1), u64::MAX, &cancel),
        Err(Error::Cancelled(_))
    ));
}

#[test]
fn a_constant_height_grows_the_sphere_and_zero_or_nan_moves_nothing() {
    let sphere = primitives::uv_sphere(1.0, 16, 8);
    let t = tessellate(&sphere, &ObjectView::everywhere(), Refine::Levels(2), u64::MAX, &Cancel::new())
        .unwrap()
        .unwrap();
    let plain = &t.mesh;
    let grown = t.clone().displace(|_, _| 1.0, 0.25);
    for (p, q) in grown.positions.iter().zip(&plain.positions) {
        // The smoothed normals of a sphere are radial: every radius grows by 0.25.
        assert!((p.length() - q.length() - 0.25).abs() < 1e-5, "{} from {}", p.length(), q.length());
    }
    for (h, name) in [(0.0f32, "zero"), (f32::NAN, "NaN"), (f32::INFINITY, "infinite")] {
        assert_eq!(t.clone().displace(|_, _| h, 1.0).positions, plain.positions, "{name} height");
    }
    assert_eq!(t.clone().displace(|_, _| 1.0, 0.0).positions, plain.positions, "scale 0");
    // Welding moved the seam's vertices by at most 10⁻⁶ of the extent, nothing else.
    let subdivided = subdivide(&sphere, 2);
    assert_eq!(subdivided.positions, plain.positions);
}

#[test]
fn midpoints_lie_on_the_smooth_surface_and_hard_edges_stay_straight() {
    // A coarse sphere refined is round: its flat triangles' midpoints would sag by up to
    // 1 − cos(15°) = 3.4 % of the radius.
    let coarse = primitives::uv_sphere(1.0, 12, 6);
    let round = subdivide(&coarse, 4);
    let worst = round.positions.iter().map(|p| (p.length() - 1.0).abs()).fold(0.0f32, f32::max);
    assert!(worst < 1e-5, "a radius off by {worst}");
    // A box's faces stay flat: every vertex on the surface of the box.
    let size = Vec3::new(1.0, 2.0, 0.5);
    let boxy = subdivide(&primitives::cuboid(size.to_array()), 3);
    for p in &boxy.positions {
        let d = (p.abs() - size * 0.5).abs();
        assert!(d.min_element() < 1e-6 && (p.abs() - size * 0.5).max_element() < 1e-6, "{p} off the box");
    }
    // The curved midpoint is symmetric to the bit.
    let (a, b) = (Vec3::new(0.3, 0.9, 0.1), Vec3::new(-0.2, 0.7, 0.6));
    let (na, nb) = (a.normalize(), b.normalize());
    assert_eq!(curved_midpoint(a, na, b, nb).to_array(), curved_midpoint(b, nb, a, na).to_array());
}
