//! Rendering: a prepared scene plus one pose value per actor becomes one frame.
//!
//! [`PreparedScene`] is what [`crate::prepare`] made of a scene, once: each actor's
//! pictures cut into layers with their warp grids, BLOESS coefficients and contour paths
//! (this module holds those types and the geometry that reads them, never the offline
//! algorithms that find them: nothing here imports matte, parts, rig, correspond or
//! regress, or fits key-motions). [`Renderer`] draws a frame for given poses (a
//! character's phase s in [0, 1] along A -> B, or its position k + s along a sequence; a
//! prop's sway angle) into a caller-owned pixmap through a [`View`]; it reuses its scratch
//! buffers, so steady-state rendering allocates nothing. Neither sees a thread or a clock:
//! the runtime decides which poses to draw when.

mod band;
mod band_worker;
mod character;
mod overlay;
mod paths;
mod pose_b_samples;
mod pose_side;
mod prepared;
mod retained;
mod sway;
mod vertex_paths;
mod view;

pub use character::{
    Blend, ComponentPairs, PoseSequence, PoseStep, PreparedCharacter, PreparedLayer,
};
pub use paths::PointPaths;
pub use pose_side::PoseSide;
pub use prepared::{PreparedActor, PreparedProp, PreparedScene, PreparedSway};
pub use sway::{reach, sway_vertices};
pub use view::{Rotation, View};

use glam::Vec2;

use std::sync::Mutex;

use crate::raster::Pixmap;
use crate::warp;
use band::{Band, Frame};
use band_worker::BandWorker;
use retained::{Footprint, RetainedFrames};

/// Reusable buffers for drawing frames: sized on first use, then reused.
///
/// A renderer made with [`Renderer::parallel`] draws each frame in two bands of rows at
/// once, on the calling thread and a worker thread of its own, byte for byte the frame
/// [`Renderer::new`] draws on one thread.
#[derive(Debug, Default)]
pub struct Renderer {
    /// The debug overlay's contour points (scratch).
    point_target: Vec<Vec2>,
    /// The background's grid vertices in output pixels (scratch).
    vertices: Vec<Vec2>,
    base: Option<BaseFrame>,
    /// The output buffers drawn lately and where their actors went.
    retained: RetainedFrames<BaseKey>,
    /// Scratch of the top band (the whole frame on one thread) and of the bottom band.
    bands: [Band; 2],
    /// Whether to draw frames in two bands on two threads.
    split: bool,
    /// Draws one of the two bands while the caller draws the other (started with the
    /// first split frame, so a renderer that never draws starts no thread).
    worker: Option<BandWorker>,
    /// Where the last frame's actors went: the bands are split so each gets half of it.
    last_footprint: Footprint,
}

/// Fewest rows of a frame worth splitting into two bands.
const MIN_SPLIT_ROWS: u32 = 64;

/// What every frame starts from before its actors are drawn (the cleared output, the
/// background colour and the background picture through the view), kept between frames:
/// it only changes with the scene, the view or the clear colour, and drawing a 1080p
/// background every frame costs more than copying it.
#[derive(Debug)]
struct BaseFrame {
    key: BaseKey,
    pixels: Pixmap,
}

/// Everything a [`BaseFrame`] depends on.
#[derive(Clone, Copy, Debug, PartialEq)]
struct BaseKey {
    out_size: (u32, u32),
    view: View,
    clear: [u8; 4],
    canvas: (u32, u32),
    background_color: [u8; 4],
    background: Option<u64>,
}

/// What moves inside and with characters besides each actor's one pose.
#[derive(Clone, Copy, Debug, Default)]
pub struct LayerPoses<'a> {
    /// Every character layer's phase: characters in scene order, each one's layers in
    /// painter's order. Empty: every layer at its character's pose.
    pub phases: &'a [f64],
    /// Canvas pixels each actor is moved by (a character following a path), in scene
    /// order. Empty: none moves.
    pub offsets: &'a [Vec2],
}

/// Debug overlays drawn on top of a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Overlay {
    /// Draw each layer's warped grid.
    pub grid: bool,
    /// Draw contours and correspondence lines.
    pub contours: bool,
}

impl Renderer {
    /// A renderer with empty scratch buffers.
    pub fn new() -> Self {
        Renderer::default()
    }

