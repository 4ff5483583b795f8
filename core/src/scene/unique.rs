//! Name-keyed objects (`maps`, `materials`) that reject a repeated key.
//!
//! serde_json keeps the last of two equal keys without a word, so a scene with two `"ground"`
//! materials would silently lose one. This deserializer reports the second one instead, at its
//! own pointer (`/materials/ground`): the error is raised while reading that key's value, so
//! `serde_path_to_error` records the key. The field's type (and so its schema) stays a plain
//! `BTreeMap`.

use std::collections::BTreeMap;
use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, DeserializeSeed, MapAccess, Visitor};
use serde::{Deserialize, Deserializer};

/// `deserialize_with` for a `BTreeMap<String, T>` whose keys must be distinct.
pub(crate) fn unique_keys<'de, D, T>(d: D) -> Result<BTreeMap<String, T>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    d.deserialize_map(UniqueVisitor(PhantomData))
}

struct UniqueVisitor<T>(PhantomData<T>);

impl<'de, T: Deserialize<'de>> Visitor<'de> for UniqueVisitor<T> {
    type Value = BTreeMap<String, T>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an object of distinct names")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let mut out = BTreeMap::new();
        while let Some(key) = map.next_key::<String>()? {
            if out.contains_key(&key) {
                return map.next_value_seed(Duplicate(&key, PhantomData));
            }
            let value = map.next_value()?;
            out.insert(key, value);
        }
        Ok(out)
    }
}

/// A value seed that fails, naming the repeated key, without reading the value.
struct Duplicate<'k, V>(&'k str, PhantomData<V>);

impl<'de, V> DeserializeSeed<'de> for Duplicate<'_, V> {
    type Value = V;
    fn deserialize<D: Deserializer<'de>>(self, _: D) -> Result<V, D::Error> {
        Err(de::Error::custom(format!("duplicate name `{}`: each name may appear only once", self.0)))
    }
}
