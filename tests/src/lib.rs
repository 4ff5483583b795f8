//! Cross-crate test support: fixture writers, the rendering harness, and the S1 and S2
//! references.

pub mod glb;
pub mod harness;
pub mod operators;
pub mod random;
pub mod s1;
pub mod s2;
