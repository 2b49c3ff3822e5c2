//! The editor's link to its scene file: edits committed to the document (or refused with
//! the reason), undo and redo, changes that need preparing on a thread, and the live scene
//! brought back to the saved one.

use std::fmt::Write as _;

use crate::content::scene::motion::{MotionState, Rates, scene_motions};
use crate::error::InputError;
use crate::scene::{ActorKind, Scene};

use super::super::content::{EditorContent, PendingPreparation, prepares_differently};
use super::super::document::{Edit, SwayKey};
use super::{Editor, GREEN, GREY, PREPARING, RED, Rejected};

impl Editor {
    /// Makes the live scene the saved one again (after a save, an undo, or a rejected
    /// change) and switches the motion over, blending what changed.
    pub(super) fn sync_to_saved(&mut self) {
        let scene = self.document.scene().clone();
        for (i, actor) in scene.actors.iter().enumerate() {
            self.set_live_at(i, actor.at);
            self.set_live_scale(i, actor.scale);
            if let ActorKind::Prop(p) = &actor.kind
                && let Some(s) = &p.sway
            {
                self.set_live_pivot(i, s.pivot);
            }
        }
        match scene_motions(&scene, &self.prepared, &self.phase_models) {
            Ok(motions) => {
                let n = self.frame_index();
                if !self.motion.retarget(&self.motions, &motions, n) {
                    let rates = Rates {
                        scene: self.fps,
                        play: self.fps,
                    };
                    self.motion = MotionState::new(&motions, rates, scene.seed);
                }
                self.motions = motions;
            }
            Err(e) => self.say(RED, format_args!("{e}")),
        }
    }

    pub(super) fn say(&mut self, rgb: u32, message: std::fmt::Arguments) {
        self.status.clear();
        let _ = self.status.write_fmt(message);
        self.status_rgb = rgb;
    }

    /// Validates and saves `edit`; a change that does not validate is remembered (shown
    /// in red) and the live scene goes back to the saved one. A change to what is
    /// prepared is saved once its scene has prepared ([`Self::begin_preparation`]).
    pub(super) fn commit(&mut self, edit: Edit) {
        if edit.prepares() {
            self.begin_preparation(edit);
            return;
        }
        let before = self.document.scene().clone();
        let outside = self.document.outside_changes();
        let (prepared, phase_models) = (&self.prepared, &self.phase_models);
        let result = self.document.apply(edit, |scene| {
            scene_motions(scene, prepared, phase_models).map(|_| ())
        });
        match result {
            Ok(_) => {
                self.rejected = None;
                self.stats.saves += 1;
                let file = self.document.path().display().to_string();
                if self.document.outside_changes() != outside {
                    self.say(
                        GREEN,
                        format_args!("saved {file}, with the changes another program made to it"),
                    );
                } else {
                    self.say(GREEN, format_args!("saved {file}"));
                }
                self.prepare_again_if_changed(&before);
            }
            Err(e) => self.refuse(edit, e),
        }
        self.sync_to_saved();
    }

    /// Remembers `edit` as refused (its value shown in red) and says why.
    pub(super) fn refuse(&mut self, edit: Edit, why: InputError) {
        self.rejected = Some(Rejected { edit });
        self.say(RED, format_args!("not saved: {why}"));
    }

    /// The change the overlays show in place of the saved value: the one being prepared
    /// (in blue), else the last one refused (in red).
    pub(super) fn unsaved_edit(&self) -> Option<(Edit, u32)> {
        let preparing = self.pending.as_ref().and_then(|p| p.edit);
        preparing
            .map(|e| (e, PREPARING))
            .or(self.rejected.map(|r| (r.edit, RED)))
    }

    /// Starts preparing the scene `edit` makes, on its own thread; the change is saved
    /// when that succeeds and refused (shown in red) when it does not. One at a time.
    pub(super) fn begin_preparation(&mut self, edit: Edit) {
        if self.pending.is_some() {
            self.say(
                GREY,
                format_args!("still preparing the last change: try again once it is saved"),
            );
            self.sync_to_saved();
            return;
        }
        let started = self
            .document
            .preview(edit)
            .and_then(|(_, _, scene)| PendingPreparation::start(scene, Some(edit)));
        match started {
            Ok(pending) => {
                self.pending = Some(pending);
                self.rejected = None;
                let name = self.document.scene().actors[edit.actor()].name.clone();
                self.say(
                    PREPARING,
                    format_args!("preparing {name} with the change..."),
                );
            }
            Err(e) => {
                self.refuse(edit, e);
                self.sync_to_saved();
            }
        }
    }

