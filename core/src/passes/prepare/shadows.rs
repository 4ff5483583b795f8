//! The shadows step: for each light that asks for a shadow, the views its depth maps are
//! rendered from, fitted to what can be seen (model no more than a scene needs).
//!
//! **Takes** the drawables (their world-space bounds), the camera's view and the scene's
//! lights; **gives** per shadowed light a [`ShadowPlan`]: one view (directional, spot) or up to
//! six (point: a cube; a spot wider than 60°: the cube's faces its cone reaches), each drawing
//! every drawable as its material culls it, depth only.
//!
//! * **Receivers** are what the camera can see: each drawable's bounding box clipped to the
//!   camera's frustum (a polytope; its corners). A light whose maps would see none of them gets
//!   no pass at all, and neither does a face of a cube that sees none.
//! * **Directional**: an orthographic map looking along the light, its x and y fitted to the
//!   receivers (or to the scene's `bounds`), a margin of the filter's width, its depth range from
//!   the nearest drawable that can shade them (one whose box overlaps theirs, seen along the
//!   light) to the farthest receiver.
//! * **Spot**: a perspective map from the light along its axis, its field of view the cone's
//!   (and a margin of the filter's width), near and far from the drawables' boxes.
//! * **Point**: six perspective maps, one per cube face (GL order +x, −x, +y, −y, +z, −z), each
//!   reaching a few texels past 90° so that a filter at a face's edge reads that face alone.

use glam::{DMat4, DVec3, DVec4, Vec3};

use super::Drawable;
use crate::geometry::camera;
use crate::raster::Cull;
use crate::scene::{self, Scene};
use crate::shade::shadow::ShadowParams;

/// A light's shadow maps, as planned.
#[derive(Debug, Clone, PartialEq)]
pub struct ShadowPlan {
    /// The light's index in the scene.
    pub light: usize,
    /// Its name in passes and outputs: `light<index>`.
    pub name: String,
    /// How its maps are compared.
    pub params: ShadowParams,
    /// For a cube, the light's position (and then `faces` has six entries).
    pub cube: Option<Vec3>,
    /// Each map's world → clip matrix and side, or `None` for a face that sees nothing visible.
    pub faces: Vec<Option<(DMat4, u32)>>,
    /// The drawables its maps draw (indices, ascending): those that can shadow something
    /// seen ([`casters`]).
    pub casters: Vec<usize>,
    /// Per caster, how its maps cull it (screen space): a closed drawable with the light
    /// outside its box, its back faces (those turned away from the light, which the faces
    /// turned towards it hide); any other as it is drawn.
    pub culls: Vec<Cull>,
}

impl ShadowPlan {
    /// The pass name of face `k`: `shadow:light0`, or for a cube `shadow:light0:+x` and so on.
    pub fn face_name(&self, k: usize) -> String {
        match self.cube {
            Some(_) => format!("shadow:{}:{}", self.name, ["+x", "-x", "+y", "-y", "+z", "-z"][k]),
            None => format!("shadow:{}", self.name),
        }
    }
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Aabb {
    min: DVec3,
    max: DVec3,
}

impl Aabb {
    fn empty() -> Aabb {
        Aabb { min: DVec3::splat(f64::INFINITY), max: DVec3::splat(f64::NEG_INFINITY) }
    }
    fn add(&mut self, p: DVec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }
    fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y && self.min.z <= self.max.z)
    }
    fn corners(&self) -> [DVec3; 8] {
        let (a, b) = (self.min, self.max);
        [0, 1, 2, 3, 4, 5, 6, 7].map(|k| {
            DVec3::new(
                if k & 1 == 0 { a.x } else { b.x },
                if k & 2 == 0 { a.y } else { b.y },
                if k & 4 == 0 { a.z } else { b.z },
            )
        })
    }
    /// Whether `p` is in the box or on it (a light on a closed surface is not outside it).
    fn contains(&self, p: DVec3) -> bool {
        (p.cmpge(self.min) & p.cmple(self.max)).all()
    }
    fn overlaps_xy(&self, o: &Aabb) -> bool {
        self.min.x <= o.max.x && o.min.x <= self.max.x && self.min.y <= o.max.y && o.min.y <= self.max.y
    }
}

/// The world-space box of a drawable.
fn world_box(d: &Drawable) -> Aabb {
    let mut b = Aabb::empty();
    let m = d.model.as_dmat4();
    for p in &d.mesh.positions {
        b.add(m.transform_point3(p.as_dvec3()));
    }
    b
}

