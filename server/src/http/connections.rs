//! Connections: the accept loop, the cap on open connections, and the timeouts that close a
//! connection whose client is slow or silent.
//!
//! Each connection is served by hyper's HTTP/1 connection builder (the service speaks HTTP/1.1
//! only), so hyper parses every request; this module only decides when a connection ends:
//!
//! - **At most `--max-connections` are open** (4096 by default, and never more than the
//!   process's `nofile` limit allows, less [`RESERVED_FDS`]: see [`raise_nofile`]). The accept
//!   loop takes a permit before it accepts, so past the cap new connections wait in the
//!   kernel's listen backlog until one closes; the service never runs out of file descriptors.
//! - **Header timeout** (`--header-timeout-secs`, 10 s): a request's line and headers must be
//!   complete this long after the connection became ready for them (it opened, or it answered
//!   the request before). hyper's `header_read_timeout` starts its timer as soon as it waits for
//!   a request head, before the first byte, so it covers a connection that sends nothing too.
//! - **Idle timeout** (`--idle-timeout-secs`, 5 s): a connection that holds no request (nor part
//!   of one) and has moved no byte either way for this long is closed: one that opened and sent
//!   nothing, a kept-alive one between requests, and one whose client stopped reading its
//!   answer. Nothing is lost: it holds no request. With an idle timeout above the header
//!   timeout, the header timeout closes idle connections first.
//! - **Body rate** ([`super::intake`]): enforced where bodies are read; a slow body is answered
//!   408 with `Connection: close`.
//!
//! Each connection closed by a timeout is counted in `tessel_timeouts_total{kind}`: `silent`
//! (it never sent a byte), `idle` (a kept-alive connection that sent nothing more), `header`
//! (part of a header, too slowly) and `body` (see [`super::intake`]).
//!
//! Shutdown: [`serve_connections`] stops accepting when `stop` resolves, then closes every idle
//! connection at once and lets every other one finish the request it is on
//! (hyper's graceful shutdown: no keep-alive after it), returning when all are closed.

use std::convert::Infallible;
use std::io;
use std::pin::Pin;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::Duration;

use axum::Router;
use axum::body::Body;
use axum::extract::Request;
use axum::response::Response;
use hyper::body::Incoming;
use hyper_util::rt::{TokioIo, TokioTimer};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Semaphore, watch};
use tokio::time::Instant;
use tower::ServiceExt as _;

use super::metrics::{Metrics, Timeout};

/// File descriptors kept for everything but connections (the listener, the runtime's epoll and
/// wake-up descriptors, standard streams, the preview's files being read).
pub const RESERVED_FDS: u64 = 64;

/// How connections are bounded (module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConnectionLimits {
    /// Most connections open at once.
    pub max_connections: usize,
    /// Longest wait for a complete request head.
    pub header_timeout: Duration,
    /// Longest a connection may stay open sending nothing while it holds no request.
    pub idle_timeout: Duration,
}

impl Default for ConnectionLimits {
    fn default() -> Self {
        ConnectionLimits {
            max_connections: 4096,
            header_timeout: Duration::from_secs(10),
            idle_timeout: Duration::from_secs(5),
        }
    }
}

/// Raises the soft `nofile` limit to the hard one where the process may, and returns how many
/// connections fit in it: `wanted`, or fewer (with a warning) when the limit is lower than
/// `wanted + RESERVED_FDS`.
pub fn raise_nofile(wanted: usize) -> usize {
    let limit = match rlimit::increase_nofile_limit(u64::MAX) {
        Ok(n) => n,
        Err(e) => {
            tracing::warn!(target: "tessel", "cannot read or raise the open-files limit: {e}");
            return wanted;
        }
    };
    let fit = usize::try_from(limit.saturating_sub(RESERVED_FDS)).unwrap_or(usize::MAX).max(1);
    if fit < wanted {
        tracing::warn!(
            target: "tessel",
            "the open-files limit is {limit}: at most {fit} connections at once, not {wanted} \
             (raise `ulimit -n` to {} or more)",
            wanted as u64 + RESERVED_FDS
        );
        return fit;
    }
    wanted
}

