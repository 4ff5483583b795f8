//! `POST /v1/render`: admission, the render on a worker, and the answer.
//!
//! The answer is the final image as `image/png` (8-bit, the scene's encoding), `image/x-exr`
//! (float, premultiplied linear RGBA) when `Accept` names it, or with `Accept: application/json`
//! a [`RenderDoc`] carrying every output: the final image, every layer and its depth, the shadow
//! maps and dynamic cube faces (none yet: empty objects until those features land), the timings
//! and the warnings. `Server-Timing` gives `prepare` and each pass in every case.
//!
//! Depth images are 16-bit greyscale PNGs: the window depth `d` in [0, 1] (1 = the far plane or
//! nothing drawn) stored as `round(65535 · d)`, so they decode exactly to within 1/65535.

use std::collections::BTreeMap;
use std::time::Instant;

use axum::extract::{Request, State};
use axum::http::{HeaderMap, HeaderValue, header};
use axum::response::{IntoResponse, Response};
use base64::Engine as _;
use serde::Serialize;
use tessel_core::image::{DepthImage, RgbaImage};
use tessel_core::output::encode::{self, Encoding8};
use tessel_core::{Cancel, Outputs, scene};
use utoipa::ToSchema;

use super::metrics::{Rejected, RenderedPixels};
use super::openapi::{RenderUpload, SceneDocument};
use super::problem::Problem;
use super::{AppState, upload};
use crate::timings::Timings;

/// One image of a JSON answer.
#[derive(Debug, Serialize, ToSchema)]
pub struct ImageDoc {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The PNG, base64 (RFC 4648, with padding).
    #[schema(content_encoding = "base64", content_media_type = "image/png")]
    pub png_base64: String,
}

/// The JSON answer of `POST /v1/render` (`Accept: application/json`).
#[derive(Debug, Serialize, ToSchema)]
pub struct RenderDoc {
    /// The final composite (8-bit PNG in the scene's encoding).
    #[serde(rename = "final")]
    pub final_image: ImageDoc,
    /// Every layer by name: straight-alpha 8-bit PNG in the scene's encoding.
    pub layers: BTreeMap<String, ImageDoc>,
    /// Every layer's depth by layer name: 16-bit greyscale PNG, `round(65535 · d)` of the window
    /// depth `d` in [0, 1] (1 where nothing was drawn).
    pub depth: BTreeMap<String, ImageDoc>,
    /// Every shadow map by light (`light0`, or `light0:+x` for a cube face), depth as 16-bit
    /// grey.
    pub shadow_maps: BTreeMap<String, ImageDoc>,
    /// Every dynamic cube face (none until dynamic cube maps land).
    pub cube_faces: BTreeMap<String, ImageDoc>,
    /// The timings, as in `tessel render --timings` (one frame).
    pub timings: Timings,
    /// What the service ignored: uploads the scene does not use, and what a glTF model asks for
    /// that Tessel ignores although it changes the picture (an extension it does not implement,
    /// skins, morph target weights, emission), each naming the object's pointer.
    pub warnings: Vec<String>,
}

/// What the client asked for, by its `Accept` header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Want {
    Png,
    Exr,
    Json,
}

impl Want {
    fn from_headers(h: &HeaderMap) -> Want {
        let accept = h.get(header::ACCEPT).and_then(|v| v.to_str().ok()).unwrap_or("");
        if accept.contains("application/json") {
            Want::Json
        } else if accept.contains("image/x-exr") {
            Want::Exr
        } else {
            Want::Png
        }
    }
}

/// Trips a render's [`Cancel`] when dropped: the handler's future is dropped when its client
/// disconnects, so the render stops at its next check.
struct CancelOnDrop(Cancel);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.cancel();
    }
}

/// Runs `job` on a blocking thread; a panic in it is a 500 for this request only.
pub(super) async fn on_worker<T: Send + 'static>(
    job: impl FnOnce() -> T + Send + 'static,
) -> Result<T, Problem> {
    tokio::task::spawn_blocking(job).await.map_err(|e| {
        if e.is_panic() {
            tracing::error!(target: "tessel", "a render panicked");
        }
        Problem::internal()
    })
}

