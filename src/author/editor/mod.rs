//! The scene editor's state and its per-frame work, apart from any window: input in, a
//! frame of 0RGB pixels out. [`super::window`] feeds it a minifb window's mouse and keys;
//! tests feed it scripted input.
//!
//! The editor plays the scene with the player's own motion and renderer. A drag moves the
//! picture at once by changing the prepared scene in place (an actor's `at`, `scale` and a
//! sway's pivot are drawing parameters, not preparation), so dragging re-prepares nothing
//! and allocates nothing; releasing the mouse turns the drag into one [`Edit`], which the
//! [`SceneDocument`] validates and saves. A value that does not validate is shown in red
//! with the reason, the live scene goes back to the saved one, and nothing is written.
//!
//! A change to what is prepared (a skeleton joint dragged in pose A or B, see [`joints`];
//! a matte rectangle drawn, see [`matte_tool`]) is validated by preparing the changed scene
//! on a thread ([`PendingPreparation`]) while the last one keeps playing; it is saved, and
//! its pictures swapped in, when that succeeds.

mod joints;
mod matte_tool;

use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use glam::Vec2;

use crate::error::InputError;
use crate::raster::Pixmap;
use crate::render::{LayerPoses, Overlay, PreparedActor, PreparedScene, Renderer, Rotation, View};
use crate::runtime::scene_motion::{ActorMotion, MotionState, Rates, scene_motions};
use crate::scene::{ActorKind, Scene};
use crate::trajectory::StoredSeries;

use super::canvas::Canvas;
use super::content::{EditorContent, PendingPreparation, prepares_differently};
use super::document::{Edit, SceneDocument, SwayKey};
use super::text::{GlyphAtlas, Line};

/// Seconds the time scrubber spans; playback loops over them.
pub const SCRUB_SECONDS: f64 = 30.0;
/// Height of the scrubber strip along the window's bottom edge.
const SCRUB_HEIGHT: i32 = 14;
/// Screen pixels from a pivot's handle within which a press grabs it.
const HANDLE_GRAB: f32 = 10.0;
/// The wheel scales by this per notch.
const WHEEL_STEP: f32 = 1.05;
/// Quiet time after the last wheel notch before the new scale is saved (one save per
/// turn of the wheel, not one per notch).
const WHEEL_SETTLE: Duration = Duration::from_millis(400);
/// Steps of the value keys.
const AMPLITUDE_STEP: f64 = 1.0;
const LENGTH_STEP: f64 = 0.1;
const DAMPING_STEP: f64 = 0.01;

const WHITE: u32 = 0x00f0_f0f0;
const GREY: u32 = 0x00a0_a0a0;
const GREEN: u32 = 0x0070_e070;
const RED: u32 = 0x00ff_5050;
const SELECTION: u32 = 0x00ff_d700;
const HANDLE: u32 = 0x00ff_7f00;
/// A change being prepared (not saved yet).
const PREPARING: u32 = 0x0080_c0ff;
/// What matte mode draws behind the actors in place of the background (premultiplied
/// RGBA): a flat green no photo has much of, so a cut-out's edge shows.
const MATTE_BACKDROP: [u8; 4] = [40, 120, 60, 255];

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
enum Drag {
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

/// The last change that did not validate: its value is shown in red (the status line
/// says why) until the next change.
#[derive(Clone, Copy, Debug)]
struct Rejected {
    edit: Edit,
}

/// Frame counts and times the editor reports when it closes.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameStats {
    /// Frames drawn.
    pub frames: u64,
    /// Seconds of per-frame work (input, motion, drawing, overlays), summed.
    pub work_s: f64,
    /// The longest frame's work, seconds.
    pub work_max_s: f64,
    /// Frames drawn while a drag was held, and the wall time between them.
    pub drag_frames: u64,
    /// Wall seconds from frame to frame while dragging (window presentation included).
    pub drag_s: f64,
    /// Saves made.
    pub saves: u64,
}

