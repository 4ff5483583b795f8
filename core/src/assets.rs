//! The bytes a render may read: uploaded maps and models, by the name the scene uses.
//!
//! **Architecture invariant:** the core never opens a file. The command line fills an `Assets`
//! from the scene's maps folder; the server fills it from the request's uploads.

use std::collections::BTreeMap;
use std::sync::Arc;

/// Named byte blobs.
#[derive(Debug, Clone, Default)]
pub struct Assets {
    files: BTreeMap<String, Arc<[u8]>>,
}

impl Assets {
    /// No assets.
    pub fn new() -> Self {
        Self::default()
    }
    /// Adds (or replaces) `name`.
    pub fn insert(&mut self, name: impl Into<String>, bytes: impl Into<Arc<[u8]>>) {
        self.files.insert(name.into(), bytes.into());
    }
    /// The bytes of `name`, if supplied.
    pub fn get(&self, name: &str) -> Option<&[u8]> {
        self.files.get(name).map(|b| &b[..])
    }
    /// Every name supplied.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.files.keys().map(String::as_str)
    }
    /// Number of assets.
    pub fn len(&self) -> usize {
        self.files.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }
}
