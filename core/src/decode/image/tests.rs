//! Unit tests of image decoding: files written by the `image` and `exr` encoders and by hand,
//! byte by byte, in; the texels or the error kind and message [`decode_image`] gives checked.

use std::io::Cursor;

use ::image::{DynamicImage, ImageBuffer, ImageFormat, Luma, LumaA, Rgb, Rgba};

use super::*;
use crate::color::{linear_to_srgb_u8, srgb_to_linear, srgb_u8_to_linear};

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
        let t = dec(&png(DynamicImage::ImageLuma8(ImageBuffer::from_raw(w, h, g.clone()).unwrap())), usage)
            .unwrap();
        assert_eq!((t.width, t.height, t.levels.len()), (3, 2, 1));
        for (k, p) in t.levels[0].texels.iter().enumerate() {
            let l = lin8(g[k], usage);
            assert_eq!(*p, [l, l, l, 1.0], "grey texel {k}");
        }
        // Grey + alpha.
        let ga: Vec<u8> = v8[..12].to_vec();
        let t = dec(&png(DynamicImage::ImageLumaA8(ImageBuffer::from_raw(w, h, ga.clone()).unwrap())), usage)
            .unwrap();
        for (k, p) in t.levels[0].texels.iter().enumerate() {
            let l = lin8(ga[2 * k], usage);
            assert_eq!(*p, [l, l, l, f32::from(ga[2 * k + 1]) / 255.0], "grey+alpha texel {k}");
        }
        // RGB.
        let rgb: Vec<u8> = v8[..18].to_vec();
        let t = dec(&png(DynamicImage::ImageRgb8(ImageBuffer::from_raw(w, h, rgb.clone()).unwrap())), usage)
            .unwrap();
        for (k, p) in t.levels[0].texels.iter().enumerate() {
            let c = |i: usize| lin8(rgb[3 * k + i], usage);
            assert_eq!(*p, [c(0), c(1), c(2), 1.0], "rgb texel {k}");
        }
        // RGBA: alpha is linear for colour maps too.
        let t = dec(&png(DynamicImage::ImageRgba8(ImageBuffer::from_raw(w, h, v8.clone()).unwrap())), usage)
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
    let img = ImageBuffer::from_fn(8, 8, |x, y| Rgb(if (x + y) % 2 == 0 { [0u8; 3] } else { [255u8; 3] }));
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
    use ::exr::prelude::*;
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

// ---- Hand-written PNGs and JPEGs -----------------------------------------------------------
//
// Written byte by byte, independently of the `image` and `png` encoders: chunks with their
// CRCs, and zlib streams of stored (uncompressed) deflate blocks.

/// A zlib stream holding `data` in stored deflate blocks, with its Adler-32.
fn zlib_stored(data: &[u8]) -> Vec<u8> {
    let mut out = vec![0x78, 0x01];
    let blocks: Vec<&[u8]> = if data.is_empty() { vec![&[]] } else { data.chunks(65_535).collect() };
    for (k, block) in blocks.iter().enumerate() {
        out.push(u8::from(k + 1 == blocks.len()));
        let len = block.len() as u16;
        out.extend_from_slice(&len.to_le_bytes());
        out.extend_from_slice(&(!len).to_le_bytes());
        out.extend_from_slice(block);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for &x in data {
        a = (a + u32::from(x)) % 65_521;
        b = (b + a) % 65_521;
    }
    out.extend_from_slice(&((b << 16) | a).to_be_bytes());
    out
}

fn chunk(out: &mut Vec<u8>, ty: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let start = out.len();
    out.extend_from_slice(ty);
    out.extend_from_slice(data);
    let crc = crc32(&out[start..]);
    out.extend_from_slice(&crc.to_be_bytes());
}

/// A PNG of `w × h`, `depth` bits, colour type `colour` (0 grey, 2 RGB, 3 palette, 4 grey +
/// alpha, 6 RGBA), Adam7 when `interlaced`, the `extra` chunks (PLTE, tRNS) before its one
/// IDAT, which holds `raw`: the filtered scanlines, filter bytes included.
fn png_by_hand(
    w: u32,
    h: u32,
    depth: u8,
    colour: u8,
    interlaced: bool,
    extra: &[(&[u8; 4], &[u8])],
    raw: &[u8],
) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[depth, colour, 0, 0, u8::from(interlaced)]);
    chunk(&mut out, b"IHDR", &ihdr);
    for (ty, data) in extra {
        chunk(&mut out, ty, data);
    }
    chunk(&mut out, b"IDAT", &zlib_stored(raw));
    chunk(&mut out, b"IEND", &[]);
    out
}

