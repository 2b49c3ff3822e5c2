//! The regression in preparation: how a character's points travel ([`Motion`]), the hash
//! of everything the fit reads, fitting every component (reusing unchanged ones), and the
//! model file beside the scene (what the fit reads and how its key-motions attach to the
//! layers is `key_motions`).
//!
//! [`prepare_fitted`] is what `render`, `eval` and `play` call: it prepares the scene, then
//! loads the model file when its recorded input hash matches (file times are not trusted: a
//! fresh clone resets them) and fits on demand otherwise, saving the result for next time.
//! A model file of another version or a corrupt one is an error that says to run
//! `inbetween fit`, which overwrites it.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use crate::error::InputError;
use crate::keymotion::Interpolation;
use crate::keymotion::file::{FittedComponent, InputHasher, KeyMotionModel, VERSION};
use crate::keymotion::fit::{ComponentResult, fit_components, fit_selected};
use crate::regress::FieldSettings;
use crate::render::PreparedScene;
use crate::reuse::{Key, Reuse};
use crate::scene::{ActorKind, Scene};

use super::PrepareSettings;

/// How a character's contour points travel between its poses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Motion {
    /// Straight lines between corresponding anchors (no regression, nothing to fit).
    Direct,
    /// The regression's key-motions, `u + s f(u)`. The default: it measures best against
    /// real in-between frames (docs/regression.md).
    #[default]
    Linear,
    /// The regression's key-motions, per-bone (or global) rotation plus `s` times the
    /// residual field.
    Rigid,
}

impl Motion {
    /// Every mode, in the order `--help` lists them.
    pub const ALL: [Motion; 3] = [Motion::Direct, Motion::Linear, Motion::Rigid];

    /// The key-motion interpolation, or `None` when nothing is fitted.
    pub fn interpolation(self) -> Option<Interpolation> {
        match self {
            Motion::Direct => None,
            Motion::Linear => Some(Interpolation::Linear),
            Motion::Rigid => Some(Interpolation::Rigid),
        }
    }

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Motion::Direct => "direct",
            Motion::Linear => "linear",
            Motion::Rigid => "rigid",
        }
    }
}

impl FromStr for Motion {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Motion::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("`{s}` is not a motion (use direct, linear or rigid)"))
    }
}

impl std::fmt::Display for Motion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Everything the fit is told besides the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct FitOptions {
    /// Direct paths or key-motions of which kind.
    pub motion: Motion,
    /// The regression's settings (chain length, priors, seed).
    pub field: FieldSettings,
    /// Components fitted at once (one chain per thread).
    pub threads: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            motion: Motion::default(),
            field: FieldSettings::default(),
            threads: std::thread::available_parallelism().map_or(2, |n| n.get()),
        }
    }
}

/// Where a scene's model file goes when none is named: beside the scene, same stem,
/// extension `.model` (`scenes/demo/scene.toml` -> `scenes/demo/scene.model`).
pub fn default_model_path(scene: &Path) -> PathBuf {
    scene.with_extension("model")
}

/// Adds what the fit depends on besides the pictures: the program and format versions,
/// the preparation knobs that shape the correspondences, the key-motion mode, the
/// regression settings, and the regression's inputs themselves (every component's anchors
/// and their correspondences, so a change in an earlier stage's code refits too).
pub fn hash_settings(
    hasher: &mut InputHasher,
    prepared: &PreparedScene,
    prepare: &PrepareSettings,
    options: &FitOptions,
) {
    hasher.add("program", env!("CARGO_PKG_VERSION").as_bytes());
    hasher.add("format", &VERSION.to_le_bytes());
    hasher.add("anchor_spacing", &prepare.anchor_spacing.to_le_bytes());
    hasher.add(
        "displacement_smoothing",
        &prepare.displacement_smoothing.to_le_bytes(),
    );
    hasher.add("motion", options.motion.name().as_bytes());
    let field = serde_json::to_vec(&options.field).unwrap_or_default();
    hasher.add("field", &field);
    for input in prepared.fit_inputs() {
        let bytes: Vec<u8> = input
            .anchors
            .iter()
            .chain(&input.targets)
            .flat_map(|p| [p.x.to_le_bytes(), p.y.to_le_bytes()])
            .flatten()
            .collect();
        hasher.add(&input.name, &bytes);
    }
}