    /// Takes in a preparation that has finished (checked every frame).
    pub(super) fn poll_preparation(&mut self) {
        if let Some(pending) = self.pending.take_if(|p| p.is_finished()) {
            self.finish_preparation(pending);
        }
    }

    /// Saves the change a preparation validated and swaps its pictures in, or shows why
    /// it failed (nothing saved, the last pictures keep playing).
    pub(super) fn finish_preparation(&mut self, pending: PendingPreparation) {
        let edit = pending.edit;
        let Some((result, prepared_for, seconds)) = pending.finish() else {
            let failed = InputError::file(
                self.document.path(),
                "preparing the changed scene failed unexpectedly",
            );
            match edit {
                Some(edit) => self.refuse(edit, failed),
                None => self.say(RED, format_args!("{failed}")),
            }
            self.sync_to_saved();
            return;
        };
        match (result, edit) {
            (Ok(content), Some(edit)) => match self.document.apply(edit, |_| Ok(())) {
                Ok(_) => {
                    self.install(content);
                    self.stats.saves += 1;
                    let file = self.document.path().display().to_string();
                    self.say(
                        GREEN,
                        format_args!("saved {file} (prepared in {seconds:.1} s)"),
                    );
                    tracing::info!("edit: prepared the change in {seconds:.2} s and saved {file}");
                }
                Err(e) => self.refuse(edit, e),
            },
            (Ok(content), None) => self.install(content),
            (Err(e), Some(edit)) => self.refuse(edit, e),
            (Err(e), None) => self.say(RED, format_args!("cannot prepare the saved scene: {e}")),
        }
        self.sync_to_saved();
        self.prepare_again_if_changed(&prepared_for);
    }

    /// Prepares the saved scene again (on its own thread) when it prepares differently
    /// from `before`: after an undo or redo, or when the file another program changed
    /// was taken as it is.
    pub(super) fn prepare_again_if_changed(&mut self, before: &Scene) {
        if self.pending.is_some() || !prepares_differently(before, self.document.scene()) {
            return;
        }
        match PendingPreparation::start(self.document.scene().clone(), None) {
            Ok(pending) => {
                self.pending = Some(pending);
                let _ = self.status.write_str("; preparing...");
            }
            Err(e) => self.say(RED, format_args!("{e}")),
        }
    }

    /// Plays newly prepared pictures; [`Self::sync_to_saved`] then moves the motion over.
    pub(super) fn install(&mut self, content: EditorContent) {
        self.prepared = content.prepared;
        self.phase_models = content.phase_models;
        self.sizes = content.sizes;
    }

    pub(super) fn undo_or_redo(&mut self, undo: bool) {
        if self.pending.is_some() {
            self.say(
                GREY,
                format_args!("still preparing the last change: undo once it is saved"),
            );
            return;
        }
        let before = self.document.scene().clone();
        let result = if undo {
            self.document.undo()
        } else {
            self.document.redo()
        };
        let word = if undo { "undo" } else { "redo" };
        match result {
            None => self.say(GREY, format_args!("nothing to {word}")),
            Some(Ok(_)) => {
                self.rejected = None;
                self.stats.saves += 1;
                let file = self.document.path().display().to_string();
                self.say(GREEN, format_args!("{word}: saved {file}"));
            }
            Some(Err(e)) => self.say(RED, format_args!("cannot {word}: {e}")),
        }
        self.sync_to_saved();
        self.prepare_again_if_changed(&before);
    }

    /// The sway value a key changes: a rejected attempt at it, else the saved value.
    pub(super) fn sway_value(&self, i: usize, key: SwayKey) -> Option<f64> {
        if let Some(Rejected {
            edit: Edit::Sway(a, k, v),
            ..
        }) = self.rejected
            && a == i
            && k == key
        {
            return Some(v);
        }
        match &self.document.scene().actors.get(i)?.kind {
            ActorKind::Prop(p) => p.sway.as_ref().map(|s| key.of(s)),
            ActorKind::Character(_) => None,
        }
    }

    pub(super) fn step_sway(&mut self, key: SwayKey, direction: i32, step: f64) {
        let Some(i) = self.selected else {
            self.say(GREY, format_args!("select a swaying prop first (click it)"));
            return;
        };
        match self.sway_value(i, key) {
            Some(v) => self.commit(Edit::Sway(i, key, v + step * direction as f64)),
            None => self.say(GREY, format_args!("this actor does not sway")),
        }
    }

    pub(super) fn frame_index(&self) -> u64 {
        self.time.max(0.0) as u64
    }
}
