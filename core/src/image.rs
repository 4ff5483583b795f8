//! Float images: premultiplied linear RGBA colour and depth, the currency between passes.

/// A premultiplied, linear-light RGBA float image, rows from the top.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbaImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` premultiplied RGBA pixels, row-major from the top.
    pub pixels: Vec<[f32; 4]>,
}

impl RgbaImage {
    /// An image filled with one premultiplied colour.
    pub fn filled(width: u32, height: u32, c: [f32; 4]) -> Self {
        RgbaImage { width, height, pixels: vec![c; width as usize * height as usize] }
    }
    /// The pixel at column `x`, row `y` (from the top).
    pub fn get(&self, x: u32, y: u32) -> [f32; 4] {
        self.pixels[y as usize * self.width as usize + x as usize]
    }
    /// Whether every pixel has alpha 1.
    pub fn is_opaque(&self) -> bool {
        self.pixels.iter().all(|p| p[3] >= 1.0)
    }
}

/// A depth image: window-space depth in [0, 1] (1 = far, nothing drawn), rows from the top.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` depths.
    pub depth: Vec<f32>,
}
