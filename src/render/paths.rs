//! Where each contour point of a layer is at phase s: the in-between contour that both
//! poses' textures are warped onto.
//!
//! Two kinds of path, one representation (knots at increasing phases, piecewise linear):
//!
//! - direct: the straight line from the point's position in pose A to its correspondence in
//!   pose B (two knots), the foundation's interpolation of anchor displacements;
//! - key-motions: pose A, the ten fitted key-motion contours at `s = i / 11`, and the
//!   regression's end contour (twelve knots). Pose B's side of the layer is anchored on that
//!   end contour (see `PreparedScene::attach_model`), so it is reached exactly at `s = 1`.
//!
//! Outside `[0, 1]` the first and last segments extend linearly.

use glam::Vec2;

/// Every point's path from pose A (s = 0) to pose B (s = 1), in actor coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct PointPaths {
    count: usize,
    /// Knot phases, increasing, from 0 to 1.
    phases: Vec<f32>,
    /// `knots[k * count + i]`: point i at `phases[k]`.
    knots: Vec<Vec2>,
}

impl PointPaths {
    /// Straight lines from `a[i]` to `b[i]`.
    pub fn direct(a: &[Vec2], b: &[Vec2]) -> Self {
        let count = a.len().min(b.len());
        let mut knots = Vec::with_capacity(2 * count);
        knots.extend_from_slice(&a[..count]);
        knots.extend_from_slice(&b[..count]);
        PointPaths {
            count,
            phases: vec![0.0, 1.0],
            knots,
        }
    }

    /// Paths through `knots` (one position per point at each of `phases`, which must
    /// increase from 0 to 1). `None` when the shapes disagree or the phases are not
    /// increasing from 0 to 1.
    pub fn through(phases: &[f32], knots: &[Vec<Vec2>]) -> Option<Self> {
        let count = knots.first().map_or(0, Vec::len);
        let increasing = phases.windows(2).all(|w| w[0] < w[1]);
        if phases.len() < 2
            || phases.len() != knots.len()
            || phases.first() != Some(&0.0)
            || phases.last() != Some(&1.0)
            || !increasing
            || knots.iter().any(|k| k.len() != count)
        {
            return None;
        }
        Some(PointPaths {
            count,
            phases: phases.to_vec(),
            knots: knots.concat(),
        })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether there are no points.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Whether these are fitted key-motion paths (more than a straight line per point).
    pub fn is_fitted(&self) -> bool {
        self.phases.len() > 2
    }

    /// Every point's position at phase `s`, written over `out` (no allocation once `out`
    /// has the capacity).
    pub fn at(&self, s: f32, out: &mut Vec<Vec2>) {
        let (k, t) = segment(&self.phases, s);
        out.clear();
        out.extend(
            self.knot(k)
                .iter()
                .zip(self.knot(k + 1))
                .map(|(a, b)| *a + (*b - *a) * t),
        );
    }

    /// The knot phases, increasing from 0 to 1.
    pub(super) fn phases(&self) -> &[f32] {
        &self.phases
    }

    /// Every point's position at knot `k` (at `phases()[k]`).
    pub(super) fn knot(&self, k: usize) -> &[Vec2] {
        &self.knots[k * self.count..(k + 1) * self.count]
    }
}

/// The segment of piecewise-linear paths with knots at `phases` (increasing, at least two)
/// that phase `s` falls in, and how far along it `s` is (0 at its start knot, 1 at its end).
/// A phase exactly at an inner knot starts the segment after it; phases outside the knots
/// extend the first or last segment.
pub(super) fn segment(phases: &[f32], s: f32) -> (usize, f32) {
    let segments = phases.len() - 1;
    let k = phases[1..segments].iter().take_while(|&&p| p <= s).count();
    let (p0, p1) = (phases[k], phases[k + 1]);
    (k, (s - p0) / (p1 - p0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn direct_paths_are_straight_lines_that_extend() {
        let paths = PointPaths::direct(&[Vec2::new(0.0, 0.0)], &[Vec2::new(10.0, -4.0)]);
        let mut out = Vec::new();
        for s in [-0.5, 0.0, 0.25, 1.0, 1.5] {
            paths.at(s, &mut out);
            assert!(
                (out[0] - Vec2::new(10.0, -4.0) * s).length() < 1e-5,
                "s = {s}"
            );
        }
    }

    #[test]
    fn fitted_paths_pass_their_knots_and_interpolate_between() {
        let phases = [0.0, 0.5, 1.0];
        let knots = vec![
            vec![Vec2::ZERO, Vec2::new(5.0, 5.0)],
            vec![Vec2::new(2.0, 6.0), Vec2::new(5.0, 9.0)],
            vec![Vec2::new(4.0, 4.0), Vec2::new(5.0, 13.0)],
        ];
        let paths = PointPaths::through(&phases, &knots).unwrap();
        assert!(paths.is_fitted());
        let mut out = Vec::new();
        for (k, &s) in phases.iter().enumerate() {
            paths.at(s, &mut out);
            assert_eq!(out, knots[k]);
        }
        paths.at(0.25, &mut out);
        assert!((out[0] - Vec2::new(1.0, 3.0)).length() < 1e-6);
        paths.at(0.75, &mut out);
        assert!((out[1] - Vec2::new(5.0, 11.0)).length() < 1e-6);
        paths.at(1.5, &mut out);
        assert!(
            (out[0] - Vec2::new(6.0, 2.0)).length() < 1e-6,
            "extends the last segment"
        );
    }

    #[test]
    fn bad_knots_are_refused() {
        let k = vec![vec![Vec2::ZERO]; 2];
        let ragged = vec![vec![Vec2::ZERO], vec![Vec2::ZERO, Vec2::ONE]];
        assert!(PointPaths::through(&[0.0, 1.0], &ragged).is_none());
        assert!(PointPaths::through(&[0.0, 0.9], &k).is_none());
        assert!(PointPaths::through(&[1.0, 0.0], &k).is_none());
        assert!(PointPaths::through(&[0.0, 0.5, 1.0], &k).is_none());
    }
}
