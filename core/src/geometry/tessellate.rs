//! Tessellation and displacement: the geometry stage that displacement maps need, before the
//! vertex stage, run for the view that draws the mesh.
//!
//! **Takes** an indexed mesh in object space and an [`ObjectView`] (the view, brought into the
//! mesh's object space); **gives** ([`tessellate`]) the mesh refined, either `levels` times
//! everywhere ([`Refine::Levels`]: each triangle into four) or adaptively
//! ([`Refine::MaxEdgePx`]): an edge is halved while its projected length in the view is more
//! than `max_edge_px` and the view can see it; an edge of a closed mesh whose both ends face
//! away from the eye is allowed [`BACK_COARSER`] times as long. A triangle is split by the
//! edges that split (into two, three or four), so neighbours always agree. Then
//! [`Tessellation::displace`] moves every vertex along its smoothed normal by `scale` × the
//! height the map gives, and gives the displaced surface's normals.
//!
//! **Smooth.** A midpoint is put on the surface the vertex normals describe
//! ([`curved_midpoint`]), not on the flat triangle: a sphere of a few hundred triangles,
//! refined, is round, and its displaced normals show the map, not the facets it was made of.
//! Hard edges (a box's: one position, several normals) stay straight.
//!
//! **Crack-free, by construction.** Whether an edge is halved depends on nothing but its two
//! end positions and normals (and the view), computed the same way whichever triangle asks, so
//! the two triangles of an edge split it alike and make its midpoint at the same bits. Vertices at one
//! position (a UV seam, a sphere's pole, a box's edges; "one" to 10⁻⁶ of the mesh's extent) are
//! welded into one *group* first: a group is displaced along one normal by one height (the mean
//! of its vertices') to one position. The two sides of a seam are separate edges with their
//! own texture coordinates, but their midpoints join one group.
//!
//! **Model no more than the view needs.** A mesh the view cannot see at all (its triangles,
//! grown by how far the displacement can move them, outside the frustum) is not tessellated
//! ([`tessellate`] gives `None`); an edge outside the frustum is not halved. A fixed level's
//! triangle count is known at once, an adaptive pass's before it allocates: one that would pass
//! `room` is refused with [`Error::Limit`].

use std::collections::HashMap;

use glam::{Mat4, Vec2, Vec3, Vec4, Vec4Swizzles};
use rayon::prelude::*;

use super::Mesh;
use crate::cancel::Cancel;
use crate::error::{Error, Result};

/// How many times longer an edge of a closed mesh may be, in pixels, when both its ends face
/// away from the eye (hidden, unless the displacement folds them into view).
pub const BACK_COARSER: f32 = 4.0;

/// An end faces away when the cosine between its normal and the direction to the eye is below
/// this (about 14° past the silhouette: displacement tilts normals near it).
const AWAY: f32 = -0.25;

/// Two normals are one when their cosine is at least this (0.8°).
const SAME_NORMAL: f32 = 0.9999;

/// The midpoint of the edge from `a` to `b` (unit normals `na`, `nb`) on the smooth surface
/// the normals describe, not on the flat triangle: the straight midpoint moved towards the mean
/// of its projections onto the two ends' tangent planes (Phong tessellation's construction), by
/// the factor 1 / (c (1 + c)), c = cos(θ/2) for normals θ apart, that puts the midpoint of a
/// circle's chord on the circle (½ for a flat place). Normals more than 90° apart give the
/// straight midpoint. Symmetric in the two ends, to the bit.
fn curved_midpoint(a: Vec3, na: Vec3, b: Vec3, nb: Vec3) -> Vec3 {
    let m = (a + b) * 0.5;
    let c = ((1.0 + na.dot(nb)) * 0.5).max(0.0).sqrt();
    if c.is_nan() || c < std::f32::consts::FRAC_1_SQRT_2 {
        return m;
    }
    let on_a = m - na * (m - a).dot(na);
    let on_b = m - nb * (m - b).dot(nb);
    m + ((on_a + on_b) * 0.5 - m) / (c * (1.0 + c))
}

/// The most passes of adaptive refinement: an edge is halved at most this many times.
pub const MAX_PASSES: u32 = 10;

