//! Graceful shutdown: on SIGTERM or ctrl-c the service
//!
//! 1. marks itself shutting down: every new request but `GET /metrics` is answered 503 (so
//!    `/healthz` and `/readyz` fail and a load balancer stops sending), renders waiting in the
//!    queue are answered 503 at once, and so are requests whose body is still being received
//!    (their connection is closed); the renders running go on;
//! 2. keeps accepting for the drain period (`--drain-secs`, default 0), so that a load balancer
//!    that still sends meanwhile gets a 503 rather than a refused connection;
//! 3. stops accepting, closes idle connections at once, and lets every request in flight finish
//!    (a running render ends within its time budget; a request head still arriving, within the
//!    header timeout), closing each connection after its answer;
//! 4. returns once every connection is closed, at the latest [`GRACE`] past the drain and the
//!    render time budget after the signal.

use std::future::Future;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use tokio::net::TcpListener;
use tokio::sync::Notify;

use super::{AppState, app};

/// How long past the render time budget (and the drain) shutdown waits for connections.
pub const GRACE: Duration = Duration::from_secs(5);

/// The shared shutting-down flag.
#[derive(Debug, Clone, Default)]
pub struct Shutdown {
    flag: Arc<AtomicBool>,
    started: Arc<Notify>,
}

impl Shutdown {
    /// Marks the service shutting down: new requests are answered 503 from now on.
    pub fn begin(&self) {
        self.flag.store(true, Ordering::SeqCst);
        self.started.notify_waiters();
    }

    /// Whether shutdown has begun.
    pub fn is_shutting_down(&self) -> bool {
        self.flag.load(Ordering::SeqCst)
    }

    /// Resolves once shutdown has begun.
    pub async fn wait(&self) {
        let started = self.started.notified();
        if !self.is_shutting_down() {
            started.await;
        }
    }
}

/// Resolves on SIGTERM or ctrl-c (SIGINT).
pub async fn signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {}
        () = term => {}
    }
}

/// Serves [`app`] on `listener` until `stop` resolves, then shuts down gracefully (see the
/// module documentation). Returns once every in-flight request has been answered.
pub async fn serve_until(
    listener: TcpListener,
    state: AppState,
    stop: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let shutdown = state.shutdown.clone();
    let (drain, budget) = (state.drain, state.limits.render_time);
    let (limits, metrics) = (state.connections, state.metrics.clone());
    let flag = shutdown.clone();
    let server = super::connections::serve_connections(listener, app(state), limits, metrics, async move {
        stop.await;
        flag.begin();
        tracing::info!(target: "tessel", "shutting down: finishing the renders running");
        tokio::time::sleep(drain).await;
    });
    // A connection that never finishes its request must not hold the process forever.
    let deadline = async {
        shutdown.wait().await;
        tokio::time::sleep(drain + budget + GRACE).await;
        tracing::warn!(target: "tessel", "shutdown deadline passed with connections still open");
    };
    tokio::select! {
        () = server => {}
        () = deadline => {}
    }
    Ok(())
}