/// The corners of `b` ∩ the frustum of `clip` (world → clip): every corner of each of the
/// box's faces clipped to the frustum's six planes, and every corner of the frustum inside the
/// box. Empty when they do not meet.
fn clipped_corners(b: &Aabb, clip: &DMat4) -> Vec<DVec3> {
    if b.is_empty() {
        return Vec::new();
    }
    let rows = [clip.row(0), clip.row(1), clip.row(2), clip.row(3)];
    // −w ≤ x, y, z ≤ w: six planes, each `plane · (p, 1) ≥ 0` inside.
    let planes = [
        rows[3] + rows[0],
        rows[3] - rows[0],
        rows[3] + rows[1],
        rows[3] - rows[1],
        rows[3] + rows[2],
        rows[3] - rows[2],
    ];
    let c = b.corners();
    let faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]];
    let mut out = Vec::new();
    for f in faces {
        let mut poly: Vec<DVec3> = f.iter().map(|&k| c[k]).collect();
        for pl in &planes {
            let d = |p: DVec3| pl.dot(p.extend(1.0));
            let mut next = Vec::with_capacity(poly.len() + 2);
            for (k, &a) in poly.iter().enumerate() {
                let b2 = poly[(k + 1) % poly.len()];
                let (da, db) = (d(a), d(b2));
                if da >= 0.0 {
                    next.push(a);
                }
                if (da >= 0.0) != (db >= 0.0) {
                    next.push(a + (b2 - a) * (da / (da - db)));
                }
            }
            poly = next;
            if poly.is_empty() {
                break;
            }
        }
        out.extend(poly);
    }
    // The frustum's corners inside the box (a frustum inside a large box touches no face).
    if let Some(inv) = Some(clip.inverse()).filter(|m| m.is_finite()) {
        for k in 0..8 {
            let ndc = DVec4::new(
                if k & 1 == 0 { -1.0 } else { 1.0 },
                if k & 2 == 0 { -1.0 } else { 1.0 },
                if k & 4 == 0 { -1.0 } else { 1.0 },
                1.0,
            );
            let p = inv * ndc;
            let p = p.truncate() / p.w;
            let eps = 1e-9 * (1.0 + p.abs().max_element());
            if p.is_finite() && (p.cmpge(b.min - eps) & p.cmple(b.max + eps)).all() {
                out.push(p);
            }
        }
    }
    out.retain(|p| p.is_finite());
    out
}

/// How many texels past a map's edge its filter may read.
fn margin(pcf: u32) -> f64 {
    (pcf / 2 + 2) as f64
}

/// The shadow plans of `scene`'s lights, for `objects` seen by the camera's `camera` (world →
/// clip).
pub(super) fn plan(scene: &Scene, objects: &[Drawable], camera: &DMat4) -> Vec<ShadowPlan> {
    if scene.lights.iter().all(|l| l.shadow().is_none()) {
        return Vec::new();
    }
    let boxes: Vec<Aabb> = objects.iter().map(world_box).collect();
    // What the camera sees of each drawable: its box clipped to the frustum (corners).
    let seen_each: Vec<Vec<DVec3>> = boxes.iter().map(|b| clipped_corners(b, camera)).collect();
    let seen: Vec<DVec3> = seen_each.iter().flatten().copied().collect();
    let convex: Vec<bool> = objects.iter().map(|o| o.convex).collect();
    let mut plans = Vec::new();
    for (i, light) in scene.lights.iter().enumerate() {
        let Some(sh) = light.shadow() else { continue };
        let params = ShadowParams {
            bias: sh.bias,
            slope_bias: sh.slope_bias,
            normal_offset: sh.normal_offset,
            pcf: sh.pcf,
        };
        // The maps: one (directional, a spot of at most 60°) or a cube's faces.
        let (cube_at, faces) = match light {
            scene::Light::Directional(d) => {
                let dir = DVec3::from_array(d.direction.map(f64::from)).normalize();
                let bounds = sh.bounds.as_ref().map(|b| {
                    let mut a = Aabb::empty();
                    a.add(DVec3::from_array(b.min.map(f64::from)));
                    a.add(DVec3::from_array(b.max.map(f64::from)));
                    a.corners().to_vec()
                });
                let face = match &bounds {
                    Some(b) => directional(dir, b, &boxes, sh.size, sh.pcf),
                    None => directional_fitted(dir, (&seen_each, &convex), &boxes, sh.size, sh.pcf),
                };
                (None, vec![face.map(|m| (m, sh.size))])
            }
            scene::Light::Spot(s) if s.cone_angle <= 60.0 => {
                let pos = DVec3::from_array(s.position.map(f64::from));
                let axis = DVec3::from_array(s.direction.map(f64::from)).normalize();
                let half = (s.cone_angle as f64).to_radians();
                // The cone's half-angle and the filter's margin in texels past it.
                let t = half.tan() * (1.0 + 2.0 * margin(sh.pcf) / sh.size as f64);
                let face =
                    perspective(pos, axis, t, &seen, nearest_surface(pos, objects)).map(|m| (m, sh.size));
                (None, vec![face])
            }
            scene::Light::Spot(s) => {
                let pos = DVec3::from_array(s.position.map(f64::from));
                let axis = DVec3::from_array(s.direction.map(f64::from)).normalize();
                // A face (half-diagonal 54.7°) reaches the cone where their axes are closer
                // than the two half-angles.
                let reach = (s.cone_angle as f64).to_radians() + 2f64.sqrt().atan();
                let near = nearest_surface(pos, objects);
                (Some(pos), cube(pos, sh.size, sh.pcf, &seen, near, |a| a.dot(axis).acos() < reach))
            }
            scene::Light::Point(p) => {
                let pos = DVec3::from_array(p.position.map(f64::from));
                (Some(pos), cube(pos, sh.size, sh.pcf, &seen, nearest_surface(pos, objects), |_| true))
            }
        };
        let casters = casters(light, &boxes, (&seen_each, &convex));
        let culls = culls(light, &casters, objects, &boxes);
        let cube = cube_at.map(|p| p.as_vec3());
        let plan = ShadowPlan { light: i, name: format!("light{i}"), params, cube, faces, casters, culls };
        if plan.faces.iter().any(Option::is_some) && !plan.casters.is_empty() {
            plans.push(plan);
        }
    }
    plans
}

