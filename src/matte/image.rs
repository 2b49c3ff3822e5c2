//! The working form of a picture for matting: opaque RGB as `f32` in 0..=255, and the
//! rectangle a user draws around the subject.

use crate::error::InputError;
use crate::raster::Pixmap;

/// An opaque colour picture, row-major, RGB in 0..=255 as `f32`.
///
/// Every matte stage (level set, GMMs, graph cut, inpainting) does arithmetic on colours, so
/// the bytes are converted once here instead of in every inner loop.
#[derive(Clone, Debug)]
pub struct ColorImage {
    width: usize,
    height: usize,
    rgb: Vec<[f32; 3]>,
}

impl ColorImage {
    /// Wraps row-major RGB colours; `None` if the length does not match the size.
    pub fn new(width: usize, height: usize, rgb: Vec<[f32; 3]>) -> Option<Self> {
        (rgb.len() == width * height && width > 0 && height > 0).then_some(ColorImage {
            width,
            height,
            rgb,
        })
    }

    /// The colours of a picture. Transparent pixels count as black: a picture that needs a
    /// matte has no alpha to begin with.
    pub fn from_pixmap(picture: &Pixmap) -> Self {
        let rgb = picture
            .data()
            .chunks_exact(4)
            .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
            .collect();
        ColorImage {
            width: picture.width() as usize,
            height: picture.height() as usize,
            rgb,
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// All colours, row-major.
    pub fn pixels(&self) -> &[[f32; 3]] {
        &self.rgb
    }

    /// Mutable colours, row-major (the inpainter fills holes in place).
    pub fn pixels_mut(&mut self) -> &mut [[f32; 3]] {
        &mut self.rgb
    }

    /// The colour at (x, y); panics outside the picture (a caller bug).
    pub fn at(&self, x: usize, y: usize) -> [f32; 3] {
        self.rgb[y * self.width + x]
    }

    /// The crop `rect` shrunk by an integer `factor` with a box filter (the coarse level of a
    /// coarse-to-fine scheme). A partial last block averages the pixels it has.
    pub fn downsample(&self, rect: Rect, factor: usize) -> ColorImage {
        let factor = factor.max(1);
        let (rx, ry, rw, rh) = rect.as_usize();
        let w = rw.div_ceil(factor);
        let h = rh.div_ceil(factor);
        let mut sum = vec![[0.0f32; 4]; w * h];
        for y in 0..rh {
            let row = &self.rgb[(ry + y) * self.width + rx..][..rw];
            let out = &mut sum[(y / factor) * w..][..w];
            for (x, c) in row.iter().enumerate() {
                let s = &mut out[x / factor];
                s[0] += c[0];
                s[1] += c[1];
                s[2] += c[2];
                s[3] += 1.0;
            }
        }
        let rgb = sum
            .into_iter()
            .map(|s| [s[0] / s[3], s[1] / s[3], s[2] / s[3]])
            .collect();
        ColorImage {
            width: w,
            height: h,
            rgb,
        }
    }

    /// Converts back to an opaque [`Pixmap`] (for clean plates and debug overlays).
    pub fn to_pixmap(&self) -> Pixmap {
        let mut data = Vec::with_capacity(self.rgb.len() * 4);
        for c in &self.rgb {
            data.extend_from_slice(&[to_byte(c[0]), to_byte(c[1]), to_byte(c[2]), 255]);
        }
        Pixmap::from_premultiplied(self.width as u32, self.height as u32, data)
            .expect("w*h*4 bytes")
    }
}

/// Rounds and clamps a 0..=255 float channel to a byte.
pub(crate) fn to_byte(v: f32) -> u8 {
    v.round().clamp(0.0, 255.0) as u8
}

/// An axis-aligned rectangle of whole pixels: `x, y` is the top-left corner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// Left edge.
    pub x: u32,
    /// Top edge.
    pub y: u32,
    /// Width (at least 1 once validated).
    pub w: u32,
    /// Height (at least 1 once validated).
    pub h: u32,
}

impl Rect {
    /// The whole picture.
    pub fn whole(width: usize, height: usize) -> Self {
        Rect {
            x: 0,
            y: 0,
            w: width as u32,
            h: height as u32,
        }
    }

