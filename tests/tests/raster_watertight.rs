//! Watertightness: meshes with shared vertices cover every sample inside their outline exactly
//! once, through the core's own binning, tile replay and edge walk (depth ignored).
//!
//! (a) a perspective view of a 1000 × 500-quad grid (one million triangles, perturbed,
//!     rotated) over a 1024 × 768 grid: no sample twice, none missed inside the outline
//!     (computed exactly from the snapped boundary vertices), nothing outside;
//! (b) a 64-triangle fan around a centre (a disc with irrational-ish vertices, per-vertex w):
//!     every sample inside the polygon by more than 1/256 sample is covered once, outside by
//!     more than that never, no sample twice; at two tile sizes, identically;
//! (c) a ground grid that reaches behind the eye and far outside the guard band, seen from
//!     three rolled views with the near plane's cut on screen: shared edges clipped by the
//!     homogeneous clipper from both sides still leave no crack and no overlap.
//!
//! Both windings, and every culling mode (a culled mesh draws nothing at all).

use glam::{DVec3, Mat4, Vec3, Vec4};
use tessel_core::raster::{Cull, Viewport, vertex};
use tessel_tests::harness::{Camera, ClipDraw, Coverage, coverage, hash01};

const W: u32 = 1024;
const H: u32 = 768;

/// Whether a mesh of this winding, under this culling mode, should be drawn at all.
fn drawn(front_facing: bool, cull: Cull) -> bool {
    match cull {
        Cull::None => true,
        Cull::Back => front_facing,
        Cull::Front => !front_facing,
    }
}

fn reversed(indices: &[u32]) -> Vec<u32> {
    indices.chunks_exact(3).flat_map(|t| [t[0], t[2], t[1]]).collect()
}

// ---------------------------------------------------------------------------------------------
// (a) the grid
// ---------------------------------------------------------------------------------------------

const NX: usize = 1000;
const NY: usize = 500;

struct Grid {
    clip: Vec<Vec4>,
    /// Counter-clockwise seen from the camera (front faces).
    indices: Vec<u32>,
    /// Indices of the outline, in order around it.
    outline: Vec<u32>,
}

fn grid() -> Grid {
    let cam = Camera::new(DVec3::ZERO, DVec3::new(0.0, 0.0, -1.0), DVec3::Y, 60.0, W, H, 0.1, 100.0);
    // The grid lies in a plane through (0, 0, −3), tilted back by 30° about x (its top is
    // farther away) and turned by 7° about the view axis; s runs along x, t up the plane.
    let tilt = 30f64.to_radians();
    let es = DVec3::X;
    let et = DVec3::new(0.0, tilt.cos(), -tilt.sin());
    let rot = glam::DMat3::from_rotation_z(7f64.to_radians());
    let (half_s, half_t) = (2.3, 1.6);
    let (cs, ct) = (2.0 * half_s / NX as f64, 2.0 * half_t / NY as f64);
    let mut world = Vec::with_capacity((NX + 1) * (NY + 1));
    for j in 0..=NY {
        for i in 0..=NX {
            // Perturb every vertex (the outline too) by up to ±20 % of a cell in the plane and
            // a little off it; deterministic.
            let k = (j * (NX + 1) + i) as u64;
            let ds = (hash01(3 * k) - 0.5) * 0.4 * cs;
            let dt = (hash01(3 * k + 1) - 0.5) * 0.4 * ct;
            let dn = (hash01(3 * k + 2) - 0.5) * 0.0002;
            let s = -half_s + i as f64 * cs + ds;
            let t = -half_t + j as f64 * ct + dt;
            let p = rot * (es * s + et * t + es.cross(et) * dn) + DVec3::new(0.0, 0.0, -3.0);
            world.push(p.as_vec3());
        }
    }
    // As the layer pass does: P·V·M in f64, cast to f32 once, then f32 per vertex.
    let mvp = (cam.view_proj * Mat4::IDENTITY.as_dmat4()).as_mat4();
    let clip: Vec<Vec4> = world.iter().map(|&p| mvp * p.extend(1.0)).collect();
    let v = |i: usize, j: usize| (j * (NX + 1) + i) as u32;
    let indices = grid_indices(NX, NY);
    let mut outline = Vec::new();
    outline.extend((0..NX).map(|i| v(i, 0)));
    outline.extend((0..NY).map(|j| v(NX, j)));
    outline.extend((1..=NX).rev().map(|i| v(i, NY)));
    outline.extend((1..=NY).rev().map(|j| v(0, j)));
    Grid { clip, indices, outline }
}

