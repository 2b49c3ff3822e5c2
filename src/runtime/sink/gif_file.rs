//! `gif:FILE`: an animated GIF of what played. Each fresh frame becomes one image with its
//! own palette, quantised as `render --gif` does (NeuQuant, so colours stay true), and shown
//! until the next fresh frame: a repeat (a miss, a pause) lengthens the image instead of
//! adding one, and delays are rounded without drift (30 fps: 3, 3, 4 cs, 33.3 ms on
//! average). Quantising takes longer than a frame period, so it runs on a thread of its
//! own; the display loop only copies the frame into a recycled buffer.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use crate::error::InputError;
use crate::raster::{delay_cs, gif_size, quantised_frame};
use crate::runtime::pool::Frame;

use super::Sink;

/// Frames waiting for the encoder at most; beyond that `present` waits for it.
const QUEUE: usize = 8;

/// A frame's straight opaque RGBA and how long it shows, for the encoder thread.
struct Image {
    rgba: Vec<u8>,
    delay_cs: u16,
}

/// Writes frames to an animated GIF.
pub struct GifSink {
    fps: u32,
    /// The last fresh frame, not yet sent: its length is known at the next fresh one.
    pending: Option<Vec<u8>>,
    /// The deadline count at which `pending` started showing.
    pending_since: u64,
    /// Deadlines presented so far.
    presented: u64,
    to_encoder: Option<SyncSender<Image>>,
    recycled: Receiver<Vec<u8>>,
    encoder: Option<JoinHandle<anyhow::Result<()>>>,
}

impl GifSink {
    /// Creates `path` for frames of `width` x `height` at `fps`.
    pub fn create(path: &Path, width: u32, height: u32, fps: u32) -> Result<Self, InputError> {
        let (w, h) = gif_size(path, width, height).map_err(|_| {
            InputError::value(
                "--size",
                format!("{width}x{height} is too large for a GIF (65535 pixels a side at most)"),
            )
        })?;
        let file = crate::input_file::create_output(path)?;
        let mut encoder = gif::Encoder::new(BufWriter::new(file), w, h, &[])
            .map_err(|e| InputError::file(path, format!("cannot start the GIF: {e}")))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| InputError::file(path, format!("cannot write: {e}")))?;
        let (to_encoder, images) = sync_channel::<Image>(QUEUE);
        let (give_back, recycled) = sync_channel::<Vec<u8>>(QUEUE + 2);
        let encoder = std::thread::Builder::new()
            .name("gif-encoder".into())
            .spawn(move || encode(encoder, w, h, &images, &give_back))
            .map_err(|e| InputError::file(path, format!("cannot start the encoder: {e}")))?;
        Ok(GifSink {
            fps,
            pending: None,
            pending_since: 0,
            presented: 0,
            to_encoder: Some(to_encoder),
            recycled,
            encoder: Some(encoder),
        })
    }

    /// Sends the pending frame, shown until deadline count `until`, to the encoder.
    fn send_pending(&mut self, until: u64) -> anyhow::Result<()> {
        let Some(rgba) = self.pending.take() else {
            return Ok(());
        };
        let image = Image {
            rgba,
            delay_cs: delay_cs(self.pending_since, until, self.fps),
        };
        let sent = self.to_encoder.as_ref().map(|tx| tx.send(image));
        if !matches!(sent, Some(Ok(()))) {
            // The encoder stopped: its error says why.
            return self.join_encoder();
        }
        Ok(())
    }

    fn join_encoder(&mut self) -> anyhow::Result<()> {
        self.to_encoder = None;
        match self.encoder.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => anyhow::bail!("the GIF encoder panicked"),
            None => anyhow::bail!("the GIF encoder has stopped"),
        }
    }
}

/// The encoder thread: quantises and writes each image, returning its buffer.
fn encode(
    mut encoder: gif::Encoder<BufWriter<File>>,
    w: u16,
    h: u16,
    images: &Receiver<Image>,
    give_back: &SyncSender<Vec<u8>>,
) -> anyhow::Result<()> {
    for mut image in images {
        let mut frame = quantised_frame(w, h, &mut image.rgba);
        frame.delay = image.delay_cs;
        encoder.write_frame(&frame)?;
        let _ = give_back.try_send(image.rgba);
    }
    encoder.into_inner()?;
    Ok(())
}

impl Sink for GifSink {
    fn present(&mut self, frame: &Frame, fresh: bool) -> anyhow::Result<()> {
        // The very first deadline shows a frame even if it is not fresh.
        if fresh || self.presented == 0 {
            self.send_pending(self.presented)?;
            let mut rgba = self.recycled.try_recv().unwrap_or_default();
            opaque_over_black(frame.pixmap.data(), &mut rgba);
            self.pending = Some(rgba);
            self.pending_since = self.presented;
        }
        self.presented += 1;
        Ok(())
    }

    fn finish(&mut self) -> anyhow::Result<()> {
        self.send_pending(self.presented)?;
        self.join_encoder()
    }
}

/// Premultiplied RGBA composited over black (its colour channels as they are) with full
/// alpha: what the frame looks like on a screen.
fn opaque_over_black(premultiplied: &[u8], out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(premultiplied);
    for px in out.chunks_exact_mut(4) {
        px[3] = 255;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::Pixmap;

    fn frame(value: u8, deadline: u64) -> Frame {
        let data = [value, 255 - value, value / 2, 255].repeat(16);
        Frame {
            pixmap: Pixmap::from_premultiplied(4, 4, data).unwrap(),
            deadline,
            content_n: deadline,
            render_ns: 0,
            render_cpu_ns: None,
            control_seq: 0,
            control_issued: None,
        }
    }

    #[test]
    fn repeats_lengthen_an_image_and_colours_survive() {
        let dir = std::env::temp_dir().join(format!("gif-sink-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.gif");
        let mut sink = GifSink::create(&path, 4, 4, 30).unwrap();
        // Fresh, fresh, repeat, repeat, fresh: three images of 1, 3 and 1 deadlines.
        for (i, fresh) in [true, true, false, false, true].into_iter().enumerate() {
            sink.present(&frame(40 * i as u8, i as u64), fresh).unwrap();
        }
        sink.finish().unwrap();
        let mut decoder = gif::DecodeOptions::new();
        decoder.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = decoder.read_info(File::open(&path).unwrap()).unwrap();
        let mut delays = Vec::new();
        let mut firsts = Vec::new();
        while let Some(f) = decoder.read_next_frame().unwrap() {
            delays.push(f.delay);
            firsts.push(f.buffer[..3].to_vec());
        }
        assert_eq!(delays, [3, 10, 4]);
        assert_eq!(
            firsts,
            [vec![0, 255, 0], vec![40, 215, 20], vec![160, 95, 80]]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
