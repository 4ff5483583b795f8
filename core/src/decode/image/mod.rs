//! Image decoding: the bytes of an uploaded map (PNG, JPEG or EXR) to a one-level [`Texture`].
//!
//! Takes bytes, the map's name (for errors), its [`Usage`] and the [`Limits`]; gives linear-light
//! RGBA floats with straight alpha, row 0 first (the file's top row is `v = 0`, as GL uploads it).
//!
//! * The format is sniffed from the signature, never from the name: PNG (`89 50 4E 47 0D 0A 1A
//!   0A`), JPEG (`FF D8 FF`), OpenEXR (`76 2F 31 01`). Anything else is
//!   [`DecodeErrorKind::UnsupportedFormat`] (HTTP 415).
//! * **Sizes are checked before anything is allocated.** PNG and JPEG go through
//!   `image::ImageReader` with its `Limits` set (width and height at most
//!   [`Limits::max_map_side`], allocations at most [`Limits::max_map_bytes`]), since `image`
//!   defaults to no dimension limit; EXR headers are read on their own first (data window and
//!   channels of every part). A map must then also fit [`Limits::max_map_bytes`] *as stored*:
//!   16 bytes per texel (four `f32`), level 0 only, because that is what the texture allocates.
//!   With the default limits that admits 4096 × 4096 (or 8192 × 2048); a map over a limit is
//!   [`DecodeErrorKind::TooLarge`] (413) with a message naming the limit.
//! * PNG and JPEG: 8- and 16-bit grey, grey + alpha, RGB and RGBA (palettes and `tRNS` are
//!   expanded by the decoder; CMYK JPEGs are converted to RGB by the decoder). For
//!   [`Usage::Color`] RGB is sRGB-decoded exactly (8-bit by the table of
//!   [`srgb_u8_to_linear`](crate::color::srgb_u8_to_linear), 16-bit by
//!   [`srgb_to_linear`](crate::color::srgb_to_linear) of `v / 65535`); for [`Usage::Data`]
//!   every channel is `v / 255` or `v / 65535`. Alpha is always linear. Embedded colour profiles
//!   and `gAMA` chunks are ignored: PNG/JPEG colour is sRGB by the scene format's definition.
//! * EXR is linear float whatever the usage: the first part with R, G and B channels (A optional,
//!   default 1) or else the first with Y (grey, A optional), its data window at full resolution,
//!   decoded single-threaded and pedantically (`.non_parallel().pedantic()`: `exr`'s parallel
//!   decoder panics on rayon threads, which aborts the process). NaN samples become 0, infinities
//!   ±65504 (the largest half), and alpha is clamped to `[0, 1]`, so that no filter can turn a
//!   texel into NaN. Deep data is unsupported (415).
//! * Truncated or corrupt bytes are [`DecodeErrorKind::Malformed`] (400). Decoding never panics:
//!   as a last line of defence a panic inside a decoder is caught and reported as malformed.
//!
//! The code is split by concern: this file holds the entry point, the format sniffing and the
//! float sanitising both decoders apply; `size.rs` checks a map's size against the limits;
//! `raster.rs` decodes PNG and JPEG through `image`; `exr.rs` decodes OpenEXR through `exr`;
//! `tests.rs` holds the unit tests.

use std::panic::{AssertUnwindSafe, catch_unwind};

use ::image::ImageFormat;

use crate::error::{DecodeErrorKind, Error, Result};
use crate::limits::Limits;
use crate::texture::Texture;
pub use crate::texture::Usage;

mod exr;
mod raster;
mod size;
#[cfg(test)]
mod tests;

pub use size::{BYTES_PER_TEXEL, check_size};

/// An image format recognised by its signature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// PNG.
    Png,
    /// JPEG (JFIF, Exif or raw).
    Jpeg,
    /// OpenEXR.
    Exr,
}

/// The format `bytes` start with, if it is one this decoder reads.
pub fn sniff(bytes: &[u8]) -> Option<Format> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some(Format::Png)
    } else if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        Some(Format::Jpeg)
    } else if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        Some(Format::Exr)
    } else {
        None
    }
}

/// Decodes the map `name` from `bytes` into a one-level texture (see the module documentation).
pub fn decode_image(name: &str, bytes: &[u8], usage: Usage, limits: &Limits) -> Result<Texture> {
    let Some(format) = sniff(bytes) else {
        return Err(Error::decode(
            name,
            DecodeErrorKind::UnsupportedFormat,
            "is not a PNG, JPEG or OpenEXR image (unrecognised signature)",
        ));
    };
    let decode = || match format {
        Format::Png => raster::decode_raster(name, bytes, ImageFormat::Png, usage, limits),
        Format::Jpeg => raster::decode_raster(name, bytes, ImageFormat::Jpeg, usage, limits),
        Format::Exr => exr::decode_exr(name, bytes, limits),
    };
    catch_unwind(AssertUnwindSafe(decode)).unwrap_or_else(|_| {
        Err(Error::decode(name, DecodeErrorKind::Malformed, "could not be decoded (the decoder failed)"))
    })
}

/// NaN to 0, infinities to ±65504, alpha into `[0, 1]`.
fn sanitize(p: [f32; 4]) -> [f32; 4] {
    let f = |v: f32| if v.is_nan() { 0.0 } else { v.clamp(-65504.0, 65504.0) };
    [f(p[0]), f(p[1]), f(p[2]), f(p[3]).clamp(0.0, 1.0)]
}
