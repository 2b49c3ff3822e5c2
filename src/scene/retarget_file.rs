//! The retarget file (`retarget.toml`): which trajectory moves which actor, parsed into the
//! [`Retarget`]s the trajectory stage describes.
//!
//! One table per driven actor, named by its actor name, or per group of actors driven
//! together from one source. A table sways a prop about its pivot, or drives a character:
//! the phase of some of its layers (`layer = ...`) or its position along a path
//! (`to = [dx, dy]`). A character's `path` key in a scene file takes the same source keys
//! ([`parse_path`]).
//!
//! ```toml
//! [flowers]
//! component = "flowers"        # the scene actor (a prop) that sways, or a list of them
//! pivot = [120.0, 410.0]       # pixels in its picture; default: the scene's sway pivot
//! source = "pendulum"          # or "barma:NAME" (a series in the model file), or "sway.csv"
//! amplitude_deg = 8.0          # pendulum only
//! length_m = 1.0               # pendulum only
//! damping = 0.3                # pendulum only (1/s)
//! wind = true                  # pendulum only (on by default)
//! seed = 3                     # wind gusts / innovations; default: from the scene seed
//! column = "theta_deg"         # CSV only: the column of angles in degrees
//! noise = 1.0                  # barma only: innovation scale as a fraction of the fitted C
//! bend = 1.5                   # exponent of the bend with distance from the pivot (0 = rigid)
//! reach = 300.0                # pixels from the pivot to full sway; default: the farthest point
//!
//! [wave]
//! component = "hero"           # a character
//! layer = "arm"                # its layer holding component `arm` (or a list of layers)
//! source = "pendulum"          # also "style:FILE.bvh:KIND" (a motion-capture style value)
//!
//! [stroll]
//! component = "hero"
//! to = [200.0, 0.0]            # the character's path: canvas pixels from where it stands
//! source = "walk.csv"          # any column of numbers, its range mapped onto the path
//! column = "x"
//! ```
//!
//! Parsing validates everything a user can get wrong and names the file and key; it reads
//! no other file. Resolving sources against a scene (which actor, the CSV's column, the
//! model file's series) happens where the scene is known
//! ([`crate::content::scene`]).

use std::collections::BTreeMap;
use std::path::Path;

use glam::Vec2;

use crate::error::InputError;
use crate::input_range::VALUE;
use crate::trajectory::{
    BEND_EXPONENT, PathSpec, Retarget, RetargetDrive, RetargetSource, SwaySettings,
};