/// How `light`'s maps cull each of `casters` (see [`ShadowPlan::culls`]): a closed drawable
/// with the light outside its box, its faces turned away from the light; any other as drawn.
fn culls(light: &scene::Light, casters: &[usize], objects: &[Drawable], boxes: &[Aabb]) -> Vec<Cull> {
    let position = match light {
        scene::Light::Directional(_) => None,
        scene::Light::Point(p) => Some(p.position),
        scene::Light::Spot(s) => Some(s.position),
    }
    .map(|p| DVec3::from_array(p.map(f64::from)));
    casters
        .iter()
        .map(|&c| {
            let o = &objects[c];
            let outside = position.is_none_or(|p| !boxes[c].contains(p));
            match (o.closed && outside, o.mirrored) {
                (true, false) => Cull::Back,
                (true, true) => Cull::Front,
                (false, _) => o.cull,
            }
        })
        .collect()
}

/// The drawables that can shadow what the camera sees of another, or of themselves where they
/// are not convex, under `light` (indices into `boxes`, ascending): the only ones its maps
/// draw. A shadow falls where the caster's box swept away from the light (along a directional
/// light, away from a point or spot light's position) meets a receiver's seen box; a caster
/// whose sweep only touches a receiver, as a ground plane under what rests on it, shadows none
/// of it.
fn casters(light: &scene::Light, boxes: &[Aabb], (seen, convex): (&[Vec<DVec3>], &[bool])) -> Vec<usize> {
    let receivers: Vec<(usize, Aabb)> = seen
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.is_empty())
        .map(|(r, s)| {
            let mut b = Aabb::empty();
            s.iter().for_each(|&p| b.add(p));
            (r, b)
        })
        .collect();
    let shadows = |c: &Aabb, r: &Aabb| match light {
        scene::Light::Directional(d) => swept_meets(c, r, DVec3::from_array(d.direction.map(f64::from))),
        scene::Light::Point(p) => from_point_meets(c, r, DVec3::from_array(p.position.map(f64::from))),
        scene::Light::Spot(s) => from_point_meets(c, r, DVec3::from_array(s.position.map(f64::from))),
    };
    (0..boxes.len())
        .filter(|&c| !boxes[c].is_empty())
        .filter(|&c| receivers.iter().any(|(r, rb)| !(*r == c && convex[c]) && shadows(&boxes[c], rb)))
        .collect()
}

/// Whether two intervals overlap by more than `eps` (touching is not meeting).
fn overlap(a: (f64, f64), b: (f64, f64), eps: f64) -> bool {
    a.0 < b.1 - eps && b.0 < a.1 - eps
}

/// A tolerance for boxes `a` and `b`: a billionth of their size (and of their distance from the
/// origin), so that rounding in their corners never makes two boxes that touch overlap.
fn tolerance(a: &Aabb, b: &Aabb) -> f64 {
    let scale = [a.min, a.max, b.min, b.max].iter().map(|p| p.abs().max_element()).fold(1.0, f64::max);
    1e-9 * scale
}

