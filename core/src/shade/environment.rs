//! Environment maps: the radiance arriving from a direction, from a cube, lat-long or sphere
//! map, which is the background where no geometry covers a pixel.
//!
//! **Takes** a world-space direction; **gives** linear RGB (the map's texels times the
//! environment's `intensity`; alpha is not read). Lookups are bilinear on level 0. The three
//! forms and their orientation, in world space (x right, y up, z towards a default camera):
//!
//! * **Cube**: six square faces in GL's order +x, −x, +y, −y, +z, −z, addressed as GL does
//!   ([`cube_face`]: the major axis picks the face; image row 0 is `t = 0`). A bilinear lookup
//!   whose texels fall past a face's edge reads them from the face across it: no seam.
//!   A **cross** is the six faces in one image: horizontal (4 × 3 faces) with +y above the
//!   second column, −x, +z, +x, −z across the middle row and −y below the second column, each
//!   face as GL addresses it (so the cross folds into the cube); vertical (3 × 4) the same with
//!   −z under −y, turned half a turn.
//! * **Lat-long** (equirectangular, 2:1): the image's centre looks along −z, its right half is
//!   +x, its top row +y and its bottom row −y; u wraps around, v is clamped at the poles.
//! * **Sphere** (a mirror ball seen from +z): the centre is +z, the rim −z, right +x, up +y.

use std::f32::consts::PI;

use glam::Vec3;

use crate::texture::Level;

/// An environment map's texels.
#[derive(Debug, Clone)]
pub enum EnvMap {
    /// Six square faces of one size, GL's order.
    Cube(Box<[Level; 6]>),
    /// An equirectangular map.
    LatLong(Level),
    /// A sphere map.
    Sphere(Level),
}

/// The scene's environment: a map and the factor its values are scaled by.
#[derive(Debug, Clone)]
pub struct Environment {
    /// The texels.
    pub map: EnvMap,
    /// Multiplies every texel.
    pub intensity: f32,
}

impl Environment {
    /// The radiance arriving from direction `d` (any length but zero; a zero or non-finite
    /// direction gives black).
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let Some(d) = d.try_normalize() else { return Vec3::ZERO };
        let rgb = match &self.map {
            EnvMap::Cube(faces) => cube_bilinear(faces, d),
            EnvMap::LatLong(l) => {
                let u = 0.5 + d.x.atan2(-d.z) / (2.0 * PI);
                let v = d.y.clamp(-1.0, 1.0).acos() / PI;
                bilinear(l, u * l.width as f32 - 0.5, v * l.height as f32 - 0.5, true)
            }
            EnvMap::Sphere(l) => {
                let m = (2.0 * (d.x * d.x + d.y * d.y + (d.z + 1.0) * (d.z + 1.0)).sqrt()).max(1e-6);
                let (s, t) = (d.x / m + 0.5, 0.5 - d.y / m);
                bilinear(l, s * l.width as f32 - 0.5, t * l.height as f32 - 0.5, false)
            }
        };
        rgb * self.intensity
    }
}

/// GL's cube face (+x, −x, +y, −y, +z, −z) of direction `d` and its `(s, t)` in [0, 1]: the
/// major axis `ma` picks the face, and `s = (sc/|ma| + 1)/2`, `t = (tc/|ma| + 1)/2` with GL's
/// `(sc, tc)` for it: +x (−z, −y), −x (+z, −y), +y (+x, +z), −y (+x, −z), +z (+x, −y),
/// −z (−x, −y). Ties go to x, then y (as [`super::shadow::cube_face`]).
pub fn cube_face(d: Vec3) -> (usize, f32, f32) {
    let a = d.abs();
    let (face, ma, sc, tc) = if a.x >= a.y && a.x >= a.z {
        if d.x >= 0.0 { (0, a.x, -d.z, -d.y) } else { (1, a.x, d.z, -d.y) }
    } else if a.y >= a.z {
        if d.y >= 0.0 { (2, a.y, d.x, d.z) } else { (3, a.y, d.x, -d.z) }
    } else if d.z >= 0.0 {
        (4, a.z, d.x, -d.y)
    } else {
        (5, a.z, -d.x, -d.y)
    };
    (face, (sc / ma + 1.0) / 2.0, (tc / ma + 1.0) / 2.0)
}