/// How finely to tessellate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Refine {
    /// Every edge halved this many times: 4ⁿ triangles for each.
    Levels(u32),
    /// Edges halved until their projected length is at most this many pixels where the view
    /// can see them (at most [`MAX_PASSES`] times).
    MaxEdgePx(f32),
}

/// A view as the tessellator needs it, in the mesh's object space.
#[derive(Debug, Clone, Copy)]
pub struct ObjectView {
    /// Object space to clip space (GL conventions: the near plane is z = −w).
    clip: Mat4,
    /// The eye: a point (w = 1), or the direction towards it (w = 0) for a parallel view.
    eye: Vec4,
    /// Half the view's size in pixels.
    half_size: Vec2,
    /// How far the displacement can move a point, in object units: the frustum's margin.
    reach: f32,
    /// The six frustum planes (xyz unit normals pointing in, w the offset).
    planes: [Vec4; 6],
}

impl ObjectView {
    /// The view with `clip` (object to clip space), `eye` (w = 1 a point, w = 0 a direction),
    /// `size` in pixels, and a frustum grown by `reach` object units.
    pub fn new(clip: Mat4, eye: Vec4, size: Vec2, reach: f32) -> Self {
        let r = [clip.row(0), clip.row(1), clip.row(2), clip.row(3)];
        let planes =
            [r[3] + r[0], r[3] - r[0], r[3] + r[1], r[3] - r[1], r[3] + r[2], r[3] - r[2]].map(|p| {
                let n = p.xyz().length();
                if n > 0.0 && n.is_finite() { p / n } else { Vec4::new(0.0, 0.0, 0.0, 1.0) }
            });
        ObjectView { clip, eye, half_size: size * 0.5, reach: reach.abs(), planes }
    }

    /// A view that sees everything and measures nothing: for [`Refine::Levels`] alone.
    pub fn everywhere() -> Self {
        ObjectView {
            clip: Mat4::IDENTITY,
            eye: Vec4::Z,
            half_size: Vec2::ONE,
            reach: f32::INFINITY,
            planes: [Vec4::W; 6],
        }
    }

    /// Whether any of the sphere at `centre` of `radius` (grown by the reach) is in the frustum.
    fn sees(&self, centre: Vec3, radius: f32) -> bool {
        let r = radius + self.reach;
        self.planes.iter().all(|p| p.xyz().dot(centre) + p.w >= -r)
    }

    /// The length in pixels of the part of the segment from clip-space `a` to `b` in front of
    /// the near plane (0 when none of it is, or it cannot be measured).
    fn pixels(&self, a: Vec4, b: Vec4) -> f32 {
        let (da, db) = (a.z + a.w, b.z + b.w);
        if da < 0.0 && db < 0.0 {
            return 0.0;
        }
        let cut =
            |inside: Vec4, d_in: f32, outside: Vec4, d_out: f32| inside.lerp(outside, d_in / (d_in - d_out));
        let (a, b) = if da < 0.0 {
            (cut(b, db, a, da), b)
        } else if db < 0.0 {
            (a, cut(a, da, b, db))
        } else {
            (a, b)
        };
        if a.w <= 1e-12 || b.w <= 1e-12 {
            return 0.0;
        }
        let px = ((a.xy() / a.w - b.xy() / b.w) * self.half_size).length();
        if px.is_finite() { px } else { 0.0 }
    }

    /// The unit direction from `p` towards the eye.
    fn towards_eye(&self, p: Vec3) -> Vec3 {
        (self.eye.xyz() - p * self.eye.w).normalize_or_zero()
    }
}

/// A refined mesh, with what displacing it needs.
#[derive(Debug, Clone)]
pub struct Tessellation {
    /// The refined mesh (undisplaced).
    pub mesh: Mesh,
    /// Each vertex's group: the vertices at one position share one.
    group: Vec<u32>,
    /// Each group's smoothed normal: the direction it is displaced in.
    normal: Vec<Vec3>,
}

/// An edge of the working mesh: its end vertices, and what became of it.
#[derive(Debug, Clone, Copy)]
struct Edge {
    a: u32,
    b: u32,
    /// [`UNDECIDED`], [`KEEP`], [`SPLIT`] (this pass, midpoint not made yet), or the midpoint.
    mid: u32,
    /// The first of its two halves (the second is `kids + 1`): from `a` and to `b`.
    kids: u32,
    /// One side of a seam: its midpoint's group is shared with the other side's.
    seam: bool,
}

