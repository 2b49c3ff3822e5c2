//! How many layers a prepared scene's characters were split into, for the tests of
//! automatic parts and the rig (included by them: `#[path = "support/layer_count.rs"]`).

use inbetween::render::{PreparedActor, PreparedScene};

/// The layers of every character in `scene` (props have none).
pub fn layers(scene: &PreparedScene) -> usize {
    scene
        .actors
        .iter()
        .map(|a| match a {
            PreparedActor::Character(c) => c.layers.len(),
            PreparedActor::Prop(_) => 0,
        })
        .sum()
}
