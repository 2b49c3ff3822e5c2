//! Animated GIF output: what a motion comic shares on the web.

use std::io::BufWriter;
use std::path::Path;

use crate::error::InputError;

use super::Pixmap;

/// Writes `frames` (all one size) as a looping GIF, `delay_cs` hundredths of a second per
/// frame. Colours are quantised per frame (NeuQuant); pixels below half alpha become
/// transparent, the rest opaque (GIF has one bit of alpha).
pub fn write_gif(path: &Path, frames: &[&Pixmap], delay_cs: u16) -> anyhow::Result<()> {
    let Some(first) = frames.first() else {
        anyhow::bail!("no frames to write");
    };
    let (w, h) = (first.width(), first.height());
    let (Ok(w16), Ok(h16)) = (u16::try_from(w), u16::try_from(h)) else {
        return Err(InputError::file(
            path,
            format!("{w} x {h} is too large for a GIF (65535 a side)"),
        )
        .into());
    };
    let file = std::fs::File::create(path)
        .map_err(|e| InputError::file(path, format!("cannot create: {e}")))?;
    let mut enc = gif::Encoder::new(BufWriter::new(file), w16, h16, &[])?;
    enc.set_repeat(gif::Repeat::Infinite)?;
    for f in frames {
        anyhow::ensure!(
            (f.width(), f.height()) == (w, h),
            "GIF frames must all be {w} x {h}"
        );
        let mut rgba = f.to_straight();
        for px in rgba.chunks_exact_mut(4) {
            px[3] = if px[3] >= 128 { 255 } else { 0 };
        }
        let mut frame = gif::Frame::from_rgba_speed(w16, h16, &mut rgba, 10);
        frame.delay = delay_cs;
        frame.dispose = gif::DisposalMethod::Background;
        enc.write_frame(&frame)?;
    }
    Ok(())
}