/// Parses a retarget file's text; `path` names the file in errors and resolves CSV sources.
pub fn parse_retargets(path: &Path, text: &str) -> Result<Vec<Retarget>, InputError> {
    let table: BTreeMap<String, toml::Value> = toml::from_str(text)
        .map_err(|e| crate::toml_error::input_error(path, text, &e, "retarget TOML"))?;
    if table.is_empty() {
        return Err(InputError::file(
            path,
            "no retargets: give one table per driven actor",
        ));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let retargets: Vec<Retarget> = table
        .iter()
        .map(|(name, value)| parse_one(path, dir, name, value))
        .collect::<Result<_, _>>()?;
    for (i, r) in retargets.iter().enumerate() {
        for c in &r.components {
            let twice = retargets[..i]
                .iter()
                .find(|o| o.components.contains(c) && o.drives.overlaps(&r.drives))
                .map(|o| o.name.as_str())
                .or_else(|| {
                    (r.components.iter().filter(|d| *d == c).count() > 1).then_some(&*r.name)
                });
            if let Some(other) = twice {
                return Err(InputError::key(
                    path,
                    format!("{}.component", r.name),
                    format!(
                        "`{c}` is already driven the same way by table `{other}`; one source \
                         per sway, layer or path"
                    ),
                ));
            }
        }
    }
    Ok(retargets)
}

impl RetargetDrive {
    /// Whether two tables driving the same actor this way and `other` would fight: both
    /// sway it, both move its path, or both drive one of its layers (an actor cannot be a
    /// prop for one table and a character for another either).
    fn overlaps(&self, other: &RetargetDrive) -> bool {
        match (self, other) {
            (RetargetDrive::Layers(a), RetargetDrive::Layers(b)) => a.iter().any(|l| b.contains(l)),
            (RetargetDrive::Path(_), RetargetDrive::Path(_)) => true,
            (RetargetDrive::Sway, _) | (_, RetargetDrive::Sway) => true,
            _ => false,
        }
    }
}

/// Reads and parses a retarget file.
pub fn load_retargets(path: &Path) -> Result<Vec<Retarget>, InputError> {
    let text = crate::input_file::read_text(path)?;
    parse_retargets(path, &text)
}

/// Parses the inline table `value` of key `key` in `file` (a scene) as a character's path:
/// `to = [dx, dy]`, `source` and the source's own keys, optionally `seed`, exactly as a
/// retarget table takes them. Sources resolve beside `file`; errors name `file` and
/// `key.sub_key`.
pub fn parse_path(file: &Path, key: &str, value: &toml::Value) -> Result<PathSpec, InputError> {
    let t = value.as_table().ok_or_else(|| {
        InputError::key(
            file,
            key,
            "must be a table: { to = [dx, dy], source = \"pendulum\", ... }",
        )
    })?;
    let t = Table {
        path: file,
        name: key,
        t,
    };
    let dir = file.parent().unwrap_or(Path::new("."));
    let to = t.vector("to")?.ok_or_else(|| {
        t.error(
            "to",
            "missing: the canvas pixels [dx, dy] to the path's far end",
        )
    })?;
    let (source, source_text, own_keys) = source(&t, dir)?;
    t.known_keys(&PATH_KEYS, own_keys, &source_text)?;
    Ok(PathSpec {
        source,
        to,
        seed: t.seed()?,
    })
}

const COMMON_KEYS: [&str; 6] = ["component", "pivot", "source", "seed", "bend", "reach"];
const CHARACTER_KEYS: [&str; 2] = ["layer", "to"];
const PATH_KEYS: [&str; 3] = ["source", "seed", "to"];
const SWAY_ONLY_KEYS: [&str; 3] = ["pivot", "bend", "reach"];
const PENDULUM_KEYS: [&str; 4] = ["amplitude_deg", "length_m", "damping", "wind"];
const CSV_KEYS: [&str; 1] = ["column"];
const BARMA_KEYS: [&str; 1] = ["noise"];

/// Reads one table's values, naming `file` and `table.key` in every error.
struct Table<'a> {
    path: &'a Path,
    name: &'a str,
    t: &'a toml::Table,
}

impl Table<'_> {
    fn key(&self, k: &str) -> String {
        format!("{}.{k}", self.name)
    }

    fn error(&self, k: &str, what: impl Into<String>) -> InputError {
        InputError::key(self.path, self.key(k), what)
    }

    fn number(&self, k: &str, default: f64) -> Result<f64, InputError> {
        Ok(self.optional_number(k)?.unwrap_or(default))
    }

    /// The number at `k`, if given, within the range every value has ([`VALUE`]).
    fn optional_number(&self, k: &str) -> Result<Option<f64>, InputError> {
        self.t
            .get(k)
            .map(|v| {
                let n = as_number(v).ok_or_else(|| self.error(k, "must be a number"))?;
                VALUE.check(n).map_err(|what| self.error(k, what))
            })
            .transpose()
    }

    fn text(&self, k: &str, what: &str) -> Result<&str, InputError> {
        self.t
            .get(k)
            .and_then(|v| v.as_str())
            .filter(|s| !s.trim().is_empty())
            .ok_or_else(|| self.error(k, what.to_string()))
    }

    /// `[x, y]` in pixels, finite and within [`MAX_OFFSET`].
    fn vector(&self, k: &str) -> Result<Option<Vec2>, InputError> {
        let Some(v) = self.t.get(k) else {
            return Ok(None);
        };
        v.as_array()
            .filter(|a| a.len() == 2)
            .and_then(|a| Some([as_number(&a[0])?, as_number(&a[1])?]))
            .filter(|xy| xy.iter().all(|c| c.abs() <= MAX_OFFSET))
            .map(|[x, y]| Some(Vec2::new(x as f32, y as f32)))
            .ok_or_else(|| {
                self.error(
                    k,
                    format!("must be [x, y] in pixels (finite, within {MAX_OFFSET})"),
                )
            })
    }

    fn seed(&self) -> Result<Option<u64>, InputError> {
        match self.t.get("seed") {
            None => Ok(None),
            Some(v) => Ok(Some(
                v.as_integer()
                    .filter(|i| *i >= 0)
                    .ok_or_else(|| self.error("seed", "must be a whole number >= 0"))?
                    as u64,
            )),
        }
    }

    /// Errors on the first key that is neither in `allowed` nor in `own` (the source's).
    fn known_keys(&self, allowed: &[&str], own: &[&str], source: &str) -> Result<(), InputError> {
        for k in self.t.keys() {
            if allowed.contains(&k.as_str()) || own.contains(&k.as_str()) {
                continue;
            }
            let all = [allowed, &PENDULUM_KEYS, &CSV_KEYS, &BARMA_KEYS].concat();
            let what = if all.contains(&k.as_str()) {
                format!("does not apply to source {source:?}")
            } else if COMMON_KEYS.contains(&k.as_str()) || CHARACTER_KEYS.contains(&k.as_str()) {
                "does not apply here".to_string()
            } else {
                format!("unknown key (known: {})", all.join(", "))
            };
            return Err(self.error(k, what));
        }
        Ok(())
    }
}

