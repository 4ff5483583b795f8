//! # The HTTP render service (first slice of the service issue)
//!
//! [`app`] builds the router, so tests drive it in-process without a socket; [`serve`] binds it.
//! Routes (CONTRACT.md): `GET /healthz`, `GET /v1/scene/default`, `GET /v1/schema`,
//! `POST /v1/validate`, `POST /v1/render` (the scene as `application/json`, or
//! `multipart/form-data` with a part `scene` and one part per upload, named as the scene names
//! it). Errors are `application/problem+json` from one place ([`problem`]). The embedded
//! default scene's assets are available to every request under their names (an upload of the
//! same name wins), so the default scene renders as it is sent.
//!
//! Admission: at most `workers` renders run at once and `queue` more wait; a request beyond
//! that is answered 429 with `Retry-After` at once. Every render has the time budget of
//! [`tessel_core::Limits::render_time`], enforced inside the core; a request whose client goes
//! away cancels its render (the handler's future is dropped, and with it a guard that trips the
//! render's [`Cancel`]). A panic in a render is a 500 for that request only.

pub mod problem;

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Instant;

use axum::Router;
use axum::body::Bytes;
use axum::extract::{DefaultBodyLimit, FromRequest, Multipart, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use tessel_core::output::encode;
use tessel_core::{Assets, Cancel, Limits, scene};
use tokio::sync::Semaphore;

use problem::Problem;

/// Largest request body (CONTRACT.md: 64 MiB).
pub const MAX_BODY_BYTES: usize = 64 << 20;

/// What every request shares.
#[derive(Clone)]
pub struct AppState {
    limits: Limits,
    /// Renders running or waiting (workers + queue).
    admitted: Arc<Semaphore>,
    /// Renders running.
    running: Arc<Semaphore>,
    default_assets: Arc<Assets>,
}

impl AppState {
    /// A service rendering `workers` scenes at once with `queue` more waiting.
    pub fn new(limits: Limits, workers: usize, queue: usize) -> Self {
        let workers = workers.max(1);
        AppState {
            limits,
            admitted: Arc::new(Semaphore::new(workers + queue)),
            running: Arc::new(Semaphore::new(workers)),
            default_assets: Arc::new(crate::cli::default_assets()),
        }
    }
}

/// The service's routes.
pub fn app(state: AppState) -> Router {
    Router::new()
        .route("/", get(index))
        .route("/healthz", get(|| async { "ok" }))
        .route("/v1/scene/default", get(default_scene))
        .route("/v1/schema", get(schema))
        .route("/v1/validate", post(validate))
        .route("/v1/render", post(render))
        .layer(DefaultBodyLimit::max(MAX_BODY_BYTES))
        .with_state(state)
}

/// Serves [`app`] on `addr` until ctrl-c, logging the URL on one line.
pub async fn serve(addr: SocketAddr, state: AppState) -> std::io::Result<()> {
    let listener = tokio::net::TcpListener::bind(addr).await?;
    println!("tessel: serving on http://{}", listener.local_addr()?);
    axum::serve(listener, app(state))
        .with_graceful_shutdown(async {
            let _ = tokio::signal::ctrl_c().await;
        })
        .await
}

fn json_response(body: Vec<u8>) -> Response {
    ([(header::CONTENT_TYPE, HeaderValue::from_static("application/json"))], body).into_response()
}

/// Until the egui preview exists: a page that renders the default scene through the API.
async fn index() -> Response {
    (
        [(header::CONTENT_TYPE, HeaderValue::from_static("text/html; charset=utf-8"))],
        include_str!("index.html"),
    )
        .into_response()
}

async fn default_scene() -> Response {
    json_response(crate::cli::DEFAULT_SCENE.as_bytes().to_vec())
}

async fn schema() -> Response {
    json_response(serde_json::to_vec_pretty(&scene::json_schema()).unwrap_or_default())
}

/// A request's scene and uploads.
struct Body {
    scene: Bytes,
    assets: Assets,
}

/// Reads a JSON or multipart body; uploads are counted against the body limit as they arrive
/// and never touch the disk.
async fn read_body(req: Request, state: &AppState) -> Result<Body, Problem> {
    let ct = req.headers().get(header::CONTENT_TYPE).and_then(|v| v.to_str().ok()).unwrap_or("").to_owned();
    if ct.starts_with("multipart/form-data") {
        let mut mp = Multipart::from_request(req, state)
            .await
            .map_err(|e| Problem::bad_request(format!("not a multipart body: {e}")))?;
        let (mut scene, mut assets, mut total) = (None, Assets::new(), 0usize);
        while let Some(mut field) =
            mp.next_field().await.map_err(|e| Problem::bad_request(format!("bad multipart part: {e}")))?
        {
            let name = field.name().unwrap_or("").to_owned();
            if name.is_empty() {
                return Err(Problem::bad_request("a multipart part has no name"));
            }
            let mut bytes = Vec::new();
            while let Some(chunk) =
                field.chunk().await.map_err(|e| Problem::bad_request(format!("part `{name}`: {e}")))?
            {
                total += chunk.len();
                if total > MAX_BODY_BYTES {
                    return Err(Problem::new(
                        StatusCode::PAYLOAD_TOO_LARGE,
                        "Request too large",
                        format!("the request body is over {MAX_BODY_BYTES} bytes"),
                    ));
                }
                bytes.extend_from_slice(&chunk);
            }
            if name == "scene" {
                scene = Some(Bytes::from(bytes));
            } else {
                if let Err(why) = scene::check_asset_name(&name) {
                    return Err(Problem::bad_request(format!(
                        "part name {name:?} is not a usable map name ({why})"
                    )));
                }
                assets.insert(name, bytes);
            }
        }
        let scene = scene.ok_or_else(|| Problem::bad_request("the multipart body has no `scene` part"))?;
        Ok(Body { scene, assets })
    } else {
        let bytes = Bytes::from_request(req, state).await.map_err(|e| {
            Problem::new(StatusCode::PAYLOAD_TOO_LARGE, "Request too large", format!("request body: {e}"))
        })?;
        Ok(Body { scene: bytes, assets: Assets::new() })
    }
}

/// Adds the embedded default scene's assets (`Duck.glb`, `badge.png`) under their names, unless
/// the request uploaded a file of that name: the default scene renders as it is sent.
fn with_defaults(state: &AppState, assets: &mut Assets) {
    for name in state.default_assets.names() {
        if assets.get(name).is_none()
            && let Some(bytes) = state.default_assets.get(name)
        {
            assets.insert(name.to_owned(), bytes.to_vec());
        }
    }
}

/// Uploads the scene does not use (answered as warnings, and not decoded).
fn unused_uploads(s: &scene::Scene, assets: &Assets) -> Vec<String> {
    let used: Vec<String> =
        s.used_map_names().into_iter().chain(s.used_model_names()).map(|(name, _)| name).collect();
    assets
        .names()
        .filter(|n| !used.iter().any(|u| u == n) && !n.ends_with(".bin") && !n.contains('/'))
        .map(|n| format!("upload `{n}` is not used by the scene and was ignored"))
        .collect()
}

async fn validate(State(state): State<AppState>, req: Request) -> Result<Response, Problem> {
    let mut body = read_body(req, &state).await?;
    let s = scene::parse_with(&body.scene, &state.limits)?;
    with_defaults(&state, &mut body.assets);
    if let Some(e) =
        tessel_core::passes::prepare::problems(&s, &body.assets, &state.limits).into_iter().next()
    {
        return Err(e.into());
    }
    Ok(json_response(br#"{"ok":true}"#.to_vec()))
}

/// Trips a render's [`Cancel`] when dropped: the handler's future is dropped when its client
/// disconnects, so the render stops at its next check.
struct CancelOnDrop(Cancel);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.cancel();
    }
}

async fn render(
    State(state): State<AppState>,
    headers: HeaderMap,
    req: Request,
) -> Result<Response, Problem> {
    // Admission first, before reading the body: a full queue answers at once.
    let Ok(admitted) = state.admitted.clone().try_acquire_owned() else {
        return Err(Problem::busy(1));
    };
    let mut body = read_body(req, &state).await?;
    let parsed = scene::parse_with(&body.scene, &state.limits)?;
    let warnings = unused_uploads(&parsed, &body.assets);
    with_defaults(&state, &mut body.assets);
    let running = state.running.clone().acquire_owned().await.map_err(|_| Problem::internal())?;
    let cancel = Cancel::with_deadline(Instant::now() + state.limits.render_time);
    let guard = CancelOnDrop(cancel.clone());
    let limits = state.limits.clone();
    let assets = body.assets;
    let job = tokio::task::spawn_blocking(move || -> tessel_core::Result<_> {
        // The permits go with the render: a cancelled render keeps its worker until it stops.
        let _permits = (admitted, running);
        let prepared = tessel_core::prepare(&parsed, &assets, &limits)?;
        let frame = tessel_core::render(&prepared, &cancel)?;
        Ok((frame, prepared.encoding))
    });
    let (frame, encoding) = match job.await {
        Ok(r) => r?,
        Err(_) => return Err(Problem::internal()),
    };
    drop(guard);
    let timing = frame
        .passes
        .iter()
        .map(|p| format!("{};dur={:.3}", p.name.replace(|c: char| !c.is_ascii_alphanumeric(), "_"), p.ms))
        .collect::<Vec<_>>()
        .join(", ");
    let accept = headers.get(header::ACCEPT).and_then(|v| v.to_str().ok()).unwrap_or("");
    let mut response = if accept.contains("application/json") {
        let png = |img: &tessel_core::image::RgbaImage| -> Result<serde_json::Value, Problem> {
            use base64::Engine as _;
            let bytes = encode::png(img, encoding)?;
            Ok(serde_json::json!({
                "width": img.width,
                "height": img.height,
                "png_base64": base64::engine::general_purpose::STANDARD.encode(bytes),
            }))
        };
        let mut layers = serde_json::Map::new();
        for l in &frame.layers {
            layers.insert(l.name.clone(), png(&l.color)?);
        }
        let timings: serde_json::Map<String, serde_json::Value> =
            frame.passes.iter().map(|p| (p.name.clone(), serde_json::json!(p.ms))).collect();
        let doc = serde_json::json!({
            "final": png(&frame.image)?,
            "layers": layers,
            "timings": { "passes_ms": timings },
            "warnings": warnings,
        });
        json_response(serde_json::to_vec(&doc).unwrap_or_default())
    } else if accept.contains("image/x-exr") {
        let bytes = encode::exr(&frame.image)?;
        ([(header::CONTENT_TYPE, HeaderValue::from_static("image/x-exr"))], bytes).into_response()
    } else {
        let bytes = encode::png(&frame.image, encoding)?;
        ([(header::CONTENT_TYPE, HeaderValue::from_static("image/png"))], bytes).into_response()
    };
    if let Ok(v) = HeaderValue::from_str(&timing) {
        response.headers_mut().insert("server-timing", v);
    }
    Ok(response)
}
