//! What moves each actor of a scene, and how a retarget changes it while the scene plays.
//!
//! An actor's motion is immutable data ([`Motion`]: a character's base timing, a pendulum,
//! a recorded series) plus, for a prop, its sway geometry (pivot, reach, bend), and for a
//! character one phase motion per layer and optionally a path ([`super::drive`]). The
//! scene file gives them; a retarget file ([`crate::trajectory::Retarget`]) replaces the
//! sway of the props it names, or the phase of a character's layers, or its path, resolved
//! here against the prepared scene (actor names, layers, picture grids) on the watcher
//! thread. At the swap the producer keeps every source whose motion did not change and
//! blends each changed pose, layer phase and path from its old source into the new one over
//! [`RETARGET_BLEND_SECONDS`] ([`MotionState`]), without touching the pictures.

use std::path::Path;
use std::sync::Arc;

use glam::Vec2;

use crate::error::InputError;
use crate::motion::{MotionSource, PingPong, Resampled};
use crate::prepare::default_model_path;
use crate::render::{
    LayerPoses, PreparedActor, PreparedCharacter, PreparedProp, PreparedScene, PreparedSway, reach,
};
use crate::scene::{ActorKind, Scene};
use crate::trajectory::{
    ArmaModel, ForecastSource, LayerPhase, LoopedSeries, PHASE_CYCLE_FRAMES, PendulumSway,
    PhasePlay, Retarget, RetargetDrive, RetargetSource, StepCycle, StepTiming, StoredSeries,
    SwaySettings, block_seed, join_phase, load_series, read_csv_column,
};

use super::drive::{Drive, DriveOrigin, PATH_CLAMP, PathMotion};

/// Seconds over which a retarget swap blends a prop from its old sway into the new one:
/// short enough to feel immediate, long enough not to jump.
pub const RETARGET_BLEND_SECONDS: f64 = 0.5;

/// The two clocks a scene's motion is built for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rates {
    /// The scene's `fps`: the rate of recorded series (one CSV row per frame) and of
    /// fitted forecasts (one step per frame).
    pub scene: u32,
    /// The playback clock's rate (`--fps`): how often frames are drawn.
    pub play: u32,
}

impl Rates {
    /// Playback frames of a retarget blend ([`RETARGET_BLEND_SECONDS`], at least one).
    pub fn blend_frames(self) -> u64 {
        (RETARGET_BLEND_SECONDS * self.play as f64).round().max(1.0) as u64
    }
}

/// The largest sway angle a recorded or forecast series may show (as for a pendulum):
/// 1.5 rad.
const MAX_SERIES_ANGLE_RAD: f64 = 1.5;

/// Frames each forecast block runs before it is shown (forgets its starting window).
const FORECAST_WARMUP_FRAMES: u64 = 60;

/// The largest phase offset between two joined layers of a character (a share of the way
/// from pose A to pose B): each follows its own trajectory, but a limb never strays further
/// than this from the body it hangs on ("constrained to the connection topology").
pub const JOINED_LAYER_BOUND: f64 = 0.1;

/// Two layers are joined when their pose-A outlines come this close (picture pixels):
/// touching parts of one drawing trace outlines along the same edge.
const JOIN_DISTANCE_PX: f32 = 3.0;