const UNDECIDED: u32 = u32::MAX;
const KEEP: u32 = u32::MAX - 1;
const SPLIT: u32 = u32::MAX - 2;

/// A triangle of the working mesh: its vertices, and its edges (edge k joins v[k] and v[k+1]).
#[derive(Debug, Clone, Copy)]
struct Tri {
    v: [u32; 3],
    e: [u32; 3],
}

struct Work {
    mesh: Mesh,
    /// Each vertex in clip space (adaptive refinement only).
    clip: Vec<Vec4>,
    group: Vec<u32>,
    normal: Vec<Vec3>,
    /// Each group's vertices have one normal (within 0.8°): a smooth place, where midpoints
    /// are curved; not at a hard edge (a box's), where they stay on the straight edge.
    smooth: Vec<bool>,
    edges: Vec<Edge>,
    tris: Vec<Tri>,
    /// The other triangle buffer: the last pass's triangles while a pass splits them.
    spare: Vec<Tri>,
    /// The midpoint group of each halved seam edge, by its ends' groups.
    seam_mids: HashMap<(u32, u32), u32>,
    /// Every edge between two positions is used by exactly two triangles.
    closed: bool,
}

/// `mesh` refined as `refine` says for `view`, or `None` when the view cannot see any of it.
/// Refused with [`Error::Limit`] (its pointer empty, for the caller to fill) before a pass that
/// would make more than `room` triangles allocates them.
pub fn tessellate(
    mesh: &Mesh,
    view: &ObjectView,
    refine: Refine,
    room: u64,
    cancel: &Cancel,
) -> Result<Option<Tessellation>> {
    let refused = |actual: u64| Error::Limit {
        pointer: String::new(),
        what: "triangles after tessellation for displacement",
        actual,
        limit: room,
    };
    // A fixed level's count is known from the start: refused before anything is made.
    if let Refine::Levels(n) = refine {
        let made = (mesh.triangle_count() as u64).saturating_mul(4u64.saturating_pow(n));
        if made > room {
            return Err(refused(made));
        }
    }
    let mut w = Work::new(mesh, view, refine);
    if !w.seen(view) {
        return Ok(None);
    }
    let passes = match refine {
        Refine::Levels(n) => n,
        Refine::MaxEdgePx(_) => MAX_PASSES,
    };
    for _ in 0..passes {
        cancel.check()?;
        let (mut count, mut halved) = (0u64, 0usize);
        for t in 0..w.tris.len() {
            for k in 0..3 {
                let e = w.tris[t].e[k] as usize;
                if w.edges[e].mid == UNDECIDED {
                    let split = w.halve(e, view, refine);
                    w.edges[e].mid = if split { SPLIT } else { KEEP };
                    halved += usize::from(split);
                }
                count += u64::from(w.edges[e].mid != KEEP);
            }
            count += 1;
        }
        if count == w.tris.len() as u64 {
            break;
        }
        if count > room {
            return Err(refused(count));
        }
        w.reserve(count as usize, halved);
        w.split(view, refine);
    }
    Ok(Some(w.finish()))
}

/// `mesh` with each triangle split into four, `levels` times (4^levels as many triangles),
/// an edge's midpoint shared by the triangles on both sides.
pub fn subdivide(mesh: &Mesh, levels: u32) -> Mesh {
    let t = tessellate(mesh, &ObjectView::everywhere(), Refine::Levels(levels), u64::MAX, &Cancel::new());
    t.ok().flatten().map_or_else(|| mesh.clone(), |t| t.mesh)
}