/// Per sample: `Some(inside)` for samples strictly inside or outside the polygon given by
/// fixed-point vertices `poly`, `None` for samples exactly on its boundary. Exact.
fn classify(poly: &[(i64, i64)], vp: Viewport) -> Vec<Option<bool>> {
    let (w, h) = (vp.width as usize, vp.height as usize);
    let mut out = vec![Some(false); w * h];
    let n = poly.len();
    let mut crossings: Vec<f64> = Vec::new();
    for j in 0..h {
        let py = j as i64 * 256 + 128;
        crossings.clear();
        let row = &mut out[j * w..(j + 1) * w];
        let mut on_edge: Vec<usize> = Vec::new();
        for e in 0..n {
            let (a, b) = (poly[e], poly[(e + 1) % n]);
            let (lo, hi) = (a.1.min(b.1), a.1.max(b.1));
            if py < lo || py > hi {
                continue;
            }
            if a.1 == b.1 {
                // Horizontal edge on this row: every sample centre between its ends is on it.
                let (x0, x1) = (a.0.min(b.0), a.0.max(b.0));
                for (i, _) in row.iter().enumerate() {
                    let px = i as i64 * 256 + 128;
                    if px >= x0 && px <= x1 {
                        on_edge.push(i);
                    }
                }
                continue;
            }
            // x·(by − ay) of the crossing, exactly.
            let dy = b.1 - a.1;
            let num = a.0 * dy + (py - a.1) * (b.0 - a.0);
            let cx = num as f64 / dy as f64;
            // A sample exactly on the edge?
            let i = ((cx - 128.0) / 256.0).round();
            if i >= 0.0 && (i as usize) < w && (i as i64 * 256 + 128) * dy == num {
                on_edge.push(i as usize);
            }
            // Half-open crossing rule.
            if (a.1 <= py) != (b.1 <= py) {
                crossings.push(cx);
            }
        }
        crossings.sort_by(f64::total_cmp);
        let mut k = 0;
        for (i, cell) in row.iter_mut().enumerate() {
            let px = (i as i64 * 256 + 128) as f64;
            while k < crossings.len() && crossings[k] < px {
                k += 1;
            }
            *cell = Some(k % 2 == 1);
        }
        for i in on_edge {
            row[i] = None;
        }
    }
    out
}

struct Tally {
    inside: u64,
    holes: u64,
    doubles: u64,
    outside_hits: u64,
    boundary: u64,
    max_count: u32,
}

fn tally(c: &Coverage, class: &[Option<bool>]) -> Tally {
    let mut t = Tally { inside: 0, holes: 0, doubles: 0, outside_hits: 0, boundary: 0, max_count: 0 };
    for (k, (&n, &cl)) in c.count.iter().zip(class).enumerate() {
        t.max_count = t.max_count.max(n);
        if n > 1 {
            t.doubles += 1;
            if t.doubles <= 5 {
                eprintln!("  sample ({}, {}) covered {n} times", k % c.width as usize, k / c.width as usize);
            }
        }
        match cl {
            Some(true) => {
                t.inside += 1;
                if n == 0 {
                    t.holes += 1;
                    if t.holes <= 5 && c.total() > 0 {
                        eprintln!("  hole at sample ({}, {})", k % c.width as usize, k / c.width as usize);
                    }
                }
            }
            Some(false) => t.outside_hits += (n > 0) as u64,
            None => t.boundary += 1,
        }
    }
    t
}