/// The farthest a pivot or a path may reach, in pixels (as a scene's positions).
const MAX_OFFSET: f64 = 65_536.0;

fn as_number(v: &toml::Value) -> Option<f64> {
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .filter(|x| x.is_finite())
}

fn parse_one(
    path: &Path,
    dir: &Path,
    name: &str,
    value: &toml::Value,
) -> Result<Retarget, InputError> {
    let t = value
        .as_table()
        .ok_or_else(|| InputError::key(path, name, "must be a table of one driven actor"))?;
    let t = Table { path, name, t };
    let names = |k: &str, what: &str| -> Result<Option<Vec<String>>, InputError> {
        let not_names = || t.error(k, what.to_string());
        let name_of = |v: &toml::Value| {
            v.as_str()
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(str::to_string)
        };
        match t.t.get(k) {
            Some(toml::Value::Array(list)) if !list.is_empty() => list
                .iter()
                .map(|v| name_of(v).ok_or_else(not_names))
                .collect::<Result<_, _>>()
                .map(Some),
            Some(v) => Ok(Some(vec![name_of(v).ok_or_else(not_names)?])),
            None => Ok(None),
        }
    };
    let components = names(
        "component",
        "must be the name of an actor in the scene, or a list of names",
    )?
    .ok_or_else(|| {
        t.error(
            "component",
            "must be the name of an actor in the scene, or a list of names",
        )
    })?;
    let layers = names(
        "layer",
        "must name a layer (one of its components), or a list of them",
    )?;
    let to = t.vector("to")?;
    let drives = match (layers, to) {
        (Some(_), Some(_)) => {
            return Err(t.error(
                "to",
                "give `layer` (drive a layer's phase) or `to` (drive the path), not both",
            ));
        }
        (Some(layers), None) => RetargetDrive::Layers(layers),
        (None, Some(to)) => RetargetDrive::Path(to),
        (None, None) => RetargetDrive::Sway,
    };
    if drives != RetargetDrive::Sway
        && let Some(k) = SWAY_ONLY_KEYS.iter().find(|k| t.t.contains_key(**k))
    {
        return Err(t.error(
            k,
            "applies to a prop's sway, not to a character's layer or path",
        ));
    }
    let pivot = t.vector("pivot")?;
    let bend = t.number("bend", BEND_EXPONENT as f64)?;
    if !(0.0..=4.0).contains(&bend) {
        return Err(t.error("bend", format!("{bend}: must be in [0, 4]")));
    }
    let reach = t.optional_number("reach")?;
    if let Some(r) = reach
        && r <= 1.0
    {
        return Err(t.error("reach", format!("{r}: must exceed 1 pixel")));
    }
    let seed = t.seed()?;
    let (source, source_text, own_keys) = source(&t, dir)?;
    if drives == RetargetDrive::Sway && matches!(source, RetargetSource::Style { .. }) {
        return Err(t.error(
            "source",
            "a style trajectory drives a character's `layer` or path (`to`); for a prop's \
             sway write it as CSV angles with `inbetween style trajectory`",
        ));
    }
    let allowed = [&COMMON_KEYS[..], &CHARACTER_KEYS].concat();
    t.known_keys(&allowed, own_keys, &source_text)?;
    Ok(Retarget {
        name: name.to_string(),
        components,
        drives,
        pivot,
        source,
        bend: bend as f32,
        reach: reach.map(|r| r as f32),
        seed,
    })
}

