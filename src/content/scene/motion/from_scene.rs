//! The motions a scene file gives its actors, before any retarget.

use std::sync::Arc;

use crate::error::InputError;
use crate::prepare::default_model_path;
use crate::render::{PreparedActor, PreparedScene};
use crate::scene::{ActorKind, Scene};
use crate::trajectory::{
    PHASE_CYCLE_FRAMES, PendulumSway, PhasePlay, StepCycle, StoredSeries, SwaySettings, block_seed,
};

use super::actor::{ActorMotion, LayerMotion, layer_joins};
use super::drive::{DriveOrigin, PATH_CLAMP, PathMotion};
use super::model::Motion;

/// Seed stream of a character's path (mixed with the actor's index).
pub(super) const PATH_STREAM: u64 = 0x7061_7468;

/// The motions the scene file gives its actors (sway seeds derived from the scene seed).
/// `phase_models[i]` holds one fitted phase model per layer of actor `i` when that
/// character plays with variation (see [`crate::content::scene`]). Reads the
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
