//! Scenes as runtime content: a prepared scene plus the motion that drives each actor.
//!
//! A character's phase follows its base timing (pose A -> B -> A, eased, once per
//! `period`); a prop with a `sway` table swings from a wind-driven damped pendulum. Every
//! source is a function of (scene, seed, n), so frame n is reproducible.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::InputError;
use crate::motion::{MotionSource, PingPong};
use crate::raster::Pixmap;
use crate::render::{PrepareSettings, PreparedScene, Renderer};
use crate::scene::{self, ActorKind, Scene};
use crate::trajectory::{PendulumSway, SwaySettings, block_seed};

use super::content::{Content, Loader, View, utf8};

/// How one actor moves.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Motion {
    /// A character's eased A -> B -> A cycle of `period` seconds.
    Cycle { period: f64 },
    /// A prop swinging like a wind-driven pendulum.
    Sway(SwaySettings),
    /// A prop that stands still.
    Still,
}

/// A scene ready to play: its prepared pictures and the motion of each actor.
pub struct SceneContent {
    prepared: PreparedScene,
    motions: Vec<Motion>,
}

/// Per-playback state: one motion source per actor, the poses of the current frame, and the
/// renderer's scratch buffers.
pub struct SceneState {
    sources: Vec<Option<Box<dyn MotionSource>>>,
    poses: Vec<f64>,
    renderer: Renderer,
}

impl SceneContent {
    /// Prepares `scene` (reads and traces every picture) and sets up its actors' motion.
    pub fn new(scene: &Scene) -> Result<Self, InputError> {
        let prepared = PreparedScene::prepare(scene, &PrepareSettings::default())?;
        let motions = scene
            .actors
            .iter()
            .enumerate()
            .map(|(i, actor)| match &actor.kind {
                ActorKind::Character(c) => Ok(Motion::Cycle { period: c.period }),
                ActorKind::Prop(p) => match &p.sway {
                    Some(s) => {
                        let settings = SwaySettings {
                            amplitude_rad: s.amplitude_deg.to_radians(),
                            length_m: s.length_m,
                            damping_per_s: s.damping.max(1e-3),
                            wind: true,
                            fps: scene.fps as f64,
                            seed: block_seed(scene.seed, i as u64),
                        };
                        // Validate now, so a bad sway is a load error, not a playback one.
                        PendulumSway::new(settings).map_err(|e| {
                            InputError::key(&scene.path, format!("actor[{i}].sway"), e.to_string())
                        })?;
                        Ok(Motion::Sway(settings))
                    }
                    None => Ok(Motion::Still),
                },
            })
            .collect::<Result<_, InputError>>()?;
        Ok(SceneContent { prepared, motions })
    }

    /// The prepared scene (for tools that draw single frames).
    pub fn prepared(&self) -> &PreparedScene {
        &self.prepared
    }
}

impl Content for SceneContent {
    type State = SceneState;

    fn canvas_size(&self) -> (u32, u32) {
        self.prepared.size
    }

    fn new_state(&self, _seed: u64, _out_size: (u32, u32)) -> SceneState {
        let fps = self.prepared.fps;
        let sources = self
            .motions
            .iter()
            .map(|m| -> Option<Box<dyn MotionSource>> {
                match *m {
                    Motion::Cycle { period } => Some(Box::new(PingPong::new(period, fps))),
                    Motion::Sway(settings) => PendulumSway::new(settings)
                        .ok()
                        .map(|s| Box::new(s) as Box<dyn MotionSource>),
                    Motion::Still => None,
                }
            })
            .collect();
        SceneState {
            sources,
            poses: vec![0.0; self.motions.len()],
            renderer: Renderer::new(),
        }
    }

    fn render(&self, state: &mut SceneState, n: u64, view: &View, out: &mut Pixmap) {
        for (pose, source) in state.poses.iter_mut().zip(&mut state.sources) {
            *pose = source.as_mut().map_or(0.0, |s| s.sample(n));
        }
        state
            .renderer
            .render(&self.prepared, &state.poses, view, [0, 0, 0, 255], out);
    }
}

/// Loads scene files for the runtime's watcher: parse, validate, prepare.
#[derive(Debug, Default)]
pub struct SceneLoader {
    pictures: Vec<PathBuf>,
}

impl Loader for SceneLoader {
    type Content = SceneContent;

    fn parse(&mut self, path: &Path, bytes: &[u8]) -> Result<Arc<SceneContent>, InputError> {
        let scene = scene::parse(path, utf8(path, bytes)?)?;
        let content = SceneContent::new(&scene)?;
        self.pictures = scene_pictures(&scene);
        Ok(Arc::new(content))
    }

    fn dependencies(&self) -> Vec<PathBuf> {
        self.pictures.clone()
    }
}

/// Every picture file a scene reads.
fn scene_pictures(scene: &Scene) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = scene.background.iter().cloned().collect();
    for actor in &scene.actors {
        match &actor.kind {
            ActorKind::Character(c) => {
                out.extend(c.poses.iter().cloned());
                out.extend(c.labels.iter().flatten().cloned());
            }
            ActorKind::Prop(p) => out.push(p.picture.clone()),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo() -> Scene {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo/scene.toml");
        scene::load(&path).expect("the demo scene loads")
    }

    #[test]
    fn frames_are_a_function_of_n() {
        let content = SceneContent::new(&demo()).unwrap();
        let (w, h) = content.canvas_size();
        let view = View::identity((w, h));
        let mut straight = content.new_state(1, (w, h));
        let mut skipping = content.new_state(1, (w, h));
        let (mut a, mut b) = (Pixmap::new(w, h), Pixmap::new(w, h));
        for n in 0..40 {
            content.render(&mut straight, n, &view, &mut a);
        }
        content.render(&mut skipping, 39, &view, &mut b);
        assert_eq!(a, b, "frame 39 straight through equals frame 39 jumped to");
        content.render(&mut skipping, 10, &view, &mut b);
        assert_ne!(a, b, "the demo moves");
    }

    #[test]
    fn the_robot_cycles_and_the_plants_sway() {
        let content = SceneContent::new(&demo()).unwrap();
        let mut state = content.new_state(0, content.canvas_size());
        let names: Vec<bool> = content
            .prepared
            .actors
            .iter()
            .map(|a| matches!(a, crate::render::PreparedActor::Character(_)))
            .collect();
        let mut seen = vec![(f64::MAX, f64::MIN); names.len()];
        for n in 0..300 {
            for (i, s) in state.sources.iter_mut().enumerate() {
                if let Some(s) = s {
                    let v = s.sample(n);
                    seen[i] = (seen[i].0.min(v), seen[i].1.max(v));
                }
            }
        }
        for (i, is_character) in names.iter().enumerate() {
            let (lo, hi) = seen[i];
            if *is_character {
                assert!(
                    lo < 0.01 && hi > 0.99,
                    "character phase spans [0, 1]: {lo}..{hi}"
                );
            } else {
                assert!(hi - lo > 0.01, "prop {i} sways: {lo}..{hi}");
            }
        }
    }
}
