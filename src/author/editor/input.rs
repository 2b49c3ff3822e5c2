//! The editor's input: the keys and mouse of one frame, what a drag holds, and how each
//! becomes a selection, a live change or an edit (the wheel's scale saved once it settles).

use std::time::Instant;

use glam::Vec2;

use crate::render::PreparedActor;

use super::super::document::{Edit, SwayKey};
use super::{
    AMPLITUDE_STEP, DAMPING_STEP, Editor, HANDLE_GRAB, LENGTH_STEP, SCRUB_HEIGHT, SCRUB_SECONDS,
    WHEEL_SETTLE, WHEEL_STEP,
};

/// The keys pressed this frame, as the editor understands them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Keys {
    /// Space: play or pause.
    pub pause: bool,
    /// Left / Right arrows: one frame back or forward (pauses).
    pub step: i32,
    /// H: show or hide the key help.
    pub help: bool,
    /// Tab: select the next actor.
    pub next_actor: bool,
    /// A / Shift+A: raise or lower the selected prop's sway amplitude (+1 / -1).
    pub amplitude: i32,
    /// L / Shift+L: lengthen or shorten its pendulum.
    pub length: i32,
    /// D / Shift+D: raise or lower its damping.
    pub damping: i32,
    /// J: for the selected character, show pose A, then pose B (to drag skeleton joints
    /// on), then play again.
    pub pose_view: bool,
    /// C: show or hide characters' correspondences and parts (as `render --debug`).
    pub overlay: bool,
    /// M: on the selected actor, drag a matte rectangle (and see the cut-out) or move it
    /// again.
    pub matte: bool,
    /// Ctrl+Z.
    pub undo: bool,
    /// Ctrl+Y.
    pub redo: bool,
    /// Q or Esc.
    pub quit: bool,
}

/// One frame of input in window pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Input {
    /// Where the mouse is, when it is over the window.
    pub mouse: Option<Vec2>,
    /// Whether the left button is down.
    pub left: bool,
    /// Wheel notches turned this frame (up is positive).
    pub wheel: f32,
    /// Keys pressed.
    pub keys: Keys,
}

/// What a drag is moving.
#[derive(Clone, Copy, Debug)]
pub(super) enum Drag {
    /// An actor's `at`: where it was and where the mouse took hold (canvas pixels).
    Move {
        actor: usize,
        from: Vec2,
        grab: Vec2,
    },
    /// A sway's pivot (picture pixels), grabbed at a canvas point.
    Pivot {
        actor: usize,
        from: Vec2,
        grab: Vec2,
    },
    /// A skeleton joint of a character shown in pose `pose`: where it is now (picture
    /// pixels of that pose), where it was, and the offset from the mouse to it.
    Joint {
        actor: usize,
        joint: usize,
        pose: usize,
        at: Vec2,
        from: Vec2,
        offset: Vec2,
    },
    /// A matte rectangle being drawn, from corner to corner (picture pixels).
    Matte { actor: usize, from: Vec2, to: Vec2 },
    /// The time scrubber.
    Scrub,
}

impl Editor {
    /// Saves a wheel-turned scale once the wheel has been still for a moment (or now,
    /// when `now` is `None`: closing, or another action).
    pub(super) fn settle_wheel(&mut self, now: Option<Instant>) {
        if let Some((i, scale, at)) = self.wheel
            && now.is_none_or(|t| t.duration_since(at) >= WHEEL_SETTLE)
        {
            self.wheel = None;
            self.commit(Edit::Scale(i, scale));
        }
    }