/// What a connection's watchdog knows of it.
#[derive(Debug)]
struct Activity {
    /// Requests being answered (their response body not yet dropped).
    busy: usize,
    /// When the connection last moved a byte either way, or began or ended a request.
    last: Instant,
    /// Whether it has read a byte while it held no request: part of a new request head, which
    /// the header timeout bounds.
    partial: bool,
    /// Requests begun on it.
    requests: u64,
}

impl Activity {
    /// Whether the idle timeout applies now: no request, no partial head.
    fn free(&self) -> bool {
        self.busy == 0 && !self.partial
    }
}

type Shared = Arc<Mutex<Activity>>;

fn lock(a: &Shared) -> std::sync::MutexGuard<'_, Activity> {
    a.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The connection's socket, noting when bytes move.
struct Watched {
    inner: TcpStream,
    activity: Shared,
}

impl Watched {
    fn moved(&self, read: bool) {
        let mut g = lock(&self.activity);
        g.last = Instant::now();
        if read && g.busy == 0 {
            g.partial = true;
        }
    }
}

impl AsyncRead for Watched {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        let r = Pin::new(&mut self.inner).poll_read(cx, buf);
        if buf.filled().len() > before {
            self.moved(true);
        }
        r
    }
}

impl AsyncWrite for Watched {
    fn poll_write(mut self: Pin<&mut Self>, cx: &mut Context<'_>, buf: &[u8]) -> Poll<io::Result<usize>> {
        let r = Pin::new(&mut self.inner).poll_write(cx, buf);
        if matches!(r, Poll::Ready(Ok(n)) if n > 0) {
            self.moved(false);
        }
        r
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let r = Pin::new(&mut self.inner).poll_write_vectored(cx, bufs);
        if matches!(r, Poll::Ready(Ok(n)) if n > 0) {
            self.moved(false);
        }
        r
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }
}

/// Marks its connection busy while it lives: from a request's head until its response body
/// has been handed to hyper whole (or abandoned). The answer's bytes still being written after
/// that keep the connection from being idle as long as they move.
struct Busy(Shared);

impl Busy {
    fn new(a: &Shared) -> Self {
        let mut g = lock(a);
        g.busy += 1;
        g.requests += 1;
        g.partial = false;
        g.last = Instant::now();
        drop(g);
        Busy(a.clone())
    }
}

impl Drop for Busy {
    fn drop(&mut self) {
        let mut g = lock(&self.0);
        g.busy -= 1;
        g.last = Instant::now();
    }
}

/// A response body that keeps its connection [`Busy`] until it is dropped.
struct BusyBody {
    inner: Body,
    _busy: Busy,
}