/// The table's `source` and the keys that belong to it, shared by retarget tables and
/// scene paths: the source, its text as written, and its own keys.
fn source(
    t: &Table,
    dir: &Path,
) -> Result<(RetargetSource, String, &'static [&'static str]), InputError> {
    const KINDS: &str = "\"pendulum\", \"barma:NAME\", \"style:FILE.bvh:KIND\" or a .csv file";
    let source_text = t.text("source", &format!("must be {KINDS}"))?;
    let (source, own_keys): (RetargetSource, &'static [&'static str]) = if source_text == "pendulum"
    {
        (pendulum_source(t)?, &PENDULUM_KEYS)
    } else if let Some(series) = source_text.strip_prefix("barma:") {
        if series.trim().is_empty() {
            return Err(t.error("source", "barma: needs a series name, e.g. barma:bush"));
        }
        let noise = t.number("noise", 1.0)?;
        if !(0.0..=1.0).contains(&noise) {
            return Err(t.error(
                "noise",
                format!("{noise}: must be in [0, 1] (a fraction of the fitted innovation scale)"),
            ));
        }
        let source = RetargetSource::Barma {
            name: series.trim().to_string(),
            noise,
        };
        (source, &BARMA_KEYS)
    } else if let Some(spec) = source_text.strip_prefix("style:") {
        let (file, kind) = spec.rsplit_once(':').ok_or_else(|| {
            t.error(
                "source",
                "a style trajectory is style:FILE.bvh:KIND (KIND: height, reach, stride or speed)",
            )
        })?;
        let bvh = crate::input_file::resolve_inside(dir, file, "the BVH file")
            .map_err(|what| t.error("source", what))?;
        let source = RetargetSource::Style {
            bvh,
            kind: kind.trim().to_string(),
        };
        (source, &[])
    } else if source_text.to_ascii_lowercase().ends_with(".csv") {
        let path = crate::input_file::resolve_inside(dir, source_text, "the CSV")
            .map_err(|what| t.error("source", what))?;
        let column = t
            .text(
                "column",
                "a CSV source needs `column`, the header of its column",
            )?
            .to_string();
        (RetargetSource::Csv { path, column }, &CSV_KEYS)
    } else {
        return Err(t.error("source", format!("{source_text:?}: must be {KINDS}")));
    };
    Ok((source, source_text.to_string(), own_keys))
}

fn pendulum_source(t: &Table) -> Result<RetargetSource, InputError> {
    let defaults = SwaySettings::default();
    let amplitude_deg = t.number("amplitude_deg", defaults.amplitude_rad.to_degrees())?;
    let settings = SwaySettings {
        amplitude_rad: amplitude_deg.to_radians(),
        length_m: t.number("length_m", defaults.length_m)?,
        damping_per_s: t.number("damping", defaults.damping_per_s)?,
        wind: match t.t.get("wind") {
            None => true,
            Some(v) => v
                .as_bool()
                .ok_or_else(|| t.error("wind", "must be true or false"))?,
        },
        ..defaults
    };
    settings.validate().map_err(|e| {
        let (key, problem) = e.key_and_problem();
        t.error(key, problem)
    })?;
    Ok(RetargetSource::Pendulum(settings))
}

#[cfg(test)]
mod tests {
    use super::*;
    use testkit::TempDir;

    const GOOD: &str = r#"
[flowers]
component = "flowers"
pivot = [120, 410.5]
source = "pendulum"
amplitude_deg = 6
seed = 2

[bush]
component = "bush"
source = "barma:bush_sway"
noise = 0.5
bend = 0

[tree]
component = ["tree", "sapling"]
source = "sway.csv"
column = "theta_deg"
reach = 250
"#;

    fn folder() -> TempDir {
        let dir = TempDir::new("retarget").unwrap();
        std::fs::write(dir.path().join("sway.csv"), "t,theta_deg\n0,1\n").unwrap();
        dir
    }

