//! What `play` and `export` share about the file they are given: which loader reads it (a
//! test pattern, a show, a scene, or without a file the embedded demo), the retarget file a
//! scene picks up beside it, and the range of `--fps`.

use std::path::{Path, PathBuf};

use clap::Args;

use inbetween::content::scene::{SceneLoader, retarget_beside};
use inbetween::content::show::{ShowLoader, is_show_file};
use inbetween::content::test_pattern::{TestPatternLoader, is_test_pattern_file};
use inbetween::error::InputError;
use inbetween::runtime::{Loader, Rotation};

/// The flags that say what is played or exported and how it is drawn: the same in `play`
/// and `export`, so that frame `n` of one is frame `n` of the other.
#[derive(Args, Debug)]
pub struct ContentArgs {
    /// The scene or show file (a `[test_pattern]` file works too); without one, the
    /// embedded demo scene.
    pub file: Option<PathBuf>,
    /// Output size WxH: the content is rendered at this size, scaled to fit and letterboxed.
    /// Default: the canvas size (in `play`'s window, the canvas at the largest whole zoom
    /// that fits the screen).
    #[arg(long)]
    pub size: Option<String>,
    /// Rotate the content clockwise by 0, 90, 180 or 270 degrees (portrait screens).
    #[arg(long, default_value = "0")]
    pub rotate: String,
    /// Frames drawn per second; default: the scene's own `[scene] fps` (30 for a show or a
    /// scene without one). Motion keeps wall time at any rate: the scene's recorded and
    /// fitted series are resampled to this clock.
    #[arg(long)]
    pub fps: Option<u32>,
    /// Seed of every random motion (wind gusts, innovations); default: the scene's
    /// `[scene] seed`.
    #[arg(long)]
    pub seed: Option<u64>,
    /// A retarget file applied on top of the content (a scene otherwise applies the
    /// `retarget.toml` beside it; `play` hot-reloads whichever it uses).
    #[arg(long)]
    pub retarget: Option<PathBuf>,
    #[command(flatten)]
    pub memory: super::MemoryArgs,
}

impl ContentArgs {
    /// `--size` and `--rotate`, checked: how the content is drawn on the output.
    pub fn size_and_rotation(&self) -> Result<(Option<(u32, u32)>, Rotation), InputError> {
        let size = self
            .size
            .as_deref()
            .map(|s| super::flags::parse_size("--size", s))
            .transpose()?;
        Ok((size, Rotation::from_degrees(&self.rotate)?))
    }
}

/// The clock of content that does not name one (a show, a test pattern).
pub const DEFAULT_FPS: u32 = 30;

/// Refuses an `--fps` outside 1..=240.
pub fn check_fps(fps: Option<u32>) -> Result<(), InputError> {
    match fps.filter(|&f| f == 0 || f > 240) {
        Some(fps) => Err(InputError::value(
            "--fps",
            format!("{fps} is out of range 1..=240"),
        )),
        None => Ok(()),
    }
}

/// A command's work on content of any kind, given the loader that reads it.
pub trait WithLoader {
    /// What the work returns.
    type Output;

    /// Does the work on `file`, read by `loader`; `default_side` is the side file the
    /// content picks up by itself (a scene's `retarget.toml` beside it), if any.
    fn with<L: Loader>(
        self,
        loader: L,
        file: &Path,
        default_side: Option<PathBuf>,
    ) -> anyhow::Result<Self::Output>;
}

/// Runs `work` on `file` with the loader for its kind, or on the embedded demo (extracted
/// for the duration of the work) when there is no file. Scenes are refused over
/// `max_memory`; a show's entries are prepared for a clock of `show_fps`.
pub fn with_loader<W: WithLoader>(
    file: Option<&Path>,
    max_memory: u64,
    show_fps: u32,
    work: W,
) -> anyhow::Result<W::Output> {
    let scenes = SceneLoader::with_max_memory(max_memory);
    match file {
        Some(file) if is_test_pattern_file(file) => work.with(TestPatternLoader, file, None),
        Some(file) if is_show_file(file) => {
            work.with(ShowLoader::new(scenes, show_fps), file, None)
        }
        Some(file) => work.with(scenes, file, Some(retarget_beside(file))),
        None => {
            // Removed when this returns (or by the exit paths that skip destructors).
            let demo = super::demo::extract()?;
            tracing::info!(
                "no scene given: the embedded demo ({})",
                demo.scene().display()
            );
            let side = retarget_beside(demo.scene());
            work.with(scenes, demo.scene(), Some(side))
        }
    }
}
