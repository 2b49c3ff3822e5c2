//! `inbetween play [FILE]`: plays a scene, a show or a test pattern in real time, in a window
//! or to a headless sink, hot-reloading the file as it changes.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

use anyhow::Context as _;
use clap::Args;

use super::content_file::{ContentArgs, DEFAULT_FPS, WithLoader, check_fps, with_loader};
use super::flags::check_writable_file;

use inbetween::error::InputError;
use inbetween::runtime::sink::{
    DISPLAY_LOST_HOOK, GifSink, PngDirSink, WindowOptions, WindowSink, Y4mSink,
    default_window_size, screen_size,
};
use inbetween::runtime::{
    Content, Loader, Metrics, NullSink, Options, Rotation, Runtime, SinkSpec, Stats, http, watcher,
};

/// Arguments of `inbetween play`.
#[derive(Args, Debug)]
pub struct PlayArgs {
    /// Where frames go: window, null, png:DIR, gif:FILE, y4m:- (stdout) or y4m:FILE.
    /// Default: a window, or null (with a notice) when there is no display.
    #[arg(long)]
    pub sink: Option<String>,
    /// A borderless window the size of the screen with the cursor hidden.
    #[arg(long)]
    pub kiosk: bool,
    /// Stop after this many seconds of deadlines.
    #[arg(long, conflicts_with = "frames", allow_negative_numbers = true)]
    pub seconds: Option<f64>,
    /// Stop after this many deadlines.
    #[arg(long)]
    pub frames: Option<u64>,
    /// Cross-fade over this many frames when a reload swaps content in (0: cut).
    #[arg(long, default_value_t = 0)]
    pub crossfade_frames: u64,
    /// Pin frame 0 to this Unix time so synchronised screens show the same frame together;
    /// reloads then take effect at the next whole second. At most a day ahead.
    #[arg(long)]
    pub epoch: Option<u64>,
    /// Write the playback statistics as JSON here at exit.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// Serve /metrics (Prometheus) and /health (JSON) on this loopback address:port.
    #[arg(long)]
    pub metrics: Option<String>,
    /// Allow --metrics on a non-loopback address (the endpoint has no authentication).
    #[arg(long)]
    pub metrics_allow_remote: bool,
    /// Do not watch the file for changes.
    #[arg(long)]
    pub no_watch: bool,
    /// Where the S key saves screenshots.
    #[arg(long, default_value = ".")]
    pub screenshot_dir: PathBuf,
    #[command(flatten)]
    pub content: ContentArgs,
}

impl PlayArgs {
    /// The arguments of a bare `inbetween play`: the embedded demo with every default.
    pub fn defaults() -> Self {
        use clap::{Args as _, FromArgMatches};
        let cmd = PlayArgs::augment_args(clap::Command::new("play"));
        PlayArgs::from_arg_matches(&cmd.get_matches_from(["play"]))
            .expect("the defaults of `play` parse")
    }
}

/// The longest cross-fade a reload may take (two minutes at 30 fps).
const MAX_CROSSFADE_FRAMES: u64 = 3600;

/// How far ahead `--epoch` may start the clock: a day (a later start is a typo, and the
/// daemon would sit silent until then).
const MAX_EPOCH_AHEAD_S: u64 = 86_400;

fn check_epoch(epoch: u64) -> Result<(), InputError> {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    if epoch > now + MAX_EPOCH_AHEAD_S {
        return Err(InputError::value(
            "--epoch",
            format!(
                "{epoch} is {} s from now; frame 0 may be at most {MAX_EPOCH_AHEAD_S} s (a day) ahead",
                epoch - now
            ),
        ));
    }
    Ok(())
}

/// How long playback lasts, from `--seconds` or `--frames`.
#[derive(Clone, Copy)]
enum Length {
    Endless,
    Seconds(f64),
    Frames(u64),
}

impl Length {
    /// The number of deadlines at `fps`, if the run is bounded.
    fn frames(self, fps: u32) -> Option<u64> {
        match self {
            Length::Endless => None,
            Length::Seconds(s) => Some((s * fps as f64).round().max(1.0) as u64),
            Length::Frames(n) => Some(n),
        }
    }
}

/// Every command-line value checked before anything starts.
struct Settings {
    sink: Option<SinkSpec>,
    size: Option<(u32, u32)>,
    rotation: Rotation,
    length: Length,
    metrics: Option<std::net::TcpListener>,
}

