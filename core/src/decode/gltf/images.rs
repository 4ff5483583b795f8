//! The images of a glTF model: which ones the imported materials use, where their bytes are,
//! the budget they must fit, and their decoding (once per image and usage).
//!
//! Takes the (image, usage) pairs the materials noted in [`ImageUses`]; gives one level-0
//! [`Texture`] per pair, in the order the pairs were first noted. Every header is read and
//! checked against the limits before any image is decoded.

use std::borrow::Cow;
use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};

use ::image::{ImageFormat, ImageReader};

use super::uris::{UriOwner, is_data_uri, resolve_uri, show_uri};
use super::{Importer, unsupported};
use crate::assets::Assets;
use crate::decode::image::{BYTES_PER_TEXEL, Format, check_size, decode_image, sniff};
use crate::error::{Error, Result};
use crate::limits::Limits;
use crate::texture::{Texture, Usage};

/// The decoded images of one model may take at most this many times
/// [`Limits::max_map_bytes`] in all (16 bytes per texel, level 0 only), on top of each image
/// fitting the map limits on its own: room for four maximal maps, say base colour and normal
/// maps for two materials (1 GiB with the default limits). Mip chains, which the renderer may
/// add, take a third more.
pub const IMAGE_BUDGET_FACTOR: u64 = 4;

/// The images the imported materials use, each with the usage it is decoded for, in order of
/// first use: the `k`-th pair becomes `GltfModel::images[k]`.
#[derive(Debug, Default)]
pub(super) struct ImageUses {
    order: Vec<(usize, Usage)>,
    slots: HashMap<(usize, bool), usize>,
}

impl ImageUses {
    /// The index in `GltfModel::images` of glTF image `image` decoded for `usage`.
    pub(super) fn slot(&mut self, image: usize, usage: Usage) -> usize {
        let next = self.order.len();
        match self.slots.entry((image, usage == Usage::Data)) {
            Entry::Occupied(e) => *e.get(),
            Entry::Vacant(e) => {
                self.order.push((image, usage));
                *e.insert(next)
            }
        }
    }
}

/// Width and height from an image's header, without decoding it; `None` if the header cannot
/// be read (decoding then reports why) or the format is not PNG or JPEG.
fn header_size(bytes: &[u8]) -> Option<(u64, u64)> {
    let format = match sniff(bytes)? {
        Format::Png => ImageFormat::Png,
        Format::Jpeg => ImageFormat::Jpeg,
        Format::Exr => return None,
    };
    // As decode_image does: a panic inside a decoder is an unreadable header, not a crash.
    let read = || ImageReader::with_format(Cursor::new(bytes), format).into_dimensions().ok();
    let (width, height) = catch_unwind(AssertUnwindSafe(read)).ok().flatten()?;
    Some((u64::from(width), u64::from(height)))
}

impl<'a> Importer<'a> {
    /// The name image `i` goes by in errors: the model, the index, and its name or upload URI.
    fn image_label(&self, i: usize) -> String {
        let image = self.root.images.get(i);
        let what =
            image.and_then(|im| im.name.clone().or_else(|| im.uri.clone().filter(|u| !is_data_uri(u))));
        match what {
            Some(what) => format!("{} image {i} {}", self.name, show_uri(&what)),
            None => format!("{} image {i}", self.name),
        }
    }

