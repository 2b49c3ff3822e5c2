//! The rig J shows on a character whose scene gives no `[actor.skeleton]`: the one
//! `render --parts rig` and `inbetween new` find ([`crate::rig::find_rig`]), read from its
//! first two poses when J is turned on (on a thread of its own: at 1080 px it takes about
//! half a second). The document is offered it, so the first joint
//! dragged writes the whole rig, corrected, as the actor's `[actor.skeleton]`; from then on
//! J edits that written skeleton.
//!
//! A key-pose sequence (more than two poses) is shown the rig of the two poses J holds
//! (its first and second), but the scene format gives a skeleton's joints in two poses
//! only, so a drag there is refused by validation, with the format's reason.

use std::path::PathBuf;

use glam::Vec2;

use crate::raster::load_cut_out;
use crate::render::PreparedActor;
use crate::rig::find_rig;
use crate::scene::{ActorKind, Character, SkeletonSpec};

use super::joints::POSE_NAMES;
use super::{Editor, GREY, PREPARING, RED};

/// The rig found for one character, or why none was.
pub(super) struct FoundRig {
    /// The character it was found for, and its pose pictures then (a file changed by
    /// another program may have put another character in its place).
    pub actor: usize,
    pub poses: Vec<PathBuf>,
    /// Its skeleton (joints in each pose's picture pixels), or why none was found.
    pub rig: Result<SkeletonSpec, String>,
}

/// The rig of character `c`'s first two poses, as `render --parts rig` reads it, or why
/// there is none.
fn find_for(c: &Character) -> Result<SkeletonSpec, String> {
    if c.matte.as_ref().is_some_and(|m| m.skeleton.is_some()) {
        return Err(
            "its skeleton is the matte's template, aligned to each pose when it is \
                    prepared"
                .into(),
        );
    }
    if c.matte.is_some() {
        return Err(
            "its poses are cut out by a matte, and a rig is read from pictures with \
                    alpha (`matte.skeleton = \"biped\"` aligns a template instead)"
                .into(),
        );
    }
    let read = |k: usize| load_cut_out(&c.poses[k]).map_err(|e| e.to_string());
    let (a, b) = (read(0)?, read(1)?);
    find_rig([&a, &b], a.bottom_centre_origin_of(&b)).map(|rig| rig.skeleton)
}

impl Editor {
    /// The skeleton J shows on actor `i`: its written `[actor.skeleton]` (true), else the
    /// rig found for it (false).
    pub(super) fn shown_rig(&self, i: usize) -> Option<(&SkeletonSpec, bool)> {
        if let Some(written) = self.skeleton(i) {
            return Some((written, true));
        }
        let poses = match &self.document.scene().actors.get(i)?.kind {
            ActorKind::Character(c) => &c.poses,
            ActorKind::Prop(_) => return None,
        };
        match &self.found {
            Some(f) if f.actor == i && f.poses == *poses => f.rig.as_ref().ok().map(|s| (s, false)),
            _ => None,
        }
    }

    /// Starts finding the rig of character `i` on a thread of its own when its scene gives
    /// no skeleton (J turned on; a large picture takes a while, and the window keeps
    /// drawing meanwhile). [`Self::poll_found_rig`] takes the result in.
    pub(super) fn find_rig_for(&mut self, i: usize) {
        let ActorKind::Character(c) = &self.document.scene().actors[i].kind else {
            return;
        };
        if c.skeleton.is_some() {
            return;
        }
        let c = c.clone();
        let job = std::thread::Builder::new()
            .name("edit-find-rig".into())
            .spawn(move || find_for(&c));
        match job {
            Ok(job) => {
                self.finding = Some((i, job));
                self.say(PREPARING, format_args!("finding the rig..."));
            }
            Err(e) => self.found_rig(i, Err(format!("cannot start finding it: {e}"))),
        }
    }

    /// Whether the rig of a character is being found (J turned on a moment ago).
    pub fn is_finding_rig(&self) -> bool {
        self.finding.is_some()
    }

    /// Takes in a rig found on its thread (checked every frame; allocates nothing until
    /// it has finished).
    pub(super) fn poll_found_rig(&mut self) {
        if let Some((i, job)) = self.finding.take_if(|(_, job)| job.is_finished()) {
            let rig = job
                .join()
                .unwrap_or_else(|_| Err("finding it failed unexpectedly".into()));
            self.found_rig(i, rig);
        }
    }

    /// Keeps the rig found for character `i` (or why none was): offers it to the document,
    /// says so in the status line and in one log line.
    fn found_rig(&mut self, i: usize, rig: Result<SkeletonSpec, String>) {
        let actor = &self.document.scene().actors[i];
        let name = actor.name.clone();
        let pictures = match &actor.kind {
            ActorKind::Character(c) => c.poses.clone(),
            ActorKind::Prop(_) => Vec::new(),
        };
        let poses = pictures.len();
        let pose = match self.held_pose() {
            Some((held, pose)) if held == i => POSE_NAMES[pose],
            _ => POSE_NAMES[0],
        };
        match &rig {
            Ok(s) => {
                tracing::info!(
                    "edit: found the rig of {name}: {} joints, {} bones",
                    s.joints.len(),
                    s.bones.len()
                );
                self.document.offer_found_skeleton(i, s.clone());
                if poses > 2 {
                    self.say(
                        GREY,
                        format_args!(
                            "pose {pose}: the rig found in poses 1 and 2; a key-pose sequence \
                             takes no [actor.skeleton] (its joints are for two poses), so it is \
                             not saved"
                        ),
                    );
                } else {
                    self.say(
                        GREY,
                        format_args!(
                            "pose {pose}: the rig found ({} joints, not saved): drag a joint to \
                             correct it and save it as [actor.skeleton]",
                            s.joints.len()
                        ),
                    );
                }
            }
            Err(why) => {
                tracing::info!("edit: no rig found for {name}: {why}");
                self.say(
                    RED,
                    format_args!(
                        "pose {pose}: no rig found ({why}); its correspondences are shown"
                    ),
                );
            }
        }
        self.found = Some(FoundRig {
            actor: i,
            poses: pictures,
            rig,
        });
    }

    /// The joints J shows for character `actor` in `pose` (0: A, 1: B), in that pose's
    /// picture pixels, by name: its written skeleton's, else the rig found when J was
    /// turned on. For scripts and tests that check what J shows.
    pub fn rig_joints(&self, actor: usize, pose: usize) -> Vec<(String, Vec2)> {
        let pose = pose.min(1);
        let is_character = matches!(
            self.prepared.actors.get(actor),
            Some(PreparedActor::Character(_))
        );
        match self.shown_rig(actor).filter(|_| is_character) {
            Some((s, _)) => s
                .joints
                .iter()
                .map(|(name, both)| (name.clone(), both[pose]))
                .collect(),
            None => Vec::new(),
        }
    }

    /// The status line as shown now: for scripts and tests.
    pub fn status(&self) -> &str {
        self.status.as_str()
    }
}