/// Whether box `c` swept along `dir` (to infinity) overlaps box `r`: no separating axis among
/// the boxes' faces and their edges crossed with `dir` (the sweep's other faces), which for
/// two convex polytopes is exact.
fn swept_meets(c: &Aabb, r: &Aabb, dir: DVec3) -> bool {
    let eps = tolerance(c, r);
    let axes = [DVec3::X, DVec3::Y, DVec3::Z, DVec3::X.cross(dir), DVec3::Y.cross(dir), DVec3::Z.cross(dir)];
    axes.iter().filter(|a| a.length_squared() > 1e-12).all(|&a| {
        let project = |b: &Aabb| {
            let d = b.corners().map(|p| p.dot(a));
            (
                d.iter().copied().fold(f64::INFINITY, f64::min),
                d.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        let (mut lo, mut hi) = project(c);
        let along = a.dot(dir);
        if along > 1e-12 {
            hi = f64::INFINITY;
        } else if along < -1e-12 {
            lo = f64::NEG_INFINITY;
        }
        overlap((lo, hi), project(r), eps)
    })
}

/// Whether box `c` can shadow a point of box `r` from a light at `pos`: a segment from the
/// light to the receiver can meet the caster only where the caster's box overlaps the box
/// around the receiver and the light (a conservative test: a plane of the world's axes that
/// separates them separates every such segment from the caster).
fn from_point_meets(c: &Aabb, r: &Aabb, pos: DVec3) -> bool {
    let mut hull = *r;
    hull.add(pos);
    let eps = tolerance(c, &hull);
    (0..3).all(|k| overlap((c.min[k], c.max[k]), (hull.min[k], hull.max[k]), eps))
}

/// Some unit vector not parallel to `d`, for a view's up.
fn up_for(d: DVec3) -> DVec3 {
    if d.y.abs() < 0.99 { DVec3::Y } else { DVec3::X }
}

/// The orthographic map of a light travelling along `dir` fitted to where a shadow can fall on
/// what the camera sees: seen along the light, the overlap of each caster's box with each
/// receiver's seen part that lies behind the caster's nearest point (a convex drawable, which
/// cannot shadow itself, is not its own caster). `None` where no shadow can fall on anything
/// seen.
fn directional_fitted(
    dir: DVec3,
    (seen, convex): (&[Vec<DVec3>], &[bool]),
    boxes: &[Aabb],
    size: u32,
    pcf: u32,
) -> Option<DMat4> {
    let view = camera::look_at(DVec3::ZERO, dir, up_for(dir))?;
    let in_view = |pts: &mut dyn Iterator<Item = DVec3>| {
        let mut b = Aabb::empty();
        pts.for_each(|p| b.add(view.transform_point3(p)));
        b
    };
    let casters: Vec<Aabb> = boxes.iter().map(|b| in_view(&mut b.corners().into_iter())).collect();
    let receivers: Vec<Aabb> = seen.iter().map(|s| in_view(&mut s.iter().copied())).collect();
    // The region (in light view space) the map must cover.
    let mut cover = Aabb::empty();
    for (r, rb) in receivers.iter().enumerate().filter(|(_, b)| !b.is_empty()) {
        for (c, cb) in casters.iter().enumerate().filter(|(_, b)| !b.is_empty()) {
            // Light view space looks down −z: nearer the light is larger z.
            if (c == r && convex[c]) || !cb.overlaps_xy(rb) || cb.max.z <= rb.min.z {
                continue;
            }
            let lo = DVec3::new(cb.min.x.max(rb.min.x), cb.min.y.max(rb.min.y), rb.min.z);
            let hi = DVec3::new(cb.max.x.min(rb.max.x), cb.max.y.min(rb.max.y), cb.max.z);
            cover.add(lo);
            cover.add(hi);
        }
    }
    if cover.is_empty() {
        return None;
    }
    let inverse = view.inverse();
    directional(dir, &cover.corners().map(|p| inverse.transform_point3(p)), boxes, size, pcf)
}

/// The orthographic map of a light travelling along `dir` that covers the points `cover`
/// (fitted in x and y, with the filter's margin) and every drawable box that can shade them.
fn directional(dir: DVec3, cover: &[DVec3], boxes: &[Aabb], size: u32, pcf: u32) -> Option<DMat4> {
    if cover.is_empty() {
        return None;
    }
    let view = camera::look_at(DVec3::ZERO, dir, up_for(dir))?;
    let to_view = |p: DVec3| view.transform_point3(p);
    let mut r = Aabb::empty();
    cover.iter().for_each(|&p| r.add(to_view(p)));
    // Casters: boxes that overlap the receivers seen along the light.
    let mut near = r.max.z;
    for b in boxes {
        let mut v = Aabb::empty();
        b.corners().iter().for_each(|&p| v.add(to_view(p)));
        if !v.is_empty() && v.overlaps_xy(&r) {
            near = near.max(v.max.z);
        }
    }
    // View space looks down −z: depth is −z, from the nearest caster to the farthest receiver.
    let (n, f) = (-near, -r.min.z);
    let extent = (r.max.x - r.min.x).max(r.max.y - r.min.y).max(1e-6);
    let pad = extent * margin(pcf) / size as f64;
    let depth_pad = (f - n).abs().max(extent) * 1e-3 + 1e-6;
    let (l, rt) = (r.min.x - pad, r.max.x + pad);
    let (b, t) = (r.min.y - pad, r.max.y + pad);
    let proj = camera::ortho(l, rt, b, t, n - depth_pad, f + depth_pad);
    Some(proj * view).filter(|m| m.is_finite())
}

/// The distance from `pos` to the nearest triangle of `objects` (its surface, not its box: a
/// light inside a room is as near as the nearest wall, not 0).
fn nearest_surface(pos: DVec3, objects: &[Drawable]) -> f64 {
    let mut best = f64::INFINITY;
    for o in objects {
        let m = o.model.as_dmat4();
        let v: Vec<DVec3> = o.mesh.positions.iter().map(|p| m.transform_point3(p.as_dvec3())).collect();
        for t in o.mesh.indices.chunks_exact(3) {
            let [a, b, c] = [v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]];
            best = best.min((closest_on_triangle(pos, a, b, c) - pos).length());
        }
    }
    best
}

/// The point of triangle `abc` closest to `p` (Ericson, *Real-Time Collision Detection*, 5.1.5).
fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    let q = a + ab * v + ac * w;
    if q.is_finite() { q } else { a }
}

