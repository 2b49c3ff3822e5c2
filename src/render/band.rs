//! One band of a frame's rows and the scratch buffers to draw it. A frame is one band on
//! one thread, or two bands drawn at once by the caller and a [`BandWorker`]
//! (super::band_worker::BandWorker); a band draws every actor clipped to its rows, so the
//! bands together are byte for byte the frame drawn whole.

use glam::Vec2;

use crate::raster::{Pixmap, RowsMut};
use crate::warp;

use super::character::{Blend, PreparedCharacter, PreparedLayer};
use super::retained::{Footprint, Rect};
use super::sway::sway_vertices;
use super::{LayerPoses, PreparedActor, PreparedProp, PreparedScene, PreparedSway, View};

/// Everything a band needs to know about the frame, shared read-only by both threads.
pub(super) struct Frame<'a> {
    /// What to draw.
    pub scene: &'a PreparedScene,
    /// One pose per actor (see `Renderer::render`).
    pub poses: &'a [f64],
    /// Sway geometry replacing a prop's own (see `Renderer::render_swayed`).
    pub sways: &'a [Option<PreparedSway>],
    /// Every character layer's phase and every actor's offset (see [`super::LayerPoses`]).
    pub layers: LayerPoses<'a>,
    /// Canvas to output.
    pub view: &'a View,
    /// The frame before its actors (clear colour, background).
    pub base: &'a Pixmap,
    /// Where the actors were in the output buffer when it was last drawn, if that buffer
    /// holds the base elsewhere (restore only these); `None`: restore the whole band.
    pub restore: Option<&'a Footprint>,
}

/// A band's scratch buffers, reused frame after frame.
#[derive(Debug, Default)]
pub(super) struct Band {
    vertices: Vec<Vec2>,
    rest: Vec<Vec2>,
    /// A one-pass in-between's pose-B grid at the frame's phase (output pixels), and where
    /// pose A's vertices lie in B's picture.
    pose_b_vertices: Vec<Vec2>,
    pose_b_at: Vec<Vec2>,
    /// Where this frame's actors go in the whole output (not clipped to the band).
    pub footprint: Footprint,
}

impl Band {
    /// Draws rows `out.rows()` of `frame`: the base, then every actor in painter's order.
    pub(super) fn draw(&mut self, frame: &Frame, out: &mut RowsMut) {
        restore_rows(frame.base, frame.restore, out);
        self.footprint = Footprint::default();
        let size = (frame.base.width(), frame.base.height());
        let mut first_layer = 0;
        for (i, actor) in frame.scene.actors.iter().enumerate() {
            let pose = frame.poses.get(i).copied().unwrap_or(0.0);
            match actor {
                PreparedActor::Character(c) => {
                    let layers = first_layer..first_layer + c.layers.len();
                    first_layer = layers.end;
                    let phases = frame.layers.phases.get(layers).unwrap_or(&[]);
                    let offset = frame.layers.offsets.get(i).copied().unwrap_or(Vec2::ZERO);
                    let placed = Placed {
                        pose,
                        phases,
                        offset,
                    };
                    self.draw_character(c, placed, frame.view, size, out)
                }
                PreparedActor::Prop(p) => {
                    let sway = frame.sways.get(i).copied().flatten().or(p.sway);
                    self.draw_prop(p, sway, pose as f32, frame.view, size, out);
                }
            }
        }
    }

    /// Adds the pixels a warp to `self.vertices` can touch in a frame of `size` to the
    /// footprint.
    fn note_vertices(&mut self, size: (u32, u32)) {
        let rect = Rect::covering(&self.vertices, size.0, size.1);
        self.footprint.add(rect);
    }

    fn draw_prop(
        &mut self,
        prop: &PreparedProp,
        sway: Option<PreparedSway>,
        theta: f32,
        view: &View,
        size: (u32, u32),
        out: &mut RowsMut,
    ) {
        let grid = prop.source.grid();
        self.vertices.clear();
        self.vertices.extend(grid.vertices());
        if let Some(sway) = sway.filter(|_| theta != 0.0) {
            self.rest.clear();
            self.rest.extend(grid.vertices());
            sway_vertices(
                &self.rest,
                sway.pivot,
                sway.reach,
                sway.bend,
                theta,
                &mut self.vertices,
            );
        }
        for v in &mut self.vertices {
            *v = view.apply(prop.at + *v * prop.scale);
        }
        self.note_vertices(size);
        let into = warp::Blend::OverRows(out.reborrow());
        warp::warp(&prop.source, &self.vertices, into);
    }

