//! `inbetween export FILE --seconds S -o OUT`: every frame of a scene or show, none dropped,
//! rendered on both cores as fast as they go (not on the real-time clock) and written in
//! order to a PNG folder, a GIF, a y4m stream, or an MP4 / WebM through ffmpeg.
//!
//! Frame `n` is the picture `play` shows at deadline `n` with the same fps, seed and size:
//! both ask the same prepared content for frame `n` through the same view. Content frames
//! are a function of (content, seed, n), so each worker thread draws whole chunks of
//! frames with its own playback state and the writer takes them back in order.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use crossbeam_channel::{Receiver, Sender, bounded};

use inbetween::error::InputError;
use inbetween::raster::Pixmap;
use inbetween::runtime::pool::Frame;
use inbetween::runtime::sink::{GifSink, PngDirSink, Y4mSink};
use inbetween::runtime::{Content, Loader, Rotation, Sink, View};

use super::content_file::{ContentArgs, DEFAULT_FPS, WithLoader, check_fps, with_loader};

/// Arguments of `inbetween export`.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "Frames are drawn on both cores as fast as they go, never on the real-time \
    clock, so none is dropped; frame n is the frame `play` shows at n with the same --fps, \
    --seed and --size. A progress bar shows on a terminal.\
    \n\nExamples:\n  inbetween export scenes/garden/scene.toml --seconds 5 -o export_frames/\n  \
    inbetween export scenes/demo/scene.toml --seconds 2 --size 640x640 --transparent -o demo.webm"
)]
pub struct Args {
    /// How long the exported clip lasts; frames = round(seconds x fps).
    #[arg(long)]
    pub seconds: f64,
    /// Leave what nothing covers transparent (letterbox bars, a scene without a background
    /// picture) instead of black: kept by PNG folders and by `.webm` (VP9 with alpha).
    #[arg(long)]
    pub transparent: bool,
    /// Where the frames go, by its name: `DIR` (a new or empty folder of
    /// frame-NNNNNNNN.png), `FILE.gif`, `FILE.y4m`, or `FILE.mp4` / `FILE.webm` (ffmpeg must
    /// be on PATH). A file is written under a temporary name and renamed when complete.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Write frames into a folder that already holds files (frames of the same numbers are
    /// replaced), or replace an existing output file.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub content: ContentArgs,
}

/// The longest export: an hour at 240 fps, or 24 hours at 10 fps (a frame count, so that a
/// typo does not start a week of rendering).
const MAX_FRAMES: u64 = 864_000;

/// Frames one worker draws in a row before the next worker's turn: long enough that a
/// worker's motion state mostly steps forward, short enough that the writer, which takes
/// frames in order, keeps both workers busy.
const CHUNK: u64 = 8;

/// Frames a worker may finish ahead of the writer before it waits.
const QUEUE: usize = 4;

/// What the output path asks for.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Target {
    PngDir(PathBuf),
    Gif(PathBuf),
    Y4m(PathBuf),
    /// An ffmpeg container: MP4 (H.264) or WebM (VP9).
    Video(PathBuf, VideoKind),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum VideoKind {
    Mp4,
    Webm,
}

impl Target {
    fn from_path(path: &Path) -> Self {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("gif") => Target::Gif(path.into()),
            Some("y4m") => Target::Y4m(path.into()),
            Some("mp4") => Target::Video(path.into(), VideoKind::Mp4),
            Some("webm") => Target::Video(path.into(), VideoKind::Webm),
            _ => Target::PngDir(path.into()),
        }
    }

    /// Whether the format keeps alpha.
    fn keeps_alpha(&self) -> bool {
        matches!(self, Target::PngDir(_) | Target::Video(_, VideoKind::Webm))
    }
}

/// Every command-line value checked before anything is prepared.
struct Settings {
    frames: u64,
    size: Option<(u32, u32)>,
    rotation: Rotation,
    target: Target,
}

