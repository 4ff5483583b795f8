//! The embedded default scene and the maps and models it names: what `tessel` renders and
//! serves when it is given nothing, shared by the command line and the service (neither
//! imports the other for it).

/// The default scene, embedded.
pub const DEFAULT_SCENE: &str = include_str!("../../fixtures/default/scene.json");

/// The maps and models the default scene names, embedded with it.
pub const DEFAULT_ASSETS: &[(&str, &[u8])] = &[
    ("Duck.glb", include_bytes!("../../fixtures/gltf/Duck.glb")),
    ("badge.png", include_bytes!("../../fixtures/default/badge.png")),
];

/// The default scene's assets.
pub fn default_assets() -> tessel_core::Assets {
    let mut a = tessel_core::Assets::new();
    for (name, bytes) in DEFAULT_ASSETS {
        a.insert(*name, bytes.to_vec());
    }
    a
}
