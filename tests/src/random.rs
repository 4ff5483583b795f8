//! Seedable random inputs for tests and benches: pixels, premultiplied or not, and pixmaps.

use tiny_skia::{Pixmap, PremultipliedColorU8};

/// SplitMix64: small, seedable, good enough for test inputs.
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn bits(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1), every value exact in f32.
    pub fn unit(&mut self) -> f32 {
        (self.bits() >> 40) as f32 / (1u32 << 24) as f32
    }
    /// An alpha in [0, 1], exactly 0 and exactly 1 one time in 16 each.
    pub fn alpha(&mut self) -> f32 {
        match self.bits() % 16 {
            0 => 0.0,
            1 => 1.0,
            _ => self.unit(),
        }
    }
    /// A premultiplied pixel: alpha in [0, 1], every colour channel at most alpha.
    pub fn premul(&mut self) -> [f32; 4] {
        let a = self.alpha();
        [a * self.unit(), a * self.unit(), a * self.unit(), a]
    }
    /// A premultiplied 8-bit pixel (alpha 0 and 255 one time in 8 each).
    pub fn premul8(&mut self) -> [u8; 4] {
        let a = match self.bits() % 8 {
            0 => 0,
            1 => 255,
            _ => (self.bits() % 256) as u8,
        };
        let mut c = || (self.bits() % (u64::from(a) + 1)) as u8;
        [c(), c(), c(), a]
    }
}

/// A `w × h` pixmap of [`Rng::premul8`] pixels.
pub fn random_pixmap(rng: &mut Rng, w: u32, h: u32) -> Pixmap {
    let mut p = Pixmap::new(w, h).expect("pixmap");
    for px in p.pixels_mut() {
        let [r, g, b, a] = rng.premul8();
        *px = PremultipliedColorU8::from_rgba(r, g, b, a).expect("premultiplied");
    }
    p
}
