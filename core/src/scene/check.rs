//! The checking primitives validation is built from: one error per field, pointer first.
//!
//! [`Check`] collects errors; each primitive checks one value (or one array, reported at the
//! array's pointer with the component named in the message) and returns whether it passed, so a
//! rule that needs a valid value (`far > near`) runs only when its inputs are sound.

use glam::DVec3;

use super::pointer::field;
use super::types::Scene;
use crate::error::Error;
use crate::limits::Limits;

/// The errors found so far, and the limits checked against.
pub(super) struct Check<'a> {
    pub(super) errors: Vec<Error>,
    pub(super) limits: &'a Limits,
}

impl Check<'_> {
    pub(super) fn scene(&mut self, pointer: &str, message: String) {
        self.errors.push(Error::scene(pointer, message));
    }

    pub(super) fn limit(&mut self, pointer: &str, what: &'static str, actual: u64, limit: u64) {
        self.errors.push(Error::Limit { pointer: pointer.to_owned(), what, actual, limit });
    }

    /// A finite `f32` satisfying `ok`, else one error saying it must be `rule`.
    pub(super) fn num(&mut self, p: &str, v: f32, ok: impl Fn(f32) -> bool, rule: &str) -> bool {
        if !v.is_finite() {
            self.scene(p, format!("`{}` must be a finite number (within ±3.4e38), got {v}", field(p)));
        } else if !ok(v) {
            self.scene(p, format!("`{}` must be {rule}, got {v}", field(p)));
        } else {
            return true;
        }
        false
    }

    /// An array whose every component is finite and satisfies `ok`; one error at the array.
    pub(super) fn nums(&mut self, p: &str, v: &[f32], ok: impl Fn(f32) -> bool, rule: &str) -> bool {
        let name = field(p);
        for (i, &x) in v.iter().enumerate() {
            if !x.is_finite() {
                self.scene(p, format!("`{name}[{i}]` must be a finite number (within ±3.4e38), got {x}"));
                return false;
            }
            if !ok(x) {
                self.scene(p, format!("`{name}[{i}]` must be {rule}, got {x}"));
                return false;
            }
        }
        true
    }

    pub(super) fn any(&mut self, p: &str, v: f32) -> bool {
        self.num(p, v, |_| true, "finite")
    }

    pub(super) fn vec(&mut self, p: &str, v: &[f32]) -> bool {
        self.nums(p, v, |_| true, "finite")
    }

    pub(super) fn colour(&mut self, p: &str, v: &[f32]) -> bool {
        self.nums(p, v, |x| x >= 0.0, "0 or more")
    }

    pub(super) fn int(&mut self, p: &str, v: u64, ok: bool, rule: &str) {
        if !ok {
            self.scene(p, format!("`{}` must be {rule}, got {v}", field(p)));
        }
    }

    /// A size from 1 to `max`: 0 is a scene error, above `max` a limit error.
    pub(super) fn size(&mut self, p: &str, v: u32, what: &'static str, max: u32) {
        if v == 0 {
            self.scene(p, format!("`{}` must be at least 1, got 0", field(p)));
        } else if v > max {
            self.limit(p, what, v.into(), max.into());
        }
    }

    /// A non-zero direction with finite components.
    pub(super) fn direction(&mut self, p: &str, v: &[f32; 3]) -> Option<DVec3> {
        if !self.vec(p, v) {
            return None;
        }
        let d = DVec3::from_array(v.map(f64::from));
        if d == DVec3::ZERO {
            self.scene(p, format!("`{}` must be non-zero, got [0, 0, 0]", field(p)));
            return None;
        }
        Some(d)
    }

    /// A map or model name that is not procedural must be a plain relative file name.
    pub(super) fn asset_name(&mut self, p: &str, name: &str, scene: &Scene) {
        if !scene.maps.contains_key(name)
            && let Err(why) = check_asset_name(name)
        {
            self.scene(p, format!("`{}` is not a usable map or model name ({why}), got {name:?}", field(p)));
        }
    }
}

/// Why `name` cannot name an uploaded file, if it cannot. A name is looked up among the request's
/// uploads or inside the maps folder, so it must stay inside that folder: relative, `/`-separated,
/// no empty, `.` or `..` component, no `\`, `:` or control character, at most 255 bytes.
pub fn check_asset_name(name: &str) -> Result<(), &'static str> {
    if name.is_empty() {
        return Err("it is empty");
    }
    if name.len() > 255 {
        return Err("it is longer than 255 bytes");
    }
    if name.chars().any(|c| c.is_control() || c == '\\' || c == ':') {
        return Err("it has a control character, `\\` or `:`");
    }
    if name.split('/').any(|part| part.is_empty() || part == "." || part == "..") {
        return Err("it must be a relative path with no empty, `.` or `..` component");
    }
    Ok(())
}
