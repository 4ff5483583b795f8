//! Shared helpers for the rasterizer tests: custom meshes straight into a
//! [`tessel_core::Prepared`], a coverage-count rasterization that ignores depth, an analytic
//! ray caster of the same triangles from the same camera, and error figures (RMSE, PSNR).
//!
//! Conventions are the core's: OpenGL clip space, window (sample-grid) y down, sample (i, j)
//! centred at (i + ½, j + ½). Window positions here are in *samples* of the grid a render
//! uses (pixels when `samples_per_axis` is 1).

use std::sync::Arc;

use glam::{DMat4, DVec3, DVec4, Mat3, Mat4, Vec3, Vec4};
use tessel_core::Cancel;
use tessel_core::geometry::{Mesh, camera};
use tessel_core::image::RgbaImage;
use tessel_core::output::encode::Encoding8;
use tessel_core::passes::{Compose, Drawable, FaceCulling, Frame, PassGraph, Prepared, View, Writes};
use tessel_core::raster::{self, Cull, Draw, RasterStats, Viewport, bin, tile, vertex};
use tessel_core::shade::interp::Mode;
use tessel_core::shade::{AlphaMode, MaterialMaps, Program, SurfaceMaterial};

// ---------------------------------------------------------------------------------------------
// Camera and ray casting
// ---------------------------------------------------------------------------------------------

/// A gluLookAt + gluPerspective camera over a `width` × `height` window, in f64.
#[derive(Debug, Clone, Copy)]
pub struct Camera {
    /// Eye position.
    pub eye: DVec3,
    /// World to clip.
    pub view_proj: DMat4,
    /// Clip to world.
    pub inv_view_proj: DMat4,
    /// Window width (samples).
    pub width: u32,
    /// Window height (samples).
    pub height: u32,
}

impl Camera {
    /// `fov_y` in degrees; the aspect ratio is `width / height`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        eye: DVec3,
        target: DVec3,
        up: DVec3,
        fov_y: f64,
        width: u32,
        height: u32,
        near: f64,
        far: f64,
    ) -> Self {
        let view = camera::look_at(eye, target, up).expect("valid camera");
        let proj = camera::perspective(fov_y, width as f64 / height as f64, near, far);
        let view_proj = proj * view;
        Camera { eye, view_proj, inv_view_proj: view_proj.inverse(), width, height }
    }

    /// The same camera over a grid `s` times finer per axis.
    pub fn scaled(&self, s: u32) -> Self {
        Camera { width: self.width * s, height: self.height * s, ..*self }
    }

    /// World point to clip space.
    pub fn clip(&self, p: DVec3) -> DVec4 {
        self.view_proj * p.extend(1.0)
    }

    /// Whether world point `p` is inside the near and far planes (`−w ≤ z ≤ w`, `w > 0`).
    pub fn in_depth_range(&self, p: DVec3) -> bool {
        let c = self.clip(p);
        c.w > 0.0 && c.z >= -c.w && c.z <= c.w
    }

    /// Window position (x right, y down, in samples) of a world point in front of the eye.
    pub fn to_window(&self, p: DVec3) -> Option<(f64, f64)> {
        let c = self.clip(p);
        if c.w <= 0.0 {
            return None;
        }
        let (x, y) = (c.x / c.w, c.y / c.w);
        Some(((x * 0.5 + 0.5) * self.width as f64, (0.5 - y * 0.5) * self.height as f64))
    }

    /// The direction (not normalised) of the ray from the eye through window point (x, y).
    pub fn ray(&self, x: f64, y: f64) -> DVec3 {
        let nx = x / self.width as f64 * 2.0 - 1.0;
        let ny = 1.0 - y / self.height as f64 * 2.0;
        let p = self.inv_view_proj * DVec4::new(nx, ny, -1.0, 1.0);
        p.truncate() / p.w - self.eye
    }
}

/// A ray's hit on a triangle's plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter (`point = o + t·d`).
    pub t: f64,
    /// The world point.
    pub point: DVec3,
    /// Barycentrics of `point` with respect to the triangle's three vertices (may be negative).
    pub bary: [f64; 3],
}

