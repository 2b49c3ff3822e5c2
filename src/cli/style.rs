//! `inbetween style fit | eval | play`: learn a style space from a BVH file, measure it, and
//! steer the figure live with the mouse (or a scripted style curve when headless).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::Context as _;
use clap::{Args, Subcommand};

use inbetween::content::style_figure::{StyleContent, read_style_path};
use inbetween::content::style_window::StyleWindowSink;
use inbetween::error::InputError;
use inbetween::runtime::sink::{GifSink, PngDirSink, Y4mSink, screen_size};
use inbetween::runtime::{NullSink, Options, Runtime, SinkSpec, Stats, StopReason};
use inbetween::style::eval::{self, Row};
use inbetween::style::fit::{FitOptions, fit_frames};
use inbetween::style::holdout::{self, Holdout};
use inbetween::style::model::StyleModel;
use inbetween::style::pgmm::{CovarianceForm, FitKind, Synthesis};
use inbetween::style::prepared::Prepared;
use inbetween::style::select::{self, Progress, SelectionRow};
use inbetween::style::values::StyleKind;
use inbetween::style::{bvh, retarget};

/// Arguments of `inbetween style`.
#[derive(Args, Debug)]
pub struct StyleArgs {
    #[command(subcommand)]
    command: StyleCommand,
}

#[derive(Subcommand, Debug)]
enum StyleCommand {
    /// Fit a style model to a BVH file: features, PCA, PGMM by EM, with M = 1..max, the
    /// covariance floor (and with --covariance all the form) chosen by hv-block
    /// cross-validation; --holdout also measures the choice on blocks it never saw.
    Fit(FitArgs),
    /// Score a model on a BVH file with the model's joint tree (error, plausibility,
    /// smoothness; other bone lengths are played on the model's skeleton), or with
    /// --holdout run the held-out-blocks evaluation on one file.
    Eval(EvalArgs),
    /// Show the figure and a style pad; press and drag in the pad to steer the pose.
    Play(PlayArgs),
    /// Write one style value of a performance over time as a sway-angle CSV that a retarget
    /// file can name as its source (`source = "height.csv"`).
    Trajectory(TrajectoryArgs),
}

#[derive(Args, Debug)]
struct TrajectoryArgs {
    /// The BVH file.
    bvh: PathBuf,
    /// The style value: height, reach, stride or speed.
    #[arg(long, default_value = "height")]
    style: String,
    /// Output frames per second.
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// The normalised value 0..1 becomes -A..A degrees.
    #[arg(long, default_value_t = 10.0)]
    amplitude_deg: f64,
    /// Where to write the CSV (one angle per output frame, one forward-and-back period).
    #[arg(short, long)]
    output: PathBuf,
}

/// Settings shared by fitting and the holdout evaluation.
#[derive(Args, Debug)]
struct FitSettings {
    /// Style dimensions, comma-separated: height, reach, stride, speed.
    #[arg(long, default_value = "height,reach")]
    style: String,
    /// PCA dimensions (default: the smallest keeping 95% of the variance, at most 20).
    #[arg(long)]
    dims: Option<usize>,
    /// Largest number of mixture components model selection considers.
    #[arg(long, default_value_t = 8)]
    max_components: usize,
    /// Covariance forms model selection considers: full (floored full covariances), diagonal,
    /// tied, or all three.
    #[arg(long, default_value = "full")]
    covariance: String,
    /// Seed of the first EM restart.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads for the cross-validation fits (default: one per core); the model
    /// written is the same with any number.
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Args, Debug)]
struct FitArgs {
    /// The BVH file to learn from.
    bvh: PathBuf,
    #[command(flatten)]
    settings: FitSettings,
    /// `joint` also fits a Gaussian over style values per component (needed for gated
    /// synthesis); `conditional` is the paper's likelihood only.
    #[arg(long, default_value = "joint")]
    fit: String,
    /// Where to write the model (JSON).
    #[arg(short, long, default_value = "style-model.json")]
    output: PathBuf,
    /// Also hold out each hv-block test block in turn, fit on the rest (selection included)
    /// and print the chosen models' figures on the blocks against one Gaussian's.
    #[arg(long)]
    holdout: bool,
}