    /// The whole picture less a thin frame (1/50 of the shorter side, at least 2 pixels):
    /// what a matte without a rectangle uses, so GrabCut learns the background from the
    /// picture's edges, as it would from a rectangle drawn just inside them.
    pub fn inside_border(width: usize, height: usize) -> Self {
        let border = (width.min(height) / 50).max(2);
        if width <= 2 * border + 2 || height <= 2 * border + 2 {
            return Rect::whole(width, height);
        }
        Rect {
            x: border as u32,
            y: border as u32,
            w: (width - 2 * border) as u32,
            h: (height - 2 * border) as u32,
        }
    }

    /// Parses `x,y,w,h` as given on the command line or in a scene file; `what` names the
    /// flag or key in the error.
    pub fn parse(text: &str, what: &str) -> Result<Self, InputError> {
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let bad = || {
            InputError::value(
                what,
                format!("expected x,y,w,h (four whole numbers), got `{text}`"),
            )
        };
        if parts.len() != 4 {
            return Err(bad());
        }
        let mut v = [0u32; 4];
        for (slot, p) in v.iter_mut().zip(&parts) {
            *slot = p.parse().map_err(|_| bad())?;
        }
        Ok(Rect {
            x: v[0],
            y: v[1],
            w: v[2],
            h: v[3],
        })
    }

    /// Checks that the rectangle is non-empty and inside a `width x height` picture, so the
    /// stages can index without bounds worries. `what` names the flag or key in the error.
    pub fn validate(self, width: usize, height: usize, what: &str) -> Result<Self, InputError> {
        let (x, y, w, h) = self.as_usize();
        if w < 3 || h < 3 {
            return Err(InputError::value(
                what,
                format!("rectangle {w} x {h} is too small (at least 3 x 3 pixels)"),
            ));
        }
        if x + w > width || y + h > height {
            return Err(InputError::value(
                what,
                format!("rectangle {x},{y},{w},{h} reaches outside the {width} x {height} picture"),
            ));
        }
        Ok(self)
    }

    /// Grows the rectangle by `margin` on every side, clipped to a `width x height` picture.
    pub fn grown(self, margin: u32, width: usize, height: usize) -> Self {
        let x0 = self.x.saturating_sub(margin);
        let y0 = self.y.saturating_sub(margin);
        let x1 = (self.x + self.w + margin).min(width as u32);
        let y1 = (self.y + self.h + margin).min(height as u32);
        Rect {
            x: x0,
            y: y0,
            w: x1 - x0,
            h: y1 - y0,
        }
    }

    /// `(x, y, w, h)` as `usize`, for indexing.
    pub fn as_usize(self) -> (usize, usize, usize, usize) {
        (
            self.x as usize,
            self.y as usize,
            self.w as usize,
            self.h as usize,
        )
    }

    /// Whether the pixel (x, y) lies inside.
    pub fn contains(self, x: usize, y: usize) -> bool {
        let (rx, ry, rw, rh) = self.as_usize();
        x >= rx && y >= ry && x < rx + rw && y < ry + rh
    }

    /// Pixel count.
    pub fn area(self) -> usize {
        self.w as usize * self.h as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rect_parses_and_rejects_clearly() {
        let r = Rect::parse("1, 2,30,40", "--rect").unwrap();
        assert_eq!(
            r,
            Rect {
                x: 1,
                y: 2,
                w: 30,
                h: 40
            }
        );
        let e = Rect::parse("1,2,3", "--rect").unwrap_err().to_string();
        assert!(e.contains("--rect") && e.contains("x,y,w,h"), "{e}");
        let e = r.validate(20, 100, "--rect").unwrap_err().to_string();
        assert!(e.contains("outside"), "{e}");
    }

    #[test]
    fn downsample_averages_blocks_including_partial_ones() {
        let rgb = (0..5 * 3).map(|i| [i as f32, 0.0, 0.0]).collect();
        let img = ColorImage::new(5, 3, rgb).unwrap();
        let small = img.downsample(Rect::whole(5, 3), 2);
        assert_eq!((small.width(), small.height()), (3, 2));
        // Block (0,0): pixels 0, 1, 5, 6.
        assert_eq!(small.at(0, 0)[0], 3.0);
        // Block (2,1): pixel 14 alone.
        assert_eq!(small.at(2, 1)[0], 14.0);
    }
}
