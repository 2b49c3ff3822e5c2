//! Subcommands: one file each, holding its clap arguments and a `run` that calls the library.

mod bench;
mod check;
mod content_file;
mod demo;
mod edit;
mod eval;
mod export;
mod fit;
mod flags;
mod host_noise;
mod matte;
mod new;
mod play;
mod progress;
mod render;
mod signals;
mod style;
mod trajectory;

use clap::{Parser, Subcommand};

/// Bring still pictures to life: in-between two poses, sway plants like pendulums, steer
/// motion capture by style, and play it all in real time on a kiosk screen.
#[derive(Parser, Debug)]
#[command(name = "inbetween", version, about, long_about = None)]
pub struct Cli {
    /// More log output (-v info, -vv debug); `RUST_LOG` overrides.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    pub verbose: u8,
    /// What to do; without a subcommand, play the embedded demo.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Validate a scene file and its pictures, and print what it holds.
    Check(check::Args),
    /// Render in-between frames of a scene or of two pictures (PNG, PNG folder, GIF).
    Render(render::Args),
    /// Fit the regression and key-motions of every character component and write the
    /// model file that render, eval and play load (they fit on demand without it).
    Fit(fit::Args),
    /// Score in-betweens of a real drawn sequence against its real middle frames.
    Eval(eval::Args),
    /// Make a scene folder from pictures: copies them, lays them out and writes a
    /// commented scene.toml that plays at once.
    New(new::Args),
    /// Arrange a scene in a window while it plays: drag actors, sway pivots and skeleton
    /// joints, scale, change sway values, draw matte rectangles; every change is validated
    /// and saved (a running player reloads).
    Edit(edit::Args),
    /// Play a scene or show in real time (window or headless sink), hot-reloading it.
    Play(play::PlayArgs),
    /// Write every frame of a scene or show, none dropped, faster than real time: a PNG
    /// folder, a GIF, y4m, or MP4 / WebM through ffmpeg. Frame n is the frame `play` shows
    /// at n with the same fps, seed and size.
    Export(export::Args),
    /// Measure the real-time pipeline on two cores: production time, jitter, misses,
    /// sustained fps and control latency.
    Bench(bench::BenchArgs),
    /// Style space from motion capture: fit a PGMM to a BVH file, evaluate it, steer a
    /// figure live by dragging in a style pad.
    Style(style::StyleArgs),
    /// Cut the subject out of a picture without alpha (level set + GrabCut), and optionally
    /// write its moving components, a fitted skeleton and a clean background plate.
    Matte(matte::MatteArgs),
    /// Fit and forecast trajectories: BARMA versus linear ARMA on pendulum releases.
    Trajectory(trajectory::TrajectoryArgs),
}

/// `--max-memory`, shared by the commands that prepare a scene.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct MemoryArgs {
    /// Refuse a scene estimated to need more memory than this, before any work starts
    /// (bytes, or with K, M, G or T: 2G, 512M).
    #[arg(long, value_name = "SIZE", default_value = "2G", value_parser = inbetween::scene::parse_memory_size)]
    pub max_memory: u64,
}

/// `--parts`, shared by the commands that in-between two poses.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PartsArg {
    /// Warp a character without label images as one piece.
    #[default]
    Whole,
    /// Split it into the moving parts its colours show, matched between the poses and
    /// drawn back to front (label images, where a scene gives them, still win).
    Auto,
    /// Cut it into the bones of the rig found in its two drawings (near and far limbs
    /// matched by depth), each turning about its joint with `--motion rigid`.
    Rig,
}

impl PartsArg {
    /// The preparation setting it stands for.
    pub fn settings(self) -> Option<inbetween::parts::PartSettings> {
        match self {
            PartsArg::Whole => None,
            PartsArg::Auto => Some(inbetween::parts::PartSettings::default()),
            PartsArg::Rig => None,
        }
    }

    /// Whether it asks for the found rig.
    pub fn rig(self) -> bool {
        self == PartsArg::Rig
    }
}

/// Logs go to stderr, so stdout stays clean for piped output (y4m, CSV). Colours only on a
/// terminal, and never with `NO_COLOR` set (<https://no-color.org>): a log file or a pipe
/// gets plain text.
pub fn init_logging(verbose: u8) {
    let default = match verbose {
        0 => "warn,inbetween=info",
        1 => "info",
        _ => "debug",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(log_colours(
            std::io::IsTerminal::is_terminal(&std::io::stderr()),
            std::env::var_os("NO_COLOR"),
        ))
        .init();
}

/// Whether log lines carry ANSI colours: stderr is a terminal and `NO_COLOR` is unset or
/// empty (the convention: any non-empty value turns colours off).
fn log_colours(stderr_is_terminal: bool, no_color: Option<std::ffi::OsString>) -> bool {
    stderr_is_terminal && no_color.is_none_or(|v| v.is_empty())
}

/// Runs the chosen subcommand.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    let Some(command) = cli.command else {
        return play::run(play::PlayArgs::defaults());
    };
    match command {
        Command::Check(args) => check::run(args),
        Command::Render(args) => render::run(args),
        Command::Fit(args) => fit::run(args),
        Command::Eval(args) => eval::run(args),
        Command::New(args) => new::run(args),
        Command::Edit(args) => edit::run(args),
        Command::Play(args) => play::run(args),
        Command::Export(args) => export::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Style(args) => style::run(args),
        Command::Matte(args) => matte::run(args),
        Command::Trajectory(args) => trajectory::run(args),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_only_on_a_terminal_without_no_color() {
        assert!(log_colours(true, None));
        assert!(log_colours(true, Some("".into())));
        assert!(!log_colours(true, Some("1".into())));
        assert!(!log_colours(false, None));
    }
}
