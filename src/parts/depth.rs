//! Which matched part is in front: inferred from where one part hides another.
//!
//! A part moves between the poses roughly by the shift of its centroid. Where that shift
//! predicts the part's pixels in the other pose, but another part's pixels are there
//! instead, the other part covers it: a vote for "the other is in front". Votes from both
//! directions (A predicted into B, B back into A) are summed per pair, and the pairs'
//! verdicts are sorted topologically ([`order_from_votes`]).
//!
//! Parts that move together (an eye and its socket, an accent and the region it is painted
//! on) never cover one another, so they cast no such votes. For them the outline is the
//! evidence: a part whose every border pixel touches one other part, in both poses, is
//! enclosed by it and can only be seen if it is in front ([`enclosure_votes`]): one vote per
//! pixel of the enclosed part in each pose, the pixels the encloser would hide.

use glam::Vec2;

use crate::raster::neighbours4;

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
    enclosure_votes(maps, &tables, n, &mut votes);
    order_from_votes(&votes, n)
}

/// Adds the enclosure evidence to `votes` (`votes[front * n + back]` for `n` parts,
/// `tables[pose][label]` the matched part of a label, `usize::MAX` for none): a part enclosed by the same other
/// part in both poses gets one vote per pixel it has in each pose for being in front of it.
fn enclosure_votes(maps: [&RegionMap; 2], tables: &[Vec<usize>; 2], n: usize, votes: &mut [u64]) {
    let found = [0, 1].map(|pose| enclosers(maps[pose], &tables[pose], n));
    for k in 0..n {
        if let (Some((e, area_a)), Some((e_b, area_b))) = (found[0][k], found[1][k])
            && e == e_b
        {
            votes[k * n + e] += area_a + area_b;
        }
    }
}

/// For every part (index into the matched parts), the part that encloses it in one pose and
/// its own pixel count there: every pixel 4-adjacent to the part and not of it belongs to
/// that one other part (none when any is outside the figure, off the picture, or of a third
/// part or an unmatched region).
fn enclosers(map: &RegionMap, table: &[usize], n: usize) -> Vec<Option<(usize, u64)>> {
    /// What a part's border touches so far.
    #[derive(Clone, Copy)]
    enum Border {
        Nothing,
        Only(usize),
        Open,
    }
    let (w, h) = (map.width() as usize, map.height() as usize);
    let labels = map.labels();
    let part = |i: usize| match labels[i] {
        OUTSIDE => usize::MAX,
        l => table[l as usize],
    };
    let mut border = vec![Border::Nothing; n];
    let mut area = vec![0u64; n];
    for i in 0..w * h {
        let k = part(i);
        if k == usize::MAX {
            continue;
        }
        area[k] += 1;
        let (x, y) = (i % w, i / w);
        if x == 0 || y == 0 || x + 1 == w || y + 1 == h {
            border[k] = Border::Open;
            continue;
        }
        for j in neighbours4(i, w, h) {
            let other = part(j);
            if other == k {
                continue;
            }
            border[k] = match (border[k], other) {
                (_, usize::MAX) | (Border::Open, _) => Border::Open,
                (Border::Nothing, o) => Border::Only(o),
                (Border::Only(e), o) if e == o => Border::Only(e),
                (Border::Only(_), _) => Border::Open,
            };
        }
    }
    border
        .iter()
        .zip(&area)
        .map(|(b, &a)| match *b {
            Border::Only(e) => Some((e, a)),
            _ => None,
        })
        .collect()
}

/// Back-to-front order from pairwise votes (`votes[front * n + back]`): every pair becomes
/// one edge, from the part that more often covers the other, weighted by the margin; the
/// parts are then sorted topologically, each time taking (in match order) a part that no
/// remaining part is behind. On a cycle, the weakest edge that lies on a cycle among the
/// remaining parts is dropped and the sort goes on (an edge elsewhere, however weak, is
/// evidence no cycle contradicts and stays), so one strong piece of evidence is never
/// outvoted by a sum of unrelated ones (net votes put a front arm behind the torso: T over
/// K by 1,000 and F over T by 10 made T's net larger than F's).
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
                // A cycle among the unplaced parts: drop the weakest edge on one. Edge
                // `k * n + o` (k before o) closes a cycle when o leads back to k.
                let reach = reachable(&margin, &placed);
                let weakest = (0..n * n)
                    .filter(|&e| margin[e] > 0 && !placed[e / n] && !placed[e % n])
                    .filter(|&e| reach[(e % n) * n + e / n])
                    .min_by_key(|&e| (margin[e], e))
                    .expect("no ready part means a cycle among the unplaced ones");
                margin[weakest] = 0;
            }
        }
    }
    order
}

