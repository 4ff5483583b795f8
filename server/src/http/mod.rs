//! # The HTTP render service
//!
//! [`app`] builds the router, so tests drive it in-process without a socket; [`serve`] binds it
//! and shuts it down gracefully on SIGTERM or ctrl-c ([`shutdown`]). Routes (CONTRACT.md):
//! `GET /healthz`, `GET /readyz`, `GET /metrics` ([`metrics`]), `GET /openapi.json` ([`openapi`]),
//! `GET /v1/scene/default`, `GET /v1/schema`, `POST /v1/validate`, `POST /v1/render`
//! ([`render`]: the scene as `application/json`, or `multipart/form-data` with a part `scene`
//! and one part per upload, named as the scene names it, read by [`upload`]). Errors are
//! `application/problem+json` from one place ([`problem`]). The embedded default scene's assets
//! are available to every request under their names (an upload of the same name wins), so the
//! default scene renders as it is sent.
//!
//! Connections ([`connections`]): at most `--max-connections` are open, and each is closed when
//! its client is too slow or silent (header and idle timeouts). Bodies ([`intake`]) are read
//! whole, within a receive budget shared by all requests and at a minimum rate, before a
//! request takes a render slot.
//!
//! Admission: at most `workers` renders run at once and `queue` more wait; a request beyond
//! that is answered 429 with `Retry-After` (at once when the queue is already full as its
//! header arrives, else once its body is in). `/readyz` answers 503 while the queue is full.
//! Every render has the time budget of
//! [`tessel_core::Limits::render_time`], enforced inside the core; a request whose client goes
//! away cancels its render (the handler's future is dropped, and with it a guard that trips the
//! render's [`tessel_core::Cancel`]). A panic in a render is a 500 for that request only.
//!
//! The service is stateless between requests: any replica can answer any request.

pub mod connections;
pub mod intake;
pub mod metrics;
pub mod openapi;
pub mod preview;
pub mod problem;
pub mod render;
pub mod shutdown;
pub mod upload;

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::{DefaultBodyLimit, Request, State};
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use tessel_core::{Assets, Limits, scene};
use tokio::sync::Semaphore;

pub use connections::ConnectionLimits;
use intake::ReceiveBudget;
use metrics::Metrics;
use problem::Problem;
use shutdown::Shutdown;
pub use upload::UploadLimits;

/// Largest request body by default (CONTRACT.md: 64 MiB); see [`UploadLimits`].
pub const MAX_BODY_BYTES: usize = 64 << 20;

/// What every request shares.
#[derive(Clone)]
pub struct AppState {
    limits: Limits,
    upload: UploadLimits,
    connections: ConnectionLimits,
    /// The bytes of bodies being received at once.
    receiving: Arc<ReceiveBudget>,
    /// The configured pool: workers, queue.
    pool: (usize, usize),
    /// Renders running or waiting (workers + queue).
    admitted: Arc<Semaphore>,
    /// Renders running.
    running: Arc<Semaphore>,
    default_assets: Arc<Assets>,
    metrics: Arc<Metrics>,
    shutdown: Shutdown,
    /// How long shutdown keeps answering 503 before it stops accepting.
    drain: Duration,
}

impl AppState {
    /// A service rendering `workers` scenes at once with `queue` more waiting.
    pub fn new(limits: Limits, workers: usize, queue: usize) -> Self {
        let workers = workers.max(1);
        let upload = UploadLimits::default();
        let connections = ConnectionLimits::default();
        let receiving = ReceiveBudget::new(upload.receive_budget_bytes);
        AppState {
            limits,
            upload,
            connections,
            receiving: receiving.clone(),
            pool: (workers, queue),
            admitted: Arc::new(Semaphore::new(workers + queue)),
            running: Arc::new(Semaphore::new(workers)),
            default_assets: Arc::new(crate::defaults::default_assets()),
            metrics: Arc::new(Metrics::new(workers, queue, connections.max_connections, receiving)),
            shutdown: Shutdown::default(),
            drain: Duration::ZERO,
        }
    }