    #[test]
    fn parses_every_source_kind_with_defaults() {
        let dir = folder();
        let r = parse_retargets(&dir.path().join("retarget.toml"), GOOD).unwrap();
        assert_eq!(r.len(), 3);
        let flowers = r.iter().find(|r| r.name == "flowers").unwrap();
        assert_eq!(flowers.pivot, Some(Vec2::new(120.0, 410.5)));
        assert_eq!(flowers.bend, BEND_EXPONENT);
        assert_eq!(flowers.seed, Some(2));
        assert_eq!(flowers.reach, None);
        match &flowers.source {
            RetargetSource::Pendulum(s) => {
                assert!((s.amplitude_rad - 6f64.to_radians()).abs() < 1e-12);
                assert!(s.wind, "wind is on by default");
            }
            other => panic!("{other:?}"),
        }
        let bush = r.iter().find(|r| r.name == "bush").unwrap();
        assert_eq!(
            bush.source,
            RetargetSource::Barma {
                name: "bush_sway".into(),
                noise: 0.5
            }
        );
        assert_eq!((bush.pivot, bush.bend, bush.seed), (None, 0.0, None));
        let tree = r.iter().find(|r| r.name == "tree").unwrap();
        assert_eq!(
            tree.source,
            RetargetSource::Csv {
                path: dir.path().join("sway.csv"),
                column: "theta_deg".into()
            }
        );
        assert_eq!(tree.reach, Some(250.0));
        assert_eq!(tree.components, ["tree", "sapling"]);
        assert_eq!(flowers.components, ["flowers"]);
    }