impl Settings {
    fn from_args(a: &Args, fps_hint: Option<u32>) -> Result<Self, InputError> {
        check_fps(a.content.fps)?;
        let fps = a.content.fps.or(fps_hint).unwrap_or(DEFAULT_FPS);
        if !(a.seconds.is_finite() && a.seconds > 0.0) {
            return Err(InputError::value(
                "--seconds",
                format!("{} is not a positive duration", a.seconds),
            ));
        }
        let frames = (a.seconds * fps as f64).round().max(1.0);
        if frames > MAX_FRAMES as f64 {
            return Err(InputError::value(
                "--seconds",
                format!(
                    "{} s at {fps} fps is {frames} frames; an export holds at most {MAX_FRAMES}",
                    a.seconds
                ),
            ));
        }
        let target = Target::from_path(&a.output);
        check_target(&target, a.force)?;
        if a.transparent && !target.keeps_alpha() {
            tracing::warn!(
                "--transparent: {} keeps no alpha; what nothing covers is black",
                a.output.display()
            );
        }
        let (size, rotation) = a.content.size_and_rotation()?;
        Ok(Settings {
            frames: frames as u64,
            size,
            rotation,
            target,
        })
    }
}

/// Refuses an output that would overwrite something without `--force`, a missing folder,
/// and a video format without ffmpeg, before any work is done.
fn check_target(target: &Target, force: bool) -> Result<(), InputError> {
    match target {
        Target::PngDir(dir) => {
            if dir.exists() && !dir.is_dir() {
                return Err(InputError::value(
                    "--output",
                    format!(
                        "{} exists and is not a folder; name a folder, or FILE.gif / .y4m / .mp4 / .webm",
                        dir.display()
                    ),
                ));
            }
            let holds_files = std::fs::read_dir(dir).is_ok_and(|mut d| d.next().is_some());
            if holds_files && !force {
                return Err(InputError::value(
                    "--output",
                    format!(
                        "the folder {} is not empty; name a new folder, or add --force to write frames into it",
                        dir.display()
                    ),
                ));
            }
            Ok(())
        }
        Target::Gif(file) | Target::Y4m(file) | Target::Video(file, _) => {
            super::flags::check_writable_file("--output", file)?;
            if file.exists() && !force {
                return Err(InputError::value(
                    "--output",
                    format!("{} exists; add --force to replace it", file.display()),
                ));
            }
            if matches!(target, Target::Video(..)) && !ffmpeg_on_path() {
                return Err(InputError::value(
                    "--output",
                    format!(
                        "{}: MP4 and WebM are encoded by ffmpeg, which is not on PATH; install ffmpeg, or export to a PNG folder, .gif or .y4m",
                        file.display()
                    ),
                ));
            }
            Ok(())
        }
    }
}

fn ffmpeg_on_path() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Runs `inbetween export`.
pub fn run(args: Args) -> anyhow::Result<()> {
    // Cheap checks first: a bad flag is reported before a scene takes seconds to prepare.
    Settings::from_args(&args, None)?;
    let fps = args.content.fps.unwrap_or(DEFAULT_FPS);
    with_loader(
        args.content.file.as_deref(),
        args.content.memory.max_memory,
        fps,
        &args,
    )
}

impl WithLoader for &Args {
    type Output = ();

    fn with<L: Loader>(self, loader: L, file: &Path, _: Option<PathBuf>) -> anyhow::Result<()> {
        export_file(loader, file, self)
    }
}

