//! Which matched part is in front: inferred from where one part hides another.
//!
//! A part moves between the poses roughly by the shift of its centroid. Where that shift
//! predicts the part's pixels in the other pose, but another part's pixels are there
//! instead, the other part covers it: a vote for "the other is in front". Votes from both
//! directions (A predicted into B, B back into A) are summed per pair, and the pairs'
//! verdicts are sorted topologically ([`order_from_votes`]).

use glam::Vec2;

use super::regions::{OUTSIDE, RegionMap};

/// One matched part's label in each pose and its centroid shift from A to B (in the
/// character's coordinates).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PartMotion {
    /// Region label in pose A.
    pub a: u32,
    /// Region label in pose B.
    pub b: u32,
    /// Centroid of B minus centroid of A.
    pub shift: Vec2,
}

/// Indices into `parts`, back to front. `origin_b` is where pose B's picture sits in pose
/// A's coordinates.
pub fn painter_order(maps: [&RegionMap; 2], origin_b: Vec2, parts: &[PartMotion]) -> Vec<usize> {
    let n = parts.len();
    // part_of[pose][label] = index of the matched part carrying that label.
    let part_of = |pose: usize| {
        let mut table = vec![usize::MAX; maps[pose].count() as usize];
        for (k, p) in parts.iter().enumerate() {
            table[[p.a, p.b][pose] as usize] = k;
        }
        table
    };
    let tables = [part_of(0), part_of(1)];
    // votes[front][back]
    let mut votes = vec![0u64; n * n];
    for (from, to) in [(0usize, 1usize), (1, 0)] {
        let (src, dst) = (maps[from], maps[to]);
        // Pose-`from` pixel coordinates to pose-`to` pixel coordinates, before the shift.
        let frame = if from == 0 { -origin_b } else { origin_b };
        let (dw, dh) = (dst.width() as i64, dst.height() as i64);
        let sw = src.width() as usize;
        for (i, &label) in src.labels().iter().enumerate() {
            if label == OUTSIDE {
                continue;
            }
            let back = tables[from][label as usize];
            if back == usize::MAX {
                continue;
            }
            let shift = if from == 0 {
                parts[back].shift
            } else {
                -parts[back].shift
            };
            let p = Vec2::new((i % sw) as f32, (i / sw) as f32) + frame + shift;
            let (x, y) = (p.x.round() as i64, p.y.round() as i64);
            if x < 0 || y < 0 || x >= dw || y >= dh {
                continue;
            }
            let there = dst.labels()[(y * dw + x) as usize];
            if there == OUTSIDE {
                continue;
            }
            let front = tables[to][there as usize];
            if front != usize::MAX && front != back {
                votes[front * n + back] += 1;
            }
        }
    }
    order_from_votes(&votes, n)
}

/// Back-to-front order from pairwise votes (`votes[front * n + back]`): every pair becomes
/// one edge, from the part that more often covers the other, weighted by the margin; the
/// parts are then sorted topologically, each time taking (in match order) a part that no
/// remaining part is behind. On a cycle, the weakest remaining edge is dropped and the sort
/// goes on, so one strong piece of evidence is never outvoted by a sum of unrelated ones
/// (net votes put a front arm behind the torso: T over K by 1,000 and F over T by 10 made
/// T's net larger than F's).
pub fn order_from_votes(votes: &[u64], n: usize) -> Vec<usize> {
    // margin[k][o]: the margin by which o covers k (o is drawn after k), 0 for no edge.
    let mut margin = vec![0u64; n * n];
    for k in 0..n {
        for o in 0..n {
            let (front, back) = (votes[o * n + k], votes[k * n + o]);
            if front > back {
                margin[k * n + o] = front - back;
            }
        }
    }
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        // A part is ready when nothing unplaced must be drawn before it.
        let ready =
            (0..n).find(|&k| !placed[k] && (0..n).all(|o| placed[o] || margin[o * n + k] == 0));
        match ready {
            Some(k) => {
                placed[k] = true;
                order.push(k);
            }
            None => {
                // A cycle among the unplaced parts: drop its weakest edge.
                let weakest = (0..n * n)
                    .filter(|&e| margin[e] > 0 && !placed[e / n] && !placed[e % n])
                    .min_by_key(|&e| (margin[e], e))
                    .expect("no ready part means an edge among the unplaced ones");
                margin[weakest] = 0;
            }
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::order_from_votes;

    /// Votes for `n` parts from (front, back, count) triples.
    fn votes(n: usize, evidence: &[(usize, usize, u64)]) -> Vec<u64> {
        let mut v = vec![0; n * n];
        for &(front, back, count) in evidence {
            v[front * n + back] += count;
        }
        v
    }

    #[test]
    fn a_small_margin_still_puts_the_front_arm_before_the_torso() {
        // K(0) = back arm, T(1) = torso, F(2) = front arm: T over K by 1,000, F over T by 10.
        let order = order_from_votes(&votes(3, &[(1, 0, 1000), (2, 1, 10)]), 3);
        assert_eq!(order, vec![0, 1, 2], "K, T, F back to front");
    }

    #[test]
    fn opposing_votes_are_netted_per_pair() {
        // 0 covers 1 300 times, 1 covers 0 100 times: 0 is in front.
        let order = order_from_votes(&votes(2, &[(0, 1, 300), (1, 0, 100)]), 2);
        assert_eq!(order, vec![1, 0]);
    }

    #[test]
    fn a_cycle_is_broken_at_its_weakest_edge() {
        // 1 over 0 by 50, 2 over 1 by 40, 0 over 2 by 5 (the weakest): 0, 1, 2.
        let order = order_from_votes(&votes(3, &[(1, 0, 50), (2, 1, 40), (0, 2, 5)]), 3);
        assert_eq!(order, vec![0, 1, 2]);
        // The same cycle with its weakest edge elsewhere: 2 over 1 by 3 is dropped.
        let order = order_from_votes(&votes(3, &[(1, 0, 50), (2, 1, 3), (0, 2, 60)]), 3);
        assert_eq!(order, vec![2, 0, 1]);
    }

    #[test]
    fn parts_without_evidence_keep_match_order() {
        assert_eq!(order_from_votes(&votes(4, &[]), 4), vec![0, 1, 2, 3]);
    }
}
