//! The window sink: a minifb window on the X display (the `Window` is not `Send`, so it
//! lives on the main thread with the display loop), keys, a debug overlay, and kiosk mode.
//!
//! If the X connection is lost, Xlib calls its I/O error handler and exits the process
//! when the handler returns; ours logs a clear message, runs the runtime's exit hook
//! (which writes the stats) and exits with [`EXIT_DISPLAY_LOST`] for the supervisor.

use std::os::raw::c_int;
use std::sync::OnceLock;

use minifb::{Key, KeyRepeat, Window};

use crate::raster::Pixmap;
use crate::runtime::pool::Frame;

use super::{Input, Sink};

/// Exit code when the display connection is lost (EX_TEMPFAIL: worth restarting).
pub const EXIT_DISPLAY_LOST: i32 = 75;

/// What to run before exiting on a lost display (set once by the runtime: writes stats).
pub static DISPLAY_LOST_HOOK: OnceLock<Box<dyn Fn() + Send + Sync>> = OnceLock::new();

unsafe extern "C" fn on_display_lost(_display: *mut x11_dl::xlib::Display) -> c_int {
    tracing::error!(
        "lost the connection to the X display; exiting with code {EXIT_DISPLAY_LOST} so the \
         supervisor restarts the daemon"
    );
    if let Some(hook) = DISPLAY_LOST_HOOK.get() {
        hook();
    }
    std::process::exit(EXIT_DISPLAY_LOST)
}

fn install_display_lost_handler() {
    match x11_dl::xlib::Xlib::open() {
        // SAFETY: Xlib keeps the handler as a plain function pointer; ours never returns.
        Ok(xlib) => unsafe {
            (xlib.XSetIOErrorHandler)(Some(on_display_lost));
        },
        Err(e) => tracing::warn!("cannot load Xlib to watch for display loss: {e}"),
    }
}

/// The window size for a canvas on a screen (the player's and the editor's): the canvas at the largest whole zoom that
/// fits in 90% of the screen (so canvas pixels map to whole screen pixels), or scaled
/// down to fit when even zoom 1 does not.
pub fn default_window_size(canvas: (u32, u32), screen: (u32, u32)) -> (u32, u32) {
    let room = (screen.0 as f64 * 0.9, screen.1 as f64 * 0.9);
    let (cw, ch) = (canvas.0.max(1) as f64, canvas.1.max(1) as f64);
    let fit = (room.0 / cw).min(room.1 / ch);
    let zoom = if fit >= 1.0 { fit.floor() } else { fit };
    (
        ((cw * zoom).round() as u32).max(1),
        ((ch * zoom).round() as u32).max(1),
    )
}

/// The size of the default X screen, or `None` when no display can be opened.
pub fn screen_size() -> Option<(u32, u32)> {
    let xlib = x11_dl::xlib::Xlib::open().ok()?;
    // SAFETY: plain Xlib calls on a display we open and close here.
    unsafe {
        let display = (xlib.XOpenDisplay)(std::ptr::null());
        if display.is_null() {
            return None;
        }
        let screen = (xlib.XDefaultScreen)(display);
        let size = (
            (xlib.XDisplayWidth)(display, screen),
            (xlib.XDisplayHeight)(display, screen),
        );
        (xlib.XCloseDisplay)(display);
        (size.0 > 0 && size.1 > 0).then_some((size.0 as u32, size.1 as u32))
    }
}

/// How to open the window.
#[derive(Clone, Debug)]
pub struct WindowOptions {
    /// Title bar text.
    pub title: String,
    /// Client area size (the output size).
    pub size: (u32, u32),
    /// Borderless, at the top-left corner, on top, cursor hidden (size it to the screen).
    pub kiosk: bool,
}

const OVERLAY_BARS: usize = 90;

/// Presents frames in a window.
pub struct WindowSink {
    window: Window,
    buffer: Vec<u32>,
    size: (usize, usize),
    debug: bool,
    history: [(u32, bool); OVERLAY_BARS],
    history_at: usize,
    period_ns: u64,
}