    /// Acts on one frame of input: selection, drags, the wheel, keys. Returns true to
    /// quit.
    pub(super) fn handle(&mut self, input: &Input, now: Instant) -> bool {
        let keys = input.keys;
        let pressed = input.left && !self.was_left;
        let released = !input.left && self.was_left;
        self.was_left = input.left;
        if pressed || keys != Keys::default() {
            self.settle_wheel(None);
        }
        if let Some(m) = input.mouse {
            let p = self.to_canvas(m);
            let h = self.view.out_size().1 as f32;
            if pressed {
                self.drag = self.grab(m, p, h);
            }
            match self.drag {
                Some(Drag::Move { actor, from, grab }) => {
                    self.set_live_at(actor, (from + p - grab).round())
                }
                Some(Drag::Pivot { actor, from, grab }) => {
                    let scale = self.placement(actor).1;
                    self.set_live_pivot(actor, (from + (p - grab) / scale).round())
                }
                Some(Drag::Joint { .. }) => self.drag_joint(p),
                Some(Drag::Matte { .. }) => self.drag_matte(p),
                Some(Drag::Scrub) => self.scrub_to(m.x),
                None => {}
            }
        }
        if released {
            match self.drag.take() {
                Some(Drag::Move { actor, from, .. }) => {
                    let at = self.placement(actor).0;
                    if at != from {
                        self.commit(Edit::At(actor, at));
                    }
                }
                Some(Drag::Pivot { actor, from, .. }) => {
                    let pivot = self.pivot_of(actor);
                    if pivot != Some(from)
                        && let Some(pivot) = pivot
                    {
                        self.commit(Edit::Pivot(actor, pivot));
                    }
                }
                Some(Drag::Joint {
                    actor,
                    joint,
                    pose,
                    at,
                    from,
                    ..
                }) => {
                    if at != from {
                        self.commit(Edit::Joint {
                            actor,
                            joint,
                            pose,
                            at,
                        });
                    }
                }
                Some(Drag::Matte { actor, from, to }) => self.release_matte(actor, from, to),
                Some(Drag::Scrub) | None => {}
            }
        }
        if input.wheel != 0.0
            && let Some(i) = self.selected
        {
            let scale = self.wheel.map_or(self.placement(i).1, |(_, s, _)| s);
            let scale = ((scale * WHEEL_STEP.powf(input.wheel)) * 100.0).round() / 100.0;
            let scale = scale.max(0.01);
            self.set_live_scale(i, scale);
            self.wheel = Some((i, scale, now));
            // Said once per turn, not per frame: what a script (or a person reading the
            // log) waits for before it quits or signals the editor.
            tracing::info!(
                "edit: received a wheel turn: scale {scale}, saved once the wheel rests"
            );
        }
        self.settle_wheel(Some(now));
        self.handle_keys(keys);
        keys.quit
    }

    pub(super) fn handle_keys(&mut self, keys: Keys) {
        if keys.pause {
            self.playing = !self.playing;
        }
        if keys.step != 0 {
            self.playing = false;
            self.time = (self.time.floor() + keys.step as f64).max(0.0);
        }
        if keys.help {
            self.help = !self.help;
        }
        if keys.next_actor && !self.prepared.actors.is_empty() {
            let count = self.prepared.actors.len();
            self.select(Some(self.selected.map_or(0, |i| (i + 1) % count)));
        }
        if keys.pose_view {
            self.cycle_pose_view();
        }
        if keys.overlay {
            self.overlay = !self.overlay;
        }
        if keys.matte {
            self.toggle_matte_mode();
        }
        if keys.amplitude != 0 {
            self.step_sway(SwayKey::Amplitude, keys.amplitude, AMPLITUDE_STEP);
        }
        if keys.length != 0 {
            self.step_sway(SwayKey::Length, keys.length, LENGTH_STEP);
        }
        if keys.damping != 0 {
            self.step_sway(SwayKey::Damping, keys.damping, DAMPING_STEP);
        }
        if keys.undo {
            self.undo_or_redo(true);
        }
        if keys.redo {
            self.undo_or_redo(false);
        }
    }

    pub(super) fn pivot_of(&self, i: usize) -> Option<Vec2> {
        match &self.prepared.actors[i] {
            PreparedActor::Prop(p) => p.sway.map(|s| s.pivot),
            PreparedActor::Character(_) => None,
        }
    }

    /// Selects actor `i` (or none); the pose held and the matte mode belong to the last
    /// selection and end with it.
    pub(super) fn select(&mut self, i: Option<usize>) {
        if i != self.selected {
            self.pose_view = None;
            self.matte_mode = false;
        }
        self.selected = i;
    }

    /// What a press at output point `m` (canvas point `p`) takes hold of: the scrubber,
    /// a new matte rectangle (in matte mode), a joint of the pose held, the selected
    /// prop's pivot handle, or the topmost actor there (selecting it).
    pub(super) fn grab(&mut self, m: Vec2, p: Vec2, height: f32) -> Option<Drag> {
        if m.y >= height - SCRUB_HEIGHT as f32 {
            return Some(Drag::Scrub);
        }
        if self.matte_mode {
            return self.grab_matte(p);
        }
        if let Some(joint) = self.grab_joint(m, p) {
            return Some(joint);
        }
        if let Some(i) = self.selected
            && let Some(pivot) = self.pivot_on_canvas(i)
            && self.view.apply(pivot).distance(m) <= HANDLE_GRAB
        {
            let from = self.pivot_of(i)?;
            return Some(Drag::Pivot {
                actor: i,
                from,
                grab: p,
            });
        }
        self.select(self.actor_at(p));
        let i = self.selected?;
        Some(Drag::Move {
            actor: i,
            from: self.placement(i).0,
            grab: p,
        })
    }

    pub(super) fn scrub_to(&mut self, x: f32) {
        let w = self.view.out_size().0.max(1) as f32;
        self.time = ((x / w).clamp(0.0, 1.0) as f64) * SCRUB_SECONDS * self.fps as f64;
    }
}
