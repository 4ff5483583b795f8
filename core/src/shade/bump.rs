//! The bump stage of the lit programs: a perturbed shading normal from a bump map.
//!
//! **Takes** a sample of a triangle (its weights and their screen derivatives, so the map is
//! read at the sample's footprint), the interpolated object-space normal and the material's
//! [`BumpMap`]; **gives** the perturbed object-space normal (not normalised), or the normal as
//! it came wherever the perturbation is undefined (degenerate texture coordinates, a zero-area
//! triangle, a zero-length tangent, a non-finite texel): never a NaN.
//!
//! * [`BumpKind::Height`] — Blinn's bump mapping. The surface moved by `b = scale · h(u, v)`
//!   along its unit normal `n̂` has the normal `N' = P_u × P_v + b_u (n̂ × P_v) − b_v (n̂ × P_u)`
//!   (dropping the products of `b` and its derivatives with the normal's own change), where
//!   `P_u`, `P_v` are the triangle's surface derivatives (from its positions and texture
//!   coordinates, constant over the triangle) and `b_u`, `b_v` the height's. The first term is
//!   replaced by `|P_u × P_v| n̂` (the smooth shading normal, signed as the coordinates run), so
//!   a flat height map gives back `n̂`. Prepare turns the height map into its slopes
//!   ([`crate::texture::mip::slopes`]: central differences of level 0), which are read with the
//!   map's filter at the sample's own footprint and level of detail, one lookup per sample; a
//!   mip level's slopes are the mean slopes under it, so a minified bump map flattens as its
//!   box-filtered heights do, rather than aliasing.
//! * [`BumpKind::Vectors`] — `n̂ + scale · v`, `v = 2·rgb − 1` in object space.
//! * [`BumpKind::Normal`] — a tangent-space normal map (glTF's convention: +Y is the
//!   bitangent, `B = w · (n̂ × T)` with the tangent's handedness `w`):
//!   `T·(scale·x) + B·(scale·y) + n̂·z`, `(x, y, z) = 2·rgb − 1`, the tangent the mesh's (or
//!   `P_u` where it has none) made orthogonal to `n̂`.

use glam::{Vec2, Vec3, Vec3A};

use super::interp::Gradient;
use super::{Maps, Surface, TextureBinding, lerp3};

/// Which kind of bump map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BumpKind {
    /// A scalar height map (its first channel).
    Height,
    /// A map of object-space vectors added to the normal.
    Vectors,
    /// A tangent-space normal map.
    Normal,
}

/// A material's bump map (for [`BumpKind::Height`], the map of its slopes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BumpMap {
    /// What its texels mean.
    pub kind: BumpKind,
    /// The map and how it is read.
    pub map: TextureBinding,
    /// Strength: heights are multiplied by it, vectors too, a normal map's x and y too. A
    /// scale of 0 is no bump map (prepare does not bind one).
    pub scale: f32,
}

/// What the bump stage needs of a triangle, found once per run of its samples.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TriFrame {
    /// The bump map's texture coordinates at the three vertices.
    uvs: [Vec2; 3],
    /// The surface derivatives `(P_u, P_v)`, if the coordinates are not degenerate.
    derivatives: Option<(Vec3, Vec3)>,
    /// `P_u × P_v` and its length (where there are derivatives): the height kind's per-sample
    /// work is then one cross product.
    cross: (Vec3, f32),
}

impl TriFrame {
    /// The frame of triangle `idx` of `s` for bump map `b`, or `None` if the mesh has no such
    /// coordinate set.
    pub(crate) fn new(s: &Surface<'_>, b: &BumpMap, idx: [usize; 3]) -> Option<TriFrame> {
        let uvs = triangle_uvs(s, &b.map, idx)?;
        let p = s.mesh.positions.as_slice();
        let derivatives = surface_derivatives([p[idx[0]], p[idx[1]], p[idx[2]]], uvs);
        let cross = derivatives.map_or((Vec3::ZERO, 0.0), |(pu, pv)| {
            let c = pu.cross(pv);
            (c, c.length())
        });
        Some(TriFrame { uvs, derivatives, cross })
    }
}

/// A triangle's height-map stage: its surface derivatives and their cross product, in SIMD
/// registers (the per-sample arithmetic is a dozen vector instructions).
#[derive(Debug, Clone, Copy)]
pub(crate) struct HeightFrame {
    /// `P_u` and `P_v`, negated where the triangle's normals all face away from `P_u × P_v`.
    pu: Vec3A,
    pv: Vec3A,
    cross: Vec3A,
    length: f32,
    /// Whether the normals face both ways, so the side is found at each sample.
    mixed: bool,
}

