//! Perspective-correct against affine interpolation.
//!
//! A quad (two triangles) carries its (u, v) as vertex colour (R = u, G = v). It is tilted so
//! that its far edge is `ratio` times deeper than its near edge, for ratios 1, 2, 4, 8, 16,
//! while its projection stays the same square on screen. Against an analytic ray cast of
//! (u, v) at each pixel centre, the error is measured in 8-bit LSB on the linear 0..255 scale
//! (RMSE over covered pixels): perspective-correct interpolation stays far below 0.5 LSB at
//! every ratio (and below 0.5 LSB RMSE after 8-bit encoding, which adds the quantization),
//! while affine interpolation is exact at ratio 1 and its error grows with the ratio. Affine
//! is itself checked against its own analytic reference (screen-space barycentrics).
//!
//! Flat mode gives exactly the last vertex's colour per triangle.

use glam::{DVec3, Vec4};
use tessel_core::image::RgbaImage;
use tessel_core::output::encode;
use tessel_core::shade::interp::Mode;
use tessel_tests::harness::{self, Camera, Object, RayCaster, intersect, rmse};

const N: u32 = 256;
/// The quad's corners on screen, in NDC.
const EXTENT: f64 = 0.8;

fn camera() -> Camera {
    Camera::new(DVec3::ZERO, DVec3::new(0.0, 0.0, -1.0), DVec3::Y, 60.0, N, N, 0.1, 100.0)
}

/// The quad for `ratio`: bottom edge at view depth 1, top edge at depth `ratio`, projecting to
/// the square |x|, |y| ≤ EXTENT in NDC. Vertex k has uv `UV[k]`.
const UV: [(f32, f32); 4] = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];

/// The quad's corners in world space (f64), in `UV` order.
fn corners(ratio: f64) -> [DVec3; 4] {
    let t = 30f64.to_radians().tan();
    let at = |x: f64, y: f64, d: f64| DVec3::new(x * d * t, y * d * t, -d);
    let e = EXTENT;
    [at(-e, -e, 1.0), at(e, -e, 1.0), at(e, e, ratio), at(-e, e, ratio)]
}

fn quad(ratio: f64) -> harness::Object {
    let positions = corners(ratio).iter().map(|p| p.as_vec3()).collect();
    let colors = UV.iter().map(|&(u, v)| Vec4::new(u, v, 0.0, 1.0)).collect();
    Object::unlit(harness::mesh(positions, colors, vec![0, 1, 2, 0, 2, 3]))
}

struct Errors {
    /// Perspective (float output) against the ray cast, LSB.
    persp_rmse: f64,
    persp_max: f64,
    /// Perspective after 8-bit linear encoding against the exact ray cast, LSB.
    persp8_rmse: f64,
    persp8_max: f64,
    /// Affine against the ray cast, LSB.
    affine_rmse: f64,
    affine_max: f64,
    /// Affine against screen-space barycentrics (its own definition), LSB.
    affine_self_max: f64,
    pixels: usize,
}

fn render(cam: &Camera, mode: Mode, obj: Object) -> (RgbaImage, Vec<u8>) {
    let p = harness::prepared(cam, 1, mode, vec![obj]);
    let f = harness::render(&p);
    let img = harness::layer0(&f).clone();
    let png = encode::png(&img, p.encoding).expect("png");
    let rgba = image::load_from_memory(&png).expect("decode png").to_rgba8().into_raw();
    (img, rgba)
}

/// Where the ray through window point (x, y) meets a mesh: the vertex indices of the
/// triangle hit and the barycentrics of the hit point.
type Locate<'a> = dyn Fn(f64, f64) -> Option<([usize; 3], [f64; 3])> + 'a;

fn measure(ratio: f64) -> Errors {
    let cam = camera();
    let obj = quad(ratio);
    let caster = RayCaster::new(cam, RayCaster::mesh_triangles(&obj.mesh, obj.model));
    let tri_idx = [[0usize, 1, 2], [0, 2, 3]];
    measure_mesh(&cam, obj, &|x, y| caster.cast(x, y).map(|(k, h)| (tri_idx[k], h.bary)))
}

