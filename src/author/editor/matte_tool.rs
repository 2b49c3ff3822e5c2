//! Matte rectangles in the editor: M on the selected actor draws the scene over a flat
//! backdrop (so the cut-out shows as it is) and a drag draws the rectangle around the
//! subject, in the picture's pixels (pose A's for a character). The new `matte.rect` is
//! saved once the actor has been matted with it, and the cut-out (and the clean plate
//! behind it) swapped in.

use std::fmt::Write as _;

use std::path::Path;

use glam::Vec2;

use crate::raster::load_picture;
use crate::scene::ActorKind;

use super::super::canvas::Canvas;
use super::super::document::Edit;
use super::super::text::Line;
use super::{Drag, Editor, GREY, HANDLE, WHITE};

/// The smallest rectangle the matte takes (as the scene file checks it).
const MIN_SIDE: f32 = 3.0;

/// A rectangle `x, y, w, h` as its two corners.
fn corners(r: [u32; 4]) -> (Vec2, Vec2) {
    let lo = Vec2::new(r[0] as f32, r[1] as f32);
    (lo, lo + Vec2::new(r[2] as f32, r[3] as f32))
}

/// Whether the picture at `path` has pixels that are not opaque (read when matte mode
/// starts, not every frame; an unreadable picture counts as opaque, its preparation will
/// say what is wrong).
fn has_alpha(path: &Path) -> bool {
    load_picture(path).is_ok_and(|p| p.data().chunks_exact(4).any(|px| px[3] < 255))
}

impl Editor {
    /// Turns M: matte mode on the selected actor, or off.
    pub(super) fn toggle_matte_mode(&mut self) {
        let Some(i) = self.selected else {
            self.say(GREY, format_args!("select an actor first (click it)"));
            return;
        };
        self.pose_view = None;
        self.matte_mode = !self.matte_mode;
        if !self.matte_mode {
            self.say(
                GREY,
                format_args!("matte mode off: drags move actors again"),
            );
            return;
        }
        let actor = &self.document.scene().actors[i];
        let (picture, matted) = match &actor.kind {
            ActorKind::Character(c) => (&c.poses[0], c.matte.is_some()),
            ActorKind::Prop(p) => (&p.picture, p.matte.is_some()),
        };
        let message = if !matted && has_alpha(picture) {
            format!(
                "matte on {}: its picture has alpha already, which a matte replaces (for \
                 pictures without alpha); drag to do so anyway (M: done)",
                actor.name
            )
        } else {
            format!(
                "matte on {}: drag a rectangle around the subject (M: done)",
                actor.name
            )
        };
        self.say(GREY, format_args!("{message}"));
    }

    /// Picture point (of pose A) under canvas point `p`, whole pixels inside the picture.
    fn matte_point(&self, i: usize, p: Vec2) -> Vec2 {
        let size = self.sizes[i][0];
        self.canvas_to_pose(i, 0, p).round().clamp(Vec2::ZERO, size)
    }

    /// A press in matte mode starts a rectangle on the selected actor.
    pub(super) fn grab_matte(&self, p: Vec2) -> Option<Drag> {
        let i = self.selected?;
        let at = self.matte_point(i, p);
        Some(Drag::Matte {
            actor: i,
            from: at,
            to: at,
        })
    }

    /// Moves the rectangle's second corner to canvas point `p`.
    pub(super) fn drag_matte(&mut self, p: Vec2) {
        if let Some(Drag::Matte { actor, .. }) = self.drag {
            let corner = self.matte_point(actor, p);
            if let Some(Drag::Matte { to, .. }) = &mut self.drag {
                *to = corner;
            }
        }
    }

    /// A rectangle drawn from `from` to `to` becomes the actor's `matte.rect` (after it
    /// has matted); one too small to hold a subject is only explained.
    pub(super) fn release_matte(&mut self, actor: usize, from: Vec2, to: Vec2) {
        let (lo, hi) = (from.min(to), from.max(to));
        let side = hi - lo;
        if side.x < MIN_SIDE || side.y < MIN_SIDE {
            self.say(
                GREY,
                format_args!("drag a rectangle around the subject (at least 3 x 3 pixels)"),
            );
            return;
        }
        let rect = [lo.x as u32, lo.y as u32, side.x as u32, side.y as u32];
        self.commit(Edit::MatteRect(actor, rect));
    }

    /// Actor `i`'s matte rectangle as shown now (picture corners) and its colour: being
    /// drawn, being prepared, refused, or as saved (the whole picture for a matte without
    /// a rectangle); `None` without a matte.
    fn shown_matte(&self, i: usize) -> Option<((Vec2, Vec2), u32)> {
        if let Some(Drag::Matte { actor, from, to }) = self.drag
            && actor == i
        {
            return Some(((from.min(to), from.max(to)), WHITE));
        }
        if let Some((Edit::MatteRect(actor, r), rgb)) = self.unsaved_edit()
            && actor == i
        {
            return Some((corners(r), rgb));
        }
        let matte = match &self.document.scene().actors.get(i)?.kind {
            ActorKind::Character(c) => c.matte.as_ref(),
            ActorKind::Prop(p) => p.matte.as_ref(),
        }?;
        let whole = (Vec2::ZERO, self.sizes[i][0]);
        Some((matte.rect.map_or(whole, corners), HANDLE))
    }

    /// Draws the selected actor's matte rectangle in matte mode.
    pub(super) fn draw_matte(&self, c: &mut Canvas) {
        let (true, Some(i)) = (self.matte_mode, self.selected) else {
            return;
        };
        if let Some(((lo, hi), rgb)) = self.shown_matte(i) {
            let screen = |p: Vec2| self.view.apply(self.pose_to_canvas(i, 0, p));
            c.outline(screen(lo), screen(hi), rgb);
        }
    }

    /// The panel's line in matte mode: the rectangle and what happens to it.
    pub(super) fn draw_matte_line(&self, c: &mut Canvas, x: i32, y: i32, line: &mut Line) {
        let Some(i) = self.selected else { return };
        line.clear();
        match self.shown_matte(i) {
            Some(((lo, hi), rgb)) => {
                let side = hi - lo;
                let _ = write!(
                    line,
                    "matte rect [{}, {}, {}, {}]   drag a new one; M: done",
                    lo.x, lo.y, side.x, side.y
                );
                c.text(&self.atlas, x, y, line.as_str(), rgb);
            }
            None => {
                let _ = write!(line, "no matte yet: drag a rectangle around the subject");
                c.text(&self.atlas, x, y, line.as_str(), GREY);
            }
        }
    }
}