    /// A renderer that draws each frame in two bands at once, on the calling thread and a
    /// worker thread it starts with its first frame, when this machine has two cores or
    /// more (else, or when the thread cannot be started, it draws like [`Renderer::new`]).
    /// For real-time output at high resolution: a 1080p frame then costs about half its
    /// single-core time.
    pub fn parallel() -> Self {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        Renderer {
            split: cores >= 2,
            ..Renderer::default()
        }
    }

    /// Starts the band worker on first use; whether there is one.
    fn start_worker(&mut self) -> bool {
        if self.split && self.worker.is_none() {
            match BandWorker::spawn() {
                Ok(worker) => self.worker = Some(worker),
                Err(e) => {
                    tracing::warn!("drawing frames on one thread: cannot start a worker: {e}");
                    self.split = false;
                }
            }
        }
        self.worker.is_some()
    }

    /// Draws `scene` with one pose per actor (`poses[i]` for `scene.actors[i]`: a phase for
    /// characters, a sway angle in radians for props) into `out` through `view`. The output
    /// is first cleared to `clear` (straight RGBA): transparent for files, black for screens.
    pub fn render(
        &mut self,
        scene: &PreparedScene,
        poses: &[f64],
        view: &View,
        clear: [u8; 4],
        out: &mut Pixmap,
    ) {
        self.render_swayed(scene, poses, &[], view, clear, out);
    }

    /// [`Renderer::render`] with the sway geometry of some props replaced: `sways[i]`, when
    /// given, is used for prop `scene.actors[i]` instead of its scene sway (a retarget moves
    /// the pivot or the bend without re-preparing the picture).
    ///
    /// When `out` is a buffer this renderer drew lately and nobody changed since (a frame
    /// pool's buffer coming round again), only the rectangles its actors covered are
    /// restored from the base; any other buffer gets the whole base.
    pub fn render_swayed(
        &mut self,
        scene: &PreparedScene,
        poses: &[f64],
        sways: &[Option<PreparedSway>],
        view: &View,
        clear: [u8; 4],
        out: &mut Pixmap,
    ) {
        let layers = LayerPoses::default();
        self.render_layered(scene, poses, sways, layers, view, clear, out);
    }

    /// [`Renderer::render_swayed`] with every character layer at its own phase and every
    /// actor moved by an offset ([`LayerPoses`]): what playback draws when layers follow
    /// their own trajectories and characters follow a path.
    #[allow(clippy::too_many_arguments)]
    pub fn render_layered(
        &mut self,
        scene: &PreparedScene,
        poses: &[f64],
        sways: &[Option<PreparedSway>],
        layers: LayerPoses,
        view: &View,
        clear: [u8; 4],
        out: &mut Pixmap,
    ) {
        let key = BaseKey {
            out_size: (out.width(), out.height()),
            view: *view,
            clear,
            canvas: scene.size,
            background_color: scene.background_color,
            background: scene.background.as_ref().map(|bg| bg.id()),
        };
        let base = match self.base.take() {
            Some(base) if base.key == key => base,
            stale => {
                let mut pixels = match stale {
                    Some(b) if (b.pixels.width(), b.pixels.height()) == key.out_size => b.pixels,
                    _ => Pixmap::new(key.out_size.0, key.out_size.1),
                };
                self.draw_base(scene, view, clear, &mut pixels);
                BaseFrame { key, pixels }
            }
        };
        let old_stamp = out.stamp();
        let restore = self.retained.footprint(old_stamp, &key);
        let frame = Frame {
            scene,
            poses,
            sways,
            layers,
            view,
            base: &base.pixels,
            restore: restore.as_ref(),
        };
        let height = out.height();
        let split = self.last_footprint.balanced_split(height);
        let two_bands = height >= MIN_SPLIT_ROWS && self.start_worker();
        let [top, bottom] = &mut self.bands;
        match self.worker.as_mut().filter(|_| two_bands) {
            Some(worker) => {
                let (upper, lower) = out.rows_mut().split_at(split);
                let parts = [Mutex::new((top, upper)), Mutex::new((bottom, lower))];
                worker.run(parts.len(), &|i| {
                    let mut part = parts[i].lock().unwrap_or_else(|e| e.into_inner());
                    let (band, rows) = &mut *part;
                    band.draw(&frame, rows);
                });
            }
            _ => top.draw(&frame, &mut out.rows_mut()),
        }
        self.last_footprint = self.bands[0].footprint;
        self.base = Some(base);
        self.retained
            .record(old_stamp, out.stamp(), key, self.last_footprint);
    }