/// Unfiltered scanlines (filter type 0) of `rows`, each already packed into bytes.
fn scanlines(rows: &[Vec<u8>]) -> Vec<u8> {
    rows.iter().flat_map(|r| std::iter::once(0).chain(r.iter().copied())).collect()
}

#[test]
fn hand_written_16_bit_pngs_are_big_endian_and_exact() {
    // RGB16, 2 × 1: 0x1234 must read as 4660 (big-endian), not 0x3412.
    let px: [[u16; 3]; 2] = [[0x1234, 0x8000, 0xffff], [0, 1, 0xabcd]];
    let row: Vec<u8> = px.iter().flatten().flat_map(|v| v.to_be_bytes()).collect();
    let rgb16 = png_by_hand(2, 1, 16, 2, false, &[], &scanlines(&[row]));
    // Grey16, 1 × 2.
    let grey: [u16; 2] = [0x8001, 0x00ff];
    let rows: Vec<Vec<u8>> = grey.iter().map(|v| v.to_be_bytes().to_vec()).collect();
    let grey16 = png_by_hand(1, 2, 16, 0, false, &[], &scanlines(&rows));
    for usage in [Usage::Data, Usage::Color] {
        let t = dec(&rgb16, usage).unwrap();
        assert_eq!((t.width, t.height), (2, 1));
        let want = |v: [u16; 3]| [lin16(v[0], usage), lin16(v[1], usage), lin16(v[2], usage), 1.0];
        assert_eq!(t.levels[0].texel(0, 0), want(px[0]), "{usage:?}");
        assert_eq!(t.levels[0].texel(1, 0), want(px[1]), "{usage:?}");
        let t = dec(&grey16, usage).unwrap();
        assert_eq!((t.width, t.height), (1, 2));
        let g = lin16(grey[1], usage);
        assert_eq!(t.levels[0].texel(0, 1), [g, g, g, 1.0], "{usage:?}");
    }
    // The numbers themselves, not just the same helper twice: v / 65535 as data, the sRGB
    // curve of v / 65535 as colour.
    let t = dec(&rgb16, Usage::Data).unwrap();
    assert_eq!(t.levels[0].texel(0, 0)[0], 4660.0 / 65535.0);
    assert_eq!(t.levels[0].texel(1, 0)[1], 1.0 / 65535.0);
    let t = dec(&rgb16, Usage::Color).unwrap();
    let c = t.levels[0].texel(0, 0);
    assert!((c[1] - 0.214_05).abs() < 1e-5, "sRGB 0x8000/65535 is linear 0.21405: {c:?}");
    assert_eq!(c[2], 1.0);
    let t = dec(&grey16, Usage::Color).unwrap();
    assert_eq!(t.levels[0].texel(0, 0)[0], srgb_to_linear(32769.0 / 65535.0));
}

#[test]
fn a_hand_written_grey_alpha_png_keeps_straight_linear_alpha() {
    // Grey + alpha, 8 bits, 3 × 1: (188, 64), (255, 0), (0, 255).
    let row = vec![188, 64, 255, 0, 0, 255];
    let bytes = png_by_hand(3, 1, 8, 4, false, &[], &scanlines(&[row]));
    let t = dec(&bytes, Usage::Color).unwrap();
    let g = srgb_u8_to_linear(188);
    assert_eq!(t.levels[0].texel(0, 0), [g, g, g, 64.0 / 255.0]);
    // Straight alpha: a transparent texel keeps its colour.
    assert_eq!(t.levels[0].texel(1, 0), [1.0, 1.0, 1.0, 0.0]);
    assert_eq!(t.levels[0].texel(2, 0), [0.0, 0.0, 0.0, 1.0]);
    let t = dec(&bytes, Usage::Data).unwrap();
    assert_eq!(t.levels[0].texel(0, 0), [188.0 / 255.0, 188.0 / 255.0, 188.0 / 255.0, 64.0 / 255.0]);
    // 16-bit grey + alpha: alpha is v / 65535 for colour maps too.
    let row: Vec<u8> = [0xffffu16, 0x4000].iter().flat_map(|v| v.to_be_bytes()).collect();
    let t = dec(&png_by_hand(1, 1, 16, 4, false, &[], &scanlines(&[row])), Usage::Color).unwrap();
    assert_eq!(t.levels[0].texel(0, 0), [1.0, 1.0, 1.0, 16384.0 / 65535.0]);
}

