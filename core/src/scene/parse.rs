//! JSON bytes to a [`Scene`]: syntax, then types, then (in [`parse_with`]) validation.
//!
//! Two passes over the bytes, so that every error lands in the right variant:
//! 1. syntax only (`IgnoredAny`, which serde_json parses without recursion): anything wrong here
//!    is [`Error::Json`] with its line and column;
//! 2. the typed read through `serde_path_to_error`: the input is known to be JSON, so anything
//!    wrong here (wrong type, unknown field or variant, a repeated name, an object with two
//!    variant keys, an array too long) is [`Error::Scene`] at the offending value's pointer.
//!    serde_json's nesting limit (127 levels, reachable only through a deep `composite`)
//!    becomes [`Error::Limit`].

use serde::de::IgnoredAny;
use serde_json::error::Category;

use super::pointer;
use super::types::Scene;
use super::validate::validate;
use crate::error::{Error, Result};
use crate::limits::Limits;

/// serde_json's fixed nesting limit: 128 levels starting the count at the document's top.
const JSON_NESTING_LIMIT: u64 = 127;

/// Parses and validates a scene against [`Limits::default`]; the first problem is the error.
pub fn parse(json: &[u8]) -> Result<Scene> {
    parse_with(json, &Limits::default())
}

/// Parses and validates a scene against `limits`; the first problem is the error.
pub fn parse_with(json: &[u8], limits: &Limits) -> Result<Scene> {
    let scene = parse_unvalidated(json)?;
    match validate(&scene, limits).into_iter().next() {
        Some(error) => Err(error),
        None => Ok(scene),
    }
}

/// Parses a scene, checking JSON syntax and types only: use it with [`validate`] to report
/// every problem rather than the first.
pub fn parse_unvalidated(json: &[u8]) -> Result<Scene> {
    if let Err(e) = serde_json::from_slice::<IgnoredAny>(json) {
        return Err(Error::Json { line: e.line(), column: e.column(), message: message(&e) });
    }
    let mut de = serde_json::Deserializer::from_slice(json);
    serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let pointer = pointer::from_path(e.path());
        let e = e.into_inner();
        let message = message(&e);
        if e.classify() != Category::Syntax {
            return Error::Scene { pointer, message };
        }
        // The bytes are JSON (pass 1), so a "syntax" error here is serde_json reading a shape
        // it did not expect; say what was expected instead.
        match message.as_str() {
            "recursion limit exceeded" => Error::Limit {
                pointer,
                what: "JSON nesting depth",
                actual: JSON_NESTING_LIMIT + 1,
                limit: JSON_NESTING_LIMIT,
            },
            "expected value" => Error::scene(
                pointer,
                "expected a string naming one variant, or an object with exactly one key naming it",
            ),
            "trailing characters" => {
                Error::scene(pointer, "the array is longer than this field's fixed length")
            }
            "number out of range" => Error::scene(pointer, "number out of range (beyond ±1.8e308)"),
            _ => Error::Scene { pointer, message },
        }
    })
}

/// serde_json's message without its " at line L column C" suffix (the pointer or the
/// `Error::Json` fields say where).
fn message(e: &serde_json::Error) -> String {
    let full = e.to_string();
    match full.rfind(" at line ") {
        Some(at) if e.line() != 0 => full[..at].to_owned(),
        _ => full,
    }
}
