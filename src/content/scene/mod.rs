//! Scenes as content: a prepared scene plus the motion that drives each actor.
//!
//! A character's phase follows its base timing (pose A -> B -> A, eased, once per
//! `period`, or each layer by its BARMA forecast) and may travel along a `path`; a prop with
//! a `sway` table swings from a wind-driven damped pendulum. A `retarget.toml` beside the
//! scene (or given with `--retarget`) replaces the sway of the props it names, or the
//! phase of a character's layers, or its path; editing it swaps the new motion in while the
//! pictures stay prepared (see [`motion`]). Every source is a function of
//! (scene, seed, n), so frame n is reproducible.
//!
//! The folder holds this module ([`SceneContent`], its [`SceneLoader`] and the
//! [`Playable`] the editor shares) and [`motion`] (what moves each actor, the trajectories
//! that drive a character, how a retarget changes them, the blend at a swap). It may import the scene file ([`crate::scene`]), the prepared
//! scene and renderer ([`crate::render`]), the motion sources ([`crate::motion`],
//! [`crate::trajectory`], [`crate::style`]'s trajectories) and, of the player, only the
//! [`Content`] and [`Loader`] traits; the player never imports it.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::InputError;
use crate::prepare::{
    FitOptions, ModelOutcome, PrepareSettings, default_model_path, prepare_fitted_reusing,
};
use crate::raster::Pixmap;
use crate::render::PreparedActor;
use crate::render::{PreparedScene, Renderer};
use crate::reuse::{Key, Reuse, ReuseCounts};
use crate::scene::retarget_file::load_retargets;
use crate::scene::{self, ActorKind, Scene};
use crate::trajectory::{PhaseSettings, StoredSeries, fit_phase, load_series, store_series};

use self::motion::{ActorMotion, MotionState, Rates, retargeted, scene_motions};
use crate::runtime::content::{Content, Loader, View, utf8};

pub mod motion;

/// The retarget file a scene picks up from its own folder.
pub const RETARGET_FILE: &str = "retarget.toml";

/// A scene ready to play: its prepared pictures and the motion of each actor.
pub struct SceneContent {
    prepared: Arc<PreparedScene>,
    /// Actor names in scene order (retargets name their component).
    names: Arc<[String]>,
    /// The motions the scene file gives (a retarget starts from these, not from the last).
    scene_motions: Arc<[ActorMotion]>,
    /// The motions playing: the scene's, with a retarget applied.
    motions: Vec<ActorMotion>,
    /// The scene's model file (`barma:NAME` retargets read their series from it).
    model_file: Arc<Path>,
}

/// A scene's prepared pictures with what drives them: what `play` and the editor play.
pub struct Playable {
    /// The pictures, traced and gridded, with the fitted key-motions attached.
    pub prepared: PreparedScene,
    /// Each character layer's fitted phase series, when it plays with variation.
    pub phase_models: Vec<Option<Vec<Arc<StoredSeries>>>>,
    /// Each actor's motion.
    pub motions: Vec<ActorMotion>,
}

impl Playable {
    /// Prepares `scene`: reads and traces every picture (matting those with a `matte`),
    /// loads the fitted model beside the scene file or fits and writes it (a model that
    /// cannot be written is a warning: the next load fits again), and sets up every
    /// actor's motion.
    pub fn prepare(scene: &Scene) -> Result<Playable, InputError> {
        Playable::prepare_reusing(scene, &mut Reuse::off())
    }

    /// [`Playable::prepare`], taking every stage whose inputs are unchanged (mattes, pose
    /// pairs, prop grids, component fits, the phase fit) from `reuse`.
    pub fn prepare_reusing(scene: &Scene, reuse: &mut Reuse) -> Result<Playable, InputError> {
        let model = default_model_path(&scene.path);
        let (prepared, outcome) = prepare_fitted_reusing(
            scene,
            &PrepareSettings::default(),
            &FitOptions::default(),
            &model,
            &|_, _| {},
            reuse,
        )?;
        if let ModelOutcome::Fitted {
            saved: Some(Err(e)),
            ..
        } = &outcome
        {
            tracing::warn!("fitted the scene's key-motions but could not save them: {e}");
        }
        let phase_models = phase_models_reusing(scene, &prepared, &model, true, reuse);
        let motions = scene_motions(scene, &prepared, &phase_models)?;
        Ok(Playable {
            prepared,
            phase_models,
            motions,
        })
    }
}