/// Errors of `obj` (vertex colour = (u, v)) against the analytic reference of `locate`.
fn measure_mesh(cam: &Camera, obj: Object, locate: &Locate<'_>) -> Errors {
    let cam = *cam;
    let uvs: Vec<(f64, f64)> = obj.mesh.colors.iter().map(|c| (c.x as f64, c.y as f64)).collect();
    let (persp, persp8) = render(&cam, Mode::Perspective, obj.clone());
    let (affine, _) = render(&cam, Mode::Affine, obj.clone());
    // Screen-space positions of the vertices, for the affine reference.
    let win: Vec<(f64, f64)> =
        obj.mesh.positions.iter().map(|p| cam.to_window(p.as_dvec3()).expect("in front")).collect();
    let (mut exact, mut got_p, mut got_p8, mut got_a, mut screen) = (vec![], vec![], vec![], vec![], vec![]);
    for j in 0..N {
        for i in 0..N {
            let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
            let Some((idx, bary)) = locate(x, y) else { continue };
            let (pp, pa) = (persp.get(i, j), affine.get(i, j));
            if pp[3] < 0.5 || pa[3] < 0.5 {
                continue; // an edge pixel the rasterizer left out: no colour to compare
            }
            let uv = |w: [f64; 3]| -> [f64; 2] {
                let mut r = [0.0; 2];
                for (v, &wv) in idx.iter().zip(&w) {
                    r[0] += wv * uvs[*v].0;
                    r[1] += wv * uvs[*v].1;
                }
                r
            };
            // 2D barycentrics of the pixel centre in the projected triangle.
            let [a, b, c] = idx.map(|v| win[v]);
            let area = (b.0 - a.0) * (c.1 - a.1) - (c.0 - a.0) * (b.1 - a.1);
            let l1 = ((x - a.0) * (c.1 - a.1) - (c.0 - a.0) * (y - a.1)) / area;
            let l2 = ((b.0 - a.0) * (y - a.1) - (x - a.0) * (b.1 - a.1)) / area;
            let e = uv(bary);
            let s = uv([1.0 - l1 - l2, l1, l2]);
            let k8 = ((j * N + i) * 4) as usize;
            for ch in 0..2 {
                exact.push(e[ch] * 255.0);
                screen.push(s[ch] * 255.0);
                got_p.push(pp[ch] as f64 * 255.0);
                got_a.push(pa[ch] as f64 * 255.0);
                got_p8.push(persp8[k8 + ch] as f64);
            }
        }
    }
    let max = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    Errors {
        persp_rmse: rmse(&got_p, &exact),
        persp_max: max(&got_p, &exact),
        persp8_rmse: rmse(&got_p8, &exact),
        persp8_max: max(&got_p8, &exact),
        affine_rmse: rmse(&got_a, &exact),
        affine_max: max(&got_a, &exact),
        affine_self_max: max(&got_a, &screen),
        pixels: exact.len() / 2,
    }
}

