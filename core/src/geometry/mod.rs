//! Geometry: the meshes a scene draws, in object space, and their placement in the world.

pub mod camera;
pub mod mesh;
pub mod primitives;
pub mod tangents;
pub mod tessellate;

pub use mesh::Mesh;