/// Per-playback state: the actors' motion sources (and blends after a retarget) and the
/// renderer's scratch buffers.
pub struct SceneState {
    motion: MotionState,
    renderer: Renderer,
}

impl SceneContent {
    /// Prepares `scene` (reads and traces every picture, loads the fitted model beside it or
    /// fits and writes it) and sets up its actors' motion.
    pub fn new(scene: &Scene) -> Result<Self, InputError> {
        SceneContent::new_reusing(scene, &mut Reuse::off())
    }

    /// [`SceneContent::new`], taking unchanged stages from `reuse` (see
    /// [`Playable::prepare_reusing`]).
    pub fn new_reusing(scene: &Scene, reuse: &mut Reuse) -> Result<Self, InputError> {
        let model = default_model_path(&scene.path);
        let Playable {
            prepared, motions, ..
        } = Playable::prepare_reusing(scene, reuse)?;
        Ok(SceneContent {
            prepared: Arc::new(prepared),
            names: scene.actors.iter().map(|a| a.name.clone()).collect(),
            scene_motions: motions.clone().into(),
            motions,
            model_file: model.into(),
        })
    }

    /// The same scene and pictures with the retargets of `path` applied on top of the
    /// scene's own motions (an earlier retarget is replaced, not added to). Reads the
    /// retarget file, its CSV sources and the model file's series; prepares nothing.
    pub fn retargeted(&self, path: &Path) -> Result<Self, InputError> {
        let retargets = load_retargets(path)?;
        let motions = retargeted(
            path,
            &self.model_file,
            &retargets,
            &self.prepared,
            &self.names,
            &self.scene_motions,
        )?;
        Ok(SceneContent {
            prepared: self.prepared.clone(),
            names: self.names.clone(),
            scene_motions: self.scene_motions.clone(),
            motions,
            model_file: self.model_file.clone(),
        })
    }

    /// The prepared scene (for tools that draw single frames).
    pub fn prepared(&self) -> &PreparedScene {
        &self.prepared
    }

    /// Each actor's motion and sway geometry as playing now.
    pub fn motions(&self) -> &[ActorMotion] {
        &self.motions
    }
}

impl Content for SceneContent {
    type State = SceneState;

    fn canvas_size(&self) -> (u32, u32) {
        self.prepared.size
    }

    fn frame_rate(&self) -> Option<u32> {
        Some(self.prepared.fps)
    }

    fn new_state(&self, seed: Option<u64>, _out_size: (u32, u32), fps: u32) -> SceneState {
        let seed = seed.unwrap_or(self.prepared.seed);
        let rates = Rates {
            scene: self.prepared.fps,
            play: fps,
        };
        SceneState {
            motion: MotionState::new(&self.motions, rates, seed),
            renderer: Renderer::parallel(),
        }
    }

    fn render(&self, state: &mut SceneState, n: u64, view: &View, out: &mut Pixmap) {
        let frame = state.motion.sample(&self.motions, n);
        state.renderer.render_layered(
            &self.prepared,
            frame.poses,
            frame.sways,
            frame.layers,
            view,
            view.backdrop(),
            out,
        );
    }

    fn recycle(&self, old: SceneState, fresh: &mut SceneState) {
        fresh.renderer = old.renderer;
    }

    fn take_over(&self, previous: &Self, state: &mut SceneState, n: u64) -> bool {
        Arc::ptr_eq(&self.prepared, &previous.prepared)
            && state.motion.retarget(&previous.motions, &self.motions, n)
    }
}