/// The editor: the scene file, its prepared pictures and motion, the selection and the
/// drag in progress, and the scratch it draws frames with.
pub struct Editor {
    document: SceneDocument,
    /// A change being prepared on its own thread (saved when it prepares).
    pending: Option<PendingPreparation>,
    prepared: PreparedScene,
    phase_models: Vec<Option<Vec<Arc<StoredSeries>>>>,
    motions: Vec<ActorMotion>,
    motion: MotionState,
    renderer: Renderer,
    pixmap: Pixmap,
    view: View,
    /// Each actor's picture sizes (pose A and B; a prop's picture twice).
    sizes: Vec<[Vec2; 2]>,
    fps: u32,
    /// Playback time in scene frames.
    time: f64,
    playing: bool,
    selected: Option<usize>,
    drag: Option<Drag>,
    was_left: bool,
    /// A scale turned by the wheel and not yet saved, and when it was last turned.
    wheel: Option<(usize, f32, Instant)>,
    rejected: Option<Rejected>,
    status: Line,
    status_rgb: u32,
    help: bool,
    /// The pose (0: A, 1: B) the selected character is held in, to drag joints on.
    pose_view: Option<usize>,
    /// Whether characters' correspondences and parts are drawn.
    overlay: bool,
    /// Whether a drag on the selected actor draws a matte rectangle.
    matte_mode: bool,
    /// This frame's poses, layer phases and offsets, with the held pose applied (kept
    /// between frames, so filling them allocates nothing).
    frame_poses: Vec<f64>,
    frame_phases: Vec<f64>,
    frame_offsets: Vec<Vec2>,
    atlas: GlyphAtlas,
    last_frame: Option<Instant>,
    stats: FrameStats,
}

impl Editor {
    /// Opens the scene at `path` for an output of `out` pixels: validates it as `play`
    /// does, prepares its pictures (loading the fitted model beside it, or fitting and
    /// saving it) and starts it playing.
    pub fn open(path: &Path, out: (u32, u32)) -> Result<Editor, InputError> {
        let document = SceneDocument::open(path)?;
        let scene = document.scene();
        let EditorContent {
            prepared,
            phase_models,
            motions,
            sizes,
        } = EditorContent::prepare(scene)?;
        let rates = Rates {
            scene: scene.fps,
            play: scene.fps,
        };
        let motion = MotionState::new(&motions, rates, scene.seed);
        let fps = scene.fps;
        Ok(Editor {
            view: View::fit(prepared.size, out, Rotation::None),
            pixmap: Pixmap::new(out.0, out.1),
            document,
            pending: None,
            prepared,
            phase_models,
            motions,
            motion,
            renderer: Renderer::parallel(),
            sizes,
            fps,
            time: 0.0,
            playing: true,
            selected: None,
            drag: None,
            was_left: false,
            wheel: None,
            rejected: None,
            status: Line::default(),
            status_rgb: GREY,
            help: false,
            pose_view: None,
            overlay: false,
            matte_mode: false,
            frame_poses: Vec::new(),
            frame_phases: Vec::new(),
            frame_offsets: Vec::new(),
            atlas: GlyphAtlas::new(15.0),
            last_frame: None,
            stats: FrameStats::default(),
        })
    }

    /// Saves what is still pending (a scale the wheel turned a moment ago, a change
    /// being prepared, which it waits for): call before closing.
    pub fn close(&mut self) {
        self.settle_wheel(None);
        if let Some(pending) = self.pending.take() {
            self.finish_preparation(pending);
        }
    }

    /// Whether a change is being prepared (and not yet saved).
    pub fn is_preparing(&self) -> bool {
        self.pending.is_some()
    }

    /// The scene as last saved.
    pub fn scene(&self) -> &Scene {
        self.document.scene()
    }

    /// The output size frames are drawn at.
    pub fn out_size(&self) -> (u32, u32) {
        self.view.out_size()
    }

    /// Frame counts and times so far.
    pub fn stats(&self) -> FrameStats {
        self.stats
    }

    /// Where canvas point `p` is on the output.
    pub fn to_screen(&self, p: Vec2) -> Vec2 {
        self.view.apply(p)
    }

