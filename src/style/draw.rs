//! Drawing the style player's picture: the figure as an orthographic 3D stick skeleton seen by
//! a slowly orbiting camera, and the style pad (training style values as dots, the current
//! value as a cross). Pixels in, pixels out: no window, no clock, no allocation per frame.

use nalgebra::Vector3;

use crate::raster::Pixmap;
use crate::raster::text::{Anchor, draw_label};

/// An opaque colour as `[r, g, b]`.
pub type Rgb = [u8; 3];

/// Background of the figure area.
pub const BACKGROUND: Rgb = [24, 26, 32];
const GROUND: Rgb = [60, 64, 74];
const BONE: Rgb = [225, 228, 235];
const JOINT: Rgb = [255, 190, 70];
const PAD: Rgb = [8, 8, 10];
const PAD_BORDER: Rgb = [120, 120, 130];
const DOT: Rgb = [200, 200, 200];
const CURSOR: Rgb = [255, 70, 60];
const PAD_TEXT: Rgb = [150, 152, 165];

/// Fills the whole pixmap with one opaque colour.
pub fn fill(p: &mut Pixmap, c: Rgb) {
    for px in p.data_mut().chunks_exact_mut(4) {
        px.copy_from_slice(&[c[0], c[1], c[2], 255]);
    }
}

/// Sets one pixel if it is inside the pixmap.
pub fn plot(p: &mut Pixmap, x: i32, y: i32, c: Rgb) {
    let (w, h) = (p.width() as i32, p.height() as i32);
    if x >= 0 && y >= 0 && x < w && y < h {
        let i = 4 * (y as usize * w as usize + x as usize);
        p.data_mut()[i..i + 4].copy_from_slice(&[c[0], c[1], c[2], 255]);
    }
}

/// A filled square of side `2 r + 1` centred on (x, y).
pub fn dot(p: &mut Pixmap, x: i32, y: i32, r: i32, c: Rgb) {
    for dy in -r..=r {
        for dx in -r..=r {
            plot(p, x + dx, y + dy, c);
        }
    }
}

