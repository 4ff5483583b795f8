//! The composite expression: how rendered layers (and uploaded images) become the final image.
//!
//! In JSON a leaf is a string (a layer name, or else an uploaded image's name) or
//! `{ "image": NAME, "offset": [x, y] }`; a node is `{ OP: [a, b] }` with OP a Porter-Duff
//! operator. Layers are premultiplied RGBA, so every operator is `c = F·a + G·b`, the same F and
//! G for colour and alpha. serde's derives cannot say "a string, or an object whose one key is
//! the operator", so this file has hand-written `Serialize`, `Deserialize` and `JsonSchema`.

use std::borrow::Cow;
use std::fmt;

use schemars::{JsonSchema, Schema, SchemaGenerator, json_schema};
use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A composite expression (see the module documentation for its JSON form).
#[derive(Debug, Clone, PartialEq)]
pub enum Composite {
    /// A layer's name if some object is in that layer, otherwise an uploaded image's name
    /// (placed at the top-left corner).
    Name(String),
    /// An uploaded image placed with its top-left corner at `offset` pixels.
    Image {
        /// The image's name.
        image: String,
        /// Pixels right and down from the output's top-left corner.
        offset: [i32; 2],
    },
    /// A Porter-Duff operator applied to two operands: `c = F·a + G·b`.
    Op {
        /// The operator.
        op: Operator,
        /// The first operand (the source).
        a: Box<Composite>,
        /// The second operand (the destination).
        b: Box<Composite>,
        /// Written with the operator's alias (`inside`, `outside`): kept so that pointers and
        /// re-serialization match the document.
        alias: bool,
    },
}

/// The Porter-Duff operators; αa and αb are the operands' alphas.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operator {
    /// F = 1, G = 1 − αa.
    Over,
    /// F = αb, G = 0 (alias `inside`).
    In,
    /// F = 1 − αb, G = 0 (alias `outside`).
    Out,
    /// F = αb, G = 1 − αa.
    Atop,
    /// F = 1 − αb, G = 1 − αa.
    Xor,
    /// F = 0, G = 0.
    Clear,
    /// F = 1, G = 0 (the source replaces the destination).
    Set,
}

/// Every operator with its JSON name, aliases last.
const OPERATORS: [(&str, Operator); 9] = [
    ("over", Operator::Over),
    ("in", Operator::In),
    ("out", Operator::Out),
    ("atop", Operator::Atop),
    ("xor", Operator::Xor),
    ("clear", Operator::Clear),
    ("set", Operator::Set),
    ("inside", Operator::In),
    ("outside", Operator::Out),
];

/// The keys an object in a composite may have.
const KEYS: &[&str] =
    &["image", "offset", "over", "in", "out", "atop", "xor", "clear", "set", "inside", "outside"];

impl Operator {
    /// The operator's JSON name (never an alias).
    pub fn name(self) -> &'static str {
        OPERATORS.iter().find(|(_, op)| *op == self).map_or("over", |(n, _)| n)
    }
    /// The operator a JSON key names, aliases included.
    pub fn from_name(name: &str) -> Option<Operator> {
        OPERATORS.iter().find(|(n, _)| *n == name).map(|(_, op)| *op)
    }
    /// The JSON key for this operator: its alias if `alias` and it has one, else its name.
    pub fn key(self, alias: bool) -> &'static str {
        match (self, alias) {
            (Operator::In, true) => "inside",
            (Operator::Out, true) => "outside",
            _ => self.name(),
        }
    }
}

impl Composite {
    /// Operators on the longest path from this node to a leaf (a leaf has depth 0).
    pub fn depth(&self) -> u32 {
        // Iterative, so no input can exhaust the stack.
        let mut deepest = 0;
        let mut stack = vec![(self, 0u32)];
        while let Some((node, d)) = stack.pop() {
            deepest = deepest.max(d);
            if let Composite::Op { a, b, .. } = node {
                stack.push((a, d + 1));
                stack.push((b, d + 1));
            }
        }
        deepest
    }
}

impl Serialize for Composite {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Composite::Name(name) => s.serialize_str(name),
            Composite::Image { image, offset } => {
                let mut m = s.serialize_map(Some(2))?;
                m.serialize_entry("image", image)?;
                m.serialize_entry("offset", offset)?;
                m.end()
            }
            Composite::Op { op, a, b, alias } => {
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry(op.key(*alias), &[a, b])?;
                m.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for Composite {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(CompositeVisitor)
    }
}

struct CompositeVisitor;

impl<'de> Visitor<'de> for CompositeVisitor {
    type Value = Composite;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a layer or image name, {\"image\": name, \"offset\": [x, y]}, or {operator: [a, b]}")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Composite, E> {
        Ok(Composite::Name(v.to_owned()))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Composite, A::Error> {
        let mut image: Option<String> = None;
        let mut offset: Option<[i32; 2]> = None;
        let mut node: Option<Composite> = None;
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "image" if image.is_some() => return Err(de::Error::duplicate_field("image")),
                "offset" if offset.is_some() => return Err(de::Error::duplicate_field("offset")),
                "image" | "offset" if node.is_some() => return Err(mixed()),
                "image" => image = Some(map.next_value()?),
                "offset" => offset = Some(map.next_value()?),
                other => match Operator::from_name(other) {
                    Some(_) if node.is_some() || image.is_some() || offset.is_some() => {
                        return Err(mixed());
                    }
                    Some(op) => {
                        let [a, b]: [Composite; 2] = map.next_value()?;
                        let alias = op.name() != other;
                        node = Some(Composite::Op { op, a: Box::new(a), b: Box::new(b), alias });
                    }
                    None => return Err(de::Error::unknown_field(other, KEYS)),
                },
            }
        }
        match (node, image) {
            (Some(node), _) => Ok(node),
            (None, Some(image)) => Ok(Composite::Image { image, offset: offset.unwrap_or([0, 0]) }),
            (None, None) if offset.is_some() => Err(de::Error::missing_field("image")),
            (None, None) => Err(de::Error::custom(
                "an empty object is no composite expression: expected `image` or one operator",
            )),
        }
    }
}

fn mixed<E: de::Error>() -> E {
    E::custom("a composite node has exactly one key, its operator (or `image` with an optional `offset`)")
}

impl JsonSchema for Composite {
    fn schema_name() -> Cow<'static, str> {
        "Composite".into()
    }

    fn json_schema(generator: &mut SchemaGenerator) -> Schema {
        let me = serde_json::Value::from(generator.subschema_for::<Composite>());
        let mut any_of = vec![
            json_schema!({
                "type": "string",
                "description": "A layer's name if some object is in that layer, otherwise an uploaded image's name.",
            }),
            json_schema!({
                "type": "object",
                "description": "An uploaded image placed with its top-left corner at `offset` pixels.",
                "properties": {
                    "image": { "type": "string", "description": "The image's name." },
                    "offset": { "type": "array", "items": { "type": "integer" }, "minItems": 2, "maxItems": 2,
                                "default": [0, 0], "description": "Pixels right and down." },
                },
                "required": ["image"],
                "additionalProperties": false,
            }),
        ];
        for (name, op) in OPERATORS {
            let description = format!("Porter-Duff `{}`: c = F·a + G·b.", op.name());
            any_of.push(json_schema!({
                "type": "object",
                "description": description,
                "properties": { name: { "type": "array", "items": me.clone(), "minItems": 2, "maxItems": 2 } },
                "required": [name],
                "additionalProperties": false,
            }));
        }
        json_schema!({
            "description": "A composite expression: a leaf (layer or image) or a Porter-Duff operator node.",
            "anyOf": any_of,
        })
    }
}