    /// The canvas point under output point `m`.
    fn to_canvas(&self, m: Vec2) -> Vec2 {
        let (w, h) = self.view.out_size();
        let size = Vec2::new(self.prepared.size.0 as f32, self.prepared.size.1 as f32);
        (m - Vec2::new(w as f32, h as f32) * 0.5) / self.view.scale() + size * 0.5
    }

    /// An actor's live position and scale (what is drawn now).
    fn placement(&self, i: usize) -> (Vec2, f32) {
        match &self.prepared.actors[i] {
            PreparedActor::Character(c) => (c.at, c.scale),
            PreparedActor::Prop(p) => (p.at, p.scale),
        }
    }

    /// The canvas rectangle (min, max) actor `i` covers: its picture, or both poses of a
    /// character (pose B stands on pose A's bottom centre).
    fn bounds(&self, i: usize) -> (Vec2, Vec2) {
        let (at, scale) = self.placement(i);
        let [a, b] = self.sizes[i];
        let b_at = at + Vec2::new(a.x * 0.5 - b.x * 0.5, a.y - b.y) * scale;
        let lo = at.min(b_at);
        let hi = (at + a * scale).max(b_at + b * scale);
        (lo, hi)
    }

    /// The topmost actor whose rectangle holds canvas point `p`.
    fn actor_at(&self, p: Vec2) -> Option<usize> {
        (0..self.prepared.actors.len()).rev().find(|&i| {
            let (lo, hi) = self.bounds(i);
            p.cmpge(lo).all() && p.cmplt(hi).all()
        })
    }

    /// A prop's live pivot in canvas pixels, when it sways.
    fn pivot_on_canvas(&self, i: usize) -> Option<Vec2> {
        match &self.prepared.actors[i] {
            PreparedActor::Prop(p) => p.sway.map(|s| p.at + s.pivot * p.scale),
            PreparedActor::Character(_) => None,
        }
    }

    fn set_live_at(&mut self, i: usize, at: Vec2) {
        match &mut self.prepared.actors[i] {
            PreparedActor::Character(c) => c.at = at,
            PreparedActor::Prop(p) => p.at = at,
        }
    }

    fn set_live_scale(&mut self, i: usize, scale: f32) {
        match &mut self.prepared.actors[i] {
            PreparedActor::Character(c) => c.scale = scale,
            PreparedActor::Prop(p) => p.scale = scale,
        }
    }

    /// Moves a prop's pivot in the prepared scene and in its motion (which the renderer
    /// takes the sway geometry from), with the reach measured from the new pivot.
    fn set_live_pivot(&mut self, i: usize, pivot: Vec2) {
        if let PreparedActor::Prop(p) = &mut self.prepared.actors[i]
            && let Some(s) = &mut p.sway
        {
            s.pivot = pivot;
            s.reach = p
                .source
                .grid()
                .vertices()
                .map(|v| v.distance(pivot))
                .fold(0.0, f32::max);
            if let Some(m) = self.motions.get_mut(i) {
                m.sway = p.sway;
            }
        }
    }