    /// The encoded bytes of image `i`: from its buffer view, a data URI or an upload.
    fn image_bytes(&self, i: usize, assets: &'a Assets) -> Result<Cow<'_, [u8]>> {
        let image =
            self.root.images.get(i).ok_or_else(|| self.malformed(format!("image {i} does not exist")))?;
        match (&image.uri, image.buffer_view) {
            (Some(uri), None) => resolve_uri(self.name, UriOwner::Image(i), uri, assets),
            (None, Some(view)) => Ok(Cow::Borrowed(self.view(view.value(), &format!("image {i}"))?.1)),
            (Some(_), Some(_)) => {
                Err(self.malformed(format!("image {i} has both a uri and a bufferView; it must have one")))
            }
            (None, None) => Err(self.malformed(format!("image {i} has neither a uri nor a bufferView"))),
        }
    }

    /// Decodes every image in `uses`, after checking all their headers against the limits and
    /// the model's budget ([`IMAGE_BUDGET_FACTOR`]).
    pub(super) fn decode_images(
        &self,
        uses: &ImageUses,
        assets: &'a Assets,
        limits: &Limits,
    ) -> Result<Vec<Texture>> {
        // The encoded bytes of each used image, once (a data URI is base64-decoded once even if
        // the image is decoded twice).
        let mut encoded: HashMap<usize, Cow<'_, [u8]>> = HashMap::new();
        for &(image, _) in &uses.order {
            if let Entry::Vacant(e) = encoded.entry(image) {
                e.insert(self.image_bytes(image, assets)?);
            }
        }
        let bytes_of = |image: usize| encoded.get(&image).map_or(&[][..], |b| &b[..]);

        // Headers first: each image against the map limits, then all of them against the budget.
        let budget = limits.max_map_bytes.saturating_mul(IMAGE_BUDGET_FACTOR);
        let over_budget = |actual: u64| Error::Limit {
            pointer: String::new(),
            what: "decoded image bytes in glTF",
            actual,
            limit: budget,
        };
        let mut total = 0u64;
        for &(image, _) in &uses.order {
            let bytes = bytes_of(image);
            if sniff(bytes) == Some(Format::Exr) {
                return Err(unsupported(
                    &self.image_label(image),
                    "is an OpenEXR image; glTF images must be PNG or JPEG",
                ));
            }
            // An unreadable header is left for the decoder below to report.
            if let Some((width, height)) = header_size(bytes) {
                check_size(&self.image_label(image), width, height, limits)?;
                total = total.saturating_add(width.saturating_mul(height).saturating_mul(BYTES_PER_TEXEL));
                if total > budget {
                    return Err(over_budget(total));
                }
            }
        }

        let mut out = Vec::with_capacity(uses.order.len());
        let mut decoded = 0u64;
        for &(image, usage) in &uses.order {
            let texture = decode_image(&self.image_label(image), bytes_of(image), usage, limits)?;
            // Again from the decoded sizes, in case a header was read differently above.
            let size = u64::from(texture.width) * u64::from(texture.height) * BYTES_PER_TEXEL;
            decoded = decoded.saturating_add(size);
            if decoded > budget {
                return Err(over_budget(decoded));
            }
            out.push(texture);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use base64::Engine as _;
    use serde_json::{Value, json};

    use super::super::{AlphaMode, GltfModel, import_model};
    use super::*;
    use crate::color::srgb_u8_to_linear;
    use crate::error::DecodeErrorKind;
    use crate::texture::{Filter, Wrap};

    fn png(width: u32, height: u32, texel: [u8; 4]) -> Vec<u8> {
        let texels = texel.repeat((width * height) as usize);
        let img = ::image::RgbaImage::from_raw(width, height, texels).unwrap();
        let mut out = Vec::new();
        img.write_to(&mut Cursor::new(&mut out), ImageFormat::Png).unwrap();
        out
    }

    fn data_uri(media_type: &str, bytes: &[u8]) -> String {
        format!("data:{media_type};base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes))
    }

    /// A triangle with TEXCOORD_0, drawn once per material (primitive `i` uses material `i`).
    fn model(materials: Value, textures: Value, images: Value) -> Value {
        let mut bin: Vec<u8> = [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        bin.extend([0.0f32, 0.0, 1.0, 0.0, 0.0, 1.0].iter().flat_map(|f| f.to_le_bytes()));
        let count = materials.as_array().map_or(0, Vec::len);
        let primitives: Vec<Value> = (0..count)
            .map(|m| json!({"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": m}))
            .collect();
        json!({
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": primitives}],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                 "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]},
                {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}
            ],
            "bufferViews": [
                {"buffer": 0, "byteOffset": 0, "byteLength": 36},
                {"buffer": 0, "byteOffset": 36, "byteLength": 24}
            ],
            "buffers": [{"byteLength": bin.len(), "uri": data_uri("application/octet-stream", &bin)}],
            "materials": materials,
            "textures": textures,
            "images": images,
        })
    }

    fn run_with(doc: &Value, assets: &Assets, limits: &Limits) -> Result<GltfModel> {
        import_model("model.gltf", &serde_json::to_vec(doc).unwrap(), assets, limits)
    }

    fn run(doc: &Value) -> Result<GltfModel> {
        run_with(doc, &Assets::new(), &Limits::default())
    }

    fn decode_error(r: Result<GltfModel>) -> (String, DecodeErrorKind, String) {
        match r {
            Err(Error::Decode { name, kind, message }) => (name, kind, message),
            other => panic!("expected a decode error, got {other:?}"),
        }
    }

    #[test]
    fn one_image_is_decoded_once_per_usage() {
        // Two materials share image 0 as colour; the second also uses it as its normal map.
        let doc = model(
            json!([
                {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}},
                {"pbrMetallicRoughness": {"baseColorTexture": {"index": 1}},
                 "normalTexture": {"index": 1, "scale": 0.5}}
            ]),
            json!([{"source": 0}, {"source": 0, "sampler": 0}]),
            json!([{"uri": data_uri("image/png", &png(2, 3, [128, 64, 255, 200]))}]),
        );
        let mut doc = doc;
        doc["samplers"] = json!([{"magFilter": 9728, "minFilter": 9728, "wrapS": 33071, "wrapT": 33648}]);
        let model = run(&doc).unwrap();
        assert_eq!(model.images.len(), 2, "one colour and one data decoding");
        let [a, b] = [&model.primitives[0].material, &model.primitives[1].material];
        let (color, normal) = (a.base_color_texture.unwrap(), b.normal_texture.unwrap());
        assert_eq!(color.image, 0);
        assert_eq!(b.base_color_texture.unwrap().image, 0, "the same colour decoding");
        assert_eq!(normal.image, 1);
        assert_eq!(
            (color.filter, color.wrap_s, color.wrap_t),
            (Filter::Trilinear, Wrap::Repeat, Wrap::Repeat)
        );
        assert_eq!(
            (normal.filter, normal.wrap_s, normal.wrap_t),
            (Filter::Nearest, Wrap::Clamp, Wrap::Mirror)
        );
        assert_eq!((color.scale, normal.scale, normal.tex_coord), (1.0, 0.5, 0));
        let texel = |i: usize| model.images[i].base().unwrap().texel(1, 2);
        assert_eq!(texel(0), [srgb_u8_to_linear(128), srgb_u8_to_linear(64), 1.0, 200.0 / 255.0]);
        assert_eq!(texel(1), [128.0 / 255.0, 64.0 / 255.0, 1.0, 200.0 / 255.0]);
        assert_eq!((model.images[0].width, model.images[0].height), (2, 3));
        assert!(!model.images[0].has_mips(), "no mip chain: the renderer builds it if needed");
    }

    #[test]
    fn images_nothing_imported_uses_are_never_read() {
        // Image 1 is garbage and image 2 is not uploaded: neither is used by a drawn material
        // (material 1 is nobody's, and texture 2 is no material's).
        let mut doc = model(
            json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]),
            json!([{"source": 0}, {"source": 1}, {"source": 2}]),
            json!([
                {"uri": data_uri("image/png", &png(1, 1, [0; 4]))},
                {"uri": data_uri("image/png", b"not a png")},
                {"uri": "missing.png"}
            ]),
        );
        doc["materials"]
            .as_array_mut()
            .unwrap()
            .push(json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 1}}}));
        let model = run(&doc).unwrap();
        assert_eq!(model.images.len(), 1);
        assert_eq!(model.primitives[0].material.normal_texture, None);
        // A reference to texture 2 (with either texture coordinate set) reads the missing upload.
        for tex_coord in [0, 1] {
            doc["materials"][0]["normalTexture"] = json!({"index": 2, "texCoord": tex_coord});
            match run(&doc) {
                Err(Error::MissingAsset { name, pointer }) => {
                    assert_eq!((name.as_str(), pointer.as_str()), ("missing.png", "/images/2/uri"))
                }
                other => panic!("texCoord {tex_coord}: {other:?}"),
            }
        }
    }

    #[test]
    fn alpha_modes() {
        let doc = model(
            json!([
                {},
                {"alphaMode": "OPAQUE", "alphaCutoff": 0.9},
                {"alphaMode": "MASK"},
                {"alphaMode": "MASK", "alphaCutoff": 0.25},
                {"alphaMode": "BLEND"}
            ]),
            json!([]),
            json!([]),
        );
        let modes: Vec<AlphaMode> =
            run(&doc).unwrap().primitives.iter().map(|p| p.material.alpha_mode).collect();
        assert_eq!(
            modes,
            [
                AlphaMode::Opaque,
                AlphaMode::Opaque,
                AlphaMode::Mask(0.5),
                AlphaMode::Mask(0.25),
                AlphaMode::Blend
            ]
        );
        let mut bad = doc.clone();
        bad["materials"][3]["alphaCutoff"] = json!(-0.5);
        let (_, kind, message) = decode_error(run(&bad));
        assert_eq!(kind, DecodeErrorKind::Malformed);
        assert!(message.contains("/materials/3/alphaCutoff"), "{message}");
        let mut bad = doc;
        bad["materials"][4]["alphaMode"] = json!("ADDITIVE");
        assert_eq!(decode_error(run(&bad)).1, DecodeErrorKind::Malformed);
    }

    #[test]
    fn the_budget_is_checked_from_headers_before_any_decoding() {
        // Five distinct 64×64 images whose pixel data is corrupt: decoding any would fail, but
        // the budget (4 × one 64×64 map) is over first.
        let mut broken = png(64, 64, [9, 9, 9, 255]);
        let len = broken.len();
        broken.truncate(len - 20);
        let images: Vec<Value> = (0..5).map(|_| json!({"uri": data_uri("image/png", &broken)})).collect();
        let textures: Vec<Value> = (0..5).map(|i| json!({"source": i})).collect();
        let materials: Vec<Value> =
            (0..5).map(|i| json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": i}}})).collect();
        let doc = model(json!(materials), json!(textures), json!(images));
        let limits = Limits { max_map_bytes: 64 * 64 * 16, ..Limits::default() };
        match run_with(&doc, &Assets::new(), &limits) {
            Err(Error::Limit { pointer, what, actual, limit }) => {
                assert_eq!((pointer.as_str(), what), ("", "decoded image bytes in glTF"));
                assert_eq!((actual, limit), (5 * 65536, IMAGE_BUDGET_FACTOR * 65536));
            }
            other => panic!("{other:?}"),
        }
        // Within the budget, the corrupt data is reported, naming the image.
        let limits = Limits { max_map_bytes: 2 * 64 * 64 * 16, ..Limits::default() };
        let (name, kind, _) = decode_error(run_with(&doc, &Assets::new(), &limits));
        assert_eq!((name.as_str(), kind), ("model.gltf image 0", DecodeErrorKind::Malformed));
        // One image over the map limits on its own is TooLarge, naming it.
        let limits = Limits { max_map_side: 32, ..Limits::default() };
        let (name, kind, message) = decode_error(run_with(&doc, &Assets::new(), &limits));
        assert_eq!((name.as_str(), kind), ("model.gltf image 0", DecodeErrorKind::TooLarge), "{message}");
    }

    #[test]
    fn image_sources() {
        let material = json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]);
        let bytes = png(1, 1, [255, 0, 0, 255]);
        for media_type in ["image/png", "IMAGE/PNG", "application/octet-stream", "image/jpeg"] {
            let doc = model(
                material.clone(),
                json!([{"source": 0}]),
                json!([{"uri": data_uri(media_type, &bytes)}]),
            );
            assert_eq!(run(&doc).unwrap().images.len(), 1, "{media_type}");
        }
        let doc =
            model(material.clone(), json!([{"source": 0}]), json!([{"uri": data_uri("text/plain", &bytes)}]));
        assert!(decode_error(run(&doc)).2.starts_with("image 0 uri"));
        // An upload, by its percent-decoded name; the error names the image by its uri.
        let doc = model(material.clone(), json!([{"source": 0}]), json!([{"uri": "maps/red%20tile.png"}]));
        let mut assets = Assets::new();
        assets.insert("maps/red tile.png", bytes.clone());
        assert_eq!(run_with(&doc, &assets, &Limits::default()).unwrap().images.len(), 1);
        let mut assets = Assets::new();
        assets.insert("maps/red tile.png", b"GIF89a".to_vec());
        let (name, kind, _) = decode_error(run_with(&doc, &assets, &Limits::default()));
        assert_eq!(
            (name.as_str(), kind),
            ("model.gltf image 0 \"maps/red%20tile.png\"", DecodeErrorKind::UnsupportedFormat)
        );
        // Both or neither of uri and bufferView.
        let both = json!([{"uri": data_uri("image/png", &bytes), "bufferView": 0, "mimeType": "image/png"}]);
        let doc = model(material.clone(), json!([{"source": 0}]), both);
        assert!(decode_error(run(&doc)).2.contains("both a uri and a bufferView"));
        let doc = model(material.clone(), json!([{"source": 0}]), json!([{"name": "nothing"}]));
        assert!(decode_error(run(&doc)).2.contains("neither a uri nor a bufferView"));
        // OpenEXR is an image format Tessel reads, but not a glTF one.
        let doc = model(
            material,
            json!([{"source": 0}]),
            json!([{"name": "hdr", "uri": data_uri("image/png", b"v/1\x01\x02\0\0\0")}]),
        );
        let (name, kind, message) = decode_error(run(&doc));
        assert_eq!(
            (name.as_str(), kind),
            ("model.gltf image 0 \"hdr\"", DecodeErrorKind::UnsupportedFormat),
            "{message}"
        );
    }

    #[test]
    fn texture_indices_name_their_pointer() {
        let png = data_uri("image/png", &png(1, 1, [0; 4]));
        let cases = [
            (
                json!([{"normalTexture": {"index": 3}}]),
                json!([{"source": 0}]),
                "/materials/0/normalTexture/index: texture 3 does not exist (there are 1)",
            ),
            (
                json!([{"occlusionTexture": {"index": 1}}]),
                json!([{"source": 0}]),
                "/materials/0/occlusionTexture/index",
            ),
            (
                json!([{}]),
                json!([{"source": 0, "sampler": 2}]),
                "/textures/0/sampler: sampler 2 does not exist (there are 0)",
            ),
            (json!([{}]), json!([{"source": 5}]), "/textures/0/source: image 5 does not exist (there are 1)"),
            (json!([{}]), json!([{}]), "/textures/0/source: the texture has no source image"),
        ];
        for (materials, textures, needle) in cases {
            let doc = model(materials, textures, json!([{"uri": png}]));
            let (_, kind, message) = decode_error(run(&doc));
            assert_eq!(kind, DecodeErrorKind::Malformed);
            assert!(message.contains(needle), "{message:?} does not contain {needle:?}");
        }
        let doc = model(json!([{}]), json!([]), json!([{"bufferView": 7, "mimeType": "image/png"}]));
        assert!(
            decode_error(run(&doc))
                .2
                .contains("/images/0/bufferView: bufferView 7 does not exist (there are 2)")
        );
    }
}
