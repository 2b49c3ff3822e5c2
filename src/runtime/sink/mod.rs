//! Where presented frames go: a window, or a headless sink (null, PNG sequence, GIF, y4m).
//!
//! A sink is called once per deadline by the display loop with the frame to show (fresh or
//! repeated) and reports the keys pressed since the last call.

mod gif_file;
mod png_dir;
mod window;
mod y4m;

use std::path::PathBuf;

use crate::error::InputError;

use super::pool::Frame;

pub use gif_file::GifSink;
pub use png_dir::PngDirSink;
pub use window::{
    DISPLAY_LOST_HOOK, EXIT_DISPLAY_LOST, WindowOptions, WindowSink, default_window_size,
    screen_size,
};
pub use y4m::Y4mSink;

/// Keys pressed since the last poll.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Input {
    /// Space: pause or resume.
    pub pause: bool,
    /// Right arrow: one frame forward while paused.
    pub step: bool,
    /// R: reload the scene now.
    pub reload: bool,
    /// S: save the frame on screen as a PNG.
    pub screenshot: bool,
    /// Q or Esc, or the window was closed.
    pub quit: bool,
}

/// A destination for presented frames.
pub trait Sink {
    /// Shows `frame` at its deadline; `fresh` is false when it is a repeat (a miss or a
    /// pause). Must not allocate per frame for the window and null sinks.
    fn present(&mut self, frame: &Frame, fresh: bool) -> anyhow::Result<()>;

    /// Keys pressed since the last call.
    fn poll_input(&mut self) -> Input {
        Input::default()
    }

    /// Flushes and closes the output at the end of playback.
    fn finish(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

/// Discards frames: for benchmarks and daemons whose output is only their metrics.
#[derive(Debug, Default)]
pub struct NullSink;

impl Sink for NullSink {
    fn present(&mut self, _frame: &Frame, _fresh: bool) -> anyhow::Result<()> {
        Ok(())
    }
}

/// A sink chosen on the command line with `--sink`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SinkSpec {
    /// A window on the X display.
    Window,
    /// Nothing.
    Null,
    /// One PNG per fresh frame in a folder, named by content frame index.
    PngDir(PathBuf),
    /// An animated GIF file.
    Gif(PathBuf),
    /// YUV4MPEG2 to a file, or to stdout for `-`.
    Y4m(Option<PathBuf>),
}

impl std::str::FromStr for SinkSpec {
    type Err = InputError;

    fn from_str(text: &str) -> Result<Self, InputError> {
        let bad = |what: String| InputError::value("--sink", what);
        let (kind, arg) = match text.split_once(':') {
            Some((k, a)) => (k, Some(a)),
            None => (text, None),
        };
        let need = |arg: Option<&str>, example: &str| match arg {
            Some(a) if !a.is_empty() => Ok(PathBuf::from(a)),
            _ => Err(bad(format!("`{kind}` needs a target, e.g. `{example}`"))),
        };
        match kind {
            "window" if arg.is_none() => Ok(SinkSpec::Window),
            "null" if arg.is_none() => Ok(SinkSpec::Null),
            "png" => need(arg, "png:frames/").map(SinkSpec::PngDir),
            "gif" => need(arg, "gif:out.gif").map(SinkSpec::Gif),
            "y4m" => {
                let path = need(arg, "y4m:-")?;
                Ok(SinkSpec::Y4m((path.as_os_str() != "-").then_some(path)))
            }
            _ => Err(bad(format!(
                "unknown sink `{text}`; use window, null, png:DIR, gif:FILE or y4m:- (or y4m:FILE)"
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sink_specs_parse_and_bad_ones_name_the_flag() {
        assert_eq!("null".parse::<SinkSpec>().unwrap(), SinkSpec::Null);
        assert_eq!("y4m:-".parse::<SinkSpec>().unwrap(), SinkSpec::Y4m(None));
        assert_eq!(
            "png:out".parse::<SinkSpec>().unwrap(),
            SinkSpec::PngDir("out".into())
        );
        for bad in ["vga", "png", "png:", "null:x"] {
            let err = bad.parse::<SinkSpec>().unwrap_err().to_string();
            assert!(err.starts_with("--sink"), "{bad}: {err}");
        }
    }
}
