//! Retargets: which trajectory sways which component, read from `retarget.toml`.
//!
//! One table per swaying component (a prop of the scene, named by its actor name), or per
//! group of props that sway together from one source:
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
//! ```
//!
//! Parsing validates everything a user can get wrong and names the file and key; it reads
//! no other file. Resolving sources against a scene (which actor, the CSV's column, the
//! model file's series) happens where the scene is known
//! ([`crate::runtime::scene_content`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::Vec2;

use crate::error::InputError;

use super::sources::{BEND_EXPONENT, SwaySettings};

/// Where a component's sway angle comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum RetargetSource {
    /// A simulated pendulum (its `fps` and `seed` are set when the scene is known).
    Pendulum(SwaySettings),
    /// A BARMA series stored in the model file under this name, forecast with innovations
    /// of `noise` times the fitted innovation scale.
    Barma {
        /// The series' name in the model file.
        name: String,
        /// Innovation scale as a fraction of the fitted `C` (0: deterministic).
        noise: f64,
    },
    /// A column of angles in degrees from a CSV file inside the scene's folder, one row per
    /// frame, looped seamlessly.
    Csv {
        /// The CSV file, resolved beside the retarget file.
        path: PathBuf,
        /// The column's header name.
        column: String,
    },
}

/// One swaying component.
#[derive(Debug, Clone, PartialEq)]
pub struct Retarget {
    /// The table's name.
    pub name: String,
    /// The scene actors (props) it sways, all from the same source.
    pub components: Vec<String>,
    /// Pivot in pixels of each component's picture; `None` keeps each one's scene sway
    /// pivot.
    pub pivot: Option<Vec2>,
    /// The angle source.
    pub source: RetargetSource,
    /// Exponent of the bend profile: the angle at distance d from the pivot is
    /// `angle * min(d / reach, 1)^bend` (0 = rigid rotation).
    pub bend: f32,
    /// Distance from the pivot (pixels) where the full angle is reached; `None`: the
    /// farthest point of the picture's grid.
    pub reach: Option<f32>,
    /// Seed of the source's randomness (wind gusts, innovations); `None` derives it from
    /// the scene seed and the actor.
    pub seed: Option<u64>,
}

/// Parses a retarget file's text; `path` names the file in errors and resolves CSV sources.
pub fn parse_retargets(path: &Path, text: &str) -> Result<Vec<Retarget>, InputError> {
    let table: BTreeMap<String, toml::Value> = toml::from_str(text)
        .map_err(|e| crate::toml_error::input_error(path, text, &e, "retarget TOML"))?;
    if table.is_empty() {
        return Err(InputError::file(
            path,
            "no retargets: give one table per swaying component",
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
                .find(|o| o.components.contains(c))
                .map(|o| o.name.as_str())
                .or_else(|| {
                    (r.components.iter().filter(|d| *d == c).count() > 1).then_some(&*r.name)
                });
            if let Some(other) = twice {
                return Err(InputError::key(
                    path,
                    format!("{}.component", r.name),
                    format!("`{c}` is already swayed by table `{other}`; one source per component"),
                ));
            }
        }
    }
    Ok(retargets)
}

/// Reads and parses a retarget file.
pub fn load_retargets(path: &Path) -> Result<Vec<Retarget>, InputError> {
    let text = crate::input_file::read_text(path)?;
    parse_retargets(path, &text)
}

const COMMON_KEYS: [&str; 6] = ["component", "pivot", "source", "seed", "bend", "reach"];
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
        match self.t.get(k) {
            None => Ok(default),
            Some(v) => as_number(v).ok_or_else(|| self.error(k, "must be a number")),
        }
    }

    fn optional_number(&self, k: &str) -> Result<Option<f64>, InputError> {
        self.t
            .get(k)
            .map(|v| as_number(v).ok_or_else(|| self.error(k, "must be a number")))
            .transpose()
    }

    fn text(&self, k: &str, what: &str) -> Result<&str, InputError> {
        self.t
            .get(k)
            .and_then(|v| v.as_str())
            .filter(|s| !s.trim().is_empty())
            .ok_or_else(|| self.error(k, what.to_string()))
    }
}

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
        .ok_or_else(|| InputError::key(path, name, "must be a table of one swaying component"))?;
    let t = Table { path, name, t };
    let not_names = || {
        t.error(
            "component",
            "must be the name of a prop in the scene, or a list of names",
        )
    };
    let name_of = |v: &toml::Value| {
        v.as_str()
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(str::to_string)
    };
    let components: Vec<String> = match t.t.get("component") {
        Some(toml::Value::Array(list)) if !list.is_empty() => list
            .iter()
            .map(|v| name_of(v).ok_or_else(not_names))
            .collect::<Result<_, _>>()?,
        Some(v) => vec![name_of(v).ok_or_else(not_names)?],
        None => return Err(not_names()),
    };
    let pivot = match t.t.get("pivot") {
        None => None,
        Some(v) => Some(
            v.as_array()
                .filter(|a| a.len() == 2)
                .and_then(|a| {
                    Some(Vec2::new(
                        as_number(&a[0])? as f32,
                        as_number(&a[1])? as f32,
                    ))
                })
                .ok_or_else(|| t.error("pivot", "must be [x, y] in pixels"))?,
        ),
    };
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
    let seed = match t.t.get("seed") {
        None => None,
        Some(v) => Some(
            v.as_integer()
                .filter(|i| *i >= 0)
                .ok_or_else(|| t.error("seed", "must be a whole number >= 0"))? as u64,
        ),
    };
    let source_text = t.text(
        "source",
        "must be \"pendulum\", \"barma:NAME\" or a CSV file",
    )?;
    let (source, own_keys): (RetargetSource, &[&str]) = if source_text == "pendulum" {
        (pendulum_source(&t)?, &PENDULUM_KEYS)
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
    } else if source_text.to_ascii_lowercase().ends_with(".csv") {
        let path = crate::input_file::resolve_inside(dir, source_text, "the CSV")
            .map_err(|what| t.error("source", what))?;
        let column = t
            .text(
                "column",
                "a CSV source needs `column`, the header of its angle column",
            )?
            .to_string();
        (RetargetSource::Csv { path, column }, &CSV_KEYS)
    } else {
        return Err(t.error(
            "source",
            format!("{source_text:?}: must be \"pendulum\", \"barma:NAME\" or a .csv file"),
        ));
    };
    for k in t.t.keys() {
        if COMMON_KEYS.contains(&k.as_str()) || own_keys.contains(&k.as_str()) {
            continue;
        }
        let all = [&COMMON_KEYS[..], &PENDULUM_KEYS, &CSV_KEYS, &BARMA_KEYS].concat();
        let what = if all.contains(&k.as_str()) {
            format!("does not apply to source {source_text:?}")
        } else {
            format!("unknown key (known: {})", all.join(", "))
        };
        return Err(t.error(k, what));
    }
    Ok(Retarget {
        name: name.to_string(),
        components,
        pivot,
        source,
        bend: bend as f32,
        reach: reach.map(|r| r as f32),
        seed,
    })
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
    use crate::testdata::TempDir;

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
                "already swayed",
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
                "already swayed",
            ),
        ] {
            let err = parse_retargets(&path, text).unwrap_err().to_string();
            assert!(err.contains(needle), "{needle}: {err}");
        }
    }
}