/// Every layer's fitted phase model for each character that plays with variation (`None`
/// for the others and for props). One model serves them all (it lives in cycle time, see
/// [`crate::trajectory::PhaseSettings`]): read from the model file under its key, or fitted
/// now, and stored there when `store` says so (`play` on the watcher thread, `inbetween fit`
/// ahead of time; `check` writes nothing but prepares the same model). Never fails: a fit
/// that cannot keep the period falls back to one that does, and says so in one log line
/// naming the actors.
pub fn phase_models(
    scene: &Scene,
    prepared: &PreparedScene,
    model_file: &Path,
    store: bool,
) -> Vec<Option<Vec<Arc<StoredSeries>>>> {
    phase_models_reusing(scene, prepared, model_file, store, &mut Reuse::off())
}

/// [`phase_models`], taking the phase model from `reuse` when an earlier preparation read
/// or fitted it for the same settings (it depends on nothing else).
pub fn phase_models_reusing(
    scene: &Scene,
    prepared: &PreparedScene,
    model_file: &Path,
    store: bool,
    reuse: &mut Reuse,
) -> Vec<Option<Vec<Arc<StoredSeries>>>> {
    let layers: Vec<Option<usize>> = scene
        .actors
        .iter()
        .zip(&prepared.actors)
        .map(|(actor, ready)| match (&actor.kind, ready) {
            (ActorKind::Character(spec), PreparedActor::Character(c)) if spec.variation > 0.0 => {
                Some(c.layers.len())
            }
            _ => None,
        })
        .collect();
    let names: Vec<&str> = scene
        .actors
        .iter()
        .zip(&layers)
        .filter(|(_, l)| l.is_some())
        .map(|(a, _)| a.name.as_str())
        .collect();
    if names.is_empty() {
        return vec![None; layers.len()];
    }
    let settings = PhaseSettings::default();
    let mut key = Key::new("phase fit");
    key.bytes(settings.key().as_bytes());
    let model: Result<_, std::convert::Infallible> = reuse.get_or_try(key, || {
        Ok(stored_or_fitted(&settings, model_file, store, &names))
    });
    let model = model.unwrap_or_else(|never| match never {});
    layers
        .iter()
        .map(|l| l.map(|count| vec![model.clone(); count]))
        .collect()
}

/// The phase model for `settings` from `model_file`, or fitted (and stored there when
/// `store`). A model file that cannot be written costs the next load another fit, nothing
/// more. `actors` are the characters that play it, named in the fallback's log line.
fn stored_or_fitted(
    settings: &PhaseSettings,
    model_file: &Path,
    store: bool,
    actors: &[&str],
) -> Arc<StoredSeries> {
    let key = settings.key();
    if let Ok(stored) = load_series(model_file, &key) {
        return stored;
    }
    let fitted = fit_phase(settings);
    if let Some(why) = &fitted.fallback {
        tracing::warn!(
            "{}: phase forecast by the base cycle with its fitted innovations ({why})",
            actors.join(", ")
        );
    }
    if store && let Err(e) = store_series(model_file, &key, &fitted.stored) {
        tracing::warn!("fitted the layers' phase model but could not save it: {e}");
    }
    Arc::new(fitted.stored)
}

/// The retarget file beside `scene` (which may not exist).
pub fn retarget_beside(scene: &Path) -> PathBuf {
    scene.parent().unwrap_or(Path::new(".")).join(RETARGET_FILE)
}

/// Loads scene files for the runtime's watcher: parse, validate, check the memory
/// estimate, prepare, and apply the scene folder's `retarget.toml` when there is one.
/// Keeps what the current and previous scene prepared ([`Reuse`]): a reload re-does only
/// the stages whose inputs changed.
#[derive(Debug)]
pub struct SceneLoader {
    pictures: Vec<PathBuf>,
    max_memory: u64,
    reuse: Reuse,
}