fn export_file<L: Loader>(mut loader: L, file: &Path, args: &Args) -> anyhow::Result<()> {
    let mut content = loader.load(file)?;
    if let Some(side) = &args.content.retarget {
        content = loader.apply_side_file(&content, side)?;
    }
    let settings = Settings::from_args(args, content.frame_rate())?;
    let fps = args
        .content
        .fps
        .or(content.frame_rate())
        .unwrap_or(DEFAULT_FPS);
    let out_size = settings.size.unwrap_or_else(|| content.canvas_size());
    let backdrop = if args.transparent {
        [0; 4]
    } else {
        [0, 0, 0, 255]
    };
    let view =
        View::fit(content.canvas_size(), out_size, settings.rotation).with_backdrop(backdrop);
    let job = Job {
        content,
        seed: args.content.seed,
        fps,
        view,
        frames: settings.frames,
    };
    let started = std::time::Instant::now();
    let mut writer = Writer::open(&settings.target, out_size, fps, args.transparent)?;
    let stop = super::signals::stop_flag()?;
    let progress = progress_bar(settings.frames);
    let written = job.run(&mut writer, &progress, &stop);
    progress.finish_and_clear();
    let written = match written {
        Ok(n) if n == settings.frames => n,
        Ok(n) => {
            writer.abandon();
            anyhow::bail!(
                "stopped by a signal after {n} of {} frames; {} was not written",
                settings.frames,
                args.output.display()
            );
        }
        Err(e) => {
            writer.abandon();
            return Err(e);
        }
    };
    writer.finish()?;
    let secs = started.elapsed().as_secs_f64();
    tracing::info!(
        "exported {written} frames ({:.1} s at {fps} fps, {}x{}) to {} in {secs:.1} s ({:.1}x real time)",
        written as f64 / fps as f64,
        out_size.0,
        out_size.1,
        args.output.display(),
        written as f64 / fps as f64 / secs.max(1e-9)
    );
    Ok(())
}

/// A progress bar on a terminal, nothing in a pipe or a log.
fn progress_bar(frames: u64) -> indicatif::ProgressBar {
    super::progress::bar(
        frames,
        "exporting [{bar:30}] {pos}/{len} frames ({elapsed}, {eta} left)",
    )
}

/// What to draw: the prepared content, through one view, frames `0..frames`.
struct Job<C: Content> {
    content: Arc<C>,
    seed: Option<u64>,
    fps: u32,
    view: View,
    frames: u64,
}

impl<C: Content> Job<C> {
    /// Draws every frame on the available cores and hands them to `writer` in order.
    /// Returns how many frames were written (fewer than asked when `stop` was set).
    fn run(
        &self,
        writer: &mut Writer,
        progress: &indicatif::ProgressBar,
        stop: &AtomicBool,
    ) -> anyhow::Result<u64> {
        let workers = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .clamp(1, 2) as u64;
        let halt = AtomicBool::new(false);
        std::thread::scope(|scope| {
            let mut lanes = Vec::new();
            for w in 0..workers {
                let (to_writer, from_worker) = bounded::<Pixmap>(QUEUE);
                let (give_back, recycled) = bounded::<Pixmap>(QUEUE + 2);
                let halt = &halt;
                scope.spawn(move || self.draw_lane(w, workers, &to_writer, &recycled, halt));
                lanes.push((from_worker, give_back));
            }
            let result = self.write_in_order(&lanes, writer, progress, stop);
            halt.store(true, Ordering::Relaxed);
            // Dropping the lanes' ends wakes any worker waiting to send or for a buffer.
            drop(lanes);
            result
        })
    }

    /// Worker `lane` of `lanes`: draws chunks `lane, lane + lanes, ...` in frame order.
    fn draw_lane(
        &self,
        lane: u64,
        lanes: u64,
        to_writer: &Sender<Pixmap>,
        recycled: &Receiver<Pixmap>,
        halt: &AtomicBool,
    ) {
        let (w, h) = self.view.out_size();
        let mut state = self.content.new_state(self.seed, (w, h), self.fps);
        let mut fresh = (0..QUEUE + 2).map(|_| Pixmap::new(w, h));
        let mut chunk = lane;
        while chunk * CHUNK < self.frames {
            for n in chunk * CHUNK..((chunk + 1) * CHUNK).min(self.frames) {
                if halt.load(Ordering::Relaxed) {
                    return;
                }
                let mut out = match fresh.next() {
                    Some(p) => p,
                    None => match recycled.recv() {
                        Ok(p) => p,
                        Err(_) => return,
                    },
                };
                self.content.render(&mut state, n, &self.view, &mut out);
                if to_writer.send(out).is_err() {
                    return;
                }
            }
            chunk += lanes;
        }
    }

