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
//!   [`srgb_u8_to_linear`], 16-bit by [`srgb_to_linear`] of `v / 65535`); for [`Usage::Data`]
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

use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::OnceLock;

use ::image::{DynamicImage, ImageDecoder, ImageError, ImageFormat, ImageReader};

use crate::color::{srgb_to_linear, srgb_u8_to_linear};
use crate::error::{DecodeErrorKind, Error, Result};
use crate::limits::Limits;
use crate::texture::Texture;
pub use crate::texture::Usage;

/// Bytes a decoded texel occupies (four `f32`), the unit of the [`Limits::max_map_bytes`] check.
pub const BYTES_PER_TEXEL: u64 = 16;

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
        Format::Png => decode_raster(name, bytes, ImageFormat::Png, usage, limits),
        Format::Jpeg => decode_raster(name, bytes, ImageFormat::Jpeg, usage, limits),
        Format::Exr => decode_exr(name, bytes, limits),
    };
    catch_unwind(AssertUnwindSafe(decode)).unwrap_or_else(|_| {
        Err(Error::decode(name, DecodeErrorKind::Malformed, "could not be decoded (the decoder failed)"))
    })
}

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

fn decode_raster(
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
        DynamicImage::ImageLuma8(b) => b.as_raw().iter().map(|&g| grey(c8(g), 1.0)).collect(),
        DynamicImage::ImageLumaA8(b) => {
            b.as_raw().chunks_exact(2).map(|p| grey(c8(p[0]), a8(p[1]))).collect()
        }
        DynamicImage::ImageRgb8(b) => {
            b.as_raw().chunks_exact(3).map(|p| [c8(p[0]), c8(p[1]), c8(p[2]), 1.0]).collect()
        }
        DynamicImage::ImageRgba8(b) => {
            b.as_raw().chunks_exact(4).map(|p| [c8(p[0]), c8(p[1]), c8(p[2]), a8(p[3])]).collect()
        }
        DynamicImage::ImageLuma16(b) => b.as_raw().iter().map(|&g| grey(c16(g), 1.0)).collect(),
        DynamicImage::ImageLumaA16(b) => {
            b.as_raw().chunks_exact(2).map(|p| grey(c16(p[0]), a16(p[1]))).collect()
        }
        DynamicImage::ImageRgb16(b) => {
            b.as_raw().chunks_exact(3).map(|p| [c16(p[0]), c16(p[1]), c16(p[2]), 1.0]).collect()
        }
        DynamicImage::ImageRgba16(b) => {
            b.as_raw().chunks_exact(4).map(|p| [c16(p[0]), c16(p[1]), c16(p[2]), a16(p[3])]).collect()
        }
        // Float images (not produced by the PNG or JPEG decoders) are linear already.
        other => other
            .into_rgba32f()
            .as_raw()
            .chunks_exact(4)
            .map(|p| sanitize([p[0], p[1], p[2], p[3]]))
            .collect(),
    }
}

#[inline]
fn grey(g: f32, a: f32) -> [f32; 4] {
    [g, g, g, a]
}

/// NaN to 0, infinities to ±65504, alpha into `[0, 1]`.
fn sanitize(p: [f32; 4]) -> [f32; 4] {
    let f = |v: f32| if v.is_nan() { 0.0 } else { v.clamp(-65504.0, 65504.0) };
    [f(p[0]), f(p[1]), f(p[2]), f(p[3]).clamp(0.0, 1.0)]
}

fn exr_error(name: &str, e: exr::error::Error) -> Error {
    match e {
        exr::error::Error::NotSupported(what) => Error::decode(
            name,
            DecodeErrorKind::UnsupportedFormat,
            format!("uses an unsupported EXR feature: {what}"),
        ),
        other => Error::decode(name, DecodeErrorKind::Malformed, format!("is a malformed EXR: {other}")),
    }
}

/// Storage for `exr`'s pixel callbacks: the width and the texels, row-major.
struct Pixels {
    width: usize,
    height: usize,
    texels: Vec<[f32; 4]>,
}