#[derive(Args, Debug)]
struct EvalArgs {
    /// A model file, then a BVH file to score it on; with --holdout, only the BVH file.
    #[arg(num_args = 1..=2, required = true)]
    files: Vec<PathBuf>,
    /// Hold out each hv-block test block of the BVH file in turn (a quarter of it, 1 s left
    /// out on each side), choose and fit the model on the rest (joint fit), and score the
    /// chosen models and M = 1 (full covariance, smallest floor) on the held-out blocks.
    #[arg(long)]
    holdout: bool,
    /// With --holdout: also fit and score every candidate of the selection tables.
    #[arg(long, requires = "holdout")]
    every_candidate: bool,
    #[command(flatten)]
    settings: FitSettings,
}

#[derive(Args, Debug)]
struct PlayArgs {
    /// The model file written by `style fit`.
    model: PathBuf,
    /// Play a scripted style curve instead of the mouse: a CSV file with one style value per
    /// row (columns in the model's style order; a header line is skipped).
    #[arg(long)]
    path: Option<PathBuf>,
    /// Where frames go: window, null, png:DIR, gif:FILE, y4m:- or y4m:FILE. Default: a
    /// window, or null when there is no display.
    #[arg(long)]
    sink: Option<String>,
    /// Synthesis: gated (smooth blend by p(l | theta)) or paper (heaviest component).
    #[arg(long, default_value = "gated")]
    mode: String,
    /// Window size WxH.
    #[arg(long, default_value = "960x640")]
    size: String,
    /// Stop after this many frames (default: once through --path; never for the mouse).
    #[arg(long)]
    frames: Option<u64>,
    /// Write the playback statistics as JSON here at exit.
    #[arg(long)]
    stats: Option<PathBuf>,
}

/// Runs `inbetween style`.
pub fn run(args: StyleArgs) -> anyhow::Result<()> {
    match args.command {
        StyleCommand::Fit(a) => fit(a),
        StyleCommand::Eval(a) => evaluate(a),
        StyleCommand::Play(a) => play(a),
        StyleCommand::Trajectory(a) => trajectory(a),
    }
}

fn parse_kinds(text: &str) -> Result<Vec<StyleKind>, InputError> {
    let kinds: Vec<StyleKind> = text
        .split(',')
        .map(|name| {
            StyleKind::parse(name).ok_or_else(|| {
                InputError::value(
                    "--style",
                    format!(
                        "`{}` is not a style; use height, reach, stride or speed",
                        name.trim()
                    ),
                )
            })
        })
        .collect::<Result<_, _>>()?;
    if kinds.is_empty() || (1..kinds.len()).any(|i| kinds[..i].contains(&kinds[i])) {
        return Err(InputError::value("--style", "list each style once"));
    }
    Ok(kinds)
}

fn fit_options(s: &FitSettings) -> Result<FitOptions, InputError> {
    if !(1..=inbetween::style::pgmm::MAX_COMPONENTS).contains(&s.max_components) {
        return Err(InputError::value("--max-components", "must be 1 to 64"));
    }
    if s.dims == Some(0) {
        return Err(InputError::value("--dims", "must be at least 1"));
    }
    let forms: &'static [CovarianceForm] = match s.covariance.trim() {
        "all" => &CovarianceForm::ALL,
        "full" => &[CovarianceForm::Full],
        "diagonal" => &[CovarianceForm::Diagonal],
        "tied" => &[CovarianceForm::Tied],
        other => {
            return Err(InputError::value(
                "--covariance",
                format!("`{other}` is not a choice; use full, diagonal, tied or all"),
            ));
        }
    };
    if s.threads == Some(0) {
        return Err(InputError::value("--threads", "must be at least 1"));
    }
    let mut o = FitOptions {
        dims: s.dims,
        max_components: s.max_components,
        forms,
        threads: s.threads,
        ..FitOptions::default()
    };
    o.em.seed = s.seed;
    Ok(o)
}

fn prepare(path: &Path, kinds: &[StyleKind]) -> anyhow::Result<Prepared> {
    let motion = bvh::load(path)?;
    Ok(Prepared::new(motion, kinds).map_err(|e| InputError::file(path, e))?)
}

/// Fits planned and finished, drawn as a bar on a terminal once a fit has run for
/// [`BAR_AFTER`] (a quick fit prints nothing but its result).
struct Bar {
    bar: indicatif::ProgressBar,
    started: std::time::Instant,
    shown: std::sync::atomic::AtomicBool,
}

/// How long a fit runs before its progress bar appears.
const BAR_AFTER: std::time::Duration = std::time::Duration::from_secs(2);

