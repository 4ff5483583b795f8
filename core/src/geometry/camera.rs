//! Camera matrices with OpenGL's conventions (gluLookAt, gluPerspective, NDC z in [−1, 1]),
//! built in f64 so that products such as P · V · M lose nothing before the final cast to f32.

use glam::{DMat4, DVec3, DVec4};

/// The view matrix of gluLookAt: the eye at the origin looking down −z, `up` towards +y.
/// `None` when eye = target or `up` is parallel to the view direction.
pub fn look_at(eye: DVec3, target: DVec3, up: DVec3) -> Option<DMat4> {
    let f = (target - eye).try_normalize()?;
    let s = f.cross(up).try_normalize()?;
    let u = s.cross(f);
    Some(DMat4::from_cols(
        DVec4::new(s.x, u.x, -f.x, 0.0),
        DVec4::new(s.y, u.y, -f.y, 0.0),
        DVec4::new(s.z, u.z, -f.z, 0.0),
        DVec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    ))
}

/// gluPerspective: vertical field of view in degrees, width/height aspect, near and far > 0.
pub fn perspective(fov_y_deg: f64, aspect: f64, near: f64, far: f64) -> DMat4 {
    let t = 1.0 / (fov_y_deg.to_radians() / 2.0).tan();
    DMat4::from_cols(
        DVec4::new(t / aspect, 0.0, 0.0, 0.0),
        DVec4::new(0.0, t, 0.0, 0.0),
        DVec4::new(0.0, 0.0, (far + near) / (near - far), -1.0),
        DVec4::new(0.0, 0.0, 2.0 * far * near / (near - far), 0.0),
    )
}

/// glOrtho.
pub fn ortho(l: f64, r: f64, b: f64, t: f64, n: f64, f: f64) -> DMat4 {
    DMat4::from_cols(
        DVec4::new(2.0 / (r - l), 0.0, 0.0, 0.0),
        DVec4::new(0.0, 2.0 / (t - b), 0.0, 0.0),
        DVec4::new(0.0, 0.0, -2.0 / (f - n), 0.0),
        DVec4::new(-(r + l) / (r - l), -(t + b) / (t - b), -(f + n) / (f - n), 1.0),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_lands_in_the_centre_at_the_right_depth() {
        let v = look_at(DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.0, 0.5, -3.0), DVec3::Y).unwrap();
        let p = perspective(60.0, 4.0 / 3.0, 0.1, 1000.0);
        let c = p * v * DVec4::new(0.0, 0.5, -3.0, 1.0);
        assert!(c.x.abs() < 1e-12 && (c.y / c.w).abs() < 1e-12);
        // Near and far map to −1 and 1.
        let n = p * DVec4::new(0.0, 0.0, -0.1, 1.0);
        let f = p * DVec4::new(0.0, 0.0, -1000.0, 1.0);
        assert!((n.z / n.w + 1.0).abs() < 1e-9 && (f.z / f.w - 1.0).abs() < 1e-9);
        assert!(look_at(DVec3::ZERO, DVec3::Y, DVec3::Y).is_none());
    }
}
