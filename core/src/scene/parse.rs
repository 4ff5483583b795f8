//! JSON bytes to a [`Scene`]: syntax, then types, then (in [`parse_with`]) validation.
//!
//! Two passes over the bytes, so that every error lands in the right variant:
//! 1. syntax only (`IgnoredAny`, which serde_json parses without recursion): anything wrong here
//!    is [`Error::Json`] with its line and column;
//! 2. the typed read through `serde_path_to_error`: the input is known to be JSON, so anything
//!    wrong here (wrong type, unknown field or variant, a repeated name, an object with two
//!    variant keys, an array too long) is [`Error::Scene`] at the offending value's pointer.
//!    Nesting is bounded by [`MAX_JSON_DEPTH`] (measured first, by a scan of the bytes), which
//!    leaves room for a composite as deep as the default limit allows (each operator is two
//!    levels); deeper input is [`Error::Limit`] at the pointer where reading stopped.

use serde::de::IgnoredAny;
use serde_json::error::Category;

use super::pointer;
use super::types::Scene;
use super::validate::validate;
use crate::error::{Error, Result};
use crate::limits::Limits;

/// The deepest JSON nesting a scene may have: a composite of the default depth limit (64
/// operators, two levels each) with room to spare. serde_json's own limit (128) is lifted only
/// for documents measured to be within this, so the typed read's recursion stays bounded.
pub const MAX_JSON_DEPTH: u64 = 160;

/// Nesting depth of a JSON document (known to be valid JSON), without recursion.
fn nesting_depth(json: &[u8]) -> u64 {
    let (mut depth, mut deepest, mut in_string, mut escaped) = (0u64, 0u64, false, false);
    for &b in json {
        if in_string {
            match b {
                _ if escaped => escaped = false,
                b'\\' => escaped = true,
                b'"' => in_string = false,
                _ => {}
            }
            continue;
        }
        match b {
            b'"' => in_string = true,
            b'{' | b'[' => {
                depth += 1;
                deepest = deepest.max(depth);
            }
            b'}' | b']' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    deepest
}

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
    let depth = nesting_depth(json);
    let mut de = serde_json::Deserializer::from_slice(json);
    if depth <= MAX_JSON_DEPTH {
        de.disable_recursion_limit();
    }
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
            "recursion limit exceeded" => {
                Error::Limit { pointer, what: "JSON nesting depth", actual: depth, limit: MAX_JSON_DEPTH }
            }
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
