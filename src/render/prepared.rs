//! The prepared scene the renderer draws: the canvas, the background, and every actor with
//! its pictures already cut into warp-ready layers. Made once by [`crate::prepare`] (which
//! also holds `PreparedScene::prepare` and the fitting that attaches key-motions); read here
//! without change, shared between threads.

use glam::Vec2;

use crate::warp::WarpSource;

use super::character::PreparedCharacter;

/// A scene ready to render: immutable, shareable between threads.
#[derive(Clone, Debug)]
pub struct PreparedScene {
    /// Canvas size (width, height) in pixels.
    pub size: (u32, u32),
    /// Frames per second of playback.
    pub fps: u32,
    /// Seed for playback randomness.
    pub seed: u64,
    /// Background picture, scaled to the canvas when drawn.
    pub background: Option<WarpSource>,
    /// Colour under everything (straight RGBA).
    pub background_color: [u8; 4],
    /// Actors in painter's order.
    pub actors: Vec<PreparedActor>,
}

/// One actor ready to draw.
#[derive(Clone, Debug)]
pub enum PreparedActor {
    /// Two poses, in-betweened by phase.
    Character(PreparedCharacter),
    /// One picture, optionally swaying.
    Prop(PreparedProp),
}

/// A prop ready to draw.
#[derive(Clone, Debug)]
pub struct PreparedProp {
    /// Canvas position of the picture's origin.
    pub at: Vec2,
    /// Canvas pixels per picture pixel.
    pub scale: f32,
    /// The picture with its warp grid over the opaque area.
    pub source: WarpSource,
    /// Sway pivot and reach, when it sways.
    pub sway: Option<PreparedSway>,
}

/// A prop's sway geometry in picture coordinates (the scene's, or a retarget's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedSway {
    /// The point that stays put.
    pub pivot: Vec2,
    /// Distance from the pivot where the full sway angle is reached (by default the
    /// farthest grid vertex).
    pub reach: f32,
    /// Exponent of the bend profile (see [`super::sway_vertices`]).
    pub bend: f32,
}

impl PreparedScene {
    /// One line per actor saying what preparation found (for `check` and logs).
    pub fn actor_summaries(&self) -> Vec<String> {
        self.actors
            .iter()
            .map(|a| match a {
                PreparedActor::Character(c) => {
                    let pairs: usize = c.layers.iter().map(|l| l.sides()[0].points.len()).sum();
                    let grid = c.layers[0].sides()[0].source.grid();
                    let steps = match c.sequence.steps() {
                        1 => String::new(),
                        n => format!(" (first of {n} steps, {} poses)", c.sequence.poses),
                    };
                    format!(
                        "{} layer(s), {pairs} anchor correspondences, {} x {} grid{steps}",
                        c.layers.len(),
                        grid.cols(),
                        grid.rows()
                    )
                }
                PreparedActor::Prop(p) => {
                    let grid = p.source.grid();
                    format!("{} x {} grid", grid.cols(), grid.rows())
                }
            })
            .collect()
    }
}
