//! `inbetween render`: in-between frames of a scene or of two pictures, to PNG or GIF.

use std::path::{Path, PathBuf};

use anyhow::Context;
use inbetween::error::InputError;
use inbetween::prepare::{
    DEFAULT_COLOUR_TOLERANCE, FitOptions, ModelOutcome, Motion, PrepareSettings,
    default_model_path, fit_in_place, prepare_fitted,
};
use inbetween::raster::{Pixmap, load_picture};
use inbetween::render::{Blend, LayerPoses, Overlay, PreparedActor, PreparedScene, Renderer, View};
use inbetween::runtime::sink::PngDirSink;
use inbetween::scene;

/// Arguments of `render`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples (from the repository's root):\n  \
    inbetween render scenes/demo/scene.toml --phase 0.5 -o mid.png\n  \
    inbetween render scenes/demo/robot_walk0.png scenes/demo/robot_walk2.png --phase 0.5 -o mid.png\n  \
    inbetween render scenes/demo/robot_walk0.png scenes/demo/robot_walk2.png --frames 12 -o frames/\n  \
    inbetween render scenes/demo/scene.toml --frames 24 --gif walk.gif")]
pub struct Args {
    /// A scene file (.toml), or two pictures: pose A and pose B.
    #[arg(required = true, num_args = 1..=2, value_name = "SCENE | A.png B.png")]
    pub inputs: Vec<PathBuf>,
    /// Phase of the in-between: 0 is pose A, 1 is pose B (-1 to 2: beyond either pose the
    /// motion extrapolates, at most one pose-to-pose step). A character of more poses goes
    /// that share of the way through its cycle: 0.5 is half way from its first pose to its
    /// last (a loop: half way round).
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub phase: f64,
    /// Write N frames from pose A to pose B (phases 0, 1/(N-1), ..., 1) instead of one
    /// (through every pose of a longer sequence).
    #[arg(long, value_name = "N")]
    pub frames: Option<u32>,
    /// Output: a PNG file, or a folder (with --frames) that receives frame-00000000.png, ...
    /// (the names `play --sink png:DIR` writes)
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also (or instead) write the frames as an animated GIF (A -> B -> A, looping).
    #[arg(long, value_name = "FILE")]
    pub gif: Option<PathBuf>,
    /// Overlay contours, correspondences and the warped grid (every fifth line, translucent,
    /// so the character shows through); with several layers (label
    /// images or `--parts auto`) each layer's points in a colour of its own and a line from
    /// where the layer is in pose A to where it is in pose B (its match).
    #[arg(long)]
    pub debug: bool,
    /// How a character without label images is cut into moving parts.
    #[arg(long, value_enum, default_value_t = super::PartsArg::default())]
    pub parts: super::PartsArg,
    /// How the two warped poses make the in-between: morph (one shape between the two,
    /// never a double exposure), dissolve (a cross-dissolve of the two warps) or single
    /// (pose A warped alone).
    #[arg(long, default_value_t = Blend::default())]
    pub blend: Blend,
    /// With `--blend morph`: colours of the two warps closer than this (largest channel
    /// difference, 0-255) are mixed by the phase; farther apart the in-between shows one
    /// of them (pose A's up to phase 0.5, then pose B's), so no feature shows twice.
    #[arg(long, default_value_t = DEFAULT_COLOUR_TOLERANCE, value_name = "0-255")]
    pub colour_tolerance: f32,
    /// How contour points travel: direct (straight lines between corresponding anchors),
    /// linear or rigid (the regression's key-motions, fitted on demand).
    #[arg(long, default_value_t = Motion::default())]
    pub motion: Motion,
    /// The scene's model file (default: SCENE with extension .model); used while its input
    /// hash matches, refitted and rewritten otherwise. Two pictures are fitted in memory.
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    #[command(flatten)]
    pub memory: super::MemoryArgs,
}

/// The frame rate of `--gif`: 12 drawings a second, an animator's "on twos".
const GIF_FPS: u32 = 12;