impl Work {
    fn new(mesh: &Mesh, view: &ObjectView, refine: Refine) -> Self {
        let (group, groups) = weld(mesh);
        let mut mesh = mesh.clone();
        // One position per group, the same bits for every vertex of it.
        let mut first: Vec<Option<Vec3>> = vec![None; groups];
        let mut normal = vec![Vec3::ZERO; groups];
        for (k, &g) in group.iter().enumerate() {
            mesh.positions[k] = *first[g].get_or_insert(mesh.positions[k]);
            normal[g] += mesh.normals.get(k).copied().unwrap_or(Vec3::ZERO);
        }
        let normal: Vec<Vec3> = normal.into_iter().map(Vec3::normalize_or_zero).collect();
        let mut smooth = vec![!mesh.normals.is_empty(); groups];
        for (k, &g) in group.iter().enumerate() {
            if let Some(n) = mesh.normals.get(k) {
                smooth[g] &= n.dot(normal[g]) >= SAME_NORMAL;
            }
        }
        let group: Vec<u32> = group.into_iter().map(|g| g as u32).collect();
        // The edges: one per pair of vertices; the sides of a seam are other pairs at the same
        // two groups.
        let mut by_vertices: HashMap<(u32, u32), u32> = HashMap::new();
        let mut edges: Vec<Edge> = Vec::new();
        let mut tris = Vec::with_capacity(mesh.triangle_count());
        for t in mesh.indices.chunks_exact(3) {
            let v = [t[0], t[1], t[2]];
            let e = [0, 1, 2].map(|k| {
                let (a, b) = (v[k], v[(k + 1) % 3]);
                *by_vertices.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    edges.push(Edge { a, b, mid: UNDECIDED, kids: 0, seam: false });
                    (edges.len() - 1) as u32
                })
            });
            tris.push(Tri { v, e });
        }
        let mut by_groups: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
        for (i, e) in edges.iter().enumerate() {
            let (ga, gb) = (group[e.a as usize], group[e.b as usize]);
            by_groups.entry((ga.min(gb), ga.max(gb))).or_insert((i as u32, 0)).1 += 1;
        }
        for e in edges.iter_mut() {
            let (ga, gb) = (group[e.a as usize], group[e.b as usize]);
            e.seam = by_groups[&(ga.min(gb), ga.max(gb))].1 > 1;
        }
        // Closed: every edge between two positions used twice, counting the sides of a seam.
        let mut uses: HashMap<(u32, u32), u32> = HashMap::new();
        for t in &tris {
            for k in 0..3 {
                let (ga, gb) = (group[t.v[k] as usize], group[t.v[(k + 1) % 3] as usize]);
                if ga != gb {
                    *uses.entry((ga.min(gb), ga.max(gb))).or_insert(0) += 1;
                }
            }
        }
        let closed = !uses.is_empty() && uses.values().all(|&n| n == 2);
        let clip = match refine {
            Refine::MaxEdgePx(_) => mesh.positions.iter().map(|p| view.clip * p.extend(1.0)).collect(),
            Refine::Levels(_) => Vec::new(),
        };
        Work {
            mesh,
            clip,
            group,
            normal,
            smooth,
            edges,
            tris,
            spare: Vec::new(),
            seam_mids: HashMap::new(),
            closed,
        }
    }

    /// Whether the view can see any triangle (each grown by the reach).
    fn seen(&self, view: &ObjectView) -> bool {
        self.tris.iter().any(|t| {
            let p = t.v.map(|v| self.mesh.positions[v as usize]);
            let centre = (p[0] + p[1] + p[2]) / 3.0;
            let radius = p.iter().map(|q| q.distance(centre)).fold(0.0, f32::max);
            view.sees(centre, radius)
        })
    }

    /// Whether edge `e` is halved: from its end positions alone, taken in one order whichever
    /// side asks.
    fn halve(&self, e: usize, view: &ObjectView, refine: Refine) -> bool {
        let max_px = match refine {
            Refine::Levels(_) => return true,
            Refine::MaxEdgePx(px) => px,
        };
        let Edge { a, b, .. } = self.edges[e];
        let (a, b) = (a as usize, b as usize);
        let key = |v: usize| self.mesh.positions[v].to_array().map(f32::to_bits);
        let (a, b) = if key(a) <= key(b) { (a, b) } else { (b, a) };
        let (pa, pb) = (self.mesh.positions[a], self.mesh.positions[b]);
        let length = pa.distance(pb);
        // Every point of a triangle is within its longest edge's length of that edge's
        // midpoint: so a seen triangle's longest edge is seen.
        if length.is_nan() || length <= 0.0 || !view.sees((pa + pb) * 0.5, 1.5 * length) {
            return false;
        }
        let away = |v: usize| {
            self.normal[self.group[v] as usize].dot(view.towards_eye(self.mesh.positions[v])) < AWAY
        };
        let limit = if self.closed && away(a) && away(b) { max_px * BACK_COARSER } else { max_px };
        view.pixels(self.clip[a], self.clip[b]) > limit
    }

    /// The midpoint of edge `e` (made once, with its halves).
    fn midpoint(&mut self, e: usize, view: &ObjectView, refine: Refine) -> u32 {
        let edge = self.edges[e];
        if edge.mid < SPLIT {
            return edge.mid;
        }
        let (i, j) = (edge.a as usize, edge.b as usize);
        let (ga, gb) = (self.group[i], self.group[j]);
        let (na, nb) = (self.normal[ga as usize], self.normal[gb as usize]);
        let m = &mut self.mesh;
        let (pa, pb) = (m.positions[i], m.positions[j]);
        m.positions.push(if self.smooth[ga as usize] && self.smooth[gb as usize] {
            curved_midpoint(pa, na, pb, nb)
        } else {
            (pa + pb) * 0.5
        });
        if let (Some(p), Some(q)) = (m.normals.get(i), m.normals.get(j)) {
            m.normals.push((*p + *q).normalize_or(*p));
        }
        for uvs in [&mut m.uvs, &mut m.uvs1] {
            if let (Some(p), Some(q)) = (uvs.get(i), uvs.get(j)) {
                uvs.push((*p + *q) * 0.5);
            }
        }
        if let (Some(p), Some(q)) = (m.colors.get(i), m.colors.get(j)) {
            m.colors.push((*p + *q) * 0.5);
        }
        if let (Some(p), Some(q)) = (m.tangents.get(i), m.tangents.get(j)) {
            let t = (p.truncate() + q.truncate()).normalize_or(p.truncate());
            m.tangents.push(t.extend(p.w));
        }
        let mid = (m.positions.len() - 1) as u32;
        if matches!(refine, Refine::MaxEdgePx(_)) {
            self.clip.push(view.clip * m.positions[mid as usize].extend(1.0));
        }
        let fresh = self.normal.len() as u32;
        let g =
            if edge.seam { *self.seam_mids.entry((ga.min(gb), ga.max(gb))).or_insert(fresh) } else { fresh };
        if g == fresh {
            self.normal.push((na + nb).normalize_or(na));
            self.smooth.push(self.smooth[ga as usize] && self.smooth[gb as usize]);
        }
        self.group.push(g);
        let kids = self.edges.len() as u32;
        self.edges.push(Edge { a: edge.a, b: mid, mid: UNDECIDED, kids: 0, seam: edge.seam });
        self.edges.push(Edge { a: mid, b: edge.b, mid: UNDECIDED, kids: 0, seam: edge.seam });
        self.edges[e].mid = mid;
        self.edges[e].kids = kids;
        mid
    }

    /// The half of split edge `e` that has vertex `end`.
    fn half(&self, e: u32, end: u32) -> u32 {
        let edge = self.edges[e as usize];
        if edge.a == end { edge.kids } else { edge.kids + 1 }
    }

    /// A new edge inside a triangle.
    fn inner(&mut self, a: u32, b: u32) -> u32 {
        self.edges.push(Edge { a, b, mid: UNDECIDED, kids: 0, seam: false });
        (self.edges.len() - 1) as u32
    }

    /// Room for a pass that makes `count` triangles and halves `halved` edges, allocated once
    /// (the triangle lists swap between two buffers).
    fn reserve(&mut self, count: usize, halved: usize) {
        let m = &mut self.mesh;
        m.positions.reserve(halved);
        let some = |n: usize| if n > 0 { halved } else { 0 };
        m.normals.reserve(some(m.normals.len()));
        m.uvs.reserve(some(m.uvs.len()));
        m.uvs1.reserve(some(m.uvs1.len()));
        m.colors.reserve(some(m.colors.len()));
        m.tangents.reserve(some(m.tangents.len()));
        self.clip.reserve(some(self.clip.len()));
        self.group.reserve(halved);
        self.normal.reserve(halved);
        self.smooth.reserve(halved);
        // Two halves for each halved edge, and one edge inside for each new triangle.
        self.edges.reserve(2 * halved + (count - self.tris.len()));
        self.spare.clear();
        self.spare.reserve(count);
        std::mem::swap(&mut self.tris, &mut self.spare);
    }

    /// Every triangle (now in `spare`) split by its edges decided [`SPLIT`] into `tris`.
    fn split(&mut self, view: &ObjectView, refine: Refine) {
        for i in 0..self.spare.len() {
            let Tri { v, e } = self.spare[i];
            let split = e.map(|e| self.edges[e as usize].mid != KEEP);
            let out = |t: &mut Self, v: [u32; 3], e: [u32; 3]| t.tris.push(Tri { v, e });
            match split.iter().filter(|&&s| s).count() {
                0 => out(self, v, e),
                1 => {
                    // Rotated so that the edge a→b is the one halved, at m.
                    let k = split.iter().position(|&s| s).unwrap_or(0);
                    let [a, b, c] = [0, 1, 2].map(|i| v[(k + i) % 3]);
                    let [ab, bc, ca] = [0, 1, 2].map(|i| e[(k + i) % 3]);
                    let m = self.midpoint(ab as usize, view, refine);
                    let mc = self.inner(m, c);
                    let (am, mb) = (self.half(ab, a), self.half(ab, b));
                    out(self, [a, m, c], [am, mc, ca]);
                    out(self, [m, b, c], [mb, bc, mc]);
                }
                2 => {
                    // Rotated so that c→a is the edge kept: a→b and b→c are halved, at m and n.
                    let k = split.iter().position(|&s| !s).unwrap_or(0);
                    let [c, a, b] = [0, 1, 2].map(|i| v[(k + i) % 3]);
                    let [ca, ab, bc] = [0, 1, 2].map(|i| e[(k + i) % 3]);
                    let m = self.midpoint(ab as usize, view, refine);
                    let n = self.midpoint(bc as usize, view, refine);
                    let mn = self.inner(m, n);
                    let (am, mb, bn, nc) =
                        (self.half(ab, a), self.half(ab, b), self.half(bc, b), self.half(bc, c));
                    out(self, [m, b, n], [mb, bn, mn]);
                    // The quadrangle a m n c, cut along its shorter diagonal.
                    let p = |x: u32| self.mesh.positions[x as usize];
                    if p(a).distance_squared(p(n)) <= p(m).distance_squared(p(c)) {
                        let an = self.inner(a, n);
                        out(self, [a, m, n], [am, mn, an]);
                        out(self, [a, n, c], [an, nc, ca]);
                    } else {
                        let mc = self.inner(m, c);
                        out(self, [a, m, c], [am, mc, ca]);
                        out(self, [m, n, c], [mn, nc, mc]);
                    }
                }
                _ => {
                    let [a, b, c] = v;
                    let [ab, bc, ca] = e;
                    let m = [ab, bc, ca].map(|x| self.midpoint(x as usize, view, refine));
                    let (mn, no, om) =
                        (self.inner(m[0], m[1]), self.inner(m[1], m[2]), self.inner(m[2], m[0]));
                    let (am, mb) = (self.half(ab, a), self.half(ab, b));
                    let (bn, nc) = (self.half(bc, b), self.half(bc, c));
                    let (co, oa) = (self.half(ca, c), self.half(ca, a));
                    out(self, [a, m[0], m[2]], [am, om, oa]);
                    out(self, [m[0], b, m[1]], [mb, bn, mn]);
                    out(self, [m[2], m[1], c], [no, nc, co]);
                    out(self, [m[0], m[1], m[2]], [mn, no, om]);
                }
            }
        }
    }

    fn finish(self) -> Tessellation {
        let mut mesh = self.mesh;
        mesh.indices = self.tris.iter().flat_map(|t| t.v).collect();
        Tessellation { mesh, group: self.group, normal: self.normal }
    }
}

