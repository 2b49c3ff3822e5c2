//! Animated GIF output: what a motion comic shares on the web. `render --gif` and the
//! `play --sink gif:` sink quantise alike ([`quantised_frame`]) and time alike
//! ([`delay_cs`]), so the two files of one scene look and run the same.

use std::io::BufWriter;
use std::path::Path;

use crate::error::InputError;

use super::Pixmap;

/// The NeuQuant sampling factor: 1 looks at every pixel, 30 at one in 30. 10 keeps the
/// colours of a cartoon frame (a few hundred) within a step of their own.
const NEUQUANT_SPEED: i32 = 10;

/// A looping GIF being written frame by frame, so a long animation costs one frame of
/// memory however many it has. It replaces the file atomically
/// ([`crate::atomic_file::Replacement`]): until [`GifWriter::finish`] the old file
/// stays, and a failure leaves it.
pub struct GifWriter {
    encoder: gif::Encoder<BufWriter<crate::atomic_file::Replacement>>,
    size: (u32, u32),
    fps: u32,
    written: u64,
    path: std::path::PathBuf,
}

impl GifWriter {
    /// Starts a GIF of `width` x `height` frames at `fps` frames per second at `path`.
    pub fn create(path: &Path, width: u32, height: u32, fps: u32) -> anyhow::Result<GifWriter> {
        let (w16, h16) = gif_size(path, width, height)?;
        let file = crate::atomic_file::Replacement::create(path)
            .map_err(|e| InputError::file(path, format!("cannot create: {e}")))?;
        let mut encoder = gif::Encoder::new(BufWriter::new(file), w16, h16, &[])?;
        encoder.set_repeat(gif::Repeat::Infinite)?;
        Ok(GifWriter {
            encoder,
            size: (width, height),
            fps,
            written: 0,
            path: path.to_path_buf(),
        })
    }

    /// Adds the next frame (each shown for one frame time as [`delay_cs`] rounds it).
    /// Colours are quantised per frame ([`quantised_frame`]); pixels below half alpha
    /// become transparent, the rest opaque (GIF has one bit of alpha).
    pub fn add(&mut self, f: &Pixmap) -> anyhow::Result<()> {
        let (w, h) = self.size;
        anyhow::ensure!(
            (f.width(), f.height()) == (w, h),
            "GIF frames must all be {w} x {h}"
        );
        let mut rgba = f.to_straight();
        for px in rgba.chunks_exact_mut(4) {
            px[3] = if px[3] >= 128 { 255 } else { 0 };
        }
        let mut frame = quantised_frame(w as u16, h as u16, &mut rgba);
        frame.delay = delay_cs(self.written, self.written + 1, self.fps);
        frame.dispose = gif::DisposalMethod::Background;
        self.encoder.write_frame(&frame)?;
        self.written += 1;
        Ok(())
    }

    /// Ends the GIF and puts it in place of the old file.
    pub fn finish(self) -> anyhow::Result<()> {
        let path = self.path;
        let cannot = |e: std::io::Error| InputError::file(&path, format!("cannot write: {e}"));
        let buffered = self.encoder.into_inner().map_err(cannot)?;
        let file = buffered.into_inner().map_err(|e| cannot(e.into_error()))?;
        file.commit().map_err(cannot)?;
        Ok(())
    }
}

/// Writes `frames` (all one size) as a looping GIF at `fps` frames per second, as
/// [`GifWriter`] does.
pub fn write_gif(path: &Path, frames: &[&Pixmap], fps: u32) -> anyhow::Result<()> {
    let Some(first) = frames.first() else {
        anyhow::bail!("no frames to write");
    };
    let mut gif = GifWriter::create(path, first.width(), first.height(), fps)?;
    for f in frames {
        gif.add(f)?;
    }
    gif.finish()
}

/// The size as GIF fields, or an error naming `path` when a side exceeds 65535.
pub fn gif_size(path: &Path, w: u32, h: u32) -> Result<(u16, u16), InputError> {
    match (u16::try_from(w), u16::try_from(h)) {
        (Ok(w16), Ok(h16)) => Ok((w16, h16)),
        _ => Err(InputError::file(
            path,
            format!("{w} x {h} is too large for a GIF (65535 a side)"),
        )),
    }
}

/// One GIF image of straight RGBA pixels with its own palette of up to 256 colours chosen
/// by NeuQuant (a frame of a few hundred colours keeps nearly all of them; a fixed colour
/// cube would turn a blue robot purple and teal). `rgba` is used as scratch.
pub fn quantised_frame(w: u16, h: u16, rgba: &mut [u8]) -> gif::Frame<'static> {
    gif::Frame::from_rgba_speed(w, h, rgba, NEUQUANT_SPEED)
}

/// The delay in hundredths of a second of a GIF image shown from clock frame `start` to
/// clock frame `end` at `fps`: each end is rounded to the nearest hundredth and the delay is
/// the difference, so the rounding never accumulates (30 fps alternates 3, 3, 4: 33.3 ms on
/// average). At least 1, since browsers show a delay of 0 as 10.
pub fn delay_cs(start: u64, end: u64, fps: u32) -> u16 {
    let at = |n: u64| (n * 100 + u64::from(fps) / 2) / u64::from(fps.max(1));
    u16::try_from(at(end).saturating_sub(at(start)))
        .unwrap_or(u16::MAX)
        .max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_at_30_fps_alternate_and_average_a_thirtieth() {
        let delays: Vec<u16> = (0..30).map(|i| delay_cs(i, i + 1, 30)).collect();
        assert!(delays.iter().all(|&d| d == 3 || d == 4), "{delays:?}");
        assert_eq!(delays.iter().map(|&d| u32::from(d)).sum::<u32>(), 100);
        // A frame shown for three deadlines (two repeats) lasts a tenth of a second.
        assert_eq!(delay_cs(30, 33, 30), 10);
        assert_eq!(
            delay_cs(0, 1, 12) + delay_cs(1, 2, 12) + delay_cs(2, 3, 12),
            25
        );
    }
}