impl Default for SceneLoader {
    fn default() -> Self {
        SceneLoader::with_max_memory(scene::DEFAULT_MAX_MEMORY)
    }
}

impl SceneLoader {
    /// A loader refusing scenes estimated to need more than `max_memory` bytes.
    pub fn with_max_memory(max_memory: u64) -> Self {
        SceneLoader {
            pictures: Vec::new(),
            max_memory,
            reuse: Reuse::new(),
        }
    }

    /// The same loader preparing every scene from scratch (`false`), as each load did
    /// before reuse: for measuring what reuse saves.
    pub fn reusing(mut self, reuse: bool) -> Self {
        self.reuse = if reuse { Reuse::new() } else { Reuse::off() };
        self
    }

    /// How many stages the last load reused and computed.
    pub fn reuse_counts(&self) -> ReuseCounts {
        self.reuse.counts()
    }

    /// Parses and prepares with the stages kept from earlier loads.
    fn parse_reusing(
        &mut self,
        path: &Path,
        bytes: &[u8],
    ) -> Result<Arc<SceneContent>, InputError> {
        let scene = scene::parse(path, utf8(path, bytes)?)?;
        scene::check_memory(&scene, self.max_memory)?;
        for warning in scene::off_canvas_warnings(&scene)? {
            tracing::warn!("{warning}");
        }
        let mut content = SceneContent::new_reusing(&scene, &mut self.reuse)?;
        let retarget = retarget_beside(path);
        // A retarget that exists but is no regular file (a FIFO) is an error, not absent.
        if retarget.exists() {
            content = content.retargeted(&retarget)?;
        }
        self.pictures = scene_pictures(&scene);
        Ok(Arc::new(content))
    }
}

impl Loader for SceneLoader {
    type Content = SceneContent;

    fn parse(&mut self, path: &Path, bytes: &[u8]) -> Result<Arc<SceneContent>, InputError> {
        self.reuse.begin();
        let content = self.parse_reusing(path, bytes);
        self.reuse.finish(content.is_ok());
        let ReuseCounts { hits, misses } = self.reuse.counts();
        tracing::debug!(
            "{}: {hits} prepared stage(s) reused, {misses} computed",
            path.display()
        );
        content
    }

    fn dependencies(&self) -> Vec<PathBuf> {
        self.pictures.clone()
    }

