//! Where a JSON pointer (RFC 6901, as the service's problem documents carry) lands in the
//! editor's text: a small scanner over the JSON that follows the pointer's tokens and returns the
//! byte offset of the member's key (or the array element), so the error can be shown on its line.
//! When the pointer goes deeper than the text (a missing field), the deepest existing part is
//! found.

/// A place in the text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Location {
    /// Byte offset of the key (object member) or value (array element).
    pub offset: usize,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub column: usize,
    /// Whether every token of the pointer was found (false: `offset` is its deepest existing part).
    pub exact: bool,
}

/// Splits a pointer into its unescaped tokens (`~1` is `/`, `~0` is `~`).
pub fn tokens(pointer: &str) -> Vec<String> {
    if pointer.is_empty() {
        return Vec::new();
    }
    pointer.trim_start_matches('/').split('/').map(|t| t.replace("~1", "/").replace("~0", "~")).collect()
}

/// Where `pointer` lands in `text`, or `None` if the text is not JSON up to there.
pub fn locate(text: &str, pointer: &str) -> Option<Location> {
    let toks = tokens(pointer);
    let mut s = Scanner { b: text.as_bytes(), i: 0 };
    s.ws();
    let mut at = s.i;
    let mut exact = true;
    for tok in &toks {
        match s.b.get(s.i) {
            Some(b'{') => match s.find_member(tok) {
                Some(key_at) => at = key_at,
                None => {
                    exact = false;
                    break;
                }
            },
            Some(b'[') => match tok.parse::<usize>().ok().and_then(|n| s.find_element(n)) {
                Some(el_at) => at = el_at,
                None => {
                    exact = false;
                    break;
                }
            },
            _ => {
                exact = false;
                break;
            }
        }
    }
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    Some(Location { offset: at, line, column, exact })
}

/// The byte range of 1-based `line` in `text` (without its newline).
pub fn line_range(text: &str, line: usize) -> std::ops::Range<usize> {
    let mut start = 0;
    for (n, l) in text.split_inclusive('\n').enumerate() {
        if n + 1 == line {
            return start..start + l.trim_end_matches(['\n', '\r']).len();
        }
        start += l.len();
    }
    text.len()..text.len()
}

struct Scanner<'a> {
    b: &'a [u8],
    i: usize,
}

impl Scanner<'_> {
    fn ws(&mut self) {
        while self.b.get(self.i).is_some_and(|c| c.is_ascii_whitespace()) {
            self.i += 1;
        }
    }

    /// At `{`: moves to the value of member `key` and returns the key's offset.
    fn find_member(&mut self, key: &str) -> Option<usize> {
        self.i += 1;
        loop {
            self.ws();
            match self.b.get(self.i)? {
                b'}' => return None,
                b',' => {
                    self.i += 1;
                    continue;
                }
                b'"' => {}
                _ => return None,
            }
            let key_at = self.i;
            let k = self.string()?;
            self.ws();
            if self.b.get(self.i) != Some(&b':') {
                return None;
            }
            self.i += 1;
            self.ws();
            if k == key {
                return Some(key_at);
            }
            self.skip_value()?;
        }
    }

    /// At `[`: moves to element `n` and returns its offset.
    fn find_element(&mut self, n: usize) -> Option<usize> {
        self.i += 1;
        let mut index = 0;
        loop {
            self.ws();
            match self.b.get(self.i)? {
                b']' => return None,
                b',' => {
                    self.i += 1;
                    continue;
                }
                _ => {}
            }
            if index == n {
                return Some(self.i);
            }
            self.skip_value()?;
            index += 1;
        }
    }

    /// Reads a string at `"`, unescaped.
    fn string(&mut self) -> Option<String> {
        self.i += 1;
        let mut out = Vec::new();
        while let Some(&c) = self.b.get(self.i) {
            self.i += 1;
            match c {
                b'"' => return String::from_utf8(out).ok(),
                b'\\' => {
                    let e = *self.b.get(self.i)?;
                    self.i += 1;
                    match e {
                        b'n' => out.push(b'\n'),
                        b't' => out.push(b'\t'),
                        b'r' => out.push(b'\r'),
                        b'b' => out.push(8),
                        b'f' => out.push(12),
                        b'u' => {
                            let hex = std::str::from_utf8(self.b.get(self.i..self.i + 4)?).ok()?;
                            self.i += 4;
                            let ch = char::from_u32(u32::from_str_radix(hex, 16).ok()?).unwrap_or('\u{fffd}');
                            out.extend_from_slice(ch.to_string().as_bytes());
                        }
                        other => out.push(other),
                    }
                }
                _ => out.push(c),
            }
        }
        None
    }

    fn skip_value(&mut self) -> Option<()> {
        self.ws();
        match *self.b.get(self.i)? {
            b'"' => self.string().map(|_| ()),
            open @ (b'{' | b'[') => {
                let close = if open == b'{' { b'}' } else { b']' };
                self.i += 1;
                loop {
                    self.ws();
                    match *self.b.get(self.i)? {
                        c if c == close => {
                            self.i += 1;
                            return Some(());
                        }
                        b',' | b':' => self.i += 1,
                        _ => self.skip_value()?,
                    }
                }
            }
            _ => {
                let start = self.i;
                while self.b.get(self.i).is_some_and(|c| !b",}] \t\r\n".contains(c)) {
                    self.i += 1;
                }
                (self.i > start).then_some(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"{
  "image": { "width": 0, "height": 2 },
  "materials": {
    "a/b": { "texture": { "map": "tiles", "filter": "cubic" } }
  },
  "objects": [
    { "mesh": "x" },
    { "mesh": { "sphere": { "radius": -1 } } }
  ]
}"#;

    #[test]
    fn pointers_land_on_their_key_or_element() {
        let l = locate(TEXT, "/image/width").unwrap();
        assert_eq!((l.line, l.column, l.exact), (2, 14, true));
        assert_eq!(&TEXT[l.offset..l.offset + 7], "\"width\"");
        let l = locate(TEXT, "/materials/a~1b/texture/filter").unwrap();
        assert_eq!((l.line, l.exact), (4, true));
        assert!(TEXT[l.offset..].starts_with("\"filter\""));
        let l = locate(TEXT, "/objects/1/mesh/sphere/radius").unwrap();
        assert_eq!((l.line, l.exact), (8, true));
        assert!(TEXT[l.offset..].starts_with("\"radius\""));
        let l = locate(TEXT, "/objects/0").unwrap();
        assert_eq!(l.line, 7);
    }

    #[test]
    fn a_missing_field_lands_on_its_deepest_existing_parent() {
        let l = locate(TEXT, "/image/samples").unwrap();
        assert_eq!((l.line, l.exact), (2, false));
        assert!(TEXT[l.offset..].starts_with("\"image\""));
        let l = locate(TEXT, "/objects/9/mesh").unwrap();
        assert_eq!((l.line, l.exact), (6, false));
        assert_eq!(locate(TEXT, "").unwrap().offset, 0);
    }

    #[test]
    fn line_ranges() {
        assert_eq!(&TEXT[line_range(TEXT, 2)], r#"  "image": { "width": 0, "height": 2 },"#);
        assert_eq!(line_range(TEXT, 99), TEXT.len()..TEXT.len());
        assert_eq!(tokens("/a~1b/~0c"), ["a/b", "~c"]);
    }
}
