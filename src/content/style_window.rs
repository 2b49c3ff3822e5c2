//! The style figure's window: shows frames like the runtime's window sink and also reads
//! the mouse, so pressing and dragging in the style pad sets the style value the producer
//! synthesises next (through [`Steer`]).

use std::sync::Arc;

use minifb::{Key, KeyRepeat, MouseButton, MouseMode, Window};

use super::style_figure::Steer;
use crate::runtime::pool::Frame;
use crate::runtime::{Input, Sink};
use crate::style::draw::PadLayout;

/// A window that shows frames and turns press-and-drag in the style pad into style values.
pub struct StyleWindowSink {
    window: Window,
    buffer: Vec<u32>,
    size: (usize, usize),
    steer: Arc<Steer>,
    pad: PadLayout,
}

impl StyleWindowSink {
    /// Opens the window (it must stay on this thread). Fails without panicking when there
    /// is no display.
    pub fn open(
        title: &str,
        size: (u32, u32),
        steer: Arc<Steer>,
        pad: PadLayout,
    ) -> anyhow::Result<Self> {
        let (w, h) = (size.0 as usize, size.1 as usize);
        let window = Window::new(title, w, h, minifb::WindowOptions::default()).map_err(|e| {
            anyhow::anyhow!("cannot open a window (is DISPLAY set and the X server up?): {e}")
        })?;
        Ok(StyleWindowSink {
            window,
            buffer: vec![0; w * h],
            size: (w, h),
            steer,
            pad,
        })
    }
}

impl Sink for StyleWindowSink {
    fn present(&mut self, frame: &Frame, _fresh: bool) -> anyhow::Result<()> {
        for (px, o) in frame
            .pixmap
            .data()
            .chunks_exact(4)
            .zip(self.buffer.iter_mut())
        {
            *o = u32::from(px[0]) << 16 | u32::from(px[1]) << 8 | u32::from(px[2]);
        }
        self.window
            .update_with_buffer(&self.buffer, self.size.0, self.size.1)
            .map_err(|e| anyhow::anyhow!("window update failed: {e}"))
    }

    fn poll_input(&mut self) -> Input {
        if self.window.get_mouse_down(MouseButton::Left)
            && let Some((x, y)) = self.window.get_mouse_pos(MouseMode::Discard)
            && self.pad.contains(x, y)
        {
            self.steer.set(self.pad.to_style(x, y));
        }
        let pressed = |k| self.window.is_key_pressed(k, KeyRepeat::No);
        Input {
            pause: pressed(Key::Space),
            screenshot: pressed(Key::S),
            quit: pressed(Key::Q) || pressed(Key::Escape) || !self.window.is_open(),
            ..Input::default()
        }
    }
}
