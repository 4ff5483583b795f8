//! Validation: every rule the types cannot express, each failure with its JSON pointer.
//!
//! Takes a parsed [`Scene`] and the [`Limits`]; gives every problem found (not just the first),
//! in the order of the format's fields (`version`, `image`, `camera`, ... `composite`; names
//! under `maps` and `materials` in sorted order). A value outside a configured limit is
//! [`Error::Limit`]; anything else is [`Error::Scene`], its message naming the field and the
//! allowed range. Each field gives at most one error, so a non-finite number (JSON numbers too
//! large for `f32` become infinity) is reported once, not again by every range it breaks.
//! Map and model names that are not declared under `maps` are uploads: whether they were
//! supplied is [`missing_assets`](super::missing_assets)'s question, not this one's.
//!
//! The rules are split by section: this file (scene, image, camera, lights, environment,
//! composite), `validate_materials.rs` (maps, materials) and `validate_objects.rs` (objects,
//! meshes); the primitives they share are in `check.rs`.

use std::collections::BTreeSet;

use glam::DVec3;

use super::check::Check;
use super::composite::Composite;
use super::pointer::join;
use super::types::{Camera, CubeSource, Light, Scene, Shadow};
use crate::error::Error;
use crate::limits::Limits;

/// Most vertices of one procedural sphere, `(segments + 1) · (rings + 1)`.
pub const MAX_SPHERE_VERTICES: u64 = 1 << 22;
/// Most displacement subdivision levels (`level`); each quadruples the triangles.
pub const MAX_DISPLACEMENT_LEVEL: u32 = 8;
/// Widest percentage-closer filtering kernel, in texels.
pub const MAX_PCF: u32 = 15;
/// Most noise octaves.
pub const MAX_OCTAVES: u32 = 16;
/// Most files in an uploaded mip chain (`maps.*.levels`): 16 levels reach 1×1 from 32768².
pub const MAX_MIP_LEVELS: usize = 16;

/// Every problem with `scene` under `limits`, in document order; empty when it is valid.
pub fn validate(scene: &Scene, limits: &Limits) -> Vec<Error> {
    let mut c = Check { errors: Vec::new(), limits };
    c.int("/version", scene.version.into(), scene.version == 1, "1 (the only format version)");
    c.image(scene);
    c.camera(&scene.camera);
    c.colour("/background", &scene.background);
    if scene.background[3] > 1.0 {
        c.scene(
            "/background",
            format!("`background[3]` (alpha) must be at most 1, got {}", scene.background[3]),
        );
    }
    c.colour("/ambient", &scene.ambient);
    for (i, light) in scene.lights.iter().enumerate() {
        c.light(&join(&join("/lights", i), light.kind()), light);
    }
    c.environment(scene);
    for (name, map) in &scene.maps {
        c.map(&join("/maps", name), name, map);
    }
    for (name, material) in &scene.materials {
        c.material(&join("/materials", name), material, scene);
    }
    c.objects(scene);
    c.composite(scene);
    c.errors
}