impl HeightFrame {
    /// Blinn's normal for the interpolated normal `n` (of any length) and the height's slopes
    /// `bu`, `bv` (scaled), or `None` where it is not finite and non-zero: [`blinn_with`]'s
    /// arithmetic, the same operations in the same order (negating is exact, so negating `P_u`
    /// and `P_v` once gives the bits of negating the cross product at every sample).
    #[inline(always)]
    pub(crate) fn bump(&self, n: Vec3, bu: f32, bv: f32) -> Option<Vec3> {
        let n = Vec3A::from(n);
        let d = bu * self.pv - bv * self.pu;
        let d = if self.mixed && self.cross.dot(n) < 0.0 { -d } else { d };
        let out = self.length * n + n.cross(d);
        let l = out.length_squared();
        (l > 0.0 && l.is_finite()).then_some(out.into())
    }
}

impl TriFrame {
    /// The height-map stage of this triangle with vertex normals `normals`, if its coordinates
    /// are not degenerate.
    pub(crate) fn height(&self, normals: [Vec3; 3]) -> Option<HeightFrame> {
        let (pu, pv) = self.derivatives?;
        let cross = self.cross.0;
        // The side of `P_u × P_v` an interpolated normal is on is the side of all three when
        // each is clearly on it (a positive combination of them: the weights inside the
        // triangle), by a margin rounding cannot cross; else it is found per sample.
        let cos = normals.map(|n| cross.dot(n) / (self.cross.1 * n.length()));
        let side = if cos.iter().all(|&c| c > 1e-3) {
            Some(1.0)
        } else if cos.iter().all(|&c| c < -1e-3) {
            Some(-1.0)
        } else {
            None
        };
        let sign = side.unwrap_or(1.0);
        Some(HeightFrame {
            pu: (sign * pu).into(),
            pv: (sign * pv).into(),
            cross: cross.into(),
            length: self.cross.1,
            mixed: side.is_none(),
        })
    }
}

/// The bump map's texel at a sample: to look up, or looked up already (in a batch).
#[derive(Debug, Clone, Copy)]
pub(crate) enum BumpTexel {
    /// Look it up at this footprint: the weights and their derivatives per NDC unit, and the
    /// sample spacing in NDC.
    At(Gradient, [f64; 2]),
    /// This texel.
    Given([f32; 4]),
}

/// Where a bumped sample is: its triangle and its texel.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BumpAt {
    /// The triangle's vertex indices.
    pub idx: [usize; 3],
    /// The triangle's coordinates and derivatives.
    pub frame: TriFrame,
    /// The bump map's texel.
    pub texel: BumpTexel,
}

/// Texture coordinates of the bump map's set at the three vertices (transformed as the
/// binding says), or `None` if the mesh has no such set.
fn triangle_uvs(s: &Surface<'_>, t: &TextureBinding, idx: [usize; 3]) -> Option<[Vec2; 3]> {
    let uvs = s.mesh.uv_set(t.uv_set);
    let uv = |i: usize| {
        let uv = *uvs.get(i)?;
        Some(t.uv_transform.map_or(uv, |a| a.transform_point2(uv)))
    };
    Some([uv(idx[0])?, uv(idx[1])?, uv(idx[2])?])
}

/// The surface derivatives `(P_u, P_v)` of a triangle in object space, or `None` when its
/// texture coordinates are degenerate (collinear) or it has no area.
pub(crate) fn surface_derivatives(p: [Vec3; 3], uv: [Vec2; 3]) -> Option<(Vec3, Vec3)> {
    let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
    let (d1, d2) = (uv[1] - uv[0], uv[2] - uv[0]);
    let det = d1.x * d2.y - d2.x * d1.y;
    let (pu, pv) = ((e1 * d2.y - e2 * d1.y) / det, (e2 * d1.x - e1 * d2.x) / det);
    (det != 0.0 && pu.is_finite() && pv.is_finite() && pu.cross(pv).length_squared() > 0.0)
        .then_some((pu, pv))
}

/// Blinn's perturbed normal for unit normal `n`, surface derivatives `pu`, `pv` and height
/// derivatives `bu`, `bv` (see the module's docs), or `None` if it is not finite and non-zero.
#[cfg(test)]
pub(crate) fn blinn(n: Vec3, pu: Vec3, pv: Vec3, bu: f32, bv: f32) -> Option<Vec3> {
    let cross = pu.cross(pv);
    blinn_with(n, pu, pv, (cross, cross.length()), bu, bv)
}

/// [`blinn`] with `P_u × P_v` and its length given. `n × (b_u P_v − b_v P_u)` is
/// `b_u (n × P_v) − b_v (n × P_u)` in one cross product; and since every term is linear in
/// `n`, a normal of any length gives that length times the unit normal's answer, the same
/// direction: the interpolated normal need not be normalised first.
#[inline(always)]
fn blinn_with(n: Vec3, pu: Vec3, pv: Vec3, (cross, length): (Vec3, f32), bu: f32, bv: f32) -> Option<Vec3> {
    let sign = if cross.dot(n) < 0.0 { -1.0 } else { 1.0 };
    let out = length * n + sign * n.cross(bu * pv - bv * pu);
    // A NaN component makes the squared length NaN, an infinite one infinite: one test.
    let l = out.length_squared();
    (l > 0.0 && l.is_finite()).then_some(out)
}