    #[test]
    fn broken_files_name_the_key() {
        let dir = folder();
        let path = dir.path().join("retarget.toml");
        let head = "[a]\ncomponent = \"x\"\n";
        let cases = [
            ("source = \"wind\"", "a.source"),
            ("pivot = [1]\nsource = \"pendulum\"", "a.pivot"),
            (
                "source = \"pendulum\"\namplitude_deg = 200",
                "a.amplitude_deg`: 200: must be 0 to 85 degrees",
            ),
            ("source = \"pendulum\"\nwnd = 1", "a.wnd"),
            (
                "source = \"pendulum\"\ndamping = 0",
                "a.damping`: 0: must be above 0",
            ),
            ("source = \"pendulum\"\ncolumn = \"x\"", "does not apply"),
            ("source = \"pendulum\"\nbend = -1", "a.bend"),
            ("source = \"pendulum\"\nreach = 0", "a.reach"),
            ("source = \"pendulum\"\nseed = -3", "a.seed"),
            ("source = \"sway.csv\"", "a.column"),
            ("source = \"missing.csv\"\ncolumn = \"x\"", "file not found"),
            (
                "source = \"../sway.csv\"\ncolumn = \"x\"",
                "leaves the scene",
            ),
            ("source = \"barma:\"", "series name"),
            ("source = \"barma:b\"\nnoise = 2", "a.noise"),
            (
                "source = \"pendulum\"\n[b]\ncomponent = \"x\"\nsource = \"pendulum\"",
                "already driven",
            ),
        ];
        for (body, needle) in cases {
            let err = parse_retargets(&path, &format!("{head}{body}"))
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("retarget.toml") && err.contains(needle),
                "{needle}: {err}"
            );
        }
        for (text, needle) in [
            ("[a\ncomponent = 1", "line 1"),
            (
                "[a]\ncomponent = \"x\"\nsource = pendulum",
                "key `a.source`: line 3",
            ),
            ("", "no retargets"),
            ("[a]\npivot = [1, 2]\nsource = \"pendulum\"", "a.component"),
            ("[a]\ncomponent = []\nsource = \"pendulum\"", "a.component"),
            (
                "[a]\ncomponent = [\"x\", 3]\nsource = \"pendulum\"",
                "a.component",
            ),
            (
                "[a]\ncomponent = [\"x\", \"x\"]\nsource = \"pendulum\"",
                "already driven",
            ),
        ] {
            let err = parse_retargets(&path, text).unwrap_err().to_string();
            assert!(err.contains(needle), "{needle}: {err}");
        }
    }

    #[test]
    fn character_tables_drive_layers_or_the_path() {
        let dir = folder();
        std::fs::write(dir.path().join("box.bvh"), "HIERARCHY\n").unwrap();
        let path = dir.path().join("retarget.toml");
        let text = "[wave]\ncomponent = \"hero\"\nlayer = [\"arm\", \"leg\"]\nsource = \"pendulum\"\n\
                    [stroll]\ncomponent = \"hero\"\nto = [200, -10]\nsource = \"style:box.bvh:height\"\n";
        let r = parse_retargets(&path, text).unwrap();
        let wave = r.iter().find(|r| r.name == "wave").unwrap();
        assert_eq!(
            wave.drives,
            RetargetDrive::Layers(vec!["arm".into(), "leg".into()])
        );
        let stroll = r.iter().find(|r| r.name == "stroll").unwrap();
        assert_eq!(stroll.drives, RetargetDrive::Path(Vec2::new(200.0, -10.0)));
        assert_eq!(
            stroll.source,
            RetargetSource::Style {
                bvh: dir.path().join("box.bvh"),
                kind: "height".into()
            }
        );
        let head = "[a]\ncomponent = \"hero\"\nsource = \"pendulum\"\n";
        for (body, needle) in [
            ("layer = \"arm\"\nto = [1, 2]", "a.to`: give `layer`"),
            (
                "layer = \"arm\"\npivot = [1, 2]",
                "a.pivot`: applies to a prop's sway",
            ),
            ("to = [1, 2]\nbend = 1", "a.bend`: applies to a prop's sway"),
            ("to = [1]", "a.to`: must be [x, y]"),
            ("layer = 3", "a.layer`: must name a layer"),
            (
                "layer = \"arm\"\n[b]\ncomponent = \"hero\"\nlayer = [\"leg\", \"arm\"]\nsource = \"pendulum\"",
                "already driven the same way by table `a`",
            ),
        ] {
            let err = parse_retargets(&path, &format!("{head}{body}"))
                .unwrap_err()
                .to_string();
            assert!(err.contains(needle), "{needle}: {err}");
        }
        // One layer and the path of the same character from two tables is fine.
        let both = format!(
            "{head}layer = \"arm\"\n[b]\ncomponent = \"hero\"\nto = [5, 0]\nsource = \"pendulum\"\n"
        );
        assert_eq!(parse_retargets(&path, &both).unwrap().len(), 2);
        let err = parse_retargets(
            &path,
            "[a]\ncomponent = \"bush\"\nsource = \"style:box.bvh:height\"\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("a.source`: a style trajectory drives a character"),
            "{err}"
        );
    }

    #[test]
    fn a_scene_path_takes_the_retarget_source_keys() {
        let dir = folder();
        let scene = dir.path().join("scene.toml");
        let value =
            |text: &str| -> toml::Value { toml::from_str(&format!("path = {text}")).unwrap() };
        let parse = |text: &str| parse_path(&scene, "actor[2].path", &value(text)["path"]);
        let p = parse("{ to = [120, 0], source = \"sway.csv\", column = \"theta_deg\", seed = 3 }")
            .unwrap();
        assert_eq!(p.to, Vec2::new(120.0, 0.0));
        assert_eq!(p.seed, Some(3));
        assert_eq!(
            p.source,
            RetargetSource::Csv {
                path: dir.path().join("sway.csv"),
                column: "theta_deg".into()
            }
        );
        for (text, needle) in [
            (
                "{ source = \"pendulum\" }",
                "key `actor[2].path.to`: missing",
            ),
            ("{ to = [1, 2] }", "key `actor[2].path.source`"),
            (
                "{ to = [1, 2], source = \"pendulum\", amplitude_deg = 99 }",
                "key `actor[2].path.amplitude_deg`: 99",
            ),
            (
                "{ to = [1, 2], source = \"pendulum\", pivot = [1, 2] }",
                "key `actor[2].path.pivot`: does not apply here",
            ),
            (
                "{ to = [1, 2], source = \"pendulum\", column = \"x\" }",
                "does not apply to source",
            ),
            ("[1, 2]", "key `actor[2].path`: must be a table"),
        ] {
            let err = parse(text).unwrap_err().to_string();
            assert!(
                err.contains("scene.toml") && err.contains(needle),
                "{needle}: {err}"
            );
        }
    }
}