    fn write_in_order(
        &self,
        lanes: &[(Receiver<Pixmap>, Sender<Pixmap>)],
        writer: &mut Writer,
        progress: &indicatif::ProgressBar,
        stop: &AtomicBool,
    ) -> anyhow::Result<u64> {
        for n in 0..self.frames {
            if stop.load(Ordering::Relaxed) {
                return Ok(n);
            }
            let (from_worker, give_back) = &lanes[((n / CHUNK) % lanes.len() as u64) as usize];
            let pixmap = from_worker
                .recv()
                .context("a frame worker stopped before drawing all its frames")?;
            let frame = Frame {
                pixmap,
                deadline: n,
                content_n: n,
                render_ns: 0,
                render_cpu_ns: None,
                control_seq: 0,
                control_issued: None,
            };
            writer.write(&frame)?;
            let _ = give_back.try_send(frame.pixmap);
            progress.inc(1);
        }
        Ok(self.frames)
    }
}

/// The output being written: a sink for the formats the runtime already writes, or
/// ffmpeg's stdin for the video containers. Files go to a temporary name first.
struct Writer {
    kind: WriterKind,
    /// (temporary, final) names of a file output, renamed when complete.
    rename: Option<(PathBuf, PathBuf)>,
}

enum WriterKind {
    Sink(Box<dyn Sink>),
    Ffmpeg {
        child: Child,
        stdin: Option<ChildStdin>,
        alpha: bool,
    },
}

/// The temporary name a file output is written under: hidden, beside the final one, so
/// the rename stays on one file system and an interrupted export leaves the old file.
fn temporary_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "export".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(format!(".{name}.partial-{}", std::process::id()))
}

impl Writer {
    fn open(target: &Target, (w, h): (u32, u32), fps: u32, alpha: bool) -> anyhow::Result<Self> {
        Ok(match target {
            Target::PngDir(dir) => Writer {
                kind: WriterKind::Sink(Box::new(PngDirSink::create(dir)?)),
                rename: None,
            },
            Target::Gif(file) => {
                let tmp = temporary_name(file);
                Writer {
                    kind: WriterKind::Sink(Box::new(GifSink::create(&tmp, w, h, fps)?)),
                    rename: Some((tmp, file.clone())),
                }
            }
            Target::Y4m(file) => {
                let tmp = temporary_name(file);
                Writer {
                    kind: WriterKind::Sink(Box::new(Y4mSink::create(Some(&tmp), w, h, fps)?)),
                    rename: Some((tmp, file.clone())),
                }
            }
            Target::Video(file, kind) => {
                let tmp = temporary_name(file);
                let alpha = alpha && *kind == VideoKind::Webm;
                let child = ffmpeg_encoder(&tmp, *kind, (w, h), fps, alpha)?;
                Writer {
                    kind: WriterKind::Ffmpeg {
                        stdin: None,
                        child,
                        alpha,
                    },
                    rename: Some((tmp, file.clone())),
                }
                .with_stdin()
            }
        })
    }

    fn with_stdin(mut self) -> Self {
        if let WriterKind::Ffmpeg { child, stdin, .. } = &mut self.kind {
            *stdin = child.stdin.take();
        }
        self
    }

    fn write(&mut self, frame: &Frame) -> anyhow::Result<()> {
        match &mut self.kind {
            WriterKind::Sink(sink) => sink.present(frame, true),
            WriterKind::Ffmpeg { stdin, alpha, .. } => {
                let stdin = stdin.as_mut().context("ffmpeg's input is closed")?;
                // Premultiplied colour is the frame over black: what an opaque video shows;
                // a video with alpha takes straight colour.
                let straight;
                let data = if *alpha {
                    straight = frame.pixmap.to_straight();
                    straight.as_slice()
                } else {
                    frame.pixmap.data()
                };
                stdin
                    .write_all(data)
                    .context("ffmpeg stopped reading frames (see its message above)")
            }
        }
    }

