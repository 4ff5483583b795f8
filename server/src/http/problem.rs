//! Errors as `application/problem+json` (RFC 9457): the one place a failure becomes a status.
//!
//! Core errors ([`tessel_core::Error`]) and request-body errors ([`BodyError`]) become a
//! [`Problem`] here, each by one `From`; the service's own refusals (a full queue, shutting
//! down, a bug) have a constructor each.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use tessel_core::Error;
use tessel_core::error::DecodeErrorKind;
use utoipa::ToSchema;

use super::upload::BodyError;

/// A failed request, as the service answers it (`application/problem+json`, RFC 9457).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[schema(example = json!({
    "type": "https://tessel.invalid/problems/422",
    "title": "Invalid scene",
    "status": 422,
    "detail": "/camera/fov_y: `fov_y` must be strictly between 0 and 180 degrees, got 180",
    "pointer": "/camera/fov_y"
}))]
pub struct Problem {
    /// A URI naming the kind of problem.
    #[serde(rename = "type")]
    pub kind: String,
    /// A short summary of the kind.
    pub title: String,
    /// The HTTP status.
    pub status: u16,
    /// What went wrong, for this request.
    pub detail: String,
    /// The JSON pointer of the offending scene field, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pointer: Option<String>,
    /// Seconds to wait before retrying (429, some 503).
    #[serde(skip)]
    pub retry_after: Option<u32>,
    /// Whether the connection is closed after the answer (408).
    #[serde(skip)]
    pub close: bool,
}

impl Problem {
    /// A problem of `status` with a short `title` and its `detail`.
    pub fn new(status: StatusCode, title: &str, detail: impl Into<String>) -> Self {
        Problem {
            kind: format!("https://tessel.invalid/problems/{}", status.as_u16()),
            title: title.to_owned(),
            status: status.as_u16(),
            detail: detail.into(),
            pointer: None,
            retry_after: None,
            close: false,
        }
    }

    /// The same problem, closing the connection after it is written.
    pub fn closing(mut self) -> Self {
        self.close = true;
        self
    }

    /// The body is not what the route takes (400).
    pub fn bad_request(detail: impl Into<String>) -> Self {
        Problem::new(StatusCode::BAD_REQUEST, "Bad request", detail)
    }

    /// The render queue is full (429).
    pub fn busy(retry_after: u32) -> Self {
        let mut p = Problem::new(
            StatusCode::TOO_MANY_REQUESTS,
            "Too many requests",
            "every render worker is busy and the queue is full; retry later",
        );
        p.retry_after = Some(retry_after);
        p
    }

    /// The service is shutting down: it finishes what it has and takes nothing new (503).
    pub fn shutting_down() -> Self {
        Problem::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "Shutting down",
            "the service is shutting down and takes no new work; retry on another replica",
        )
    }

    /// The render queue is full: `/readyz` says so (503).
    pub fn not_ready(retry_after: u32) -> Self {
        let mut p = Problem::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "Not ready",
            "every render worker is busy and the queue is full; send to another replica",
        );
        p.retry_after = Some(retry_after);
        p
    }

    /// The bytes being received at once are at their budget (503).
    pub fn receive_budget(retry_after: u32) -> Self {
        let mut p = Problem::new(
            StatusCode::SERVICE_UNAVAILABLE,
            "Busy receiving",
            "the service is receiving as many request bodies as it may hold at once; retry later",
        );
        p.retry_after = Some(retry_after);
        p
    }

    /// The request's body did not arrive in time (408); its connection is closed.
    pub fn timed_out(detail: impl Into<String>) -> Self {
        let mut p = Problem::new(StatusCode::REQUEST_TIMEOUT, "Request timeout", detail);
        p.close = true;
        p
    }

    /// A bug: the detail leaks nothing internal (500).
    pub fn internal() -> Self {
        Problem::new(StatusCode::INTERNAL_SERVER_ERROR, "Internal error", "the render failed unexpectedly")
    }
}

impl From<Error> for Problem {
    fn from(e: Error) -> Self {
        let pointer = e.pointer().map(str::to_owned).filter(|p| !p.is_empty());
        let (status, title) = match &e {
            Error::Json { .. } => (StatusCode::BAD_REQUEST, "Malformed scene"),
            Error::Scene { .. } | Error::Unsupported { .. } => {
                (StatusCode::UNPROCESSABLE_ENTITY, "Invalid scene")
            }
            Error::Limit { .. } => (StatusCode::UNPROCESSABLE_ENTITY, "Over a limit"),
            Error::MissingAsset { .. } => (StatusCode::NOT_FOUND, "Missing upload"),
            Error::Decode { kind: DecodeErrorKind::TooLarge, .. } => {
                (StatusCode::PAYLOAD_TOO_LARGE, "Upload too large")
            }
            Error::Decode { kind: DecodeErrorKind::UnsupportedFormat, .. } => {
                (StatusCode::UNSUPPORTED_MEDIA_TYPE, "Unsupported format")
            }
            Error::Decode { kind: DecodeErrorKind::UnsupportedFeature, .. } => {
                (StatusCode::UNPROCESSABLE_ENTITY, "Unsupported feature")
            }
            Error::Decode { kind: DecodeErrorKind::Malformed, .. } => {
                (StatusCode::UNPROCESSABLE_ENTITY, "Malformed upload")
            }
            Error::Cancelled(_) => (StatusCode::SERVICE_UNAVAILABLE, "Render stopped"),
            Error::Internal(_) => return Problem::internal(),
        };
        let mut p = Problem::new(status, title, e.to_string());
        p.pointer = pointer;
        p
    }
}

impl From<BodyError> for Problem {
    fn from(e: BodyError) -> Self {
        match &e {
            BodyError::BodyTooLarge { .. }
            | BodyError::PartTooLarge { .. }
            | BodyError::TooManyParts { .. } => {
                Problem::new(StatusCode::PAYLOAD_TOO_LARGE, "Request too large", e.to_string())
            }
            BodyError::NotMultipart(_)
            | BodyError::BadPart(_)
            | BodyError::UnnamedPart
            | BodyError::BadName { .. }
            | BodyError::DuplicatePart(_)
            | BodyError::NoScene
            | BodyError::Read(_) => Problem::bad_request(e.to_string()),
            BodyError::TimedOut { .. } => Problem::timed_out(e.to_string()),
            BodyError::OverBudget => Problem::receive_budget(1),
            BodyError::ShuttingDown => Problem::shutting_down().closing(),
        }
    }
}

impl IntoResponse for Problem {
    fn into_response(self) -> Response {
        let status = StatusCode::from_u16(self.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
        let body = serde_json::to_vec(&self).unwrap_or_default();
        let mut r = (status, body).into_response();
        r.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static("application/problem+json"));
        if let Some(s) = self.retry_after {
            r.headers_mut().insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        if self.close {
            r.headers_mut().insert(header::CONNECTION, HeaderValue::from_static("close"));
        }
        r
    }
}