    /// The same service with other limits on request bodies (and a new receive budget).
    pub fn with_upload_limits(mut self, upload: UploadLimits) -> Self {
        self.upload = upload;
        self.receiving = ReceiveBudget::new(upload.receive_budget_bytes);
        self.with_new_metrics()
    }

    /// The same service with other limits on connections.
    pub fn with_connection_limits(mut self, connections: ConnectionLimits) -> Self {
        self.connections = connections;
        self.with_new_metrics()
    }

    fn with_new_metrics(mut self) -> Self {
        let (w, q) = self.pool;
        self.metrics = Arc::new(Metrics::new(w, q, self.connections.max_connections, self.receiving.clone()));
        self
    }

    /// Whether a render could be admitted now (a worker or a queue place is free).
    pub fn can_admit(&self) -> bool {
        self.admitted.available_permits() > 0
    }

    /// The same service, keeping to answer 503 for `drain` after a shutdown signal before it
    /// stops accepting connections.
    pub fn with_drain(mut self, drain: Duration) -> Self {
        self.drain = drain;
        self
    }

    /// The shutting-down flag ([`Shutdown::begin`] starts refusing new work).
    pub fn shutdown(&self) -> &Shutdown {
        &self.shutdown
    }
}

/// The service's routes.
pub fn app(state: AppState) -> Router {
    let body_limit = state.upload.max_body_bytes;
    let router = Router::new()
        .merge(preview::routes())
        .route("/healthz", get(healthz))
        .route("/readyz", get(readyz))
        .route("/metrics", get(metrics::metrics))
        .route("/openapi.json", get(openapi::openapi_json))
        .route("/v1/scene/default", get(default_scene))
        .route("/v1/schema", get(schema))
        .route("/v1/validate", post(validate))
        .route("/v1/render", post(render::render))
        .layer(DefaultBodyLimit::max(body_limit))
        .with_state(state.clone());
    // Outermost: every route, whoever added it, is gated, counted and logged.
    router.layer(axum::middleware::from_fn_with_state(state, metrics::observe))
}

/// Serves [`app`] on `addr` until SIGTERM or ctrl-c, logging the URL on one line (stdout), then
/// shuts down gracefully ([`shutdown`]).
pub async fn serve(addr: SocketAddr, state: AppState) -> std::io::Result<()> {
    let listener = tokio::net::TcpListener::bind(addr).await?;
    tracing::info!(
        target: "tessel",
        "at most {} connections; header timeout {:?}, idle timeout {:?}; bodies within {} bytes at once, \
         each byte due within {:?} and {} B/s on average",
        state.connections.max_connections,
        state.connections.header_timeout,
        state.connections.idle_timeout,
        state.upload.receive_budget_bytes,
        state.upload.body_rate.timeout,
        state.upload.body_rate.min_rate,
    );
    println!("tessel: serving on http://{}", listener.local_addr()?);
    shutdown::serve_until(listener, state, shutdown::signal()).await
}

fn json_response(body: Vec<u8>) -> Response {
    ([(header::CONTENT_TYPE, HeaderValue::from_static("application/json"))], body).into_response()
}

/// `GET /healthz`: `ok` while the service takes work (503 once it shuts down).
#[utoipa::path(
    get,
    path = "/healthz",
    tag = "operations",
    summary = "Health",
    description = "`200 ok` while the service can take work; 503 (problem document) once it is shutting down, \
        so a load balancer stops sending to it.",
    responses(
        (status = 200, description = "The service takes work", content_type = "text/plain", body = String, example = "ok"),
        (status = 503, description = "Shutting down", content_type = "application/problem+json", body = Problem),
    )
)]
async fn healthz() -> &'static str {
    "ok"
}