#[test]
fn perspective_is_exact_and_affine_error_grows_with_depth_ratio() {
    let ratios = [1.0, 2.0, 4.0, 8.0, 16.0];
    let mut out = String::from(
        "two-triangle quad:\nratio | pixels | persp RMSE (max) LSB | persp 8-bit RMSE (max) | affine RMSE (max) | \
         affine vs screen-space max\n",
    );
    let mut table = Vec::new();
    for &r in &ratios {
        let e = measure(r);
        out += &format!(
            "{r:5} | {:6} | {:.2e} ({:.2e}) | {:.3} ({:.2}) | {:8.3} ({:7.3}) | {:.2e}\n",
            e.pixels,
            e.persp_rmse,
            e.persp_max,
            e.persp8_rmse,
            e.persp8_max,
            e.affine_rmse,
            e.affine_max,
            e.affine_self_max
        );
        table.push(e);
    }
    eprint!("{out}");
    for (r, e) in ratios.iter().zip(&table) {
        // The quad is the same 204 × 204-pixel square on screen at every ratio.
        assert!(e.pixels > 40_000, "ratio {r}: only {} pixels compared", e.pixels);
        // Float output: perspective-correct to a tiny fraction of an LSB.
        assert!(e.persp_rmse < 1e-4, "ratio {r}: perspective RMSE {} LSB", e.persp_rmse);
        assert!(e.persp_max < 1e-3, "ratio {r}: perspective max error {} LSB", e.persp_max);
        // 8-bit: only the rounding remains (uniform rounding alone is ~0.29 LSB RMSE, ≤ 0.5 max).
        assert!(e.persp8_rmse < 0.5, "ratio {r}: 8-bit perspective RMSE {} LSB", e.persp8_rmse);
        assert!(e.persp8_max <= 0.52, "ratio {r}: 8-bit perspective max error {} LSB", e.persp8_max);
        // Affine is what it says: screen-space barycentrics.
        assert!(e.affine_self_max < 1e-3, "ratio {r}: affine vs screen space {} LSB", e.affine_self_max);
    }
    // Ratio 1: the quad faces the eye, affine and perspective agree.
    assert!(table[0].affine_rmse < 1e-4, "ratio 1: affine RMSE {}", table[0].affine_rmse);
    for k in 1..table.len() {
        assert!(
            table[k].affine_rmse > table[k - 1].affine_rmse * 1.2 + 0.01,
            "affine error should grow with the ratio: {} then {}",
            table[k - 1].affine_rmse,
            table[k].affine_rmse
        );
    }
    assert!(table[4].affine_rmse > 5.0, "ratio 16: affine RMSE only {} LSB", table[4].affine_rmse);
}

#[test]
fn flat_mode_gives_the_last_vertex_colour_of_each_triangle() {
    let cam = camera();
    let obj = quad(4.0);
    let caster = RayCaster::new(cam, RayCaster::mesh_triangles(&obj.mesh, obj.model));
    let (img, _) = render(&cam, Mode::Flat, obj.clone());
    // Triangle 0 is (0, 1, 2), triangle 1 is (0, 2, 3): their last vertices.
    let last = [obj.mesh.colors[2], obj.mesh.colors[3]];
    assert_ne!(last[0], last[1]);
    let mut counts = [0u32; 2];
    let mut ambiguous = 0;
    for j in 0..N {
        for i in 0..N {
            let px = img.get(i, j);
            let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
            if px[3] == 0.0 {
                continue;
            }
            let want = |k: usize| last[k].to_array() == px;
            match caster.cast(x, y) {
                Some((k, _)) if want(k) => counts[k] += 1,
                _ if caster.near_edge(x, y, 1.0 / 256.0) && (want(0) || want(1)) => ambiguous += 1,
                hit => panic!("pixel ({i}, {j}) = {px:?}, ray cast {hit:?}, last-vertex colours {last:?}"),
            }
        }
    }
    eprintln!(
        "flat: {} px of triangle 0, {} px of triangle 1, {ambiguous} on the shared edge",
        counts[0], counts[1]
    );
    assert!(counts[0] > 10_000 && counts[1] > 10_000);
    // The diagonal x + y = 256 runs exactly through pixel centres: at most one per row.
    assert!(ambiguous <= 256);
}

/// The same quad cut into n × n cells (vertex (i, j) at the bilinear point (i/n, j/n) of the
/// corners, colour (i/n, j/n)): small triangles, the shading setup's small-triangle path.
fn tessellated(ratio: f64, n: usize) -> Object {
    let c = corners(ratio);
    let at = |u: f64, v: f64| {
        c[0] * (1.0 - u) * (1.0 - v) + c[1] * u * (1.0 - v) + c[2] * u * v + c[3] * (1.0 - u) * v
    };
    let (mut positions, mut colors) = (Vec::new(), Vec::new());
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
            positions.push(at(u, v).as_vec3());
            colors.push(Vec4::new(u as f32, v as f32, 0.0, 1.0));
        }
    }
    let vi = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut indices = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (vi(i, j), vi(i + 1, j), vi(i + 1, j + 1), vi(i, j + 1));
            indices.extend_from_slice(&[a, b, c, a, c, d]);
        }
    }
    Object::unlit(harness::mesh(positions, colors, indices))
}

