//! The composite pass: the scene's composite expression over rendered layers and uploaded images.
//!
//! [`plan`] (in the untimed setup) resolves the expression's leaves: a name that some object's
//! layer has is that layer, any other name (or `{ "image": ..., "offset": ... }`) an uploaded
//! image, decoded once and converted to premultiplied linear RGBA (PNG/JPEG: straight alpha,
//! sRGB-decoded, then multiplied by alpha; EXR: taken as premultiplied, as OpenEXR stores it). A
//! bare image name must have the output's size; an image placed with an `offset` may have any
//! size, and is transparent outside its rectangle.
//!
//! [`CompositePlan::pixel`] evaluates the tree for one pixel, `c = F·a + G·b` at every node
//! ([`crate::composite::Operator`]): no intermediate image is ever made, so a deep expression
//! costs time, not memory, and the pass parallelises over rows like any other.

use std::collections::BTreeMap;

use crate::assets::Assets;
use crate::composite::Operator;
use crate::decode::image::{Format, decode_image, sniff};
use crate::error::{Error, Result};
use crate::image::RgbaImage;
use crate::limits::Limits;
use crate::scene::Composite;
use crate::texture::Usage;

/// A resolved composite expression.
#[derive(Debug, Clone, PartialEq)]
pub enum Node {
    /// Layer `i` of [`crate::passes::Prepared::layers`].
    Layer(usize),
    /// Image `i` of [`CompositePlan::images`], its top-left corner at `offset`.
    Image {
        /// Index into [`CompositePlan::images`].
        image: usize,
        /// Pixels right and down.
        offset: [i32; 2],
    },
    /// `c = F·a + G·b`.
    Op {
        /// The operator.
        op: Operator,
        /// First operand (the source).
        a: Box<Node>,
        /// Second operand (the destination).
        b: Box<Node>,
    },
}

/// The composite of a prepared scene: the tree and the images its leaves read.
#[derive(Debug, Clone, PartialEq)]
pub struct CompositePlan {
    /// The expression.
    pub root: Node,
    /// Uploaded images, premultiplied linear, at their own sizes.
    pub images: Vec<RgbaImage>,
    /// The name of each of `images`.
    pub image_names: Vec<String>,
}

/// The layer names a composite expression reads, in document order (each once).
pub fn referenced_layers<'a>(root: &'a Composite, layers: &[&str]) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    let mut stack = vec![root];
    while let Some(node) = stack.pop() {
        match node {
            Composite::Name(n) if layers.contains(&n.as_str()) && !out.contains(&n.as_str()) => out.push(n),
            Composite::Op { a, b, .. } => {
                stack.push(b);
                stack.push(a);
            }
            _ => {}
        }
    }
    out
}

/// Resolves `root` against the layer names (in [`crate::passes::Prepared::layers`] order) and the
/// uploads, for an output of `width × height`.
pub fn plan(
    root: &Composite,
    layers: &[&str],
    assets: &Assets,
    limits: &Limits,
    (width, height): (u32, u32),
) -> Result<CompositePlan> {
    let mut images = Vec::new();
    let mut image_names = Vec::new();
    let mut decoded: BTreeMap<String, usize> = BTreeMap::new();
    let mut load = |name: &str, pointer: &str, placed: bool| -> Result<usize> {
        let k = match decoded.get(name) {
            Some(&k) => k,
            None => {
                let bytes = assets
                    .get(name)
                    .ok_or_else(|| Error::MissingAsset { name: name.into(), pointer: pointer.into() })?;
                let premultiplied = sniff(bytes) == Some(Format::Exr);
                let texture = decode_image(name, bytes, Usage::Color, limits)?;
                let level = texture.levels.into_iter().next().ok_or_else(|| {
                    Error::Internal(format!("decoding `{name}` gave an image without texels"))
                })?;
                let pixels = level
                    .texels
                    .into_iter()
                    .map(|t| if premultiplied { t } else { [t[0] * t[3], t[1] * t[3], t[2] * t[3], t[3]] })
                    .collect();
                images.push(RgbaImage { width: level.width, height: level.height, pixels });
                image_names.push(name.to_owned());
                decoded.insert(name.to_owned(), images.len() - 1);
                images.len() - 1
            }
        };
        let img = &images[k];
        if !placed && (img.width, img.height) != (width, height) {
            return Err(Error::scene(
                pointer,
                format!(
                    "the image `{name}` is {}×{} but the output is {width}×{height}: an image of \
                     another size needs {{\"image\": \"{name}\", \"offset\": [x, y]}}",
                    img.width, img.height
                ),
            ));
        }
        Ok(k)
    };
    // Recursion is bounded by the validated composite depth (`Limits::max_composite_depth`).
    fn resolve(
        node: &Composite,
        pointer: String,
        layers: &[&str],
        load: &mut dyn FnMut(&str, &str, bool) -> Result<usize>,
    ) -> Result<Node> {
        Ok(match node {
            Composite::Name(n) => match layers.iter().position(|l| l == n) {
                Some(i) => Node::Layer(i),
                None => Node::Image { image: load(n, &pointer, false)?, offset: [0, 0] },
            },
            Composite::Image { image, offset } => {
                Node::Image { image: load(image, &format!("{pointer}/image"), true)?, offset: *offset }
            }
            Composite::Op { op, a, b, alias } => {
                let p = format!("{pointer}/{}", op.key(*alias));
                Node::Op {
                    op: super::convert::operator(*op),
                    a: Box::new(resolve(a, format!("{p}/0"), layers, load)?),
                    b: Box::new(resolve(b, format!("{p}/1"), layers, load)?),
                }
            }
        })
    }
    let root = resolve(root, "/composite".into(), layers, &mut load)?;
    Ok(CompositePlan { root, images, image_names })
}

impl CompositePlan {
    /// The composite at pixel `(x, y)` (index `k` in the output), reading `layers[i]` for
    /// [`Node::Layer`]`(i)`.
    #[inline]
    pub fn pixel(&self, layers: &[&RgbaImage], x: u32, y: u32, k: usize) -> [f32; 4] {
        self.eval(&self.root, layers, x, y, k)
    }

    fn eval(&self, node: &Node, layers: &[&RgbaImage], x: u32, y: u32, k: usize) -> [f32; 4] {
        match node {
            Node::Layer(i) => layers.get(*i).and_then(|l| l.pixels.get(k)).copied().unwrap_or([0.0; 4]),
            Node::Image { image, offset } => {
                let Some(img) = self.images.get(*image) else { return [0.0; 4] };
                let (ix, iy) = (i64::from(x) - i64::from(offset[0]), i64::from(y) - i64::from(offset[1]));
                if ix < 0 || iy < 0 || ix >= i64::from(img.width) || iy >= i64::from(img.height) {
                    return [0.0; 4];
                }
                img.pixels.get(iy as usize * img.width as usize + ix as usize).copied().unwrap_or([0.0; 4])
            }
            Node::Op { op, a, b } => op.pixel(self.eval(a, layers, x, y, k), self.eval(b, layers, x, y, k)),
        }
    }
}
