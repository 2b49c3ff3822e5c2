//! `inbetween fit SCENE`: regression and key-motions for every character component, written
//! to the model file that `render`, `eval` and `play` load.

use std::path::PathBuf;
use std::time::Instant;

use inbetween::error::InputError;
use inbetween::keymotion::file::KeyMotionModel;
use inbetween::keymotion::fit::ComponentResult;
use inbetween::prepare::{
    FitOptions, Motion, PrepareSettings, default_model_path, fit_model, scene_inputs_hash,
};
use inbetween::render::{PreparedActor, PreparedScene};
use inbetween::scene::{self, ActorKind};
use inbetween::thread_cpu;
use inbetween::trajectory::{PhaseSettings, fit_phase};

/// Arguments of `fit`.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "The model file (default: beside the scene, same name, extension \
    .model, e.g. scenes/demo/scene.model) records a hash of the scene text, every \
    character's pose and label pictures and the settings. `render`, `eval` and `play` use \
    it while the hash matches and fit on demand otherwise, so running `fit` first only \
    saves time; run it again to rebuild a model file that is corrupt or of another \
    version. When a character plays with `variation` above 0 it also fits the BARMA model \
    of the layers' phase (one for every layer and period, in cycle time), stored under a \
    hash of its settings.\
    \n\nExamples:\n  inbetween fit scenes/demo/scene.toml\n  \
    inbetween fit scenes/demo/scene.toml -o other.model --mode rigid --seed 7"
)]
pub struct Args {
    /// The scene file (.toml).
    pub scene: PathBuf,
    /// Where to write the model (default: SCENE with extension .model).
    #[arg(short, long, value_name = "MODEL")]
    pub output: Option<PathBuf>,
    /// Key-motion mode: linear (u + s f(u)) or rigid (bone or global rotation plus s times
    /// the residual).
    #[arg(long, default_value_t = Motion::default())]
    pub mode: Motion,
    /// Seed of the chains (component i uses seed + i).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Components fitted at once (default: the number of cores).
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub memory: super::MemoryArgs,
}

/// Fits, prints the per-component summary and writes the model.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.mode == Motion::Direct {
        return Err(
            InputError::value("--mode", "`direct` fits nothing; use linear or rigid").into(),
        );
    }
    if args.threads == Some(0) {
        return Err(InputError::value("--threads", "needs at least 1").into());
    }
    let scene = scene::load(&args.scene)?;
    scene::check_memory(&scene, args.memory.max_memory)?;
    let settings = PrepareSettings::default();
    let mut options = FitOptions {
        motion: args.mode,
        ..FitOptions::default()
    };
    options.field.sampler.seed = args.seed;
    if let Some(t) = args.threads {
        options.threads = t;
    }
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| default_model_path(&args.scene));
    let started = Instant::now();
    let prepared = PreparedScene::prepare(&scene, &settings)?;
    let inputs = prepared.fit_inputs();
    if inputs.is_empty() {
        return Err(InputError::file(&args.scene, "the scene has no character to fit").into());
    }
    let hash = scene_inputs_hash(&scene, &prepared, &settings, &options)?;
    let bar = indicatif::ProgressBar::new(inputs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "fitting [{bar:30}] {pos}/{len} components ({elapsed}) {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.tick();
    let on_done = |done: usize, name: &str| {
        bar.set_position(done as u64);
        bar.set_message(name.to_string());
    };
    let fitted = fit_model(&prepared, hash, &options, &args.scene, &on_done);
    bar.finish_and_clear();
    let (mut model, results) = fitted?;
    // Other stages' sections (the trajectory stage's named series) survive a refit; a
    // corrupt old file is simply replaced. Layer phase models are refitted below, so an
    // old one (of another period or program) does not linger.
    if let Ok(old) = KeyMotionModel::load(&output) {
        model.series = old.series;
        model
            .series
            .retain(|name, _| !name.starts_with(PHASE_PREFIX));
    }
    print!("{}", summary_table(&results));
    for line in fit_layer_phases(&scene, &prepared, &mut model)? {
        println!("{line}");
    }
    model.save(&output)?;
    println!(
        "{} component(s), {} mode, {} thread(s): wall time {:.2} s (preparation included); wrote {}",
        results.len(),
        args.mode,
        options.threads.min(results.len()),
        started.elapsed().as_secs_f64(),
        output.display()
    );
    Ok(())
}

/// The name prefix of every layer phase model in the model file.
const PHASE_PREFIX: &str = "phase:";

/// Fits the phase model every layer of every character that plays with variation shares
/// (one per scene: it lives in cycle time, whatever the periods) into `model`'s series; one
/// line saying what was fitted, for which actors, and in how much CPU time.
fn fit_layer_phases(
    scene: &scene::Scene,
    prepared: &PreparedScene,
    model: &mut KeyMotionModel,
) -> anyhow::Result<Vec<String>> {
    let actors: Vec<&str> = scene
        .actors
        .iter()
        .zip(&prepared.actors)
        .filter(|(actor, ready)| {
            matches!(
                (&actor.kind, ready),
                (ActorKind::Character(spec), PreparedActor::Character(_)) if spec.variation > 0.0
            )
        })
        .map(|(actor, _)| actor.name.as_str())
        .collect();
    if actors.is_empty() {
        return Ok(Vec::new());
    }
    let settings = PhaseSettings::default();
    let cpu = thread_cpu::thread_cpu_ns();
    let fitted = fit_phase(&settings);
    let cpu = cpu
        .zip(thread_cpu::thread_cpu_ns())
        .map(|(a, b)| b.saturating_sub(a));
    let seconds = cpu.map_or(f64::NAN, |ns| ns as f64 * 1e-9);
    let m = &fitted.stored.model;
    let kind = match &fitted.fallback {
        None => format!(
            "BARMA ARMA({}, {}) with {} kernels",
            m.p(),
            m.q(),
            m.kernels.len()
        ),
        Some(why) => format!("the base cycle with its fitted innovations ({why})"),
    };
    let line = format!(
        "{}: layer phases by {kind}, innovation scale {:.2e}, {seconds:.2} s CPU",
        actors.join(", "),
        m.innovation_scale
    );
    let key = settings.key();
    debug_assert!(key.starts_with(PHASE_PREFIX));
    model
        .series
        .insert(key, serde_json::to_value(&fitted.stored)?);
    Ok(vec![line])
}

/// One row per component: what the chain did and how long it took.
fn summary_table(results: &[ComponentResult]) -> String {
    let width = results
        .iter()
        .map(|r| r.fitted.name.len())
        .max()
        .unwrap_or(9)
        .max(9);
    let mut out = format!(
        "{:<width$}  {:>7}  {:>6}  {:>6}  {:>6}  {:>6}  {:>8}  {:>7}  {:>6}\n",
        "component", "anchors", "mean k", "birth", "death", "move", "resid px", "sigma", "time s"
    );
    for r in results {
        let s = &r.fitted.summary;
        out += &format!(
            "{:<width$}  {:>7}  {:>6.2}  {:>6.3}  {:>6.3}  {:>6.3}  {:>8.3}  {:>7.3}  {:>6.2}\n",
            r.fitted.name,
            s.anchors,
            s.mean_k,
            s.birth_rate,
            s.death_rate,
            s.move_rate,
            s.residual_rms,
            s.noise_sigma,
            r.elapsed.as_secs_f64()
        );
    }
    out
}
