//! What the service tells its operator: `GET /metrics` (Prometheus text format 0.0.4) and one
//! log line per request (`tracing`, target `tessel::request`).
//!
//! Metrics (every name starts `tessel_`):
//!
//! | metric | type | what |
//! |---|---|---|
//! | `tessel_http_requests_total{method,route,status}` | counter | answered requests; `route` is the route's pattern (`unmatched` for none), status `499` when the client went away first |
//! | `tessel_render_seconds` | histogram | time on a worker per render (prepare + render), whatever its outcome |
//! | `tessel_queue_depth` | gauge | renders admitted (their body read) and waiting for a worker |
//! | `tessel_renders_running` | gauge | renders on a worker |
//! | `tessel_rejected_requests_total{reason}` | counter | requests refused: `queue_full` (429), `shutting_down` (503), `receive_budget` (503: their body does not fit the receive budget) |
//! | `tessel_render_workers`, `tessel_queue_capacity` | gauge | the configured pool and queue |
//! | `tessel_connections_open` | gauge | open client connections |
//! | `tessel_max_connections` | gauge | the cap on open connections |
//! | `tessel_receiving_bytes` | gauge | bytes of the receive budget held by bodies being received |
//! | `tessel_receive_budget_bytes` | gauge | the receive budget |
//! | `tessel_timeouts_total{kind}` | counter | connections closed by a timeout: `silent` (sent nothing), `idle` (kept alive, sent nothing more), `header`, `body` (408) |
//!
//! [`observe`] is the outermost middleware: it times every request, counts it, logs it, and
//! while the service shuts down answers every route but `/metrics` with 503 itself.

use std::sync::Arc;
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::http::{HeaderValue, Method, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{Histogram, exponential_buckets};
use prometheus_client::registry::Registry;

use super::AppState;
use super::intake::ReceiveBudget;
use super::problem::Problem;

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct RequestLabels {
    method: String,
    route: String,
    status: u16,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct RejectLabels {
    reason: String,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct TimeoutLabels {
    kind: String,
}

/// Why a request was refused at admission.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejected {
    /// Every worker busy and the queue full (429).
    QueueFull,
    /// The service is shutting down (503).
    ShuttingDown,
    /// The body does not fit the receive budget (503).
    ReceiveBudget,
}

impl Rejected {
    const ALL: [Rejected; 3] = [Rejected::QueueFull, Rejected::ShuttingDown, Rejected::ReceiveBudget];

    fn label(self) -> &'static str {
        match self {
            Rejected::QueueFull => "queue_full",
            Rejected::ShuttingDown => "shutting_down",
            Rejected::ReceiveBudget => "receive_budget",
        }
    }
}

/// Which timeout closed a connection (`connections.rs`, `intake.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timeout {
    /// A connection that never sent a byte.
    Silent,
    /// A kept-alive connection that sent no byte of another request.
    Idle,
    /// A request head that did not arrive in time.
    Header,
    /// A request body that did not keep its rate (408).
    Body,
}

impl Timeout {
    const ALL: [Timeout; 4] = [Timeout::Silent, Timeout::Idle, Timeout::Header, Timeout::Body];

    fn label(self) -> &'static str {
        match self {
            Timeout::Silent => "silent",
            Timeout::Idle => "idle",
            Timeout::Header => "header",
            Timeout::Body => "body",
        }
    }
}

/// The pixels a response carries, set by the render route (0 for every other answer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderedPixels(pub u64);

/// The service's metrics and their registry.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    requests: Family<RequestLabels, Counter>,
    rejected: Family<RejectLabels, Counter>,
    render_seconds: Histogram,
    queue_depth: Gauge,
    running: Gauge,
    connections: Gauge,
    timeouts: Family<TimeoutLabels, Counter>,
    receiving: Arc<ReceiveBudget>,
    /// Read from `receiving` at each scrape.
    receiving_bytes: Gauge,
}

impl Metrics {
    /// Metrics for a pool of `workers` with `queue` places, `max_connections` connections and
    /// a receive budget read from `receiving`.
    pub fn new(workers: usize, queue: usize, max_connections: usize, receiving: Arc<ReceiveBudget>) -> Self {
        let mut registry = Registry::with_prefix("tessel");
        let requests = Family::<RequestLabels, Counter>::default();
        registry.register("http_requests", "Answered HTTP requests by route and status", requests.clone());
        let rejected = Family::<RejectLabels, Counter>::default();
        registry.register("rejected_requests", "Requests refused at admission, by reason", rejected.clone());
        for why in Rejected::ALL {
            // Every series exists from the start, at 0.
            let _ = rejected.get_or_create(&RejectLabels { reason: why.label().to_owned() });
        }
        // 5 ms to 41 s: the time budget (30 s by default) falls in the last bucket.
        let render_seconds = Histogram::new(exponential_buckets(0.005, 2.0, 14));
        registry.register(
            "render_seconds",
            "Seconds per render on a worker (prepare and render)",
            render_seconds.clone(),
        );
        let queue_depth = Gauge::default();
        registry.register("queue_depth", "Renders admitted and waiting for a worker", queue_depth.clone());
        let running = Gauge::default();
        registry.register("renders_running", "Renders on a worker", running.clone());
        let w: Gauge = Gauge::default();
        w.set(workers as i64);
        registry.register("render_workers", "Renders that may run at once", w);
        let q: Gauge = Gauge::default();
        q.set(queue as i64);
        registry.register("queue_capacity", "Renders that may wait beyond the running ones", q);
        let connections = Gauge::default();
        registry.register("connections_open", "Open client connections", connections.clone());
        let m: Gauge = Gauge::default();
        m.set(i64::try_from(max_connections).unwrap_or(i64::MAX));
        registry.register("max_connections", "The cap on open client connections", m);
        let receiving_bytes = Gauge::default();
        registry.register(
            "receiving_bytes",
            "Bytes of the receive budget held by request bodies being received",
            receiving_bytes.clone(),
        );
        let b: Gauge = Gauge::default();
        b.set(i64::try_from(receiving.budget()).unwrap_or(i64::MAX));
        registry.register("receive_budget_bytes", "Bytes that request bodies may hold while received", b);
        let timeouts = Family::<TimeoutLabels, Counter>::default();
        registry.register("timeouts", "Connections closed by a timeout, by kind", timeouts.clone());
        for kind in Timeout::ALL {
            let _ = timeouts.get_or_create(&TimeoutLabels { kind: kind.label().to_owned() });
        }
        Metrics {
            registry,
            requests,
            rejected,
            render_seconds,
            queue_depth,
            running,
            connections,
            timeouts,
            receiving,
            receiving_bytes,
        }
    }

