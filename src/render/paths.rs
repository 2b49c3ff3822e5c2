//! Where each contour point of a layer is at phase s: the in-between contour that both
//! poses' textures are warped onto.
//!
//! Two kinds of path, one representation (knots at increasing phases, piecewise linear):
//!
//! - direct: the straight line from the point's position in pose A to its correspondence in
//!   pose B (two knots), the foundation's interpolation of anchor displacements;
//! - key-motions: pose A, the ten fitted key-motion contours at `s = i / 11`, and the
//!   regression's end contour (twelve knots), plus a residual: what the smooth field leaves
//!   of each correspondence at pose B. The residual (mostly correspondence noise) enters only
//!   over the second half of the motion, eased, so in-betweens up to `s = 0.5` are the
//!   regression's own contours and pose B is still reached exactly at `s = 1`.
//!
//! Outside `[0, 1]` the first and last segments extend linearly (the residual stays whole).

use glam::Vec2;

/// Every point's path from pose A (s = 0) to pose B (s = 1), in actor coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct PointPaths {
    count: usize,
    /// Knot phases, increasing, from 0 to 1.
    phases: Vec<f32>,
    /// `knots[k * count + i]`: point i at `phases[k]`.
    knots: Vec<Vec2>,
    /// Pose B's correspondence minus the last knot, per point (empty for direct paths).
    residual: Vec<Vec2>,
}

/// Weight of the residual at phase `s`: 0 up to `s = 0.5`, then a smoothstep to 1 at `s = 1`.
fn residual_weight(s: f32) -> f32 {
    let t = (2.0 * s - 1.0).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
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
            residual: Vec::new(),
        }
    }

    /// Paths through `knots` (one position per point at each of `phases`, which must
    /// increase from 0 to 1), ending at the correspondences `b` by the eased residual.
    /// `None` when the shapes disagree or the phases are not increasing from 0 to 1.
    pub fn through(phases: &[f32], knots: &[Vec<Vec2>], b: &[Vec2]) -> Option<Self> {
        let count = b.len();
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
        let last = &knots[knots.len() - 1];
        Some(PointPaths {
            count,
            phases: phases.to_vec(),
            knots: knots.concat(),
            residual: b.iter().zip(last).map(|(b, k)| *b - *k).collect(),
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

    /// Whether these are the regression's key-motion paths (not straight lines).
    pub fn is_fitted(&self) -> bool {
        !self.residual.is_empty()
    }

    /// Every point's position at phase `s`, written over `out` (no allocation once `out`
    /// has the capacity).
    pub fn at(&self, s: f32, out: &mut Vec<Vec2>) {
        let segments = self.phases.len() - 1;
        let k = self.phases[1..segments]
            .iter()
            .take_while(|&&p| p <= s)
            .count();
        let (p0, p1) = (self.phases[k], self.phases[k + 1]);
        let t = (s - p0) / (p1 - p0);
        let from = &self.knots[k * self.count..(k + 1) * self.count];
        let to = &self.knots[(k + 1) * self.count..(k + 2) * self.count];
        out.clear();
        out.extend(from.iter().zip(to).map(|(a, b)| *a + (*b - *a) * t));
        if !self.residual.is_empty() {
            let w = residual_weight(s);
            if w > 0.0 {
                for (p, r) in out.iter_mut().zip(&self.residual) {
                    *p += *r * w;
                }
            }
        }
    }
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
    fn fitted_paths_pass_their_knots_and_end_at_pose_b() {
        let phases = [0.0, 0.5, 1.0];
        let knots = vec![
            vec![Vec2::ZERO, Vec2::new(5.0, 5.0)],
            vec![Vec2::new(2.0, 6.0), Vec2::new(5.0, 9.0)],
            vec![Vec2::new(4.0, 4.0), Vec2::new(5.0, 13.0)],
        ];
        let b = [Vec2::new(4.5, 4.0), Vec2::new(5.0, 12.0)];
        let paths = PointPaths::through(&phases, &knots, &b).unwrap();
        let mut out = Vec::new();
        paths.at(0.0, &mut out);
        assert_eq!(out, knots[0]);
        paths.at(0.5, &mut out);
        assert_eq!(out, knots[1], "no residual up to the middle");
        paths.at(0.25, &mut out);
        assert!((out[0] - Vec2::new(1.0, 3.0)).length() < 1e-6);
        paths.at(1.0, &mut out);
        assert!((out[0] - b[0]).length() < 1e-6 && (out[1] - b[1]).length() < 1e-6);
        paths.at(0.75, &mut out);
        assert!((out[0] - Vec2::new(3.0 + 0.25, 5.0)).length() < 1e-6);
    }

    #[test]
    fn bad_knots_are_refused() {
        let k = vec![vec![Vec2::ZERO]; 2];
        assert!(PointPaths::through(&[0.0, 1.0], &k, &[Vec2::ZERO, Vec2::ONE]).is_none());
        assert!(PointPaths::through(&[0.0, 0.9], &k, &[Vec2::ZERO]).is_none());
        assert!(PointPaths::through(&[1.0, 0.0], &k, &[Vec2::ZERO]).is_none());
    }
}