#[test]
fn palette_pngs_expand_with_their_trns_alpha() {
    let plte = [255, 0, 0, 0, 255, 0, 0, 0, 255, 10, 20, 30];
    // Three alpha entries for four colours: the fourth is opaque.
    let trns = [255, 128, 0];
    let (red, green, blue) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let last = [srgb_u8_to_linear(10), srgb_u8_to_linear(20), srgb_u8_to_linear(30)];
    let want = [
        [red[0], red[1], red[2], 1.0],
        [green[0], green[1], green[2], 128.0 / 255.0],
        // Straight alpha: fully transparent, and still blue.
        [blue[0], blue[1], blue[2], 0.0],
        [last[0], last[1], last[2], 1.0],
    ];
    // 8-bit indices, 4 × 1, and the same as 2-bit indices packed into one byte.
    let eight = png_by_hand(
        4,
        1,
        8,
        3,
        false,
        &[(b"PLTE", &plte), (b"tRNS", &trns)],
        &scanlines(&[vec![0, 1, 2, 3]]),
    );
    let two = png_by_hand(
        4,
        1,
        2,
        3,
        false,
        &[(b"PLTE", &plte), (b"tRNS", &trns)],
        &scanlines(&[vec![0b00_01_10_11]]),
    );
    for bytes in [&eight, &two] {
        let t = dec(bytes, Usage::Color).unwrap();
        assert_eq!((t.width, t.height), (4, 1));
        assert_eq!(t.levels[0].texels, want);
    }
    // Without tRNS, every texel is opaque.
    let t = dec(
        &png_by_hand(4, 1, 8, 3, false, &[(b"PLTE", &plte)], &scanlines(&[vec![3, 2, 1, 0]])),
        Usage::Data,
    )
    .unwrap();
    assert_eq!(t.levels[0].texel(0, 0), [10.0 / 255.0, 20.0 / 255.0, 30.0 / 255.0, 1.0]);
    assert!(t.levels[0].texels.iter().all(|p| p[3] == 1.0));
    // Indices past the palette's end: an error or some texel, never a panic. (The `png` crate
    // today gives opaque black for them.)
    let bad = png_by_hand(4, 1, 8, 3, false, &[(b"PLTE", &plte[..6])], &scanlines(&[vec![0, 1, 2, 200]]));
    if let Err(e) = dec(&bad, Usage::Color) {
        assert_eq!(kind(Err(e)).0, DecodeErrorKind::Malformed);
    }
}

#[test]
fn an_interlaced_png_decodes_like_the_plain_one() {
    // 9 × 9 RGB, so that every one of the seven Adam7 passes holds pixels.
    let (w, h) = (9u32, 9u32);
    let f = |x: u32, y: u32| [(x * 28) as u8, (y * 28) as u8, ((x * 7 + y * 13) % 256) as u8];
    // Adam7: (x0, y0, dx, dy) of each pass.
    let passes =
        [(0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2)];
    let mut raw = Vec::new();
    for (x0, y0, dx, dy) in passes {
        for y in (y0..h).step_by(dy) {
            let row: Vec<u8> = (x0..w).step_by(dx).flat_map(|x| f(x, y)).collect();
            if !row.is_empty() {
                raw.extend(scanlines(&[row]));
            }
        }
    }
    let interlaced = png_by_hand(w, h, 8, 2, true, &[], &raw);
    let plain_rows: Vec<Vec<u8>> = (0..h).map(|y| (0..w).flat_map(|x| f(x, y)).collect()).collect();
    let plain = png_by_hand(w, h, 8, 2, false, &[], &scanlines(&plain_rows));
    let t = dec(&interlaced, Usage::Data).unwrap();
    assert_eq!((t.width, t.height), (w, h));
    for y in 0..h {
        for x in 0..w {
            let c = f(x, y).map(|v| f32::from(v) / 255.0);
            assert_eq!(t.levels[0].texel(x, y), [c[0], c[1], c[2], 1.0], "texel ({x}, {y})");
        }
    }
    assert_eq!(t.levels[0].texels, dec(&plain, Usage::Data).unwrap().levels[0].texels);
    // Cut inside the last pass: malformed.
    let (k, _) = kind(dec(&interlaced[..interlaced.len() - 40], Usage::Data));
    assert_eq!(k, DecodeErrorKind::Malformed);
}