/// Near and far of a perspective map from `pos` along `axis` with half-width `t`: the nearest
/// surface (`nearest` away: a little nearer, and as a depth along the axis, which at the
/// frustum's corners is the distance over √(1 + 2t²)) and the farthest of the points `cover`
/// in front of the light.
fn depth_range(pos: DVec3, axis: DVec3, t: f64, cover: &[DVec3], nearest: f64) -> Option<(f64, f64)> {
    let nearest = nearest / (1.0 + 2.0 * t * t).sqrt();
    let far = cover.iter().map(|&p| (p - pos).dot(axis)).fold(f64::NEG_INFINITY, f64::max);
    if far.is_nan() || far <= 0.0 {
        return None;
    }
    let far = far * 1.001 + 1e-6;
    Some(((0.9 * nearest).min(far * 0.5).max(far * 1e-4), far))
}

/// A perspective map from `pos` along `axis` with half-width `t` (the tangent of its half
/// field of view), or `None` if it sees none of the points `cover`.
fn perspective(pos: DVec3, axis: DVec3, t: f64, cover: &[DVec3], nearest: f64) -> Option<DMat4> {
    let view = camera::look_at(pos, pos + axis, up_for(axis))?;
    let (near, far) = depth_range(pos, axis, t, cover, nearest)?;
    let fov = 2.0 * t.atan().to_degrees();
    let vp = camera::perspective(fov, 1.0, near, far) * view;
    // Does it see any receiver? Clip their hull's box to its frustum.
    let mut hull = Aabb::empty();
    cover.iter().for_each(|&p| hull.add(p));
    (!clipped_corners(&hull, &vp).is_empty() && vp.is_finite()).then_some(vp)
}

/// The six faces of a cube around `pos` (GL order), each reaching the filter's margin past
/// 90°; a face is planned where `wanted` holds for its axis and it sees a receiver.
fn cube(
    pos: DVec3,
    size: u32,
    pcf: u32,
    cover: &[DVec3],
    nearest: f64,
    wanted: impl Fn(DVec3) -> bool,
) -> Vec<Option<(DMat4, u32)>> {
    let axes = [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z];
    let t = 1.0 + 2.0 * margin(pcf) / size as f64;
    axes.iter()
        .map(|&a| {
            if !wanted(a) {
                return None;
            }
            // The receivers this face can see: in front of it.
            let front: Vec<DVec3> = cover.iter().copied().filter(|&p| (p - pos).dot(a) > 0.0).collect();
            perspective(pos, a, t, &front, nearest).map(|m| (m, size))
        })
        .collect()
}