impl WindowSink {
    /// Opens the window. Fails (without panicking) when there is no display.
    pub fn open(opts: &WindowOptions, fps: u32) -> anyhow::Result<Self> {
        let (w, h) = (opts.size.0 as usize, opts.size.1 as usize);
        let mut wo = minifb::WindowOptions::default();
        if opts.kiosk {
            wo.borderless = true;
            wo.title = false;
            wo.topmost = true;
        }
        let mut window = Window::new(&opts.title, w, h, wo).map_err(|e| {
            anyhow::anyhow!("cannot open a window (is DISPLAY set and the X server up?): {e}")
        })?;
        install_display_lost_handler();
        if opts.kiosk {
            window.set_position(0, 0);
            window.set_cursor_visibility(false);
        }
        Ok(WindowSink {
            window,
            buffer: vec![0; w * h],
            size: (w, h),
            debug: false,
            history: [(0, true); OVERLAY_BARS],
            history_at: 0,
            period_ns: 1_000_000_000 / fps.max(1) as u64,
        })
    }

    fn draw_overlay(&mut self) {
        // Production time of the last frames as bars along the bottom: height in units of
        // the frame period (the white line), red for a missed deadline.
        let (w, h) = self.size;
        let bar_w = 3usize;
        let full = (h / 5).max(10);
        let base_y = h.saturating_sub(4);
        let line_y = base_y.saturating_sub(full);
        for k in 0..OVERLAY_BARS {
            let (ns, fresh) = self.history[(self.history_at + k) % OVERLAY_BARS];
            let bar_h = ((ns as u64 * full as u64 / self.period_ns.max(1)) as usize).min(2 * full);
            let colour = if fresh { 0x0040_ff40 } else { 0x00ff_4040 };
            let x0 = 4 + k * bar_w;
            if x0 + bar_w > w {
                break;
            }
            for y in base_y.saturating_sub(bar_h)..base_y {
                self.buffer[y * w + x0..y * w + x0 + bar_w - 1].fill(colour);
            }
        }
        let line_end = (4 + OVERLAY_BARS * bar_w).min(w);
        self.buffer[line_y * w + 4.min(line_end)..line_y * w + line_end].fill(0x00ff_ffff);
    }
}

/// Packs premultiplied RGBA (over black) into minifb's 0RGB words.
fn pack_0rgb(p: &Pixmap, out: &mut [u32]) {
    for (px, o) in p.data().chunks_exact(4).zip(out.iter_mut()) {
        *o = (px[0] as u32) << 16 | (px[1] as u32) << 8 | px[2] as u32;
    }
}

impl Sink for WindowSink {
    fn present(&mut self, frame: &Frame, fresh: bool) -> anyhow::Result<()> {
        self.history[self.history_at] = (frame.render_ns.min(u32::MAX as u64) as u32, fresh);
        self.history_at = (self.history_at + 1) % OVERLAY_BARS;
        pack_0rgb(&frame.pixmap, &mut self.buffer);
        if self.debug {
            self.draw_overlay();
        }
        self.window
            .update_with_buffer(&self.buffer, self.size.0, self.size.1)
            .map_err(|e| anyhow::anyhow!("window update failed: {e}"))?;
        Ok(())
    }

    fn poll_input(&mut self) -> Input {
        let pressed = |k| self.window.is_key_pressed(k, KeyRepeat::No);
        if pressed(Key::D) {
            self.debug = !self.debug;
        }
        Input {
            pause: pressed(Key::Space),
            step: self.window.is_key_pressed(Key::Right, KeyRepeat::Yes),
            reload: pressed(Key::R),
            screenshot: pressed(Key::S),
            quit: pressed(Key::Q) || pressed(Key::Escape) || !self.window.is_open(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_drops_alpha_and_keeps_channel_order() {
        let p = Pixmap::from_premultiplied(2, 1, vec![1, 2, 3, 255, 200, 100, 50, 255]).unwrap();
        let mut out = [0u32; 2];
        pack_0rgb(&p, &mut out);
        assert_eq!(out, [0x0001_0203, 0x00c8_6432]);
    }

    #[test]
    fn the_window_shows_the_canvas_at_a_whole_zoom_that_fits() {
        assert_eq!(default_window_size((480, 270), (1280, 720)), (960, 540));
        assert_eq!(default_window_size((480, 270), (1920, 1080)), (1440, 810));
        assert_eq!(default_window_size((4000, 1000), (1280, 720)), (1152, 288));
    }
}
