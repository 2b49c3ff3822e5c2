//! Debug overlays: what the renderer believes, drawn over the frame it drew.
//!
//! Every fifth grid line of each layer's pose-A warp as it is moved for the frame (thin and
//! translucent, so the character shows through its cells), the layer's
//! in-between contour points at the frame's phase (green), pose B's contour points where
//! they are in pose B (magenta), and a correspondence line from every fifth point of A to
//! its partner on B (orange). A character of several layers (label images, or automatic
//! parts) shows its parts instead: each layer's in-between points in a colour of its own,
//! and its match as a line of that colour from the layer's centre in pose A to its centre
//! in pose B, with a dot at B's end; no grid (a grid per part would hide the figure).

use glam::Vec2;

use crate::raster::{Pixmap, draw_dot, draw_line};

use super::pose_side::PoseSide;
use super::{LayerPoses, Overlay, PreparedActor, PreparedCharacter, PreparedScene, Renderer, View};

const GRID: [u8; 4] = [30, 30, 30, 70];

/// Every how many grid lines one is drawn: the full 50 x 50 grid is a line every 2 or 3
/// pixels on a small character and hides it; every fifth still shows how the cells move.
const GRID_STEP: usize = 5;
const POINT_A: [u8; 4] = [0, 200, 60, 255];
const POINT_B: [u8; 4] = [220, 0, 200, 255];
const PAIR: [u8; 4] = [255, 140, 0, 200];

/// Colours told apart at a glance, for layers (cycled when there are more).
const PART_COLOURS: [[u8; 4]; 8] = [
    [230, 25, 75, 255],
    [60, 180, 75, 255],
    [255, 225, 25, 255],
    [0, 130, 200, 255],
    [245, 130, 48, 255],
    [145, 30, 180, 255],
    [70, 240, 240, 255],
    [240, 50, 230, 255],
];

/// Where one character is drawn: its pose, its layers' own phases (empty: all at `pose`)
/// and its path offset.
#[derive(Clone, Copy)]
struct OverlayPlacement<'a> {
    pose: f64,
    phases: &'a [f64],
    offset: Vec2,
}

/// Mean of a point set (zero when empty).
fn centre(points: &[Vec2]) -> Vec2 {
    points.iter().copied().sum::<Vec2>() / points.len().max(1) as f32
}

impl Renderer {
    /// Draws the chosen overlays for the same scene, poses, layer phases and offsets and
    /// view as [`Renderer::render_layered`] (empty `layers`: as [`Renderer::render`]).
    pub fn draw_overlay(
        &mut self,
        scene: &PreparedScene,
        poses: &[f64],
        layers: LayerPoses,
        view: &View,
        overlay: Overlay,
        out: &mut Pixmap,
    ) {
        if overlay == Overlay::default() {
            return;
        }
        let mut first_layer = 0;
        for (i, actor) in scene.actors.iter().enumerate() {
            if let PreparedActor::Character(c) = actor {
                let range = first_layer..first_layer + c.layers.len();
                first_layer = range.end;
                let placed = OverlayPlacement {
                    pose: poses.get(i).copied().unwrap_or(0.0),
                    phases: layers.phases.get(range).unwrap_or(&[]),
                    offset: layers.offsets.get(i).copied().unwrap_or(Vec2::ZERO),
                };
                self.overlay_character(c, placed, view, overlay, out);
            }
        }
    }

    fn overlay_character(
        &mut self,
        c: &PreparedCharacter,
        placed: OverlayPlacement,
        view: &View,
        overlay: Overlay,
        out: &mut Pixmap,
    ) {
        let at = c.at + placed.offset;
        let actor_to_out = |v: Vec2| view.apply(at + v * c.scale);
        let to_out = |side: &PoseSide, p: Vec2| actor_to_out(side.origin + p);
        let parts = c.layers.len() > 1;
        for (li, layer) in c.layers.iter().enumerate() {
            let s = placed.phases.get(li).copied().unwrap_or(placed.pose) as f32;
            let [a, b] = layer.sides();
            // Several layers' grids over each other hide the figure: only one's is drawn.
            if overlay.grid && !parts {
                layer
                    .vertex_paths(0)
                    .at(s, actor_to_out, &mut self.vertices);
                let per_row = a.source.grid().vertices_per_row();
                let verts = &self.vertices;
                let rows = verts.len() / per_row.max(1);
                let drawn = |k: usize, count: usize| k.is_multiple_of(GRID_STEP) || k + 1 == count;
                for (i, &v) in verts.iter().enumerate() {
                    let (row, col) = (i / per_row, i % per_row);
                    if col + 1 < per_row && drawn(row, rows) {
                        draw_line(out, v, verts[i + 1], GRID);
                    }
                    if i + per_row < verts.len() && drawn(col, per_row) {
                        draw_line(out, v, verts[i + per_row], GRID);
                    }
                }
            }
            if overlay.contours && parts {
                let colour = PART_COLOURS[li % PART_COLOURS.len()];
                layer.paths().at(s, &mut self.point_target);
                for target in &self.point_target {
                    draw_dot(out, actor_to_out(*target), 0, colour);
                }
                let (from, to) = (to_out(a, centre(&a.points)), to_out(b, centre(&b.points)));
                draw_line(out, from, to, colour);
                draw_dot(out, to, 1, colour);
            } else if overlay.contours {
                layer.paths().at(s, &mut self.point_target);
                for target in &self.point_target {
                    draw_dot(out, actor_to_out(*target), 0, POINT_A);
                }
                for (k, (pa, pb)) in a.points.iter().zip(&b.points).enumerate() {
                    draw_dot(out, to_out(b, *pb), 0, POINT_B);
                    if k % 5 == 0 {
                        draw_line(out, to_out(a, *pa), to_out(b, *pb), PAIR);
                    }
                }
            }
        }
    }
}
