//! Retarget resolution: a retarget file's tables applied to a scene's motions, resolved
//! against the prepared scene (actor names, layers, picture grids) on the watcher thread.

use std::path::Path;
use std::sync::Arc;

use glam::Vec2;

use crate::error::InputError;
use crate::render::{
    PreparedActor, PreparedCharacter, PreparedProp, PreparedScene, PreparedSway, reach,
};
use crate::trajectory::{
    Retarget, RetargetDrive, RetargetSource, SwaySettings, block_seed, load_series, read_csv_column,
};

use super::actor::ActorMotion;
use super::drive::{DriveOrigin, PATH_CLAMP, PathMotion};
use super::from_scene::PATH_STREAM;
use super::model::{MAX_SERIES_ANGLE_RAD, Motion};

/// Seed stream of a retarget driving layer `l` of actor `i` (its own, apart from the
/// layer's forecast and the path).
fn layer_drive_stream(i: usize, l: usize) -> u64 {
    block_seed(block_seed(i as u64, PATH_STREAM), l as u64 + 1)
}

/// The motions after applying `retargets` (read from `path`) to `base`, the scene's own:
/// each retarget replaces the sway of the prop it names, or the phase source of the
/// character layers it names, or the character's path; everything else keeps its scene
/// motion. `names` are the actors' names in scene order. Reads CSV and BVH sources, and
/// `model_file` for `barma:NAME` sources. Errors name the retarget file and key.
pub fn retargeted(
    path: &Path,
    model_file: &Path,
    retargets: &[Retarget],
    prepared: &PreparedScene,
    names: &[String],
    base: &[ActorMotion],
) -> Result<Vec<ActorMotion>, InputError> {
    let mut out = base.to_vec();
    for (r, component) in retargets
        .iter()
        .flat_map(|r| r.components.iter().map(move |c| (r, c)))
    {
        let key = |k: &str| format!("{}.{k}", r.name);
        let i = names.iter().position(|n| n == component).ok_or_else(|| {
            let of_kind = |character: bool| {
                names
                    .iter()
                    .zip(&prepared.actors)
                    .filter(|(_, a)| matches!(a, PreparedActor::Character(_)) == character)
                    .map(|(n, _)| n.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            InputError::key(
                path,
                key("component"),
                format!(
                    "no actor `{}` in the scene (props: {}; characters: {})",
                    component,
                    of_kind(false),
                    of_kind(true)
                ),
            )
        })?;
        let seed = r
            .seed
            .unwrap_or_else(|| block_seed(prepared.seed, i as u64));
        let origin = DriveOrigin {
            file: path,
            key: &r.name,
            model_file,
            scene_fps: prepared.fps,
        };
        match (&prepared.actors[i], &r.drives) {
            (PreparedActor::Prop(prop), RetargetDrive::Sway) => {
                out[i] = retargeted_sway(
                    (path, model_file),
                    r,
                    (prop, prepared.fps),
                    (i, component),
                    seed,
                )?;
            }
            (PreparedActor::Prop(_), drives) => {
                let k = if matches!(drives, RetargetDrive::Path(_)) {
                    "to"
                } else {
                    "layer"
                };
                return Err(InputError::key(
                    path,
                    key(k),
                    format!(
                        "`{component}` is a prop: `layer` and `to` drive a character (a prop \
                         sways about its pivot)"
                    ),
                ));
            }
            (PreparedActor::Character(c), RetargetDrive::Sway) => {
                return Err(InputError::key(
                    path,
                    key("component"),
                    format!(
                        "`{component}` is a character: give `layer = NAME` to drive a layer's \
                         phase (its layers: {}) or `to = [dx, dy]` to drive its path",
                        layer_names(c)
                    ),
                ));
            }
            (PreparedActor::Character(c), RetargetDrive::Layers(wanted)) => {
                for name in wanted {
                    let l = c
                        .layers
                        .iter()
                        .position(|layer| layer.components.iter().any(|n| n == name))
                        .ok_or_else(|| {
                            InputError::key(
                                path,
                                key("layer"),
                                format!(
                                    "no layer of `{component}` holds a component `{name}` \
                                     (its layers: {})",
                                    layer_names(c)
                                ),
                            )
                        })?;
                    let stream = r.seed.is_none().then(|| layer_drive_stream(i, l));
                    if let Some(layer) = out[i].layers.get_mut(l) {
                        let mut drive = origin.resolve(&r.source, seed, stream, layer.range)?;
                        drive.span = c.sequence.span();
                        layer.drive = Some(drive);
                    }
                }
            }
            (PreparedActor::Character(_), RetargetDrive::Path(to)) => {
                let stream = r
                    .seed
                    .is_none()
                    .then_some(block_seed(i as u64, PATH_STREAM));
                out[i].path = Some(PathMotion {
                    drive: origin.resolve(&r.source, seed, stream, PATH_CLAMP)?,
                    to: *to,
                });
            }
        }
    }
    Ok(out)
}

/// The layers of `c` as a retarget names them: each by its components, `a+b`.
fn layer_names(c: &PreparedCharacter) -> String {
    c.layers
        .iter()
        .map(|l| l.components.join("+"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The motion and sway geometry of `prop` (actor `i`, `component`, in a scene at `fps`)
/// under the sway retarget `r` read from `path` (its randomness seeded by `seed`).
fn retargeted_sway(
    (path, model_file): (&Path, &Path),
    r: &Retarget,
    (prop, fps): (&PreparedProp, u32),
    (i, component): (usize, &str),
    seed: u64,
) -> Result<ActorMotion, InputError> {
    let key = |k: &str| format!("{}.{k}", r.name);
    let pivot = r.pivot.or(prop.sway.map(|s| s.pivot)).ok_or_else(|| {
        InputError::key(
            path,
            key("pivot"),
            format!("missing: `{component}` has no sway in the scene to take a pivot from"),
        )
    })?;
    let grid = prop.source.grid();
    let (lo, hi) = (grid.min(), grid.max());
    if !(lo.x..=hi.x).contains(&pivot.x) || !(lo.y..=hi.y).contains(&pivot.y) {
        return Err(InputError::key(
            path,
            key("pivot"),
            format!(
                "[{}, {}] is outside the drawn part of `{}` (x {:.0} to {:.0}, y {:.0} to {:.0} pixels)",
                pivot.x, pivot.y, component, lo.x, hi.x, lo.y, hi.y
            ),
        ));
    }
    let reach = r.reach.unwrap_or_else(|| {
        let rest: Vec<Vec2> = grid.vertices().collect();
        reach(&rest, pivot)
    });
    let motion = match &r.source {
        RetargetSource::Pendulum(settings) => Motion::Sway(SwaySettings {
            fps: fps as f64,
            seed,
            ..*settings
        }),
        RetargetSource::Csv { path: csv, column } => Motion::Series(
            series_angles(csv, column)
                .map_err(|e| InputError::key(path, key("source"), e.to_string()))?,
        ),
        RetargetSource::Barma { name, noise } => {
            let stored = load_series(model_file, name)
                .map_err(|e| InputError::key(path, key("source"), e.to_string()))?;
            Motion::Forecast {
                noise_scale: noise * stored.model.innovation_scale,
                model: Arc::new(stored.model.clone()),
                history: Arc::new(stored.history.clone()),
                seed,
            }
        }
        RetargetSource::Style { .. } => {
            return Err(InputError::key(
                path,
                key("source"),
                "a style trajectory drives a character's layer or path, not a prop's sway",
            ));
        }
    };
    Ok(ActorMotion {
        motion,
        sway: Some(PreparedSway {
            pivot,
            reach,
            bend: r.bend,
        }),
        seed_stream: r.seed.is_none().then_some(i as u64),
        layers: Vec::new(),
        joins: Vec::new(),
        path: None,
    })
}

/// A CSV column of angles in degrees, as radians, checked to stay within a sway's range.
fn series_angles(csv: &Path, column: &str) -> Result<Arc<[f64]>, InputError> {
    let degrees = read_csv_column(csv, column)?;
    let limit = MAX_SERIES_ANGLE_RAD.to_degrees();
    if let Some((row, v)) = degrees.iter().enumerate().find(|(_, v)| v.abs() > limit) {
        return Err(InputError::file(
            csv,
            format!(
                "row {} of column `{column}`: {v} degrees; a sway angle stays within +-{limit:.0}",
                row + 1
            ),
        ));
    }
    Ok(degrees.iter().map(|d| d.to_radians()).collect())
}