/// How one actor moves (immutable; a fresh source is built from it per playback).
#[derive(Clone, Debug)]
pub enum Motion {
    /// A character's eased A -> B -> A cycle of `period` seconds.
    Cycle {
        /// Seconds per cycle.
        period: f64,
    },
    /// A prop swinging like a (wind-driven) pendulum.
    Sway(SwaySettings),
    /// A prop following a recorded series of angles (radians, one per frame), looped.
    Series(Arc<[f64]>),
    /// A prop swaying from a fitted (B)ARMA series forecast with innovations (radians).
    Forecast {
        /// The fitted model.
        model: Arc<ArmaModel>,
        /// The series it was fitted on (forecast blocks start from it).
        history: Arc<Vec<f64>>,
        /// Innovation standard deviation.
        noise_scale: f64,
        /// Seed of the innovations.
        seed: u64,
    },
    /// A character layer's phase forecast by its fitted BARMA model.
    Phase {
        /// The fitted model and its training series (from the scene's model file).
        model: Arc<StoredSeries>,
        /// Timing, variation, overshoot and seed of the innovations.
        play: PhasePlay,
    },
    /// A key-pose sequence's position along its poses (more than two poses, or a loop):
    /// its cycle's exact timing, or with a phase model's variation of every step.
    Steps {
        /// The poses and their cycle.
        shape: StepCycle,
        /// Where each step starts, as a share of the way through the sequence.
        pace: Arc<[f64]>,
        /// Seconds per cycle.
        period: f64,
        /// How far past the ends of a ping-pong a position may go.
        overshoot: f64,
        /// The fitted phase model and how it plays (`play.period_s` is the cycle's), when
        /// the timing varies.
        varied: Option<(Arc<StoredSeries>, PhasePlay)>,
    },
    /// A prop that stands still.
    Still,
}

impl PartialEq for Motion {
    /// Same motion, same frames: series compare by identity (a re-read file is new).
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (Motion::Cycle { period: a }, Motion::Cycle { period: b }) => a == b,
            (Motion::Sway(a), Motion::Sway(b)) => a == b,
            (Motion::Series(a), Motion::Series(b)) => Arc::ptr_eq(a, b),
            (
                Motion::Forecast {
                    model: a,
                    noise_scale: na,
                    seed: sa,
                    ..
                },
                Motion::Forecast {
                    model: b,
                    noise_scale: nb,
                    seed: sb,
                    ..
                },
            ) => Arc::ptr_eq(a, b) && na == nb && sa == sb,
            (Motion::Phase { model: a, play: pa }, Motion::Phase { model: b, play: pb }) => {
                Arc::ptr_eq(a, b) && pa == pb
            }
            (
                Motion::Steps {
                    shape: a,
                    pace: ka,
                    period: pa,
                    overshoot: oa,
                    varied: va,
                },
                Motion::Steps {
                    shape: b,
                    pace: kb,
                    period: pb,
                    overshoot: ob,
                    varied: vb,
                },
            ) => {
                let same_model = match (va, vb) {
                    (Some((ma, qa)), Some((mb, qb))) => Arc::ptr_eq(ma, mb) && qa == qb,
                    (None, None) => true,
                    _ => false,
                };
                a == b && ka == kb && pa == pb && oa == ob && same_model
            }
            (Motion::Still, Motion::Still) => true,
            _ => false,
        }
    }
}

impl Motion {
    /// The same motion with its randomness (a pendulum's gusts, a forecast's innovations)
    /// seeded by `seed`; motions without randomness are returned as they are.
    pub fn with_seed(&self, seed: u64) -> Motion {
        match self {
            Motion::Sway(settings) => Motion::Sway(SwaySettings { seed, ..*settings }),
            Motion::Forecast {
                model,
                history,
                noise_scale,
                ..
            } => Motion::Forecast {
                model: model.clone(),
                history: history.clone(),
                noise_scale: *noise_scale,
                seed,
            },
            motion => motion.clone(),
        }
    }

