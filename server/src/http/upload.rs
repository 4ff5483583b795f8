//! Request bodies: the scene as JSON, or `multipart/form-data` with a part `scene` and one part
//! per uploaded map or model, named as the scene names it.
//!
//! Uploads are streamed: every chunk is counted against its part's limit and the body's limit
//! as it arrives, before it is kept, so an oversize upload is refused after at most one chunk
//! beyond its limit (a declared `Content-Length` over the limit is refused before any byte is
//! read). The body is read within the receive budget and at the minimum rate of [`super::intake`], and
//! stops at once (503) when the service begins shutting down. Each part is kept in one
//! allocation, shrunk to its size. Nothing is
//! written to disk; part names are checked with [`scene::check_asset_name`] and are only ever
//! keys of the in-memory [`Assets`], never paths.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::body::Bytes;
use axum::extract::{FromRequest, Multipart, Request};
use axum::http::{StatusCode, header};
use http_body::Body as _;
use http_body_util::BodyExt as _;
use tessel_core::{Assets, scene};

use super::AppState;
use super::intake::{BodyRate, Outcome, Reservation, Stopped, TimedBody};
use super::metrics::{Rejected, Timeout};

/// Limits on a request body (CONTRACT.md, "Default limits").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UploadLimits {
    /// Largest request body, in bytes (CONTRACT.md: 64 MiB).
    pub max_body_bytes: usize,
    /// Largest single multipart part (the scene or one upload), in bytes.
    pub max_part_bytes: usize,
    /// Most parts in a multipart body (the scene and every upload).
    pub max_parts: usize,
    /// The bytes of all bodies being received at once ([`super::intake::ReceiveBudget`]).
    pub receive_budget_bytes: u64,
    /// How fast a body must arrive ([`BodyRate`]).
    pub body_rate: BodyRate,
}

impl Default for UploadLimits {
    fn default() -> Self {
        UploadLimits {
            max_body_bytes: 64 << 20,
            max_part_bytes: 64 << 20,
            max_parts: 256,
            receive_budget_bytes: 512 << 20,
            body_rate: BodyRate::default(),
        }
    }
}

/// Why a request body was refused (mapped to a status in `problem.rs`).
#[derive(Debug, thiserror::Error)]
pub enum BodyError {
    /// The content type says multipart but the body is not.
    #[error("not a multipart body: {0}")]
    NotMultipart(String),
    /// A part could not be read (malformed multipart).
    #[error("bad multipart part: {0}")]
    BadPart(String),
    /// A part without a name.
    #[error("a multipart part has no name")]
    UnnamedPart,
    /// A part whose name cannot be a map or model name.
    #[error("part name {name:?} is not a usable map name ({why})")]
    BadName {
        /// The part's name.
        name: String,
        /// Why not.
        why: &'static str,
    },
    /// Two parts of one name.
    #[error("part `{0}` is sent twice")]
    DuplicatePart(String),
    /// A multipart body with no `scene` part.
    #[error("the multipart body has no `scene` part")]
    NoScene,
    /// The body is over [`UploadLimits::max_body_bytes`].
    #[error("the request body is over the limit of {limit} bytes")]
    BodyTooLarge {
        /// The limit.
        limit: usize,
    },
    /// One part is over [`UploadLimits::max_part_bytes`].
    #[error("part `{name}` is over the limit of {limit} bytes per part")]
    PartTooLarge {
        /// The part's name.
        name: String,
        /// The limit.
        limit: usize,
    },
    /// More parts than [`UploadLimits::max_parts`].
    #[error("the multipart body has more than {limit} parts")]
    TooManyParts {
        /// The limit.
        limit: usize,
    },
    /// The body could not be read.
    #[error("cannot read the request body: {0}")]
    Read(String),
    /// The body did not keep its rate (408).
    #[error(
        "the request body did not arrive in time: each byte is due within {} s of the one before, \
         and {} bytes a second on average after the first {} s",
        rate.timeout.as_secs_f64(),
        rate.min_rate,
        rate.timeout.as_secs_f64()
    )]
    TimedOut {
        /// The rate it did not keep.
        rate: BodyRate,
    },
    /// The body does not fit the receive budget (503).
    #[error("the service is receiving as many request bodies as it may hold at once")]
    OverBudget,
    /// The service began shutting down while the body was read (503).
    #[error("the service is shutting down")]
    ShuttingDown,
}