#[test]
fn tessellated_quad_small_triangles_are_perspective_correct_too() {
    let cam = camera();
    let n = 48;
    let mut table = Vec::new();
    let mut out = format!(
        "tessellated {n} x {n}: ratio | pixels | persp RMSE (max) LSB | affine RMSE (max) | affine vs screen-space max\n"
    );
    for ratio in [1.0, 4.0, 16.0] {
        let obj = tessellated(ratio, n);
        let c = corners(ratio);
        let outline = RayCaster::new(cam, vec![[c[0], c[1], c[2]], [c[0], c[2], c[3]]]);
        let tris = RayCaster::mesh_triangles(&obj.mesh, obj.model);
        let indices = obj.mesh.indices.clone();
        // Locate the hit on the outline's plane in the (u, v) parameters, then find the small
        // triangle around it among the neighbouring cells and intersect that one exactly.
        let locate = |x: f64, y: f64| -> Option<([usize; 3], [f64; 3])> {
            let (_, hit) = outline.cast(x, y)?;
            let p = hit.point;
            let v =
                if ratio > 1.0 { (-p.z - 1.0) / (ratio - 1.0) } else { (p.y - c[0].y) / (c[3].y - c[0].y) };
            let (l, r) = (c[0] + (c[3] - c[0]) * v, c[1] + (c[2] - c[1]) * v);
            let u = (p.x - l.x) / (r.x - l.x);
            let (ci, cj) = ((u * n as f64).floor() as i64, (v * n as f64).floor() as i64);
            let d = cam.ray(x, y);
            let mut best: Option<([usize; 3], [f64; 3])> = None;
            for cj in cj - 1..=cj + 1 {
                for ci in ci - 1..=ci + 1 {
                    if ci < 0 || cj < 0 || ci >= n as i64 || cj >= n as i64 {
                        continue;
                    }
                    for half in 0..2 {
                        let t = 2 * (cj as usize * n + ci as usize) + half;
                        let Some(h) = intersect(cam.eye, d, tris[t]) else { continue };
                        let score = h.bary.iter().copied().fold(f64::INFINITY, f64::min);
                        let best_score = best
                            .map_or(f64::NEG_INFINITY, |b| b.1.iter().copied().fold(f64::INFINITY, f64::min));
                        if score > best_score {
                            let ix = &indices[3 * t..3 * t + 3];
                            best = Some(([ix[0] as usize, ix[1] as usize, ix[2] as usize], h.bary));
                        }
                    }
                }
            }
            best
        };
        let e = measure_mesh(&cam, obj, &locate);
        out += &format!(
            "{ratio:5} | {:6} | {:.2e} ({:.2e}) | {:.3} ({:.3}) | {:.2e}\n",
            e.pixels, e.persp_rmse, e.persp_max, e.affine_rmse, e.affine_max, e.affine_self_max
        );
        table.push((ratio, e));
    }
    eprint!("{out}");
    let mut affine = Vec::new();
    for (ratio, e) in table {
        assert!(e.pixels > 40_000, "ratio {ratio}: only {} pixels compared", e.pixels);
        assert!(e.persp_rmse < 1e-4, "ratio {ratio}: perspective RMSE {} LSB", e.persp_rmse);
        assert!(e.persp_max < 1e-3, "ratio {ratio}: perspective max error {} LSB", e.persp_max);
        assert!(
            e.persp8_rmse < 0.5 && e.persp8_max <= 0.52,
            "ratio {ratio}: 8-bit {} / {}",
            e.persp8_rmse,
            e.persp8_max
        );
        assert!(e.affine_self_max < 1e-3, "ratio {ratio}: affine vs screen space {} LSB", e.affine_self_max);
        affine.push(e.affine_rmse);
    }
    // Small triangles make affine's error small, but it still grows with the ratio.
    assert!(affine[0] < 1e-3 && affine[1] > affine[0] && affine[2] > affine[1], "affine RMSE {affine:?}");
}
