//! Decoding: uploaded bytes to meshes and images, every size and range checked before use.
//!
//! Nothing here touches the filesystem: an external reference (a glTF buffer URI, say) is
//! resolved against the [`crate::Assets`] of the request and nothing else.

pub mod gltf;
pub mod image;
