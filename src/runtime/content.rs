//! What the runtime plays: immutable prepared [`Content`] and the [`View`] it is drawn through.
//!
//! The runtime never knows what a scene is. It asks a content for a fresh per-playback state
//! (motion sources, RNG) and then for frame `n` drawn into a buffer it owns, through a view
//! transform that fits the content's canvas into the output (scale, letterbox, rotation).
//! The transform is applied to vertex positions by the renderer, so an output of any size is
//! rendered at that size, never a small render blown up.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::Vec2;

use crate::error::InputError;
use crate::raster::Pixmap;

/// Immutable prepared content (a scene, a show), built off the producer thread and shared by
/// `Arc`; a hot reload builds a new one and the producer swaps it in at a frame boundary.
pub trait Content: Send + Sync + 'static {
    /// Per-playback mutable state (motion sources, RNG, scratch buffers), owned by the
    /// producer thread.
    type State: Send;

    /// The size of the content's own canvas in pixels, which the [`View`] fits to the output.
    fn canvas_size(&self) -> (u32, u32);

    /// A fresh playback state for `seed` drawing into outputs of `out_size`. May allocate
    /// (it runs once per swap, not per frame).
    fn new_state(&self, seed: u64, out_size: (u32, u32)) -> Self::State;

    /// Draws frame `n` into `out`, painting every pixel (letterbox bars included).
    ///
    /// The picture must be a function of the content, the state's seed and `n` alone, so a
    /// skipped frame or a second screen of a video wall shows the same picture. Must not
    /// allocate in steady state.
    fn render(&self, state: &mut Self::State, n: u64, view: &View, out: &mut Pixmap);
}

/// Turns a file into prepared content: parse, validate, prepare. Runs on the watcher thread.
pub trait Loader: Send + 'static {
    /// The content it builds.
    type Content: Content;

    /// Loads `path` completely. Errors name the file and the problem.
    fn load(&mut self, path: &Path) -> Result<Arc<Self::Content>, InputError>;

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

/// A quarter-turn rotation of the content on the output, for portrait screens.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Rotation {
    /// Upright.
    #[default]
    None,
    /// A quarter turn clockwise.
    Cw90,
    /// Upside down.
    Cw180,
    /// Three quarter turns clockwise (a quarter turn counter-clockwise).
    Cw270,
}

impl Rotation {
    /// Parses `0`, `90`, `180` or `270` (degrees clockwise), for `--rotate`.
    pub fn from_degrees(text: &str) -> Result<Self, InputError> {
        match text.trim() {
            "0" => Ok(Rotation::None),
            "90" => Ok(Rotation::Cw90),
            "180" => Ok(Rotation::Cw180),
            "270" => Ok(Rotation::Cw270),
            other => Err(InputError::value(
                "--rotate",
                format!("`{other}` is not a rotation; use 0, 90, 180 or 270 (degrees clockwise)"),
            )),
        }
    }

    /// Whether the content's width runs along the output's height.
    pub fn swaps_axes(self) -> bool {
        matches!(self, Rotation::Cw90 | Rotation::Cw270)
    }
}

/// The transform from content canvas pixels to output pixels: rotate about the canvas
/// centre, scale to fit, centre in the output (letterbox or pillarbox bars around it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    canvas: Vec2,
    out_size: (u32, u32),
    scale: f32,
    rotation: Rotation,
}

impl View {
    /// The largest view of a `canvas` (w, h) that fits `out` (w, h) after `rotation`.
    pub fn fit(canvas: (u32, u32), out: (u32, u32), rotation: Rotation) -> Self {
        let (cw, ch) = (canvas.0.max(1) as f32, canvas.1.max(1) as f32);
        let (rw, rh) = if rotation.swaps_axes() {
            (ch, cw)
        } else {
            (cw, ch)
        };
        let scale = (out.0 as f32 / rw).min(out.1 as f32 / rh);
        View {
            canvas: Vec2::new(cw, ch),
            out_size: out,
            scale,
            rotation,
        }
    }

    /// Maps a point of the content canvas to the output.
    pub fn apply(&self, p: Vec2) -> Vec2 {
        let q = p - self.canvas * 0.5;
        let r = match self.rotation {
            Rotation::None => q,
            Rotation::Cw90 => Vec2::new(-q.y, q.x),
            Rotation::Cw180 => -q,
            Rotation::Cw270 => Vec2::new(q.y, -q.x),
        };
        r * self.scale + Vec2::new(self.out_size.0 as f32, self.out_size.1 as f32) * 0.5
    }

    /// Output pixels per canvas pixel.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// The rotation applied.
    pub fn rotation(&self) -> Rotation {
        self.rotation
    }

    /// The output size (w, h) in pixels.
    pub fn out_size(&self) -> (u32, u32) {
        self.out_size
    }

    /// The output rectangle covered by the canvas, as integer pixel bounds
    /// `(x0, y0, x1, y1)` (exclusive ends), clamped to the output: everything outside is bar.
    pub fn canvas_bounds(&self) -> (u32, u32, u32, u32) {
        let a = self.apply(Vec2::ZERO);
        let b = self.apply(self.canvas);
        let lo = a.min(b).round().max(Vec2::ZERO);
        let hi = a
            .max(b)
            .round()
            .min(Vec2::new(self.out_size.0 as f32, self.out_size.1 as f32));
        (lo.x as u32, lo.y as u32, hi.x as u32, hi.y as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_letterboxes_a_wide_canvas_in_a_square() {
        let v = View::fit((200, 100), (400, 400), Rotation::None);
        assert_eq!(v.scale(), 2.0);
        assert_eq!(v.apply(Vec2::ZERO), Vec2::new(0.0, 100.0));
        assert_eq!(v.canvas_bounds(), (0, 100, 400, 300));
    }

    #[test]
    fn quarter_turn_maps_top_left_to_top_right() {
        let v = View::fit((200, 100), (100, 200), Rotation::Cw90);
        assert_eq!(v.scale(), 1.0);
        // Clockwise: the canvas's top-left corner lands at the output's top-right.
        assert_eq!(v.apply(Vec2::ZERO), Vec2::new(100.0, 0.0));
        assert_eq!(v.apply(Vec2::new(200.0, 0.0)), Vec2::new(100.0, 200.0));
        assert_eq!(v.canvas_bounds(), (0, 0, 100, 200));
    }

    #[test]
    fn rotation_parses_only_quarter_turns() {
        assert_eq!(Rotation::from_degrees("270").unwrap(), Rotation::Cw270);
        let err = Rotation::from_degrees("45").unwrap_err().to_string();
        assert!(err.contains("--rotate") && err.contains("45"), "{err}");
    }
}