impl Settings {
    fn from_args(a: &PlayArgs) -> Result<Self, InputError> {
        check_fps(a.content.fps)?;
        let length = match (a.seconds, a.frames) {
            (Some(s), _) if !(s.is_finite() && s > 0.0) => {
                return Err(InputError::value(
                    "--seconds",
                    format!("{s} is not a positive duration"),
                ));
            }
            (Some(s), _) => Length::Seconds(s),
            (None, Some(n)) => Length::Frames(n),
            (None, None) => Length::Endless,
        };
        if a.frames == Some(0) {
            return Err(InputError::value("--frames", "must be at least 1"));
        }
        if a.crossfade_frames > MAX_CROSSFADE_FRAMES {
            return Err(InputError::value(
                "--crossfade-frames",
                format!(
                    "{} is too long; at most {MAX_CROSSFADE_FRAMES} frames",
                    a.crossfade_frames
                ),
            ));
        }
        if let Some(epoch) = a.epoch {
            check_epoch(epoch)?;
        }
        for f in a.content.file.iter().chain(&a.content.retarget) {
            inbetween::input_file::open_regular(f)?;
        }
        if !a.screenshot_dir.is_dir() {
            return Err(InputError::value(
                "--screenshot-dir",
                format!("{} is not a folder", a.screenshot_dir.display()),
            ));
        }
        if let Some(stats) = &a.stats {
            check_writable_file("--stats", stats)?;
        }
        let sink: Option<SinkSpec> = a.sink.as_deref().map(str::parse).transpose()?;
        if sink == Some(SinkSpec::Window) && screen_size().is_none() {
            return Err(InputError::value(
                "--sink",
                "window: no display (DISPLAY unset or the X server unreachable); use a headless sink such as null or png:DIR",
            ));
        }
        let (size, rotation) = a.content.size_and_rotation()?;
        Ok(Settings {
            sink,
            size,
            rotation,
            length,
            metrics: a
                .metrics
                .as_deref()
                .map(|m| http::bind(m, a.metrics_allow_remote))
                .transpose()?,
        })
    }
}

/// Runs `inbetween play`.
pub fn run(args: PlayArgs) -> anyhow::Result<()> {
    let settings = Settings::from_args(&args)?;
    // Signals are caught from now on: one during preparation (which can take minutes when
    // a model is fitted) still writes the stats and exits 0.
    let early = EarlyStop::install(&args)?;
    let fps = args.content.fps.unwrap_or(DEFAULT_FPS);
    let max_memory = args.content.memory.max_memory;
    let work = PlayWork {
        args: &args,
        settings,
        early,
    };
    with_loader(args.content.file.as_deref(), max_memory, fps, work)
}

/// `play`'s work on a file of any kind.
struct PlayWork<'a> {
    args: &'a PlayArgs,
    settings: Settings,
    early: EarlyStop,
}

impl WithLoader for PlayWork<'_> {
    type Output = ();

    fn with<L: Loader>(
        self,
        loader: L,
        file: &Path,
        default_side: Option<PathBuf>,
    ) -> anyhow::Result<()> {
        play_file(
            loader,
            file,
            default_side,
            self.args,
            self.settings,
            self.early,
        )
    }
}

/// Plays `file`, watching it and its side file: `--retarget`, else `default_side`.
fn play_file<L: Loader>(
    mut loader: L,
    file: &Path,
    default_side: Option<PathBuf>,
    args: &PlayArgs,
    settings: Settings,
    early: EarlyStop,
) -> anyhow::Result<()> {
    let mut content = loader.load(file)?;
    if let Some(side) = &args.content.retarget {
        content = loader.apply_side_file(&content, side)?;
    }
    let side = args.content.retarget.clone().or(default_side);
    play(content, Some((loader, file, side)), args, settings, early)
}

/// Catches SIGINT and SIGTERM from the start of `play`. Until the runtime takes the flag
/// over ([`EarlyStop::hand_over`]), a guard thread answers a signal by writing the (empty)
/// stats and exiting 0 at once, so a daemon stopped while it prepares neither dies by the
/// signal (exit 143, no stats) nor makes its supervisor wait for a fit to finish.
struct EarlyStop {
    flag: Arc<AtomicBool>,
    phase: Arc<AtomicU8>,
}

const PREPARING: u8 = 0;
const PLAYING: u8 = 1;
const EXITING: u8 = 2;

