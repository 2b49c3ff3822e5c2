//! Which region of pose A is which region of pose B.
//!
//! A part keeps its colours, moves a limb's length or less between two key poses, and keeps
//! roughly its size (foreshortening aside). The cost of pairing two regions adds those three
//! differences in units where each is about one at the edge of plausible; pairs are taken
//! cheapest first, each region at most once (a greedy assignment: with a few dozen regions a
//! part's right partner is nearly always its cheapest), and pairs costlier than
//! [`MAX_COST`] stay unmatched: a region seen in one pose only.

use glam::Vec2;

use super::palette::opaque_colour;
use super::regions::{OUTSIDE, RegionMap};
use crate::raster::Pixmap;

/// Mean colour difference (sum over channels, 0-255 each) that costs one.
const COLOUR_UNIT: f32 = 30.0;
/// Centroid distance (pixels) that costs one.
const DISTANCE_UNIT: f32 = 10.0;
/// Cost of doubling or halving in area.
const AREA_LOG2_COST: f32 = 1.4;
/// Pairs above this cost are not the same part.
pub const MAX_COST: f32 = 8.0;

/// What a region looks like, for matching.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegionFeatures {
    /// Opaque pixel count (0 for an unused label).
    pub area: u32,
    /// Mean pixel position, in the pose's placement on the character (pose B shifted by its
    /// origin), so the two poses' centroids compare.
    pub centroid: Vec2,
    /// Mean straight RGB.
    pub colour: [f32; 3],
}

impl RegionFeatures {
    /// Every label's features; `origin` is where the picture's top-left corner sits.
    pub fn of_regions(picture: &Pixmap, map: &RegionMap, origin: Vec2) -> Vec<RegionFeatures> {
        let n = map.count() as usize;
        let mut sums = vec![[0.0f64; 6]; n];
        let w = map.width() as usize;
        for (i, (&l, px)) in map
            .labels()
            .iter()
            .zip(picture.data().chunks_exact(4))
            .enumerate()
        {
            // The fringe counts for none: its colours are half the background's.
            let Some(rgb) = opaque_colour([px[0], px[1], px[2], px[3]]) else {
                continue;
            };
            if l == OUTSIDE {
                continue;
            }
            let s = &mut sums[l as usize];
            s[0] += 1.0;
            s[1] += (i % w) as f64 + 0.5;
            s[2] += (i / w) as f64 + 0.5;
            // A pixel that the small-region merge gave to this region keeps its own
            // colour here: the mean is what the region looks like on screen.
            for ch in 0..3 {
                s[3 + ch] += rgb[ch] as f64;
            }
        }
        sums.iter()
            .map(|s| {
                let n = s[0].max(1.0);
                RegionFeatures {
                    area: s[0] as u32,
                    centroid: origin + Vec2::new((s[1] / n) as f32, (s[2] / n) as f32),
                    colour: [0, 1, 2].map(|ch| (s[3 + ch] / n) as f32),
                }
            })
            .collect()
    }

    /// How unlikely it is that `self` and `other` are one part.
    pub fn cost(&self, other: &RegionFeatures) -> f32 {
        let colour: f32 = (0..3)
            .map(|ch| (self.colour[ch] - other.colour[ch]).abs())
            .sum();
        let distance = self.centroid.distance(other.centroid);
        let area = (self.area.max(1) as f32 / other.area.max(1) as f32)
            .log2()
            .abs();
        colour / COLOUR_UNIT + distance / DISTANCE_UNIT + area * AREA_LOG2_COST
    }
}

/// Pairs `(region of A, region of B)`, cheapest first; every region in at most one pair;
/// unused labels (area 0) never pair.
pub fn match_regions(a: &[RegionFeatures], b: &[RegionFeatures]) -> Vec<(usize, usize)> {
    let mut candidates: Vec<(f32, usize, usize)> = Vec::new();
    for (i, fa) in a.iter().enumerate().filter(|(_, f)| f.area > 0) {
        for (j, fb) in b.iter().enumerate().filter(|(_, f)| f.area > 0) {
            let cost = fa.cost(fb);
            if cost < MAX_COST {
                candidates.push((cost, i, j));
            }
        }
    }
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
    let (mut used_a, mut used_b) = (vec![false; a.len()], vec![false; b.len()]);
    let mut pairs = Vec::new();
    for (_, i, j) in candidates {
        if !used_a[i] && !used_b[j] {
            used_a[i] = true;
            used_b[j] = true;
            pairs.push((i, j));
        }
    }
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn region(area: u32, x: f32, y: f32, colour: [f32; 3]) -> RegionFeatures {
        RegionFeatures {
            area,
            centroid: Vec2::new(x, y),
            colour,
        }
    }

    #[test]
    fn same_coloured_parts_pair_by_position_and_strangers_stay_alone() {
        let red = [200.0, 20.0, 20.0];
        let a = vec![
            region(100, 10.0, 10.0, red),
            region(100, 40.0, 10.0, red),
            region(50, 25.0, 30.0, [0.0, 0.0, 255.0]),
        ];
        let b = vec![
            region(95, 44.0, 12.0, red),
            region(105, 13.0, 11.0, red),
            region(60, 25.0, 30.0, [0.0, 255.0, 0.0]),
        ];
        let pairs = match_regions(&a, &b);
        assert_eq!(pairs.len(), 2, "{pairs:?}");
        assert!(
            pairs.contains(&(0, 1)) && pairs.contains(&(1, 0)),
            "{pairs:?}"
        );
    }
}
