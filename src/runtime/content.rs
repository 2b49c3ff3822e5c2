//! What the runtime plays: immutable prepared [`Content`] and the [`View`] it is drawn through.
//!
//! The runtime never knows what a scene is. It asks a content for a fresh per-playback state
//! (motion sources, RNG) and then for frame `n` drawn into a buffer it owns, through a view
//! transform that fits the content's canvas into the output (scale, letterbox, rotation).
//! The transform is applied to vertex positions by the renderer, so an output of any size is
//! rendered at that size, never a small render blown up.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::InputError;
use crate::raster::Pixmap;
pub use crate::render::{Rotation, View};

/// Immutable prepared content (a scene, a show), built off the producer thread and shared by
/// `Arc`; a hot reload builds a new one and the producer swaps it in at a frame boundary.
pub trait Content: Send + Sync + 'static {
    /// Per-playback mutable state (motion sources, RNG, scratch buffers), owned by the
    /// producer thread.
    type State: Send;

    /// The size of the content's own canvas in pixels, which the [`View`] fits to the output.
    fn canvas_size(&self) -> (u32, u32);

    /// A fresh playback state for `seed` drawing into outputs of `out_size` for a clock at
    /// `fps` frames per second. May allocate (it runs once per swap, not per frame).
    ///
    /// `seed` keys every random motion (wind gusts, innovations); `None` means the
    /// content's own (a scene's `[scene] seed`), so `--seed` overrides the file. Frame `n`
    /// is shown at `n / fps` seconds: motion steps in those seconds, so `--fps` changes how
    /// often frames are drawn, never how fast things move.
    fn new_state(&self, seed: Option<u64>, out_size: (u32, u32), fps: u32) -> Self::State;

    /// The clock this content is made for (a scene's `[scene] fps`), which `play` uses
    /// when `--fps` does not say otherwise. `None` (the default): no preference.
    fn frame_rate(&self) -> Option<u32> {
        None
    }

    /// Draws frame `n` into `out`, painting every pixel (letterbox bars included).
    ///
    /// The picture must be a function of the content, the state's seed and `n` alone, so a
    /// skipped frame or a second screen of a video wall shows the same picture. Must not
    /// allocate in steady state.
    fn render(&self, state: &mut Self::State, n: u64, view: &View, out: &mut Pixmap);

    /// Takes over playback from `previous` at frame `n` by updating `state` (which
    /// `previous` was drawing with) in place, when the two share their prepared pictures
    /// (a retarget swap: only motion changed). Returns false when it cannot; the runtime
    /// then starts a fresh state and cross-fades pictures as configured. Runs on the
    /// producer at a frame boundary: may allocate, must be quick. The default never takes
    /// over.
    fn take_over(&self, previous: &Self, state: &mut Self::State, n: u64) -> bool {
        let _ = (previous, state, n);
        false
    }

    /// Moves reusable buffers (a renderer's frame-sized scratch) from a state that is
    /// being dropped into a fresh one, so a swap does not allocate and fault in tens of
    /// megabytes of 1080p buffers on the producer's frame. The default drops `old`.
    fn recycle(&self, old: Self::State, fresh: &mut Self::State) {
        let _ = (old, fresh);
    }
}

/// Turns a file into prepared content: parse, validate, prepare. Runs on the watcher thread.
pub trait Loader: Send + 'static {
    /// The content it builds.
    type Content: Content;

    /// Builds content from `bytes`, the text of the file at `path` (relative paths in it
    /// resolve against its folder). Errors name the file and the problem.
    ///
    /// The watcher reads a changed file once, when its change is reported, and parses those
    /// very bytes: a slow load never sees (and so never skips) a later write.
    fn parse(&mut self, path: &Path, bytes: &[u8]) -> Result<Arc<Self::Content>, InputError>;

    /// Reads and parses `path` completely. Errors name the file and the problem.
    fn load(&mut self, path: &Path) -> Result<Arc<Self::Content>, InputError> {
        let bytes = read_file(path)?;
        self.parse(path, &bytes)
    }

    /// Files besides the main one that the last successful load read (pictures, the scenes
    /// of a show), so that editing them reloads too. Empty by default.
    fn dependencies(&self) -> Vec<PathBuf> {
        Vec::new()
    }

    /// Applies a side file (a retarget: which trajectory drives which component) to the
    /// current content without re-preparing pictures. The default says the content has no
    /// side files.
    fn apply_side_file(
        &mut self,
        current: &Arc<Self::Content>,
        path: &Path,
    ) -> Result<Arc<Self::Content>, InputError> {
        let _ = current;
        Err(InputError::file(
            path,
            "this content takes no retarget file",
        ))
    }
}

/// Reads a content file, with an error naming it and saying why it cannot be read.
pub fn read_file(path: &Path) -> Result<Vec<u8>, InputError> {
    crate::input_file::read_bytes(path, crate::input_file::MAX_TEXT_BYTES)
}

/// The bytes of a text file as UTF-8, with an error naming the file if they are not.
pub fn utf8<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str, InputError> {
    std::str::from_utf8(bytes).map_err(|_| InputError::file(path, "is not UTF-8 text"))
}
