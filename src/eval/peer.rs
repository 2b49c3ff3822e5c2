//! ffmpeg's motion-compensated interpolation as a peer method (DESIGN section 7): what a
//! user would run instead of this program, scored the same way so the comparison is theirs
//! to repeat.
//!
//! The recipe: frames i and i+2 become a two-frame clip at 1 fps, run through
//! `minterpolate=fps=2:mi_mode=mci`; the output frame at t = 0.5 s is the in-between.
//! Alpha does not go through the filter (the recipe scores the motion search on colour,
//! which is what a user compositing the result sees): the clip is rendered twice, over black
//! and over white, and alpha is recovered from the difference:
//! `alpha = 255 - (white - black)` (mean over R, G, B), premultiplied colour = the render
//! over black.
//!
//! Two details of the invocation, both checked against ffmpeg 5.1: the filter emits a frame
//! only once it holds the input frame after it, so the clip's last frame is held one more
//! second (`tpad`) and three frames come out (t = 0, 0.5, 1 s; the second is the
//! synthesised one). And minterpolate works on planar YUV: `format=yuv444p` keeps full
//! chroma and works at any size (yuv420p would need even dimensions); it is also the format
//! ffmpeg picks by itself for RGB input, so the numbers are those of the plain recipe.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::Context;

use super::FloatFrame;
use crate::error::InputError;
use crate::raster::Pixmap;

/// The program run as the peer, looked up on `PATH`.
pub const FFMPEG: &str = "ffmpeg";

/// The filter chain applied to the two-frame clip (see the module documentation).
pub const FFMPEG_FILTER: &str =
    "tpad=stop_mode=clone:stop_duration=1,format=yuv444p,minterpolate=fps=2:mi_mode=mci";

/// Which output frame (1-based, as ffmpeg numbers image sequences) is the one at t = 0.5 s.
const MIDDLE_OUTPUT_FRAME: u32 = 2;

/// ffmpeg's `minterpolate` in motion-compensated mode, found on `PATH`.
#[derive(Clone, Debug)]
pub struct FfmpegPeer {
    program: PathBuf,
}

impl FfmpegPeer {
    /// Finds `ffmpeg` by running `ffmpeg -version`. When it is not on `PATH` the error is an
    /// [`InputError`] for `--peer` (the user can install it or leave the flag out).
    pub fn find() -> anyhow::Result<Self> {
        let program = PathBuf::from(FFMPEG);
        match Command::new(&program)
            .args(["-hide_banner", "-version"])
            .output()
        {
            Ok(out) if out.status.success() => Ok(FfmpegPeer { program }),
            Ok(out) => anyhow::bail!(
                "`{FFMPEG} -version` failed ({}): {}",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            ),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(InputError::value(
                "--peer ffmpeg",
                "ffmpeg is not on PATH (install it, e.g. `apt-get install ffmpeg`, or leave out \
                 --peer)",
            )
            .into()),
            Err(e) => Err(anyhow::anyhow!("cannot run `{FFMPEG} -version`: {e}")),
        }
    }

    /// The peer's in-between at phase 0.5 of two frames of one size, with alpha recovered
    /// from the renders over black and over white. Works in a temporary folder that is
    /// removed before returning.
    pub fn middle_frame(&self, a: &Pixmap, b: &Pixmap) -> anyhow::Result<FloatFrame> {
        anyhow::ensure!(
            (a.width(), a.height()) == (b.width(), b.height()),
            "the peer needs two frames of one size, got {}x{} and {}x{}",
            a.width(),
            a.height(),
            b.width(),
            b.height()
        );
        let scratch = ScratchDir::new().context("cannot create a temporary folder for ffmpeg")?;
        let over_black = self.interpolate(scratch.path(), "black", [a, b], Background::Black)?;
        let over_white = self.interpolate(scratch.path(), "white", [a, b], Background::White)?;
        Ok(recover_alpha(
            a.width() as usize,
            a.height() as usize,
            &over_black,
            &over_white,
        ))
    }

