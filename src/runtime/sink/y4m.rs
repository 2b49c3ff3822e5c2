//! `y4m:-`: YUV4MPEG2 (4:2:0, full-range BT.601) to stdout or a file, one frame per
//! deadline (repeats included, so the stream keeps the clock's rate), pipeable to ffmpeg.
//!
//! The header says what the samples are, so readers decode the right colours: `C420jpeg`
//! (chroma sited at the centre of each 2 x 2 block, which is what averaging the block
//! computes; ffmpeg's `yuv4mpegpipe` reads it as `AVCHROMA_LOC_CENTER`) and the
//! `XCOLORRANGE=FULL` extension (0..255 luma, which ffmpeg reads as `AVCOL_RANGE_JPEG`;
//! without it a reader assumes studio range 16..235 and stretches every colour).

use std::io::{BufWriter, Write};
use std::path::Path;

use crate::error::InputError;
use crate::raster::Pixmap;
use crate::runtime::pool::Frame;

use super::Sink;

/// Streams frames as YUV4MPEG2.
pub struct Y4mSink {
    out: BufWriter<Box<dyn Write + Send>>,
    width: u32,
    height: u32,
    fps: u32,
    header_written: bool,
    planes: Vec<u8>,
}

impl Y4mSink {
    /// A stream to `path`, or to stdout when `None`.
    pub fn create(
        path: Option<&Path>,
        width: u32,
        height: u32,
        fps: u32,
    ) -> Result<Self, InputError> {
        let out: Box<dyn Write + Send> = match path {
            Some(p) => Box::new(crate::input_file::create_output(p)?),
            None => Box::new(std::io::stdout()),
        };
        let (cw, ch) = (width.div_ceil(2) as usize, height.div_ceil(2) as usize);
        Ok(Y4mSink {
            out: BufWriter::with_capacity(1 << 20, out),
            width,
            height,
            fps,
            header_written: false,
            planes: vec![0; width as usize * height as usize + 2 * cw * ch],
        })
    }
}

/// The stream header: size, rate, progressive, square pixels, centre-sited 4:2:0 chroma and
/// full range (see the module doc for what ffmpeg makes of each tag).
pub fn header(width: u32, height: u32, fps: u32) -> String {
    format!(
        "YUV4MPEG2 W{width} H{height} F{fps}:1 Ip A1:1 C420jpeg XYSCSS=420JPEG XCOLORRANGE=FULL"
    )
}

/// Converts premultiplied RGBA (composited over black) to planar Y, Cb, Cr 4:2:0.
pub fn rgba_to_yuv420(p: &Pixmap, planes: &mut [u8]) {
    let (w, h) = (p.width() as usize, p.height() as usize);
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    let (y_plane, chroma) = planes.split_at_mut(w * h);
    let (u_plane, v_plane) = chroma.split_at_mut(cw * ch);
    let data = p.data();
    for (y, row) in y_plane.chunks_exact_mut(w).enumerate() {
        for (x, out) in row.iter_mut().enumerate() {
            let i = (y * w + x) * 4;
            let (r, g, b) = (data[i] as i32, data[i + 1] as i32, data[i + 2] as i32);
            *out = ((19595 * r + 38470 * g + 7471 * b + 32768) >> 16) as u8;
        }
    }
    for cy in 0..ch {
        for cx in 0..cw {
            let (mut r, mut g, mut b, mut k) = (0i32, 0i32, 0i32, 0i32);
            for y in (cy * 2)..(cy * 2 + 2).min(h) {
                for x in (cx * 2)..(cx * 2 + 2).min(w) {
                    let i = (y * w + x) * 4;
                    r += data[i] as i32;
                    g += data[i + 1] as i32;
                    b += data[i + 2] as i32;
                    k += 1;
                }
            }
            let (r, g, b) = (r / k, g / k, b / k);
            let u = (-11059 * r - 21709 * g + 32768 * b + (128 << 16) + 32768) >> 16;
            let v = (32768 * r - 27439 * g - 5329 * b + (128 << 16) + 32768) >> 16;
            u_plane[cy * cw + cx] = u.clamp(0, 255) as u8;
            v_plane[cy * cw + cx] = v.clamp(0, 255) as u8;
        }
    }
}

impl Sink for Y4mSink {
    fn present(&mut self, frame: &Frame, _fresh: bool) -> anyhow::Result<()> {
        if !self.header_written {
            writeln!(self.out, "{}", header(self.width, self.height, self.fps))?;
            self.header_written = true;
        }
        rgba_to_yuv420(&frame.pixmap, &mut self.planes);
        self.out.write_all(b"FRAME\n")?;
        self.out.write_all(&self.planes)?;
        Ok(())
    }

    fn finish(&mut self) -> anyhow::Result<()> {
        self.out.flush()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primaries_convert_to_known_full_range_values() {
        // One white, one red, one black, one blue pixel: a 2x2 block sharing one chroma sample.
        let data = vec![
            255, 255, 255, 255, 255, 0, 0, 255, 0, 0, 0, 255, 0, 0, 255, 255,
        ];
        let p = Pixmap::from_premultiplied(2, 2, data).unwrap();
        let mut planes = vec![0; 6];
        rgba_to_yuv420(&p, &mut planes);
        assert_eq!(&planes[..4], &[255, 76, 0, 29]);
        // Average colour (127, 63, 127): Cb = 128 + 0.5*127 - 0.169*127 - 0.331*63 ~ 149.
        assert!((planes[4] as i32 - 149).abs() <= 1, "{}", planes[4]);
        assert!((planes[5] as i32 - 155).abs() <= 1, "{}", planes[5]);
    }
}
