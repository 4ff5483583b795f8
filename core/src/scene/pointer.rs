//! RFC 6901 JSON pointers: how every scene error says where it is.
//!
//! A pointer is `""` for the whole document, else `/`-separated reference tokens in which `~` is
//! written `~0` and `/` is written `~1` (so a material named `a/b` is `/materials/a~1b`).

use std::fmt::Display;

/// Appends one reference token to `base`, escaping `~` and `/`.
pub(crate) fn join(base: &str, token: impl Display) -> String {
    let token = token.to_string();
    let mut out = String::with_capacity(base.len() + token.len() + 1);
    out.push_str(base);
    out.push('/');
    for c in token.chars() {
        match c {
            '~' => out.push_str("~0"),
            '/' => out.push_str("~1"),
            c => out.push(c),
        }
    }
    out
}

/// The pointer of a `serde_path_to_error` path (map keys, sequence indices and enum variants
/// each become one token).
pub(crate) fn from_path(path: &serde_path_to_error::Path) -> String {
    use serde_path_to_error::Segment;
    path.iter().fold(String::new(), |p, segment| match segment {
        Segment::Seq { index } => join(&p, index),
        Segment::Map { key } => join(&p, key),
        Segment::Enum { variant } => join(&p, variant),
        Segment::Unknown => p,
    })
}

/// The last token of a pointer, unescaped, for messages: `size` for `/objects/0/mesh/plane/size`,
/// `cube[5]` for `/environment/cube/5`.
pub(crate) fn field(pointer: &str) -> String {
    let unescape = |t: &str| t.replace("~1", "/").replace("~0", "~");
    let mut tokens = pointer.rsplit('/');
    let last = tokens.next().unwrap_or("");
    match tokens.next() {
        Some(parent) if !last.is_empty() && last.bytes().all(|b| b.is_ascii_digit()) => {
            format!("{}[{last}]", unescape(parent))
        }
        _ => unescape(last),
    }
}