    /// Completes the output: flushes the sink or waits for ffmpeg, then renames a file
    /// into place.
    fn finish(mut self) -> anyhow::Result<()> {
        match &mut self.kind {
            WriterKind::Sink(sink) => sink.finish()?,
            WriterKind::Ffmpeg { child, stdin, .. } => {
                drop(stdin.take());
                let status = child.wait().context("cannot wait for ffmpeg")?;
                if !status.success() {
                    self.abandon();
                    anyhow::bail!("ffmpeg failed ({status}); nothing was written");
                }
            }
        }
        if let Some((tmp, path)) = self.rename.take() {
            std::fs::rename(&tmp, &path).map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                InputError::file(
                    &path,
                    format!("cannot move the finished export into place: {e}"),
                )
            })?;
        }
        Ok(())
    }

    /// Gives up: stops ffmpeg and removes the temporary file, leaving any old output as
    /// it was.
    fn abandon(&mut self) {
        if let WriterKind::Ffmpeg { child, stdin, .. } = &mut self.kind {
            drop(stdin.take());
            let _ = child.kill();
            let _ = child.wait();
        }
        if let Some((tmp, _)) = self.rename.take() {
            let _ = std::fs::remove_file(tmp);
        }
    }
}

/// ffmpeg reading raw RGBA frames on stdin and encoding them to `file`: H.264 in MP4
/// (yuv420p, the size padded to even sides, as players need), or VP9 in WebM (yuva420p
/// when `alpha`).
fn ffmpeg_encoder(
    file: &Path,
    kind: VideoKind,
    (w, h): (u32, u32),
    fps: u32,
    alpha: bool,
) -> anyhow::Result<Child> {
    let mut cmd = Command::new("ffmpeg");
    cmd.args(["-hide_banner", "-loglevel", "error", "-y"])
        .args(["-f", "rawvideo", "-pix_fmt", "rgba"])
        .args(["-s", &format!("{w}x{h}"), "-r", &fps.to_string(), "-i", "-"])
        .args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2"]);
    match kind {
        VideoKind::Mp4 => cmd.args([
            "-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "18", "-f", "mp4",
        ]),
        VideoKind::Webm => cmd.args([
            "-c:v",
            "libvpx-vp9",
            "-pix_fmt",
            if alpha { "yuva420p" } else { "yuv420p" },
            "-b:v",
            "0",
            "-crf",
            "30",
            "-f",
            "webm",
        ]),
    };
    cmd.arg(file)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| {
            anyhow::Error::from(InputError::value(
                "--output",
                format!("cannot start ffmpeg: {e}"),
            ))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_output_name_chooses_the_format() {
        assert_eq!(
            Target::from_path(Path::new("a.GIF")),
            Target::Gif("a.GIF".into())
        );
        assert_eq!(
            Target::from_path(Path::new("a.y4m")),
            Target::Y4m("a.y4m".into())
        );
        assert_eq!(
            Target::from_path(Path::new("clip.webm")),
            Target::Video("clip.webm".into(), VideoKind::Webm)
        );
        assert_eq!(
            Target::from_path(Path::new("frames")),
            Target::PngDir("frames".into())
        );
        assert!(Target::from_path(Path::new("x.webm")).keeps_alpha());
        assert!(!Target::from_path(Path::new("x.mp4")).keeps_alpha());
    }

    #[test]
    fn temporary_names_sit_beside_the_output() {
        let tmp = temporary_name(Path::new("out/clip.mp4"));
        assert_eq!(tmp.parent(), Some(Path::new("out")));
        assert!(
            tmp.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(".clip.mp4.partial-")
        );
    }
}
