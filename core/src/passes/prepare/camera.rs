//! The camera step: the scene's camera and image settings as the [`View`] every layer renders.

use super::super::convert;
use super::super::view::{FaceCulling, View, Writes};
use crate::error::{Error, Result};
use crate::geometry::camera;
use crate::scene::Scene;

/// The camera's view of the whole image (drawing no objects yet: each layer's view names its
/// own).
pub(super) fn camera_view(scene: &Scene) -> Result<View> {
    let img = &scene.image;
    let cam = &scene.camera;
    let d3 = |a: [f32; 3]| convert::vec3(a).as_dvec3();
    let view = camera::look_at(d3(cam.eye), d3(cam.target), d3(cam.up))
        .ok_or_else(|| Error::scene("/camera/up", "the view direction is zero or parallel to `up`"))?;
    let proj = camera::perspective(
        cam.fov_y as f64,
        img.width as f64 / img.height as f64,
        cam.near as f64,
        cam.far as f64,
    );
    Ok(View {
        view_proj: proj * view,
        eye: convert::vec3(cam.eye),
        width: img.width,
        height: img.height,
        samples_per_axis: (img.samples as f64).sqrt().round().max(1.0) as u32,
        mode: convert::mode(scene.interpolation),
        culling: FaceCulling::AsDrawn,
        objects: Vec::new(),
        writes: Writes::ColorDepth,
    })
}
