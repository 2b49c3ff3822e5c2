//! Nearest performed pose by a vantage-point tree: plausibility (the distance from a
//! synthesised pose to the nearest training pose) is asked for every held-out frame of every
//! candidate of model selection, so the training poses of a fold are indexed once and shared
//! by all candidates instead of being scanned in full for each query.
//!
//! The distance is [`pose_distance`] (the mean joint distance), a metric: each node keeps a
//! vantage pose and the median distance `mu` of its subtree's poses to it; the triangle
//! inequality bounds the distance from a query to every pose inside (`d(q, v) - mu`) and
//! outside (`mu - d(q, v)`), so whole subtrees are skipped. The answer is exact.

use nalgebra::Vector3;

/// Canonical joint positions of one pose.
pub type Joints = Vec<Vector3<f64>>;

/// Mean distance between corresponding joints.
pub fn pose_distance(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q).norm()).sum::<f64>() / a.len().max(1) as f64
}

/// The training poses of one fold, arranged for nearest-pose queries.
pub struct PoseTree {
    /// Poses in tree order: the vantage of a range `lo..hi` at `lo`, then the poses within
    /// its radius, then the poses beyond it.
    poses: Vec<Joints>,
    /// Radius (median distance to the vantage) of the node whose vantage is at each index.
    radius: Vec<f64>,
}

impl PoseTree {
    /// Indexes `poses` (empty is allowed: every query then answers infinity).
    pub fn new(poses: Vec<Joints>) -> Self {
        let mut tree = PoseTree {
            radius: vec![0.0; poses.len()],
            poses,
        };
        let mut distances = Vec::with_capacity(tree.poses.len());
        tree.build(0, tree.poses.len(), &mut distances);
        tree
    }

    /// Number of indexed poses.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether no pose is indexed.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    fn build(&mut self, lo: usize, hi: usize, distances: &mut Vec<(f64, usize)>) {
        if hi - lo <= 1 {
            return;
        }
        // The vantage is the first pose of the range: deterministic, and the input order
        // (time) makes it an arbitrary enough pick for poses along a take.
        distances.clear();
        distances
            .extend((lo + 1..hi).map(|i| (pose_distance(&self.poses[lo], &self.poses[i]), i - lo)));
        let mid = distances.len() / 2;
        distances.select_nth_unstable_by(mid, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mu = distances[mid].0;
        // Reorder the range: vantage, the poses up to and including the median, the rest.
        let order: Vec<usize> = std::iter::once(0)
            .chain(distances[..=mid].iter().map(|&(_, k)| k))
            .chain(distances[mid + 1..].iter().map(|&(_, k)| k))
            .collect();
        let moved: Vec<Joints> = order
            .iter()
            .map(|&k| std::mem::take(&mut self.poses[lo + k]))
            .collect();
        for (slot, pose) in self.poses[lo..hi].iter_mut().zip(moved) {
            *slot = pose;
        }
        self.radius[lo] = mu;
        let split = split(lo, hi);
        debug_assert_eq!(split, lo + 2 + mid);
        self.build(lo + 1, split, distances);
        self.build(split, hi, distances);
    }

    /// The distance from `pose` to the nearest indexed pose (infinity when there is none).
    pub fn nearest_distance(&self, pose: &[Vector3<f64>]) -> f64 {
        let mut best = f64::INFINITY;
        self.search(0, self.poses.len(), pose, &mut best);
        best
    }

    fn search(&self, lo: usize, hi: usize, query: &[Vector3<f64>], best: &mut f64) {
        if lo >= hi {
            return;
        }
        let d = pose_distance(query, &self.poses[lo]);
        *best = best.min(d);
        if hi - lo == 1 {
            return;
        }
        let mu = self.radius[lo];
        let inside = (lo + 1, split(lo, hi));
        let outside = (inside.1, hi);
        // Nearer side first, so the bound tightens early.
        if d <= mu {
            if d - mu <= *best {
                self.search(inside.0, inside.1, query, best);
            }
            if mu - d <= *best {
                self.search(outside.0, outside.1, query, best);
            }
        } else {
            if mu - d <= *best {
                self.search(outside.0, outside.1, query, best);
            }
            if d - mu <= *best {
                self.search(inside.0, inside.1, query, best);
            }
        }
    }
}

/// Where the poses within a node's radius end: the vantage at `lo`, then the median
/// distance's pose and the half of the others nearer than it.
fn split(lo: usize, hi: usize) -> usize {
    lo + 2 + (hi - lo - 1) / 2
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeded_rng::{SeededRng, seeded_rng};
    use rand::RngExt;

    /// The nearest distance by a full scan.
    fn nearest_distance(pose: &[Vector3<f64>], poses: &[Joints]) -> f64 {
        poses
            .iter()
            .map(|p| pose_distance(pose, p))
            .fold(f64::INFINITY, f64::min)
    }

    fn random_poses(n: usize, joints: usize, rng: &mut SeededRng) -> Vec<Joints> {
        (0..n)
            .map(|i| {
                // Poses along a curve plus noise, like frames of a take.
                let t = i as f64 * 0.05;
                (0..joints)
                    .map(|j| {
                        let j = j as f64;
                        Vector3::new(
                            (t + j).sin() + 0.1 * rng.random::<f64>(),
                            (t * 0.7 + j).cos() + 0.1 * rng.random::<f64>(),
                            j + 0.1 * rng.random::<f64>(),
                        )
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn the_tree_finds_exactly_what_a_full_scan_finds() {
        let mut rng = seeded_rng(3);
        for n in [0, 1, 2, 3, 7, 64, 500] {
            let poses = random_poses(n, 5, &mut rng);
            let tree = PoseTree::new(poses.clone());
            assert_eq!(tree.len(), n);
            for query in random_poses(40, 5, &mut rng) {
                let want = nearest_distance(&query, &poses);
                let got = tree.nearest_distance(&query);
                assert!(
                    want == got || (want - got).abs() < 1e-12,
                    "n = {n}: {got} vs {want}"
                );
            }
            // An indexed pose is at distance 0 from itself.
            if let Some(p) = poses.get(n / 2) {
                assert_eq!(tree.nearest_distance(p), 0.0);
            }
        }
    }
}