    /// Writes both frames flattened over `background` as `TAG_1.png`, `TAG_2.png` in `dir`,
    /// runs the filter and returns the middle output frame as RGB bytes.
    fn interpolate(
        &self,
        dir: &Path,
        tag: &str,
        frames: [&Pixmap; 2],
        background: Background,
    ) -> anyhow::Result<Vec<u8>> {
        for (n, frame) in frames.iter().enumerate() {
            let path = dir.join(format!("{tag}_{}.png", n + 1));
            image::save_buffer_with_format(
                &path,
                &flatten(frame, background),
                frame.width(),
                frame.height(),
                image::ExtendedColorType::Rgb8,
                image::ImageFormat::Png,
            )
            .with_context(|| format!("cannot write {}", path.display()))?;
        }
        let args: Vec<OsString> = vec![
            "-nostdin".into(),
            "-hide_banner".into(),
            "-loglevel".into(),
            "error".into(),
            "-framerate".into(),
            "1".into(),
            "-i".into(),
            dir.join(format!("{tag}_%d.png")).into(),
            "-vf".into(),
            FFMPEG_FILTER.into(),
            "-pix_fmt".into(),
            "rgb24".into(),
            "-y".into(),
            dir.join(format!("{tag}_out_%d.png")).into(),
        ];
        let shown = || {
            let mut s = self.program.display().to_string();
            for a in &args {
                s.push(' ');
                s.push_str(&a.to_string_lossy());
            }
            s
        };
        let out = Command::new(&self.program)
            .args(&args)
            .output()
            .with_context(|| format!("cannot run `{}`", shown()))?;
        anyhow::ensure!(
            out.status.success(),
            "`{}` failed ({}): {}",
            shown(),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        );
        let middle = dir.join(format!("{tag}_out_{MIDDLE_OUTPUT_FRAME}.png"));
        let picture = image::open(&middle)
            .with_context(|| {
                format!(
                    "`{}` wrote no readable frame {MIDDLE_OUTPUT_FRAME} ({})",
                    shown(),
                    middle.display()
                )
            })?
            .to_rgb8();
        anyhow::ensure!(
            picture.dimensions() == (frames[0].width(), frames[0].height()),
            "`{}` wrote a {}x{} frame for {}x{} input",
            shown(),
            picture.width(),
            picture.height(),
            frames[0].width(),
            frames[0].height()
        );
        Ok(picture.into_raw())
    }
}

/// The two backgrounds a frame is flattened over to recover the peer's alpha.
#[derive(Clone, Copy, Debug)]
enum Background {
    Black,
    White,
}

/// RGB bytes of a premultiplied frame composited over an opaque background.
fn flatten(p: &Pixmap, background: Background) -> Vec<u8> {
    p.data()
        .chunks_exact(4)
        .flat_map(|px| {
            let behind = match background {
                Background::Black => 0,
                Background::White => 255 - px[3],
            };
            [0, 1, 2].map(|c| px[c].saturating_add(behind))
        })
        .collect()
}

/// A premultiplied float frame from renders over black and over white: a pixel of alpha
/// `a` and premultiplied colour `c` shows `c` over black and `c + 255 - a` over white.
/// Alpha is the mean over the channels (the YUV round trip leaves them a little apart),
/// clamped to 0..=255, and colour is clamped to alpha so it stays premultiplied.
fn recover_alpha(width: usize, height: usize, over_black: &[u8], over_white: &[u8]) -> FloatFrame {
    let pixels = over_black
        .chunks_exact(3)
        .zip(over_white.chunks_exact(3))
        .map(|(k, w)| {
            let spread: f32 = (0..3).map(|c| w[c] as f32 - k[c] as f32).sum::<f32>() / 3.0;
            let alpha = (255.0 - spread).clamp(0.0, 255.0);
            [
                (k[0] as f32).min(alpha),
                (k[1] as f32).min(alpha),
                (k[2] as f32).min(alpha),
                alpha,
            ]
        })
        .collect();
    FloatFrame {
        width,
        height,
        pixels,
    }
}

/// A uniquely named folder under the system's temporary directory, removed with its files
/// when dropped, so no run of the peer leaves PNGs behind.
struct ScratchDir(PathBuf);

impl ScratchDir {
    fn new() -> std::io::Result<Self> {
        use std::sync::atomic::{AtomicU32, Ordering};
        static COUNTER: AtomicU32 = AtomicU32::new(0);
        let dir = std::env::temp_dir().join(format!(
            "inbetween-peer-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir)?;
        Ok(ScratchDir(dir))
    }

    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flattening_then_recovering_alpha_is_exact() {
        let straight = vec![
            200, 100, 50, 255, // opaque
            200, 100, 50, 128, // half
            0, 0, 0, 0, // transparent
            255, 255, 255, 40, // faint white
        ];
        let p = Pixmap::from_straight(4, 1, straight).unwrap();
        let (k, w) = (
            flatten(&p, Background::Black),
            flatten(&p, Background::White),
        );
        let got = recover_alpha(4, 1, &k, &w);
        assert_eq!(got, FloatFrame::from_pixmap(&p));
    }

    #[test]
    fn recovered_colour_stays_premultiplied() {
        // Over black brighter than the recovered alpha allows (codec noise): clamped.
        // Spreads 215, 230, 230: alpha 255 - 225 = 30, below the red over black (40).
        let got = recover_alpha(1, 1, &[40, 10, 0], &[255, 240, 230]);
        assert_eq!(got.pixels[0], [30.0, 10.0, 0.0, 30.0]);
    }
}