impl Hit {
    /// Whether the point is inside the triangle (all barycentrics ≥ 0).
    pub fn inside(&self) -> bool {
        self.bary.iter().all(|&b| b >= 0.0)
    }
}

/// Intersects the ray `o + t·d` (t > 0) with the plane of `tri`.
pub fn intersect(o: DVec3, d: DVec3, tri: [DVec3; 3]) -> Option<Hit> {
    let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
    let n = e1.cross(e2);
    let denom = n.dot(d);
    if denom == 0.0 || !denom.is_finite() {
        return None;
    }
    let t = n.dot(tri[0] - o) / denom;
    if t <= 0.0 || !t.is_finite() {
        return None;
    }
    let point = o + d * t;
    let nn = n.dot(n);
    let b1 = (point - tri[0]).cross(e2).dot(n) / nn;
    let b2 = e1.cross(point - tri[0]).dot(n) / nn;
    Some(Hit { t, point, bary: [1.0 - b1 - b2, b1, b2] })
}

/// Analytic ray casting of a triangle list from a camera: the nearest hit inside a triangle
/// and inside the near/far range, as the rasterizer should see it.
#[derive(Debug, Clone)]
pub struct RayCaster {
    /// The camera.
    pub cam: Camera,
    /// World-space triangles.
    pub tris: Vec<[DVec3; 3]>,
}

impl RayCaster {
    /// A caster of `mesh` (transformed by `model`) seen by `cam`.
    pub fn new(cam: Camera, tris: Vec<[DVec3; 3]>) -> Self {
        RayCaster { cam, tris }
    }

    /// The world triangles of a mesh under `model`.
    pub fn mesh_triangles(mesh: &Mesh, model: Mat4) -> Vec<[DVec3; 3]> {
        let m = model.as_dmat4();
        mesh.indices
            .chunks_exact(3)
            .map(|t| [0, 1, 2].map(|k| m.transform_point3(mesh.positions[t[k] as usize].as_dvec3())))
            .collect()
    }

    /// The nearest visible hit at window point (x, y): triangle index and hit.
    pub fn cast(&self, x: f64, y: f64) -> Option<(usize, Hit)> {
        let d = self.cam.ray(x, y);
        let mut best: Option<(usize, Hit)> = None;
        for (k, &tri) in self.tris.iter().enumerate() {
            if let Some(h) = intersect(self.cam.eye, d, tri)
                && h.inside()
                && self.cam.in_depth_range(h.point)
                && best.is_none_or(|(_, b)| h.t < b.t)
            {
                best = Some((k, h));
            }
        }
        best
    }