#[test]
fn a_png_with_a_wrong_crc_decodes_or_is_malformed() {
    let rows: Vec<Vec<u8>> = (0..4u8).map(|y| (0..4u8).map(|x| x * 60 + y).collect()).collect();
    let good = png_by_hand(4, 4, 8, 0, false, &[(b"tEXt", b"Comment\0hello")], &scanlines(&rows));
    let want = dec(&good, Usage::Data).unwrap().levels[0].texels.clone();
    let type_at = |ty: &[u8; 4]| good.windows(4).position(|w| w == ty).unwrap();
    for ty in [b"IHDR", b"tEXt", b"IDAT", b"IEND"] {
        // The CRC follows the chunk's type and data.
        let at = type_at(ty);
        let len = u32::from_be_bytes(good[at - 4..at].try_into().unwrap()) as usize;
        let mut bad = good.clone();
        bad[at + 4 + len] ^= 0xff;
        match dec(&bad, Usage::Data) {
            // Only the checksum is wrong, so a decoder that does not check it (today: on
            // tEXt and IEND) must still give the right texels.
            Ok(t) => assert_eq!(t.levels[0].texels, want, "wrong {ty:?} CRC"),
            Err(e) => {
                let (k, msg) = kind(Err(e));
                assert_eq!(k, DecodeErrorKind::Malformed, "wrong {ty:?} CRC: {msg}");
                assert!(msg.contains("CRC"), "wrong {ty:?} CRC: {msg}");
            }
        }
        // A wrong checksum on the header or the pixel data is never taken for good data.
        if ty == b"IHDR" || ty == b"IDAT" {
            assert!(dec(&bad, Usage::Data).is_err(), "wrong {ty:?} CRC accepted");
        }
    }
}

#[test]
fn zero_sized_png_headers_are_malformed() {
    for (w, h) in [(0, 4), (4, 0), (0, 0)] {
        let (k, msg) = kind(dec(&png_claiming(w, h), Usage::Color));
        assert_eq!(k, DecodeErrorKind::Malformed, "{w}×{h}: {msg}");
    }
    // Written by hand too: a 0 × 1 image with no pixel data at all.
    let (k, msg) = kind(dec(&png_by_hand(0, 1, 8, 0, false, &[], &[0]), Usage::Data));
    assert_eq!(k, DecodeErrorKind::Malformed, "{msg}");
}

