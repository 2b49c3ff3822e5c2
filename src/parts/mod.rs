//! Moving parts found without user input: paper A's moving components, from the art itself.
//!
//! Flat-coloured characters paint each part in its own colours, so the parts of two poses
//! are found by colour: both poses share one [`palette`], each is cut into connected
//! [`regions`] of one colour (specks merged into their neighbours), regions are paired
//! between the poses by colour, position and size ([`matching`]). A region left without a
//! partner is a piece of a matched part cut in two by something in front of it when a
//! matched region of its colour exists (it joins the nearest), else something seen in one
//! pose only: it joins the matched parts it touches, so nothing is double exposed (the
//! morph draws it as part of its neighbour). The matched parts are put in a painter's order
//! inferred from which covers which ([`depth`]).
//!
//! The result is what a scene's `labels`/`components`/`layers` say by hand: a label image
//! per pose and one layer per part, back to front; rendering treats both alike.

mod depth;
mod matching;
mod palette;
mod regions;

use glam::Vec2;

use crate::raster::Pixmap;

pub use depth::{PartMotion, painter_order};
pub use matching::{MAX_COST, RegionFeatures, match_regions};
pub use palette::Palette;
pub use regions::{MAX_REGIONS, OUTSIDE, RegionMap};

/// Settings of the automatic split.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PartSettings {
    /// Colours in the shared palette.
    pub colours: usize,
    /// Regions with fewer pixels join a neighbour.
    pub min_area: u32,
}

impl Default for PartSettings {
    fn default() -> Self {
        PartSettings {
            colours: 12,
            min_area: 20,
        }
    }
}

/// A character's parts as label images, ready for the labelled pipeline.
#[derive(Clone, Debug, PartialEq)]
pub struct FoundParts {
    /// One label image per pose: part `k`'s pixels are [`FoundParts::label_colour`]`(k)`,
    /// pixels of no part are transparent.
    pub labels: [Pixmap; 2],
    /// How many parts were matched.
    pub count: usize,
    /// Parts back to front.
    pub order: Vec<usize>,
}

impl FoundParts {
    /// The label colour of part `k`: distinct for every part, never drawn.
    pub fn label_colour(k: usize) -> [u8; 3] {
        let k = k as u32 + 1;
        [(k & 0xff) as u8, ((k >> 8) & 0xff) as u8, 0x80]
    }

    /// The scene-style name of part `k`.
    pub fn name(k: usize) -> String {
        format!("part{}", k + 1)
    }
}

/// Splits and matches the parts of two poses; `origin_b` is where pose B's picture sits on
/// pose A's (the placement rendering uses). `None` when fewer than two parts match: the
/// figure is then best warped as one piece.
pub fn find_parts(
    pictures: [&Pixmap; 2],
    origin_b: Vec2,
    settings: &PartSettings,
) -> Option<FoundParts> {
    let palette = Palette::fit(&pictures, settings.colours)?;
    let mut maps = pictures.map(|p| RegionMap::split(p, &palette, settings.min_area));
    let origins = [Vec2::ZERO, origin_b];
    let features: Vec<Vec<RegionFeatures>> = (0..2)
        .map(|p| RegionFeatures::of_regions(pictures[p], &maps[p], origins[p]))
        .collect();
    let pairs = match_regions(&features[0], &features[1]);
    if pairs.len() < 2 {
        return None;
    }
    for (p, map) in maps.iter_mut().enumerate() {
        let mut keep = vec![false; map.count() as usize];
        for &(i, j) in &pairs {
            keep[[i, j][p]] = true;
        }
        join_occluded_pieces(map, &features[p], &keep);
        map.keep_only(&keep);
    }
    // Centroids after the merge: what each part has become.
    let merged: Vec<Vec<RegionFeatures>> = (0..2)
        .map(|p| RegionFeatures::of_regions(pictures[p], &maps[p], origins[p]))
        .collect();
    let motions: Vec<PartMotion> = pairs
        .iter()
        .map(|&(i, j)| PartMotion {
            a: i as u32,
            b: j as u32,
            shift: merged[1][j].centroid - merged[0][i].centroid,
        })
        .collect();
    let order = painter_order([&maps[0], &maps[1]], origin_b, &motions);
    let labels = [0, 1].map(|p| {
        let map = &maps[p];
        let mut part_of = vec![usize::MAX; map.count() as usize];
        for (k, &(i, j)) in pairs.iter().enumerate() {
            part_of[[i, j][p]] = k;
        }
        let mut out = Pixmap::new(map.width(), map.height());
        for (px, &l) in out.data_mut().chunks_exact_mut(4).zip(map.labels()) {
            if l != OUTSIDE {
                let [r, g, b] = FoundParts::label_colour(part_of[l as usize]);
                px.copy_from_slice(&[r, g, b, 255]);
            }
        }
        out
    });
    Some(FoundParts {
        labels,
        count: pairs.len(),
        order,
    })
}

/// Relabels every unmatched region to the nearest matched region of the same palette
/// class, where there is one: the two are one part that something in front cut in two.
fn join_occluded_pieces(map: &mut RegionMap, features: &[RegionFeatures], keep: &[bool]) {
    let to: Vec<u32> = (0..map.count())
        .map(|l| {
            if keep[l as usize] || features[l as usize].area == 0 {
                return l;
            }
            let here = features[l as usize].centroid;
            (0..map.count())
                .filter(|&m| keep[m as usize] && map.class(m) == map.class(l))
                .min_by(|&x, &y| {
                    let dx = features[x as usize].centroid.distance_squared(here);
                    let dy = features[y as usize].centroid.distance_squared(here);
                    dx.total_cmp(&dy)
                })
                .unwrap_or(l)
        })
        .collect();
    map.relabel(&to);
}

#[cfg(test)]
mod tests;
