//! Cross-crate test support: fixture writers and the rendering harness.

pub mod glb;
pub mod harness;
