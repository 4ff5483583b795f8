//! Encoders: float images to PNG or EXR bytes (in memory; the core writes no files).

use std::io::Cursor;

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

use crate::color::{linear_to_srgb_u8, linear_to_u8};
use crate::error::{Error as CoreError, Result};
use crate::image::{DepthImage, RgbaImage};

/// How 8-bit output encodes linear values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Encoding8 {
    /// The sRGB transfer function (the default for viewing).
    #[default]
    Srgb,
    /// Linear numbers, `round(255·c)` (the benchmark scenes' convention).
    Linear,
}

/// Straight (un-premultiplied) 8-bit RGBA of a premultiplied linear pixel.
#[inline]
pub fn to_rgba8(p: [f32; 4], enc: Encoding8) -> [u8; 4] {
    let a = p[3].clamp(0.0, 1.0);
    let a = if a.is_nan() { 0.0 } else { a };
    if a <= 0.0 {
        return [0, 0, 0, 0];
    }
    let inv = 1.0 / a;
    let f = match enc {
        Encoding8::Srgb => linear_to_srgb_u8,
        Encoding8::Linear => linear_to_u8,
    };
    [f(p[0] * inv), f(p[1] * inv), f(p[2] * inv), linear_to_u8(a)]
}

/// Encodes `img` as an 8-bit PNG: RGB when every pixel is opaque, else RGBA (straight alpha).
pub fn png(img: &RgbaImage, enc: Encoding8) -> Result<Vec<u8>> {
    let opaque = img.is_opaque();
    let ch = if opaque { 3 } else { 4 };
    let mut bytes = Vec::with_capacity(img.pixels.len() * ch);
    for &p in &img.pixels {
        let c = to_rgba8(p, enc);
        bytes.extend_from_slice(&c[..ch]);
    }
    let colour = if opaque { image::ExtendedColorType::Rgb8 } else { image::ExtendedColorType::Rgba8 };
    png_bytes(&bytes, img.width, img.height, colour)
}

/// Encodes raw 8-bit pixel rows as PNG.
pub fn png_bytes(bytes: &[u8], width: u32, height: u32, colour: image::ExtendedColorType) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
        .write_image(bytes, width, height, colour)
        .map_err(|e| CoreError::Internal(format!("PNG encoder: {e}")))?;
    Ok(out)
}

/// Encodes `img` as a float EXR: premultiplied linear RGBA.
pub fn exr(img: &RgbaImage) -> Result<Vec<u8>> {
    use exr::prelude::*;
    let w = img.width as usize;
    let channels = SpecificChannels::rgba(|p: Vec2<usize>| {
        let c = img.pixels[p.y() * w + p.x()];
        (c[0], c[1], c[2], c[3])
    });
    let image = Image::from_channels((img.width as usize, img.height as usize), channels);
    exr_bytes(image.write())
}

/// The bytes of an EXR image to write, encoded on this thread.
fn exr_bytes<'i, L, F>(write: exr::image::write::WriteImageWithOptions<'i, L, F>) -> Result<Vec<u8>>
where
    L: exr::image::write::layers::WritableLayers<'i>,
    F: FnMut(f64),
{
    let mut buf = Cursor::new(Vec::new());
    write
        .non_parallel()
        .to_buffered(&mut buf)
        .map_err(|e| CoreError::Internal(format!("EXR encoder: {e}")))?;
    Ok(buf.into_inner())
}

/// Encodes a depth image as a one-channel float EXR (channel `Z`).
pub fn depth_exr(d: &DepthImage) -> Result<Vec<u8>> {
    use exr::prelude::*;
    let size = (d.width as usize, d.height as usize);
    let channel = AnyChannel::new("Z", FlatSamples::F32(d.depth.clone()));
    let image = Image::from_layer(Layer::new(
        size,
        LayerAttributes::named("depth"),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(vec![channel].into()),
    ));
    exr_bytes(image.write())
}