    fn apply_side_file(
        &mut self,
        current: &Arc<SceneContent>,
        path: &Path,
    ) -> Result<Arc<SceneContent>, InputError> {
        Ok(Arc::new(current.retargeted(path)?))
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
        let mut straight = content.new_state(Some(1), (w, h), 30);
        let mut skipping = content.new_state(Some(1), (w, h), 30);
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
        let mut state = content.new_state(None, content.canvas_size(), 30);
        let names: Vec<bool> = content
            .prepared
            .actors
            .iter()
            .map(|a| matches!(a, crate::render::PreparedActor::Character(_)))
            .collect();
        let mut seen = vec![(f64::MAX, f64::MIN); names.len()];
        for n in 0..300 {
            let poses = state.motion.sample(&content.motions, n).poses;
            for (i, v) in poses.iter().enumerate() {
                seen[i] = (seen[i].0.min(*v), seen[i].1.max(*v));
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

    /// A copy of the demo scene in a fresh folder, with `retarget` beside it when given.
    fn demo_copy(retarget: Option<&str>) -> testkit::TempDir {
        let dir = testkit::TempDir::new("scene-retarget").unwrap();
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/demo");
        for entry in std::fs::read_dir(src).unwrap() {
            let entry = entry.unwrap();
            std::fs::copy(entry.path(), dir.path().join(entry.file_name())).unwrap();
        }
        if let Some(text) = retarget {
            std::fs::write(dir.path().join(RETARGET_FILE), text).unwrap();
        }
        dir
    }

    fn amplitude_deg(content: &SceneContent, actor: usize) -> f64 {
        match &content.motions()[actor].motion {
            motion::Motion::Sway(s) => s.amplitude_rad.to_degrees(),
            other => panic!("actor {actor} does not sway from a pendulum: {other:?}"),
        }
    }

    #[test]
    fn a_retarget_beside_the_scene_replaces_the_sway_and_shares_the_pictures() {
        let dir = demo_copy(Some(
            "[flower]\ncomponent = \"flower\"\nsource = \"pendulum\"\namplitude_deg = 20\n",
        ));
        let scene_file = dir.path().join("scene.toml");
        let mut loader = SceneLoader::default();
        let content = loader.load(&scene_file).unwrap();
        assert!((amplitude_deg(&content, 1) - 20.0).abs() < 1e-9);
        assert!(
            (amplitude_deg(&content, 0) - 5.0).abs() < 1e-9,
            "the bush keeps its sway"
        );
        // The flower kept its scene pivot.
        assert_eq!(
            content.motions()[1].sway.unwrap().pivot,
            glam::Vec2::new(64.0, 126.0)
        );
        let other = dir.path().join("calm.toml");
        std::fs::write(
            &other,
            "[both]\ncomponent = [\"bush\", \"flower\"]\nsource = \"pendulum\"\namplitude_deg = 2\nbend = 0\n",
        )
        .unwrap();
        let calm = loader.apply_side_file(&content, &other).unwrap();
        assert!(
            Arc::ptr_eq(&calm.prepared, &content.prepared),
            "no picture re-prepared"
        );
        assert!((amplitude_deg(&calm, 0) - 2.0).abs() < 1e-9);
        assert_eq!(calm.motions()[1].sway.unwrap().bend, 0.0);
        // A retarget replaces the last one: the flower's 20 degrees came from the file
        // beside the scene, and a file that names only the bush gives the flower its scene
        // sway back.
        std::fs::write(
            &other,
            "[bush]\ncomponent = \"bush\"\nsource = \"pendulum\"\namplitude_deg = 3\n",
        )
        .unwrap();
        let bush_only = loader.apply_side_file(&calm, &other).unwrap();
        assert!((amplitude_deg(&bush_only, 1) - 9.0).abs() < 1e-9);
        // Playback takes over in place: the robot's source keeps running.
        let mut state = content.new_state(None, content.canvas_size(), 30);
        assert!(calm.take_over(&content, &mut state, 10));
        let reloaded = loader.load(&scene_file).unwrap();
        assert!(
            !reloaded.take_over(&calm, &mut state, 11),
            "new pictures: a fresh state"
        );
    }

    #[test]
    fn broken_retargets_name_the_file_and_the_problem() {
        let dir = demo_copy(None);
        let content = SceneLoader::default()
            .load(&dir.path().join("scene.toml"))
            .unwrap();
        let file = dir.path().join(RETARGET_FILE);
        std::fs::write(dir.path().join("sway.csv"), "t,deg\n0,1\n0.03,95\n").unwrap();
        for (text, needle) in [
            (
                "[a]\ncomponent = \"tree\"\nsource = \"pendulum\"",
                "no actor `tree` in the scene (props: bush, flower; characters: robot)",
            ),
            (
                "[a]\ncomponent = \"robot\"\nsource = \"pendulum\"",
                "`robot` is a character",
            ),
            (
                "[a]\ncomponent = \"bush\"\npivot = [900, 10]\nsource = \"pendulum\"",
                "a.pivot",
            ),
            (
                "[a]\ncomponent = \"bush\"\nsource = \"sway.csv\"\ncolumn = \"deg\"",
                "row 2 of column `deg`: 95 degrees",
            ),
            (
                "[a]\ncomponent = \"bush\"\nsource = \"sway.csv\"\ncolumn = \"theta\"",
                "no column `theta`",
            ),
            (
                "[a]\ncomponent = \"bush\"\nsource = \"pendulum\"\ndamping = 0",
                "damping",
            ),
        ] {
            std::fs::write(&file, text).unwrap();
            let err = SceneLoader::default()
                .apply_side_file(&content, &file)
                .err()
                .unwrap_or_else(|| panic!("{text} was accepted"))
                .to_string();
            assert!(err.contains(needle), "{needle}: {err}");
            assert!(
                err.contains("retarget.toml") || err.contains("sway.csv"),
                "{err}"
            );
        }
        // The same broken file beside the scene fails the load with the same message.
        let err = SceneLoader::default()
            .load(&dir.path().join("scene.toml"))
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("damping"), "{err}");
    }

    #[test]
    fn a_csv_retarget_plays_its_column_in_radians() {
        let mut csv = String::from("frame,theta_deg\n");
        for k in 0..200 {
            csv += &format!("{k},{}\n", 10.0 * (k as f64 * 0.2).sin());
        }
        let dir = demo_copy(Some(
            "[bush]\ncomponent = \"bush\"\nsource = \"sway.csv\"\ncolumn = \"theta_deg\"\n",
        ));
        std::fs::write(dir.path().join("sway.csv"), csv).unwrap();
        let content = SceneLoader::default()
            .load(&dir.path().join("scene.toml"))
            .unwrap();
        let mut state = content.new_state(None, content.canvas_size(), 30);
        for k in 0..100u64 {
            let poses = state.motion.sample(&content.motions, k).poses;
            let want = (10.0 * (k as f64 * 0.2).sin()).to_radians();
            assert!((poses[0] - want).abs() < 1e-12, "frame {k}");
        }
    }

    #[test]
    fn a_barma_retarget_forecasts_the_series_stored_in_the_model_file() {
        use crate::trajectory::{ArmaModel, ForecastSource, StoredSeries, store_series};
        let dir = demo_copy(None);
        let scene_file = dir.path().join("scene.toml");
        let content = SceneLoader::default().load(&scene_file).unwrap();
        let retarget = dir.path().join(RETARGET_FILE);
        let text = "[bush]\ncomponent = \"bush\"\nsource = \"barma:osc\"\nseed = 4\nnoise = 0.5\n";
        std::fs::write(&retarget, text).unwrap();
        let err = SceneLoader::default()
            .apply_side_file(&content, &retarget)
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.contains("key `bush.source`") && err.contains("no series `osc`"),
            "{err}"
        );
        // d_t = 2 cos(w) d_{t-1} - d_{t-2}: a sinusoid of 0.1 rad.
        let w: f64 = 0.2;
        let model = ArmaModel {
            intercept: 0.0,
            phi: vec![2.0 * w.cos(), -1.0],
            kappa: vec![],
            plane: None,
            kernels: vec![],
            innovation_scale: 0.002,
            range: [-0.1, 0.1],
            amplitude: 0.1,
        };
        let history: Vec<f64> = (0..60).map(|n| 0.1 * (w * n as f64).sin()).collect();
        let stored = StoredSeries {
            model: model.clone(),
            history: history.clone(),
        };
        store_series(&default_model_path(&scene_file), "osc", &stored).unwrap();
        let swayed = SceneLoader::default()
            .apply_side_file(&content, &retarget)
            .unwrap();
        let mut state = swayed.new_state(None, swayed.canvas_size(), 30);
        let mut direct = ForecastSource::new(
            Arc::new(model),
            Arc::new(history),
            0.5 * 0.002,
            4,
            60,
            Some([-1.5, 1.5]),
        );
        use crate::motion::MotionSource;
        let mut peak: f64 = 0.0;
        for n in 0..200u64 {
            let poses = state.motion.sample(&swayed.motions, n).poses;
            assert_eq!(poses[0], direct.sample(n), "frame {n}");
            peak = peak.max(poses[0].abs());
        }
        assert!(peak > 0.05 && peak < 0.2, "it sways about 0.1 rad: {peak}");
        // The key-motions in the model file are still there: the scene loads without a refit.
        assert!(SceneLoader::default().load(&scene_file).is_ok());
    }
}
