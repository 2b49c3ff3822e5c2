//! The editor's drawing primitives over the window's 0RGB buffer: rectangles, frames,
//! lines, handles and text, all clipped to the buffer, none allocating.

use glam::Vec2;

use super::text::{GlyphAtlas, blend};

/// The window buffer with drawing primitives (clipped).
pub struct Canvas<'a> {
    /// 0RGB pixels, row by row.
    pub buffer: &'a mut [u32],
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

impl Canvas<'_> {
    /// Fills a rectangle (`x0..x1`, `y0..y1`).
    pub fn fill(&mut self, x0: i32, y0: i32, x1: i32, y1: i32, rgb: u32) {
        let (x0, x1) = (x0.max(0) as usize, (x1.max(0) as usize).min(self.width));
        let (y0, y1) = (y0.max(0) as usize, (y1.max(0) as usize).min(self.height));
        for y in y0..y1 {
            if x0 < x1 {
                self.buffer[y * self.width + x0..y * self.width + x1].fill(rgb);
            }
        }
    }

    /// Darkens a rectangle (alpha 0..=255 of black over it), for text to stand out.
    pub fn shade(&mut self, x0: i32, y0: i32, x1: i32, y1: i32, alpha: u32) {
        let (x0, x1) = (x0.max(0) as usize, (x1.max(0) as usize).min(self.width));
        let (y0, y1) = (y0.max(0) as usize, (y1.max(0) as usize).min(self.height));
        for y in y0..y1 {
            for p in &mut self.buffer[y * self.width + x0..y * self.width + x1.max(x0)] {
                *p = blend(*p, 0, alpha);
            }
        }
    }

    /// A one-pixel frame inside the rectangle from `a` to `b`.
    pub fn outline(&mut self, a: Vec2, b: Vec2, rgb: u32) {
        let (x0, y0, x1, y1) = (a.x as i32, a.y as i32, b.x as i32, b.y as i32);
        self.fill(x0, y0, x1, y0 + 1, rgb);
        self.fill(x0, y1 - 1, x1, y1, rgb);
        self.fill(x0, y0, x0 + 1, y1, rgb);
        self.fill(x1 - 1, y0, x1, y1, rgb);
    }

    /// A pivot's handle: a ring and a cross.
    pub fn handle(&mut self, at: Vec2, rgb: u32) {
        let (cx, cy) = (at.x.round() as i32, at.y.round() as i32);
        for dy in -7i32..=7 {
            for dx in -7i32..=7 {
                let d2 = dx * dx + dy * dy;
                if (30..=49).contains(&d2) || (dx == 0 || dy == 0) && d2 <= 16 {
                    self.fill(cx + dx, cy + dy, cx + dx + 1, cy + dy + 1, rgb);
                }
            }
        }
    }

    /// Draws `text` with its top-left at (x, y); returns the x after it.
    pub fn text(&mut self, atlas: &GlyphAtlas, x: i32, y: i32, text: &str, rgb: u32) -> i32 {
        atlas.draw(self.buffer, self.width, x, y, text, rgb)
    }

    /// A one-pixel line from `a` to `b`.
    pub fn line(&mut self, a: Vec2, b: Vec2, rgb: u32) {
        if !(a.is_finite() && b.is_finite()) {
            return;
        }
        let steps = (b - a).abs().max_element().ceil().clamp(1.0, 4096.0) as i32;
        for k in 0..=steps {
            let q = a.lerp(b, k as f32 / steps as f32);
            let (x, y) = (q.x.round() as i32, q.y.round() as i32);
            self.fill(x, y, x + 1, y + 1, rgb);
        }
    }

    /// A joint's handle: a filled square with a dark rim, `r` pixels from its centre.
    pub fn knob(&mut self, at: Vec2, r: i32, rgb: u32) {
        let (cx, cy) = (at.x.round() as i32, at.y.round() as i32);
        self.fill(cx - r - 1, cy - r - 1, cx + r + 2, cy + r + 2, 0);
        self.fill(cx - r, cy - r, cx + r + 1, cy + r + 1, rgb);
    }
}
