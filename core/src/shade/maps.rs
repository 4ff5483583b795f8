//! The maps a pass samples: the scene's (decoded or generated at prepare) and the frame's
//! (written by an earlier pass of the same frame: a shadow map, a cube face).
//!
//! **Takes** both tables; **gives** map `k` of one index space, the scene's first: a material's
//! [`super::TextureBinding::map`] names either kind the same way, and either is read through
//! the same [`crate::texture::Sampler`]s.

use crate::texture::Texture;

/// The maps one pass may sample.
#[derive(Debug, Clone, Copy)]
pub struct Maps<'a> {
    scene: &'a [Texture],
    frame: &'a [Option<Texture>],
}

impl<'a> Maps<'a> {
    /// The scene's maps (indices `0..scene.len()`), then the frame's (from `scene.len()`; a
    /// slot not written yet this frame reads as missing).
    pub fn new(scene: &'a [Texture], frame: &'a [Option<Texture>]) -> Self {
        Maps { scene, frame }
    }

    /// The scene's maps only.
    pub fn scene(scene: &'a [Texture]) -> Self {
        Maps { scene, frame: &[] }
    }

    /// Map `k`, or `None` if there is no such map (yet).
    #[inline(always)]
    pub fn get(&self, k: u32) -> Option<&'a Texture> {
        let k = k as usize;
        match self.scene.get(k) {
            Some(t) => Some(t),
            None => self.frame.get(k - self.scene.len())?.as_ref(),
        }
    }
}
