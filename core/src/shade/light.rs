//! Lighting: linear-light Blinn-Phong with directional, point and spot lights.
//!
//! Takes a world-space position, unit normal, view direction and surface parameters; gives
//! linear RGB radiance: `albedo · (ambient + Σ E_l · max(0, N·L)) + Σ E_l · k_s · (N·H)^n`
//! where `E_l` is the light's colour × intensity × attenuation (1/d² for point and spot lights,
//! times a smooth cone falloff for spots). No 1/π: intensities are what the scene says.

use glam::Vec3;

/// A light, in world space, ready to evaluate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Light {
    /// Parallel light.
    Directional {
        /// Unit vector from the surface towards the light.
        to_light: Vec3,
        /// Colour × intensity.
        radiance: Vec3,
    },
    /// Omnidirectional light with inverse-square falloff.
    Point {
        /// Position.
        position: Vec3,
        /// Colour × intensity (radiance at distance 1).
        radiance: Vec3,
        /// Distance beyond which the light is smoothly cut off, if any.
        range: Option<f32>,
    },
    /// A cone of light with inverse-square falloff.
    Spot {
        /// Position.
        position: Vec3,
        /// Unit axis of the cone (away from the light).
        direction: Vec3,
        /// Cosine of the cone's half-angle (outer edge: no light beyond).
        cos_outer: f32,
        /// Cosine of where the falloff starts (full light inside).
        cos_inner: f32,
        /// Colour × intensity (radiance at distance 1 on the axis).
        radiance: Vec3,
    },
}

/// The surface parameters lighting needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceParams {
    /// Linear albedo.
    pub albedo: Vec3,
    /// Specular strength k_s.
    pub specular: f32,
    /// Blinn-Phong exponent n.
    pub shininess: f32,
}

impl Light {
    /// Direction to the light and incident radiance at `p`, or `None` when it cannot reach.
    #[inline(always)]
    pub fn incident(&self, p: Vec3) -> Option<(Vec3, Vec3)> {
        match *self {
            Light::Directional { to_light, radiance } => Some((to_light, radiance)),
            Light::Point { position, radiance, range } => {
                let d = position - p;
                let d2 = d.length_squared().max(1e-8);
                let mut e = radiance / d2;
                if let Some(r) = range {
                    let x = (d2 / (r * r)).min(1.0);
                    e *= (1.0 - x * x).powi(2);
                }
                Some((d / d2.sqrt(), e))
            }
            Light::Spot { position, direction, cos_outer, cos_inner, radiance } => {
                let d = position - p;
                let d2 = d.length_squared().max(1e-8);
                let l = d / d2.sqrt();
                let c = (-l).dot(direction);
                if c <= cos_outer {
                    return None;
                }
                let t = ((c - cos_outer) / (cos_inner - cos_outer).max(1e-6)).clamp(0.0, 1.0);
                let cone = t * t * (3.0 - 2.0 * t);
                Some((l, radiance * (cone / d2)))
            }
        }
    }
}

/// Blinn-Phong radiance leaving `p` towards the eye. `n` and `v` (towards the eye) are unit.
#[inline]
pub fn blinn_phong(lights: &[Light], ambient: Vec3, s: &SurfaceParams, p: Vec3, n: Vec3, v: Vec3) -> Vec3 {
    blinn_phong_with(lights, ambient, s, p, n, v, |_, _| 1.0)
}

/// [`blinn_phong`] with each light's contribution times `visibility(i, l)` (light `i`, unit
/// direction `l` towards it): the fraction of it that is not shadowed, in [0, 1].
#[inline]
pub fn blinn_phong_with(
    lights: &[Light],
    ambient: Vec3,
    s: &SurfaceParams,
    p: Vec3,
    n: Vec3,
    v: Vec3,
    visibility: impl Fn(usize, Vec3) -> f32,
) -> Vec3 {
    let mut diffuse = ambient;
    let mut spec = Vec3::ZERO;
    for (i, light) in lights.iter().enumerate() {
        let Some((l, e)) = light.incident(p) else { continue };
        let nl = n.dot(l);
        if nl <= 0.0 {
            continue;
        }
        let seen = visibility(i, l);
        if seen <= 0.0 {
            continue;
        }
        let e = if seen < 1.0 { e * seen } else { e };
        diffuse += e * nl;
        if s.specular > 0.0 {
            let h = (l + v).normalize_or_zero();
            let nh = n.dot(h).max(0.0);
            spec += e * (s.specular * nh.powf(s.shininess));
        }
    }
    s.albedo * diffuse + spec
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lambert_cosine_and_inverse_square() {
        let s = SurfaceParams { albedo: Vec3::ONE, specular: 0.0, shininess: 1.0 };
        let sun = Light::Directional { to_light: Vec3::new(0.0, 1.0, 1.0).normalize(), radiance: Vec3::ONE };
        let c = blinn_phong(&[sun], Vec3::ZERO, &s, Vec3::ZERO, Vec3::Y, Vec3::Y);
        assert!((c.x - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6);
        let bulb =
            Light::Point { position: Vec3::new(0.0, 2.0, 0.0), radiance: Vec3::splat(4.0), range: None };
        let c = blinn_phong(&[bulb], Vec3::ZERO, &s, Vec3::ZERO, Vec3::Y, Vec3::Y);
        assert!((c.x - 1.0).abs() < 1e-6);
    }

    #[test]
    fn spot_is_dark_outside_its_cone() {
        let spot = Light::Spot {
            position: Vec3::new(0.0, 1.0, 0.0),
            direction: -Vec3::Y,
            cos_outer: 30f32.to_radians().cos(),
            cos_inner: 25f32.to_radians().cos(),
            radiance: Vec3::ONE,
        };
        assert!(spot.incident(Vec3::ZERO).is_some());
        assert!(spot.incident(Vec3::new(1.0, 0.0, 0.0)).is_none());
    }
}