impl Surface<'_> {
    /// The bumped object-space normal at `at` for the interpolated object-space normal `n`
    /// and the sample's weights `wv` (see the module's docs), reading `maps`.
    #[inline(never)]
    pub(crate) fn bumped(&self, maps: &Maps<'_>, b: &BumpMap, at: &BumpAt, n: Vec3, wv: [f32; 3]) -> Vec3 {
        self.try_bump(maps, b, at, n, wv).unwrap_or(n)
    }

    fn try_bump(&self, maps: &Maps<'_>, b: &BumpMap, at: &BumpAt, n: Vec3, wv: [f32; 3]) -> Option<Vec3> {
        let t = match at.texel {
            BumpTexel::Given(t) => t,
            BumpTexel::At(g, step) => {
                let tri = at.frame.uvs;
                let uv = lerp3(&tri, [0, 1, 2], g.w);
                let dx = lerp3(&tri, [0, 1, 2], g.dx) * step[0] as f32;
                let dy = lerp3(&tri, [0, 1, 2], g.dy) * step[1] as f32;
                maps.get(b.map.map)?.sample(&b.map.sampler, uv, dx, dy)
            }
        };
        let out = match b.kind {
            BumpKind::Height => {
                // The map holds the height's slopes ([`crate::texture::mip::slopes`]).
                let (pu, pv) = at.frame.derivatives?;
                blinn_with(n, pu, pv, at.frame.cross, b.scale * t[0], b.scale * t[1])?
            }
            BumpKind::Vectors => {
                n.try_normalize()? + b.scale * Vec3::new(2.0 * t[0] - 1.0, 2.0 * t[1] - 1.0, 2.0 * t[2] - 1.0)
            }
            BumpKind::Normal => {
                let nn = n.try_normalize()?;
                let (x, y, z) = (2.0 * t[0] - 1.0, 2.0 * t[1] - 1.0, 2.0 * t[2] - 1.0);
                let (tangent, w) = match self.mesh.tangents.is_empty() {
                    false => {
                        let tg = &self.mesh.tangents;
                        let t4 = lerp3(tg, at.idx, wv);
                        (t4.truncate(), if tg[at.idx[0]].w < 0.0 { -1.0 } else { 1.0 })
                    }
                    true => (at.frame.derivatives?.0, 1.0),
                };
                let tangent = (tangent - nn * nn.dot(tangent)).try_normalize()?;
                let bitangent = w * nn.cross(tangent);
                tangent * (b.scale * x) + bitangent * (b.scale * y) + nn * z
            }
        };
        (out.is_finite() && out.length_squared() > 0.0).then_some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ramp_tilts_the_normal_as_the_displaced_plane_is_tilted() {
        // The plane y = 0 with u = x / 2, v = z / 2: P_u = (2, 0, 0), P_v = (0, 0, 2). Moved by
        // b = k·u, its height rises k per unit of u, so k / 2 per unit of x: normal (−k/2, 1, 0).
        let p = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 2.0)];
        let uv = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
        let (pu, pv) = surface_derivatives(p, uv).unwrap();
        assert_eq!((pu, pv), (Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 2.0)));
        for k in [0.0f32, 0.3, -1.0, 5.0] {
            let n = blinn(Vec3::Y, pu, pv, k, 0.0).unwrap().normalize();
            let want = Vec3::new(-k / 2.0, 1.0, 0.0).normalize();
            assert!((n - want).length() < 1e-6, "k {k}: {n} against {want}");
            // Along v likewise, with the coordinates mirrored (v running the other way).
            let mirrored = [uv[0], uv[1], Vec2::new(0.0, -1.0)];
            let (pu, pv) = surface_derivatives(p, mirrored).unwrap();
            let n = blinn(Vec3::Y, pu, pv, 0.0, k).unwrap().normalize();
            let want = Vec3::new(0.0, 1.0, k / 2.0).normalize();
            assert!((n - want).length() < 1e-6, "mirrored k {k}: {n} against {want}");
        }
    }

    #[test]
    fn degenerate_coordinates_and_triangles_have_no_derivatives() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Z];
        let line = [Vec2::ZERO, Vec2::new(0.5, 0.5), Vec2::ONE];
        assert_eq!(surface_derivatives(p, line), None);
        let same = [Vec2::ONE; 3];
        assert_eq!(surface_derivatives(p, same), None);
        let flat = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        assert_eq!(surface_derivatives(flat, [Vec2::ZERO, Vec2::X, Vec2::Y]), None);
        let nan = [Vec2::ZERO, Vec2::new(f32::NAN, 0.0), Vec2::Y];
        assert_eq!(surface_derivatives(p, nan), None);
        assert_eq!(blinn(Vec3::Y, Vec3::X, Vec3::Z, f32::INFINITY, 0.0), None);
    }
}
