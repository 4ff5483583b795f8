//! The size check every format makes: a map's width and height, read from its header, against
//! [`Limits::max_map_side`] and [`Limits::max_map_bytes`] (counted as decoded `f32` texels),
//! before its texels are allocated. Gives `Ok(())`, or an error naming the limit passed (or
//! saying the map has no texels).

use crate::error::{DecodeErrorKind, Error, Result};
use crate::limits::Limits;

/// Bytes a decoded texel occupies (four `f32`), the unit of the [`Limits::max_map_bytes`] check.
pub const BYTES_PER_TEXEL: u64 = 16;

/// Checks a map's size against the limits before its texels are allocated.
pub fn check_size(name: &str, width: u64, height: u64, limits: &Limits) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::decode(
            name,
            DecodeErrorKind::Malformed,
            format!("is {width}×{height}: no texels"),
        ));
    }
    let side = u64::from(limits.max_map_side);
    if width > side || height > side {
        return Err(Error::decode(
            name,
            DecodeErrorKind::TooLarge,
            format!("is {width}×{height} texels, more than the limit of {side} texels per side"),
        ));
    }
    let bytes = width.saturating_mul(height).saturating_mul(BYTES_PER_TEXEL);
    if bytes > limits.max_map_bytes {
        return Err(Error::decode(
            name,
            DecodeErrorKind::TooLarge,
            format!(
                "is {width}×{height} texels, {bytes} bytes decoded ({BYTES_PER_TEXEL} per texel), more than \
                 the limit of {} bytes",
                limits.max_map_bytes
            ),
        ));
    }
    Ok(())
}
