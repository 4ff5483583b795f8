//! # Compositing: premultiplied linear float layers, Porter-Duff operators
//!
//! Every operator is `c = F·c_f + G·c_g` on premultiplied RGBA (the same rule for all four
//! channels), with `F` and `G` from the table below; `f` is the foreground (first operand),
//! `g` the background (second).
//!
//! | operator | F | G |
//! |---|---|---|
//! | over | 1 | 1 − α_f |
//! | in | α_g | 0 |
//! | out | 1 − α_g | 0 |
//! | atop | α_g | 1 − α_f |
//! | xor | 1 − α_g | 1 − α_f |
//! | clear | 0 | 0 |
//! | set | 1 | 0 |

use glam::Vec4;

use crate::image::RgbaImage;

/// A Porter-Duff operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operator {
    /// f over g.
    Over,
    /// f inside g.
    In,
    /// f outside g.
    Out,
    /// f atop g.
    Atop,
    /// f xor g.
    Xor,
    /// Nothing.
    Clear,
    /// f alone.
    Set,
}

impl Operator {
    /// The factors (F, G) for foreground alpha `af` and background alpha `ag`.
    #[inline]
    pub fn factors(self, af: f32, ag: f32) -> (f32, f32) {
        match self {
            Operator::Over => (1.0, 1.0 - af),
            Operator::In => (ag, 0.0),
            Operator::Out => (1.0 - ag, 0.0),
            Operator::Atop => (ag, 1.0 - af),
            Operator::Xor => (1.0 - ag, 1.0 - af),
            Operator::Clear => (0.0, 0.0),
            Operator::Set => (1.0, 0.0),
        }
    }

    /// Composites one pixel.
    #[inline]
    pub fn pixel(self, f: [f32; 4], g: [f32; 4]) -> [f32; 4] {
        let (a, b) = self.factors(f[3], g[3]);
        [a * f[0] + b * g[0], a * f[1] + b * g[1], a * f[2] + b * g[2], a * f[3] + b * g[3]]
    }

    /// Composites two images of the same size into `g` (the background operand, in place).
    pub fn apply_into(self, f: &RgbaImage, g: &mut RgbaImage) {
        debug_assert_eq!((f.width, f.height), (g.width, g.height));
        for (d, &s) in g.pixels.iter_mut().zip(&f.pixels) {
            *d = self.pixel(s, *d);
        }
    }
}

/// [`Operator::Over`]`.pixel(c, bg)` (F = 1, G = 1 − α_c) for every sample of `row`, as one vector
/// expression (`1·c` is `c`, so the values are the same).
#[inline]
pub fn over_row(row: &mut [[f32; 4]], bg: [f32; 4]) {
    let bg = Vec4::from_array(bg);
    for c in row {
        let f = Vec4::from_array(*c);
        *c = (f + bg * (1.0 - f.w)).to_array();
    }
}