/// The hash of everything a scene's fit reads: the scene text, every character's pose and
/// label pictures (their bytes), the settings and the prepared correspondences.
pub fn scene_inputs_hash(
    scene: &Scene,
    prepared: &PreparedScene,
    prepare: &PrepareSettings,
    options: &FitOptions,
) -> Result<String, InputError> {
    let mut hasher = InputHasher::default();
    let read = |path: &Path| crate::input_file::read_bytes(path, crate::input_file::MAX_TEXT_BYTES);
    hasher.add("scene", &read(&scene.path)?);
    // Pictures are named as the scene names them (relative to its folder), not as the
    // command line reached the scene: `fit scene.toml` and `render /abs/scene.toml` agree.
    let folder = match scene.path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    for actor in &scene.actors {
        if let ActorKind::Character(c) = &actor.kind {
            for path in c.poses.iter().chain(c.labels.iter().flatten()) {
                let relative = path.strip_prefix(folder).unwrap_or(path);
                let name: PathBuf = relative
                    .components()
                    .filter(|c| matches!(c, std::path::Component::Normal(_)))
                    .collect();
                hasher.add(&name.to_string_lossy(), &read(path)?);
            }
        }
    }
    hash_settings(&mut hasher, prepared, prepare, options);
    Ok(hasher.finish())
}

/// What [`prepare_fitted`] did about the model.
#[derive(Debug)]
pub enum ModelOutcome {
    /// Direct motion, or no character: nothing to fit.
    NotNeeded,
    /// The model file matched the inputs and was used.
    Loaded(PathBuf),
    /// The model was fitted now; `saved` says whether it was written (a read-only folder
    /// only costs the next run a refit).
    Fitted {
        /// The components' fit results (summary and time).
        results: Vec<ComponentResult>,
        /// Where it was written, or why not.
        saved: Option<Result<PathBuf, InputError>>,
    },
}

/// Fits every component of `prepared` (in parallel) into a model recording `inputs_hash`.
/// `source` names the scene in errors (a component with too few anchors, collinear
/// anchors). `on_done(finished, name)` reports progress.
pub fn fit_model(
    prepared: &PreparedScene,
    inputs_hash: String,
    options: &FitOptions,
    source: &Path,
    on_done: &(dyn Fn(usize, &str) + Sync),
) -> Result<(KeyMotionModel, Vec<ComponentResult>), InputError> {
    let mode = options.motion.interpolation().unwrap_or_default();
    let inputs = prepared.fit_inputs();
    let results = fit_components(&inputs, &options.field, mode, options.threads, on_done)
        .map_err(|e| InputError::file(source, e.to_string()))?;
    let model = KeyMotionModel {
        inputs_hash,
        components: results.iter().map(|r| r.fitted.clone()).collect(),
        series: Default::default(),
    };
    Ok((model, results))
}

/// What one component's fit reads: its index (which seeds its chain), its input, the
/// regression's settings and the key-motion mode. One key per component of `prepared`.
fn fit_keys<'a>(
    prepared: &'a PreparedScene,
    options: &'a FitOptions,
) -> impl Iterator<Item = Key> + 'a {
    let mode = options.motion.interpolation().unwrap_or_default();
    prepared
        .fit_inputs()
        .into_iter()
        .enumerate()
        .map(move |(index, input)| {
            let mut key = Key::new("component fit");
            key.debug(&(index, &input, &options.field, mode));
            key
        })
}

/// [`fit_model`], taking each component whose fit inputs are unchanged from `reuse` and
/// fitting the others; a reused component's result reports no time.
fn fit_model_reusing(
    prepared: &PreparedScene,
    inputs_hash: String,
    options: &FitOptions,
    source: &Path,
    on_done: &(dyn Fn(usize, &str) + Sync),
    reuse: &mut Reuse,
) -> Result<(KeyMotionModel, Vec<ComponentResult>), InputError> {
    if !reuse.enabled() {
        return fit_model(prepared, inputs_hash, options, source, on_done);
    }
    let keys: Vec<Key> = fit_keys(prepared, options).collect();
    let mut results: Vec<Option<ComponentResult>> = Vec::with_capacity(keys.len());
    for key in &keys {
        let kept: Result<FittedComponent, ()> = reuse.get_or_try(key.clone(), || Err(()));
        results.push(kept.ok().map(|fitted| ComponentResult {
            fitted,
            elapsed: Duration::ZERO,
        }));
    }
    let missing: Vec<usize> = (0..keys.len()).filter(|&i| results[i].is_none()).collect();
    if !missing.is_empty() {
        let mode = options.motion.interpolation().unwrap_or_default();
        let inputs = prepared.fit_inputs();
        let fitted = fit_selected(
            &inputs,
            &missing,
            &options.field,
            mode,
            options.threads,
            on_done,
        )
        .map_err(|e| InputError::file(source, e.to_string()))?;
        for (i, result) in missing.into_iter().zip(fitted) {
            reuse.insert(keys[i].clone(), result.fitted.clone());
            results[i] = Some(result);
        }
    }
    let results: Vec<ComponentResult> = results.into_iter().flatten().collect();
    let model = KeyMotionModel {
        inputs_hash,
        components: results.iter().map(|r| r.fitted.clone()).collect(),
        series: Default::default(),
    };
    Ok((model, results))
}