impl Pixels {
    fn new(size: exr::math::Vec2<usize>) -> Self {
        Pixels { width: size.width(), height: size.height(), texels: vec![[0.0, 0.0, 0.0, 1.0]; size.area()] }
    }
    fn set(&mut self, at: exr::math::Vec2<usize>, p: [f32; 4]) {
        if at.x() < self.width
            && let Some(t) = self.texels.get_mut(at.y() * self.width + at.x())
        {
            *t = sanitize(p);
        }
    }
}

fn decode_exr(name: &str, bytes: &[u8], limits: &Limits) -> Result<Texture> {
    use exr::prelude::{ReadChannels, ReadLayers, ReadSpecificChannel};

    // The header first: nothing the size of the image is allocated before this check. (The
    // decoder below re-reads the headers leniently, as `false` does here, then validates them.)
    let meta =
        exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false).map_err(|e| exr_error(name, e))?;
    if meta.headers.is_empty() {
        return Err(Error::decode(name, DecodeErrorKind::Malformed, "is an EXR without parts"));
    }
    for header in &meta.headers {
        if header.deep {
            return Err(Error::decode(name, DecodeErrorKind::UnsupportedFormat, "holds deep EXR data"));
        }
        let size = header.layer_size;
        check_size(name, size.width() as u64, size.height() as u64, limits)?;
    }
    let has = |h: &exr::meta::header::Header, c: &str| h.channels.list.iter().any(|d| d.name.eq(c));
    let rgb = meta.headers.iter().any(|h| has(h, "R") && has(h, "G") && has(h, "B"));
    let luma = meta.headers.iter().any(|h| has(h, "Y"));

    let read = exr::prelude::read().no_deep_data().largest_resolution_level().specific_channels();
    let pixels = if rgb {
        read.required("R")
            .required("G")
            .required("B")
            .optional("A", 1.0f32)
            .collect_pixels(
                |size, _| Pixels::new(size),
                |px: &mut Pixels, at, (r, g, b, a): (f32, f32, f32, f32)| px.set(at, [r, g, b, a]),
            )
            .first_valid_layer()
            .all_attributes()
            .non_parallel()
            .pedantic()
            .from_buffered(Cursor::new(bytes))
            .map_err(|e| exr_error(name, e))?
            .layer_data
            .channel_data
            .pixels
    } else if luma {
        read.required("Y")
            .optional("A", 1.0f32)
            .collect_pixels(
                |size, _| Pixels::new(size),
                |px: &mut Pixels, at, (y, a): (f32, f32)| px.set(at, [y, y, y, a]),
            )
            .first_valid_layer()
            .all_attributes()
            .non_parallel()
            .pedantic()
            .from_buffered(Cursor::new(bytes))
            .map_err(|e| exr_error(name, e))?
            .layer_data
            .channel_data
            .pixels
    } else {
        let names: Vec<String> =
            meta.headers.iter().flat_map(|h| h.channels.list.iter().map(|c| c.name.to_string())).collect();
        return Err(Error::decode(
            name,
            DecodeErrorKind::UnsupportedFormat,
            format!("is an EXR without R, G, B or Y channels (it has {})", names.join(", ")),
        ));
    };
    Texture::from_texels(pixels.width as u32, pixels.height as u32, pixels.texels)
        .ok_or_else(|| Error::decode(name, DecodeErrorKind::Malformed, "is an EXR with an empty data window"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::linear_to_srgb_u8;
    use ::image::{ImageBuffer, Luma, LumaA, Rgb, Rgba};

    fn png(img: DynamicImage) -> Vec<u8> {
        let mut out = Vec::new();
        img.write_to(&mut Cursor::new(&mut out), ImageFormat::Png).unwrap();
        out
    }

    fn kind(r: Result<Texture>) -> (DecodeErrorKind, String) {
        match r {
            Err(Error::Decode { kind, message, name }) => {
                assert_eq!(name, "map.bin");
                (kind, message)
            }
            Err(other) => panic!("expected a decode error, got {other:?}"),
            Ok(t) => panic!("expected an error, decoded {}×{}", t.width, t.height),
        }
    }

    fn dec(bytes: &[u8], usage: Usage) -> Result<Texture> {
        decode_image("map.bin", bytes, usage, &Limits::default())
    }

    fn lin8(v: u8, usage: Usage) -> f32 {
        match usage {
            Usage::Color => srgb_u8_to_linear(v),
            Usage::Data => f32::from(v) / 255.0,
        }
    }

    fn lin16(v: u16, usage: Usage) -> f32 {
        match usage {
            Usage::Color => srgb_to_linear(f32::from(v) / 65535.0),
            Usage::Data => f32::from(v) / 65535.0,
        }
    }

    #[test]
    fn png_8_bit_round_trips() {
        let (w, h) = (3u32, 2u32);
        let v8: Vec<u8> = (0..w * h * 4).map(|i| (i * 37 % 256) as u8).collect();
        for usage in [Usage::Color, Usage::Data] {
            // Grey.
            let g: Vec<u8> = v8[..6].to_vec();
            let t =
                dec(&png(DynamicImage::ImageLuma8(ImageBuffer::from_raw(w, h, g.clone()).unwrap())), usage)
                    .unwrap();
            assert_eq!((t.width, t.height, t.levels.len()), (3, 2, 1));
            for (k, p) in t.levels[0].texels.iter().enumerate() {
                let l = lin8(g[k], usage);
                assert_eq!(*p, [l, l, l, 1.0], "grey texel {k}");
            }
            // Grey + alpha.
            let ga: Vec<u8> = v8[..12].to_vec();
            let t =
                dec(&png(DynamicImage::ImageLumaA8(ImageBuffer::from_raw(w, h, ga.clone()).unwrap())), usage)
                    .unwrap();
            for (k, p) in t.levels[0].texels.iter().enumerate() {
                let l = lin8(ga[2 * k], usage);
                assert_eq!(*p, [l, l, l, f32::from(ga[2 * k + 1]) / 255.0], "grey+alpha texel {k}");
            }
            // RGB.
            let rgb: Vec<u8> = v8[..18].to_vec();
            let t =
                dec(&png(DynamicImage::ImageRgb8(ImageBuffer::from_raw(w, h, rgb.clone()).unwrap())), usage)
                    .unwrap();
            for (k, p) in t.levels[0].texels.iter().enumerate() {
                let c = |i: usize| lin8(rgb[3 * k + i], usage);
                assert_eq!(*p, [c(0), c(1), c(2), 1.0], "rgb texel {k}");
            }
            // RGBA: alpha is linear for colour maps too.
            let t =
                dec(&png(DynamicImage::ImageRgba8(ImageBuffer::from_raw(w, h, v8.clone()).unwrap())), usage)
                    .unwrap();
            for (k, p) in t.levels[0].texels.iter().enumerate() {
                let c = |i: usize| lin8(v8[4 * k + i], usage);
                assert_eq!(*p, [c(0), c(1), c(2), f32::from(v8[4 * k + 3]) / 255.0], "rgba texel {k}");
            }
        }
        // Row 0 of the file is row 0 of the texture, and colour ≠ data.
        let img = ImageBuffer::from_fn(1, 2, |_, y| Luma([if y == 0 { 255u8 } else { 128 }]));
        let t = dec(&png(DynamicImage::ImageLuma8(img.clone())), Usage::Color).unwrap();
        assert_eq!(t.levels[0].texels[0][0], 1.0);
        assert!((t.levels[0].texels[1][0] - 0.215_861).abs() < 1e-5);
        let t = dec(&png(DynamicImage::ImageLuma8(img)), Usage::Data).unwrap();
        assert_eq!(t.levels[0].texels[1][0], 128.0 / 255.0);
    }

    #[test]
    fn png_16_bit_round_trips() {
        let (w, h) = (2u32, 2u32);
        let v: Vec<u16> = (0..w * h * 4).map(|i| (i * 4099 % 65536) as u16).collect();
        for usage in [Usage::Color, Usage::Data] {
            let t = dec(
                &png(DynamicImage::ImageLuma16(ImageBuffer::from_raw(w, h, v[..4].to_vec()).unwrap())),
                usage,
            )
            .unwrap();
            for (k, p) in t.levels[0].texels.iter().enumerate() {
                let l = lin16(v[k], usage);
                assert_eq!(*p, [l, l, l, 1.0], "grey16 texel {k}");
            }
            let la = ImageBuffer::<LumaA<u16>, _>::from_raw(w, h, v[..8].to_vec()).unwrap();
            let t = dec(&png(DynamicImage::ImageLumaA16(la)), usage).unwrap();
            for (k, p) in t.levels[0].texels.iter().enumerate() {
                let l = lin16(v[2 * k], usage);
                assert_eq!(*p, [l, l, l, f32::from(v[2 * k + 1]) / 65535.0], "grey+alpha16 texel {k}");
            }
            let rgb = ImageBuffer::<Rgb<u16>, _>::from_raw(w, h, v[..12].to_vec()).unwrap();
            let t = dec(&png(DynamicImage::ImageRgb16(rgb)), usage).unwrap();
            for (k, p) in t.levels[0].texels.iter().enumerate() {
                let c = |i: usize| lin16(v[3 * k + i], usage);
                assert_eq!(*p, [c(0), c(1), c(2), 1.0], "rgb16 texel {k}");
            }
            let rgba = ImageBuffer::<Rgba<u16>, _>::from_raw(w, h, v.clone()).unwrap();
            let t = dec(&png(DynamicImage::ImageRgba16(rgba)), usage).unwrap();
            for (k, p) in t.levels[0].texels.iter().enumerate() {
                let c = |i: usize| lin16(v[4 * k + i], usage);
                assert_eq!(*p, [c(0), c(1), c(2), f32::from(v[4 * k + 3]) / 65535.0], "rgba16 texel {k}");
            }
        }
        // A 16-bit value keeps its precision (not truncated to 8 bits).
        let img = ImageBuffer::<Luma<u16>, _>::from_raw(1, 1, vec![32769]).unwrap();
        let t = dec(&png(DynamicImage::ImageLuma16(img)), Usage::Data).unwrap();
        assert_eq!(t.levels[0].texels[0][0], 32769.0 / 65535.0);
    }

    #[test]
    fn a_black_and_white_checker_minifies_to_linear_half() {
        let img =
            ImageBuffer::from_fn(8, 8, |x, y| Rgb(if (x + y) % 2 == 0 { [0u8; 3] } else { [255u8; 3] }));
        let mut t = dec(&png(DynamicImage::ImageRgb8(img)), Usage::Color).unwrap();
        assert_eq!(t.build_mips(), 4);
        let last = t.levels.last().unwrap();
        assert_eq!((last.width, last.height), (1, 1));
        for c in 0..3 {
            assert!((last.texels[0][c] - 0.5).abs() < 1e-6, "{:?}", last.texels[0]);
        }
        // Averaged in linear light, the checker reads as sRGB 188, not the 128 of averaging codes.
        assert_eq!(linear_to_srgb_u8(last.texels[0][0]), 188);
        assert_eq!(linear_to_srgb_u8(0.5), 188);
        // And the other way: the colour code 188 is linear 0.5 (to within half an 8-bit step), while as
        // data it is 188/255.
        let mid = png(DynamicImage::ImageLuma8(ImageBuffer::from_pixel(1, 1, Luma([188u8]))));
        let colour = dec(&mid, Usage::Color).unwrap().levels[0].texels[0][0];
        assert!((colour - 0.5).abs() < 0.003, "{colour}");
        assert_eq!(dec(&mid, Usage::Data).unwrap().levels[0].texels[0][0], 188.0 / 255.0);
    }

    #[test]
    fn a_grey_jpeg_decodes() {
        let img = ImageBuffer::from_fn(16, 16, |x, _| Luma([(x * 16) as u8]));
        let mut out = Vec::new();
        ::image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 95).encode_image(&img).unwrap();
        assert_eq!(sniff(&out), Some(Format::Jpeg));
        let t = dec(&out, Usage::Color).unwrap();
        assert_eq!((t.width, t.height), (16, 16));
        for (k, p) in t.levels[0].texels.iter().enumerate() {
            assert!(p[0] == p[1] && p[1] == p[2] && p[3] == 1.0, "grey texel {k}: {p:?}");
            // Within a few codes of the original, in the sRGB domain.
            let want = (k % 16 * 16) as i32;
            let got = i32::from(linear_to_srgb_u8(p[0]));
            assert!((got - want).abs() <= 4, "texel {k}: {got} vs {want}");
        }
        // A truncated JPEG is malformed.
        let (k, _) = kind(dec(&out[..out.len() / 3], Usage::Color));
        assert_eq!(k, DecodeErrorKind::Malformed);
    }

    #[test]
    fn truncated_pngs_are_malformed() {
        let img = ImageBuffer::from_fn(32, 32, |x, y| Rgba([x as u8 * 8, y as u8 * 8, 7, 200]));
        let bytes = png(DynamicImage::ImageRgba8(img));
        // Every cut that loses header or pixel data, down to the last byte of the IDAT checksum.
        // (A file missing only its 12-byte IEND trailer still holds every pixel, and the `png`
        // crate decodes it.)
        for cut in [8, 20, 33, 40, bytes.len() / 2, bytes.len() - 13] {
            let (k, msg) = kind(dec(&bytes[..cut], Usage::Color));
            assert_eq!(k, DecodeErrorKind::Malformed, "cut at {cut}: {msg}");
        }
        // Flipped bits in the compressed data: an error (bad checksum), never a panic.
        let mut bad = bytes.clone();
        let n = bad.len();
        for b in &mut bad[60..n - 20] {
            *b ^= 0x5a;
        }
        assert_eq!(kind(dec(&bad, Usage::Color)).0, DecodeErrorKind::Malformed);
    }

    fn crc32(data: &[u8]) -> u32 {
        let mut c = 0xffff_ffffu32;
        for &b in data {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
            }
        }
        !c
    }

    /// A real 4×4 PNG whose IHDR claims `w × h` (with a correct CRC, so only the size is wrong).
    fn png_claiming(w: u32, h: u32) -> Vec<u8> {
        let mut bytes = png(DynamicImage::ImageLuma8(ImageBuffer::from_pixel(4, 4, Luma([9u8]))));
        assert_eq!(&bytes[12..16], b"IHDR");
        bytes[16..20].copy_from_slice(&w.to_be_bytes());
        bytes[20..24].copy_from_slice(&h.to_be_bytes());
        let crc = crc32(&bytes[12..29]);
        bytes[29..33].copy_from_slice(&crc.to_be_bytes());
        bytes
    }

    #[test]
    fn oversized_pngs_are_rejected_from_the_header() {
        // 100000² RGB would be 30 GB for the decoder and 160 GB as floats: rejected before either.
        let (k, msg) = kind(dec(&png_claiming(100_000, 100_000), Usage::Color));
        assert_eq!(k, DecodeErrorKind::TooLarge);
        assert!(msg.contains("8192"), "{msg}");
        let (k, _) = kind(dec(&png_claiming(9000, 1), Usage::Color));
        assert_eq!(k, DecodeErrorKind::TooLarge);
        // The patching itself is sound: a claim of 4×4 decodes.
        assert_eq!(dec(&png_claiming(4, 4), Usage::Color).unwrap().levels[0].texels.len(), 16);

        // Within the side limit but over the byte limit (counted as 16-byte float texels).
        let bytes = png(DynamicImage::ImageLuma8(ImageBuffer::from_pixel(16, 16, Luma([1u8]))));
        let small = Limits { max_map_bytes: 4095, ..Limits::default() };
        match decode_image("map.bin", &bytes, Usage::Data, &small) {
            Err(Error::Decode { kind: DecodeErrorKind::TooLarge, message, .. }) => {
                assert!(message.contains("4096 bytes") && message.contains("4095"), "{message}")
            }
            other => panic!("{other:?}"),
        }
        let exact = Limits { max_map_bytes: 4096, ..Limits::default() };
        assert!(decode_image("map.bin", &bytes, Usage::Data, &exact).is_ok());
        let narrow = Limits { max_map_side: 15, ..Limits::default() };
        match decode_image("map.bin", &bytes, Usage::Data, &narrow) {
            Err(Error::Decode { kind: DecodeErrorKind::TooLarge, message, .. }) => {
                assert!(message.contains("15 texels per side"), "{message}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn unknown_bytes_are_unsupported() {
        let mut x = 0x1234_5678u32;
        let random: Vec<u8> = (0..1000)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                x as u8
            })
            .collect();
        for bytes in [&random[..], b"", b"GIF89a....", b"\x89PN", b"BM\x00\x00", b"RIFF....WEBP"] {
            assert_eq!(kind(dec(bytes, Usage::Color)).0, DecodeErrorKind::UnsupportedFormat, "{bytes:?}");
        }
    }

    // ---- EXR -------------------------------------------------------------------------------

    fn attr(out: &mut Vec<u8>, name: &str, ty: &str, value: &[u8]) {
        out.extend_from_slice(name.as_bytes());
        out.push(0);
        out.extend_from_slice(ty.as_bytes());
        out.push(0);
        out.extend_from_slice(&(value.len() as i32).to_le_bytes());
        out.extend_from_slice(value);
    }

    fn box2i(x0: i32, y0: i32, x1: i32, y1: i32) -> Vec<u8> {
        [x0, y0, x1, y1].iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    /// A hand-written single-part scanline EXR header: one FLOAT channel `channel`, no
    /// compression, data window `w × h` (written independently of the `exr` crate).
    fn exr_header(channel: &str, w: i32, h: i32) -> Vec<u8> {
        let mut out = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
        let mut chlist = Vec::new();
        chlist.extend_from_slice(channel.as_bytes());
        chlist.push(0);
        chlist.extend_from_slice(&2i32.to_le_bytes()); // FLOAT
        chlist.extend_from_slice(&[0, 0, 0, 0]); // pLinear, reserved
        chlist.extend_from_slice(&1i32.to_le_bytes()); // xSampling
        chlist.extend_from_slice(&1i32.to_le_bytes()); // ySampling
        chlist.push(0);
        attr(&mut out, "channels", "chlist", &chlist);
        attr(&mut out, "compression", "compression", &[0]);
        attr(&mut out, "dataWindow", "box2i", &box2i(0, 0, w - 1, h - 1));
        attr(&mut out, "displayWindow", "box2i", &box2i(0, 0, w - 1, h - 1));
        attr(&mut out, "lineOrder", "lineOrder", &[0]);
        attr(&mut out, "pixelAspectRatio", "float", &1f32.to_le_bytes());
        attr(&mut out, "screenWindowCenter", "v2f", &[0; 8]);
        attr(&mut out, "screenWindowWidth", "float", &1f32.to_le_bytes());
        out.push(0);
        out
    }

    /// A complete hand-written EXR: the header, the offset table and one uncompressed scanline
    /// chunk per row.
    fn exr_file(channel: &str, w: i32, rows: &[&[f32]]) -> Vec<u8> {
        let mut out = exr_header(channel, w, rows.len() as i32);
        let chunk_len = 8 + 4 * w as usize;
        let table_end = out.len() + 8 * rows.len();
        for k in 0..rows.len() {
            out.extend_from_slice(&((table_end + k * chunk_len) as u64).to_le_bytes());
        }
        for (y, row) in rows.iter().enumerate() {
            out.extend_from_slice(&(y as i32).to_le_bytes());
            out.extend_from_slice(&(4 * w).to_le_bytes());
            for v in row.iter() {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out
    }

    fn exr_rgba(w: usize, h: usize, f: impl Fn(usize, usize) -> (f32, f32, f32, f32) + Sync) -> Vec<u8> {
        use exr::prelude::*;
        let img = Image::from_channels((w, h), SpecificChannels::rgba(|p: Vec2<usize>| f(p.x(), p.y())));
        let mut out = Vec::new();
        img.write().non_parallel().to_buffered(Cursor::new(&mut out)).unwrap();
        out
    }

    #[test]
    fn exr_rgba_round_trips_linear_whatever_the_usage() {
        let f = |x: usize, y: usize| (x as f32 * 0.25, y as f32 * 2.5, -0.5, 0.75);
        let bytes = exr_rgba(3, 2, f);
        assert_eq!(sniff(&bytes), Some(Format::Exr));
        for usage in [Usage::Color, Usage::Data] {
            let t = dec(&bytes, usage).unwrap();
            assert_eq!((t.width, t.height), (3, 2));
            for y in 0..2 {
                for x in 0..3 {
                    let (r, g, b, a) = f(x, y);
                    assert_eq!(t.levels[0].texel(x as u32, y as u32), [r, g, b, a]);
                }
            }
        }
        // NaN and infinities are made safe; alpha is clamped.
        let bytes =
            exr_rgba(
                2,
                1,
                |x, _| if x == 0 { (f32::NAN, f32::INFINITY, 1e9, 3.0) } else { (1.0, 2.0, 3.0, -1.0) },
            );
        let t = dec(&bytes, Usage::Color).unwrap();
        assert_eq!(t.levels[0].texels, [[0.0, 65504.0, 65504.0, 1.0], [1.0, 2.0, 3.0, 0.0]]);
    }

    #[test]
    fn a_hand_written_grey_exr_decodes() {
        let bytes = exr_file("Y", 2, &[&[0.25, 4.0], &[-1.0, 0.5]]);
        let t = dec(&bytes, Usage::Color).unwrap();
        assert_eq!(
            t.levels[0].texels,
            [[0.25, 0.25, 0.25, 1.0], [4.0, 4.0, 4.0, 1.0], [-1.0, -1.0, -1.0, 1.0], [0.5, 0.5, 0.5, 1.0]]
        );
        // Only a Z channel: nothing to read as colour.
        let (k, msg) = kind(dec(&exr_file("Z", 1, &[&[1.0]]), Usage::Color));
        assert_eq!(k, DecodeErrorKind::UnsupportedFormat);
        assert!(msg.contains('Z'), "{msg}");
    }

    #[test]
    fn corrupt_exrs_are_malformed() {
        let good = exr_rgba(8, 8, |x, y| (x as f32, y as f32, 0.0, 1.0));
        assert!(dec(&good, Usage::Color).is_ok());
        // Truncated anywhere: in the header, the offset table or the pixels.
        for cut in [4, 12, 40, good.len() / 2, good.len() - 9, good.len() - 1] {
            let (k, msg) = kind(dec(&good[..cut], Usage::Color));
            assert_eq!(k, DecodeErrorKind::Malformed, "cut at {cut}: {msg}");
        }
        let hand = exr_file("Y", 2, &[&[1.0, 2.0]]);
        let (k, _) = kind(dec(&hand[..hand.len() - 3], Usage::Color));
        assert_eq!(k, DecodeErrorKind::Malformed);
        // An offset table pointing past the end.
        let mut bad = hand.clone();
        let table = exr_header("Y", 2, 1).len();
        bad[table..table + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        assert_eq!(kind(dec(&bad, Usage::Color)).0, DecodeErrorKind::Malformed);
        // A channel list with an unknown sample type.
        let mut bad = hand.clone();
        let at = bad.windows(7).position(|w| w == b"chlist\0").unwrap() + 7 + 4 + 2;
        bad[at..at + 4].copy_from_slice(&77i32.to_le_bytes());
        assert_eq!(kind(dec(&bad, Usage::Color)).0, DecodeErrorKind::Malformed);
        // Garbage after the magic number and version.
        let mut bad = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
        bad.extend((0..200u32).map(|i| (i * 91 % 251) as u8));
        assert_eq!(kind(dec(&bad, Usage::Color)).0, DecodeErrorKind::Malformed);
        // A version this reader does not know is unsupported rather than malformed.
        let mut future = hand.clone();
        future[4] = 3;
        assert_eq!(kind(dec(&future, Usage::Color)).0, DecodeErrorKind::UnsupportedFormat);
    }

    #[test]
    fn a_huge_exr_data_window_is_rejected_from_the_header() {
        // 100000² texels claimed, no pixel data at all: rejected before the offset table is read.
        let (k, msg) = kind(dec(&exr_header("Y", 100_000, 100_000), Usage::Color));
        assert_eq!(k, DecodeErrorKind::TooLarge, "{msg}");
        assert!(msg.contains("100000×100000") && msg.contains("8192"), "{msg}");
        // Within the side limit, over the byte limit: 8192 × 4096 × 16 bytes = 512 MiB.
        let (k, msg) = kind(dec(&exr_header("Y", 8192, 4096), Usage::Color));
        assert_eq!(k, DecodeErrorKind::TooLarge, "{msg}");
        assert!(msg.contains("268435456"), "{msg}");
    }
}
