//! `inbetween check SCENE`: validate a scene file and its pictures, print a summary.

use std::path::{Path, PathBuf};

use inbetween::content::scene::motion::{retargeted, scene_motions};
use inbetween::content::scene::{phase_models, retarget_beside};
use inbetween::prepare::default_model_path;
use inbetween::render::PreparedScene;
use inbetween::scene::retarget_file::load_retargets;
use inbetween::scene::{self, ActorKind, Scene};

/// Arguments of `check`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file (TOML) to validate.
    pub scene: PathBuf,
    #[command(flatten)]
    pub memory: super::MemoryArgs,
}

/// Loads and prepares the scene (every picture is read, traced and corresponded), checks
/// its motions and the `retarget.toml` beside it exactly as `play` does, then prints what
/// it holds. Any problem is an error naming the file and key.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (scene, prepared) = validate(&args.scene, args.memory.max_memory)?;
    println!(
        "{}: canvas {} x {} at {} fps, seed {}, {} actor(s){}",
        args.scene.display(),
        scene.size[0],
        scene.size[1],
        scene.fps,
        scene.seed,
        scene.actors.len(),
        if scene.background.is_some() {
            ", background picture"
        } else {
            ""
        }
    );
    for (actor, summary) in scene.actors.iter().zip(prepared.actor_summaries()) {
        let kind = match &actor.kind {
            ActorKind::Character(c) => format!(
                "character, {} component(s) in {} layer(s), {:?} correspondences, period {} s",
                c.components.len().max(1),
                c.layers.len(),
                c.correspondence,
                c.period
            ),
            ActorKind::Prop(p) => match &p.sway {
                Some(s) => format!("prop, sways {} deg about {}", s.amplitude_deg, s.pivot),
                None => "prop".to_string(),
            },
        };
        println!("  {}: {kind}; {summary}", actor.name);
    }
    for warning in scene::off_canvas_warnings(&scene)? {
        println!("warning: {warning}");
    }
    println!("ok");
    Ok(())
}

/// What `check` validates, for every command that must leave a scene `play` accepts
/// (`new`): loads and prepares the scene at `path` and checks its motions and the
/// `retarget.toml` beside it. Returns the scene and its preparation.
pub fn validate(path: &Path, max_memory: u64) -> anyhow::Result<(Scene, PreparedScene)> {
    let scene = scene::load(path)?;
    scene::check_memory(&scene, max_memory)?;
    // Tracing, matching and matting the pictures takes seconds on a big or matted scene.
    let spinner = super::progress::spinner("preparing the scene's pictures");
    let prepared = PreparedScene::prepare(&scene, &Default::default());
    spinner.finish_and_clear();
    let prepared = prepared?;
    // The layers' phase model as `play` prepares it (read from the model file, or fitted
    // in memory: `check` writes no file), so the motions checked are the ones played.
    let phase_models = phase_models(&scene, &prepared, &default_model_path(path), false);
    let motions = scene_motions(&scene, &prepared, &phase_models)?;
    let retarget = retarget_beside(path);
    if retarget.exists() {
        let names: Vec<String> = scene.actors.iter().map(|a| a.name.clone()).collect();
        retargeted(
            &retarget,
            &default_model_path(path),
            &load_retargets(&retarget)?,
            &prepared,
            &names,
            &motions,
        )?;
    }
    Ok((scene, prepared))
}
