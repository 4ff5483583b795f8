//! OpenEXR: the bytes of one map and the [`Limits`] in; a one-level linear [`Texture`] out
//! (whatever the usage). Every part's header is checked before any pixel is read, then the
//! first RGB(A) or Y(A) part is decoded single-threaded and pedantically through `exr`.

use std::io::Cursor;

use super::sanitize;
use super::size::check_size;
use crate::error::{DecodeErrorKind, Error, Result};
use crate::limits::Limits;
use crate::texture::Texture;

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

pub(super) fn decode_exr(name: &str, bytes: &[u8], limits: &Limits) -> Result<Texture> {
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