    /// Draws what [`BaseFrame`] keeps: `clear`, the background colour, the background.
    fn draw_base(&mut self, scene: &PreparedScene, view: &View, clear: [u8; 4], out: &mut Pixmap) {
        fill(out, [0, 0, out.width(), out.height()], clear);
        let (x0, y0, x1, y1) = view.canvas_bounds();
        if scene.background_color[3] > 0 {
            fill(out, [x0, y0, x1, y1], scene.background_color);
        }
        if let Some(bg) = &scene.background {
            self.draw_background(bg, scene.size, view, out);
        }
    }

    fn draw_background(
        &mut self,
        bg: &warp::WarpSource,
        canvas: (u32, u32),
        view: &View,
        out: &mut Pixmap,
    ) {
        let size = bg.grid().max();
        let sx = canvas.0 as f32 / size.x;
        let sy = canvas.1 as f32 / size.y;
        self.vertices.clear();
        self.vertices.extend(
            bg.grid()
                .vertices()
                .map(|v| view.apply(Vec2::new(v.x * sx, v.y * sy))),
        );
        warp::warp(bg, &self.vertices, warp::Blend::Over(out));
    }
}

/// Fills the rectangle `[x0, y0, x1, y1)` of `out` with a straight RGBA colour (replacing,
/// not compositing: it starts a frame or a background).
fn fill(out: &mut Pixmap, rect: [u32; 4], rgba: [u8; 4]) {
    let a = rgba[3] as u32;
    let px = [
        crate::raster::mul_div_255(rgba[0] as u32, a),
        crate::raster::mul_div_255(rgba[1] as u32, a),
        crate::raster::mul_div_255(rgba[2] as u32, a),
        rgba[3],
    ];
    let w = out.width() as usize;
    let [x0, y0, x1, y1] = rect.map(|v| v as usize);
    let data = out.data_mut();
    for y in y0..y1 {
        for p in data[(y * w + x0) * 4..(y * w + x1) * 4].chunks_exact_mut(4) {
            p.copy_from_slice(&px);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::warp::{Edges, WarpSource};

    /// A scene of just a background picture filled with `rgba` (straight) over a colour.
    fn backdrop(rgba: [u8; 4]) -> PreparedScene {
        let data = [rgba; 12 * 8].concat();
        let picture = Pixmap::from_straight(12, 8, data).unwrap();
        PreparedScene {
            size: (12, 8),
            fps: 30,
            seed: 0,
            background: Some(WarpSource::whole(&picture, Edges::Extend)),
            background_color: [10, 20, 30, 255],
            actors: Vec::new(),
        }
    }

    fn fresh_render(scene: &PreparedScene, view: &View, clear: [u8; 4]) -> Pixmap {
        let mut out = Pixmap::new(40, 30);
        Renderer::new().render(scene, &[], view, clear, &mut out);
        out
    }

    #[test]
    fn the_kept_base_frame_follows_scene_view_and_clear_colour() {
        let (red, blue) = (backdrop([200, 0, 0, 255]), backdrop([0, 0, 200, 128]));
        let wide = View::fit((12, 8), (40, 30), Rotation::None);
        let turned = View::fit((12, 8), (40, 30), Rotation::Cw90);
        let black = [0, 0, 0, 255];
        let mut renderer = Renderer::new();
        let mut out = Pixmap::new(40, 30);
        let cases = [
            (&red, wide, black),
            (&red, wide, black),
            (&blue, wide, black),
            (&blue, turned, black),
            (&blue, turned, [0; 4]),
            (&red, wide, black),
        ];
        for (scene, view, clear) in cases {
            renderer.render(scene, &[], &view, clear, &mut out);
            assert_eq!(out, fresh_render(scene, &view, clear));
        }
        let same_pixels_new_source = backdrop([0, 0, 200, 128]);
        renderer.render(&same_pixels_new_source, &[], &wide, black, &mut out);
        assert_eq!(out, fresh_render(&blue, &wide, black));
        assert_ne!(
            fresh_render(&red, &wide, black),
            fresh_render(&blue, &wide, black)
        );
    }
}