/// Renders what was asked and writes it.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.output.is_none() && args.gif.is_none() {
        return Err(InputError::value(
            "-o/--output",
            "give an output file or folder (or --gif FILE)",
        )
        .into());
    }
    if !(0.0..=255.0).contains(&args.colour_tolerance) {
        return Err(InputError::value("--colour-tolerance", "must be between 0 and 255").into());
    }
    inbetween::input_range::PHASE
        .check(args.phase)
        .map_err(|what| InputError::value("--phase", what))?;
    if args.frames == Some(0) || args.frames == Some(1) {
        return Err(InputError::value("--frames", "needs at least 2 frames").into());
    }
    let settings = PrepareSettings {
        blend: args.blend,
        colour_tolerance: args.colour_tolerance,
        parts: args.parts.settings(),
        rig: args.parts.rig(),
        ..PrepareSettings::default()
    };
    let options = FitOptions {
        motion: args.motion,
        ..FitOptions::default()
    };
    let prepared = prepare(
        &args.inputs,
        &settings,
        &options,
        args.model.as_deref(),
        args.memory.max_memory,
    )?;
    let count = args.frames.map_or(1, |n| n as usize);
    let phase = |i: usize| match args.frames {
        Some(n) => i as f64 / (n - 1) as f64,
        None => args.phase,
    };
    // A -> B -> A for the GIF, so the loop has no jump: the frames forward, then back
    // without the two ends.
    let order: Vec<usize> = match &args.gif {
        Some(_) => (0..count)
            .chain((1..count.saturating_sub(1)).rev())
            .collect(),
        None => (0..count).collect(),
    };
    let view = View::identity(prepared.size);
    let mut renderer = Renderer::new();
    let overlay = Overlay {
        grid: args.debug,
        contours: args.debug,
    };
    if let (Some(out), Some(_)) = (&args.output, args.frames) {
        std::fs::create_dir_all(out)
            .map_err(|e| InputError::file(out, format!("cannot create folder: {e}")))?;
    }
    let mut gif = args
        .gif
        .as_deref()
        .map(|g| inbetween::raster::GifWriter::create(g, prepared.size.0, prepared.size.1, GIF_FPS))
        .transpose()?;
    // One frame at a time, written as soon as it is drawn: memory stays one frame (and
    // one GIF frame being encoded) whatever --frames asks for.
    let mut frame = Pixmap::new(prepared.size.0, prepared.size.1);
    let mut poses = vec![0.0; prepared.actors.len()];
    // Only a run of frames takes long enough to need a bar (one frame is a fraction of a
    // second); on a terminal only.
    let progress = match args.frames {
        Some(_) => super::progress::bar(
            order.len() as u64,
            "rendering [{bar:30}] {pos}/{len} frames ({elapsed}, {eta} left)",
        ),
        None => indicatif::ProgressBar::hidden(),
    };
    for (k, &i) in order.iter().enumerate() {
        let s = phase(i);
        for (pose, actor) in poses.iter_mut().zip(&prepared.actors) {
            *pose = match actor {
                PreparedActor::Character(c) => s * c.sequence.span(),
                PreparedActor::Prop(_) => 0.0,
            };
        }
        renderer.render(&prepared, &poses, &view, [0; 4], &mut frame);
        renderer.draw_overlay(
            &prepared,
            &poses,
            LayerPoses::default(),
            &view,
            overlay,
            &mut frame,
        );
        if let Some(out) = args.output.as_deref().filter(|_| k < count) {
            match args.frames {
                Some(_) => frame.save_png(&PngDirSink::frame_path(out, i as u64))?,
                None => {
                    let png = frame.encode_png(out)?;
                    inbetween::atomic_file::write_atomically(out, &png)
                        .map_err(|e| InputError::file(out, format!("cannot write: {e}")))?;
                }
            }
        }
        if let (Some(gif), Some(path)) = (&mut gif, &args.gif) {
            gif.add(&frame)
                .with_context(|| format!("writing {}", path.display()))?;
        }
        progress.inc(1);
    }
    progress.finish_and_clear();
    if let Some(out) = &args.output {
        match args.frames {
            Some(_) => eprintln!("wrote {count} frames to {}", out.display()),
            None => eprintln!("wrote {}", out.display()),
        }
    }
    if let (Some(gif), Some(path)) = (gif, &args.gif) {
        gif.finish()
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// A scene file (with its model, loaded or fitted), or two pictures as a one-character
/// scene (fitted in memory).
fn prepare(
    inputs: &[PathBuf],
    settings: &PrepareSettings,
    options: &FitOptions,
    model: Option<&Path>,
    max_memory: u64,
) -> anyhow::Result<PreparedScene> {
    match inputs {
        [scene_path] => {
            if is_picture(scene_path) {
                return Err(InputError::value(
                    "inputs",
                    "one picture is not enough: give a scene file or two pictures (A.png B.png)",
                )
                .into());
            }
            let scene = scene::load(scene_path)?;
            scene::check_memory(&scene, max_memory)?;
            let model = model.map_or_else(|| default_model_path(scene_path), Path::to_path_buf);
            let (prepared, outcome) =
                prepare_fitted(&scene, settings, options, &model, &|_, _| {})?;
            report(&outcome);
            Ok(prepared)
        }
        [a, b] => {
            scene::check_pair_memory(a, b, settings.parts.is_some(), max_memory)?;
            let pa = load_picture(a)?;
            let pb = load_picture(b)?;
            let mut prepared = PreparedScene::from_two_pictures((a, pa), (b, pb), settings)?;
            fit_in_place(&mut prepared, options, a, &|_, _| {})?;
            Ok(prepared)
        }
        _ => unreachable!("clap allows one or two inputs"),
    }
}

/// One line on stderr about the model file.
fn report(outcome: &ModelOutcome) {
    match outcome {
        ModelOutcome::NotNeeded => {}
        ModelOutcome::Loaded(path) => eprintln!("using the fitted model {}", path.display()),
        ModelOutcome::Fitted { results, saved } => {
            let seconds: f64 = results.iter().map(|r| r.elapsed.as_secs_f64()).sum();
            match saved {
                Some(Ok(path)) => eprintln!(
                    "fitted {} component(s) ({seconds:.2} s of chains), wrote {}",
                    results.len(),
                    path.display()
                ),
                Some(Err(e)) => eprintln!(
                    "fitted {} component(s) ({seconds:.2} s of chains); not saved: {e}",
                    results.len()
                ),
                None => {}
            }
        }
    }
}

fn is_picture(p: &Path) -> bool {
    matches!(
        p.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref(),
        Some("png" | "jpg" | "jpeg")
    )
}