impl Tessellation {
    /// The mesh displaced: each vertex moved along its group's smoothed normal by `scale` ×
    /// its group's mean height (a non-finite height counts as 0), then given the displaced
    /// surface's normal (area-weighted over the group's triangles). `height(uv, footprint)`
    /// reads the map at texture coordinates `uv` over `footprint` (the mean length, in texture
    /// coordinates, of the vertex's edges). Tangents are dropped (made again where a normal
    /// map needs them); texture coordinates and colours are kept.
    pub fn displace(self, height: impl Fn(Vec2, f32) -> f32 + Sync, scale: f32) -> Mesh {
        let Tessellation { mut mesh, group, normal } = self;
        let groups = normal.len();
        let mut footprint = vec![(0.0f32, 0u32); mesh.positions.len()];
        if !mesh.uvs.is_empty() {
            for t in mesh.indices.chunks_exact(3) {
                for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                    let d = mesh.uvs[a as usize].distance(mesh.uvs[b as usize]);
                    for v in [a, b] {
                        let f = &mut footprint[v as usize];
                        *f = (f.0 + d, f.1 + 1);
                    }
                }
            }
        }
        let uvs = &mesh.uvs;
        let heights: Vec<f32> = (0..mesh.positions.len())
            .into_par_iter()
            .map(|k| match uvs.get(k) {
                Some(&uv) => {
                    let (sum, n) = footprint[k];
                    height(uv, if n > 0 { sum / n as f32 } else { 0.0 })
                }
                None => 0.0,
            })
            .collect();
        drop(footprint);
        let mut sum = vec![(0.0f64, 0u32); groups];
        for (k, &g) in group.iter().enumerate() {
            let h = heights[k];
            let s = &mut sum[g as usize];
            *s = (s.0 + if h.is_finite() { f64::from(h) } else { 0.0 }, s.1 + 1);
        }
        mesh.tangents = Vec::new();
        // One displaced position per group, from its one undisplaced position.
        let mut moved: Vec<Option<Vec3>> = vec![None; groups];
        for (k, &g) in group.iter().enumerate() {
            let p = mesh.positions[k];
            mesh.positions[k] = *moved[g as usize].get_or_insert_with(|| {
                let (s, n) = sum[g as usize];
                let h = (s / f64::from(n.max(1))) as f32;
                let to = p + normal[g as usize] * (scale * h);
                if to.is_finite() { to } else { p }
            });
        }
        // The displaced surface's normals, one per group.
        let mut face = vec![Vec3::ZERO; groups];
        for t in mesh.indices.chunks_exact(3) {
            let [a, b, c] = [0, 1, 2].map(|i| t[i] as usize);
            let n = (mesh.positions[b] - mesh.positions[a]).cross(mesh.positions[c] - mesh.positions[a]);
            for v in [a, b, c] {
                face[group[v] as usize] += n;
            }
        }
        for (k, &g) in group.iter().enumerate() {
            let before = mesh.normals.get(k).copied().unwrap_or(Vec3::Y);
            let n = face[g as usize].try_normalize().unwrap_or(before);
            match mesh.normals.get_mut(k) {
                Some(slot) => *slot = n,
                None => mesh.normals.push(n),
            }
        }
        mesh
    }
}