    /// A fresh source for this motion sampled at `rates.play`, or `None` for no motion.
    /// Timing and pendulums are computed at the playback rate; recorded and fitted series
    /// step at the scene's rate and are resampled, so every source keeps wall time.
    pub fn source(&self, rates: Rates) -> Option<Box<dyn MotionSource>> {
        match self {
            Motion::Cycle { period } => Some(Box::new(PingPong::new(*period, rates.play))),
            Motion::Sway(settings) => PendulumSway::new(SwaySettings {
                fps: rates.play as f64,
                ..*settings
            })
            .ok()
            .map(|s| Box::new(s) as Box<dyn MotionSource>),
            Motion::Series(values) => Some(Box::new(Resampled::new(
                LoopedSeries::new(values.clone()),
                rates.scene,
                rates.play,
            ))),
            Motion::Forecast {
                model,
                history,
                noise_scale,
                seed,
            } => Some(Box::new(Resampled::new(
                ForecastSource::new(
                    model.clone(),
                    history.clone(),
                    *noise_scale,
                    *seed,
                    FORECAST_WARMUP_FRAMES,
                    Some([-MAX_SERIES_ANGLE_RAD, MAX_SERIES_ANGLE_RAD]),
                ),
                rates.scene,
                rates.play,
            ))),
            Motion::Phase { model, play } => {
                Some(Box::new(LayerPhase::at_clock(model, *play, rates.play)))
            }
            Motion::Steps {
                shape,
                pace,
                period,
                overshoot,
                varied,
            } => Some(Box::new(match varied {
                Some((model, play)) => {
                    StepTiming::varied(*shape, pace.clone(), model, *play, rates.play)
                }
                None => StepTiming::new(*shape, pace.clone(), *period, rates.play, *overshoot),
            })),
            Motion::Still => None,
        }
    }
}

/// What drives one layer of a character.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerMotion {
    /// The layer's phase: the character's cycle, or its own forecast.
    pub phase: Motion,
    /// A retarget's source driving the phase instead (its join no longer holds it; the
    /// layers joined to it follow it).
    pub drive: Option<Drive>,
    /// The phases the layer may take, `[-overshoot, 1 + overshoot]` of its character.
    pub range: [f64; 2],
}

/// One actor's motion and, for a swaying prop, the geometry of its sway.
#[derive(Clone, Debug, PartialEq)]
pub struct ActorMotion {
    /// What drives the actor's pose.
    pub motion: Motion,
    /// Pivot, reach and bend of a prop's sway (`None`: characters, still props).
    pub sway: Option<PreparedSway>,
    /// `Some(k)`: a sway's gusts (a forecast's innovations) are seeded by the playback seed
    /// and stream `k` (the actor's index), so `--seed` re-rolls them; `None`: by the seed
    /// the motion carries (a retarget's explicit `seed` pins its component).
    pub seed_stream: Option<u64>,
    /// A character's layers, one per prepared layer in painter's order (empty for props).
    pub layers: Vec<LayerMotion>,
    /// Joined layers of a character as (layer, the layer it is joined to), each after the
    /// one it is joined to: a layer's phase stays within [`JOINED_LAYER_BOUND`] of it.
    pub joins: Vec<(usize, usize)>,
    /// A character's path: where its position goes (`None`: it stays where it is put).
    pub path: Option<PathMotion>,
}

impl ActorMotion {
    /// A fresh source for this motion at `rates` under the playback `seed`.
    fn source(&self, rates: Rates, seed: u64) -> Option<Box<dyn MotionSource>> {
        match self.seed_stream {
            Some(stream) => self
                .motion
                .with_seed(block_seed(seed, stream))
                .source(rates),
            None => self.motion.source(rates),
        }
    }

    /// Whether `other` draws this actor's pose the same way (its layers and path aside).
    fn same_pose(&self, other: &ActorMotion) -> bool {
        self.motion == other.motion
            && self.sway == other.sway
            && self.seed_stream == other.seed_stream
    }

    /// A fresh source for the path's value under the playback `seed`.
    fn path_source(&self, rates: Rates, seed: u64) -> Option<Box<dyn MotionSource>> {
        self.path.as_ref()?.drive.source(rates, seed)
    }

