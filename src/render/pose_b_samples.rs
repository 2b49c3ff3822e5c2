//! Where pose A's grid vertices lie in pose B's picture, sampled over the phases.
//!
//! A one-pass in-between draws pose A's grid moved to phase s and samples pose B at the
//! points of B's picture that B's own grid, moved to the same phase, puts under A's
//! vertices. Those points are found each frame by a short walk
//! ([`crate::warp::locate_in_moved_grid`]) that needs a good first guess: the answers at
//! sampled phases, worked out when the layer is prepared, interpolated. The same samples
//! bound where B is read under each of A's cells ([`PairMap`]).

use glam::Vec2;

use crate::warp::{PairMap, UncoveredB, WarpSource, locate_in_moved_grid};

use super::pose_side::PoseSide;
use super::vertex_paths::VertexPaths;

/// Phases sampled between two knots of the paths: a vertex moves along a straight segment
/// between knots, and where it lies in B bends little along one.
const SAMPLES_PER_SEGMENT: usize = 8;

/// Pose A's grid vertices in pose B's picture (picture pixels) at sampled phases in
/// `[0, 1]`.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseBSamples {
    count: usize,
    /// Sampled phases, rising from 0 to 1.
    phases: Vec<f32>,
    /// `positions[k * count + j]`: A's vertex j in B's picture at `phases[k]`.
    positions: Vec<Vec2>,
}

impl PoseBSamples {
    /// Samples `sides`' vertex paths at [`SAMPLES_PER_SEGMENT`] phases per segment of
    /// `knots` (the paths' knot phases) within `[0, 1]`.
    pub fn new(sides: &[PoseSide; 2], vertex_paths: &[VertexPaths; 2], knots: &[f32]) -> Self {
        let phases = sample_phases(knots);
        let [a, b] = sides;
        let count = a.source.grid().vertex_count();
        let mut positions = vec![Vec2::ZERO; count * phases.len()];
        let (mut a_at, mut b_moved) = (Vec::new(), Vec::new());
        // From pose B backwards, each phase starting from the last one's answer: at phase 1
        // A's grid carried to B along its paths is already close.
        let mut guess = Vec::new();
        vertex_paths[0].at(1.0, |v| v - b.origin, &mut guess);
        for (k, &s) in phases.iter().enumerate().rev() {
            // Both grids in B's picture coordinates, where B's rest grid lies: the walk
            // answers in picture pixels.
            vertex_paths[0].at(s, |v| v - b.origin, &mut a_at);
            vertex_paths[1].at(s, |v| v - b.origin, &mut b_moved);
            locate_in_moved_grid(b.source.grid(), &b_moved, &a_at, &mut guess);
            positions[k * count..(k + 1) * count].copy_from_slice(&guess);
        }
        PoseBSamples {
            count,
            phases,
            positions,
        }
    }

    /// The first guess at phase `s` (clamped to `[0, 1]`): the two nearest samples
    /// interpolated, written over `out`; no allocation once `out` has the capacity.
    pub fn guess(&self, s: f32, out: &mut Vec<Vec2>) {
        let s = s.clamp(0.0, 1.0);
        let k = self
            .phases
            .partition_point(|p| *p <= s)
            .clamp(1, self.phases.len() - 1)
            - 1;
        let (s0, s1) = (self.phases[k], self.phases[k + 1]);
        let t = ((s - s0) / (s1 - s0)).clamp(0.0, 1.0);
        let from = &self.positions[k * self.count..(k + 1) * self.count];
        let to = &self.positions[(k + 1) * self.count..(k + 2) * self.count];
        out.clear();
        out.extend(from.iter().zip(to).map(|(a, b)| *a + (*b - *a) * t));
    }

    /// What `b`'s texels allow under each of `a`'s cells at every sampled phase.
    pub fn pair_map(&self, a: &WarpSource, b: &WarpSource) -> PairMap {
        PairMap::new(a, b, self.positions.chunks_exact(self.count))
    }

    /// What of `b` no cell of `a`'s grid covers at some sampled phase (see
    /// [`UncoveredB`]), `None` when nothing is.
    pub fn uncovered(&self, a: &WarpSource, b: &WarpSource) -> Option<UncoveredB> {
        UncoveredB::new(a.grid(), b, self.positions.chunks_exact(self.count))
    }
}

/// Phases 0 and 1, every knot between them, and evenly spaced phases within each segment.
fn sample_phases(knots: &[f32]) -> Vec<f32> {
    let mut ends: Vec<f32> = knots
        .iter()
        .copied()
        .filter(|k| k.is_finite() && *k > 0.0 && *k < 1.0)
        .collect();
    ends.push(0.0);
    ends.push(1.0);
    ends.sort_by(f32::total_cmp);
    ends.dedup();
    let mut phases = vec![0.0];
    for pair in ends.windows(2) {
        let (s0, s1) = (pair[0], pair[1]);
        phases.extend(
            (1..=SAMPLES_PER_SEGMENT)
                .map(|i| s0 + (s1 - s0) * i as f32 / SAMPLES_PER_SEGMENT as f32),
        );
    }
    phases
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phases_run_from_zero_to_one_through_every_inner_knot() {
        let phases = sample_phases(&[-0.5, 0.0, 0.25, 1.0, 2.0]);
        assert_eq!(phases.len(), 2 * SAMPLES_PER_SEGMENT + 1);
        assert_eq!((phases[0], *phases.last().unwrap()), (0.0, 1.0));
        assert!(phases.contains(&0.25));
        assert!(phases.windows(2).all(|w| w[0] < w[1]));
    }
}
