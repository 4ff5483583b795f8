//! The one error type of the core's public boundary.
//!
//! Every variant carries what a caller needs to report it precisely: the JSON pointer of the
//! offending scene field, the name of the offending map or model, or the limit that was hit.
//! The server maps these to HTTP statuses in one place; the command line maps them to exit codes.

use std::fmt;

/// Why a render stopped before it finished.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CancelReason {
    /// The caller cancelled (client disconnected, shutdown).
    Cancelled,
    /// The render ran past its time budget.
    Deadline,
}

impl fmt::Display for CancelReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CancelReason::Cancelled => f.write_str("cancelled by the caller"),
            CancelReason::Deadline => f.write_str("past its time budget"),
        }
    }
}

/// What was wrong with an uploaded map or model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeErrorKind {
    /// The bytes are no supported format (PNG, JPEG, EXR, glTF, GLB).
    UnsupportedFormat,
    /// The bytes claim a supported format but are malformed or inconsistent.
    Malformed,
    /// The decoded data would exceed a limit (dimensions, bytes, counts).
    TooLarge,
    /// The bytes are well-formed but ask for a feature the renderer does not have (a required
    /// glTF extension it lacks, a third texture coordinate set): refused rather than drawn
    /// wrong.
    UnsupportedFeature,
}

/// The core's error type.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scene document is not JSON at all.
    #[error("malformed JSON at line {line}, column {column}: {message}")]
    Json {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// The scene is JSON but invalid (unknown field, wrong type, out-of-range value, dangling name).
    #[error("{}: {message}", display_pointer(pointer))]
    Scene {
        /// RFC 6901 JSON pointer of the offending field ("" for the whole document).
        pointer: String,
        /// What is wrong, naming the field.
        message: String,
    },
    /// The scene uses a feature this build does not implement yet.
    #[error("{}: not yet supported: {feature}", display_pointer(pointer))]
    Unsupported {
        /// JSON pointer of the field that asks for it.
        pointer: String,
        /// The feature.
        feature: String,
    },
    /// The scene asks for more than a limit allows.
    #[error("{}: {what} is {actual}, more than the limit of {limit}", display_pointer(pointer))]
    Limit {
        /// JSON pointer of the field that drives it ("" when it is the scene as a whole).
        pointer: String,
        /// What is limited ("image pixels", "triangles after tessellation", ...).
        what: &'static str,
        /// The amount asked for.
        actual: u64,
        /// The limit.
        limit: u64,
    },
    /// A map or model the scene names was not supplied.
    #[error("{}: {name:?} was not uploaded", display_pointer(pointer))]
    MissingAsset {
        /// The name as the scene spells it.
        name: String,
        /// Where the scene names it.
        pointer: String,
    },
    /// An uploaded map or model could not be decoded.
    #[error("{name}: {message}")]
    Decode {
        /// The asset's name.
        name: String,
        /// Which kind of failure (for status mapping).
        kind: DecodeErrorKind,
        /// What is wrong with it.
        message: String,
    },
    /// A bug or an unexpected failure inside the core (never the caller's fault).
    #[error("internal error: {0}")]
    Internal(String),
    /// The render was stopped.
    #[error("render stopped: {0}")]
    Cancelled(CancelReason),
}

fn display_pointer(p: &str) -> &str {
    if p.is_empty() { "(scene)" } else { p }
}

impl Error {
    /// A scene error at `pointer`.
    pub fn scene(pointer: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Scene { pointer: pointer.into(), message: message.into() }
    }
    /// A not-yet-supported error at `pointer`.
    pub fn unsupported(pointer: impl Into<String>, feature: impl Into<String>) -> Self {
        Error::Unsupported { pointer: pointer.into(), feature: feature.into() }
    }
    /// A decode error for asset `name`.
    pub fn decode(name: impl Into<String>, kind: DecodeErrorKind, message: impl Into<String>) -> Self {
        Error::Decode { name: name.into(), kind, message: message.into() }
    }
    /// The JSON pointer this error refers to, if any.
    pub fn pointer(&self) -> Option<&str> {
        match self {
            Error::Scene { pointer, .. }
            | Error::Unsupported { pointer, .. }
            | Error::Limit { pointer, .. }
            | Error::MissingAsset { pointer, .. } => Some(pointer),
            _ => None,
        }
    }
}

/// Result alias for the core.
pub type Result<T, E = Error> = std::result::Result<T, E>;