    /// A fresh source for layer `l`'s phase under the playback `seed` (each layer's
    /// innovations their own stream).
    fn layer_source(&self, l: usize, rates: Rates, seed: u64) -> Option<Box<dyn MotionSource>> {
        if let Some(drive) = &self.layers[l].drive {
            return drive.source(rates, seed);
        }
        match (&self.layers[l].phase, self.seed_stream) {
            (Motion::Phase { model, play }, Some(stream)) => Motion::Phase {
                model: model.clone(),
                play: PhasePlay {
                    seed: block_seed(block_seed(seed, stream), l as u64 + 1),
                    ..*play
                },
            }
            .source(rates),
            (
                Motion::Steps {
                    shape,
                    pace,
                    period,
                    overshoot,
                    varied: Some((model, play)),
                },
                Some(stream),
            ) => Motion::Steps {
                shape: *shape,
                pace: pace.clone(),
                period: *period,
                overshoot: *overshoot,
                varied: Some((
                    model.clone(),
                    PhasePlay {
                        seed: block_seed(block_seed(seed, stream), l as u64 + 1),
                        ..*play
                    },
                )),
            }
            .source(rates),
            (motion, _) => motion.source(rates),
        }
    }
}

/// The joins between `c`'s layers, as [`ActorMotion::joins`] wants them: layers whose
/// pose-A outlines touch are joined, walked breadth first from the layer with the longest
/// outline (the body), so each layer follows the one it hangs on.
pub fn layer_joins(c: &PreparedCharacter) -> Vec<(usize, usize)> {
    let outline = |l: usize| {
        let side = &c.layers[l].sides()[0];
        side.points.iter().map(move |p| *p + side.origin)
    };
    let count = c.layers.len();
    let touch = |a: usize, b: usize| {
        outline(a).any(|p| outline(b).any(|q| p.distance_squared(q) <= JOIN_DISTANCE_PX.powi(2)))
    };
    let mut joins = Vec::new();
    let mut seen = vec![false; count];
    while let Some(root) = (0..count)
        .filter(|&l| !seen[l])
        .max_by_key(|&l| (c.layers[l].sides()[0].points.len(), std::cmp::Reverse(l)))
    {
        seen[root] = true;
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(parent) = queue.pop_front() {
            let joined: Vec<usize> = (0..count)
                .filter(|&l| !seen[l] && touch(parent, l))
                .collect();
            for l in joined {
                seen[l] = true;
                joins.push((l, parent));
                queue.push_back(l);
            }
        }
    }
    joins
}

/// Seed stream of a character's path (mixed with the actor's index).
const PATH_STREAM: u64 = 0x7061_7468;

/// Seed stream of a retarget driving layer `l` of actor `i` (its own, apart from the
/// layer's forecast and the path).
fn layer_drive_stream(i: usize, l: usize) -> u64 {
    block_seed(block_seed(i as u64, PATH_STREAM), l as u64 + 1)
}