/// The direction of point `(sc, tc)` (each in [−1, 1] on the face, beyond it past its edges)
/// of cube face `face`: [`cube_face`]'s inverse, with `|ma| = 1`.
fn cube_direction(face: usize, sc: f32, tc: f32) -> Vec3 {
    match face {
        0 => Vec3::new(1.0, -tc, -sc),
        1 => Vec3::new(-1.0, -tc, sc),
        2 => Vec3::new(sc, 1.0, tc),
        3 => Vec3::new(sc, -1.0, -tc),
        4 => Vec3::new(sc, -tc, 1.0),
        _ => Vec3::new(-sc, -tc, -1.0),
    }
}

/// Bilinear on the cube at `d`: the four texels around the point on its face, those past the
/// face's edges read from the faces they fall on.
fn cube_bilinear(faces: &[Level; 6], d: Vec3) -> Vec3 {
    let (face, s, t) = cube_face(d);
    let n = faces[face].width.max(1) as i64;
    let (x, y) = (s * n as f32 - 0.5, t * n as f32 - 0.5);
    let (i0, j0) = (x.floor(), y.floor());
    let (fx, fy) = (x - i0, y - j0);
    let texel = |i: i64, j: i64| -> Vec3 {
        if (0..n).contains(&i) && (0..n).contains(&j) {
            return texel_rgb(&faces[face], i as u32, j as u32);
        }
        // Past the edge: the texel centre's direction, on the face it lies on.
        let sc = 2.0 * (i as f32 + 0.5) / n as f32 - 1.0;
        let tc = 2.0 * (j as f32 + 0.5) / n as f32 - 1.0;
        let (f, s, t) = cube_face(cube_direction(face, sc, tc));
        let l = &faces[f];
        let (w, h) = (l.width.max(1), l.height.max(1));
        let i = ((s * w as f32) as i64).clamp(0, w as i64 - 1) as u32;
        let j = ((t * h as f32) as i64).clamp(0, h as i64 - 1) as u32;
        texel_rgb(l, i, j)
    };
    let (i0, j0) = (i0 as i64, j0 as i64);
    let top = texel(i0, j0) * (1.0 - fx) + texel(i0 + 1, j0) * fx;
    let bottom = texel(i0, j0 + 1) * (1.0 - fx) + texel(i0 + 1, j0 + 1) * fx;
    top * (1.0 - fy) + bottom * fy
}

/// Bilinear on one level at texel coordinates `(x, y)` (texel centres at `i + ½`, so texel
/// `(i, j)` is at `(i, j)` here), clamped at the edges, or wrapping in x where `wrap_x`.
fn bilinear(l: &Level, x: f32, y: f32, wrap_x: bool) -> Vec3 {
    let (w, h) = (l.width.max(1) as i64, l.height.max(1) as i64);
    if !(x.is_finite() && y.is_finite()) {
        return Vec3::ZERO;
    }
    let (i0, j0) = (x.floor(), y.floor());
    let (fx, fy) = (x - i0, y - j0);
    let (i0, j0) = (i0 as i64, j0 as i64);
    // (`i` is within a texel of the image: one step wraps it, no division.)
    let col = |i: i64| {
        if wrap_x {
            (if i < 0 {
                i + w
            } else if i >= w {
                i - w
            } else {
                i
            })
            .clamp(0, w - 1)
        } else {
            i.clamp(0, w - 1)
        }
    } as u32;
    let row = |j: i64| j.clamp(0, h - 1) as u32;
    let at = |i: i64, j: i64| texel_rgb(l, col(i), row(j));
    let top = at(i0, j0) * (1.0 - fx) + at(i0 + 1, j0) * fx;
    let bottom = at(i0, j0 + 1) * (1.0 - fx) + at(i0 + 1, j0 + 1) * fx;
    top * (1.0 - fy) + bottom * fy
}

fn texel_rgb(l: &Level, i: u32, j: u32) -> Vec3 {
    let t = l.texels[(j * l.width + i) as usize];
    Vec3::new(t[0], t[1], t[2])
}

