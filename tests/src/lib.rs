//! Cross-crate test support: fixture writers and the rendering harness.


pub mod harness;
pub mod glb;