/// The vertices of `mesh` grouped by position: for each vertex, its group, and how many groups.
/// Two vertices are one position when every coordinate differs by at most 10⁻⁶ of the mesh's
/// extent (a primitive's seam and pole vertices differ in the last bits, `sin π` not being 0).
fn weld(mesh: &Mesh) -> (Vec<usize>, usize) {
    let extent = mesh.positions.iter().fold(0.0f32, |m, p| m.max(p.abs().max_element()));
    let eps = (extent * 1e-6).max(f32::MIN_POSITIVE);
    let cell = |p: Vec3| (p / eps).floor().to_array().map(|c| c as i64);
    let mut cells: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut first: Vec<Vec3> = Vec::new();
    let mut group = Vec::with_capacity(mesh.positions.len());
    for &p in &mesh.positions {
        let c = cell(p);
        let mut found = None;
        'search: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    for &g in cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]).into_iter().flatten() {
                        if (first[g] - p).abs().max_element() <= eps {
                            found = Some(g);
                            break 'search;
                        }
                    }
                }
            }
        }
        let g = found.unwrap_or_else(|| {
            first.push(p);
            cells.entry(c).or_default().push(first.len() - 1);
            first.len() - 1
        });
        group.push(g);
    }
    (group, first.len())
}

/// Every undirected edge of `mesh` by its end positions (bit for bit), with how many triangles
/// use it: in a closed, crack-free mesh every count is 2.
pub fn edge_uses(mesh: &Mesh) -> HashMap<([u32; 3], [u32; 3]), u32> {
    let key = |v: u32| mesh.positions[v as usize].to_array().map(f32::to_bits);
    let mut edges = HashMap::new();
    for t in mesh.indices.chunks_exact(3) {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let (ka, kb) = (key(a), key(b));
            *edges.entry(if ka < kb { (ka, kb) } else { (kb, ka) }).or_insert(0) += 1;
        }
    }
    edges
}

#[cfg(test)]
mod tests;