/// The six faces of a cube cross (see the module's notes): horizontal when `level` is 4:3,
/// vertical when 3:4, else `None`.
pub fn cross_faces(level: &Level) -> Option<[Level; 6]> {
    let (w, h) = (level.width, level.height);
    let (horizontal, f) = if w * 3 == h * 4 && w % 4 == 0 {
        (true, w / 4)
    } else if w * 4 == h * 3 && w % 3 == 0 {
        (false, w / 3)
    } else {
        return None;
    };
    if f == 0 {
        return None;
    }
    // Each face's column and row of faces in the cross, and whether it is turned half a turn.
    let at: [(u32, u32, bool); 6] = if horizontal {
        [(2, 1, false), (0, 1, false), (1, 0, false), (1, 2, false), (1, 1, false), (3, 1, false)]
    } else {
        [(2, 1, false), (0, 1, false), (1, 0, false), (1, 2, false), (1, 1, false), (1, 3, true)]
    };
    Some(at.map(|(c, r, turned)| {
        let mut texels = Vec::with_capacity((f * f) as usize);
        for j in 0..f {
            for i in 0..f {
                let (i, j) = if turned { (f - 1 - i, f - 1 - j) } else { (i, j) };
                texels.push(level.texels[((r * f + j) * w + c * f + i) as usize]);
            }
        }
        Level { width: f, height: f, texels }
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_faces_follow_the_gl_table_at_every_face_s_centre_and_edges() {
        // Each face's major axis, and the (sc, tc) of GL's table for a direction.
        type Table = [(Vec3, fn(Vec3) -> (f32, f32)); 6];
        let table: Table = [
            (Vec3::X, |d| (-d.z, -d.y)),
            (-Vec3::X, |d| (d.z, -d.y)),
            (Vec3::Y, |d| (d.x, d.z)),
            (-Vec3::Y, |d| (d.x, -d.z)),
            (Vec3::Z, |d| (d.x, -d.y)),
            (-Vec3::Z, |d| (-d.x, -d.y)),
        ];
        for (k, (axis, sc_tc)) in table.iter().enumerate() {
            // The centre, and points 0.99 of the way to each edge and corner.
            let others: Vec<Vec3> =
                [Vec3::X, Vec3::Y, Vec3::Z].into_iter().filter(|v| v.dot(*axis) == 0.0).collect();
            for a in [-0.99f32, 0.0, 0.99] {
                for b in [-0.99f32, 0.0, 0.99] {
                    let d = *axis + others[0] * a + others[1] * b;
                    let (face, s, t) = cube_face(d);
                    assert_eq!(face, k, "{d}");
                    let (sc, tc) = sc_tc(d);
                    assert!(
                        (s - (sc + 1.0) / 2.0).abs() < 1e-6 && (t - (tc + 1.0) / 2.0).abs() < 1e-6,
                        "{d}"
                    );
                    // And back: the direction of (sc, tc) on the face is d.
                    assert!((cube_direction(face, 2.0 * s - 1.0, 2.0 * t - 1.0) - d).length() < 1e-5, "{d}");
                }
            }
        }
    }

    /// A face of side `n` whose texel (i, j) is `(i, j, face)` scaled.
    fn face(k: usize, n: u32) -> Level {
        let texels = (0..n * n).map(|x| [(x % n) as f32, (x / n) as f32, k as f32, 1.0]).collect();
        Level { width: n, height: n, texels }
    }

    #[test]
    fn a_lookup_at_a_texel_centre_is_that_texel_and_across_an_edge_there_is_no_seam() {
        let n = 8;
        let env =
            Environment { map: EnvMap::Cube(Box::new(std::array::from_fn(|k| face(k, n)))), intensity: 1.0 };
        // Texel (2, 5) of +z: its centre's direction.
        let d = cube_direction(4, 2.0 * 2.5 / 8.0 - 1.0, 2.0 * 5.5 / 8.0 - 1.0);
        assert_eq!(env.radiance(d), Vec3::new(2.0, 5.0, 4.0));
        // Walking across +z's right edge onto +x, the colour changes smoothly: no step larger
        // than one between neighbouring lookups a sixteenth of a texel apart.
        let mut last: Option<Vec3> = None;
        for k in -32..=32 {
            let sc = 1.0 + k as f32 / (16.0 * 4.0 * n as f32);
            let c = env.radiance(cube_direction(4, sc, 0.3));
            if let Some(l) = last {
                // The face index channel blends from 4 (+z) to 0 (+x): steps stay small.
                assert!((c.z - l.z).abs() < 0.6, "{k}: {l} → {c}");
            }
            last = Some(c);
        }
    }

    #[test]
    fn lat_long_and_sphere_orientations() {
        // A 8 × 4 lat-long whose texel is its (column, row).
        let l = Level {
            width: 8,
            height: 4,
            texels: (0..32).map(|x| [(x % 8) as f32, (x / 8) as f32, 0.0, 1.0]).collect(),
        };
        let env = Environment { map: EnvMap::LatLong(l.clone()), intensity: 1.0 };
        // −z is the centre (between columns 3 and 4, rows 1 and 2); +x three quarters across;
        // +y the top row, −y the bottom.
        assert!((env.radiance(-Vec3::Z) - Vec3::new(3.5, 1.5, 0.0)).length() < 1e-4);
        assert!((env.radiance(Vec3::X).x - 5.5).abs() < 1e-4);
        assert!((env.radiance(-Vec3::X).x - 1.5).abs() < 1e-4);
        assert_eq!(env.radiance(Vec3::Y).y, 0.0);
        assert_eq!(env.radiance(-Vec3::Y).y, 3.0);
        // The sphere map: +z at the centre, +x to the right, +y up.
        let s = Environment { map: EnvMap::Sphere(l), intensity: 2.0 };
        let centre = s.radiance(Vec3::Z);
        assert!((centre - Vec3::new(3.5, 1.5, 0.0) * 2.0).length() < 1e-4, "{centre}");
        assert!(s.radiance(Vec3::new(1.0, 0.0, 1.0)).x > centre.x);
        assert!(s.radiance(Vec3::new(0.0, 1.0, 1.0)).y < centre.y);
        assert_eq!(s.radiance(Vec3::ZERO), Vec3::ZERO);
    }

    #[test]
    fn a_cross_folds_into_the_cube_with_neighbouring_pixels_on_neighbouring_directions() {
        let f = 8u32;
        for (w, h) in [(4 * f, 3 * f), (3 * f, 4 * f)] {
            // A cross whose every pixel holds its own (x, y) in the cross.
            let texels = (0..w * h).map(|k| [(k % w) as f32, (k / w) as f32, 0.0, 1.0]).collect();
            let faces = cross_faces(&Level { width: w, height: h, texels }).expect("a cross");
            // Where each cross pixel went: its face and texel, as a direction.
            let mut dir = vec![None; (w * h) as usize];
            for (k, l) in faces.iter().enumerate() {
                for j in 0..f {
                    for i in 0..f {
                        let t = l.texels[(j * f + i) as usize];
                        let (sc, tc) = (
                            2.0 * (i as f32 + 0.5) / f as f32 - 1.0,
                            2.0 * (j as f32 + 0.5) / f as f32 - 1.0,
                        );
                        dir[(t[1] as u32 * w + t[0] as u32) as usize] =
                            Some(cube_direction(k, sc, tc).normalize());
                    }
                }
            }
            // Every two pixels side by side in the cross that are both on the cube point in
            // directions a texel apart, across the faces' shared edges too.
            let mut pairs = 0;
            for y in 0..h {
                for x in 0..w {
                    let Some(a) = dir[(y * w + x) as usize] else { continue };
                    for (nx, ny) in [(x + 1, y), (x, y + 1)] {
                        let Some(Some(b)) = (nx < w && ny < h).then(|| dir[(ny * w + nx) as usize]) else {
                            continue;
                        };
                        assert!(
                            a.angle_between(b) < 2.5 / f as f32,
                            "{w}×{h}: ({x}, {y}) {a} and ({nx}, {ny}) {b}"
                        );
                        pairs += 1;
                    }
                }
            }
            assert!(pairs > 11 * f * f, "{pairs}");
        }
        assert!(cross_faces(&Level { width: 8, height: 8, texels: vec![[0.0; 4]; 64] }).is_none());
    }
}
