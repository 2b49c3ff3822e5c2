//! A character between its key poses, one step (a pair of poses) at a time: per layer, the in-between contour at phase s comes
//! from the layer's [`PointPaths`] (straight lines or fitted key-motions); pose A's grid is
//! warped onto it, and in one pass samples pose A's texture and pose B's (where B's own grid
//! at s puts A's vertices), morphed (or blended) by s, or pose A alone.
//! Each side's grid vertices along the paths are precomputed ([`VertexPaths`]), so a frame
//! only interpolates them.

use std::sync::Arc;

use glam::Vec2;

use crate::keymotion::AttachedBone;
use crate::scene::Cycle;
use crate::warp::{BloessParams, BloessWeights, PairMap, UncoveredB};

use super::paths::PointPaths;
use super::pose_b_samples::PoseBSamples;
use super::pose_side::PoseSide;
use super::vertex_paths::VertexPaths;

/// How the two warped poses make one in-between.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Blend {
    /// Warp A forward by s and B backward by 1 - s and morph one shape into the other: the
    /// in-between's outline is where the two warps' signed distances, mixed by s, cross
    /// zero, and its colour is theirs mixed by s. Where the warps disagree (a limb the
    /// correspondence did not follow) this draws one opaque shape between them, never two
    /// half-transparent ones (the default).
    #[default]
    Morph,
    /// Warp A forward by s and B backward by 1 - s and cross-dissolve them by s: where the
    /// warps disagree, both show half transparent (a double exposure).
    Dissolve,
    /// Warp pose A alone: no ghosting, but B's texture is never seen.
    Single,
}

impl Blend {
    /// Every blend, in the order `--help` lists them.
    pub const ALL: [Blend; 3] = [Blend::Morph, Blend::Dissolve, Blend::Single];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Blend::Morph => "morph",
            Blend::Dissolve => "dissolve",
            Blend::Single => "single",
        }
    }
}

impl std::str::FromStr for Blend {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Blend::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| format!("`{s}` is not a blend (use morph, dissolve or single)"))
    }
}

impl std::fmt::Display for Blend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A group of components drawn together, in painter's order within its character.
///
/// Its sides and paths are read-only: each side's grid vertices are precomputed along the
/// paths ([`VertexPaths`]), and [`PreparedLayer::follow`] is the one way to change them
/// that keeps the two in step.
#[derive(Clone, Debug)]
pub struct PreparedLayer {
    /// Names of the components in this layer (for summaries and debugging).
    pub components: Vec<String>,
    /// Indices into [`PreparedCharacter::components`] of this layer's components; their
    /// points follow each other in this order in both sides and in the paths.
    pub members: Vec<usize>,
    sides: [PoseSide; 2],
    paths: PointPaths,
    vertex_paths: [VertexPaths; 2],
    /// Where pose A's grid vertices lie in pose B's picture at sampled phases: the first
    /// guess of each frame's search, and the bounds of [`Self::to_b`].
    b_samples: PoseBSamples,
    /// What B's picture (index 0) and B's shape field (1) allow under each of A's cells:
    /// the one mesh a one-pass in-between draws samples both through it.
    to_b: [PairMap; 2],
    /// What of B's picture (index 0) and shape field (1) that mesh leaves uncovered at some
    /// phase, drawn after it through B's own grid.
    uncovered_b: [Option<UncoveredB>; 2],
    /// Both sides are the same pixels on the same grid moving the same way: every phase
    /// is that one picture, drawn as it is (exact, and no morph to pay for).
    still: bool,
}

impl PreparedLayer {
    /// A layer whose contour points follow `paths` (one per point of each side, in the
    /// same order), with both sides' grid vertices precomputed along them.
    pub fn new(
        components: Vec<String>,
        members: Vec<usize>,
        sides: [PoseSide; 2],
        paths: PointPaths,
    ) -> Self {
        let vertex_paths = [0, 1].map(|p| VertexPaths::new(&paths, &sides[p]));
        let still = is_still(&sides, &vertex_paths);
        let (b_samples, to_b, uncovered_b) = pair_maps(&sides, &vertex_paths, &paths);
        PreparedLayer {
            components,
            members,
            sides,
            paths,
            vertex_paths,
            b_samples,
            to_b,
            uncovered_b,
            still,
        }
    }

    /// Whether every phase of the layer is one picture (see the field of that name).
    pub fn is_still(&self) -> bool {
        self.still
    }

    /// Makes the layer follow `paths` with pose B's side re-anchored on `b_points` (actor
    /// coordinates, one per path): B's BLOESS weights are rebuilt with `bloess`, and both
    /// sides' vertex paths.
    pub fn follow(&mut self, paths: PointPaths, b_points: &[Vec2], bloess: &BloessParams) {
        let side = &mut self.sides[1];
        side.points = b_points.iter().map(|p| *p - side.origin).collect();
        side.weights = BloessWeights::build(side.source.grid(), &side.points, bloess);
        self.vertex_paths = [0, 1].map(|p| VertexPaths::new(&paths, &self.sides[p]));
        self.still = is_still(&self.sides, &self.vertex_paths);
        (self.b_samples, self.to_b, self.uncovered_b) =
            pair_maps(&self.sides, &self.vertex_paths, &paths);
        self.paths = paths;
    }

