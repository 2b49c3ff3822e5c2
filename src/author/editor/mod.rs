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
//! A change to what is prepared (a skeleton joint dragged in pose A or B, see [`joints`],
//! on a written skeleton or on the rig found for a character without one, see [`found_rig`];
//! a matte rectangle drawn, see [`matte_tool`]) is validated by preparing the changed scene
//! on a thread ([`PendingPreparation`]) while the last one keeps playing; it is saved, and
//! its pictures swapped in, when that succeeds.
//!
//! - `input`: keys, mouse and drags turned into changes;
//! - `sync`: edits saved through the document, undo, preparation on a thread;
//! - `draw`: the overlays, panel and help.

mod draw;
mod found_rig;
mod input;
mod joints;
mod matte_tool;
mod sync;

use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use glam::Vec2;

use crate::content::scene::motion::{ActorMotion, MotionState, Rates};
use crate::error::InputError;
use crate::raster::Pixmap;
use crate::render::{LayerPoses, Overlay, PreparedActor, PreparedScene, Renderer, Rotation, View};
use crate::scene::{Scene, SkeletonSpec};
use crate::trajectory::StoredSeries;

use super::content::{EditorContent, PendingPreparation};
use super::document::{Edit, SceneDocument};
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

use input::Drag;
pub use input::{Input, Keys};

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
    /// The rig found when J was last turned on for a character without a skeleton.
    found: Option<found_rig::FoundRig>,
    /// The character whose rig is being found, on its own thread.
    finding: Option<(usize, std::thread::JoinHandle<Result<SkeletonSpec, String>>)>,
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
            found: None,
            finding: None,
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

    /// One editor frame: acts on `input`, advances the clock by `dt` seconds when playing,
    /// draws the scene and the overlays into `out` (0RGB, the output size). Returns true
    /// when the user asked to quit (a pending wheel change is saved first). Allocates
    /// nothing unless a change is saved.
    pub fn frame(&mut self, input: &Input, dt: f64, out: &mut [u32]) -> bool {
        let started = Instant::now();
        self.poll_preparation();
        self.poll_found_rig();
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
}