/// The motions the scene file gives its actors (sway seeds derived from the scene seed).
/// `phase_models[i]` holds one fitted phase model per layer of actor `i` when that
/// character plays with variation (see [`crate::runtime::scene_content`]). Reads the
/// sources of characters' paths (CSV, BVH, the model file's series); errors name the scene
/// file and the key.
pub fn scene_motions(
    scene: &Scene,
    prepared: &PreparedScene,
    phase_models: &[Option<Vec<Arc<StoredSeries>>>],
) -> Result<Vec<ActorMotion>, InputError> {
    let model_file = default_model_path(&scene.path);
    scene
        .actors
        .iter()
        .zip(&prepared.actors)
        .enumerate()
        .map(|(i, (actor, ready))| {
            let pace: Arc<[f64]> = match ready {
                PreparedActor::Character(c) => c.step_pace.clone(),
                PreparedActor::Prop(_) => Arc::from(Vec::new()),
            };
            let motion = match &actor.kind {
                ActorKind::Character(c) => match sequence_shape(c) {
                    Some(shape) => Motion::Steps {
                        shape,
                        pace: pace.clone(),
                        period: c.period,
                        overshoot: c.overshoot,
                        varied: None,
                    },
                    None => Motion::Cycle { period: c.period },
                },
                ActorKind::Prop(p) => match &p.sway {
                    Some(s) => {
                        let settings = SwaySettings {
                            amplitude_rad: s.amplitude_deg.to_radians(),
                            length_m: s.length_m,
                            damping_per_s: s.damping,
                            wind: true,
                            fps: scene.fps as f64,
                            seed: block_seed(scene.seed, i as u64),
                        };
                        // Validate now, so a bad sway is a load error, not a playback one.
                        PendulumSway::new(settings).map_err(|e| {
                            InputError::key(&scene.path, format!("actor[{i}].sway"), e.to_string())
                        })?;
                        Motion::Sway(settings)
                    }
                    None => Motion::Still,
                },
            };
            let mut out = ActorMotion {
                motion,
                sway: None,
                seed_stream: Some(i as u64),
                layers: Vec::new(),
                joins: Vec::new(),
                path: None,
            };
            match (ready, &actor.kind) {
                (PreparedActor::Character(c), ActorKind::Character(spec)) => {
                    let models = phase_models.get(i).and_then(Option::as_ref);
                    let shape = sequence_shape(spec);
                    let range = match shape {
                        Some(shape) => shape.range(spec.overshoot),
                        None => [-spec.overshoot, 1.0 + spec.overshoot],
                    };
                    let play = PhasePlay {
                        period_s: spec.period,
                        cycle_frames: PHASE_CYCLE_FRAMES,
                        variation: spec.variation,
                        overshoot: spec.overshoot,
                        seed: 0,
                    };
                    out.layers = (0..c.layers.len())
                        .map(|l| {
                            let model = models
                                .and_then(|m| m.get(l))
                                .filter(|_| spec.variation > 0.0);
                            let phase = match (shape, model) {
                                (Some(shape), model) => Motion::Steps {
                                    shape,
                                    pace: pace.clone(),
                                    period: spec.period,
                                    overshoot: spec.overshoot,
                                    varied: model.map(|m| (m.clone(), play)),
                                },
                                (None, Some(model)) => Motion::Phase {
                                    model: model.clone(),
                                    play,
                                },
                                (None, None) => Motion::Cycle {
                                    period: spec.period,
                                },
                            };
                            LayerMotion {
                                phase,
                                drive: None,
                                range,
                            }
                        })
                        .collect();
                    out.joins = layer_joins(c);
                    if let Some(path) = &spec.path {
                        let key = format!("actor[{i}].path");
                        let origin = DriveOrigin {
                            file: &scene.path,
                            key: &key,
                            model_file: &model_file,
                            scene_fps: scene.fps,
                        };
                        let stream = block_seed(i as u64, PATH_STREAM);
                        let seed = path.seed.unwrap_or(block_seed(scene.seed, stream));
                        let stream = path.seed.is_none().then_some(stream);
                        out.path = Some(PathMotion {
                            drive: origin.resolve(&path.source, seed, stream, PATH_CLAMP)?,
                            to: path.to,
                        });
                    }
                }
                (PreparedActor::Prop(p), _) => out.sway = p.sway,
                (PreparedActor::Character(_), _) => {}
            }
            Ok(out)
        })
        .collect()
}