impl EarlyStop {
    fn install(args: &PlayArgs) -> anyhow::Result<Self> {
        let flag = super::signals::stop_flag()?;
        let phase = Arc::new(AtomicU8::new(PREPARING));
        let (guard_flag, guard_phase) = (flag.clone(), phase.clone());
        let stats = args.stats.clone();
        let fps = args.content.fps.unwrap_or(DEFAULT_FPS);
        std::thread::Builder::new()
            .name("early-stop".into())
            .spawn(move || {
                while guard_phase.load(Ordering::Acquire) == PREPARING {
                    if guard_flag.load(Ordering::Relaxed)
                        && guard_phase
                            .compare_exchange(
                                PREPARING,
                                EXITING,
                                Ordering::AcqRel,
                                Ordering::Acquire,
                            )
                            .is_ok()
                    {
                        tracing::info!("stopped by a signal before the first frame");
                        if let Some(path) = &stats {
                            write_stats(&Metrics::new(fps).snapshot(), path);
                        }
                        super::demo::remove_current();
                        std::process::exit(0);
                    }
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
            })
            .context("cannot start the signal guard")?;
        Ok(EarlyStop { flag, phase })
    }

    /// Ends the guard and returns the flag for the runtime to stop on. Never returns if the
    /// guard is already exiting the process.
    fn hand_over(self) -> Arc<AtomicBool> {
        if self
            .phase
            .compare_exchange(PREPARING, PLAYING, Ordering::AcqRel, Ordering::Acquire)
            .is_err()
        {
            loop {
                std::thread::park();
            }
        }
        self.flag
    }
}

fn play<C: Content, L: Loader<Content = C>>(
    content: Arc<C>,
    watch: Option<(L, &Path, Option<PathBuf>)>,
    args: &PlayArgs,
    settings: Settings,
    early: EarlyStop,
) -> anyhow::Result<()> {
    let display = screen_size();
    let sink_spec = match settings.sink.clone() {
        Some(s) => s,
        None if display.is_some() => SinkSpec::Window,
        None => {
            tracing::warn!(
                "no display found (DISPLAY unset or X server unreachable): playing headless with --sink null"
            );
            SinkSpec::Null
        }
    };
    // A window shows the canvas at the largest whole zoom that fits the screen, as `edit`
    // does; headless sinks draw the canvas's own size.
    let out_size = match (settings.size, args.kiosk, display) {
        (Some(s), _, _) => Some(s),
        (None, true, Some(screen)) => Some(screen),
        (None, false, Some(screen)) if sink_spec == SinkSpec::Window => {
            Some(default_window_size(content.canvas_size(), screen))
        }
        _ => None,
    };
    // The flag wins, then the content's own clock (a scene's `fps`).
    let fps = args
        .content
        .fps
        .or(content.frame_rate())
        .unwrap_or(DEFAULT_FPS);
    let options = Options {
        fps,
        seed: args.content.seed,
        out_size,
        rotation: settings.rotation,
        crossfade_frames: args.crossfade_frames,
        frames: settings.length.frames(fps),
        epoch: args.epoch,
        pin_cores: false,
        lead: None,
        screenshot_dir: args.screenshot_dir.clone(),
    };
    let mut runtime = Runtime::new(content.clone(), options);
    let metrics = runtime.metrics();
    let _watcher = match watch {
        Some((loader, file, side)) if !args.no_watch => {
            let spec = watcher::WatchSpec {
                main: file.to_path_buf(),
                side,
            };
            let w = watcher::spawn(loader, &spec, content, runtime.swapper(), metrics.clone())?;
            runtime.set_reload_requests(w.requests());
            Some(w)
        }
        _ => None,
    };
    // Served once the watcher holds its first fingerprints: a client that sees `/health`
    // answer knows that every change it makes from then on is reloaded (or rejected).
    if let Some(listener) = settings.metrics {
        tracing::info!("metrics on http://{}/metrics", listener.local_addr()?);
        http::serve(listener, metrics.clone())?;
    }
    let stats_path = args.stats.clone();
    let m = metrics.clone();
    let _ = DISPLAY_LOST_HOOK.set(Box::new(move || {
        if let Some(path) = &stats_path {
            write_stats(&m.snapshot(), path);
        }
        super::demo::remove_current();
    }));
    let (w, h) = runtime.out_size();
    // A signal that came during preparation stops playback at its first frame.
    runtime.set_stop_flag(early.hand_over());
    let played = play_to_sink(runtime, &sink_spec, args, (w, h), fps);
    let stats = match played {
        Ok(stats) => stats,
        Err(e) => {
            // A sink failing mid-run (a full disk) still leaves the stats of what played.
            if let Some(path) = &args.stats {
                write_stats(&metrics.snapshot(), path);
            }
            return Err(e);
        }
    };
    tracing::info!(
        "played {} frames: {} misses, {} reloads applied, {} rejected",
        stats.frames_presented,
        stats.misses,
        stats.reloads_applied,
        stats.reloads_rejected
    );
    if let Some(path) = &args.stats {
        stats.write_json(path)?;
    }
    Ok(())
}

fn play_to_sink<C: Content>(
    runtime: Runtime<C>,
    sink_spec: &SinkSpec,
    args: &PlayArgs,
    (w, h): (u32, u32),
    fps: u32,
) -> anyhow::Result<Stats> {
    let (_, stats) = match sink_spec {
        SinkSpec::Window => {
            let mut sink = WindowSink::open(
                &WindowOptions {
                    title: "inbetween".into(),
                    size: (w, h),
                    kiosk: args.kiosk,
                },
                fps,
            )?;
            runtime.run(&mut sink)?
        }
        SinkSpec::Null => runtime.run(&mut NullSink)?,
        SinkSpec::PngDir(dir) => runtime.run(&mut PngDirSink::create(dir)?)?,
        SinkSpec::Gif(file) => runtime.run(&mut GifSink::create(file, w, h, fps)?)?,
        SinkSpec::Y4m(file) => runtime.run(&mut Y4mSink::create(file.as_deref(), w, h, fps)?)?,
    };
    Ok(stats)
}

fn write_stats(stats: &Stats, path: &Path) {
    if let Err(e) = stats.write_json(path) {
        tracing::error!("cannot write stats: {e:#}");
    }
}