/// A line `2 r + 1` pixels thick from `a` to `b` (Bresenham, with a square brush).
pub fn line(p: &mut Pixmap, a: (i32, i32), b: (i32, i32), r: i32, c: Rgb) {
    let (mut x, mut y) = a;
    let (dx, dy) = ((b.0 - x).abs(), -(b.1 - y).abs());
    let (sx, sy) = (if x < b.0 { 1 } else { -1 }, if y < b.1 { 1 } else { -1 });
    let mut err = dx + dy;
    // Bounded so that absurd coordinates cannot loop for long.
    for _ in 0..=(dx - dy).min(1 << 14) {
        dot(p, x, y, r, c);
        if (x, y) == b {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// Orthographic camera orbiting the vertical axis: world (x, y, z) to pixels.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    /// Orbit angle in radians.
    pub angle: f64,
    /// Pixels per file unit.
    pub scale: f64,
    /// Pixel of the world origin (the ground under the root).
    pub origin: (f64, f64),
}

impl Camera {
    /// The pixel a world point lands on.
    pub fn project(&self, p: &Vector3<f64>) -> (i32, i32) {
        let (s, c) = self.angle.sin_cos();
        let x = c * p.x + s * p.z;
        (
            (self.origin.0 + self.scale * x).round() as i32,
            (self.origin.1 - self.scale * p.y).round() as i32,
        )
    }
}

/// Draws a stick figure: bones from each joint to its parent and to its End Sites.
pub fn figure(
    p: &mut Pixmap,
    camera: &Camera,
    parents: impl Iterator<Item = Option<usize>>,
    joints: &[Vector3<f64>],
    tips: &[(usize, Vector3<f64>)],
) {
    let thick = ((p.height() as f64 / 300.0).round() as i32).max(1);
    let ground_y = camera.origin.1.round() as i32;
    let half = (camera.scale * 40.0).min(p.width() as f64) as i32;
    let gx = camera.origin.0.round() as i32;
    line(p, (gx - half, ground_y), (gx + half, ground_y), 0, GROUND);
    for (j, parent) in parents.enumerate() {
        if let Some(q) = parent {
            line(
                p,
                camera.project(&joints[q]),
                camera.project(&joints[j]),
                thick,
                BONE,
            );
        }
    }
    for (j, tip) in tips {
        line(
            p,
            camera.project(&joints[*j]),
            camera.project(tip),
            thick,
            BONE,
        );
    }
    for q in joints {
        let (x, y) = camera.project(q);
        dot(p, x, y, thick + 1, JOINT);
    }
}

/// Where the style pad sits on the picture and which style values its edges stand for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PadLayout {
    /// Left edge in pixels.
    pub x0: u32,
    /// Top edge in pixels.
    pub y0: u32,
    /// Side length in pixels.
    pub side: u32,
    /// Style range across (first style dimension), left to right.
    pub across: (f64, f64),
    /// Style range up (second style dimension), bottom to top; `None` for one dimension.
    pub up: Option<(f64, f64)>,
}

impl PadLayout {
    /// A pad in the bottom-left corner of a `size` picture for the given training ranges
    /// (widened by 10% on each side so the training dots do not touch the edges).
    pub fn new(size: (u32, u32), ranges: &[(f64, f64)]) -> Self {
        let side = (size.0.min(size.1) / 3).max(16);
        let margin = (side / 12).max(4);
        let widen = |(a, b): (f64, f64)| {
            let pad = 0.1 * (b - a).max(1e-9);
            (a - pad, b + pad)
        };
        PadLayout {
            x0: margin,
            y0: size.1.saturating_sub(side + margin),
            side,
            across: widen(ranges.first().copied().unwrap_or((0.0, 1.0))),
            up: ranges.get(1).copied().map(widen),
        }
    }

    /// Whether pixel (x, y) is inside the pad.
    pub fn contains(&self, x: f32, y: f32) -> bool {
        let (x0, y0, s) = (self.x0 as f32, self.y0 as f32, self.side as f32);
        x >= x0 && y >= y0 && x < x0 + s && y < y0 + s
    }

    /// The style values (first two dimensions) at pixel (x, y), clamped to the pad.
    pub fn to_style(&self, x: f32, y: f32) -> [f64; 2] {
        let s = self.side.max(1) as f64;
        let u = ((x as f64 - self.x0 as f64) / s).clamp(0.0, 1.0);
        let v = 1.0 - ((y as f64 - self.y0 as f64) / s).clamp(0.0, 1.0);
        let (a0, a1) = self.across;
        let up = self.up.map_or(0.0, |(b0, b1)| b0 + v * (b1 - b0));
        [a0 + u * (a1 - a0), up]
    }

    /// The pixel of a style value (first two dimensions; one dimension sits mid-height).
    pub fn to_pixel(&self, theta: &[f64]) -> (i32, i32) {
        let s = self.side as f64;
        let (a0, a1) = self.across;
        let u = (theta[0] - a0) / (a1 - a0);
        let v = match (self.up, theta.get(1)) {
            (Some((b0, b1)), Some(t)) => (t - b0) / (b1 - b0),
            _ => 0.5,
        };
        (
            (self.x0 as f64 + u * s).round() as i32,
            (self.y0 as f64 + (1.0 - v) * s).round() as i32,
        )
    }

    /// Draws the empty pad with the training style values as dots (`styles` frame-major
    /// with `s` values each) and its axes' names, units and ranges (`axes`: the first two
    /// style dimensions as `(name, unit)`); done once, then copied every frame with
    /// [`PadLayout::blit`].
    pub fn background(&self, styles: &[f64], s: usize, axes: &[(&str, &str)]) -> Pixmap {
        let mut p = Pixmap::new(self.side, self.side);
        fill(&mut p, PAD);
        let me = PadLayout {
            x0: 0,
            y0: 0,
            ..*self
        };
        for row in styles.chunks_exact(s.max(1)) {
            let (x, y) = me.to_pixel(row);
            plot(&mut p, x, y, DOT);
        }
        let e = self.side as i32 - 1;
        for (a, b) in [
            ((0, 0), (e, 0)),
            ((e, 0), (e, e)),
            ((e, e), (0, e)),
            ((0, e), (0, 0)),
        ] {
            line(&mut p, a, b, 0, PAD_BORDER);
        }
        self.label_axes(&mut p, axes);
        p
    }

    /// Writes the axes' names, units and ranges into the pad picture `p`: the across axis
    /// bottom right ("height (file units) ->", its range above), the up axis top left.
    fn label_axes(&self, p: &mut Pixmap, axes: &[(&str, &str)]) {
        let size = (self.side as f64 / 17.0).clamp(9.0, 15.0);
        let inset = (size / 3.0).round() as i32 + 1;
        let e = self.side as i32 - 1;
        let range = |(a, b): (f64, f64)| format!("{a:.0} to {b:.0}");
        // A label that cannot be drawn (a broken embedded font) leaves the pad unlabelled.
        if let Some((name, unit)) = axes.first() {
            let lines = [range(self.across), format!("{name} ({unit}) \u{2192}")];
            let lines: Vec<&str> = lines.iter().map(String::as_str).collect();
            let _ = draw_label(
                p,
                &lines,
                (e - inset, e - inset),
                size,
                [PAD_TEXT, PAD],
                Anchor::BottomRight,
            );
        }
        if let (Some((name, unit)), Some(up)) = (axes.get(1), self.up) {
            let lines = [format!("\u{2191} {name} ({unit})"), range(up)];
            let lines: Vec<&str> = lines.iter().map(String::as_str).collect();
            let _ = draw_label(
                p,
                &lines,
                (inset, inset),
                size,
                [PAD_TEXT, PAD],
                Anchor::TopLeft,
            );
        }
    }

    /// Copies a pad background into the picture and marks the current style value.
    pub fn blit(&self, background: &Pixmap, out: &mut Pixmap, theta: &[f64]) {
        let w = out.width() as usize;
        let side = background.width() as usize;
        let rows = (out.height() as usize)
            .saturating_sub(self.y0 as usize)
            .min(side);
        let cols = w.saturating_sub(self.x0 as usize).min(side);
        for r in 0..rows {
            let src = &background.data()[4 * r * side..4 * (r * side + cols)];
            let at = 4 * ((self.y0 as usize + r) * w + self.x0 as usize);
            out.data_mut()[at..at + 4 * cols].copy_from_slice(src);
        }
        let (x, y) = self.to_pixel(theta);
        let k = (self.side as i32 / 30).max(3);
        line(out, (x - k, y), (x + k, y), 0, CURSOR);
        line(out, (x, y - k), (x, y + k), 0, CURSOR);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pad_maps_pixels_to_style_values_and_back() {
        let pad = PadLayout::new((900, 600), &[(10.0, 20.0), (100.0, 200.0)]);
        assert_eq!(pad.side, 200);
        let theta = pad.to_style(pad.x0 as f32 + 50.0, pad.y0 as f32 + 150.0);
        let back = pad.to_pixel(&theta);
        assert_eq!(back, (pad.x0 as i32 + 50, pad.y0 as i32 + 150));
        assert!(pad.contains(pad.x0 as f32 + 1.0, pad.y0 as f32 + 1.0));
        assert!(!pad.contains(pad.x0 as f32 + 201.0, pad.y0 as f32));
    }

    #[test]
    fn a_line_touches_both_ends_and_stays_inside() {
        let mut p = Pixmap::new(20, 10);
        line(&mut p, (-5, 2), (30, 8), 0, [255, 0, 0]);
        line(&mut p, (1, 1), (18, 1), 0, [0, 255, 0]);
        assert_eq!(p.pixel(1, 1), [0, 255, 0, 255]);
        assert_eq!(p.pixel(18, 1), [0, 255, 0, 255]);
    }
}