impl http_body::Body for BusyBody {
    type Data = axum::body::Bytes;
    type Error = axum::Error;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<http_body::Frame<Self::Data>, Self::Error>>> {
        Pin::new(&mut self.inner).poll_frame(cx)
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}

/// Resolves once the connection has been idle for `idle` (it holds no request nor part of one,
/// and has moved no byte since), with whether it never sent a request at all.
async fn idle_for(activity: &Shared, idle: Duration) -> bool {
    loop {
        let (free, last, requests) = {
            let g = lock(activity);
            (g.free(), g.last, g.requests)
        };
        if free && Instant::now() >= last + idle {
            return requests == 0;
        }
        tokio::time::sleep_until(if free { last + idle } else { Instant::now() + idle }).await;
    }
}

/// Accepts connections on `listener` and serves `router` on each until `stop` resolves, then
/// shuts every connection down gracefully (module documentation) and returns once all are
/// closed.
pub async fn serve_connections(
    listener: TcpListener,
    router: Router,
    limits: ConnectionLimits,
    metrics: Arc<Metrics>,
    stop: impl Future<Output = ()>,
) {
    let max = limits.max_connections.clamp(1, Semaphore::MAX_PERMITS);
    let open = Arc::new(Semaphore::new(max));
    let (closing_tx, closing_rx) = watch::channel(false);
    tokio::pin!(stop);
    loop {
        let permit = tokio::select! {
            p = open.clone().acquire_owned() => match p {
                Ok(p) => p,
                Err(_) => break,
            },
            () = &mut stop => break,
        };
        let stream = tokio::select! {
            r = listener.accept() => match r {
                Ok((s, _)) => s,
                Err(e) => {
                    if !is_connection_error(&e) {
                        // Out of descriptors (EMFILE) or memory: wait, then try again.
                        tracing::error!(target: "tessel", "accept error: {e}");
                        tokio::time::sleep(Duration::from_millis(50)).await;
                    }
                    continue;
                }
            },
            () = &mut stop => break,
        };
        let _ = stream.set_nodelay(true);
        let (router, metrics, closing) = (router.clone(), metrics.clone(), closing_rx.clone());
        tokio::spawn(async move {
            serve_one(stream, router, limits, &metrics, closing).await;
            drop(permit);
        });
    }
    drop(listener);
    let _ = closing_tx.send(true);
    // Every connection holds a permit until it closes.
    let _ = open.acquire_many(u32::try_from(max).unwrap_or(u32::MAX)).await;
}

fn is_connection_error(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::ConnectionRefused | io::ErrorKind::ConnectionAborted | io::ErrorKind::ConnectionReset
    )
}

async fn serve_one(
    stream: TcpStream,
    router: Router,
    limits: ConnectionLimits,
    metrics: &Metrics,
    mut closing: watch::Receiver<bool>,
) {
    let _open = metrics.connection_open();
    let activity: Shared =
        Arc::new(Mutex::new(Activity { busy: 0, last: Instant::now(), partial: false, requests: 0 }));
    let io = TokioIo::new(Watched { inner: stream, activity: activity.clone() });
    let svc_activity = activity.clone();
    let service = hyper::service::service_fn(move |req: Request<Incoming>| {
        let busy = Busy::new(&svc_activity);
        let router = router.clone();
        async move {
            let resp = router.oneshot(req.map(Body::new)).await.unwrap_or_else(|e: Infallible| match e {});
            Ok::<Response<BusyBody>, Infallible>(resp.map(|inner| BusyBody { inner, _busy: busy }))
        }
    });
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder.timer(TokioTimer::new()).header_read_timeout(limits.header_timeout).keep_alive(true);
    let conn = builder.serve_connection(io, service);
    tokio::pin!(conn);
    let mut graceful = false;
    loop {
        tokio::select! {
            r = conn.as_mut() => {
                if let Err(e) = r {
                    if e.is_timeout() {
                        let g = lock(&activity);
                        let kind = match (g.partial, g.requests) {
                            (true, _) => Timeout::Header,
                            (false, 0) => Timeout::Silent,
                            (false, _) => Timeout::Idle,
                        };
                        drop(g);
                        metrics.timed_out(kind);
                    } else {
                        tracing::debug!(target: "tessel", "connection error: {e}");
                    }
                }
                return;
            }
            silent = idle_for(&activity, limits.idle_timeout) => {
                metrics.timed_out(if silent { Timeout::Silent } else { Timeout::Idle });
                // Idle: no request is lost by dropping it.
                return;
            }
            _ = closing.wait_for(|c| *c), if !graceful => {
                let untouched = {
                    let g = lock(&activity);
                    g.requests == 0 && g.free()
                };
                if untouched {
                    // It never sent a byte: nothing to finish.
                    return;
                }
                // hyper finishes the request in flight, or the answer it is writing, then
                // closes (at once when it waits for a next request).
                conn.as_mut().graceful_shutdown();
                graceful = true;
            }
        }
    }
}
