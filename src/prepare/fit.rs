//! The regression in preparation: which inputs a prepared scene hands to the fit,
//! the hash of everything the fit reads, the model file beside the scene, and attaching a
//! fitted model's key-motions to the layers so the renderer draws the regression's
//! in-between contours instead of straight-line anchor paths.
//!
//! [`prepare_fitted`] is what `render`, `eval` and `play` call: it prepares the scene, then
//! loads the model file when its recorded input hash matches (file times are not trusted: a
//! fresh clone resets them) and fits on demand otherwise, saving the result for next time.
//! A model file of another version or a corrupt one is an error that says to run
//! `inbetween fit`, which overwrites it.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use glam::Vec2;
use nalgebra::Point2;

use crate::error::InputError;
use crate::keymotion::file::{FittedComponent, InputHasher, KeyMotionModel, VERSION};
use crate::keymotion::fit::{ComponentInput, ComponentResult, fit_components, fit_selected};
use crate::keymotion::{ClosedSpline, Interpolation, KEY_MOTIONS, key_phase};
use crate::regress::FieldSettings;
use crate::reuse::{Key, Reuse};
use crate::scene::{ActorKind, Scene};

use crate::render::{ComponentPairs, PointPaths, PreparedActor, PreparedCharacter, PreparedScene};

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

impl PreparedScene {
    /// The regression inputs of every character's components, in scene order; a
    /// component's name is `actor/component`.
    pub fn fit_inputs(&self) -> Vec<ComponentInput> {
        self.characters()
            .flat_map(|c| {
                (0..c.sequence.steps()).flat_map(move |k| {
                    step_components(c, k).iter().map(move |comp| {
                        let point = |v: &Vec2| Point2::new(v.x as f64, v.y as f64);
                        let mut pieces: Vec<Vec<Vec2>> = Vec::new();
                        for (i, p) in comp.a.iter().enumerate() {
                            if i == 0 || comp.pieces[i] != comp.pieces[i - 1] {
                                pieces.push(Vec::new());
                            }
                            if let Some(piece) = pieces.last_mut() {
                                piece.push(*p);
                            }
                        }
                        ComponentInput {
                            name: fitted_name(c, k, &comp.name),
                            anchors: comp.a.iter().map(point).collect(),
                            targets: comp.b.iter().map(point).collect(),
                            pieces,
                            bone: comp.bone.clone(),
                        }
                    })
                })
            })
            .collect()
    }

    /// Makes every layer follow the fitted key-motions of `model` (fitted from this scene's
    /// [`fit_inputs`](Self::fit_inputs)); `path` names the model in errors.
    ///
    /// Pose B's side is re-anchored on the regression's end contour: its texture is sampled
    /// where the smooth field says each anchor of A went (`a + f(a)`), not at the raw
    /// correspondence, so both warps follow one smooth correspondence (this is what lifts
    /// PSNR against real in-between frames), and at `s = 1` pose B is drawn unwarped.
    pub fn attach_model(&mut self, model: &KeyMotionModel, path: &Path) -> Result<(), InputError> {
        let mismatch = |what: String| {
            InputError::file(
                path,
                format!("does not fit this scene ({what}); run `inbetween fit` to rebuild it"),
            )
        };
        let expected: usize = self
            .characters()
            .flat_map(|c| (0..c.sequence.steps()).map(|k| step_components(c, k).len()))
            .sum();
        if model.components.len() != expected {
            return Err(mismatch(format!(
                "{} components, the scene has {expected}",
                model.components.len()
            )));
        }
        let phases: Vec<f32> = std::iter::once(0.0)
            .chain((1..=KEY_MOTIONS).map(|i| key_phase(i) as f32))
            .chain(std::iter::once(1.0))
            .collect();
        let mut fitted = model.components.iter();
        for actor in &mut self.actors {
            let PreparedActor::Character(c) = actor else {
                continue;
            };
            for k in 0..c.sequence.steps() {
                let mut knots_per_component = Vec::new();
                for comp in step_components(c, k) {
                    let Some(f) = fitted.next() else {
                        return Err(mismatch("too few components".into()));
                    };
                    let name = fitted_name(c, k, &comp.name);
                    if f.name != name {
                        return Err(mismatch(format!(
                            "`{}` where `{name}` was expected",
                            f.name
                        )));
                    }
                    let km = &f.key_motions;
                    if km.phases.len() != KEY_MOTIONS
                        || km.phases.len() != km.contours.len()
                        || km
                            .phases
                            .iter()
                            .enumerate()
                            .any(|(i, &p)| (p - key_phase(i + 1)).abs() > 1e-9)
                    {
                        return Err(mismatch(format!("`{name}` has other key-motion phases")));
                    }
                    let mut knots = vec![comp.a.clone()];
                    knots.extend(km.contours.iter().map(|pieces| flatten(pieces)));
                    knots.push(flatten(&km.end));
                    if knots.iter().any(|k| k.len() != comp.a.len()) {
                        return Err(mismatch(format!("`{name}` has another number of anchors")));
                    }
                    knots_per_component.push(knots);
                }
                let bloess = c.bloess;
                let layers = match k {
                    0 => &mut c.layers,
                    _ => &mut c.later_steps[k - 1].layers,
                };
                for layer in layers {
                    let b_smooth: Vec<Vec2> = layer
                        .members
                        .iter()
                        .flat_map(|&ci| knots_per_component[ci][KEY_MOTIONS + 1].iter().copied())
                        .collect();
                    let knots: Vec<Vec<Vec2>> = (0..phases.len())
                        .map(|k| {
                            layer
                                .members
                                .iter()
                                .flat_map(|&ci| knots_per_component[ci][k].iter().copied())
                                .collect()
                        })
                        .collect();
                    let paths = PointPaths::through(&phases, &knots)
                        .ok_or_else(|| mismatch("its key-motions differ in shape".into()))?;
                    layer.follow(paths, &b_smooth, &bloess);
                }
            }
        }
        Ok(())
    }

    fn characters(&self) -> impl Iterator<Item = &PreparedCharacter> {
        self.actors.iter().filter_map(|a| match a {
            PreparedActor::Character(c) => Some(c),
            PreparedActor::Prop(_) => None,
        })
    }
}

/// Step `k`'s components of `c` (0: the first step's, [`PreparedCharacter::components`]).
fn step_components(c: &PreparedCharacter, k: usize) -> &[ComponentPairs] {
    match k {
        0 => &c.components,
        _ => &c.later_steps[k - 1].components,
    }
}

/// The name a component of step `k` of `c` is fitted and stored under: `actor/component`
/// for the first step (as for every two-pose character), `actor/step K/component` after.
fn fitted_name(c: &PreparedCharacter, k: usize, component: &str) -> String {
    match k {
        0 => format!("{}/{component}", c.name),
        _ => format!("{}/step {k}/{component}", c.name),
    }
}

fn flatten(pieces: &[ClosedSpline]) -> Vec<Vec2> {
    pieces
        .iter()
        .flat_map(|s| (0..s.len()).map(move |i| s.control(i)))
        .collect()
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
