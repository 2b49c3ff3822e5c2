//! Retargets: which trajectory sways which component, read from `retarget.toml`.
//!
//! One table per swaying component:
//!
//! ```toml
//! [flowers]
//! component = "flowers"        # the scene component that sways
//! pivot = [120.0, 410.0]       # pixels in the component's picture (stem base, trunk)
//! source = "pendulum"          # or "barma:NAME" (a series in the model file), or "sway.csv"
//! amplitude_deg = 8.0          # pendulum only
//! length_m = 1.0               # pendulum only
//! damping = 0.3                # pendulum only (1/s)
//! wind = true                  # pendulum only (on by default)
//! seed = 3                     # pendulum only
//! bend = 1.5                   # how fast the bend grows with distance from the pivot
//! reach = 300.0                # pixels from the pivot to the tip (full sway angle there)
//! ```
//!
//! Parsing validates everything a user can get wrong and names the file and key. The sway
//! itself is [`sway_displacements`]: grid-vertex displacements for the warp stage, a rotation
//! about the pivot whose angle grows with the vertex's height above it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::Vec2;

use crate::error::InputError;

use super::sources::SwaySettings;

/// Where a component's sway angle comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum RetargetSource {
    /// A simulated pendulum.
    Pendulum(SwaySettings),
    /// A BARMA series stored in the model file under this name.
    Barma(String),
    /// A CSV file of angles in degrees (first numeric column), resolved beside the
    /// retarget file; looped.
    Csv(PathBuf),
}

/// One swaying component.
#[derive(Debug, Clone, PartialEq)]
pub struct Retarget {
    /// The table's name.
    pub name: String,
    /// The scene component it sways.
    pub component: String,
    /// Pivot in pixels of the component's picture.
    pub pivot: Vec2,
    /// The angle source.
    pub source: RetargetSource,
    /// Exponent of the bend profile: the angle at height h above the pivot is
    /// `angle * (h / reach)^bend` (0 = rigid rotation).
    pub bend: f32,
    /// Height above the pivot (pixels) where the full angle is reached.
    pub reach: f32,
}

/// Parses a retarget file's text; `path` names the file in errors and resolves CSV sources.
pub fn parse_retargets(path: &Path, text: &str) -> Result<Vec<Retarget>, InputError> {
    let table: BTreeMap<String, toml::Value> = toml::from_str(text)
        .map_err(|e| InputError::file(path, format!("not valid TOML: {}", e.message())))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    table
        .iter()
        .map(|(name, value)| parse_one(path, dir, name, value))
        .collect()
}

/// Reads and parses a retarget file.
pub fn load_retargets(path: &Path) -> Result<Vec<Retarget>, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
    parse_retargets(path, &text)
}

const KNOWN_KEYS: [&str; 11] = [
    "component",
    "pivot",
    "source",
    "amplitude_deg",
    "length_m",
    "damping",
    "wind",
    "seed",
    "bend",
    "reach",
    "fps",
];

