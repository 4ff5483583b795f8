//! The maps step: every map a drawn material reads, decoded or generated once per name and
//! usage (colour or data), and the bindings (map index, sampler, coordinate set, transform)
//! that materials carry.

use std::collections::BTreeMap;

use super::super::convert;
use crate::assets::Assets;
use crate::decode::gltf::GltfTextureRef;
use crate::decode::image::decode_image;
use crate::error::{Error, Result};
use crate::limits::Limits;
use crate::scene::{self, Scene};
use crate::shade::TextureBinding;
use crate::texture::{Sampler, Texture, Usage, mip, procedural};

/// The binding of a glTF texture reference whose image is map `first + t.image`: its sampler,
/// coordinate set (0 or 1: the importer refuses others) and transform.
pub(super) fn gltf_binding(maps: &mut MapTable<'_>, first: u32, t: GltfTextureRef) -> TextureBinding {
    let sampler =
        Sampler { filter: t.filter, wrap: t.wrap_s, wrap_v: t.wrap_t, anisotropy: Sampler::MAX_ANISOTROPY };
    TextureBinding {
        uv_set: t.tex_coord.min(1) as u8,
        uv_transform: t.uv_transform,
        ..maps.binding(first + t.image as u32, sampler)
    }
}

/// The maps of a render, each decoded once per name and usage.
pub(super) struct MapTable<'s> {
    scene: &'s Scene,
    assets: &'s Assets,
    limits: &'s Limits,
    index: BTreeMap<(String, bool), u32>,
    /// The maps so far, in the order first bound.
    pub(super) maps: Vec<Texture>,
    /// The name of each.
    pub(super) names: Vec<String>,
}

impl<'s> MapTable<'s> {
    /// No maps yet.
    pub(super) fn new(scene: &'s Scene, assets: &'s Assets, limits: &'s Limits) -> Self {
        MapTable { scene, assets, limits, index: BTreeMap::new(), maps: Vec::new(), names: Vec::new() }
    }

    /// Adds a glTF file's images (decoded by its importer), named `<file>#image<k>`; gives the
    /// index of the first.
    pub(super) fn add_model_images(&mut self, file: &str, images: Vec<Texture>) -> u32 {
        let first = self.maps.len() as u32;
        for (k, image) in images.into_iter().enumerate() {
            self.maps.push(image);
            self.names.push(format!("{file}#image{k}"));
        }
        first
    }

    /// Map `k` read through `sampler` (with texture coordinate set 0, untransformed): a
    /// mip-mapped filter lets its chain be built on demand.
    fn binding(&mut self, k: u32, sampler: Sampler) -> TextureBinding {
        if sampler.needs_mips()
            && let Some(m) = self.maps.get_mut(k as usize)
        {
            m.mips_on_demand();
        }
        TextureBinding { map: k, sampler, uv_set: 0, uv_transform: None }
    }

    /// The binding of the slopes of a scene height map ([`mip::slopes`]: its derivatives along
    /// `u` and `v`, read through the height map's sampler), the height map decoded the first
    /// time and the slopes made once per map and wrap modes.
    pub(super) fn bind_slopes(&mut self, t: &scene::TextureRef) -> Result<TextureBinding> {
        let height = self.bind(t)?;
        let wraps = height.sampler.wraps();
        let key = (format!("{}#slopes {:?} {:?}", t.map, wraps.u, wraps.v), true);
        let k = match self.index.get(&key) {
            Some(&k) => k,
            None => {
                let base = self.maps.get(height.map as usize).and_then(Texture::base);
                let level = base
                    .map(|l| mip::slopes(l, wraps))
                    .ok_or_else(|| Error::Internal(format!("the height map `{}` has no level 0", t.map)))?;
                let k = self.maps.len() as u32;
                self.maps.push(Texture::from_level(level));
                self.names.push(format!("{}#slopes", t.map));
                self.index.insert(key, k);
                k
            }
        };
        Ok(self.binding(k, height.sampler))
    }

    /// The binding for a scene material's texture: the map's index (decoding or generating it
    /// the first time), and its sampler.
    pub(super) fn bind(&mut self, t: &scene::TextureRef) -> Result<TextureBinding> {
        let usage = if t.data { Usage::Data } else { Usage::Color };
        let sampler = convert::sampler(t);
        let key = (t.map.clone(), t.data);
        let k = match self.index.get(&key) {
            Some(&k) => k,
            None => {
                let texture = if let Some(scene::MapDef::Levels(files)) = self.scene.maps.get(&t.map) {
                    let mut levels = Vec::with_capacity(files.len());
                    for file in files {
                        let bytes = self.assets.get(file).ok_or_else(|| Error::MissingAsset {
                            name: file.clone(),
                            pointer: format!("/maps/{}/levels", t.map),
                        })?;
                        let decoded = decode_image(file, bytes, usage, self.limits)?;
                        levels.extend(decoded.levels.into_iter().take(1));
                    }
                    Texture::from_levels(levels).map_err(|e| match e {
                        Error::Decode { kind, message, .. } => {
                            Error::Decode { name: format!("mip chain `{}`", t.map), kind, message }
                        }
                        e => e,
                    })?
                } else if let Some(def) = self.scene.maps.get(&t.map).and_then(convert::procedural) {
                    procedural::generate(&def, usage)
                } else {
                    let bytes = self
                        .assets
                        .get(&t.map)
                        .ok_or_else(|| Error::MissingAsset { name: t.map.clone(), pointer: String::new() })?;
                    decode_image(&t.map, bytes, usage, self.limits)?
                };
                let k = self.maps.len() as u32;
                self.maps.push(texture);
                self.names.push(t.map.clone());
                self.index.insert(key, k);
                k
            }
        };
        Ok(self.binding(k, sampler))
    }
}