/// A request's scene and uploads.
pub(super) struct Body {
    /// The scene document, as sent.
    pub scene: Bytes,
    /// The uploads, by part name.
    pub assets: Assets,
    /// The body's bytes of the receive budget, held until the request is admitted or dropped.
    pub reservation: Arc<Mutex<Reservation>>,
}

/// Reads a JSON or multipart body within `state`'s [`UploadLimits`], its receive budget and its
/// body rate; stops with [`BodyError::ShuttingDown`] when the service begins shutting down.
pub(super) async fn read_body(req: Request, state: &AppState) -> Result<Body, BodyError> {
    let limits = state.upload;
    // hyper knows a declared length exactly (and has refused a malformed one).
    let declared = req.body().size_hint().exact();
    if declared.is_some_and(|n| n > limits.max_body_bytes as u64) {
        discard_body(req).await;
        return Err(BodyError::BodyTooLarge { limit: limits.max_body_bytes });
    }
    let Some(reservation) = state.receiving.reserve(declared.unwrap_or(0)) else {
        state.metrics.rejected(Rejected::ReceiveBudget);
        discard_body(req).await;
        return Err(BodyError::OverBudget);
    };
    let reservation = Arc::new(Mutex::new(reservation));
    let outcome = Outcome::default();
    // A body of unknown length grows its reservation as it comes.
    let growing = declared.is_none().then(|| reservation.clone());
    let req =
        req.map(|b| axum::body::Body::new(TimedBody::new(b, limits.body_rate, growing, outcome.clone())));
    let read = tokio::select! {
        r = read_parts(req, state, declared) => r,
        () = state.shutdown.wait() => {
            state.metrics.rejected(Rejected::ShuttingDown);
            Err(BodyError::ShuttingDown)
        }
    };
    // The body's own verdict first: the extractors wrap its errors.
    match outcome.get() {
        Stopped::TimedOut => {
            state.metrics.timed_out(Timeout::Body);
            Err(BodyError::TimedOut { rate: limits.body_rate })
        }
        Stopped::OverBudget => {
            state.metrics.rejected(Rejected::ReceiveBudget);
            Err(BodyError::OverBudget)
        }
        Stopped::No => read.map(|(scene, assets)| Body { scene, assets, reservation }),
    }
}

async fn read_parts(
    req: Request,
    state: &AppState,
    declared: Option<u64>,
) -> Result<(Bytes, Assets), BodyError> {
    let limits = state.upload;
    let ct = req.headers().get(header::CONTENT_TYPE).and_then(|v| v.to_str().ok()).unwrap_or("");
    if !ct.trim_start().to_ascii_lowercase().starts_with("multipart/") {
        // The whole body is the scene, refused once it grows past the limit.
        let mut scene = Vec::with_capacity(declared.map_or(0, |n| n as usize));
        let mut body = req.into_body();
        while let Some(frame) = body.frame().await {
            let frame = frame.map_err(|e| BodyError::Read(e.to_string()))?;
            if let Ok(data) = frame.into_data() {
                if scene.len() + data.len() > limits.max_body_bytes {
                    return Err(BodyError::BodyTooLarge { limit: limits.max_body_bytes });
                }
                scene.extend_from_slice(&data);
            }
        }
        return Ok((Bytes::from(scene), Assets::new()));
    }
    let mut mp =
        Multipart::from_request(req, state).await.map_err(|e| BodyError::NotMultipart(e.body_text()))?;
    let multipart_error = |e: axum::extract::multipart::MultipartError| {
        if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
            BodyError::BodyTooLarge { limit: limits.max_body_bytes }
        } else {
            BodyError::BadPart(e.body_text())
        }
    };
    let (mut scene, mut assets, mut total, mut parts) = (None, Assets::new(), 0usize, 0usize);
    while let Some(mut field) = mp.next_field().await.map_err(multipart_error)? {
        parts += 1;
        if parts > limits.max_parts {
            return Err(BodyError::TooManyParts { limit: limits.max_parts });
        }
        let name = field.name().unwrap_or("").to_owned();
        if name.is_empty() {
            return Err(BodyError::UnnamedPart);
        }
        if name != "scene" {
            scene::check_asset_name(&name).map_err(|why| BodyError::BadName { name: name.clone(), why })?;
        }
        if (name == "scene" && scene.is_some()) || assets.get(&name).is_some() {
            return Err(BodyError::DuplicatePart(name));
        }
        // Room for the rest of a declared body (capped by the part limit), so that a large
        // part is one allocation that never moves, then shrunk to its size: growing by
        // doubling instead leaves every smaller copy behind in the allocator's arenas.
        let room = declared.map_or(0, |n| (n as usize).saturating_sub(total).min(limits.max_part_bytes));
        let mut bytes = Vec::with_capacity(room);
        while let Some(chunk) = field.chunk().await.map_err(multipart_error)? {
            total += chunk.len();
            if total > limits.max_body_bytes {
                return Err(BodyError::BodyTooLarge { limit: limits.max_body_bytes });
            }
            if bytes.len() + chunk.len() > limits.max_part_bytes {
                return Err(BodyError::PartTooLarge { name, limit: limits.max_part_bytes });
            }
            bytes.extend_from_slice(&chunk);
        }
        bytes.shrink_to_fit();
        if name == "scene" {
            scene = Some(Bytes::from(bytes));
        } else {
            assets.insert(name, bytes);
        }
    }
    let scene = scene.ok_or(BodyError::NoScene)?;
    Ok((scene, assets))
}

