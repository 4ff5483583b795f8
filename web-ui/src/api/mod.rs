//! The service's client: one request at a time per [`Pending`], natively over a plain TCP socket
//! ([`native`]) and in the browser through `fetch` ([`web`]).
//!
//! Dropping a [`Pending`] cancels its request for real: natively the socket is closed, in the
//! browser the fetch is aborted. Either way the service sees its client go away and stops the
//! render (server/src/http/mod.rs, `CancelOnDrop`), freeing its worker.

pub mod answer;
#[cfg(not(target_arch = "wasm32"))]
mod native;
#[cfg(target_arch = "wasm32")]
mod web;

use std::fmt;
use std::sync::{Arc, Mutex};

pub use answer::{Answer, ImageData, Output, OutputKind, PassTime};

/// Where the service is, e.g. `http://127.0.0.1:8080` (no trailing slash). In the browser an
/// empty base means the page's own origin.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Service {
    /// The URL the routes are appended to.
    pub base: String,
}

impl Service {
    /// The service at `base`, trailing slashes removed.
    pub fn new(base: impl Into<String>) -> Self {
        Service { base: base.into().trim_end_matches('/').to_owned() }
    }

    /// The full URL of `route` (which starts with `/`).
    pub fn url(&self, route: &str) -> String {
        format!("{}{route}", self.base)
    }
}

/// A map or model to upload with the scene, sent as a multipart part named `name`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Upload {
    /// The name the scene uses for it (the file's name).
    pub name: String,
    /// Its bytes, as read from the file.
    pub bytes: Arc<Vec<u8>>,
}

/// A request body.
#[derive(Clone, Debug)]
pub enum Body {
    /// No body (GET).
    Empty,
    /// The scene alone, as `application/json`.
    Json(String),
    /// `multipart/form-data`: a part `scene` and one part per upload, named by its file name.
    Multipart { scene: String, uploads: Vec<Upload> },
}

impl Body {
    /// The scene with its uploads: JSON alone when there are none, multipart otherwise.
    pub fn scene(scene: &str, uploads: &[Upload]) -> Self {
        if uploads.is_empty() {
            Body::Json(scene.to_owned())
        } else {
            Body::Multipart { scene: scene.to_owned(), uploads: uploads.to_vec() }
        }
    }
}

/// One request.
#[derive(Clone, Debug)]
pub struct Request {
    /// `GET` or `POST`.
    pub method: &'static str,
    /// The full URL.
    pub url: String,
    /// The `Accept` header.
    pub accept: &'static str,
    /// The body.
    pub body: Body,
}

/// A response as received: status, headers (names lower-case) and body.
#[derive(Clone, Debug, Default)]
pub struct Response {
    /// The HTTP status.
    pub status: u16,
    /// Header names (lower-case) and values, in the order received.
    pub headers: Vec<(String, String)>,
    /// The body bytes.
    pub body: Vec<u8>,
}

impl Response {
    /// The first header named `name` (lower-case).
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_str())
    }
}

/// The service's `application/problem+json` document (RFC 9457).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Problem {
    /// The HTTP status.
    pub status: u16,
    /// A short summary of the kind of problem.
    pub title: String,
    /// What went wrong for this request.
    pub detail: String,
    /// The JSON pointer of the offending scene field, when there is one.
    pub pointer: Option<String>,
}

/// Why a request gave no usable answer. Every variant reads as a sentence.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ApiError {
    /// The service could not be reached, or the connection broke.
    Network { url: String, why: String },
    /// The service answered an error status (4xx/5xx), with its problem document when it sent one.
    Status { status: u16, problem: Option<Problem>, body: String },
    /// The answer was not what the route promises.
    BadAnswer(String),
}

impl ApiError {
    /// The scene field the error is about, when the service named one.
    pub fn pointer(&self) -> Option<&str> {
        match self {
            ApiError::Status { problem: Some(p), .. } => p.pointer.as_deref(),
            _ => None,
        }
    }

    /// A short heading for the message.
    pub fn title(&self) -> String {
        match self {
            ApiError::Network { .. } => "The service cannot be reached".to_owned(),
            ApiError::Status { status, problem: Some(p), .. } => format!("{status} {}", p.title),
            ApiError::Status { status, .. } => format!("{status} {}", status_reason(*status)),
            ApiError::BadAnswer(_) => "The service's answer could not be read".to_owned(),
        }
    }

