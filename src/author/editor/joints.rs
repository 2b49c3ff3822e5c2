//! A character's skeleton in the editor: J holds the selected character in pose A, then
//! pose B, drawn with its correspondences and parts (as `render --debug` draws them) and
//! its `[actor.skeleton]` bones and joints on top, or, without one, the rig the program
//! finds ([`super::found_rig`], drawn in its own colour until saved); a joint is dragged in
//! the pose held, and its new position (that pose's picture pixels) is saved once the
//! character has prepared with it.

use std::fmt::Write as _;

use glam::Vec2;

use crate::render::PreparedActor;
use crate::scene::{ActorKind, SkeletonSpec};

use super::super::canvas::Canvas;
use super::super::document::Edit;
use super::super::text::Line;
use super::{Drag, Editor, GREY, HANDLE_GRAB, PREPARING, WHITE};

/// A joint at rest, and a bone.
const JOINT: u32 = 0x0000_e0ff;
const BONE: u32 = 0x0000_a0c0;
/// A joint and a bone of a found rig not saved yet.
const FOUND_JOINT: u32 = 0x00ff_60ff;
const FOUND_BONE: u32 = 0x00c0_40c0;
/// Half the side of a joint's square handle, screen pixels.
const KNOB: i32 = 3;

/// The pose names the panel shows.
pub(super) const POSE_NAMES: [&str; 2] = ["A", "B"];

impl Editor {
    /// The selected character and the pose it is held in (J; matte mode holds pose A,
    /// where the rectangle is drawn), or `None` while it plays.
    pub(super) fn held_pose(&self) -> Option<(usize, usize)> {
        let i = self.selected?;
        let pose = match (self.pose_view, self.matte_mode) {
            (Some(pose), _) => pose,
            (None, true) => 0,
            (None, false) => return None,
        };
        matches!(
            self.prepared.actors.get(i),
            Some(PreparedActor::Character(_))
        )
        .then_some((i, pose))
    }

    /// Indices of actor `i`'s layers among all characters' layers (as
    /// [`crate::render::LayerPoses::phases`] orders them).
    pub(super) fn layer_range(&self, i: usize) -> std::ops::Range<usize> {
        let count = |a: &PreparedActor| match a {
            PreparedActor::Character(c) => c.layers.len(),
            PreparedActor::Prop(_) => 0,
        };
        let first = self.prepared.actors[..i].iter().map(count).sum();
        first..first + self.prepared.actors.get(i).map_or(0, count)
    }

    /// Where pose `pose`'s picture origin lies in actor `i`'s coordinates (pose B stands
    /// where preparation aligned it to pose A).
    fn pose_origin(&self, i: usize, pose: usize) -> Vec2 {
        match &self.prepared.actors[i] {
            PreparedActor::Character(c) => c
                .layers
                .first()
                .map_or(Vec2::ZERO, |l| l.sides()[pose].origin),
            PreparedActor::Prop(_) => Vec2::ZERO,
        }
    }

    /// The canvas point of picture point `p` of actor `i`'s pose `pose`.
    pub(super) fn pose_to_canvas(&self, i: usize, pose: usize, p: Vec2) -> Vec2 {
        let (at, scale) = self.placement(i);
        at + (self.pose_origin(i, pose) + p) * scale
    }

    /// The picture point of actor `i`'s pose `pose` under canvas point `c`.
    pub(super) fn canvas_to_pose(&self, i: usize, pose: usize, c: Vec2) -> Vec2 {
        let (at, scale) = self.placement(i);
        (c - at) / scale - self.pose_origin(i, pose)
    }

    /// Actor `i`'s `[actor.skeleton]` as saved.
    pub(super) fn skeleton(&self, i: usize) -> Option<&SkeletonSpec> {
        match &self.document.scene().actors.get(i)?.kind {
            ActorKind::Character(c) => c.skeleton.as_ref(),
            ActorKind::Prop(_) => None,
        }
    }

    /// Joint `j` of actor `i` in `pose` as shown now, and its colour: being dragged
    /// (white), being prepared (blue), refused (red), or as saved.
    fn shown_joint(&self, i: usize, j: usize, pose: usize) -> Option<(Vec2, u32)> {
        let this = |actor: usize, joint: usize, p: usize| (actor, joint, p) == (i, j, pose);
        if let Some(Drag::Joint {
            actor,
            joint,
            pose: p,
            at,
            ..
        }) = self.drag
            && this(actor, joint, p)
        {
            return Some((at, WHITE));
        }
        if let Some((
            Edit::Joint {
                actor,
                joint,
                pose: p,
                at,
            },
            rgb,
        )) = self.unsaved_edit()
            && this(actor, joint, p)
        {
            return Some((at, rgb));
        }
        let (rig, written) = self.shown_rig(i)?;
        let (_, both) = rig.joints.get(j)?;
        Some((both[pose], if written { JOINT } else { FOUND_JOINT }))
    }

    /// Joint `j` of the held pose on the output, with its colour.
    fn joint_on_screen(&self, i: usize, j: usize, pose: usize) -> Option<(Vec2, u32)> {
        let (at, rgb) = self.shown_joint(i, j, pose)?;
        Some((self.view.apply(self.pose_to_canvas(i, pose, at)), rgb))
    }

    /// Where joint `joint` of character `actor` in `pose` (0: A, 1: B) is drawn on the
    /// output while that pose is held, as saved or being dragged: for scripts and tests
    /// that drive the editor with a mouse.
    pub fn joint_position(&self, actor: usize, joint: usize, pose: usize) -> Option<Vec2> {
        let pose = pose.min(1);
        (actor < self.prepared.actors.len())
            .then(|| self.joint_on_screen(actor, joint, pose))
            .flatten()
            .map(|(p, _)| p)
    }