/// A baseline 8 × 8 JPEG of four components, one DC-only block each, every sample of
/// component k equal to `values[k]`, with an Adobe APP14 marker (transform 0: CMYK, stored
/// the Adobe way, 255 = no ink).
fn cmyk_jpeg(values: [u8; 4]) -> Vec<u8> {
    let mut out = vec![0xff, 0xd8];
    let mut segment = |marker: u8, body: &[u8]| {
        out.extend_from_slice(&[0xff, marker]);
        out.extend_from_slice(&((body.len() + 2) as u16).to_be_bytes());
        out.extend_from_slice(body);
    };
    // APP14 "Adobe": version 100, flags 0 and 0, transform 0.
    segment(0xee, &[b'A', b'd', b'o', b'b', b'e', 0, 100, 0, 0, 0, 0, 0]);
    // One quantisation table: DC 8, so that a DC difference d is a sample value of 128 + d.
    let mut dqt = vec![0u8, 8];
    dqt.extend([1u8; 63]);
    segment(0xdb, &dqt);
    // SOF0: 8 bits, 8 × 8, four components with ids 1..4, 1 × 1 sampling, table 0.
    let mut sof = vec![8, 0, 8, 0, 8, 4];
    for id in 1..=4 {
        sof.extend_from_slice(&[id, 0x11, 0]);
    }
    segment(0xc0, &sof);
    // The DC differences and their categories (the number of bits of |d|).
    let diffs = values.map(|v| i32::from(v) - 128);
    let category = |d: i32| 32 - d.unsigned_abs().leading_zeros();
    let mut cats: Vec<u8> = diffs.iter().map(|&d| category(d) as u8).collect();
    cats.sort_unstable();
    cats.dedup();
    // DC table 0: every category used, each a code of length 3 (never all ones); AC table
    // 0: end-of-block only, code `0`.
    let mut dht = vec![0x00, 0, 0, cats.len() as u8];
    dht.extend([0u8; 13]);
    dht.extend(&cats);
    dht.push(0x10);
    dht.push(1);
    dht.extend([0u8; 15]);
    dht.push(0x00);
    segment(0xc4, &dht);
    // SOS: all four components, tables 0/0, spectral selection 0..63.
    let mut sos = vec![4];
    for id in 1..=4 {
        sos.extend_from_slice(&[id, 0x00]);
    }
    sos.extend_from_slice(&[0, 63, 0]);
    segment(0xda, &sos);
    // The scan: per block, the DC code, the difference's bits (negative: d + 2^c − 1), EOB.
    let mut bits: Vec<bool> = Vec::new();
    let mut put = |value: u32, n: u32| bits.extend((0..n).rev().map(|i| value >> i & 1 == 1));
    for &d in &diffs {
        let c = category(d);
        put(cats.iter().position(|&k| u32::from(k) == c).unwrap() as u32, 3);
        let v = if d < 0 { d + (1 << c) - 1 } else { d };
        put(v as u32, c);
        put(0, 1);
    }
    while !bits.len().is_multiple_of(8) {
        bits.push(true);
    }
    for byte in bits.chunks(8) {
        let b = byte.iter().fold(0u8, |acc, &bit| acc << 1 | u8::from(bit));
        out.push(b);
        if b == 0xff {
            out.push(0);
        }
    }
    out.extend_from_slice(&[0xff, 0xd9]);
    out
}

#[test]
fn a_cmyk_jpeg_decodes_to_rgb() {
    // Stored (inverted) C, M, Y, K: R = C·K/255, G = M·K/255, B = Y·K/255.
    let bytes = cmyk_jpeg([200, 100, 50, 255]);
    assert_eq!(sniff(&bytes), Some(Format::Jpeg));
    let t = dec(&bytes, Usage::Color).unwrap();
    assert_eq!((t.width, t.height), (8, 8));
    for (k, p) in t.levels[0].texels.iter().enumerate() {
        let got = [p[0], p[1], p[2]].map(linear_to_srgb_u8);
        for (g, w) in got.iter().zip([200u8, 100, 50]) {
            assert!(g.abs_diff(w) <= 2, "texel {k}: {got:?}, want [200, 100, 50]");
        }
        assert_eq!(p[3], 1.0);
    }
    // K darkens every channel: half the black plate, half the value.
    let t = dec(&cmyk_jpeg([255, 255, 0, 128]), Usage::Data).unwrap();
    let p = t.levels[0].texel(3, 5);
    for (g, w) in [p[0], p[1], p[2]].iter().zip([128.0 / 255.0, 128.0 / 255.0, 0.0]) {
        assert!((g - w).abs() <= 2.0 / 255.0, "{p:?}");
    }
    // Truncated inside the scan: never a panic; an error names the map. (zune-jpeg today pads
    // the missing bits and decodes without an error, to other colours; cut shorter, as in
    // `a_grey_jpeg_decodes`, it is malformed.)
    match dec(&bytes[..bytes.len() - 4], Usage::Color) {
        Ok(_) => {}
        Err(e) => {
            assert!(e.to_string().starts_with("map.bin: "), "{e}");
            assert_eq!(kind(Err(e)).0, DecodeErrorKind::Malformed);
        }
    }
}
