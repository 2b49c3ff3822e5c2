//! `png:DIR`: every fresh frame as `DIR/frame-NNNNNNNN.png`, named by content frame index,
//! so two runs (or two screens of a wall) can be compared file by file.

use std::path::{Path, PathBuf};

use crate::error::InputError;
use crate::runtime::pool::Frame;

use super::Sink;

/// Writes fresh frames as numbered PNG files.
pub struct PngDirSink {
    dir: PathBuf,
}

impl PngDirSink {
    /// Creates the folder if needed.
    pub fn create(dir: &Path) -> Result<Self, InputError> {
        std::fs::create_dir_all(dir)
            .map_err(|e| InputError::file(dir, format!("cannot create the output folder: {e}")))?;
        Ok(PngDirSink {
            dir: dir.to_path_buf(),
        })
    }

    /// The file a content frame is written to.
    pub fn frame_path(dir: &Path, content_n: u64) -> PathBuf {
        dir.join(format!("frame-{content_n:08}.png"))
    }
}

impl Sink for PngDirSink {
    fn present(&mut self, frame: &Frame, fresh: bool) -> anyhow::Result<()> {
        if fresh {
            frame
                .pixmap
                .save_png(&Self::frame_path(&self.dir, frame.content_n))?;
        }
        Ok(())
    }
}
