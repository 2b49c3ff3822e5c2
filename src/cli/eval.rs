//! `inbetween eval DIR`: how good are the in-betweens of a real drawn sequence?

use std::path::PathBuf;

use inbetween::error::InputError;
use inbetween::eval::{self, FloatFrame, peer::FfmpegPeer};
use inbetween::prepare::{FitOptions, Motion, PrepareSettings, fit_in_place};
use inbetween::raster::Pixmap;
use inbetween::render::{Blend, PreparedScene, Renderer, View};
use inbetween::scene::Cycle;

/// Arguments of `eval`.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "For every triplet of frames (i, i+2) -> i+1 (sorted by name, no \
    wrap-around unless --cycle loop) the in-between at phase 0.5 of frames i and i+2 is compared with the real \
    frame i+1: silhouette IoU (alpha >= 128), symmetric Chamfer distance between silhouette \
    boundaries (px), and PSNR of RGB where both are opaque (99 dB when identical). The ghost \
    column is the share of a synthesised frame's silhouette that is half transparent \
    (count of 32 <= alpha <= 223 over count of alpha >= 32): double exposure; the last row \
    gives the same share for the real middle frames, which have it only on antialiased \
    edges. Two baselines are scored the same way: a cross-dissolve of i and i+2, and \
    copying frame i. --peer ffmpeg adds ffmpeg's motion-compensated interpolation (ffmpeg \
    must be on PATH): frames i and i+2 as a two-frame clip at 1 fps through \
    minterpolate=fps=2:mi_mode=mci (in yuv444p, so any frame size works), the output frame \
    at 0.5 s, rendered over black and over white to recover alpha. With --motion linear or \
    rigid every triplet's regression is fitted in memory (about 0.3 s each in a release \
    build); several motions are scored side by side.\n\n\
    Examples:\n  inbetween eval ../shared/data/registry/toon/robot --glob '*walk*'\n  \
    inbetween eval ../shared/data/public/alien --motion direct,linear,rigid\n  \
    inbetween eval ../shared/data/registry/toon/robot --glob '*walk*' --peer ffmpeg"
)]
pub struct Args {
    /// Folder holding the frames of one sequence.
    pub dir: PathBuf,
    /// Which files are frames (`*` and `?` wildcards), sorted by name.
    #[arg(long, default_value = "*.png")]
    pub glob: String,
    /// Also write every triplet's scores as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// How contour points travel (direct, linear, rigid); a comma-separated list scores
    /// each as its own method, `inbetween (MOTION)`.
    #[arg(long, value_delimiter = ',', default_values_t = [Motion::default()])]
    pub motion: Vec<Motion>,
    /// Also score a program a user could pick instead, as the method after the in-betweens.
    #[arg(long, value_enum)]
    pub peer: Option<Peer>,
    /// How the poses are cut into moving parts (see `render --parts`).
    #[arg(long, value_enum, default_value_t = super::PartsArg::default())]
    pub parts: super::PartsArg,
    /// How the two warped poses make the in-between (see `render --blend`).
    #[arg(long, default_value_t = Blend::default())]
    pub blend: Blend,
    /// `loop`: the frames are a cycle played round (a scene's `cycle = "loop"`, a walk), so
    /// the two triplets across its seam are scored too: (n-2, 0) -> n-1 and (n-1, 1) -> 0.
    /// Default `pingpong`: no wrap-around.
    #[arg(long, value_name = "loop|pingpong", default_value = "pingpong", value_parser = super::new::parse_cycle)]
    pub cycle: Cycle,
}

/// The peers `--peer` can run.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Peer {
    /// ffmpeg's motion-compensated interpolation (`minterpolate`, `mi_mode=mci`).
    Ffmpeg,
}

/// One way of making the in-between of two frames.
type InBetween<'a> = Box<dyn Fn(&Pixmap, &Pixmap) -> anyhow::Result<FloatFrame> + 'a>;

/// Runs the evaluation and prints the table of means.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut seq = eval::load_sequence(&args.dir, &args.glob)?;
    if args.cycle == Cycle::Loop {
        // Round the seam: the first two frames again after the last.
        let seam = seq.frames[..2].to_vec();
        seq.frames.extend(seam);
    }
    let peer = match args.peer {
        Some(Peer::Ffmpeg) => Some(FfmpegPeer::find()?),
        None => None,
    };
    let settings = PrepareSettings {
        parts: args.parts.settings(),
        rig: args.parts.rig(),
        blend: args.blend,
        ..PrepareSettings::default()
    };
    let inbetween = |a: &Pixmap, b: &Pixmap, motion: Motion| -> anyhow::Result<FloatFrame> {
        let mut scene = PreparedScene::from_two_pictures(
            (&args.dir, a.clone()),
            (&args.dir, b.clone()),
            &settings,
        )?;
        let options = FitOptions {
            motion,
            threads: 1,
            ..FitOptions::default()
        };
        fit_in_place(&mut scene, &options, &args.dir, &|_, _| {})?;
        let mut out = Pixmap::new(scene.size.0, scene.size.1);
        Renderer::new().render(
            &scene,
            &[0.5],
            &View::identity(scene.size),
            [0; 4],
            &mut out,
        );
        Ok(FloatFrame::from_pixmap(&out))
    };
    let mut closures: Vec<(String, InBetween<'_>)> = args
        .motion
        .iter()
        .map(|&m| {
            let name = if args.motion.len() == 1 {
                "inbetween".to_string()
            } else {
                format!("inbetween ({m})")
            };
            let f: InBetween<'_> = Box::new(move |a, b| inbetween(a, b, m));
            (name, f)
        })
        .collect();
    if let Some(peer) = &peer {
        closures.push((
            "ffmpeg mci".into(),
            Box::new(|a, b| peer.middle_frame(a, b)),
        ));
    }
    let methods: Vec<eval::Method<'_>> = closures
        .iter()
        .map(|(name, f)| (name.as_str(), f.as_ref()))
        .collect();
    let bar = super::progress::bar(
        seq.frames.len().saturating_sub(2) as u64,
        "evaluating [{bar:30}] {pos}/{len} triplets ({elapsed})",
    );
    let report = eval::evaluate(&seq, &methods, |i, _| bar.set_position(i as u64));
    bar.finish_and_clear();
    let report = report?;
    println!(
        "{} ({} frames matching `{}`, {} triplets)",
        args.dir.display(),
        seq.frames.len() - if args.cycle == Cycle::Loop { 2 } else { 0 },
        args.glob,
        report.triplets.len()
    );
    print!("{}", report.table());
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&report)?;
        inbetween::atomic_file::write_atomically(path, text.as_bytes())
            .map_err(|e| InputError::file(path, format!("cannot write: {e}")))?;
    }
    Ok(())
}
