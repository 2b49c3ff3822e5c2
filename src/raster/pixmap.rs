use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::InputError;

/// An owned premultiplied RGBA8 picture, row-major, 4 bytes per pixel.
///
/// Premultiplied so that compositing (`dst = src + dst * (1 - src.a)`) and bilinear
/// filtering are plain weighted sums.
///
/// Every picture carries an edit [`stamp`](Self::stamp) that changes whenever its pixels
/// may change, so a renderer that reuses output buffers can tell that a buffer still holds
/// exactly what it drew there and redraw only what moved.
#[derive(Clone, Debug)]
pub struct Pixmap {
    width: u32,
    height: u32,
    data: Vec<u8>,
    stamp: u64,
}

/// The source of edit stamps: each mutable access takes the next value, so two pictures
/// share a stamp only when one is an unedited clone of the other (same pixels).
static NEXT_STAMP: AtomicU64 = AtomicU64::new(1);

fn next_stamp() -> u64 {
    NEXT_STAMP.fetch_add(1, Ordering::Relaxed)
}

/// Pictures are equal when their sizes and pixels are (the edit stamp is bookkeeping).
impl PartialEq for Pixmap {
    fn eq(&self, other: &Self) -> bool {
        (self.width, self.height) == (other.width, other.height) && self.data == other.data
    }
}

impl Eq for Pixmap {}

impl Pixmap {
    /// Where picture `other` sits on this one when their bottom centres meet, floored to
    /// whole pixels: how every pose of a character stands on its first (preparation, the
    /// rig `new` writes and the rig the editor's J shows all place pose B this one way).
    pub fn bottom_centre_origin_of(&self, other: &Pixmap) -> glam::Vec2 {
        glam::Vec2::new(
            (self.width() as f32 - other.width() as f32) * 0.5,
            self.height() as f32 - other.height() as f32,
        )
        .floor()
    }

    /// A fully transparent picture of the given size.
    pub fn new(width: u32, height: u32) -> Self {
        Pixmap {
            width,
            height,
            data: vec![0; width as usize * height as usize * 4],
            stamp: next_stamp(),
        }
    }

    /// Wraps premultiplied RGBA8 bytes; `None` if the length does not match the size.
    pub fn from_premultiplied(width: u32, height: u32, data: Vec<u8>) -> Option<Self> {
        (data.len() == width as usize * height as usize * 4).then(|| Pixmap {
            width,
            height,
            data,
            stamp: next_stamp(),
        })
    }

    /// Converts straight (non-premultiplied) RGBA8 bytes, as decoded from a file.
    pub fn from_straight(width: u32, height: u32, mut data: Vec<u8>) -> Option<Self> {
        if data.len() != width as usize * height as usize * 4 {
            return None;
        }
        for px in data.chunks_exact_mut(4) {
            let a = px[3] as u32;
            for c in &mut px[..3] {
                *c = mul_div_255(*c as u32, a);
            }
        }
        Some(Pixmap {
            width,
            height,
            data,
            stamp: next_stamp(),
        })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The premultiplied bytes, row-major.
    pub fn data(&self) -> &[u8] {
        &self.data
    }

    /// The premultiplied bytes, mutable, for renderers that draw in place. Gives the
    /// picture a new [`stamp`](Self::stamp).
    pub fn data_mut(&mut self) -> &mut [u8] {
        self.stamp = next_stamp();
        &mut self.data
    }

    /// Identifies the pixels' current state: it changes with every mutable access, and is
    /// copied by `clone`, so an unchanged stamp means unchanged pixels.
    pub fn stamp(&self) -> u64 {
        self.stamp
    }

    /// The premultiplied pixel at (x, y); panics outside the picture (a caller bug).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 4] {
        let i = (y as usize * self.width as usize + x as usize) * 4;
        [
            self.data[i],
            self.data[i + 1],
            self.data[i + 2],
            self.data[i + 3],
        ]
    }

    /// Alpha of the pixel at (x, y).
    pub fn alpha(&self, x: u32, y: u32) -> u8 {
        self.data[(y as usize * self.width as usize + x as usize) * 4 + 3]
    }

    /// Sets every pixel of the rectangle `[x0, y0, x1, y1)` to the premultiplied value `px`
    /// (replacing, not compositing): backgrounds, test patterns and test figures. The
    /// rectangle is clipped to the picture.
    pub fn fill_rect(&mut self, rect: [u32; 4], px: [u8; 4]) {
        let [x0, y0, x1, y1] = rect;
        let (x1, y1) = (x1.min(self.width), y1.min(self.height));
        if x1 <= x0 {
            return;
        }
        let w = self.width as usize;
        for y in y0 as usize..y1 as usize {
            let row = &mut self.data[(y * w + x0 as usize) * 4..(y * w + x1 as usize) * 4];
            for p in row.chunks_exact_mut(4) {
                p.copy_from_slice(&px);
            }
        }
    }

    /// Makes every pixel transparent, keeping the allocation (for reuse per frame).
    pub fn clear(&mut self) {
        self.data_mut().fill(0);
    }

    /// Straight (non-premultiplied) RGBA8 bytes, as written to files.
    pub fn to_straight(&self) -> Vec<u8> {
        let mut out = self.data.clone();
        for px in out.chunks_exact_mut(4) {
            let a = px[3] as u32;
            if a != 0 && a != 255 {
                for c in &mut px[..3] {
                    *c = ((*c as u32 * 255 + a / 2) / a).min(255) as u8;
                }
            }
        }
        out
    }

    /// The picture as the bytes of an RGBA PNG (straight alpha), for a writer that puts
    /// them in place itself (atomically); `path` names the file in an error.
    pub fn encode_png(&self, path: &Path) -> anyhow::Result<Vec<u8>> {
        let straight = self.to_straight();
        let mut bytes = Vec::new();
        image::ImageEncoder::write_image(
            image::codecs::png::PngEncoder::new(&mut bytes),
            &straight,
            self.width,
            self.height,
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|e| InputError::file(path, format!("cannot encode PNG: {e}")))?;
        Ok(bytes)
    }

    /// Writes the picture as an RGBA PNG (straight alpha).
    pub fn save_png(&self, path: &Path) -> anyhow::Result<()> {
        let straight = self.to_straight();
        image::save_buffer_with_format(
            path,
            &straight,
            self.width,
            self.height,
            image::ExtendedColorType::Rgba8,
            image::ImageFormat::Png,
        )
        .map_err(|e| InputError::file(path, format!("cannot write PNG: {e}")))?;
        Ok(())
    }
}

/// `c * a / 255`, rounded to nearest: the exact premultiplication of one channel.
pub(crate) fn mul_div_255(c: u32, a: u32) -> u8 {
    let t = c * a + 128;
    ((t + (t >> 8)) >> 8) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mul_div_255_is_exact_rounding() {
        for c in 0..=255u32 {
            for a in 0..=255u32 {
                let want = ((c * a) as f64 / 255.0).round() as u8;
                assert_eq!(mul_div_255(c, a), want, "c={c} a={a}");
            }
        }
    }

    #[test]
    fn straight_round_trip_keeps_opaque_and_transparent_pixels() {
        let data = vec![10, 20, 30, 255, 0, 0, 0, 0, 200, 100, 50, 128];
        let p = Pixmap::from_straight(3, 1, data.clone()).unwrap();
        let back = p.to_straight();
        assert_eq!(&back[..8], &data[..8]);
        for (b, d) in back[8..].iter().zip(&data[8..]) {
            assert!((*b as i32 - *d as i32).abs() <= 1);
        }
    }
}