impl Check<'_> {
    pub(super) fn image(&mut self, scene: &Scene) {
        let (image, limits) = (&scene.image, self.limits);
        self.size("/image/width", image.width, "image width", limits.max_width);
        self.size("/image/height", image.height, "image height", limits.max_height);
        let s = image.samples;
        let root = s.isqrt();
        if s == 0 || root * root != s {
            let allowed: Vec<String> = (1..)
                .map(|n: u32| n * n)
                .take_while(|&n| n <= limits.max_samples)
                .map(|n| n.to_string())
                .collect();
            let message = format!(
                "`samples` must be a square number (an n × n grid per pixel) up to the limit of {}: one of {}, got {s}",
                limits.max_samples,
                allowed.join(", ")
            );
            self.scene("/image/samples", message);
        } else if s > limits.max_samples {
            self.limit("/image/samples", "samples per pixel", s.into(), limits.max_samples.into());
        }
    }

    pub(super) fn camera(&mut self, cam: &Camera) {
        let eye = self.vec("/camera/eye", &cam.eye);
        let target = self.vec("/camera/target", &cam.target);
        let up = self.direction("/camera/up", &cam.up);
        self.num("/camera/fov_y", cam.fov_y, |v| v > 0.0 && v < 180.0, "strictly between 0 and 180 degrees");
        let near = self.num("/camera/near", cam.near, |v| v > 0.0, "greater than 0");
        if near && self.any("/camera/far", cam.far) && cam.far <= cam.near {
            self.scene(
                "/camera/far",
                format!("`far` must be greater than `near` ({}), got {}", cam.near, cam.far),
            );
        }
        if !(eye && target) {
            return;
        }
        let view = DVec3::from_array(cam.target.map(f64::from)) - DVec3::from_array(cam.eye.map(f64::from));
        if view == DVec3::ZERO {
            self.scene(
                "/camera/target",
                "`target` must differ from `eye` (the view direction is target − eye)".into(),
            );
        } else if let Some(up) = up
            && up.normalize().cross(view.normalize()).length() < 1e-6
        {
            self.scene("/camera/up", "`up` must not be parallel to the view direction (target − eye)".into());
        }
    }

    pub(super) fn light(&mut self, p: &str, light: &Light) {
        let (color, intensity, shadow) = match light {
            Light::Directional(l) => {
                self.direction(&join(p, "direction"), &l.direction);
                (&l.color, l.intensity, &l.shadow)
            }
            Light::Point(l) => {
                self.vec(&join(p, "position"), &l.position);
                (&l.color, l.intensity, &l.shadow)
            }
            Light::Spot(l) => {
                self.vec(&join(p, "position"), &l.position);
                self.direction(&join(p, "direction"), &l.direction);
                (&l.color, l.intensity, &l.shadow)
            }
        };
        self.colour(&join(p, "color"), color);
        self.num(&join(p, "intensity"), intensity, |v| v >= 0.0, "0 or more");
        if let Light::Point(l) = light
            && let Some(range) = l.range
        {
            self.num(&join(p, "range"), range, |v| v > 0.0, "greater than 0");
        }
        if let Light::Spot(l) = light {
            let cone = l.cone_angle;
            if self.num(
                &join(p, "cone_angle"),
                cone,
                |v| v > 0.0 && v <= 90.0,
                "greater than 0 and at most 90 degrees",
            ) {
                let rule = format!("from 0 to `cone_angle` ({cone}) degrees");
                self.num(&join(p, "penumbra"), l.penumbra, |v| (0.0..=cone).contains(&v), &rule);
            }
        }
        if let Some(shadow) = shadow {
            let q = join(p, "shadow");
            self.shadow(&q, shadow);
            if shadow.bounds.is_some() && !matches!(light, Light::Directional(_)) {
                let rule = "only a directional light's map takes `bounds` (a point or spot light's follows from where it is)";
                self.scene(&join(&q, "bounds"), rule.into());
            }
        }
    }

    fn shadow(&mut self, p: &str, s: &Shadow) {
        self.size(&join(p, "size"), s.size, "shadow map size", self.limits.max_shadow_size);
        self.num(&join(p, "bias"), s.bias, |v| v >= 0.0, "0 or more");
        self.num(&join(p, "slope_bias"), s.slope_bias, |v| v >= 0.0, "0 or more");
        self.num(&join(p, "normal_offset"), s.normal_offset, |v| v >= 0.0, "0 or more");
        if let Some(b) = &s.bounds {
            let q = join(p, "bounds");
            let (lo, hi) = (self.vec(&join(&q, "min"), &b.min), self.vec(&join(&q, "max"), &b.max));
            if lo && hi {
                let ok = (0..3).all(|k| b.min[k] <= b.max[k]);
                if !ok {
                    self.scene(&q, "every component of `min` must be at most the same of `max`".into());
                }
            }
        }
        let rule = format!("a kernel width from 1 (hard shadows) to {MAX_PCF} texels");
        self.int(&join(p, "pcf"), s.pcf.into(), (1..=MAX_PCF).contains(&s.pcf), &rule);
    }

    pub(super) fn environment(&mut self, scene: &Scene) {
        let Some(env) = &scene.environment else {
            return;
        };
        if env.source().is_none() {
            let given = [env.cube.is_some(), env.latlong.is_some(), env.sphere.is_some()]
                .iter()
                .filter(|&&b| b)
                .count();
            let message =
                format!("`environment` needs exactly one of `cube`, `latlong` or `sphere`, got {given}");
            self.scene("/environment", message);
        }
        match &env.cube {
            Some(CubeSource::Faces(faces)) => {
                for (i, face) in faces.iter().enumerate() {
                    self.asset_name(&join("/environment/cube", i), face, scene);
                }
            }
            Some(CubeSource::Cross(name)) => self.asset_name("/environment/cube", name, scene),
            None => {}
        }
        if let Some(name) = &env.latlong {
            self.asset_name("/environment/latlong", name, scene);
        }
        if let Some(name) = &env.sphere {
            self.asset_name("/environment/sphere", name, scene);
        }
        self.num("/environment/intensity", env.intensity, |v| v >= 0.0, "0 or more");
    }

    pub(super) fn composite(&mut self, scene: &Scene) {
        let Some(root) = &scene.composite else { return };
        let depth = root.depth();
        if depth > self.limits.max_composite_depth {
            self.limit("/composite", "composite depth", depth.into(), self.limits.max_composite_depth.into());
        }
        let layers: BTreeSet<&str> = scene.objects.iter().map(|o| o.layer.as_str()).collect();
        // Depth first, first operand first: document order. Iterative, so no input exhausts the stack.
        let mut stack = vec![(root, "/composite".to_owned())];
        while let Some((node, p)) = stack.pop() {
            match node {
                Composite::Name(name) if layers.contains(name.as_str()) => {}
                Composite::Name(name) => self.asset_name(&p, name, scene),
                Composite::Image { image, .. } => self.asset_name(&join(&p, "image"), image, scene),
                Composite::Op { op, a, b, alias } => {
                    let p = join(&p, op.key(*alias));
                    stack.push((b, join(&p, 1)));
                    stack.push((a, join(&p, 0)));
                }
            }
        }
    }
}