    /// Draws `c` with each layer at its phase (0 is pose A, 1 is pose B, k pose k of a
    /// longer sequence; values outside extrapolate), moved by the character's offset.
    fn draw_character(
        &mut self,
        c: &PreparedCharacter,
        placed: Placed,
        view: &View,
        size: (u32, u32),
        out: &mut RowsMut,
    ) {
        // Each layer is drawn from the step of the key poses its phase falls in (two poses:
        // always the one step, at the phase itself).
        let whole = c.sequence.locate(placed.pose);
        let count = if placed.phases.is_empty() {
            c.step(whole.0).0.len()
        } else {
            c.layers.len()
        };
        for li in 0..count {
            let (k, s) = placed
                .phases
                .get(li)
                .map_or(whole, |&p| c.sequence.locate(p));
            let (layers, origin) = c.step(k);
            let Some(layer) = layers.get(li) else {
                continue;
            };
            // Step 0's origin is zero: pose 0 stands where the character is placed.
            let at = placed.offset + origin * c.scale;
            let [a, b] = layer.sides();
            if c.blend == Blend::Single || s <= 0.0 || layer.is_still() {
                self.move_side(layer, 0, s, c, at, view, size);
                warp::warp(
                    &a.source,
                    &self.vertices,
                    warp::Blend::OverRows(out.reborrow()),
                );
            } else if s >= 1.0 {
                self.move_side(layer, 1, s, c, at, view, size);
                warp::warp(
                    &b.source,
                    &self.vertices,
                    warp::Blend::OverRows(out.reborrow()),
                );
            } else {
                // One pass: pose A's grid at s samples both poses, pose B where B's own grid
                // at s puts A's vertices.
                self.move_side(layer, 1, s, c, at, view, size);
                std::mem::swap(&mut self.vertices, &mut self.pose_b_vertices);
                self.move_side(layer, 0, s, c, at, view, size);
                layer.guess_b_positions(s, &mut self.pose_b_at);
                let b_grid = b.source.grid();
                let (moved_b, at_b) = (&self.pose_b_vertices, &mut self.pose_b_at);
                warp::locate_in_moved_grid(b_grid, moved_b, &self.vertices, at_b);
                let field = c.blend != Blend::Dissolve;
                let (a, b, to_b, blend) = match c.blend {
                    Blend::Dissolve => (
                        &a.source,
                        &b.source,
                        layer.to_b(false),
                        warp::PairBlend::Dissolve { phase: s },
                    ),
                    _ => {
                        let morph = warp::Morph {
                            phase: s,
                            out_px_per_field_px: c.scale * view.scale(),
                            colour_tolerance: c.colour_tolerance,
                        };
                        (
                            &a.field,
                            &b.field,
                            layer.to_b(true),
                            warp::PairBlend::Morph(morph),
                        )
                    }
                };
                let pose_b = warp::PoseB {
                    source: b,
                    map: to_b,
                    at: &self.pose_b_at,
                };
                warp::warp_pair(a, pose_b, &self.vertices, blend, out.reborrow());
                // What of B that mesh does not reach, through B's own grid at s, faded in.
                if let Some(rest) = layer.uncovered_b(field) {
                    rest.draw(&self.pose_b_vertices, blend, out.reborrow());
                }
            }
        }
    }

    /// Puts the grid vertices of side `p` (0 is pose A, 1 pose B) of `layer` at phase `s`
    /// into `self.vertices`, in output pixels, with the character moved by `offset` canvas
    /// pixels, and notes where they go.
    #[allow(clippy::too_many_arguments)]
    fn move_side(
        &mut self,
        layer: &PreparedLayer,
        p: usize,
        s: f32,
        c: &PreparedCharacter,
        offset: Vec2,
        view: &View,
        size: (u32, u32),
    ) {
        let to_out = |v: Vec2| view.apply(c.at + offset + v * c.scale);
        layer.vertex_paths(p).at(s, to_out, &mut self.vertices);
        self.note_vertices(size);
    }
}

/// Where a character's layers are this frame.
#[derive(Clone, Copy)]
struct Placed<'a> {
    /// The character's pose (its layers' phase when `phases` is empty).
    pose: f64,
    /// One phase per layer, or empty.
    phases: &'a [f64],
    /// Canvas offset of the whole character.
    offset: Vec2,
}

/// Copies the band's rows of `base` into `out`: only the parts of `restore`'s rectangles
/// in the band when given, else all of them.
fn restore_rows(base: &Pixmap, restore: Option<&Footprint>, out: &mut RowsMut) {
    let rows = out.rows();
    let w = base.width() as usize * 4;
    let from = base.data();
    let Some(footprint) = restore else {
        let whole = &from[rows.start as usize * w..rows.end as usize * w];
        out.data_mut().copy_from_slice(whole);
        return;
    };
    for r in footprint.rects() {
        for y in r.y0.max(rows.start)..r.y1.min(rows.end) {
            let at = y as usize * w;
            let cols = at + r.x0 as usize * 4..at + r.x1 as usize * 4;
            out.row_mut(y, r.x0..r.x1).copy_from_slice(&from[cols]);
        }
    }
}