fn parse_one(
    path: &Path,
    dir: &Path,
    name: &str,
    value: &toml::Value,
) -> Result<Retarget, InputError> {
    let key = |k: &str| format!("{name}.{k}");
    let t = value
        .as_table()
        .ok_or_else(|| InputError::key(path, name, "must be a table of one swaying component"))?;
    if let Some(unknown) = t.keys().find(|k| !KNOWN_KEYS.contains(&k.as_str())) {
        return Err(InputError::key(
            path,
            key(unknown),
            format!("unknown key (known: {})", KNOWN_KEYS.join(", ")),
        ));
    }
    let number = |k: &str, default: Option<f64>| -> Result<f64, InputError> {
        match t.get(k) {
            None => default.ok_or_else(|| InputError::key(path, key(k), "missing")),
            Some(v) => v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .filter(|x| x.is_finite())
                .ok_or_else(|| InputError::key(path, key(k), "must be a number")),
        }
    };
    let component = t
        .get("component")
        .and_then(|v| v.as_str())
        .filter(|s| !s.is_empty())
        .ok_or_else(|| InputError::key(path, key("component"), "must be a component name"))?
        .to_string();
    let pivot = t
        .get("pivot")
        .and_then(|v| v.as_array())
        .filter(|a| a.len() == 2)
        .and_then(|a| {
            let c: Vec<f64> = a
                .iter()
                .filter_map(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .filter(|x| x.is_finite())
                .collect();
            (c.len() == 2).then(|| Vec2::new(c[0] as f32, c[1] as f32))
        })
        .ok_or_else(|| InputError::key(path, key("pivot"), "must be [x, y] in pixels"))?;
    let bend = number("bend", Some(1.5))?;
    if !(0.0..=4.0).contains(&bend) {
        return Err(InputError::key(
            path,
            key("bend"),
            format!("{bend}: must be in [0, 4]"),
        ));
    }
    let reach = number("reach", Some(200.0))?;
    if reach <= 1.0 {
        return Err(InputError::key(
            path,
            key("reach"),
            format!("{reach}: must exceed 1 pixel"),
        ));
    }
    let source_text = t.get("source").and_then(|v| v.as_str()).ok_or_else(|| {
        InputError::key(
            path,
            key("source"),
            "must be \"pendulum\", \"barma:NAME\" or a CSV file",
        )
    })?;
    let source = if source_text == "pendulum" {
        let defaults = SwaySettings::default();
        let settings = SwaySettings {
            amplitude_rad: number("amplitude_deg", Some(defaults.amplitude_rad.to_degrees()))?
                .to_radians(),
            length_m: number("length_m", Some(defaults.length_m))?,
            damping_per_s: number("damping", Some(defaults.damping_per_s))?,
            wind: match t.get("wind") {
                None => true,
                Some(v) => v
                    .as_bool()
                    .ok_or_else(|| InputError::key(path, key("wind"), "must be true or false"))?,
            },
            fps: number("fps", Some(defaults.fps))?,
            seed: match t.get("seed") {
                None => 0,
                Some(v) => v.as_integer().filter(|i| *i >= 0).ok_or_else(|| {
                    InputError::key(path, key("seed"), "must be a whole number >= 0")
                })? as u64,
            },
        };
        super::sources::PendulumSway::new(settings)
            .map_err(|e| InputError::key(path, key("source"), e.to_string()))?;
        RetargetSource::Pendulum(settings)
    } else if let Some(series) = source_text.strip_prefix("barma:") {
        if series.is_empty() {
            return Err(InputError::key(
                path,
                key("source"),
                "barma: needs a series name",
            ));
        }
        RetargetSource::Barma(series.to_string())
    } else if source_text.ends_with(".csv") {
        RetargetSource::Csv(dir.join(source_text))
    } else {
        return Err(InputError::key(
            path,
            key("source"),
            format!("{source_text:?}: must be \"pendulum\", \"barma:NAME\" or a .csv file"),
        ));
    };
    Ok(Retarget {
        name: name.to_string(),
        component,
        pivot,
        source,
        bend: bend as f32,
        reach: reach as f32,
    })
}

/// Grid-vertex displacements of a sway: each vertex rotates about `pivot` by
/// `angle * (h / reach)^bend`, where h is its height above the pivot (y grows down), capped
/// at `angle` beyond `reach`; vertices at or below the pivot stay put. Positive angles sway
/// the tip to the right. Writes one displacement per vertex into `out`; allocates nothing.
pub fn sway_displacements(
    vertices: impl Iterator<Item = Vec2>,
    pivot: Vec2,
    angle_rad: f32,
    bend: f32,
    reach: f32,
    out: &mut [Vec2],
) {
    for (v, d) in vertices.zip(out.iter_mut()) {
        let rel = v - pivot;
        let height = -rel.y;
        if height <= 0.0 {
            *d = Vec2::ZERO;
            continue;
        }
        let u = (height / reach).min(1.0);
        let a = angle_rad * if bend == 0.0 { 1.0 } else { u.powf(bend) };
        // Rotation that moves "up" (negative y) towards +x for a positive angle.
        let (s, c) = a.sin_cos();
        let rotated = Vec2::new(c * rel.x - s * rel.y, s * rel.x + c * rel.y);
        *d = rotated - rel;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[flowers]
component = "flowers"
pivot = [120, 410.5]
source = "pendulum"
amplitude_deg = 6
seed = 2

[bush]
component = "bush"
pivot = [400.0, 500.0]
source = "barma:bush_sway"
bend = 0

[tree]
component = "tree"
pivot = [800, 600]
source = "sway.csv"
"#;

    #[test]
    fn parses_every_source_kind_with_defaults() {
        let r = parse_retargets(Path::new("scenes/garden/retarget.toml"), GOOD).unwrap();
        assert_eq!(r.len(), 3);
        let flowers = r.iter().find(|r| r.name == "flowers").unwrap();
        assert_eq!(flowers.pivot, Vec2::new(120.0, 410.5));
        assert_eq!(flowers.bend, 1.5);
        match &flowers.source {
            RetargetSource::Pendulum(s) => {
                assert!((s.amplitude_rad - 6f64.to_radians()).abs() < 1e-12);
                assert!(s.wind);
                assert_eq!(s.seed, 2);
            }
            other => panic!("{other:?}"),
        }
        let bush = r.iter().find(|r| r.name == "bush").unwrap();
        assert_eq!(bush.source, RetargetSource::Barma("bush_sway".into()));
        let tree = r.iter().find(|r| r.name == "tree").unwrap();
        assert_eq!(
            tree.source,
            RetargetSource::Csv(PathBuf::from("scenes/garden/sway.csv"))
        );
    }

    #[test]
    fn broken_files_name_the_key() {
        let path = Path::new("retarget.toml");
        let cases = [
            (
                "[a]\ncomponent = \"x\"\npivot = [1, 2]\nsource = \"wind\"",
                "a.source",
            ),
            (
                "[a]\ncomponent = \"x\"\npivot = [1]\nsource = \"pendulum\"",
                "a.pivot",
            ),
            ("[a]\npivot = [1, 2]\nsource = \"pendulum\"", "a.component"),
            (
                "[a]\ncomponent = \"x\"\npivot = [1, 2]\nsource = \"pendulum\"\namplitude_deg = 200",
                "amplitude",
            ),
            (
                "[a]\ncomponent = \"x\"\npivot = [1, 2]\nsource = \"pendulum\"\nwnd = 1",
                "a.wnd",
            ),
            (
                "[a]\ncomponent = \"x\"\npivot = [1, 2]\nsource = \"pendulum\"\nbend = -1",
                "a.bend",
            ),
            ("[a\ncomponent = 1", "not valid TOML"),
        ];
        for (text, needle) in cases {
            let err = parse_retargets(path, text).unwrap_err().to_string();
            assert!(
                err.contains("retarget.toml") && err.contains(needle),
                "{needle}: {err}"
            );
        }
    }

    #[test]
    fn sway_rotates_about_the_pivot_and_bends_with_height() {
        let pivot = Vec2::new(100.0, 200.0);
        let vertices = [
            Vec2::new(100.0, 250.0), // below the pivot: still
            Vec2::new(100.0, 100.0), // half reach
            Vec2::new(100.0, 0.0),   // at reach
            Vec2::new(130.0, 0.0),
        ];
        let mut out = [Vec2::ZERO; 4];
        let angle = 0.2f32;
        sway_displacements(vertices.iter().copied(), pivot, angle, 1.0, 200.0, &mut out);
        assert_eq!(out[0], Vec2::ZERO);
        // Rotation keeps the distance to the pivot.
        for (v, d) in vertices.iter().zip(&out).skip(1) {
            let before = (*v - pivot).length();
            let after = (*v + *d - pivot).length();
            assert!((before - after).abs() < 1e-3, "{before} vs {after}");
        }
        // The tip moves right for a positive angle, and by the full angle at reach.
        assert!(out[2].x > 0.0);
        let tip = vertices[2] + out[2] - pivot;
        assert!((tip.x.atan2(-tip.y) - angle).abs() < 1e-5);
        // Half reach with bend 1: half the angle.
        let mid = vertices[1] + out[1] - pivot;
        assert!((mid.x.atan2(-mid.y) - angle / 2.0).abs() < 1e-5);
        // Rigid (bend 0): every vertex above the pivot turns by the full angle.
        sway_displacements(vertices.iter().copied(), pivot, angle, 0.0, 200.0, &mut out);
        let mid = vertices[1] + out[1] - pivot;
        assert!((mid.x.atan2(-mid.y) - angle).abs() < 1e-5);
    }
}
