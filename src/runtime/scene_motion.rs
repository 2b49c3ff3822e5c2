//! What moves each actor of a scene, and how a retarget changes it while the scene plays.
//!
//! An actor's motion is immutable data ([`Motion`]: a character's base timing, a pendulum,
//! a recorded series) plus, for a prop, its sway geometry (pivot, reach, bend). The scene
//! file gives both; a retarget file ([`crate::trajectory::Retarget`]) replaces them for the
//! props it names, resolved here against the prepared scene (actor names, picture grids) on
//! the watcher thread. At the swap the producer keeps every source whose motion did not
//! change and blends each changed actor from its old source and geometry into the new one
//! over [`RETARGET_BLEND_SECONDS`] ([`MotionState`]), without touching the pictures.

use std::path::Path;
use std::sync::Arc;

use glam::Vec2;

use crate::error::InputError;
use crate::motion::{MotionSource, PingPong, Resampled};
use crate::render::{
    LayerPoses, PreparedActor, PreparedCharacter, PreparedScene, PreparedSway, reach,
};
use crate::scene::{ActorKind, Scene};
use crate::trajectory::{
    ArmaModel, ForecastSource, LayerPhase, LoopedSeries, PendulumSway, PhasePlay, Retarget,
    RetargetSource, StoredSeries, SwaySettings, block_seed, join_phase, load_series,
    read_csv_column,
};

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
            (Motion::Still, Motion::Still) => true,
            _ => false,
        }
    }
}

impl Motion {
    /// A fresh source for this motion sampled at `rates.play`, or `None` for no motion.
    /// Timing and pendulums are computed at the playback rate; recorded and fitted series
    /// step at the scene's rate and are resampled, so every source keeps wall time.
    fn source(&self, rates: Rates) -> Option<Box<dyn MotionSource>> {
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
            Motion::Phase { model, play } => Some(Box::new(Resampled::new(
                LayerPhase::new(model, *play),
                rates.scene,
                rates.play,
            ))),
            Motion::Still => None,
        }
    }
}

/// What drives one layer of a character.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerMotion {
    /// The layer's phase: the character's cycle, or its own forecast.
    pub phase: Motion,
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
}