/// The timing shape of a character that is a key-pose sequence (more than two poses, or a
/// loop); `None` for two poses there and back, which keep the base cycle as it always was.
pub fn sequence_shape(c: &crate::scene::Character) -> Option<StepCycle> {
    let shape = StepCycle {
        poses: c.poses.len(),
        cycle: c.cycle,
    };
    (shape.poses > 2 || shape.cycle == crate::scene::Cycle::Loop).then_some(shape)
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

/// One value a retarget can change while it plays (an actor's pose, a layer's phase, a
/// path's value): its source and, after a change, the old source it blends out of with
/// what the old value came with (`T`: a prop's sway geometry, whether a layer was held by
/// its join, a path's far end).
struct Channel<T> {
    source: Option<Box<dyn MotionSource>>,
    fade: Option<Fade<T>>,
}

/// A changed value blending out of its old source since frame `start`.
struct Fade<T> {
    source: Option<Box<dyn MotionSource>>,
    with: T,
    start: u64,
}

/// One frame of a [`Channel`]: the new source's value and, while a blend runs, the old
/// one's, what it came with and the new value's weight.
#[derive(Clone, Copy)]
struct Sampled<T> {
    now: f64,
    was: Option<(f64, T, f64)>,
}

impl<T: Copy> Channel<T> {
    fn new(source: Option<Box<dyn MotionSource>>) -> Self {
        Channel { source, fade: None }
    }

    /// Starts a blend at frame `n` from the playing source (whose value came `with` this)
    /// into `source`.
    fn switch(&mut self, source: Option<Box<dyn MotionSource>>, with: T, n: u64) {
        let old = std::mem::replace(&mut self.source, source);
        self.fade = Some(Fade {
            source: old,
            with,
            start: n,
        });
    }

    /// Samples frame `n` of a channel whose blends last `blend_frames` (a finished blend
    /// frees its old source). No allocation.
    fn sample(&mut self, n: u64, blend_frames: u64) -> Sampled<T> {
        let now = self.source.as_mut().map_or(0.0, |s| s.sample(n));
        let fade = self
            .fade
            .as_mut()
            .filter(|f| n >= f.start && n - f.start < blend_frames);
        let was = match fade {
            Some(f) => {
                let old = f.source.as_mut().map_or(0.0, |s| s.sample(n));
                Some((old, f.with, blend_weight(n - f.start, blend_frames)))
            }
            None => {
                self.fade = None;
                None
            }
        };
        Sampled { now, was }
    }
}

/// Per-playback motion state: one channel per actor (its pose), per character layer (its
/// phase) and per actor with a path, and the poses, layer phases, offsets and sway geometry
/// of the current frame.
pub struct MotionState {
    seed: u64,
    rates: Rates,
    actors: Vec<Channel<Option<PreparedSway>>>,
    poses: Vec<f64>,
    sways: Vec<Option<PreparedSway>>,
    /// Every character layer's phase, characters in scene order; a blend remembers whether
    /// the old phase was held by the layer's join.
    layers: Vec<Channel<bool>>,
    /// Every character layer's phase this frame (what the renderer reads).
    layer_phases: Vec<f64>,
    /// Each layer's own source's phase this frame and, while it blends, the old source's
    /// (whether its join held it, the new phase's weight): before the joins are applied.
    layer_raw: Vec<Sampled<bool>>,
    /// Each actor's path value; a blend remembers the old path's far end.
    paths: Vec<Channel<Vec2>>,
    /// Each actor's canvas offset this frame.
    offsets: Vec<Vec2>,
}

/// One frame of motion: per actor a pose and sway geometry, per character layer a phase.
pub struct FrameMotion<'a> {
    /// One pose per actor (a character's cycle phase, a prop's sway angle).
    pub poses: &'a [f64],
    /// A prop's sway geometry (a retarget's), per actor.
    pub sways: &'a [Option<PreparedSway>],
    /// Every character layer's phase and every actor's offset along its path.
    pub layers: LayerPoses<'a>,
}

impl MotionState {
    /// Fresh sources for `motions` at `rates` under the playback `seed`.
    pub fn new(motions: &[ActorMotion], rates: Rates, seed: u64) -> MotionState {
        let layer_count = motions.iter().map(|m| m.layers.len()).sum();
        MotionState {
            seed,
            rates,
            actors: motions
                .iter()
                .map(|m| Channel::new(m.source(rates, seed)))
                .collect(),
            poses: vec![0.0; motions.len()],
            sways: motions.iter().map(|m| m.sway).collect(),
            layers: layer_channels(motions, rates, seed),
            layer_phases: vec![0.0; layer_count],
            layer_raw: vec![
                Sampled {
                    now: 0.0,
                    was: None
                };
                layer_count
            ],
            paths: motions
                .iter()
                .map(|m| Channel::new(m.path_source(rates, seed)))
                .collect(),
            offsets: vec![Vec2::ZERO; motions.len()],
        }
    }

