//! The editor's window: a minifb window on the X display (like the player's), its mouse
//! and keys turned into [`Input`] each frame for the [`Editor`], which draws into the
//! window's buffer.

use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::Vec2;
use minifb::{InputCallback, Key, MouseButton, MouseMode, Window, WindowOptions};

use crate::error::InputError;
use crate::runtime::sink::{default_window_size, screen_size};

use super::editor::{Editor, FrameStats, Input, Keys};

/// Frames per second the window is refreshed at, at most.
const TARGET_FPS: usize = 60;

/// The error when there is no display to open a window on.
fn needs_a_window(detail: &str) -> InputError {
    InputError::value(
        "edit",
        format!(
            "the editor needs a window, and {detail} (is DISPLAY set and the X server \
             running?); without a display, edit the scene file as text and check it with \
             `inbetween check`, or watch it with `inbetween play FILE --sink png:DIR`"
        ),
    )
}

/// Edits the scene at `path` in a window of `size` (default: [`default_window_size`]) until the
/// user quits or `stop` is set (SIGTERM: what is pending is saved first, as on quitting);
/// returns the frame statistics. Errors: the scene does not validate (exit 2), there is
/// no display (exit 2).
pub fn run(path: &Path, size: Option<(u32, u32)>, stop: &AtomicBool) -> anyhow::Result<FrameStats> {
    let scene = crate::scene::load(path)?;
    let screen = screen_size().ok_or_else(|| needs_a_window("no X display could be opened"))?;
    let (w, h) =
        size.unwrap_or_else(|| default_window_size((scene.size[0], scene.size[1]), screen));
    let mut editor = Editor::open(path, (w, h))?;
    let title = format!("inbetween edit - {}", path.display());
    let mut window = Window::new(&title, w as usize, h as usize, WindowOptions::default())
        .map_err(|e| needs_a_window(&format!("no window could be opened: {e}")))?;
    window.set_target_fps(TARGET_FPS);
    let presses = Rc::new(RefCell::new(Presses::new()));
    window.set_input_callback(Box::new(PressLog(presses.clone())));
    let mut buffer = vec![0u32; w as usize * h as usize];
    let mut last = Instant::now();
    loop {
        let now = Instant::now();
        let dt = now.duration_since(last).as_secs_f64().min(0.25);
        last = now;
        let input = read_input(&window, &presses);
        if editor.frame(&input, dt, &mut buffer)
            || !window.is_open()
            || stop.load(Ordering::Relaxed)
        {
            break;
        }
        window
            .update_with_buffer(&buffer, w as usize, h as usize)
            .map_err(|e| anyhow::anyhow!("window update failed: {e}"))?;
        if editor.stats().frames == 1 {
            tracing::info!("edit: editing {} in a {w}x{h} window", path.display());
        }
    }
    editor.close();
    Ok(editor.stats())
}

/// Modifier states a key press is counted under.
const PLAIN: usize = 0;
const SHIFT: usize = 1;
const CTRL: usize = 2;

/// Key presses counted as the window's events arrive, per key and modifier: a press and
/// its release within one frame (a fast typist, `xdotool key`) would leave no trace in the
/// key levels the window reports once a frame.
struct Presses {
    counts: [[u16; 3]; Key::Count as usize],
    shift: bool,
    ctrl: bool,
}

impl Presses {
    fn new() -> Self {
        Presses {
            counts: [[0; 3]; Key::Count as usize],
            shift: false,
            ctrl: false,
        }
    }

    fn count(&self, key: Key, modifier: usize) -> i32 {
        self.counts[key as usize][modifier] as i32
    }

    fn any(&self, key: Key) -> i32 {
        self.counts[key as usize].iter().map(|&c| c as i32).sum()
    }

    /// The keys pressed since the last call, as editor keys.
    fn take(&mut self) -> Keys {
        let value = |k| self.count(k, PLAIN) - self.count(k, SHIFT);
        let keys = Keys {
            pause: self.any(Key::Space) > 0,
            step: self.any(Key::Right) - self.any(Key::Left),
            help: self.any(Key::H) > 0,
            next_actor: self.any(Key::Tab) > 0,
            pose_view: self.count(Key::J, PLAIN) > 0,
            overlay: self.count(Key::C, PLAIN) > 0,
            matte: self.count(Key::M, PLAIN) > 0,
            amplitude: value(Key::A),
            length: value(Key::L),
            damping: value(Key::D),
            undo: self.count(Key::Z, CTRL) > 0,
            redo: self.count(Key::Y, CTRL) > 0,
            quit: self.count(Key::Q, PLAIN) + self.any(Key::Escape) > 0,
        };
        self.counts = [[0; 3]; Key::Count as usize];
        keys
    }
}

/// The window's key callback, writing into the shared [`Presses`].
struct PressLog(Rc<RefCell<Presses>>);

impl InputCallback for PressLog {
    fn add_char(&mut self, _: u32) {}

    fn set_key_state(&mut self, key: Key, down: bool) {
        let mut p = self.0.borrow_mut();
        match key {
            Key::LeftShift | Key::RightShift => p.shift = down,
            Key::LeftCtrl | Key::RightCtrl => p.ctrl = down,
            _ if down => {
                let modifier = if p.ctrl {
                    CTRL
                } else if p.shift {
                    SHIFT
                } else {
                    PLAIN
                };
                let c = &mut p.counts[key as usize][modifier];
                *c = c.saturating_add(1);
            }
            _ => {}
        }
    }
}

/// This frame's mouse and keys.
fn read_input(window: &Window, presses: &RefCell<Presses>) -> Input {
    Input {
        mouse: window
            .get_mouse_pos(MouseMode::Clamp)
            .map(|(x, y)| Vec2::new(x, y)),
        left: window.get_mouse_down(MouseButton::Left),
        wheel: window.get_scroll_wheel().map_or(0.0, |(_, y)| y),
        keys: presses.borrow_mut().take(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presses_are_counted_under_their_modifiers_and_taken_once() {
        let presses = Rc::new(RefCell::new(Presses::new()));
        let mut log = PressLog(presses.clone());
        for (key, down) in [
            (Key::A, true),
            (Key::A, false),
            (Key::A, true),
            (Key::A, false),
            (Key::LeftShift, true),
            (Key::A, true),
            (Key::LeftShift, false),
            (Key::LeftCtrl, true),
            (Key::Z, true),
            (Key::LeftCtrl, false),
            (Key::Q, true),
        ] {
            log.set_key_state(key, down);
        }
        let keys = presses.borrow_mut().take();
        assert_eq!((keys.amplitude, keys.undo, keys.quit), (1, true, true));
        assert_eq!(presses.borrow_mut().take(), Keys::default());
    }
}
