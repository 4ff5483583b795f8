//! Validation of the named things: procedural `maps` and `materials` (see `validate.rs`).

use super::check::{Check, check_asset_name};
use super::material::{MapDef, Material, ReflectionSource};
use super::pointer::join;
use super::types::Scene;
use super::validate::{MAX_DISPLACEMENT_LEVEL, MAX_MIP_LEVELS, MAX_OCTAVES};

impl Check<'_> {
    pub(super) fn map(&mut self, p: &str, name: &str, map: &MapDef) {
        if name.is_empty() {
            self.scene(p, "a map name must not be empty".into());
        }
        let kind = match map {
            MapDef::Checker(_) => "checker",
            MapDef::Gradient(_) => "gradient",
            MapDef::Noise(_) => "noise",
            MapDef::Levels(_) => "levels",
        };
        let p = &join(p, kind);
        if let MapDef::Levels(files) = map {
            let rule = format!("from 1 to {MAX_MIP_LEVELS} file names");
            let n = files.len() as u64;
            self.int(p, n, (1..=MAX_MIP_LEVELS as u64).contains(&n), &rule);
            for (i, file) in files.iter().enumerate() {
                if let Err(why) = check_asset_name(file) {
                    self.scene(&join(p, i), format!("`{file}` is not a usable file name ({why})"));
                }
            }
            return;
        }
        self.size(&join(p, "size"), map.size(), "map side", self.limits.max_map_side);
        match map {
            MapDef::Checker(m) => {
                let rule = format!("from 1 to `size` ({})", m.size);
                self.int(&join(p, "checks"), m.checks.into(), (1..=m.size.max(1)).contains(&m.checks), &rule);
                self.colour(&join(p, "a"), &m.a);
                self.colour(&join(p, "b"), &m.b);
            }
            MapDef::Gradient(m) => {
                self.colour(&join(p, "from"), &m.from);
                self.colour(&join(p, "to"), &m.to);
            }
            MapDef::Noise(m) => {
                self.num(&join(p, "scale"), m.scale, |v| v > 0.0, "greater than 0");
                let rule = format!("from 1 to {MAX_OCTAVES}");
                self.int(
                    &join(p, "octaves"),
                    m.octaves.into(),
                    (1..=MAX_OCTAVES).contains(&m.octaves),
                    &rule,
                );
                self.colour(&join(p, "low"), &m.low);
                self.colour(&join(p, "high"), &m.high);
            }
            MapDef::Levels(_) => {}
        }
    }

    pub(super) fn material(&mut self, p: &str, m: &Material, scene: &Scene) {
        self.colour(&join(p, "color"), &m.color);
        self.num(&join(p, "alpha"), m.alpha, |v| (0.0..=1.0).contains(&v), "from 0 to 1");
        self.num(&join(p, "specular"), m.specular, |v| v >= 0.0, "0 or more");
        self.num(&join(p, "shininess"), m.shininess, |v| v >= 0.0, "0 or more");
        if let Some(t) = &m.texture {
            let p = &join(p, "texture");
            self.asset_name(&join(p, "map"), &t.map, scene);
            self.int(
                &join(p, "anisotropy"),
                t.anisotropy.into(),
                (1..=16).contains(&t.anisotropy),
                "from 1 to 16",
            );
        }
        if let Some(b) = &m.bump {
            let p = &join(p, "bump");
            if b.source().is_none() {
                let given = [&b.height, &b.vectors, &b.normal].iter().filter(|n| n.is_some()).count();
                self.scene(
                    p,
                    format!("`bump` needs exactly one of `height`, `vectors` or `normal`, got {given}"),
                );
            }
            for (key, name) in [("height", &b.height), ("vectors", &b.vectors), ("normal", &b.normal)] {
                if let Some(name) = name {
                    self.asset_name(&join(p, key), name, scene);
                }
            }
            self.any(&join(p, "scale"), b.scale);
        }
        if let Some(d) = &m.displacement {
            let p = &join(p, "displacement");
            self.asset_name(&join(p, "map"), &d.map, scene);
            self.any(&join(p, "scale"), d.scale);
            self.num(&join(p, "max_edge_px"), d.max_edge_px, |v| v > 0.0, "greater than 0 pixels");
            if let Some(level) = d.level {
                let rule = format!("from 0 to {MAX_DISPLACEMENT_LEVEL}");
                self.int(&join(p, "level"), level.into(), level <= MAX_DISPLACEMENT_LEVEL, &rule);
            }
        }
        if let Some(r) = &m.reflection {
            let p = &join(p, "reflection");
            self.num(&join(p, "strength"), r.strength, |v| (0.0..=1.0).contains(&v), "from 0 to 1");
            if r.source == ReflectionSource::Environment && scene.environment.is_none() {
                let message =
                    "`source` is `environment` but the scene has no `environment` (or use `dynamic`)";
                self.scene(&join(p, "source"), message.into());
            }
            self.size(&join(p, "size"), r.size, "dynamic cube face size", self.limits.max_cube_face);
        }
    }
}
