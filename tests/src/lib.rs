//! Cross-crate test support: fixture writers, the rendering harness, and the S1 reference.

pub mod glb;
pub mod harness;
pub mod random;
pub mod s1;