/// `POST /v1/render`.
#[utoipa::path(
    post,
    path = "/v1/render",
    tag = "render",
    summary = "Render a scene",
    description = "The scene as `application/json`, or `multipart/form-data` with a part `scene` and one part \
        per map or model, the part's name being the name the scene uses (`curl -F scene=@scene.json \
        -F wall.png=@wall.png`). Uploads the scene does not use are ignored and listed in `warnings`, as is what a glTF model asks for that Tessel ignores although it changes the picture. \
        Answers `image/png` by default, `image/x-exr` for `Accept: image/x-exr`, and every output as JSON \
        for `Accept: application/json`.",
    params(("Accept" = Option<String>, Header, description = "`image/png` (default), `image/x-exr` or `application/json`")),
    request_body(
        description = "The scene as JSON, or multipart: a part `scene` and one part per upload",
        content(
            (SceneDocument = "application/json"),
            (RenderUpload = "multipart/form-data"),
        )
    ),
    responses(
        (status = 200, description = "The rendered image, or every output as JSON",
            headers(("Server-Timing" = String, description = "`prepare` and each pass, in ms (`main;dur=3.4, composite;dur=0.2`)")),
            content(
                ("image/png"),
                ("image/x-exr"),
                (RenderDoc = "application/json"),
            )),
        (status = 400, description = "Not JSON, not multipart, or a bad part", content_type = "application/problem+json", body = Problem),
        (status = 408, description = "The body did not arrive in time (each byte within the body timeout of the one before, and the minimum rate on average); the connection is closed", content_type = "application/problem+json", body = Problem),
        (status = 404, description = "A map or model the scene uses was not uploaded (the detail names it)", content_type = "application/problem+json", body = Problem),
        (status = 413, description = "The body, a part or a decoded image over its limit", content_type = "application/problem+json", body = Problem),
        (status = 415, description = "An upload in no supported format (PNG, JPEG, EXR, glTF, GLB)", content_type = "application/problem+json", body = Problem),
        (status = 422, description = "The scene is invalid or asks for more than a limit", content_type = "application/problem+json", body = Problem),
        (status = 429, description = "The render queue is full", content_type = "application/problem+json", body = Problem,
            headers(("Retry-After" = u32, description = "Seconds to wait"))),
        (status = 500, description = "A bug; the detail leaks nothing internal", content_type = "application/problem+json", body = Problem),
        (status = 503, description = "The render ran past its time budget, the service is shutting down, or the bodies being received at once are at their budget (`Retry-After`)", content_type = "application/problem+json", body = Problem),
    )
)]
pub(super) async fn render(
    State(state): State<AppState>,
    headers: HeaderMap,
    req: Request,
) -> Result<Response, Problem> {
    // A full queue answers at once, before the body is read; otherwise the body is read whole
    // (holding no render slot, within the receive budget and at its minimum rate), and only
    // then does the request take a slot.
    if !state.can_admit() {
        state.metrics.rejected(Rejected::QueueFull);
        upload::discard_body(req).await;
        return Err(Problem::busy(1));
    }
    let body = upload::read_body(req, &state).await?;
    let parsed = scene::parse_with(&body.scene, &state.limits)?;
    let Ok(admitted) = state.admitted.clone().try_acquire_owned() else {
        state.metrics.rejected(Rejected::QueueFull);
        return Err(Problem::busy(1));
    };
    let queued = state.metrics.queued();
    let upload::Body { assets: mut request_assets, reservation, .. } = body;
    // Admitted: the body's bytes count against the queue now, not the receive budget.
    drop(reservation);
    let warnings = upload::unused_uploads(&parsed, &request_assets);
    upload::with_defaults(&state, &mut request_assets);
    // Shutdown answers the renders still waiting at once; the running ones finish.
    let running = tokio::select! {
        r = state.running.clone().acquire_owned() => r.map_err(|_| Problem::internal())?,
        () = state.shutdown.wait() => {
            state.metrics.rejected(Rejected::ShuttingDown);
            return Err(Problem::shutting_down());
        }
    };
    drop(queued);
    let on_worker_gauge = state.metrics.running();
    let want = Want::from_headers(&headers);
    let cancel = Cancel::with_deadline(Instant::now() + state.limits.render_time);
    let guard = CancelOnDrop(cancel.clone());
    let limits = state.limits.clone();
    let assets = request_assets;
    let uploaded: usize = assets.names().filter_map(|n| assets.get(n)).map(<[u8]>::len).sum();
    let metrics = state.metrics.clone();
    let job = on_worker(move || {
        // The permits go with the render: a cancelled render keeps its worker until it stops.
        let _held = (admitted, running, on_worker_gauge);
        let t = Instant::now();
        let result = (|| -> tessel_core::Result<_> {
            let prepared = tessel_core::prepare_with(&parsed, &assets, &limits, &cancel)?;
            let prepare_ms = t.elapsed().as_secs_f64() * 1e3;
            let r = Instant::now();
            let frame = tessel_core::render_with(&prepared, &cancel, Outputs { layers: want == Want::Json })?;
            let render_ms = r.elapsed().as_secs_f64() * 1e3;
            Ok((frame, prepared.encoding, prepare_ms, render_ms, prepared.warnings))
        })();
        // Observed here, so a render whose client went away is counted too.
        metrics.observe_render(t.elapsed().as_secs_f64());
        // Large uploads and what was decoded from them are freed by now: hand their pages back.
        drop((assets, parsed));
        if uploaded >= crate::allocator::GIVE_BACK_AFTER_BYTES {
            crate::allocator::give_back();
        }
        result
    });
    let result = job.await?;
    drop(guard);
    let (frame, encoding, prepare_ms, render_ms, model_warnings) = result?;
    let mut warnings = warnings;
    warnings.extend(model_warnings);
    let timing = std::iter::once(format!("prepare;dur={prepare_ms:.3}"))
        .chain(frame.passes.iter().map(|p| format!("{};dur={:.3}", metric_name(&p.name), p.ms)))
        .collect::<Vec<_>>()
        .join(", ");
    let mut response = match want {
        Want::Json => {
            let doc = RenderDoc {
                final_image: png_doc(&frame.image, encoding)?,
                layers: frame
                    .layers
                    .iter()
                    .map(|l| Ok((l.name.clone(), png_doc(&l.color, encoding)?)))
                    .collect::<Result<_, Problem>>()?,
                depth: frame
                    .layers
                    .iter()
                    .map(|l| Ok((l.name.clone(), depth_doc(&l.depth)?)))
                    .collect::<Result<_, Problem>>()?,
                shadow_maps: frame
                    .shadow_maps
                    .iter()
                    .map(|s| Ok((s.name.clone(), depth_doc(&s.depth)?)))
                    .collect::<Result<_, Problem>>()?,
                cube_faces: BTreeMap::new(),
                timings: Timings::new(vec![render_ms], std::slice::from_ref(&frame.passes), &frame),
                warnings,
            };
            super::json_response(serde_json::to_vec(&doc).map_err(|_| Problem::internal())?)
        }
        Want::Exr => {
            let bytes = encode::exr(&frame.image)?;
            ([(header::CONTENT_TYPE, HeaderValue::from_static("image/x-exr"))], bytes).into_response()
        }
        Want::Png => {
            let bytes = encode::png(&frame.image, encoding)?;
            ([(header::CONTENT_TYPE, HeaderValue::from_static("image/png"))], bytes).into_response()
        }
    };
    if let Ok(v) = HeaderValue::from_str(&timing) {
        response.headers_mut().insert("server-timing", v);
    }
    response
        .extensions_mut()
        .insert(RenderedPixels(u64::from(frame.image.width) * u64::from(frame.image.height)));
    Ok(response)
}