    /// The details.
    pub fn detail(&self) -> String {
        match self {
            ApiError::Network { url, why } => {
                format!("{url}: {why}. Is the service running (`cargo run --release`, or `tessel serve`)?")
            }
            ApiError::Status { problem: Some(p), .. } => p.detail.clone(),
            ApiError::Status { body, .. } if body.trim().is_empty() => {
                "(no details in the answer)".to_owned()
            }
            ApiError::Status { body, .. } => body.chars().take(600).collect(),
            ApiError::BadAnswer(why) => why.clone(),
        }
    }
}

impl fmt::Display for ApiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.title(), self.detail())?;
        if let Some(p) = self.pointer() {
            write!(f, " (at {p})")?;
        }
        Ok(())
    }
}

fn status_reason(status: u16) -> &'static str {
    match status {
        400 => "Bad request",
        404 => "Not found",
        413 => "Payload too large",
        415 => "Unsupported media type",
        422 => "Unprocessable",
        429 => "Too many requests",
        500 => "Internal server error",
        502 => "Bad gateway",
        503 => "Service unavailable",
        504 => "Gateway timeout",
        s if s >= 500 => "Server error",
        _ => "Error",
    }
}

/// Turns an error status into [`ApiError::Status`], reading the problem document if there is one.
pub fn check_status(resp: Response) -> Result<Response, ApiError> {
    if (200..300).contains(&resp.status) {
        return Ok(resp);
    }
    let problem = serde_json::from_slice::<serde_json::Value>(&resp.body).ok().and_then(|v| {
        let title = v.get("title")?.as_str()?.to_owned();
        Some(Problem {
            status: v.get("status").and_then(|s| s.as_u64()).map_or(resp.status, |s| s as u16),
            title,
            detail: v.get("detail").and_then(|d| d.as_str()).unwrap_or("").to_owned(),
            pointer: v.get("pointer").and_then(|p| p.as_str()).map(str::to_owned),
        })
    });
    Err(ApiError::Status {
        status: resp.status,
        problem,
        body: String::from_utf8_lossy(&resp.body).into_owned(),
    })
}

/// Where a request's result lands, shared with the thread or task doing it.
type Slot<T> = Arc<Mutex<Option<Result<T, ApiError>>>>;

/// A request in flight. [`Pending::poll`] takes its result once it arrived; dropping it cancels
/// the request (the connection is closed or the fetch aborted).
pub struct Pending<T> {
    slot: Slot<T>,
    started: web_time::Instant,
    _cancel: Cancel,
}

impl<T: Send + 'static> Pending<T> {
    /// Sends `req`; `then` turns the response into the result (on the request's thread natively).
    /// `wake` is called once the result is in (to repaint the UI).
    pub fn send(
        req: Request,
        then: impl FnOnce(Response) -> Result<T, ApiError> + Send + 'static,
        wake: impl Fn() + Send + 'static,
    ) -> Self {
        let slot: Slot<T> = Arc::new(Mutex::new(None));
        let out = slot.clone();
        let done = move |r: Result<Response, ApiError>| {
            let result = r.and_then(check_status).and_then(then);
            if let Ok(mut s) = out.lock() {
                *s = Some(result);
            }
            wake();
        };
        let cancel = transport(req, done);
        Pending { slot, started: web_time::Instant::now(), _cancel: cancel }
    }

    /// The result, once (and only once) it arrived.
    pub fn poll(&mut self) -> Option<Result<T, ApiError>> {
        self.slot.lock().ok().and_then(|mut s| s.take())
    }

    /// Time since the request was sent.
    pub fn elapsed(&self) -> std::time::Duration {
        self.started.elapsed()
    }
}

#[cfg(not(target_arch = "wasm32"))]
use native::{Cancel, transport};
#[cfg(target_arch = "wasm32")]
use web::{Cancel, transport};

/// The multipart body for `scene` and `uploads`, with its content type (native only: the
/// browser builds its own from a `FormData`).
pub fn multipart(scene: &str, uploads: &[Upload]) -> (String, Vec<u8>) {
    let boundary = format!("tessel-preview-{:016x}", boundary_seed(scene, uploads));
    let mut body = Vec::new();
    let mut part = |name: &str, filename: Option<&str>, ct: &str, bytes: &[u8]| {
        body.extend_from_slice(format!("--{boundary}\r\n").as_bytes());
        let quoted = name.replace(['"', '\r', '\n'], "_");
        match filename {
            Some(_) => body.extend_from_slice(
                format!("Content-Disposition: form-data; name=\"{quoted}\"; filename=\"{quoted}\"\r\n")
                    .as_bytes(),
            ),
            None => body.extend_from_slice(
                format!("Content-Disposition: form-data; name=\"{quoted}\"\r\n").as_bytes(),
            ),
        }
        body.extend_from_slice(format!("Content-Type: {ct}\r\n\r\n").as_bytes());
        body.extend_from_slice(bytes);
        body.extend_from_slice(b"\r\n");
    };
    part("scene", None, "application/json", scene.as_bytes());
    for u in uploads {
        part(&u.name, Some(&u.name), "application/octet-stream", &u.bytes);
    }
    body.extend_from_slice(format!("--{boundary}--\r\n").as_bytes());
    (format!("multipart/form-data; boundary={boundary}"), body)
}