/// `GET /readyz`: `ready` while a render can be admitted; 503 while the queue is full (and,
/// from the shutdown gate in [`metrics::observe`], once the service is shutting down).
#[utoipa::path(
    get,
    path = "/readyz",
    tag = "operations",
    summary = "Readiness",
    description = "For load balancers: `200 ready` while a render can be admitted; 503 (problem document, \
        `Retry-After`) while every worker is busy and the queue is full, or once the service is shutting \
        down. `/healthz` stays liveness: it fails only once the service shuts down.",
    responses(
        (status = 200, description = "A render can be admitted", content_type = "text/plain", body = String, example = "ready"),
        (status = 503, description = "The queue is full, or the service is shutting down", content_type = "application/problem+json", body = Problem,
            headers(("Retry-After" = u32, description = "Seconds to wait (queue full)"))),
    )
)]
async fn readyz(State(state): State<AppState>) -> Response {
    if state.can_admit() { "ready".into_response() } else { Problem::not_ready(1).into_response() }
}

/// `GET /v1/scene/default`.
#[utoipa::path(
    get,
    path = "/v1/scene/default",
    tag = "scenes",
    summary = "The embedded default scene",
    description = "The scene `tessel default-scene` prints; its maps and models (`Duck.glb`, `badge.png`) are \
        available to every render under their names, so it renders as it is sent.",
    responses((status = 200, description = "The default scene", body = openapi::SceneDocument))
)]
async fn default_scene() -> Response {
    json_response(crate::defaults::DEFAULT_SCENE.as_bytes().to_vec())
}

/// `GET /v1/schema`.
#[utoipa::path(
    get,
    path = "/v1/schema",
    tag = "scenes",
    summary = "The scene format's JSON Schema",
    description = "The JSON Schema (2020-12) of the scene document, as `tessel schema` prints it.",
    responses((status = 200, description = "The JSON Schema", body = serde_json::Value))
)]
async fn schema() -> Response {
    json_response(serde_json::to_vec_pretty(&scene::json_schema()).unwrap_or_default())
}

/// `POST /v1/validate`.
#[utoipa::path(
    post,
    path = "/v1/validate",
    tag = "scenes",
    summary = "Validate a scene and its uploads",
    description = "The same body as `POST /v1/render`. Checks the scene and that every map and model it uses \
        was uploaded; answers the first problem.",
    request_body(
        description = "The scene as JSON, or multipart: a part `scene` and one part per upload",
        content(
            (openapi::SceneDocument = "application/json"),
            (openapi::RenderUpload = "multipart/form-data"),
        )
    ),
    responses(
        (status = 200, description = "The scene is valid", body = openapi::ValidateOk),
        (status = 400, description = "Not JSON, not multipart, or a bad part", content_type = "application/problem+json", body = Problem),
        (status = 408, description = "The body did not arrive in time (each byte within the body timeout of the one before, and the minimum rate on average); the connection is closed", content_type = "application/problem+json", body = Problem),
        (status = 404, description = "A map or model the scene uses was not uploaded", content_type = "application/problem+json", body = Problem),
        (status = 413, description = "The body or a part over its limit", content_type = "application/problem+json", body = Problem),
        (status = 422, description = "The scene is invalid or over a limit", content_type = "application/problem+json", body = Problem),
        (status = 503, description = "Shutting down, or the bodies being received at once are at their budget (`Retry-After`)", content_type = "application/problem+json", body = Problem),
    )
)]
async fn validate(State(state): State<AppState>, req: Request) -> Result<Response, Problem> {
    let mut body = upload::read_body(req, &state).await?;
    let s = scene::parse_with(&body.scene, &state.limits)?;
    upload::with_defaults(&state, &mut body.assets);
    let problems = tessel_core::passes::prepare::problems(&s, &body.assets, &state.limits).into_iter();
    // The models' own problems that show without decoding them (a required extension it lacks).
    let mut problems =
        problems.chain(tessel_core::passes::prepare::model_problems(&s, &body.assets, &state.limits));
    if let Some(e) = problems.next() {
        return Err(e.into());
    }
    Ok(json_response(br#"{"ok":true}"#.to_vec()))
}