    /// The joint of the held pose nearest output point `m` (canvas point `p`), when a
    /// press there grabs one.
    pub(super) fn grab_joint(&self, m: Vec2, p: Vec2) -> Option<Drag> {
        let (i, pose) = self.held_pose()?;
        let count = self.shown_rig(i)?.0.joints.len();
        let (joint, _) = (0..count)
            .filter_map(|j| Some((j, self.joint_on_screen(i, j, pose)?.0.distance(m))))
            .filter(|&(_, d)| d <= HANDLE_GRAB)
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        let at = self.shown_joint(i, joint, pose)?.0;
        Some(Drag::Joint {
            actor: i,
            joint,
            pose,
            at,
            from: at,
            offset: at - self.canvas_to_pose(i, pose, p),
        })
    }

    /// Moves the joint being dragged to canvas point `p` (whole picture pixels).
    pub(super) fn drag_joint(&mut self, p: Vec2) {
        if let Some(Drag::Joint {
            actor,
            pose,
            offset,
            ..
        }) = self.drag
        {
            let to = (self.canvas_to_pose(actor, pose, p) + offset).round();
            if let Some(Drag::Joint { at, .. }) = &mut self.drag {
                *at = to;
            }
        }
    }

    /// Turns J: the selected character is held in pose A, then pose B, then plays.
    pub(super) fn cycle_pose_view(&mut self) {
        let character = self
            .selected
            .filter(|&i| matches!(self.prepared.actors[i], PreparedActor::Character(_)));
        let Some(i) = character else {
            self.say(GREY, format_args!("select a character first (click it)"));
            return;
        };
        self.matte_mode = false;
        self.pose_view = match self.pose_view {
            None => Some(0),
            Some(0) => Some(1),
            Some(_) => None,
        };
        let written = self.skeleton(i).is_some();
        match (self.pose_view, written) {
            (None, _) => self.say(GREY, format_args!("playing")),
            (Some(pose), true) => self.say(
                GREY,
                format_args!("pose {}: drag a joint to move it", POSE_NAMES[pose]),
            ),
            (Some(0), false) => self.find_rig_for(i),
            (Some(pose), false) if self.finding.as_ref().is_some_and(|f| f.0 == i) => self.say(
                PREPARING,
                format_args!("pose {}: still finding the rig...", POSE_NAMES[pose]),
            ),
            (Some(pose), false) if self.shown_rig(i).is_some() => self.say(
                GREY,
                format_args!(
                    "pose {}: the rig found (not saved): drag a joint to correct it",
                    POSE_NAMES[pose]
                ),
            ),
            (Some(pose), false) => self.say(
                GREY,
                format_args!(
                    "pose {}: no rig to drag (its correspondences are shown)",
                    POSE_NAMES[pose]
                ),
            ),
        }
    }

    /// The panel's line about the selected character `i`: the pose held, the joint
    /// dragged or the keys to reach them.
    pub(super) fn draw_character_line(&self, c: &mut Canvas, x: i32, y: i32, line: &mut Line) {
        let Some(i) = self.selected else { return };
        line.clear();
        let Some((_, pose)) = self.held_pose() else {
            let period = match &self.document.scene().actors[i].kind {
                ActorKind::Character(ch) => ch.period,
                ActorKind::Prop(_) => 0.0,
            };
            let _ = write!(
                line,
                "character, period {period} s   J: hold pose A / B (joints)   C: correspondences"
            );
            c.text(&self.atlas, x, y, line.as_str(), GREY);
            return;
        };
        let _ = write!(line, "pose {} held (J: next)", POSE_NAMES[pose]);
        let x = c.text(&self.atlas, x, y, line.as_str(), WHITE) + 12;
        let Some((skeleton, written)) = self.shown_rig(i) else {
            c.text(&self.atlas, x, y, "no skeleton, no rig found", GREY);
            return;
        };
        let shown = match self.drag {
            Some(Drag::Joint { joint, .. }) => Some(joint),
            _ => match self.unsaved_edit() {
                Some((Edit::Joint { joint, .. }, _)) => Some(joint),
                _ => None,
            },
        };
        match shown.and_then(|j| Some((j, self.shown_joint(i, j, pose)?))) {
            Some((j, (at, rgb))) => {
                line.clear();
                let name = &skeleton.joints[j].0;
                let _ = write!(line, "joint {name} [{}, {}]", at.x, at.y);
                c.text(&self.atlas, x, y, line.as_str(), rgb);
            }
            None => {
                line.clear();
                let what = if written { "joints" } else { "joints found" };
                let _ = write!(line, "{} {what}: drag one", skeleton.joints.len());
                c.text(&self.atlas, x, y, line.as_str(), GREY);
            }
        }
    }

    /// Draws the held pose's bones and joints.
    pub(super) fn draw_skeleton(&self, c: &mut Canvas) {
        let Some((i, pose)) = self.held_pose() else {
            return;
        };
        if self.matte_mode {
            return;
        }
        let Some((skeleton, written)) = self.shown_rig(i) else {
            return;
        };
        let bone = if written { BONE } else { FOUND_BONE };
        for &[a, b] in &skeleton.bones {
            if let (Some((pa, _)), Some((pb, _))) = (
                self.joint_on_screen(i, a, pose),
                self.joint_on_screen(i, b, pose),
            ) {
                c.line(pa, pb, bone);
            }
        }
        for j in 0..skeleton.joints.len() {
            if let Some((p, rgb)) = self.joint_on_screen(i, j, pose) {
                c.knob(p, KNOB, rgb);
            }
        }
    }
}