    /// Counts a refusal at admission.
    pub fn rejected(&self, why: Rejected) {
        self.rejected.get_or_create(&RejectLabels { reason: why.label().to_owned() }).inc();
    }

    /// Counts a connection closed (or a body cut, 408) by a timeout.
    pub fn timed_out(&self, kind: Timeout) {
        self.timeouts.get_or_create(&TimeoutLabels { kind: kind.label().to_owned() }).inc();
    }

    /// Counts a connection as open until the guard is dropped.
    pub fn connection_open(&self) -> GaugeGuard {
        GaugeGuard::new(&self.connections)
    }

    /// Records one render's time on a worker.
    pub fn observe_render(&self, seconds: f64) {
        self.render_seconds.observe(seconds);
    }

    /// Counts a render as queued until the guard is dropped.
    pub fn queued(&self) -> GaugeGuard {
        GaugeGuard::new(&self.queue_depth)
    }

    /// Counts a render as running until the guard is dropped.
    pub fn running(&self) -> GaugeGuard {
        GaugeGuard::new(&self.running)
    }

    fn count(&self, method: &Method, route: &str, status: u16) {
        let labels = RequestLabels { method: method.as_str().to_owned(), route: route.to_owned(), status };
        self.requests.get_or_create(&labels).inc();
    }

    /// The Prometheus text exposition.
    pub fn encode(&self) -> String {
        self.receiving_bytes.set(i64::try_from(self.receiving.used()).unwrap_or(i64::MAX));
        let mut out = String::new();
        // Writing into a String cannot fail.
        let _ = prometheus_client::encoding::prometheus_text::encode(&mut out, &self.registry);
        out
    }
}

/// Holds a gauge one higher while it lives.
#[derive(Debug)]
pub struct GaugeGuard(Gauge);

impl GaugeGuard {
    fn new(g: &Gauge) -> Self {
        g.inc();
        GaugeGuard(g.clone())
    }
}

impl Drop for GaugeGuard {
    fn drop(&mut self) {
        self.0.dec();
    }
}

/// `GET /metrics`.
#[utoipa::path(
    get,
    path = "/metrics",
    tag = "operations",
    summary = "Prometheus metrics",
    description = "Prometheus text format 0.0.4: `tessel_http_requests_total{method,route,status}`, \
        `tessel_render_seconds` (histogram), `tessel_queue_depth`, `tessel_renders_running`, \
        `tessel_rejected_requests_total{reason}`, `tessel_render_workers`, `tessel_queue_capacity`, \
        `tessel_connections_open`, `tessel_max_connections`, `tessel_receiving_bytes`, \
        `tessel_receive_budget_bytes`, `tessel_timeouts_total{kind}`. Answered while the service shuts down too.",
    responses((status = 200, description = "The metrics", content_type = "text/plain; version=0.0.4", body = String))
)]
pub(super) async fn metrics(State(state): State<AppState>) -> Response {
    let ct = HeaderValue::from_static(prometheus_client::encoding::prometheus_text::CONTENT_TYPE);
    ([(header::CONTENT_TYPE, ct)], state.metrics.encode()).into_response()
}

/// Logs and counts a request if its future is dropped before it answers (the client went away).
struct Unanswered<'a> {
    state: &'a AppState,
    method: &'a Method,
    route: &'a str,
    start: Instant,
    answered: bool,
}

impl Drop for Unanswered<'_> {
    fn drop(&mut self) {
        if !self.answered {
            // nginx's "client closed request".
            self.state.metrics.count(self.method, self.route, 499);
            log(self.method, self.route, 499, self.start, 0);
        }
    }
}

fn log(method: &Method, route: &str, status: u16, start: Instant, pixels: u64) {
    let ms = start.elapsed().as_secs_f64() * 1e3;
    tracing::info!(target: "tessel::request", %method, %route, status, ms = format_args!("{ms:.1}"), pixels);
}

/// The outermost middleware: the shutdown gate, the request counter and the request log.
pub(super) async fn observe(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let start = Instant::now();
    let method = req.method().clone();
    let route = req.extensions().get::<MatchedPath>().map_or("unmatched", |p| p.as_str()).to_owned();
    let mut pending = Unanswered { state: &state, method: &method, route: &route, start, answered: false };
    let response = if state.shutdown.is_shutting_down() && route != "/metrics" {
        state.metrics.rejected(Rejected::ShuttingDown);
        super::upload::discard_body(req).await;
        Problem::shutting_down().into_response()
    } else {
        next.run(req).await
    };
    pending.answered = true;
    let status = response.status().as_u16();
    let pixels = response.extensions().get::<RenderedPixels>().map_or(0, |p| p.0);
    state.metrics.count(&method, &route, status);
    log(&method, &route, status, start, pixels);
    response
}