    /// Switches from `old` to `new` motions (same actors) at frame `n`: unchanged poses,
    /// layer phases and paths keep their running source, changed ones start a blend.
    /// Returns false (changing nothing) when the actor lists or their layers differ.
    pub fn retarget(&mut self, old: &[ActorMotion], new: &[ActorMotion], n: u64) -> bool {
        if old.len() != new.len()
            || new.len() != self.actors.len()
            || old
                .iter()
                .zip(new)
                .any(|(a, b)| a.layers.len() != b.layers.len() || a.joins != b.joins)
        {
            return false;
        }
        let (rates, seed) = (self.rates, self.seed);
        let mut first = 0;
        for (i, (was, now)) in old.iter().zip(new).enumerate() {
            if !was.same_pose(now) {
                self.actors[i].switch(now.source(rates, seed), was.sway, n);
            }
            for l in 0..now.layers.len() {
                if was.layers[l] != now.layers[l] {
                    let held = was.layers[l].drive.is_none();
                    self.layers[first + l].switch(now.layer_source(l, rates, seed), held, n);
                }
            }
            first += now.layers.len();
            if was.path != now.path {
                let to = was.path.as_ref().map_or(Vec2::ZERO, |p| p.to);
                self.paths[i].switch(now.path_source(rates, seed), to, n);
            }
        }
        true
    }

    /// Samples every actor, character layer and path at frame `n` under `motions`: the
    /// poses, layer phases, offsets and sway geometry to draw them with. No allocation (a
    /// finished blend frees its old source).
    pub fn sample(&mut self, motions: &[ActorMotion], n: u64) -> FrameMotion<'_> {
        let blend_frames = self.rates.blend_frames();
        for (i, channel) in self.actors.iter_mut().enumerate() {
            let target = motions.get(i).and_then(|m| m.sway);
            let Sampled { now, was } = channel.sample(n, blend_frames);
            (self.poses[i], self.sways[i]) = match was {
                Some((old, sway, w)) => (old + (now - old) * w, blend_sway(sway, target, w as f32)),
                None => (now, target),
            };
        }
        let mut first = 0;
        for m in motions {
            let layers = first..first + m.layers.len();
            first = layers.end;
            self.sample_layers(m, layers, n, blend_frames);
        }
        for (i, channel) in self.paths.iter_mut().enumerate() {
            let to = motions
                .get(i)
                .and_then(|m| m.path.as_ref())
                .map_or(Vec2::ZERO, |p| p.to);
            let Sampled { now, was } = channel.sample(n, blend_frames);
            let offset = to * now as f32;
            self.offsets[i] = match was {
                Some((old, old_to, w)) => (old_to * old as f32).lerp(offset, w as f32),
                None => offset,
            };
        }
        FrameMotion {
            poses: &self.poses,
            sways: &self.sways,
            layers: LayerPoses {
                phases: &self.layer_phases,
                offsets: &self.offsets,
            },
        }
    }

    /// The phases of `m`'s layers (at `range` of every layer) at frame `n`: each its own
    /// source's, a joined layer held near the layer it hangs on unless a retarget drives
    /// it, a blend mixing the old and the new phase each after its own join.
    fn sample_layers(
        &mut self,
        m: &ActorMotion,
        range: std::ops::Range<usize>,
        n: u64,
        blend_frames: u64,
    ) {
        for l in range.clone() {
            self.layer_raw[l] = self.layers[l].sample(n, blend_frames);
        }
        let mix = |now: f64, was: Option<(f64, bool, f64)>| match was {
            Some((old, _, w)) => old + (now - old) * w,
            None => now,
        };
        let raw = &self.layer_raw[range.clone()];
        let phases = &mut self.layer_phases[range];
        for (phase, &Sampled { now, was }) in phases.iter_mut().zip(raw) {
            *phase = mix(now, was);
        }
        // Parents come before the layers joined to them, so each parent's phase is final.
        for &(layer, parent) in &m.joins {
            let held_now = m.layers.get(layer).is_some_and(|l| l.drive.is_none());
            let base = phases[parent];
            let hold = |own: f64, held: bool| {
                if held {
                    join_phase(base, own, JOINED_LAYER_BOUND)
                } else {
                    own
                }
            };
            let Sampled { now, was } = raw[layer];
            let was = was.map(|(v, held, w)| (hold(v, held), held, w));
            phases[layer] = mix(hold(now, held_now), was);
        }
    }
}