    /// Whether what is seen (which triangle, or nothing) changes within `eps` samples of
    /// window point (x, y), probing the point and 8 neighbours on a circle of radius `eps`.
    pub fn near_edge(&self, x: f64, y: f64, eps: f64) -> bool {
        let at = |x: f64, y: f64| self.cast(x, y).map(|(k, _)| k);
        let centre = at(x, y);
        (0..8).any(|k| {
            let a = k as f64 * std::f64::consts::FRAC_PI_4;
            at(x + eps * a.cos(), y + eps * a.sin()) != centre
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Meshes and prepared renders
// ---------------------------------------------------------------------------------------------

/// A mesh with vertex colours (linear RGBA) and generated normals.
pub fn mesh(positions: Vec<Vec3>, colors: Vec<Vec4>, indices: Vec<u32>) -> Mesh {
    let mut m = Mesh { positions, colors, indices, ..Default::default() };
    m.generate_normals();
    m.check().expect("valid mesh");
    m
}

/// An unlit white material (the output is the vertex colour).
pub fn unlit() -> SurfaceMaterial {
    SurfaceMaterial {
        color: Vec3::ONE,
        alpha: 1.0,
        specular: 0.0,
        shininess: 1.0,
        unlit: true,
        emissive: Vec3::ZERO,
        alpha_mode: AlphaMode::Blend,
        maps: MaterialMaps::default(),
    }
}

/// A lit material.
pub fn lit(color: Vec3, specular: f32, shininess: f32) -> SurfaceMaterial {
    SurfaceMaterial {
        color,
        alpha: 1.0,
        specular,
        shininess,
        unlit: false,
        emissive: Vec3::ZERO,
        alpha_mode: AlphaMode::Blend,
        maps: MaterialMaps::default(),
    }
}

/// One object of a custom scene.
#[derive(Debug, Clone)]
pub struct Object {
    /// Object-space mesh.
    pub mesh: Mesh,
    /// Object to world.
    pub model: Mat4,
    /// Material.
    pub material: SurfaceMaterial,
    /// Face culling.
    pub cull: Cull,
}

impl Object {
    /// An unlit, unculled object at the world origin.
    pub fn unlit(mesh: Mesh) -> Self {
        Object { mesh, model: Mat4::IDENTITY, material: unlit(), cull: Cull::None }
    }
}

/// A drawable from an object.
pub fn drawable(o: Object, pointer: &str) -> Drawable {
    let normal_matrix = Mat3::from_mat4(o.model).inverse().transpose();
    Drawable {
        program: Program::of(&o.material, &o.mesh),
        mesh: Arc::new(o.mesh),
        model: o.model,
        normal_matrix,
        material: o.material,
        // The harness gives culling in screen space, as the rasterizer takes it.
        cull: o.cull,
        mirrored: false,
        pointer: pointer.to_owned(),
        convex: false,
        closed: false,
    }
}

/// A prepared render of `objects` in one layer `main`: `cam.width` × `cam.height` pixels,
/// `samples_per_axis`² samples per pixel, linear 8-bit encoding, transparent black background,
/// no lights, no ambient.
pub fn prepared(cam: &Camera, samples_per_axis: u32, mode: Mode, objects: Vec<Object>) -> Prepared {
    let n = objects.len();
    let camera = View {
        view_proj: cam.view_proj,
        eye: cam.eye.as_vec3(),
        width: cam.width,
        height: cam.height,
        samples_per_axis,
        mode,
        culling: FaceCulling::AsDrawn,
        objects: (0..n).collect(),
        writes: Writes::ColorDepth,
    };
    let layers = vec![("main".into(), camera.clone())];
    Prepared {
        width: cam.width,
        height: cam.height,
        encoding: Encoding8::Linear,
        camera,
        background: [0.0; 4],
        ambient: Vec3::ZERO,
        lights: Vec::new(),
        objects: objects
            .into_iter()
            .enumerate()
            .map(|(k, o)| drawable(o, &format!("/objects/{k}")))
            .collect(),
        graph: PassGraph::layers(layers, Compose::Stack).expect("one layer and its composite"),
        maps: Vec::new(),
        map_names: Vec::new(),
        targets: Default::default(),
        warnings: Vec::new(),
        tessellated_triangles: 0,
        shadows: Vec::new(),
        environment: None,
    }
}

/// Renders `p` (panics on error).
pub fn render(p: &Prepared) -> Frame {
    tessel_core::render(p, &Cancel::new()).expect("render")
}

/// The first layer's premultiplied colour.
pub fn layer0(f: &Frame) -> &RgbaImage {
    &f.layers[0].color
}

// ---------------------------------------------------------------------------------------------
// Coverage counting (no depth test)
// ---------------------------------------------------------------------------------------------

/// One batch of clip-space triangles for [`coverage`].
#[derive(Debug, Clone, Copy)]
pub struct ClipDraw<'a> {
    /// Clip-space vertices.
    pub clip: &'a [Vec4],
    /// Triangle list.
    pub indices: &'a [u32],
    /// Face culling.
    pub cull: Cull,
}

/// How often each sample was covered.
#[derive(Debug, Clone)]
pub struct Coverage {
    /// Grid width.
    pub width: u32,
    /// Grid height.
    pub height: u32,
    /// Number of triangles (or clipped pieces) covering each sample, row-major.
    pub count: Vec<u32>,
    /// The id of the last triangle covering each sample ([`raster::EMPTY`] if none).
    pub last_id: Vec<u32>,
    /// Rasterizer counters.
    pub stats: RasterStats,
}

impl Coverage {
    /// The count at sample (i, j).
    pub fn at(&self, i: u32, j: u32) -> u32 {
        self.count[(j * self.width + i) as usize]
    }
    /// The last id at sample (i, j).
    pub fn id(&self, i: u32, j: u32) -> u32 {
        self.last_id[(j * self.width + i) as usize]
    }
    /// Total of all counts.
    pub fn total(&self) -> u64 {
        self.count.iter().map(|&c| c as u64).sum()
    }
}

/// Rasterizes `draws` onto a `vp` grid through the core's own binning, tile replay and edge walk
/// ([`bin::bin`], [`bin::Bins::rects`], [`bin::Bins::replay`], [`tile::walk`]), counting every
/// covered sample regardless of depth. Draw `d`'s triangle `t` gets id `first_id(d) + t`.
pub fn coverage(draws: &[ClipDraw<'_>], vp: Viewport, tile_size: u32) -> Coverage {
    let screens: Vec<_> = draws.iter().map(|d| vertex::project(d.clip, vp)).collect();
    let mut first_id = 0u32;
    let mut ds = Vec::new();
    for (d, s) in draws.iter().zip(&screens) {
        ds.push(Draw { clip: d.clip, screen: s, indices: d.indices, cull: d.cull, first_id });
        first_id += (d.indices.len() / 3) as u32;
    }
    let bins = bin::bin(&ds, vp, tile_size, &Cancel::new()).expect("bin");
    let rects = bins.rects();
    let w = vp.width as usize;
    let mut count = vec![0u32; w * vp.height as usize];
    let mut last_id = vec![raster::EMPTY; w * vp.height as usize];
    let mut outside = 0u64;
    for (t, &rect) in rects.iter().enumerate() {
        bins.replay(t, |tri| {
            tile::walk(tri, rect, |i, j, _z| {
                if i < rect.x0 || i >= rect.x0 + rect.w || j < rect.y0 || j >= rect.y0 + rect.h {
                    outside += 1;
                    return;
                }
                let k = j as usize * w + i as usize;
                count[k] += 1;
                last_id[k] = tri.id;
            })
        });
    }
    assert_eq!(outside, 0, "tile::walk reported samples outside its tile");
    Coverage { width: vp.width, height: vp.height, count, last_id, stats: bins.stats }
}

/// Clip-space position (w = 1, z = 0) of window point (x, y) on a `vp` grid; exact in f32 when
/// x·2/width and y·2/height are (e.g. multiples of 1/256 sample on a power-of-two grid).
pub fn window_to_clip(x: f64, y: f64, vp: Viewport) -> Vec4 {
    let nx = x / vp.width as f64 * 2.0 - 1.0;
    let ny = 1.0 - y / vp.height as f64 * 2.0;
    Vec4::new(nx as f32, ny as f32, 0.0, 1.0)
}

// ---------------------------------------------------------------------------------------------
// Error figures
// ---------------------------------------------------------------------------------------------

/// Root mean square of the differences of two equally long sequences (0 when empty).
pub fn rmse(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    if a.is_empty() {
        return 0.0;
    }
    let s: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
    (s / a.len() as f64).sqrt()
}

/// Peak signal-to-noise ratio in dB for an RMSE and a peak value (infinite when RMSE is 0).
pub fn psnr(rmse: f64, peak: f64) -> f64 {
    if rmse == 0.0 { f64::INFINITY } else { 20.0 * (peak / rmse).log10() }
}

/// Whether every channel of every pixel is finite.
pub fn all_finite(img: &RgbaImage) -> bool {
    img.pixels.iter().all(|p| p.iter().all(|c| c.is_finite()))
}

/// A deterministic pseudo-random number in [0, 1) from an integer (splitmix64).
pub fn hash01(mut x: u64) -> f64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}
