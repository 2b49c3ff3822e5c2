//! Where the canvas lands on the output: scale to fit, letterbox, quarter-turn rotation.
//!
//! The renderer applies the view to warp-grid vertex positions, so a 1080p output of a
//! 480 x 270 canvas is rendered at 1080p (not a small render blown up), and a portrait
//! screen is served by rotating vertices, not pixels.

use glam::Vec2;

use crate::error::InputError;

/// A quarter-turn rotation of the output, for screens mounted on their side.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Rotation {
    /// Upright.
    #[default]
    None,
    /// A quarter turn clockwise.
    Cw90,
    /// Upside down.
    Cw180,
    /// Three quarter turns clockwise.
    Cw270,
}

impl Rotation {
    /// Parses `0`, `90`, `180` or `270` (degrees clockwise).
    pub fn from_degrees(deg: u32) -> Result<Rotation, InputError> {
        match deg {
            0 => Ok(Rotation::None),
            90 => Ok(Rotation::Cw90),
            180 => Ok(Rotation::Cw180),
            270 => Ok(Rotation::Cw270),
            _ => Err(InputError::value(
                "--rotate",
                format!("{deg} is not a quarter turn (use 0, 90, 180 or 270)"),
            )),
        }
    }

    fn swaps_sides(self) -> bool {
        matches!(self, Rotation::Cw90 | Rotation::Cw270)
    }
}

/// The map from canvas pixels to output pixels: rotate, then scale, then offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    canvas: Vec2,
    rotation: Rotation,
    scale: f32,
    offset: Vec2,
    output: [u32; 2],
}

impl View {
    /// The canvas drawn 1:1 onto an output of the canvas's own size.
    pub fn identity(canvas: [u32; 2]) -> View {
        View::fit(canvas, canvas, Rotation::None)
    }

    /// The canvas rotated, scaled to fit inside `output` keeping its aspect ratio, and
    /// centred (letterboxed or pillarboxed).
    pub fn fit(canvas: [u32; 2], output: [u32; 2], rotation: Rotation) -> View {
        let c = Vec2::new(canvas[0] as f32, canvas[1] as f32);
        let rotated = if rotation.swaps_sides() { c.yx() } else { c };
        let out = Vec2::new(output[0] as f32, output[1] as f32);
        let scale = (out.x / rotated.x).min(out.y / rotated.y);
        // Whole-pixel offsets keep a 1:1 view pixel-exact.
        let offset = ((out - rotated * scale) * 0.5).floor();
        View {
            canvas: c,
            rotation,
            scale,
            offset,
            output,
        }
    }

    /// Output pixels per canvas pixel.
    pub fn scale(&self) -> f32 {
        self.scale
    }

    /// Output size in pixels.
    pub fn output_size(&self) -> [u32; 2] {
        self.output
    }

    /// Maps a canvas point to the output.
    #[inline]
    pub fn apply(&self, p: Vec2) -> Vec2 {
        let c = self.canvas;
        let r = match self.rotation {
            Rotation::None => p,
            Rotation::Cw90 => Vec2::new(c.y - p.y, p.x),
            Rotation::Cw180 => c - p,
            Rotation::Cw270 => Vec2::new(p.y, c.x - p.x),
        };
        r * self.scale + self.offset
    }

    /// The output rectangle covered by the canvas: `[x0, y0, x1, y1)` in whole pixels.
    pub fn canvas_rect(&self) -> [u32; 4] {
        let a = self.apply(Vec2::ZERO);
        let b = self.apply(self.canvas);
        let lo = a.min(b).round().max(Vec2::ZERO);
        let hi = a
            .max(b)
            .round()
            .min(Vec2::new(self.output[0] as f32, self.output[1] as f32));
        [lo.x as u32, lo.y as u32, hi.x as u32, hi.y as u32]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_letterboxes_and_centres() {
        let v = View::fit([480, 270], [1920, 1200], Rotation::None);
        assert_eq!(v.scale(), 4.0);
        assert_eq!(v.apply(Vec2::ZERO), Vec2::new(0.0, 60.0));
        assert_eq!(v.canvas_rect(), [0, 60, 1920, 1140]);
    }

    #[test]
    fn quarter_turns_keep_the_canvas_on_screen() {
        for rot in [Rotation::Cw90, Rotation::Cw180, Rotation::Cw270] {
            let v = View::fit([400, 200], [200, 400], rot);
            let r = v.canvas_rect();
            let want = if rot == Rotation::Cw180 {
                [0, 150, 200, 250]
            } else {
                [0, 0, 200, 400]
            };
            assert_eq!(r, want, "{rot:?}");
        }
        // A quarter turn clockwise puts the canvas's top-left at the output's top-right.
        let v = View::fit([400, 200], [200, 400], Rotation::Cw90);
        assert_eq!(v.apply(Vec2::ZERO), Vec2::new(200.0, 0.0));
    }

    #[test]
    fn bad_rotations_are_input_errors() {
        assert!(Rotation::from_degrees(45).is_err());
        assert_eq!(Rotation::from_degrees(270).unwrap(), Rotation::Cw270);
    }
}
