//! PNG and JPEG: the bytes of one map, its [`ImageFormat`] (sniffed), [`Usage`] and [`Limits`]
//! in; a one-level [`Texture`] out. Decoded through `image::ImageReader` with its limits set and
//! the header checked first; 8- and 16-bit channels to linear floats, colour maps sRGB-decoded.

use std::io::Cursor;
use std::sync::OnceLock;

use ::image::{DynamicImage, ImageDecoder, ImageError, ImageFormat, ImageReader};

use super::sanitize;
use super::size::check_size;
use crate::color::{srgb_to_linear, srgb_u8_to_linear};
use crate::error::{DecodeErrorKind, Error, Result};
use crate::limits::Limits;
use crate::texture::{Texture, Usage};

fn image_error(name: &str, e: ImageError, limits: &Limits) -> Error {
    match e {
        ImageError::Limits(l) => Error::decode(
            name,
            DecodeErrorKind::TooLarge,
            format!(
                "exceeds the map limits of {} texels per side and {} bytes ({l})",
                limits.max_map_side, limits.max_map_bytes
            ),
        ),
        ImageError::Unsupported(u) => Error::decode(name, DecodeErrorKind::UnsupportedFormat, u.to_string()),
        other => Error::decode(name, DecodeErrorKind::Malformed, format!("is malformed: {other}")),
    }
}

pub(super) fn decode_raster(
    name: &str,
    bytes: &[u8],
    format: ImageFormat,
    usage: Usage,
    limits: &Limits,
) -> Result<Texture> {
    let mut reader = ImageReader::with_format(Cursor::new(bytes), format);
    let mut image_limits = ::image::Limits::default();
    image_limits.max_image_width = Some(limits.max_map_side);
    image_limits.max_image_height = Some(limits.max_map_side);
    image_limits.max_alloc = Some(limits.max_map_bytes);
    reader.limits(image_limits);
    // Reads the header only; `image` checks the dimensions against its limits here.
    let decoder = reader.into_decoder().map_err(|e| image_error(name, e, limits))?;
    let (width, height) = decoder.dimensions();
    check_size(name, width.into(), height.into(), limits)?;
    let img = DynamicImage::from_decoder(decoder).map_err(|e| image_error(name, e, limits))?;
    let texels = convert(img, usage);
    Texture::from_texels(width, height, texels).ok_or_else(|| {
        Error::decode(name, DecodeErrorKind::Malformed, "decoded to a different size than its header")
    })
}

/// 16-bit sRGB code to linear light, by a table of [`srgb_to_linear`] (65 536 `powf` once, not
/// three per texel).
fn srgb_u16_to_linear(c: u16) -> f32 {
    static T: OnceLock<Vec<f32>> = OnceLock::new();
    T.get_or_init(|| (0..=u16::MAX).map(|v| srgb_to_linear(f32::from(v) / 65535.0)).collect())[c as usize]
}

fn convert(img: DynamicImage, usage: Usage) -> Vec<[f32; 4]> {
    let c8 = |v: u8| match usage {
        Usage::Color => srgb_u8_to_linear(v),
        Usage::Data => f32::from(v) / 255.0,
    };
    let a8 = |v: u8| f32::from(v) / 255.0;
    let c16 = |v: u16| match usage {
        Usage::Color => srgb_u16_to_linear(v),
        Usage::Data => f32::from(v) / 65535.0,
    };
    let a16 = |v: u16| f32::from(v) / 65535.0;
    match img {
        DynamicImage::ImageLuma8(b) => texels(b.as_raw(), 1, c8, a8),
        DynamicImage::ImageLumaA8(b) => texels(b.as_raw(), 2, c8, a8),
        DynamicImage::ImageRgb8(b) => texels(b.as_raw(), 3, c8, a8),
        DynamicImage::ImageRgba8(b) => texels(b.as_raw(), 4, c8, a8),
        DynamicImage::ImageLuma16(b) => texels(b.as_raw(), 1, c16, a16),
        DynamicImage::ImageLumaA16(b) => texels(b.as_raw(), 2, c16, a16),
        DynamicImage::ImageRgb16(b) => texels(b.as_raw(), 3, c16, a16),
        DynamicImage::ImageRgba16(b) => texels(b.as_raw(), 4, c16, a16),
        // Float images (not produced by the PNG or JPEG decoders) are linear already.
        other => other
            .into_rgba32f()
            .as_raw()
            .chunks_exact(4)
            .map(|p| sanitize([p[0], p[1], p[2], p[3]]))
            .collect(),
    }
}

/// Texels from `raw` samples of `channels` per pixel (grey, grey and alpha, RGB or RGBA),
/// colour through `c` and alpha through `a` (opaque without an alpha channel).
fn texels<T: Copy>(raw: &[T], channels: usize, c: impl Fn(T) -> f32, a: impl Fn(T) -> f32) -> Vec<[f32; 4]> {
    let px = raw.chunks_exact(channels);
    match channels {
        1 => px.map(|p| grey(c(p[0]), 1.0)).collect(),
        2 => px.map(|p| grey(c(p[0]), a(p[1]))).collect(),
        3 => px.map(|p| [c(p[0]), c(p[1]), c(p[2]), 1.0]).collect(),
        _ => px.map(|p| [c(p[0]), c(p[1]), c(p[2]), a(p[3])]).collect(),
    }
}

#[inline]
fn grey(g: f32, a: f32) -> [f32; 4] {
    [g, g, g, a]
}
