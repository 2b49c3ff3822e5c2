//! `gif:FILE`: an animated GIF, one image per deadline, with a fixed 6x7x6 colour cube as
//! the global palette (no per-frame quantiser search, so a frame costs one lookup per pixel).

use std::borrow::Cow;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use crate::error::InputError;
use crate::raster::Pixmap;
use crate::runtime::pool::Frame;

use super::Sink;

const LEVELS: [u32; 3] = [6, 7, 6];

/// Writes frames to an animated GIF.
pub struct GifSink {
    encoder: gif::Encoder<BufWriter<File>>,
    indices: Vec<u8>,
    width: u16,
    height: u16,
    delay_cs: u16,
}

fn palette() -> Vec<u8> {
    let mut p = Vec::with_capacity(256 * 3);
    for r in 0..LEVELS[0] {
        for g in 0..LEVELS[1] {
            for b in 0..LEVELS[2] {
                for (v, l) in [(r, LEVELS[0]), (g, LEVELS[1]), (b, LEVELS[2])] {
                    p.push((v * 255 / (l - 1)) as u8);
                }
            }
        }
    }
    p.resize(256 * 3, 0);
    p
}

/// The palette index of an RGB colour (nearest level per channel).
fn cube_index(r: u8, g: u8, b: u8) -> u8 {
    let q = |v: u8, l: u32| (v as u32 * (l - 1) + 127) / 255;
    (q(r, LEVELS[0]) * LEVELS[1] * LEVELS[2] + q(g, LEVELS[1]) * LEVELS[2] + q(b, LEVELS[2])) as u8
}

/// Maps a premultiplied picture (over black) to palette indices.
fn quantise(p: &Pixmap, out: &mut [u8]) {
    for (px, o) in p.data().chunks_exact(4).zip(out.iter_mut()) {
        *o = cube_index(px[0], px[1], px[2]);
    }
}

impl GifSink {
    /// Creates `path` for frames of `width` x `height` at `fps`.
    pub fn create(path: &Path, width: u32, height: u32, fps: u32) -> Result<Self, InputError> {
        let (Ok(w), Ok(h)) = (u16::try_from(width), u16::try_from(height)) else {
            return Err(InputError::value(
                "--size",
                format!("{width}x{height} is too large for a GIF (65535 pixels a side at most)"),
            ));
        };
        let file = File::create(path)
            .map_err(|e| InputError::file(path, format!("cannot create: {e}")))?;
        let mut encoder = gif::Encoder::new(BufWriter::new(file), w, h, &palette())
            .map_err(|e| InputError::file(path, format!("cannot start the GIF: {e}")))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| InputError::file(path, format!("cannot write: {e}")))?;
        Ok(GifSink {
            encoder,
            indices: vec![0; width as usize * height as usize],
            width: w,
            height: h,
            delay_cs: (100 / fps.max(1)).max(1) as u16,
        })
    }
}

impl Sink for GifSink {
    fn present(&mut self, frame: &Frame, _fresh: bool) -> anyhow::Result<()> {
        quantise(&frame.pixmap, &mut self.indices);
        let image = gif::Frame {
            width: self.width,
            height: self.height,
            delay: self.delay_cs,
            buffer: Cow::Borrowed(&self.indices),
            ..gif::Frame::default()
        };
        self.encoder.write_frame(&image)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_maps_primaries_onto_their_palette_entries() {
        let pal = palette();
        for rgb in [
            [0u8, 0, 0],
            [255, 255, 255],
            [255, 0, 0],
            [0, 255, 0],
            [0, 0, 255],
        ] {
            let i = cube_index(rgb[0], rgb[1], rgb[2]) as usize;
            assert_eq!(&pal[i * 3..i * 3 + 3], &rgb);
        }
    }
}
