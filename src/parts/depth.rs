//! Which matched part is in front: inferred from where one part hides another.
//!
//! A part moves between the poses roughly by the shift of its centroid. Where that shift
//! predicts the part's pixels in the other pose, but another part's pixels are there
//! instead, the other part covers it: a vote for "the other is in front". Votes from both
//! directions (A predicted into B, B back into A) are summed, and parts are drawn back to
//! front by their net votes (won minus lost), ties in match order.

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
    let net = |k: usize| -> i64 {
        (0..n)
            .map(|o| votes[k * n + o] as i64 - votes[o * n + k] as i64)
            .sum()
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&k| (net(k), k));
    order
}