impl Bar {
    fn new(what: &str) -> Self {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(0),
            indicatif::ProgressDrawTarget::hidden(),
        );
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{msg} [{bar:30}] {pos}/{len} fits ({elapsed})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar.set_message(what.to_string());
        Bar {
            bar,
            started: std::time::Instant::now(),
            shown: std::sync::atomic::AtomicBool::new(false),
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Progress for Bar {
    fn planned(&self, fits: usize) {
        self.bar.inc_length(fits as u64);
    }

    fn finished(&self) {
        self.bar.inc(1);
        if self.started.elapsed() >= BAR_AFTER
            && !self.shown.swap(true, std::sync::atomic::Ordering::Relaxed)
        {
            // `stderr` draws only on a terminal.
            self.bar
                .set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
    }
}

fn print_selection(rows: &[SelectionRow], chosen: &SelectionRow) {
    println!(
        "{:<9} {:>6} {:>3} {:>7} {:>14} {:>10} {:>13} {:>9}",
        "cov", "floor", "M", "K", "held-out LL", "error", "plausibility", "jump/med"
    );
    let folds = rows.iter().map(|r| r.folds).max().unwrap_or(0);
    for r in rows {
        let mark = if (r.m, r.form, r.floor) == (chosen.m, chosen.form, chosen.floor) {
            "  <- chosen"
        } else if r.folds < folds {
            "  (screened out: 1 fold)"
        } else {
            ""
        };
        let poses = r.poses.map_or(String::new(), |p| {
            format!(
                " {:>10.3} {:>13.3} {:>9.2}",
                p.error, p.plausibility, p.jump_ratio
            )
        });
        println!(
            "{:<9} {:>6} {:>3} {:>7} {:>14.2}{poses}{mark}",
            r.form.name(),
            r.floor,
            r.m,
            r.parameters,
            r.heldout_log_likelihood
        );
    }
}

fn fit(a: FitArgs) -> anyhow::Result<()> {
    let kinds = parse_kinds(&a.settings.style)?;
    let options = fit_options(&a.settings)?;
    let kind = match a.fit.as_str() {
        "joint" => FitKind::Joint,
        "conditional" => FitKind::Conditional,
        other => {
            return Err(InputError::value(
                "--fit",
                format!("`{other}` is not a fit; use joint or conditional"),
            )
            .into());
        }
    };
    let prep = prepare(&a.bvh, &kinds)?;
    let frames: Vec<usize> = (0..prep.frames()).collect();
    let bar = Bar::new("EM");
    let started = std::time::Instant::now();
    let fitted = fit_frames(&prep, &frames, &options, kind, &bar);
    bar.finish();
    let fitted =
        fitted.map_err(|e| InputError::file(&a.bvh, format!("cannot fit a style model: {e}")))?;
    let elapsed = started.elapsed();
    let chosen = fitted.selection.best().clone();
    let (folds, stride) = (fitted.selection.folds, fitted.stride);
    let model = StyleModel::from_fit(&prep, &frames, fitted);
    let used = if stride > 1 {
        format!(
            " (fitted on every k-th frame, k = {stride}: at most {} frames are used)",
            inbetween::style::fit::MAX_FIT_FRAMES
        )
    } else {
        String::new()
    };
    println!(
        "{}: {} frames{used}, {} features -> PCA {} dims ({:.1}% variance); M = 1..{} x {} covariance forms \
         x {} floors, hv-block cross-validation: {folds} contiguous test blocks, {} s left out on each side, \
         PCA per fold, screened on 1 fold then every M = 1 and the best {} mixtures on all, in {:.2} s",
        a.bvh.display(),
        prep.frames(),
        prep.codec.dims(),
        model.pca.dims(),
        100.0 * model.pca.explained,
        options.max_components,
        options.forms.len(),
        options.floors.len(),
        select::GAP_SECONDS,
        select::SCREEN_KEEP,
        elapsed.as_secs_f64()
    );
    println!("mean held-out log P(x | style) per frame:");
    print_selection(&model.selection, &chosen);
    model.save(&a.output)?;
    println!("model written to {}", a.output.display());
    if a.holdout {
        let bar = Bar::new("EM (held-out blocks)");
        let h = holdout::holdout(&prep, &options, kind, false, &bar);
        bar.finish();
        let h = h.map_err(|e| InputError::file(&a.bvh, format!("cannot hold out blocks: {e}")))?;
        print_holdout(&a.bvh, &kinds, &h);
    }
    Ok(())
}

fn print_rows(rows: &[Row]) {
    println!(
        "{:<36} {:>10} {:>13} {:>10} {:>10} {:>12}",
        "method", "error", "plausibility", "max jump", "jump/med", "held-out LL"
    );
    for r in rows {
        let s = &r.scores;
        let ll = s
            .heldout_log_likelihood
            .map_or("-".to_string(), |v| format!("{v:.2}"));
        println!(
            "{:<36} {:>10.3} {:>13.3} {:>10.3} {:>10.2} {:>12}",
            r.method, s.error, s.plausibility, s.max_jump, s.jump_ratio, ll
        );
    }
}

fn evaluate(a: EvalArgs) -> anyhow::Result<()> {
    if a.holdout {
        let [bvh] = a.files.as_slice() else {
            return Err(InputError::value("--holdout", "give one BVH file, no model").into());
        };
        let kinds = parse_kinds(&a.settings.style)?;
        let options = fit_options(&a.settings)?;
        let prep = prepare(bvh, &kinds)?;
        let bar = Bar::new("EM (held-out blocks)");
        let h = holdout::holdout(&prep, &options, FitKind::Joint, a.every_candidate, &bar);
        bar.finish();
        let h = h.map_err(|e| InputError::file(bvh, format!("cannot hold out blocks: {e}")))?;
        print_holdout(bvh, &kinds, &h);
        return Ok(());
    }
    let [model_path, bvh] = a.files.as_slice() else {
        return Err(InputError::value("FILES", "give MODEL BVH, or --holdout BVH").into());
    };
    let model = StyleModel::load(model_path)?;
    let motion = retarget::onto_model(&bvh::load(bvh)?, &model.skeleton)
        .map_err(|e| InputError::file(bvh, e.to_string()))?;
    let prep = Prepared::new(motion, &model.kinds).map_err(|e| InputError::file(bvh, e))?;
    let frames: Vec<usize> = (0..prep.frames()).collect();
    let test = eval::test_set(&prep, &model, &frames);
    println!(
        "{} on {} ({} frames), style {}",
        model_path.display(),
        bvh.display(),
        frames.len(),
        model
            .kinds
            .iter()
            .map(|k| k.name())
            .collect::<Vec<_>>()
            .join(",")
    );
    print_rows(&eval::evaluate_model(&model, &test));
    Ok(())
}

fn print_holdout(bvh: &Path, kinds: &[StyleKind], h: &Holdout) {
    println!(
        "{}: style {}, held out: {} hv-block test blocks in turn, {} s left out on each side; \
         PCA, selection and EM on the rest:",
        bvh.display(),
        kinds.iter().map(|k| k.name()).collect::<Vec<_>>().join(","),
        h.blocks.len(),
        select::GAP_SECONDS
    );
    println!(
        "{:<11} {:>6} {:<22} {:>10} {:>10} {:>9} {:>9} {:>9} {:>9}",
        "test", "train", "chosen", "LL chosen", "LL M=1", "err ch", "err M=1", "pl ch", "pl M=1"
    );
    for b in &h.blocks {
        let (c, one) = (&b.rows[0].scores, &b.rows[1].scores);
        let ll = |s: &eval::Scores| s.heldout_log_likelihood.unwrap_or(f64::NAN);
        println!(
            "{:<11} {:>6} {:<22} {:>10.2} {:>10.2} {:>9.3} {:>9.3} {:>9.3} {:>9.3}",
            format!("{}-{}", b.test.0, b.test.1),
            b.train,
            format!(
                "M={} {} floor {}",
                b.chosen.m,
                b.chosen.form.name(),
                b.chosen.floor
            ),
            ll(c),
            ll(one),
            c.error,
            one.error,
            c.plausibility,
            one.plausibility
        );
    }
    for b in &h.blocks {
        println!(
            "test block {}-{}: chosen from (mean held-out log P(x | style) per frame on its own folds):",
            b.test.0, b.test.1
        );
        print_selection(&b.table, &b.chosen);
    }
    println!("pooled over the blocks:");
    print_rows(&h.rows);
    let (best, one) = (&h.chosen().scores, &h.reference().scores);
    let ll = |s: &eval::Scores| s.heldout_log_likelihood.unwrap_or(f64::NAN);
    println!(
        "chosen vs {} M=1: held-out LL {:+.2} per frame, error x{:.3}, plausibility distance {:.1}% lower, \
         largest jump {:.2} x the median",
        eval::mode_name(h.mode),
        ll(best) - ll(one),
        best.error / one.error,
        100.0 * (1.0 - best.plausibility / one.plausibility),
        best.jump_ratio
    );
}

fn play(a: PlayArgs) -> anyhow::Result<()> {
    let model = Arc::new(StyleModel::load(&a.model)?);
    let mode = match a.mode.as_str() {
        "gated" => Synthesis::Gated,
        "paper" => Synthesis::Paper,
        other => {
            return Err(InputError::value(
                "--mode",
                format!("`{other}` is not a mode; use gated or paper"),
            )
            .into());
        }
    };
    if !model.pgmm.supports(mode) {
        return Err(
            InputError::value("--mode", "gated needs a model fitted with --fit joint").into(),
        );
    }
    let size = super::flags::parse_size("--size", &a.size)?;
    let path = a
        .path
        .as_deref()
        .map(|p| read_style_path(p, model.style_dims()))
        .transpose()?;
    let frames = a.frames.or(path
        .as_ref()
        .map(|p| p.len() as u64 / model.style_dims() as u64));
    let content = Arc::new(StyleContent::new(model.clone(), mode, size, path));
    let options = Options {
        fps: 30,
        out_size: Some(size),
        frames,
        ..Options::default()
    };
    let spec = match a.sink.as_deref() {
        Some(s) => s.parse::<SinkSpec>()?,
        None if screen_size().is_some() => SinkSpec::Window,
        None => {
            tracing::warn!("no display found: playing headless with --sink null");
            SinkSpec::Null
        }
    };
    let (steer, pad) = (content.steer(), content.pad());
    let mut runtime = Runtime::new(content, options);
    runtime.set_stop_flag(super::signals::stop_flag()?);
    let metrics = runtime.metrics();
    let played: anyhow::Result<(StopReason, Stats)> = (|| match spec {
        SinkSpec::Window => {
            let mut sink = StyleWindowSink::open("inbetween style", size, steer, pad)?;
            runtime.run(&mut sink)
        }
        SinkSpec::Null => runtime.run(&mut NullSink),
        SinkSpec::PngDir(dir) => runtime.run(&mut PngDirSink::create(&dir)?),
        SinkSpec::Gif(file) => runtime.run(&mut GifSink::create(&file, size.0, size.1, 30)?),
        SinkSpec::Y4m(file) => {
            runtime.run(&mut Y4mSink::create(file.as_deref(), size.0, size.1, 30)?)
        }
    })();
    match played {
        Ok((_, stats)) => report(&stats, a.stats.as_deref()),
        Err(e) => {
            // A sink failing mid-run still leaves the stats of what played.
            if let Some(p) = a.stats.as_deref() {
                let _ = metrics.snapshot().write_json(p);
            }
            Err(e)
        }
    }
}

fn report(stats: &Stats, path: Option<&Path>) -> anyhow::Result<()> {
    eprintln!(
        "played {} frames: {} missed, p99 production {:.2} ms",
        stats.frames_presented, stats.misses, stats.production.p99_ms
    );
    if let Some(p) = path {
        stats.write_json(p)?;
    }
    Ok(())
}

fn trajectory(a: TrajectoryArgs) -> anyhow::Result<()> {
    use inbetween::motion::MotionSource as _;
    let [kind] = parse_kinds(&a.style)?[..] else {
        return Err(InputError::value("--style", "give exactly one style value").into());
    };
    if !(a.amplitude_deg.is_finite() && a.amplitude_deg > 0.0) {
        return Err(InputError::value("--amplitude-deg", "must be a positive number").into());
    }
    let motion = bvh::load(&a.bvh)?;
    let mut source = inbetween::style::source::StyleTrajectory::new(&motion, kind, a.fps)
        .map_err(|e| InputError::file(&a.bvh, e))?;
    let frames = source.period_frames();
    let mut csv = format!("{}_deg\n", kind.name());
    for n in 0..frames {
        csv.push_str(&format!(
            "{:.4}\n",
            a.amplitude_deg * (2.0 * source.sample(n) - 1.0)
        ));
    }
    inbetween::atomic_file::write_atomically(&a.output, csv.as_bytes())
        .with_context(|| format!("cannot write {}", a.output.display()))?;
    println!(
        "{}: {} of {} frames at {} fps -> {} ({frames} angles, +-{} degrees)",
        a.bvh.display(),
        kind.name(),
        motion.frame_count(),
        a.fps,
        a.output.display(),
        a.amplitude_deg
    );
    Ok(())
}
