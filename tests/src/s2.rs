//! S2's exact shadow on the ground (../shared/peers/SCENES.md, "S2 — shadowed spheres"): for
//! each pixel whose camera ray meets the ground first, whether the ray from that ground point
//! towards the light meets one of the three spheres (analytic spheres, in f64). An image is
//! scored by the ground pixels it classifies the other way: a pixel is in shadow where its
//! light is under half-way between the ground's shadowed and lit values.

use glam::DVec3;

/// The camera of SCENES.md: eye, target, vertical field of view in degrees.
const EYE: DVec3 = DVec3::new(0.0, 4.0, 9.0);
const TARGET: DVec3 = DVec3::new(0.0, 0.8, -0.5);
const FOV_Y: f64 = 45.0;
/// The spheres: centre and radius.
const SPHERES: [(DVec3, f64); 3] = [
    (DVec3::new(-2.5, 1.0, 0.0), 1.0),
    (DVec3::new(0.0, 1.5, -3.0), 1.5),
    (DVec3::new(2.5, 0.75, 1.0), 0.75),
];
/// The ground's half-extent (x and z in [−20, 20]).
const GROUND: f64 = 20.0;

/// The direction towards the light: elevation 30°, azimuth 225°.
pub fn to_light() -> DVec3 {
    let (e, a) = (30f64.to_radians(), 225f64.to_radians());
    DVec3::new(e.cos() * a.sin(), e.sin(), e.cos() * a.cos())
}

/// The ground's value (linear, any channel) lit and in shadow: albedo 0.8 × (0.2 + 0.8·N·L·s).
pub fn ground_values() -> (f64, f64) {
    (0.8 * (0.2 + 0.8 * to_light().y), 0.8 * 0.2)
}

fn hit_sphere(o: DVec3, d: DVec3, (c, r): (DVec3, f64)) -> bool {
    let oc = o - c;
    let (a, b, cc) = (d.length_squared(), oc.dot(d), oc.length_squared() - r * r);
    let disc = b * b - a * cc;
    disc >= 0.0 && (-b + disc.sqrt()) / a > 1e-9
}

/// Per pixel of a `width × height` image (row 0 at the top): `None` where the camera's ray
/// misses the ground, meets a sphere first or passes within 1.5 pixels of a sphere's outline;
/// else whether that ground point is in the exact shadow.
pub fn exact(width: u32, height: u32) -> Vec<Option<bool>> {
    let f = (TARGET - EYE).normalize();
    let s = f.cross(DVec3::Y).normalize();
    let u = s.cross(f);
    let t = (FOV_Y.to_radians() / 2.0).tan();
    let aspect = width as f64 / height as f64;
    let ray = |x: f64, y: f64| {
        let (nx, ny) = ((2.0 * x / width as f64 - 1.0) * t * aspect, (1.0 - 2.0 * y / height as f64) * t);
        f + s * nx + u * ny
    };
    let l = to_light();
    let mut out = Vec::with_capacity((width * height) as usize);
    for j in 0..height {
        for i in 0..width {
            let (x, y) = (i as f64 + 0.5, j as f64 + 0.5);
            let near_sphere = [(0.0, 0.0), (-1.5, 0.0), (1.5, 0.0), (0.0, -1.5), (0.0, 1.5)]
                .iter()
                .any(|&(dx, dy)| SPHERES.iter().any(|&sp| hit_sphere(EYE, ray(x + dx, y + dy), sp)));
            let d = ray(x, y);
            if near_sphere || d.y >= 0.0 {
                out.push(None);
                continue;
            }
            let g = EYE + d * (-EYE.y / d.y);
            if g.x.abs() > GROUND || g.z.abs() > GROUND {
                out.push(None);
                continue;
            }
            out.push(Some(SPHERES.iter().any(|&sp| hit_sphere(g, l, sp))));
        }
    }
    out
}

/// The ground pixels of `rgb` (8-bit linear, row 0 at the top) classified against `exact`:
/// (misclassified, the exact shadow's pixels, ground pixels scored).
pub fn score(rgb: &[u8], exact: &[Option<bool>]) -> (usize, usize, usize) {
    let (lit, dark) = ground_values();
    let threshold = 255.0 * (lit + dark) / 2.0;
    let (mut wrong, mut area, mut scored) = (0, 0, 0);
    for (px, want) in rgb.chunks_exact(3).zip(exact) {
        let Some(shadowed) = *want else { continue };
        scored += 1;
        area += usize::from(shadowed);
        wrong += usize::from(((px[0] as f64) < threshold) != shadowed);
    }
    (wrong, area, scored)
}