/// A boundary that does not occur in the parts: a hash of their contents, re-drawn on collision.
fn boundary_seed(scene: &str, uploads: &[Upload]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut seed = 0x7e55e1u64;
    loop {
        let mut h = std::collections::hash_map::DefaultHasher::new();
        (seed, scene.len(), uploads.len()).hash(&mut h);
        let v = h.finish();
        let needle = format!("tessel-preview-{v:016x}");
        let collides = scene.contains(&needle)
            || uploads.iter().any(|u| u.bytes.windows(needle.len()).any(|w| w == needle.as_bytes()));
        if !collides {
            return v;
        }
        seed += 1;
    }
}

/// The calls the preview makes.
#[derive(Clone, Debug)]
pub struct Client {
    /// Where the service is.
    pub service: Service,
}

impl Client {
    /// A client of `service`.
    pub fn new(service: Service) -> Self {
        Client { service }
    }

    /// `GET /v1/scene/default`: the embedded default scene's JSON text.
    pub fn default_scene(&self, wake: impl Fn() + Send + 'static) -> Pending<String> {
        let req = Request {
            method: "GET",
            url: self.service.url("/v1/scene/default"),
            accept: "application/json",
            body: Body::Empty,
        };
        Pending::send(
            req,
            |r| {
                String::from_utf8(r.body)
                    .map_err(|_| ApiError::BadAnswer("the default scene is not UTF-8".into()))
            },
            wake,
        )
    }

    /// `POST /v1/validate`: `Ok(())` when the scene and its uploads are fine.
    pub fn validate(&self, scene: &str, uploads: &[Upload], wake: impl Fn() + Send + 'static) -> Pending<()> {
        let req = Request {
            method: "POST",
            url: self.service.url("/v1/validate"),
            accept: "application/json",
            body: Body::scene(scene, uploads),
        };
        Pending::send(req, |_| Ok(()), wake)
    }

    /// `POST /v1/render` with `Accept: application/json`: every output, decoded, and the timings.
    pub fn render(
        &self,
        scene: &str,
        uploads: &[Upload],
        wake: impl Fn() + Send + 'static,
    ) -> Pending<Answer> {
        let req = Request {
            method: "POST",
            url: self.service.url("/v1/render"),
            accept: "application/json",
            body: Body::scene(scene, uploads),
        };
        Pending::send(req, |r| Answer::from_response(&r), wake)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn problem_documents_become_readable_errors() {
        let resp = Response {
            status: 422,
            headers: vec![("content-type".into(), "application/problem+json".into())],
            body: br#"{"type":"x","title":"Invalid scene","status":422,"detail":"image.width: must be at least 1","pointer":"/image/width"}"#.to_vec(),
        };
        let e = check_status(resp).unwrap_err();
        assert_eq!(e.pointer(), Some("/image/width"));
        assert_eq!(e.title(), "422 Invalid scene");
        assert_eq!(e.to_string(), "422 Invalid scene: image.width: must be at least 1 (at /image/width)");
        let plain = Response { status: 502, headers: vec![], body: b"upstream down".to_vec() };
        assert_eq!(check_status(plain).unwrap_err().to_string(), "502 Bad gateway: upstream down");
        assert!(check_status(Response { status: 200, ..Default::default() }).is_ok());
    }

    #[test]
    fn multipart_names_each_part_by_its_file_name() {
        let up = Upload { name: "wall.png".into(), bytes: Arc::new(vec![1, 2, 3]) };
        let (ct, body) = multipart("{}", std::slice::from_ref(&up));
        let boundary = ct.strip_prefix("multipart/form-data; boundary=").unwrap();
        let text = String::from_utf8_lossy(&body);
        assert!(text.starts_with(&format!("--{boundary}\r\n")));
        assert!(text.contains("name=\"scene\"\r\nContent-Type: application/json\r\n\r\n{}\r\n"));
        assert!(text.contains("name=\"wall.png\"; filename=\"wall.png\""));
        assert!(text.ends_with(&format!("--{boundary}--\r\n")));
        assert!(Body::scene("{}", &[]).is_json() && !Body::scene("{}", &[up]).is_json());
    }

    impl Body {
        fn is_json(&self) -> bool {
            matches!(self, Body::Json(_))
        }
    }
}