    /// Makes the live scene the saved one again (after a save, an undo, or a rejected
    /// change) and switches the motion over, blending what changed.
    fn sync_to_saved(&mut self) {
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

    fn say(&mut self, rgb: u32, message: std::fmt::Arguments) {
        self.status.clear();
        let _ = self.status.write_fmt(message);
        self.status_rgb = rgb;
    }

    /// Validates and saves `edit`; a change that does not validate is remembered (shown
    /// in red) and the live scene goes back to the saved one. A change to what is
    /// prepared is saved once its scene has prepared ([`Self::begin_preparation`]).
    fn commit(&mut self, edit: Edit) {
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
    fn refuse(&mut self, edit: Edit, why: InputError) {
        self.rejected = Some(Rejected { edit });
        self.say(RED, format_args!("not saved: {why}"));
    }

    /// The change the overlays show in place of the saved value: the one being prepared
    /// (in blue), else the last one refused (in red).
    fn unsaved_edit(&self) -> Option<(Edit, u32)> {
        let preparing = self.pending.as_ref().and_then(|p| p.edit);
        preparing
            .map(|e| (e, PREPARING))
            .or(self.rejected.map(|r| (r.edit, RED)))
    }

    /// Starts preparing the scene `edit` makes, on its own thread; the change is saved
    /// when that succeeds and refused (shown in red) when it does not. One at a time.
    fn begin_preparation(&mut self, edit: Edit) {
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
    fn poll_preparation(&mut self) {
        if let Some(pending) = self.pending.take_if(|p| p.is_finished()) {
            self.finish_preparation(pending);
        }
    }

    /// Saves the change a preparation validated and swaps its pictures in, or shows why
    /// it failed (nothing saved, the last pictures keep playing).
    fn finish_preparation(&mut self, pending: PendingPreparation) {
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
    fn prepare_again_if_changed(&mut self, before: &Scene) {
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
    fn install(&mut self, content: EditorContent) {
        self.prepared = content.prepared;
        self.phase_models = content.phase_models;
        self.sizes = content.sizes;
    }

    fn undo_or_redo(&mut self, undo: bool) {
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
    fn sway_value(&self, i: usize, key: SwayKey) -> Option<f64> {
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

    fn step_sway(&mut self, key: SwayKey, direction: i32, step: f64) {
        let Some(i) = self.selected else {
            self.say(GREY, format_args!("select a swaying prop first (click it)"));
            return;
        };
        match self.sway_value(i, key) {
            Some(v) => self.commit(Edit::Sway(i, key, v + step * direction as f64)),
            None => self.say(GREY, format_args!("this actor does not sway")),
        }
    }

    fn frame_index(&self) -> u64 {
        self.time.max(0.0) as u64
    }

    /// Saves a wheel-turned scale once the wheel has been still for a moment (or now,
    /// when `now` is `None`: closing, or another action).
    fn settle_wheel(&mut self, now: Option<Instant>) {
        if let Some((i, scale, at)) = self.wheel
            && now.is_none_or(|t| t.duration_since(at) >= WHEEL_SETTLE)
        {
            self.wheel = None;
            self.commit(Edit::Scale(i, scale));
        }
    }

    /// Acts on one frame of input: selection, drags, the wheel, keys. Returns true to
    /// quit.
    fn handle(&mut self, input: &Input, now: Instant) -> bool {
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
        }
        self.settle_wheel(Some(now));
        self.handle_keys(keys);
        keys.quit
    }

    fn handle_keys(&mut self, keys: Keys) {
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

    fn pivot_of(&self, i: usize) -> Option<Vec2> {
        match &self.prepared.actors[i] {
            PreparedActor::Prop(p) => p.sway.map(|s| s.pivot),
            PreparedActor::Character(_) => None,
        }
    }

    /// Selects actor `i` (or none); the pose held and the matte mode belong to the last
    /// selection and end with it.
    fn select(&mut self, i: Option<usize>) {
        if i != self.selected {
            self.pose_view = None;
            self.matte_mode = false;
        }
        self.selected = i;
    }

    /// What a press at output point `m` (canvas point `p`) takes hold of: the scrubber,
    /// a new matte rectangle (in matte mode), a joint of the pose held, the selected
    /// prop's pivot handle, or the topmost actor there (selecting it).
    fn grab(&mut self, m: Vec2, p: Vec2, height: f32) -> Option<Drag> {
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

    fn scrub_to(&mut self, x: f32) {
        let w = self.view.out_size().0.max(1) as f32;
        self.time = ((x / w).clamp(0.0, 1.0) as f64) * SCRUB_SECONDS * self.fps as f64;
    }

    /// One editor frame: acts on `input`, advances the clock by `dt` seconds when playing,
    /// draws the scene and the overlays into `out` (0RGB, the output size). Returns true
    /// when the user asked to quit (a pending wheel change is saved first). Allocates
    /// nothing unless a change is saved.
    pub fn frame(&mut self, input: &Input, dt: f64, out: &mut [u32]) -> bool {
        let started = Instant::now();
        self.poll_preparation();
        let quit = self.handle(input, started);
        if quit {
            self.close();
        }
        if self.playing {
            let span = SCRUB_SECONDS * self.fps as f64;
            self.time = (self.time + dt * self.fps as f64) % span;
        }
        let n = self.frame_index();
        let held = self
            .held_pose()
            .map(|(i, pose)| (i, pose, self.layer_range(i)));
        let frame = self.motion.sample(&self.motions, n);
        self.frame_poses.clear();
        self.frame_poses.extend_from_slice(frame.poses);
        self.frame_phases.clear();
        self.frame_phases.extend_from_slice(frame.layers.phases);
        self.frame_offsets.clear();
        self.frame_offsets.extend_from_slice(frame.layers.offsets);
        if let Some((i, pose, layers)) = held.clone() {
            self.frame_poses[i] = pose as f64;
            if let Some(phases) = self.frame_phases.get_mut(layers) {
                phases.fill(pose as f64);
            }
            if let Some(offset) = self.frame_offsets.get_mut(i) {
                *offset = Vec2::ZERO;
            }
        }
        let layers = LayerPoses {
            phases: &self.frame_phases,
            offsets: &self.frame_offsets,
        };
        // In matte mode the actors are drawn over a flat backdrop: the cut-out shows as it is.
        let backdrop = self.matte_mode.then(|| {
            let kept = (
                self.prepared.background.take(),
                self.prepared.background_color,
            );
            self.prepared.background_color = MATTE_BACKDROP;
            kept
        });
        self.renderer.render_layered(
            &self.prepared,
            &self.frame_poses,
            frame.sways,
            layers,
            &self.view,
            [0, 0, 0, 255],
            &mut self.pixmap,
        );
        if let Some((background, colour)) = backdrop {
            self.prepared.background = background;
            self.prepared.background_color = colour;
        }
        if self.overlay || held.is_some() {
            let overlay = Overlay {
                grid: true,
                contours: true,
            };
            self.renderer.draw_overlay(
                &self.prepared,
                &self.frame_poses,
                layers,
                &self.view,
                overlay,
                &mut self.pixmap,
            );
        }
        for (px, o) in self.pixmap.data().chunks_exact(4).zip(out.iter_mut()) {
            *o = (px[0] as u32) << 16 | (px[1] as u32) << 8 | px[2] as u32;
        }
        self.draw_overlays(out);
        let work = started.elapsed().as_secs_f64();
        let s = &mut self.stats;
        s.frames += 1;
        s.work_s += work;
        s.work_max_s = s.work_max_s.max(work);
        if matches!(
            self.drag,
            Some(Drag::Move { .. } | Drag::Pivot { .. } | Drag::Joint { .. } | Drag::Matte { .. })
        ) && let Some(last) = self.last_frame
        {
            s.drag_frames += 1;
            s.drag_s += started.duration_since(last).as_secs_f64();
        }
        self.last_frame = Some(started);
        quit
    }

    fn draw_overlays(&self, out: &mut [u32]) {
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

    fn draw_scrubber(&self, c: &mut Canvas) {
        let (w, h) = (c.width as i32, c.height as i32);
        let top = h - SCRUB_HEIGHT;
        c.shade(0, top, w, h, 160);
        let span = SCRUB_SECONDS * self.fps as f64;
        let x = ((self.time / span) * w as f64) as i32;
        c.fill(0, top + 5, x, top + 9, GREY);
        c.fill(x - 1, top + 1, x + 2, h - 1, WHITE);
    }

    fn draw_panel(&self, c: &mut Canvas) {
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

    fn draw_help(&self, c: &mut Canvas) {
        const HELP: [(&str, &str); 15] = [
            ("click", "select an actor (Tab: the next one)"),
            ("drag", "move it (its `at`)"),
            ("wheel", "scale it"),
            ("drag the handle", "move a sway's pivot"),
            ("J", "character: hold pose A, then B, to drag its joints"),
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