/// Most of a refused request's body read and discarded before the refusal is sent.
pub const DISCARD_BYTES: usize = 1 << 20;
/// Longest a refused request's body is read before the refusal is sent.
pub const DISCARD_WAIT: Duration = Duration::from_secs(1);

/// Reads and drops what a refused request is still sending (at most [`DISCARD_BYTES`], for at
/// most [`DISCARD_WAIT`]), so that a client still writing its body reads the refusal (429,
/// 503) instead of a reset connection. Nothing is kept. A client that sent
/// `Expect: 100-continue` has sent no body yet and is answered at once.
pub(super) async fn discard_body(req: Request) {
    let expects =
        req.headers().get(header::EXPECT).is_some_and(|v| v.as_bytes().eq_ignore_ascii_case(b"100-continue"));
    if expects {
        return;
    }
    let mut body = req.into_body();
    let _ = tokio::time::timeout(DISCARD_WAIT, async move {
        let mut seen = 0usize;
        while let Some(Ok(frame)) = body.frame().await {
            seen += frame.data_ref().map_or(0, |d| d.len());
            if seen > DISCARD_BYTES {
                break;
            }
        }
    })
    .await;
}

/// Adds the embedded default scene's assets (`Duck.glb`, `badge.png`) under their names, unless
/// the request uploaded a file of that name: the default scene renders as it is sent.
pub(super) fn with_defaults(state: &AppState, assets: &mut Assets) {
    for name in state.default_assets.names() {
        if assets.get(name).is_none()
            && let Some(bytes) = state.default_assets.get(name)
        {
            assets.insert(name.to_owned(), bytes.to_vec());
        }
    }
}

/// A warning for every upload the scene does not use: it is ignored (never decoded). Used are
/// the maps and models the scene names, and the buffers and images that the `.gltf` models it
/// uses name by relative URI.
pub(super) fn unused_uploads(s: &scene::Scene, assets: &Assets) -> Vec<String> {
    let mut used: Vec<String> =
        s.used_map_names().into_iter().chain(s.used_model_names()).map(|(name, _)| name).collect();
    let mut i = 0;
    while i < used.len() {
        if used[i].to_ascii_lowercase().ends_with(".gltf")
            && let Some(bytes) = assets.get(&used[i])
        {
            for uri in crate::files::gltf_relative_uris(bytes) {
                if !used.contains(&uri) {
                    used.push(uri);
                }
            }
        }
        i += 1;
    }
    assets
        .names()
        .filter(|n| !used.iter().any(|u| u == n))
        .map(|n| format!("upload `{n}` is not used by the scene and was ignored"))
        .collect()
}