impl ActorMotion {
    /// A fresh source for this motion at `rates` under the playback `seed`.
    fn source(&self, rates: Rates, seed: u64) -> Option<Box<dyn MotionSource>> {
        let Some(stream) = self.seed_stream else {
            return self.motion.source(rates);
        };
        let seed = block_seed(seed, stream);
        match &self.motion {
            Motion::Sway(settings) => {
                Motion::Sway(SwaySettings { seed, ..*settings }).source(rates)
            }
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
            }
            .source(rates),
            motion => motion.source(rates),
        }
    }

    /// A fresh source for layer `l`'s phase under the playback `seed` (each layer's
    /// innovations their own stream).
    fn layer_source(&self, l: usize, rates: Rates, seed: u64) -> Option<Box<dyn MotionSource>> {
        match (&self.layers[l].phase, self.seed_stream) {
            (Motion::Phase { model, play }, Some(stream)) => Motion::Phase {
                model: model.clone(),
                play: PhasePlay {
                    seed: block_seed(block_seed(seed, stream), l as u64 + 1),
                    ..*play
                },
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

/// The motions the scene file gives its actors (sway seeds derived from the scene seed).
/// `phase_models[i]` holds one fitted phase model per layer of actor `i` when that
/// character plays with variation (see [`crate::runtime::scene_content`]).
pub fn scene_motions(
    scene: &Scene,
    prepared: &PreparedScene,
    phase_models: &[Option<Vec<Arc<StoredSeries>>>],
) -> Result<Vec<ActorMotion>, InputError> {
    scene
        .actors
        .iter()
        .zip(&prepared.actors)
        .enumerate()
        .map(|(i, (actor, ready))| {
            let motion = match &actor.kind {
                ActorKind::Character(c) => Motion::Cycle { period: c.period },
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
            let (sway, layers, joins) = match (ready, &actor.kind) {
                (PreparedActor::Character(c), ActorKind::Character(spec)) => {
                    let models = phase_models.get(i).and_then(Option::as_ref);
                    let layers = (0..c.layers.len())
                        .map(|l| LayerMotion {
                            phase: match models.and_then(|m| m.get(l)) {
                                Some(model) if spec.variation > 0.0 => Motion::Phase {
                                    model: model.clone(),
                                    play: PhasePlay {
                                        period_s: spec.period,
                                        fps: scene.fps,
                                        variation: spec.variation,
                                        overshoot: spec.overshoot,
                                        seed: 0,
                                    },
                                },
                                _ => Motion::Cycle {
                                    period: spec.period,
                                },
                            },
                        })
                        .collect();
                    (None, layers, layer_joins(c))
                }
                (PreparedActor::Prop(p), _) => (p.sway, Vec::new(), Vec::new()),
                (PreparedActor::Character(_), _) => (None, Vec::new(), Vec::new()),
            };
            Ok(ActorMotion {
                motion,
                sway,
                seed_stream: Some(i as u64),
                layers,
                joins,
            })
        })
        .collect()
}

/// The motions after applying `retargets` (read from `path`) to `base`, the scene's own:
/// each retarget replaces the motion and sway geometry of the prop it names; every other
/// actor keeps its scene motion. `names` are the actors' names in scene order. Reads CSV
/// sources, and `model_file` for `barma:NAME` sources. Errors name the retarget file and
/// key.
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
            let props: Vec<&str> = names
                .iter()
                .zip(&prepared.actors)
                .filter(|(_, a)| matches!(a, PreparedActor::Prop(_)))
                .map(|(n, _)| n.as_str())
                .collect();
            InputError::key(
                path,
                key("component"),
                format!(
                    "no actor `{}` in the scene (props: {})",
                    component,
                    props.join(", ")
                ),
            )
        })?;
        let PreparedActor::Prop(prop) = &prepared.actors[i] else {
            return Err(InputError::key(
                path,
                key("component"),
                format!("`{}` is a character; retargets sway props", component),
            ));
        };
        let pivot = r.pivot.or(prop.sway.map(|s| s.pivot)).ok_or_else(|| {
            InputError::key(
                path,
                key("pivot"),
                format!(
                    "missing: `{}` has no sway in the scene to take a pivot from",
                    component
                ),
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
        let seed = r
            .seed
            .unwrap_or_else(|| block_seed(prepared.seed, i as u64));
        let motion = match &r.source {
            RetargetSource::Pendulum(settings) => Motion::Sway(SwaySettings {
                fps: prepared.fps as f64,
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
        };
        out[i] = ActorMotion {
            motion,
            sway: Some(PreparedSway {
                pivot,
                reach,
                bend: r.bend,
            }),
            seed_stream: r.seed.is_none().then_some(i as u64),
            layers: Vec::new(),
            joins: Vec::new(),
        };
    }
    Ok(out)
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

/// A changed actor blending out of its old motion.
struct Fade {
    source: Option<Box<dyn MotionSource>>,
    sway: Option<PreparedSway>,
    start: u64,
}

/// Per-playback motion state: one source per actor and per character layer, blends in
/// progress after a retarget, and the poses, layer phases and sway geometry of the current
/// frame.
pub struct MotionState {
    seed: u64,
    rates: Rates,
    sources: Vec<Option<Box<dyn MotionSource>>>,
    fades: Vec<Option<Fade>>,
    poses: Vec<f64>,
    sways: Vec<Option<PreparedSway>>,
    /// Every character layer's phase source, characters in scene order.
    layer_sources: Vec<Option<Box<dyn MotionSource>>>,
    /// Every character layer's phase this frame (what the renderer reads).
    layer_phases: Vec<f64>,
}

/// One frame of motion: per actor a pose and sway geometry, per character layer a phase.
pub struct FrameMotion<'a> {
    /// One pose per actor (a character's cycle phase, a prop's sway angle).
    pub poses: &'a [f64],
    /// A prop's sway geometry (a retarget's), per actor.
    pub sways: &'a [Option<PreparedSway>],
    /// Every character layer's phase.
    pub layers: LayerPoses<'a>,
}

impl MotionState {
    /// Fresh sources for `motions` at `rates` under the playback `seed`.
    pub fn new(motions: &[ActorMotion], rates: Rates, seed: u64) -> MotionState {
        MotionState {
            seed,
            rates,
            sources: motions.iter().map(|m| m.source(rates, seed)).collect(),
            fades: motions.iter().map(|_| None).collect(),
            poses: vec![0.0; motions.len()],
            sways: motions.iter().map(|m| m.sway).collect(),
            layer_sources: layer_sources(motions, rates, seed),
            layer_phases: vec![0.0; motions.iter().map(|m| m.layers.len()).sum()],
        }
    }

    /// Switches from `old` to `new` motions (same actors) at frame `n`: unchanged actors
    /// keep their running source, changed ones start a blend. Returns false (changing
    /// nothing) when the actor lists differ.
    pub fn retarget(&mut self, old: &[ActorMotion], new: &[ActorMotion], n: u64) -> bool {
        if old.len() != new.len() || new.len() != self.sources.len() {
            return false;
        }
        if old
            .iter()
            .zip(new)
            .any(|(a, b)| a.layers != b.layers || a.joins != b.joins)
        {
            self.layer_sources = layer_sources(new, self.rates, self.seed);
            self.layer_phases = vec![0.0; new.iter().map(|m| m.layers.len()).sum()];
        }
        for (i, (was, now)) in old.iter().zip(new).enumerate() {
            if was == now {
                continue;
            }
            let source = std::mem::replace(&mut self.sources[i], now.source(self.rates, self.seed));
            self.fades[i] = Some(Fade {
                source,
                sway: was.sway,
                start: n,
            });
        }
        true
    }

    /// Samples every actor and character layer at frame `n` under `motions`: the poses,
    /// layer phases and sway geometry to draw them with. No allocation (a finished blend
    /// frees its old source).
    pub fn sample(&mut self, motions: &[ActorMotion], n: u64) -> FrameMotion<'_> {
        self.sample_actors(motions, n);
        let mut first = 0;
        for m in motions {
            let layers = first..first + m.layers.len();
            first = layers.end;
            for (phase, source) in self.layer_phases[layers.clone()]
                .iter_mut()
                .zip(&mut self.layer_sources[layers.clone()])
            {
                *phase = source.as_mut().map_or(0.0, |s| s.sample(n));
            }
            let phases = &mut self.layer_phases[layers];
            for &(layer, parent) in &m.joins {
                phases[layer] = join_phase(phases[parent], phases[layer], JOINED_LAYER_BOUND);
            }
        }
        FrameMotion {
            poses: &self.poses,
            sways: &self.sways,
            layers: LayerPoses {
                phases: &self.layer_phases,
                offsets: &[],
            },
        }
    }

    fn sample_actors(&mut self, motions: &[ActorMotion], n: u64) {
        let blend_frames = self.rates.blend_frames();
        for i in 0..self.poses.len() {
            let value = self.sources[i].as_mut().map_or(0.0, |s| s.sample(n));
            let target = motions.get(i).and_then(|m| m.sway);
            let fade = self.fades[i]
                .as_mut()
                .filter(|f| n >= f.start && n - f.start < blend_frames);
            match fade {
                Some(f) => {
                    let old = f.source.as_mut().map_or(0.0, |s| s.sample(n));
                    let w = blend_weight(n - f.start, blend_frames);
                    self.poses[i] = old + (value - old) * w;
                    self.sways[i] = blend_sway(f.sway, target, w as f32);
                }
                None => {
                    self.fades[i] = None;
                    self.poses[i] = value;
                    self.sways[i] = target;
                }
            }
        }
    }
}

/// A fresh phase source for every character layer of `motions`, in order.
fn layer_sources(
    motions: &[ActorMotion],
    rates: Rates,
    seed: u64,
) -> Vec<Option<Box<dyn MotionSource>>> {
    motions
        .iter()
        .flat_map(|m| (0..m.layers.len()).map(move |l| m.layer_source(l, rates, seed)))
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
