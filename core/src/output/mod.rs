//! # Output: sample grids resolved to pixels, pixels encoded to bytes
//!
//! - [`resolve`]: the box filter from a tile's s×s samples per pixel to pixels (premultiplied,
//!   so coverage at edges becomes fractional alpha) and the nearest depth per pixel.
//! - [`encode`]: premultiplied linear float images to 8-bit PNG (sRGB or linear numbers,
//!   un-premultiplied with exact rounding, alpha kept) or to float EXR (premultiplied, linear).

pub mod encode;
pub mod resolve;
