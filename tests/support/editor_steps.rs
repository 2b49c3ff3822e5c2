//! Input steps for the in-process editor tests: a mouse at a point, frames run until a
//! prepared change is saved or refused, and a drag (included by those tests:
//! `#[path = "support/editor_steps.rs"] mod editor_steps;`).

use std::time::{Duration, Instant};

use glam::Vec2;
use inbetween::author::editor::{Editor, Input};

/// The mouse at `p`, its left button held when `left`.
pub fn mouse(p: Vec2, left: bool) -> Input {
    Input {
        mouse: Some(p),
        left,
        ..Input::default()
    }
}

/// Runs frames (time standing still) until the change being prepared is saved or
/// refused.
pub fn settle(editor: &mut Editor, buffer: &mut [u32]) {
    let started = Instant::now();
    while editor.is_preparing() {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "preparing never finished"
        );
        std::thread::sleep(Duration::from_millis(20));
        editor.frame(&Input::default(), 0.0, buffer);
    }
    editor.frame(&Input::default(), 0.0, buffer);
}

/// Presses at `from`, drags to `to` over a few frames and releases there.
pub fn drag(editor: &mut Editor, buffer: &mut [u32], from: Vec2, to: Vec2) {
    for k in 0..=8 {
        editor.frame(&mouse(from.lerp(to, k as f32 / 8.0), true), 0.0, buffer);
    }
    editor.frame(&mouse(to, false), 0.0, buffer);
}