fn png_doc(img: &RgbaImage, encoding: Encoding8) -> Result<ImageDoc, Problem> {
    let bytes = encode::png(img, encoding)?;
    Ok(ImageDoc {
        width: img.width,
        height: img.height,
        png_base64: base64::engine::general_purpose::STANDARD.encode(bytes),
    })
}

/// A depth image as a 16-bit greyscale PNG: `round(65535 · d)`, `d` clamped to [0, 1].
pub fn depth_png(d: &DepthImage) -> tessel_core::Result<Vec<u8>> {
    let mut bytes = Vec::with_capacity(d.depth.len() * 2);
    for &z in &d.depth {
        let z = if z.is_nan() { 1.0 } else { z.clamp(0.0, 1.0) };
        let q = (f64::from(z) * 65535.0).round() as u16;
        bytes.extend_from_slice(&q.to_ne_bytes());
    }
    encode::png_bytes(&bytes, d.width, d.height, image::ExtendedColorType::L16)
}

fn depth_doc(d: &DepthImage) -> Result<ImageDoc, Problem> {
    let bytes = depth_png(d)?;
    Ok(ImageDoc {
        width: d.width,
        height: d.height,
        png_base64: base64::engine::general_purpose::STANDARD.encode(bytes),
    })
}

/// A pass name as a `Server-Timing` metric name: an HTTP token (RFC 9110's `tchar`s), every
/// other character `_` (`shadow:light0:+x` is `shadow_light0_+x`, distinct from the `-x` face).
fn metric_name(name: &str) -> String {
    let tchar = |c: char| c.is_ascii_alphanumeric() || "!#$%&'*+-.^_`|~".contains(c);
    name.chars().map(|c| if tchar(c) { c } else { '_' }).collect()
}

#[cfg(test)]
mod tests {
    use super::on_worker;

    #[tokio::test]
    async fn a_panic_on_a_worker_is_a_500_for_that_request_only() {
        let p = on_worker(|| -> u32 { panic!("secret internal state") }).await.unwrap_err();
        assert_eq!(p.status, 500);
        assert!(!p.detail.contains("secret"), "the detail leaks nothing: {}", p.detail);
        // The next job runs normally.
        assert_eq!(on_worker(|| 7).await.unwrap(), 7);
    }
}
