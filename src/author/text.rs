//! Text on the editor's window: the DejaVu Sans font embedded in the binary (no system
//! fonts), its printable ASCII glyphs rasterised once into an atlas at start-up, then
//! blended into the 0RGB window buffer each frame without allocating. Values are formatted
//! into a fixed [`Line`] buffer for the same reason.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};

/// DejaVu Sans (Bitstream Vera license, see assets/fonts/DejaVuSans-LICENSE.txt).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

const FIRST: u8 = b' ';
const LAST: u8 = b'~';

/// One glyph's coverage in the atlas and how to place it.
#[derive(Clone, Copy, Debug, Default)]
struct Glyph {
    /// Offset of the coverage box from the pen position on the baseline.
    left: i32,
    top: i32,
    width: usize,
    height: usize,
    /// Where its coverage starts in the atlas.
    start: usize,
    /// How far the pen moves.
    advance: f32,
}

/// The printable ASCII glyphs of the embedded font at one size.
#[derive(Debug)]
pub struct GlyphAtlas {
    glyphs: Vec<Glyph>,
    coverage: Vec<u8>,
    ascent: f32,
    line_height: i32,
}

impl GlyphAtlas {
    /// Rasterises the glyphs at `px` pixels per em.
    pub fn new(px: f32) -> Self {
        let font = FontRef::try_from_slice(FONT).expect("the embedded font is a valid TTF");
        let scaled = font.as_scaled(PxScale::from(px));
        let mut glyphs = Vec::new();
        let mut coverage = Vec::new();
        for c in FIRST..=LAST {
            let id = font.glyph_id(c as char);
            let glyph = id.with_scale_and_position(px, ab_glyph::point(0.0, 0.0));
            let advance = scaled.h_advance(id);
            let Some(outline) = font.outline_glyph(glyph) else {
                glyphs.push(Glyph {
                    advance,
                    start: coverage.len(),
                    ..Glyph::default()
                });
                continue;
            };
            let b = outline.px_bounds();
            let (width, height) = (b.width() as usize, b.height() as usize);
            let start = coverage.len();
            coverage.resize(start + width * height, 0);
            outline.draw(|x, y, c| {
                let (x, y) = (x as usize, y as usize);
                if x < width && y < height {
                    coverage[start + y * width + x] = (c.clamp(0.0, 1.0) * 255.0) as u8;
                }
            });
            glyphs.push(Glyph {
                left: b.min.x as i32,
                top: b.min.y as i32,
                width,
                height,
                start,
                advance,
            });
        }
        GlyphAtlas {
            glyphs,
            coverage,
            ascent: scaled.ascent(),
            line_height: scaled.height().ceil() as i32 + 2,
        }
    }

    /// Pixels from one line's top to the next one's.
    pub fn line_height(&self) -> i32 {
        self.line_height
    }

    fn glyph(&self, c: char) -> &Glyph {
        let i = if (FIRST as char..=LAST as char).contains(&c) {
            c as usize - FIRST as usize
        } else {
            (b'?' - FIRST) as usize
        };
        &self.glyphs[i]
    }

    /// The width `text` takes.
    pub fn width(&self, text: &str) -> i32 {
        text.chars()
            .map(|c| self.glyph(c).advance)
            .sum::<f32>()
            .ceil() as i32
    }

    /// Draws `text` with its top-left at (x, y) in `rgb` into a 0RGB `buffer` of `width`
    /// pixels a row, clipped to the buffer. Returns the x after the text.
    pub fn draw(
        &self,
        buffer: &mut [u32],
        width: usize,
        x: i32,
        y: i32,
        text: &str,
        rgb: u32,
    ) -> i32 {
        let height = (buffer.len() / width.max(1)) as i32;
        let baseline = y + self.ascent.round() as i32;
        let mut pen = x as f32;
        for c in text.chars() {
            let g = *self.glyph(c);
            let gx = pen.round() as i32 + g.left;
            let gy = baseline + g.top;
            for row in 0..g.height as i32 {
                let py = gy + row;
                if py < 0 || py >= height {
                    continue;
                }
                for col in 0..g.width as i32 {
                    let px = gx + col;
                    if px < 0 || px >= width as i32 {
                        continue;
                    }
                    let a = self.coverage[g.start + row as usize * g.width + col as usize] as u32;
                    if a > 0 {
                        let o = &mut buffer[py as usize * width + px as usize];
                        *o = blend(*o, rgb, a);
                    }
                }
            }
            pen += g.advance;
        }
        pen.ceil() as i32
    }
}

/// `over` on `under` (both 0RGB) with coverage `a` (0..=255).
pub fn blend(under: u32, over: u32, a: u32) -> u32 {
    let mix = |shift: u32| {
        let u = (under >> shift) & 0xff;
        let o = (over >> shift) & 0xff;
        ((o * a + u * (255 - a) + 127) / 255) << shift
    };
    mix(16) | mix(8) | mix(0)
}

/// A line of text formatted without allocating (`write!` into it; what does not fit is
/// cut off).
#[derive(Clone, Copy)]
pub struct Line {
    bytes: [u8; 160],
    len: usize,
}

impl Default for Line {
    fn default() -> Self {
        Line {
            bytes: [0; 160],
            len: 0,
        }
    }
}

impl std::fmt::Debug for Line {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.debug_tuple("Line").field(&self.as_str()).finish()
    }
}

impl Line {
    /// The text written so far.
    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.bytes[..self.len]).unwrap_or("")
    }

    /// Empties the line.
    pub fn clear(&mut self) {
        self.len = 0;
    }
}

impl std::fmt::Write for Line {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        for c in s.chars() {
            let mut utf8 = [0; 4];
            let bytes = c.encode_utf8(&mut utf8).as_bytes();
            if self.len + bytes.len() > self.bytes.len() {
                break;
            }
            self.bytes[self.len..self.len + bytes.len()].copy_from_slice(bytes);
            self.len += bytes.len();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fmt::Write as _;

    #[test]
    fn text_is_drawn_where_asked_and_nowhere_else() {
        let atlas = GlyphAtlas::new(16.0);
        let (w, h) = (120usize, 30usize);
        let mut buffer = vec![0u32; w * h];
        let end = atlas.draw(&mut buffer, w, 10, 5, "Hi 42", 0x00ff_ffff);
        assert_eq!(end, 10 + atlas.width("Hi 42"));
        let lit: Vec<(usize, usize)> = (0..w * h)
            .filter(|&i| buffer[i] != 0)
            .map(|i| (i % w, i / w))
            .collect();
        assert!(lit.len() > 40, "{} pixels lit", lit.len());
        assert!(lit.iter().all(|&(x, y)| (10..end as usize + 1).contains(&x)
            && (5..5 + atlas.line_height() as usize).contains(&y)));
        // Clipped at the edges, never out of bounds.
        atlas.draw(&mut buffer, w, -5, -8, "clipped", 0x00ff_0000);
        atlas.draw(&mut buffer, w, 100, 25, "clipped", 0x00ff_0000);
    }

    #[test]
    fn a_line_formats_without_growing_past_its_buffer() {
        let mut line = Line::default();
        write!(line, "amplitude {:.1} deg", 8.0).unwrap();
        assert_eq!(line.as_str(), "amplitude 8.0 deg");
        line.clear();
        for _ in 0..100 {
            let _ = write!(line, "abc");
        }
        assert_eq!(line.as_str().len(), 160);
    }
}