/// Fits `prepared` now and attaches the result, with no model file (two pictures given
/// without a scene, or an evaluation): the fit's results, empty for direct motion.
pub fn fit_in_place(
    prepared: &mut PreparedScene,
    options: &FitOptions,
    source: &Path,
    on_done: &(dyn Fn(usize, &str) + Sync),
) -> Result<Vec<ComponentResult>, InputError> {
    if options.motion == Motion::Direct {
        return Ok(Vec::new());
    }
    let (model, results) = fit_model(prepared, String::new(), options, source, on_done)?;
    prepared.attach_model(&model, source)?;
    Ok(results)
}

/// Prepares `scene` and, unless the motion is direct, gives its characters the fitted
/// key-motions: from `model_path` when that file records the same input hash, else fitted
/// now and written there (a write failure is reported in the outcome, not an error).
/// Errors: unreadable pictures, components that cannot be fitted, and a model file that
/// is corrupt or of another version (the message says to run `inbetween fit`).
pub fn prepare_fitted(
    scene: &Scene,
    settings: &PrepareSettings,
    options: &FitOptions,
    model_path: &Path,
    on_done: &(dyn Fn(usize, &str) + Sync),
) -> Result<(PreparedScene, ModelOutcome), InputError> {
    prepare_fitted_reusing(
        scene,
        settings,
        options,
        model_path,
        on_done,
        &mut Reuse::off(),
    )
}

/// [`prepare_fitted`], taking unchanged stages from `reuse`: the preparation's (see
/// [`PreparedScene::prepare_reusing`]) and, when the model file does not record these
/// inputs, each component's fit whose inputs (anchors, correspondences, pieces, bone,
/// index and settings) are those of an earlier fit, so only changed components are fitted.
pub fn prepare_fitted_reusing(
    scene: &Scene,
    settings: &PrepareSettings,
    options: &FitOptions,
    model_path: &Path,
    on_done: &(dyn Fn(usize, &str) + Sync),
    reuse: &mut Reuse,
) -> Result<(PreparedScene, ModelOutcome), InputError> {
    let mut prepared = PreparedScene::prepare_reusing(scene, settings, reuse)?;
    if options.motion == Motion::Direct || prepared.characters().next().is_none() {
        return Ok((prepared, ModelOutcome::NotNeeded));
    }
    let hash = scene_inputs_hash(scene, &prepared, settings, options)?;
    let previous = match model_path.exists() {
        true => Some(KeyMotionModel::load(model_path)?),
        false => None,
    };
    if let Some(model) = previous.as_ref().filter(|m| m.inputs_hash == hash) {
        // What the file records is what a fit of these inputs gives: keep it for the
        // next reload, whose scene text (and so the file's hash) may differ.
        let keys: Vec<Key> = fit_keys(&prepared, options).collect();
        prepared.attach_model(model, model_path)?;
        for (key, fitted) in keys.into_iter().zip(&model.components) {
            reuse.insert(key, fitted.clone());
        }
        return Ok((prepared, ModelOutcome::Loaded(model_path.to_path_buf())));
    }
    let (mut model, results) =
        fit_model_reusing(&prepared, hash, options, &scene.path, on_done, reuse)?;
    // Other stages' sections (the trajectory stage's named series) survive a refit.
    model.series = previous.map(|m| m.series).unwrap_or_default();
    prepared.attach_model(&model, model_path)?;
    let saved = model.save(model_path).map(|()| model_path.to_path_buf());
    Ok((
        prepared,
        ModelOutcome::Fitted {
            results,
            saved: Some(saved),
        },
    ))
}