    /// Pose A (index 0) and pose B (index 1).
    pub fn sides(&self) -> &[PoseSide; 2] {
        &self.sides
    }

    /// Where the layer's contour points are at each phase (actor coordinates).
    pub fn paths(&self) -> &PointPaths {
        &self.paths
    }

    /// Where side `p`'s grid vertices are at each phase (actor coordinates).
    pub(super) fn vertex_paths(&self, p: usize) -> &VertexPaths {
        &self.vertex_paths[p]
    }

    /// What pose B's picture (`field`: its shape field) allows under each of pose A's
    /// cells, for one-pass in-betweens.
    pub(super) fn to_b(&self, field: bool) -> &PairMap {
        &self.to_b[field as usize]
    }

    /// What of pose B's picture (`field`: its shape field) the one-pass mesh leaves
    /// uncovered at some phase, if anything.
    pub(super) fn uncovered_b(&self, field: bool) -> Option<&UncoveredB> {
        self.uncovered_b[field as usize].as_ref()
    }

    /// Where pose A's grid vertices lie in pose B's picture near phase `s`: the first guess
    /// for [`crate::warp::locate_in_moved_grid`], written over `out`.
    pub(super) fn guess_b_positions(&self, s: f32, out: &mut Vec<Vec2>) {
        self.b_samples.guess(s, out)
    }
}

/// Pose A's grid located in pose B's picture at sampled phases along the paths, what B's
/// picture and B's shape field allow under A's cells there, and what of each A's cells
/// leave uncovered.
fn pair_maps(
    sides: &[PoseSide; 2],
    vertex_paths: &[VertexPaths; 2],
    paths: &PointPaths,
) -> (PoseBSamples, [PairMap; 2], [Option<UncoveredB>; 2]) {
    let [a, b] = sides;
    let samples = PoseBSamples::new(sides, vertex_paths, paths.phases());
    let maps = [
        samples.pair_map(&a.source, &b.source),
        samples.pair_map(&a.field, &b.field),
    ];
    let uncovered = [
        samples.uncovered(&a.source, &b.source),
        samples.uncovered(&a.field, &b.field),
    ];
    (samples, maps, uncovered)
}

/// Whether two sides show the same pixels on the same grid and their grids move alike.
fn is_still(sides: &[PoseSide; 2], vertex_paths: &[VertexPaths; 2]) -> bool {
    let [a, b] = sides;
    vertex_paths[0] == vertex_paths[1]
        && a.origin == b.origin
        && a.source.grid() == b.source.grid()
        && a.source.same_texels(&b.source)
}

/// One component's anchor correspondences, the input of its regression.
#[derive(Clone, Debug)]
pub struct ComponentPairs {
    /// The component's name (`all` for a character without labels).
    pub name: String,
    /// Anchor positions in pose A (actor coordinates), contour piece after piece.
    pub a: Vec<Vec2>,
    /// Their correspondences in pose B (actor coordinates).
    pub b: Vec<Vec2>,
    /// Contour piece of each anchor (runs of equal values).
    pub pieces: Vec<usize>,
    /// The skeleton bone the component hangs on, when the scene gives one.
    pub bone: Option<AttachedBone>,
}

/// A character ready to draw at any phase.
#[derive(Clone, Debug)]
pub struct PreparedCharacter {
    /// The actor's name (names its components in a model file).
    pub name: String,
    /// Canvas position of pose A's picture origin.
    pub at: Vec2,
    /// Canvas pixels per picture pixel.
    pub scale: f32,
    /// Layers in painter's order.
    pub layers: Vec<PreparedLayer>,
    /// Every component's correspondences, in scene order.
    pub components: Vec<ComponentPairs>,
    /// BLOESS localisation of the layers' weights (rebuilt when a model is attached).
    pub bloess: BloessParams,
    /// Seconds per cycle (A -> B -> A with two poses).
    pub period: f64,
    /// How the two poses are blended.
    pub blend: Blend,
    /// [`crate::warp::Morph::colour_tolerance`] of this character's morphs.
    pub colour_tolerance: f32,
    /// The steps of a key-pose sequence after the first (`layers` and `components` are
    /// the first: poses 0 -> 1); empty for a character of two poses played there and back.
    pub later_steps: Vec<PoseStep>,
    /// How a pose value maps onto the steps.
    pub sequence: PoseSequence,
    /// Where each step starts and the last ends, as shares of the way through the
    /// sequence (`[0, ..., 1]`, one more than the steps): each step's time in proportion
    /// to how much the picture changes in it, so playback moves at an even pace.
    pub step_pace: Arc<[f64]>,
}