/// `reach[a * n + b]`: b can be reached from a along edges (`margin[k * n + o] > 0`, k
/// before o) among the parts not yet `placed` (the transitive closure, Warshall's).
fn reachable(margin: &[u64], placed: &[bool]) -> Vec<bool> {
    let n = placed.len();
    let mut reach: Vec<bool> = (0..n * n)
        .map(|e| margin[e] > 0 && !placed[e / n] && !placed[e % n])
        .collect();
    for via in (0..n).filter(|&v| !placed[v]) {
        for a in 0..n {
            if reach[a * n + via] {
                for b in 0..n {
                    reach[a * n + b] |= reach[via * n + b];
                }
            }
        }
    }
    reach
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use super::{PartMotion, order_from_votes, painter_order};
    use crate::parts::{Palette, RegionMap};
    use crate::raster::Pixmap;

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
    fn only_an_edge_on_the_cycle_is_dropped() {
        // 0, 1, 2 form a cycle whose weakest edge is 0 over 2 by 20; 3 is in front of 2 by
        // 30, and 4 in front of 3 by 5, the weakest edge of all but on no cycle: it stays,
        // so 4 is drawn last, not first.
        let evidence = [(1, 0, 50), (2, 1, 40), (0, 2, 20), (3, 2, 30), (4, 3, 5)];
        let order = order_from_votes(&votes(5, &evidence), 5);
        assert_eq!(order, vec![0, 1, 2, 3, 4]);
    }

    /// A grey head with a yellow eye inside it, in two poses that differ only by where the
    /// figure stands (so no part covers another anywhere), and the parts' labels.
    fn head_with_eye(x: u32, top: u32) -> Pixmap {
        let mut p = Pixmap::new(60, 40);
        p.fill_rect([x, top, x + 30, 35], [90, 100, 120, 255]);
        p.fill_rect([x + 10, 15, x + 18, 23], [240, 200, 30, 255]);
        p
    }

    #[test]
    fn an_enclosed_part_is_in_front_of_its_encloser() {
        let pictures = [head_with_eye(5, 5), head_with_eye(20, 5)];
        let palette = Palette::fit(&[&pictures[0], &pictures[1]], 4).unwrap();
        let maps = pictures.clone().map(|p| RegionMap::split(&p, &palette, 4));
        let label = |pose: usize, x: u32, y: u32| maps[pose].labels()[(y * 60 + x) as usize];
        // Listed eye first, so match order alone would put it at the back.
        let parts = [(16, 20), (8, 8)].map(|(x, y)| PartMotion {
            a: label(0, x, y),
            b: label(1, x + 15, y),
            shift: Vec2::new(15.0, 0.0),
        });
        assert_ne!(parts[0].a, parts[1].a, "eye and head are two regions");
        let order = painter_order([&maps[0], &maps[1]], Vec2::ZERO, &parts);
        assert_eq!(order, vec![1, 0], "head, then the eye");
        // An eye that pokes out of the head's top in one pose is not enclosed in both: no
        // vote, and no part covers another.
        let open = head_with_eye(20, 18);
        let maps = [pictures[0].clone(), open].map(|p| RegionMap::split(&p, &palette, 4));
        let order = painter_order([&maps[0], &maps[1]], Vec2::ZERO, &parts);
        assert_eq!(order, vec![0, 1], "no evidence: match order");
    }

    #[test]
    fn parts_without_evidence_keep_match_order() {
        assert_eq!(order_from_votes(&votes(4, &[]), 4), vec![0, 1, 2, 3]);
    }
}
