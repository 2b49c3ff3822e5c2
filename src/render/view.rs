//! Where the canvas lands on the output: scale to fit, letterbox, quarter-turn rotation.
//!
//! The renderer applies the view to warp-grid vertex positions, so a 1080p output of a
//! 480 x 270 canvas is rendered at 1080p (not a small render blown up), and a portrait
//! screen is served by rotating vertices, not pixels.

use glam::Vec2;

use crate::error::InputError;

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

/// What a view paints behind everything unless told otherwise: a screen shows black.
const OPAQUE_BLACK: [u8; 4] = [0, 0, 0, 255];

/// The transform from content canvas pixels to output pixels: rotate about the canvas
/// centre, scale to fit, centre in the output (letterbox or pillarbox bars around it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    canvas: Vec2,
    out_size: (u32, u32),
    scale: f32,
    rotation: Rotation,
    backdrop: [u8; 4],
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
            backdrop: OPAQUE_BLACK,
        }
    }

    /// The same view over another backdrop: the premultiplied colour painted where nothing
    /// is drawn (letterbox bars, a scene without a background picture). Playback paints
    /// opaque black; `export --transparent` paints nothing, so formats with alpha keep it.
    pub fn with_backdrop(self, backdrop: [u8; 4]) -> Self {
        View { backdrop, ..self }
    }

    /// The premultiplied colour painted where nothing is drawn (see [`View::with_backdrop`]).
    pub fn backdrop(&self) -> [u8; 4] {
        self.backdrop
    }

    /// The canvas drawn 1:1 onto an output of the canvas's own size.
    pub fn identity(canvas: (u32, u32)) -> Self {
        View::fit(canvas, canvas, Rotation::None)
    }

    /// Maps a point of the content canvas to the output.
    #[inline]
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