/// A fresh phase channel for every character layer of `motions`, in order.
fn layer_channels(motions: &[ActorMotion], rates: Rates, seed: u64) -> Vec<Channel<bool>> {
    motions
        .iter()
        .flat_map(|m| {
            (0..m.layers.len()).map(move |l| Channel::new(m.layer_source(l, rates, seed)))
        })
        .collect()
}

/// Weight of the new motion `k` frames into a blend of `frames`: a smoothstep from just
/// above 0 to just below 1 (the next frame is all new).
fn blend_weight(k: u64, frames: u64) -> f64 {
    let t = (k + 1) as f64 / (frames + 1) as f64;
    t * t * (3.0 - 2.0 * t)
}

/// Sway geometry part way (`w`) from `old` to `new`.
fn blend_sway(
    old: Option<PreparedSway>,
    new: Option<PreparedSway>,
    w: f32,
) -> Option<PreparedSway> {
    match (old, new) {
        (Some(a), Some(b)) => Some(PreparedSway {
            pivot: a.pivot.lerp(b.pivot, w),
            reach: a.reach + (b.reach - a.reach) * w,
            bend: a.bend + (b.bend - a.bend) * w,
        }),
        (a, b) => b.or(a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sway(amplitude_deg: f64) -> ActorMotion {
        ActorMotion {
            motion: Motion::Sway(SwaySettings {
                amplitude_rad: amplitude_deg.to_radians(),
                ..SwaySettings::default()
            }),
            sway: Some(PreparedSway {
                pivot: Vec2::new(10.0, 100.0),
                reach: 100.0,
                bend: 1.5,
            }),
            seed_stream: Some(1),
            layers: Vec::new(),
            joins: Vec::new(),
            path: None,
        }
    }

    #[test]
    fn a_retarget_blends_the_changed_actor_and_keeps_the_others() {
        let still = ActorMotion {
            motion: Motion::Cycle { period: 1.0 },
            sway: None,
            seed_stream: Some(0),
            layers: Vec::new(),
            joins: Vec::new(),
            path: None,
        };
        let old = vec![still.clone(), sway(4.0)];
        let mut new = vec![still, sway(12.0)];
        new[1].sway.as_mut().unwrap().pivot = Vec2::new(30.0, 100.0);
        let rates = Rates {
            scene: 30,
            play: 30,
        };
        let blend = rates.blend_frames();
        let mut state = MotionState::new(&old, rates, 7);
        let mut reference_old = MotionState::new(&old, rates, 7);
        let mut reference_new = MotionState::new(&new, rates, 7);
        let swap_at = 100;
        for n in 0..swap_at {
            state.sample(&old, n);
        }
        assert!(state.retarget(&old, &new, swap_at));
        for n in swap_at..swap_at + blend + 5 {
            let frame = state.sample(&new, n);
            let (poses, sways) = (frame.poses.to_vec(), frame.sways.to_vec());
            let a = reference_old.sample(&old, n).poses.to_vec();
            let b = reference_new.sample(&new, n).poses;
            assert_eq!(poses[0], b[0], "the character's source kept running");
            let k = n - swap_at;
            if k < blend {
                let w = blend_weight(k, blend);
                assert!((poses[1] - (a[1] + (b[1] - a[1]) * w)).abs() < 1e-12);
                let x = sways[1].unwrap().pivot.x;
                assert!(x > 10.0 && x < 30.0, "the pivot moves over: {x}");
            } else {
                assert_eq!(poses[1], b[1], "after the blend: the new source alone");
                assert_eq!(sways[1], new[1].sway);
            }
        }
        assert!(blend_weight(0, blend) > 0.0 && blend_weight(blend - 1, blend) < 1.0);
    }
}