#[test]
fn perspective_grid_of_a_million_triangles_is_watertight() {
    let g = grid();
    let vp = Viewport { width: W, height: H };
    let screen = vertex::project(&g.clip, vp);
    // Preconditions: no vertex needs clipping, and no snapped triangle folds over (every
    // front face has negative doubled area in y-down window space), so the mesh is a planar
    // subdivision of its outline on the sample grid and "exactly once" is the right answer.
    assert!(screen.iter().all(|s| s.out == 0), "grid vertices outside the clip volume");
    let area = |t: &[u32]| {
        let [a, b, c] = [t[0], t[1], t[2]].map(|k| screen[k as usize]);
        (b.x as i64 - a.x as i64) * (c.y as i64 - a.y as i64)
            - (b.y as i64 - a.y as i64) * (c.x as i64 - a.x as i64)
    };
    let folded = g.indices.chunks_exact(3).filter(|t| area(t) >= 0).count();
    assert_eq!(folded, 0, "the test grid itself has folded or degenerate triangles");
    let poly: Vec<(i64, i64)> =
        g.outline.iter().map(|&k| (screen[k as usize].x as i64, screen[k as usize].y as i64)).collect();
    let class = classify(&poly, vp);
    let inside = class.iter().filter(|c| **c == Some(true)).count();
    eprintln!(
        "grid: {} triangles, {} of {} samples strictly inside the outline ({:.1} %)",
        g.indices.len() / 3,
        inside,
        W * H,
        100.0 * inside as f64 / (W * H) as f64
    );
    assert!(inside as f64 > 0.75 * (W * H) as f64, "the grid should cover most of the viewport");

    let back = reversed(&g.indices);
    for (front_facing, indices) in [(true, &g.indices), (false, &back)] {
        for cull in [Cull::None, Cull::Back, Cull::Front] {
            // The full mesh for the unculled case of each winding; for culled cases the
            // same mesh, since what matters is that nothing or everything is drawn.
            let t0 = std::time::Instant::now();
            let c = coverage(&[ClipDraw { clip: &g.clip, indices, cull }], vp, 64);
            let t = tally(&c, &class);
            eprintln!(
                "grid front_facing={front_facing} cull={cull:?}: rasterized {} tris, covered {} samples, \
                 holes {}, doubles {}, outside hits {}, boundary samples {}, max count {} ({:.2?})",
                c.stats.triangles_rasterized,
                c.total(),
                t.holes,
                t.doubles,
                t.outside_hits,
                t.boundary,
                t.max_count,
                t0.elapsed()
            );
            if drawn(front_facing, cull) {
                assert_eq!(t.doubles, 0, "samples covered twice");
                assert_eq!(t.holes, 0, "holes inside the outline");
                assert_eq!(t.outside_hits, 0, "samples covered outside the outline");
                assert!(t.inside > 0);
            } else {
                assert_eq!(c.total(), 0, "a culled mesh drew samples");
                assert_eq!(c.stats.triangles_rasterized, 0);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// (b) the fan
// ---------------------------------------------------------------------------------------------

const FAN: usize = 64;
const FW: u32 = 640;
const FH: u32 = 480;

struct Fan {
    clip: Vec<Vec4>,
    /// Counter-clockwise in GL window space (front faces).
    indices: Vec<u32>,
    /// Window positions (x right, y down) of the outer vertices, unsnapped, in order.
    rim: Vec<(f64, f64)>,
}

fn fan() -> Fan {
    let vp = Viewport { width: FW, height: FH };
    // Window-space centre and rim at irrational-ish positions, each vertex with its own w.
    let centre = (FW as f64 / 2.0 + std::f64::consts::SQRT_2 * 0.37, FH as f64 / 2.0 - 1.0 / 3.0);
    let mut win = vec![centre];
    for k in 0..FAN {
        let a = std::f64::consts::TAU * k as f64 / FAN as f64 + 0.123_456_789;
        let r = 200.0 * (1.0 + 0.05 * (7.0 * k as f64).sin()) + std::f64::consts::E * 0.1;
        win.push((centre.0 + r * a.cos(), centre.1 - r * a.sin()));
    }
    let clip: Vec<Vec4> = win
        .iter()
        .enumerate()
        .map(|(k, &(x, y))| {
            let w = 0.5 + 2.0 * hash01(1000 + k as u64);
            let nx = x / vp.width as f64 * 2.0 - 1.0;
            let ny = 1.0 - y / vp.height as f64 * 2.0;
            Vec4::new((nx * w) as f32, (ny * w) as f32, (0.25 * w) as f32, w as f32)
        })
        .collect();
    // The window positions the rasterizer sees before snapping (computed as it does, in f64
    // from the f32 clip coordinates).
    let exact: Vec<(f64, f64)> = clip
        .iter()
        .map(|c| {
            let (x, y, w) = (c.x as f64, c.y as f64, c.w as f64);
            ((x / w * 0.5 + 0.5) * vp.width as f64, (0.5 - y / w * 0.5) * vp.height as f64)
        })
        .collect();
    let mut indices = Vec::new();
    for k in 0..FAN {
        let (a, b) = (1 + k as u32, 1 + ((k + 1) % FAN) as u32);
        // Angles grow counter-clockwise in GL window space (y up): (centre, a, b) is a front
        // face. Rotate the triple so that every vertex takes each position somewhere.
        match k % 3 {
            0 => indices.extend_from_slice(&[0, a, b]),
            1 => indices.extend_from_slice(&[a, b, 0]),
            _ => indices.extend_from_slice(&[b, 0, a]),
        }
    }
    Fan { clip, indices, rim: exact[1..].to_vec() }
}

/// Signed distance (positive inside) of window point p to the star-shaped rim polygon:
/// distance to the nearest rim edge, signed by a crossing-number inside test.
fn signed_distance(rim: &[(f64, f64)], p: (f64, f64)) -> f64 {
    let n = rim.len();
    let mut inside = false;
    let mut d2 = f64::INFINITY;
    for e in 0..n {
        let (a, b) = (rim[e], rim[(e + 1) % n]);
        if (a.1 > p.1) != (b.1 > p.1) {
            let x = a.0 + (p.1 - a.1) * (b.0 - a.0) / (b.1 - a.1);
            if p.0 < x {
                inside = !inside;
            }
        }
        let (ex, ey) = (b.0 - a.0, b.1 - a.1);
        let t = (((p.0 - a.0) * ex + (p.1 - a.1) * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
        let (dx, dy) = (p.0 - a.0 - t * ex, p.1 - a.1 - t * ey);
        d2 = d2.min(dx * dx + dy * dy);
    }
    if inside { d2.sqrt() } else { -d2.sqrt() }
}

/// Per sample: `Some(inside)` when farther than `eps` from the rim polygon, `None` within.
fn classify_rim(rim: &[(f64, f64)], vp: Viewport, eps: f64) -> Vec<Option<bool>> {
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in rim {
        (xmin, xmax, ymin, ymax) = (xmin.min(x), xmax.max(x), ymin.min(y), ymax.max(y));
    }
    let mut class = vec![Some(false); (vp.width * vp.height) as usize];
    for j in 0..vp.height {
        for i in 0..vp.width {
            let p = (i as f64 + 0.5, j as f64 + 0.5);
            if p.0 < xmin - 1.0 || p.0 > xmax + 1.0 || p.1 < ymin - 1.0 || p.1 > ymax + 1.0 {
                continue;
            }
            let d = signed_distance(rim, p);
            class[(j * vp.width + i) as usize] = if d > eps {
                Some(true)
            } else if d < -eps {
                Some(false)
            } else {
                None
            };
        }
    }
    class
}

#[test]
fn fan_around_a_centre_vertex_is_watertight() {
    let f = fan();
    let vp = Viewport { width: FW, height: FH };
    let class = classify_rim(&f.rim, vp, 1.0 / 256.0);
    let back = reversed(&f.indices);
    let mut reference: Option<Vec<u32>> = None;
    for (front_facing, indices) in [(true, &f.indices), (false, &back)] {
        for cull in [Cull::None, Cull::Back, Cull::Front] {
            for tile in [64, 37] {
                let c = coverage(&[ClipDraw { clip: &f.clip, indices, cull }], vp, tile);
                let t = tally(&c, &class);
                eprintln!(
                    "fan front_facing={front_facing} cull={cull:?} tile={tile}: covered {} samples, \
                     {} inside by > 1/256, holes {}, doubles {}, outside hits {}, near-rim {}",
                    c.total(),
                    t.inside,
                    t.holes,
                    t.doubles,
                    t.outside_hits,
                    t.boundary
                );
                if drawn(front_facing, cull) {
                    assert_eq!(t.doubles, 0, "samples covered twice");
                    assert_eq!(t.holes, 0, "holes inside the disc");
                    assert_eq!(t.outside_hits, 0, "samples covered outside the disc");
                    assert!(t.inside > 100_000, "the disc should cover ~125k samples");
                    // Coverage is a function of the mesh alone: not of the winding or the
                    // tile size.
                    match &reference {
                        None => reference = Some(c.count.clone()),
                        Some(r) => assert!(*r == c.count, "coverage depends on winding or tile size"),
                    }
                } else {
                    assert_eq!(c.total(), 0, "a culled fan drew samples");
                }
            }
        }
    }
}

/// A fan in world space seen in perspective through a camera, sharing vertices but with one
/// rim vertex per triangle duplicated bit for bit (an unshared but identical position must be
/// as watertight as a shared index).
#[test]
fn duplicated_identical_vertices_are_as_watertight_as_shared_ones() {
    let cam =
        Camera::new(DVec3::new(0.3, 1.7, 2.9), DVec3::new(0.0, 0.0, -0.5), DVec3::Y, 50.0, FW, FH, 0.1, 50.0);
    let mvp = cam.view_proj.as_mat4();
    let mut world = vec![Vec3::new(0.01, 0.02, -0.03)];
    for k in 0..FAN {
        let a = std::f32::consts::TAU * k as f32 / FAN as f32 + 0.3;
        world.push(Vec3::new(a.cos() * 1.3, 0.1 * (3.0 * a).sin(), -a.sin() * 1.1));
    }
    let shared: Vec<u32> = (0..FAN as u32).flat_map(|k| [0, 1 + k, 1 + (k + 1) % FAN as u32]).collect();
    // Unshared: every triangle has its own three vertices (same positions).
    let mut flat_world = Vec::new();
    for t in shared.chunks_exact(3) {
        flat_world.extend(t.iter().map(|&k| world[k as usize]));
    }
    let unshared: Vec<u32> = (0..flat_world.len() as u32).collect();
    let clip_s: Vec<Vec4> = world.iter().map(|&p| mvp * p.extend(1.0)).collect();
    let clip_u: Vec<Vec4> = flat_world.iter().map(|&p| mvp * p.extend(1.0)).collect();
    let vp = Viewport { width: FW, height: FH };
    let a = coverage(&[ClipDraw { clip: &clip_s, indices: &shared, cull: Cull::None }], vp, 64);
    let b = coverage(&[ClipDraw { clip: &clip_u, indices: &unshared, cull: Cull::None }], vp, 64);
    let doubles = a.count.iter().filter(|&&n| n > 1).count();
    eprintln!(
        "world fan: covered {} samples (shared) / {} (unshared), doubles {doubles}",
        a.total(),
        b.total()
    );
    assert!(a.total() > 20_000);
    assert_eq!(doubles, 0);
    assert!(a.count == b.count, "duplicated vertices changed coverage");
    // The disc is convex in the plane and seen from above: no holes within its rim. Check
    // with the snapped rim: inside samples by a margin must be covered.
    let screen = vertex::project(&clip_s, vp);
    let rim: Vec<(f64, f64)> = screen[1..].iter().map(|s| (s.x as f64 / 256.0, s.y as f64 / 256.0)).collect();
    let class = classify_rim(&rim, vp, 1e-6);
    let holes = (0..(FW * FH) as usize).filter(|&k| class[k] == Some(true) && a.count[k] == 0).count();
    eprintln!("world fan: holes {holes}");
    assert_eq!(holes, 0);
}

// ---------------------------------------------------------------------------------------------
// (c) a grid that needs clipping: through the near plane and out of the guard band
// ---------------------------------------------------------------------------------------------

/// A ground grid (y = 0 exactly, so its f32 vertices are exactly coplanar) of `n` × `n` quads
/// over x ∈ [−half, half], z ∈ [z0, z1], seen from `cam`: clip-space vertices and indices.
fn ground_grid(cam: &Camera, n: usize, half: f64, z0: f64, z1: f64) -> (Vec<Vec4>, Vec<u32>) {
    let mvp = cam.view_proj.as_mat4();
    let mut clip = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            // Slightly irregular spacing, still monotone, so no edge is aligned with another.
            let u = (i as f64 + 0.3 * (hash01(i as u64) - 0.5) * (i > 0 && i < n) as u8 as f64) / n as f64;
            let v =
                (j as f64 + 0.3 * (hash01(j as u64 + 7777) - 0.5) * (j > 0 && j < n) as u8 as f64) / n as f64;
            let p = Vec3::new((-half + 2.0 * half * u) as f32, 0.0, (z1 + (z0 - z1) * v) as f32);
            clip.push(mvp * p.extend(1.0));
        }
    }
    let indices = grid_indices(n, n);
    (clip, indices)
}

#[test]
fn clipped_grid_through_the_near_plane_and_guard_band_is_watertight() {
    let (w, h) = (512u32, 384u32);
    // Low over a large ground, looking down so that the near plane (1 m) cuts the ground on
    // screen: the grid reaches 10 m behind the eye (near-plane clipping) and 60 m to each side
    // (far outside the ±8 NDC guard band), but only 6 m ahead, so that no snapped far-away
    // sliver folds over (checked below).
    for (k, (eye, target)) in [
        (DVec3::new(0.0, 0.5, 0.0), DVec3::new(0.0, -1.0, -2.6)),
        (DVec3::new(0.013, 0.45, 0.021), DVec3::new(0.4, -1.2, -2.0)),
        (DVec3::new(-0.37, 0.55, 0.11), DVec3::new(-1.4, -0.9, -1.5)),
    ]
    .into_iter()
    .enumerate()
    {
        // Rolled, so that the near plane's cut is not a horizontal line on screen.
        let up = DVec3::new(0.3 * k as f64 - 0.25, 1.0, 0.0);
        clipped_grid_case(k, Camera::new(eye, target, up, 60.0, w, h, 1.0, 100.0));
    }
}

fn clipped_grid_case(k: usize, cam: Camera) {
    let (w, h) = (cam.width, cam.height);
    let vp = Viewport { width: w, height: h };
    let (half, z0, z1) = (60.0, -6.0, 10.0);
    let n = 400;
    let (clip, indices) = ground_grid(&cam, n, half, z0, z1);
    // Precondition: no unclipped triangle flips orientation when snapped (a fold-over would
    // legitimately cover samples twice). Front faces have negative area in y-down space.
    let screen = vertex::project(&clip, vp);
    let folded = indices
        .chunks_exact(3)
        .filter(|t| {
            let [a, b, c] = [t[0], t[1], t[2]].map(|k| screen[k as usize]);
            a.out | b.out | c.out == 0
                && (b.x as i64 - a.x as i64) * (c.y as i64 - a.y as i64)
                    - (b.y as i64 - a.y as i64) * (c.x as i64 - a.x as i64)
                    >= 0
        })
        .count();
    assert_eq!(folded, 0, "view {k}: the test grid has folded triangles");
    // Inside analytically: the ray's hit on y = 0 is inside the rectangle and within the near
    // and far planes; "near the boundary" when that changes within 1/256 sample.
    let inside = |x: f64, y: f64| -> bool {
        let d = cam.ray(x, y);
        if d.y >= 0.0 {
            return false;
        }
        let p = cam.eye + d * (-cam.eye.y / d.y);
        p.x.abs() <= half && p.z >= z0 && p.z <= z1 && cam.in_depth_range(p)
    };
    let eps = 1.0 / 256.0;
    let mut class = vec![None; (w * h) as usize];
    for j in 0..h {
        for i in 0..w {
            let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
            let c = inside(x, y);
            let near = (0..8).any(|k| {
                let a = k as f64 * std::f64::consts::FRAC_PI_4;
                inside(x + eps * a.cos(), y + eps * a.sin()) != c
            });
            class[(j * w + i) as usize] = if near { None } else { Some(c) };
        }
    }
    for cull in [Cull::None, Cull::Back] {
        let c = coverage(&[ClipDraw { clip: &clip, indices: &indices, cull }], vp, 64);
        let t = tally(&c, &class);
        eprintln!(
            "clipped ground grid {k} cull={cull:?}: {} triangles, {} clipped, {} pieces rasterized; covered {} \
             samples, {} inside, holes {}, doubles {}, outside hits {}, near-boundary {}",
            indices.len() / 3,
            c.stats.triangles_clipped,
            c.stats.triangles_rasterized,
            c.total(),
            t.inside,
            t.holes,
            t.doubles,
            t.outside_hits,
            t.boundary
        );
        assert!(c.stats.triangles_clipped > 100, "the grid should need clipping");
        assert!(t.inside > (w * h) as u64 / 8, "view {k}: only {} samples inside", t.inside);
        assert_eq!(t.doubles, 0, "cull={cull:?}: samples covered twice along clipped shared edges");
        assert_eq!(t.holes, 0, "cull={cull:?}: cracks along clipped shared edges");
        assert_eq!(t.outside_hits, 0, "cull={cull:?}: samples covered outside the visible ground");
    }
}

/// Triangle indices of an `nx` × `ny` quad grid with `(nx + 1)` vertices per row: s to the
/// right, t up, so (a, b, c) is counter-clockwise seen from the front; the diagonal alternates
/// so that both directions occur.
fn grid_indices(nx: usize, ny: usize) -> Vec<u32> {
    let v = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut indices = Vec::with_capacity(nx * ny * 6);
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1));
            if (i + j) % 2 == 0 {
                indices.extend_from_slice(&[a, b, c, a, c, d]);
            } else {
                indices.extend_from_slice(&[a, b, d, b, c, d]);
            }
        }
    }
    indices
}
