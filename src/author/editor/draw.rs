//! The editor's overlays on the playing scene: the selection and its handles, the time
//! scrubber, the panel of the selected actor's values and the key help.

use std::fmt::Write as _;

use crate::scene::ActorKind;

use super::super::canvas::Canvas;
use super::super::document::{Edit, SwayKey};
use super::super::text::Line;
use super::{Drag, Editor, GREY, HANDLE, RED, SCRUB_HEIGHT, SCRUB_SECONDS, SELECTION, WHITE};

impl Editor {
    pub(super) fn draw_overlays(&self, out: &mut [u32]) {
        let (w, h) = self.view.out_size();
        let mut c = Canvas {
            buffer: out,
            width: w as usize,
            height: h as usize,
        };
        if let Some(i) = self.selected {
            let (lo, hi) = self.bounds(i);
            let (a, b) = (self.view.apply(lo), self.view.apply(hi));
            c.outline(a, b, SELECTION);
            if let Some(pivot) = self.pivot_on_canvas(i) {
                let grabbed = matches!(self.drag, Some(Drag::Pivot { .. }));
                c.handle(self.view.apply(pivot), if grabbed { WHITE } else { HANDLE });
            }
        }
        self.draw_skeleton(&mut c);
        self.draw_matte(&mut c);
        self.draw_scrubber(&mut c);
        self.draw_panel(&mut c);
        if self.help {
            self.draw_help(&mut c);
        }
    }

    pub(super) fn draw_scrubber(&self, c: &mut Canvas) {
        let (w, h) = (c.width as i32, c.height as i32);
        let top = h - SCRUB_HEIGHT;
        c.shade(0, top, w, h, 160);
        let span = SCRUB_SECONDS * self.fps as f64;
        let x = ((self.time / span) * w as f64) as i32;
        c.fill(0, top + 5, x, top + 9, GREY);
        c.fill(x - 1, top + 1, x + 2, h - 1, WHITE);
    }

    pub(super) fn draw_panel(&self, c: &mut Canvas) {
        let a = &self.atlas;
        let lh = a.line_height();
        let lines = 5;
        let panel_w = (c.width as i32).min(760);
        c.shade(0, 0, panel_w, 6 + lines * lh, 150);
        let (x0, mut y) = (8, 4);
        let mut line = Line::default();
        let name = self
            .document
            .path()
            .file_name()
            .map_or("", |n| n.to_str().unwrap_or(""));
        let state = if self.playing { "playing" } else { "paused" };
        let fps = if self.stats.frames > 1 && self.stats.work_s > 0.0 {
            self.stats.frames as f64 / self.stats.work_s
        } else {
            0.0
        };
        let _ = write!(
            line,
            "{name}  {state}  t {:.2} s   frame work {:.1} ms   H: keys",
            self.time / self.fps as f64,
            if fps > 0.0 { 1000.0 / fps } else { 0.0 }
        );
        c.text(a, x0, y, line.as_str(), WHITE);
        y += lh;
        let Some(i) = self.selected else {
            c.text(
                a,
                x0,
                y,
                "click an actor to select it; drag to move it",
                GREY,
            );
            c.text(a, x0, y + 3 * lh, self.status.as_str(), self.status_rgb);
            return;
        };
        let actor = &self.document.scene().actors[i];
        let (at, scale) = self.placement(i);
        let red = |edit: fn(&Edit) -> bool| self.rejected.is_some_and(|r| edit(&r.edit));
        let mut x = c.text(a, x0, y, &actor.name, SELECTION) + 12;
        line.clear();
        let _ = write!(line, "at [{}, {}]", at.x, at.y);
        x = c.text(
            a,
            x,
            y,
            line.as_str(),
            if red(|e| matches!(e, Edit::At(..))) {
                RED
            } else {
                WHITE
            },
        ) + 12;
        line.clear();
        let _ = write!(line, "scale {scale}");
        let scale_red = red(|e| matches!(e, Edit::Scale(..)));
        c.text(a, x, y, line.as_str(), if scale_red { RED } else { WHITE });
        y += lh;
        match &actor.kind {
            ActorKind::Prop(p) if p.sway.is_some() => {
                let pivot = self.pivot_of(i).unwrap_or_default();
                line.clear();
                let _ = write!(line, "pivot [{}, {}]", pivot.x, pivot.y);
                let pivot_red = red(|e| matches!(e, Edit::Pivot(..)));
                let mut x =
                    c.text(a, x0, y, line.as_str(), if pivot_red { RED } else { WHITE }) + 12;
                for (key, label, unit) in [
                    (SwayKey::Amplitude, "amplitude", " deg (A)"),
                    (SwayKey::Length, "length", " m (L)"),
                    (SwayKey::Damping, "damping", " /s (D)"),
                ] {
                    let v = self.sway_value(i, key).unwrap_or(0.0);
                    let is_red = self.rejected.is_some_and(
                        |r| matches!(r.edit, Edit::Sway(a, k, _) if a == i && k == key),
                    );
                    line.clear();
                    let _ = write!(line, "{label} {}{unit}", Rounded(v));
                    x = c.text(a, x, y, line.as_str(), if is_red { RED } else { WHITE }) + 12;
                }
            }
            ActorKind::Prop(_) => {
                c.text(a, x0, y, "does not sway", GREY);
            }
            ActorKind::Character(_) => self.draw_character_line(c, x0, y, &mut line),
        }
        y += lh;
        if self.matte_mode {
            self.draw_matte_line(c, x0, y, &mut line);
        }
        y += lh;
        c.text(a, x0, y, self.status.as_str(), self.status_rgb);
    }

    pub(super) fn draw_help(&self, c: &mut Canvas) {
        const HELP: [(&str, &str); 15] = [
            ("click", "select an actor (Tab: the next one)"),
            ("drag", "move it (its `at`)"),
            ("wheel", "scale it"),
            ("drag the handle", "move a sway's pivot"),
            (
                "J",
                "character: hold pose A, then B, to drag its joints (or the rig found)",
            ),
            ("C", "show characters' correspondences and parts"),
            ("M", "draw a matte rectangle (see the cut-out)"),
            ("A / Shift+A", "sway amplitude up / down (1 deg)"),
            ("L / Shift+L", "pendulum length up / down (0.1 m)"),
            ("D / Shift+D", "damping up / down (0.01 /s)"),
            ("Space", "play / pause (Left / Right: a frame)"),
            ("bottom strip", "scrub the time"),
            ("Ctrl+Z / Ctrl+Y", "undo / redo (each saves)"),
            ("H", "this help"),
            ("Q / Esc", "quit"),
        ];
        let a = &self.atlas;
        let lh = a.line_height();
        let keys_w = HELP.iter().map(|(k, _)| a.width(k)).max().unwrap_or(0) + 16;
        let w = keys_w + HELP.iter().map(|(_, d)| a.width(d)).max().unwrap_or(0) + 24;
        let h = HELP.len() as i32 * lh + 16;
        let (x0, y0) = ((c.width as i32 - w) / 2, (c.height as i32 - h) / 2);
        c.shade(x0, y0, x0 + w, y0 + h, 200);
        for (k, (key, what)) in HELP.iter().enumerate() {
            let y = y0 + 8 + k as i32 * lh;
            c.text(a, x0 + 12, y, key, SELECTION);
            c.text(a, x0 + 12 + keys_w, y, what, WHITE);
        }
    }
}

/// A sway value as the file writes it (up to three decimals, no trailing zeros).
struct Rounded(f64);

impl std::fmt::Display for Rounded {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        let r = (self.0 * 1000.0).round() / 1000.0;
        write!(f, "{r}")
    }
}
