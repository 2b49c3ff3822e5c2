//! One actor's motion ([`ActorMotion`]: its pose, a character's layers and path) and the
//! joins that keep a character's layers together.

use crate::motion::MotionSource;
use crate::render::{PreparedCharacter, PreparedSway};
use crate::trajectory::{PhasePlay, block_seed};

use super::drive::{Drive, PathMotion};
use super::model::{Motion, Rates};

/// The largest phase offset between two joined layers of a character (a share of the way
/// from pose A to pose B): each follows its own trajectory, but a limb never strays further
/// than this from the body it hangs on ("constrained to the connection topology").
pub const JOINED_LAYER_BOUND: f64 = 0.1;

/// Two layers are joined when their pose-A outlines come this close (picture pixels):
/// touching parts of one drawing trace outlines along the same edge.
const JOIN_DISTANCE_PX: f32 = 3.0;

/// What drives one layer of a character.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerMotion {
    /// The layer's phase: the character's cycle, or its own forecast.
    pub phase: Motion,
    /// A retarget's source driving the phase instead (its join no longer holds it; the
    /// layers joined to it follow it).
    pub drive: Option<Drive>,
    /// The phases the layer may take, `[-overshoot, 1 + overshoot]` of its character.
    pub range: [f64; 2],
}

/// One actor's motion and, for a swaying prop, the geometry of its sway.
#[derive(Clone, Debug, PartialEq)]
pub struct ActorMotion {
    /// What drives the actor's pose.
    pub motion: Motion,
    /// Pivot, reach and bend of a prop's sway (`None`: characters, still props).
    pub sway: Option<PreparedSway>,
    /// `Some(k)`: a sway's gusts (a forecast's innovations) are seeded by the playback seed
    /// and stream `k` (the actor's index), so `--seed` re-rolls them; `None`: by the seed
    /// the motion carries (a retarget's explicit `seed` pins its component).
    pub seed_stream: Option<u64>,
    /// A character's layers, one per prepared layer in painter's order (empty for props).
    pub layers: Vec<LayerMotion>,
    /// Joined layers of a character as (layer, the layer it is joined to), each after the
    /// one it is joined to: a layer's phase stays within [`JOINED_LAYER_BOUND`] of it.
    pub joins: Vec<(usize, usize)>,
    /// A character's path: where its position goes (`None`: it stays where it is put).
    pub path: Option<PathMotion>,
}

impl ActorMotion {
    /// A fresh source for this motion at `rates` under the playback `seed`.
    pub(super) fn source(&self, rates: Rates, seed: u64) -> Option<Box<dyn MotionSource>> {
        match self.seed_stream {
            Some(stream) => self
                .motion
                .with_seed(block_seed(seed, stream))
                .source(rates),
            None => self.motion.source(rates),
        }
    }

    /// Whether `other` draws this actor's pose the same way (its layers and path aside).
    pub(super) fn same_pose(&self, other: &ActorMotion) -> bool {
        self.motion == other.motion
            && self.sway == other.sway
            && self.seed_stream == other.seed_stream
    }

    /// A fresh source for the path's value under the playback `seed`.
    pub(super) fn path_source(&self, rates: Rates, seed: u64) -> Option<Box<dyn MotionSource>> {
        self.path.as_ref()?.drive.source(rates, seed)
    }

    /// A fresh source for layer `l`'s phase under the playback `seed` (each layer's
    /// innovations their own stream).
    pub(super) fn layer_source(
        &self,
        l: usize,
        rates: Rates,
        seed: u64,
    ) -> Option<Box<dyn MotionSource>> {
        if let Some(drive) = &self.layers[l].drive {
            return drive.source(rates, seed);
        }
        match (&self.layers[l].phase, self.seed_stream) {
            (Motion::Phase { model, play }, Some(stream)) => Motion::Phase {
                model: model.clone(),
                play: PhasePlay {
                    seed: block_seed(block_seed(seed, stream), l as u64 + 1),
                    ..*play
                },
            }
            .source(rates),
            (
                Motion::Steps {
                    shape,
                    pace,
                    period,
                    overshoot,
                    varied: Some((model, play)),
                },
                Some(stream),
            ) => Motion::Steps {
                shape: *shape,
                pace: pace.clone(),
                period: *period,
                overshoot: *overshoot,
                varied: Some((
                    model.clone(),
                    PhasePlay {
                        seed: block_seed(block_seed(seed, stream), l as u64 + 1),
                        ..*play
                    },
                )),
            }
            .source(rates),
            (motion, _) => motion.source(rates),
        }
    }
}

/// The joins between `c`'s layers, as [`ActorMotion::joins`] wants them: layers whose
/// pose-A outlines touch are joined, walked breadth first from the layer with the longest
/// outline (the body), so each layer follows the one it hangs on.
pub fn layer_joins(c: &PreparedCharacter) -> Vec<(usize, usize)> {
    let outline = |l: usize| {
        let side = &c.layers[l].sides()[0];
        side.points.iter().map(move |p| *p + side.origin)
    };
    let count = c.layers.len();
    let touch = |a: usize, b: usize| {
        outline(a).any(|p| outline(b).any(|q| p.distance_squared(q) <= JOIN_DISTANCE_PX.powi(2)))
    };
    let mut joins = Vec::new();
    let mut seen = vec![false; count];
    while let Some(root) = (0..count)
        .filter(|&l| !seen[l])
        .max_by_key(|&l| (c.layers[l].sides()[0].points.len(), std::cmp::Reverse(l)))
    {
        seen[root] = true;
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(parent) = queue.pop_front() {
            let joined: Vec<usize> = (0..count)
                .filter(|&l| !seen[l] && touch(parent, l))
                .collect();
            for l in joined {
                seen[l] = true;
                joins.push((l, parent));
                queue.push_back(l);
            }
        }
    }
    joins
}