/// One step of a key-pose sequence after the first: a pair of consecutive poses prepared
/// exactly as a two-pose character is, placed where its first pose stands.
#[derive(Clone, Debug)]
pub struct PoseStep {
    /// Layers in painter's order (the step's pose A is the sequence's pose k).
    pub layers: Vec<PreparedLayer>,
    /// Every component's correspondences, in scene order.
    pub components: Vec<ComponentPairs>,
    /// Where this step's first pose's picture origin sits in the first pose's picture
    /// (picture pixels): every pose stands with its bottom centre on the first pose's.
    pub origin: Vec2,
}

/// How a character's pose value walks through its key poses: the value is a position along
/// the sequence, pose k at value k. A ping-pong of n poses takes values in [0, n - 1]
/// (beyond either end it extrapolates the first or last step), so two poses are the phase
/// s of A -> B itself; a loop of n poses takes any value, read modulo n, and its step
/// n - 1 runs from the last pose back to the first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PoseSequence {
    /// Key poses (at least two).
    pub poses: usize,
    /// There and back, or round.
    pub cycle: Cycle,
}

impl PoseSequence {
    /// Two poses played there and back: one step, the pose value its phase.
    pub const PAIR: PoseSequence = PoseSequence {
        poses: 2,
        cycle: Cycle::PingPong,
    };

    /// Prepared steps: n - 1 for a ping-pong, n for a loop (as many as
    /// [`Cycle::pairs`] gives, counted without allocating: frames call it).
    pub fn steps(self) -> usize {
        match self.cycle {
            Cycle::PingPong => self.poses.saturating_sub(1),
            Cycle::Loop => self.poses,
        }
    }

    /// The pose values one cycle covers: 0..n-1 (there, then back) for a ping-pong, 0..n
    /// for a loop (1 for two poses there and back: the phase of A -> B).
    pub fn span(self) -> f64 {
        match self.cycle {
            Cycle::PingPong => (self.poses - 1) as f64,
            Cycle::Loop => self.poses as f64,
        }
    }

    /// The step a pose value `x` falls in and the phase within it (0 at the step's first
    /// pose, 1 at its second). Two poses in a ping-pong give `(0, x)` exactly.
    pub fn locate(self, x: f64) -> (usize, f32) {
        let last = self.steps().saturating_sub(1);
        match self.cycle {
            Cycle::PingPong if last == 0 => (0, x as f32),
            Cycle::PingPong => {
                let k = x.floor().clamp(0.0, last as f64);
                (k as usize, (x - k) as f32)
            }
            Cycle::Loop => {
                let wrapped = x.rem_euclid(self.poses as f64);
                let k = wrapped.floor().min(last as f64);
                (k as usize, (wrapped - k) as f32)
            }
        }
    }
}

impl PreparedCharacter {
    /// Step `k`'s layers (0: [`Self::layers`]) and where its first pose stands in the first
    /// pose's picture; the last step for a `k` past it.
    pub fn step(&self, k: usize) -> (&[PreparedLayer], Vec2) {
        match k
            .checked_sub(1)
            .map(|i| i.min(self.later_steps.len().saturating_sub(1)))
        {
            Some(i) if !self.later_steps.is_empty() => {
                let step = &self.later_steps[i];
                (&step.layers, step.origin)
            }
            _ => (&self.layers, Vec2::ZERO),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_poses_locate_to_their_one_step_exactly() {
        for x in [-0.05, -0.0, 0.0, 0.3, 0.999_999, 1.0, 1.05] {
            let (k, s) = PoseSequence::PAIR.locate(x);
            assert_eq!((k, s.to_bits()), (0, (x as f32).to_bits()), "{x}");
        }
    }

    #[test]
    fn a_sequence_locates_each_step_and_meets_at_its_poses() {
        let there_and_back = PoseSequence {
            poses: 4,
            cycle: Cycle::PingPong,
        };
        assert_eq!(there_and_back.steps(), 3);
        assert_eq!(there_and_back.steps(), Cycle::PingPong.pairs(4).len());
        assert_eq!(there_and_back.locate(1.25), (1, 0.25));
        assert_eq!(there_and_back.locate(2.0), (2, 0.0));
        // Past either end: the first or last step, extrapolated.
        assert_eq!(there_and_back.locate(-0.05).0, 0);
        assert_eq!(there_and_back.locate(3.05), (2, 1.05f64 as f32));
        let round = PoseSequence {
            poses: 8,
            cycle: Cycle::Loop,
        };
        assert_eq!(round.steps(), 8);
        assert_eq!(round.steps(), Cycle::Loop.pairs(8).len());
        assert_eq!(
            round.locate(7.5),
            (7, 0.5),
            "the last step runs back to pose 0"
        );
        assert_eq!(round.locate(8.0), (0, 0.0));
        assert_eq!(round.locate(8.0 * 1e6 + 2.5), (2, 0.5), "a month on");
        assert_eq!(round.locate(-0.5), (7, 0.5));
    }
}
