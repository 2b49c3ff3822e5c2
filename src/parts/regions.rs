//! A pose cut into regions of one palette colour: the candidate parts.
//!
//! Flat-coloured art paints each moving part in its own colours (an arm's sleeve, a boot),
//! so 4-connected runs of one palette class are its parts' pieces. Regions smaller than a
//! minimum area (antialiased seams, highlights, a pupil) are not parts of their own: they
//! join the neighbour they share the most border with, and so do the half-transparent
//! fringe pixels of the outline, so every visible pixel ends in a part.
//!
//! Cost: linear in pixels. At most [`MAX_REGIONS`] regions survive per picture (the largest;
//! a noisy or dithered picture has thousands of specks), so everything after the split
//! (matching, depth order, one layer per part) has a fixed bound whatever the picture.

use crate::raster::{Pixmap, neighbours4};

use super::palette::{Palette, opaque_colour};

/// Label of a pixel outside the figure.
pub const OUTSIDE: u32 = u32::MAX;

/// The most regions a picture keeps: beyond it only the largest stay and the rest join
/// their neighbours (a coarser split, never a refusal). Drawn characters have a few dozen
/// regions of 20 px or more; matching and depth order cost the square of this.
pub const MAX_REGIONS: usize = 64;

/// One label per pixel: the region it belongs to, or [`OUTSIDE`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RegionMap {
    width: u32,
    height: u32,
    labels: Vec<u32>,
    count: u32,
    /// The palette class of every label.
    classes: Vec<usize>,
    /// Which pixels are visible at all (alpha > 0): the area labels grow over.
    figure: Vec<bool>,
}

impl RegionMap {
    /// Splits `picture` into one region per connected run of a palette class; regions of
    /// fewer than `min_area` pixels are merged into their neighbours.
    pub fn split(picture: &Pixmap, palette: &Palette, min_area: u32) -> RegionMap {
        let (w, h) = (picture.width() as usize, picture.height() as usize);
        let class: Vec<Option<usize>> = picture
            .data()
            .chunks_exact(4)
            .map(|px| opaque_colour([px[0], px[1], px[2], px[3]]).map(|c| palette.class_of(c)))
            .collect();
        let mut labels = vec![OUTSIDE; w * h];
        let mut count = 0u32;
        let mut classes = Vec::new();
        let mut stack = Vec::new();
        for start in 0..w * h {
            let Some(k) = class[start] else { continue };
            if labels[start] != OUTSIDE {
                continue;
            }
            labels[start] = count;
            stack.push(start);
            while let Some(i) = stack.pop() {
                for j in neighbours4(i, w, h) {
                    if labels[j] == OUTSIDE && class[j] == Some(k) {
                        labels[j] = count;
                        stack.push(j);
                    }
                }
            }
            classes.push(k);
            count += 1;
        }
        let mut map = RegionMap {
            width: w as u32,
            height: h as u32,
            labels,
            count,
            classes,
            figure: picture.data().chunks_exact(4).map(|px| px[3] > 0).collect(),
        };
        map.absorb_small(min_area);
        map
    }

    /// Picture width.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Picture height.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// How many region labels are in use (labels are `0..count`, some possibly empty).
    pub fn count(&self) -> u32 {
        self.count
    }

    /// The label of every pixel, row-major.
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// The palette class of region `label`.
    pub fn class(&self, label: u32) -> usize {
        self.classes[label as usize]
    }

    /// Gives every pixel of region `l` the label `to[l]` (labels of merged regions).
    pub fn relabel(&mut self, to: &[u32]) {
        for l in &mut self.labels {
            if *l != OUTSIDE {
                *l = to[*l as usize];
            }
        }
    }

    /// Pixel count of every label.
    pub fn areas(&self) -> Vec<u32> {
        let mut areas = vec![0u32; self.count as usize];
        for &l in &self.labels {
            if l != OUTSIDE {
                areas[l as usize] += 1;
            }
        }
        areas
    }

    /// Relabels every pixel whose region is not `keep`'s: it joins the kept region it
    /// touches most, repeatedly, so kept regions grow over the others; pixels that touch no
    /// kept region (a piece apart from every kept one) end [`OUTSIDE`].
    pub fn keep_only(&mut self, keep: &[bool]) {
        for l in &mut self.labels {
            if *l != OUTSIDE && !keep[*l as usize] {
                *l = OUTSIDE;
            }
        }
        self.grow();
    }

    /// Merges regions under `min_area` pixels (all of them, when every region is that
    /// small) and the fringe into their neighbours; beyond [`MAX_REGIONS`], the smallest
    /// of the rest too.
    fn absorb_small(&mut self, min_area: u32) {
        let areas = self.areas();
        let mut keep: Vec<bool> = areas.iter().map(|&a| a >= min_area).collect();
        if !keep.iter().any(|&k| k) {
            keep.fill(true);
        }
        let mut kept: Vec<usize> = (0..keep.len()).filter(|&l| keep[l]).collect();
        if kept.len() > MAX_REGIONS {
            // Largest first, ties to the smaller label: the same picture keeps the same.
            kept.select_nth_unstable_by_key(MAX_REGIONS, |&l| (std::cmp::Reverse(areas[l]), l));
            for &l in &kept[MAX_REGIONS..] {
                keep[l] = false;
            }
        }
        self.keep_only(&keep);
    }

    /// Pass after pass, every visible pixel without a label takes the label most of its 8
    /// neighbours carry (ties to the smaller label), until none changes. Each pass looks
    /// only at the pixels next to those the pass before labelled (no other pixel can have
    /// gained a labelled neighbour), so the whole growth is linear in pixels.
    fn grow(&mut self) {
        let (w, h) = (self.width as usize, self.height as usize);
        let unlabelled = |labels: &[u32], i: usize| self.figure[i] && labels[i] == OUTSIDE;
        let mut todo: Vec<usize> = (0..w * h)
            .filter(|&i| {
                unlabelled(&self.labels, i)
                    && neighbours8(i, w, h).any(|j| self.labels[j] != OUTSIDE)
            })
            .collect();
        // The pass that last queued each pixel, so a pixel is looked at once per pass.
        let mut queued = vec![0u32; w * h];
        let mut pass = 1u32;
        let mut votes: Vec<(u32, u32)> = Vec::with_capacity(8);
        let mut assigned = Vec::new();
        while !todo.is_empty() {
            assigned.clear();
            for &i in &todo {
                votes.clear();
                for j in neighbours8(i, w, h) {
                    let l = self.labels[j];
                    if l == OUTSIDE {
                        continue;
                    }
                    match votes.iter_mut().find(|(label, _)| *label == l) {
                        Some(v) => v.1 += 1,
                        None => votes.push((l, 1)),
                    }
                }
                if let Some(&(l, _)) = votes
                    .iter()
                    .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
                {
                    assigned.push((i, l));
                }
            }
            for &(i, l) in &assigned {
                self.labels[i] = l;
            }
            pass += 1;
            todo.clear();
            for &(i, _) in &assigned {
                for j in neighbours8(i, w, h) {
                    if queued[j] != pass && unlabelled(&self.labels, j) {
                        queued[j] = pass;
                        todo.push(j);
                    }
                }
            }
        }
    }
}

fn neighbours8(i: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (x, y) = ((i % w) as i64, (i / w) as i64);
    (-1i64..=1)
        .flat_map(move |dy| (-1i64..=1).map(move |dx| (dx, dy)))
        .filter(|&d| d != (0, 0))
        .filter_map(move |(dx, dy)| {
            let (nx, ny) = (x + dx, y + dy);
            (nx >= 0 && ny >= 0 && nx < w as i64 && ny < h as i64)
                .then(|| ny as usize * w + nx as usize)
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_runs_become_regions_and_specks_join_a_neighbour() {
        let mut p = Pixmap::new(20, 10);
        p.fill_rect([0, 0, 10, 10], [200, 0, 0, 255]);
        p.fill_rect([10, 0, 20, 10], [0, 0, 200, 255]);
        // A 2x2 speck of a third colour inside the red half, and a red island far right.
        p.fill_rect([3, 3, 5, 5], [0, 200, 0, 255]);
        let palette = Palette::fit(&[&p], 3).unwrap();
        let map = RegionMap::split(&p, &palette, 10);
        let label = |x: usize, y: usize| map.labels()[y * 20 + x];
        assert_eq!(label(3, 3), label(0, 0), "the speck joins the red region");
        assert_ne!(label(0, 0), label(15, 5));
        let areas = map.areas();
        assert_eq!(areas[label(0, 0) as usize], 100);
        assert_eq!(areas[label(15, 5) as usize], 100);
    }

    #[test]
    fn beyond_the_cap_only_the_largest_regions_stay_and_every_pixel_keeps_a_label() {
        // 20 x 10 tiles of 6 x 6 in alternating colours (200 regions of 36 px), and one
        // larger tile: the largest 64 survive, the rest join them.
        let mut p = Pixmap::new(120, 60);
        for ty in 0..10 {
            for tx in 0..20 {
                let colour = if (tx + ty) % 2 == 0 {
                    [200, 0, 0, 255]
                } else {
                    [0, 0, 200, 255]
                };
                p.fill_rect([tx * 6, ty * 6, tx * 6 + 6, ty * 6 + 6], colour);
            }
        }
        p.fill_rect([0, 0, 6, 12], [0, 200, 0, 255]);
        let palette = Palette::fit(&[&p], 3).unwrap();
        let map = RegionMap::split(&p, &palette, 20);
        let areas = map.areas();
        let used = areas.iter().filter(|&&a| a > 0).count();
        assert_eq!(used, MAX_REGIONS, "{used} regions");
        assert!(map.labels().iter().all(|&l| l != OUTSIDE));
        assert_eq!(areas.iter().sum::<u32>(), 120 * 60);
        assert!(
            areas[map.labels()[0] as usize] >= 72,
            "the largest tile stays"
        );
    }

    #[test]
    fn pieces_apart_from_every_kept_region_end_outside() {
        let mut p = Pixmap::new(20, 4);
        p.fill_rect([0, 0, 8, 4], [200, 0, 0, 255]);
        p.fill_rect([12, 0, 20, 4], [0, 0, 200, 255]);
        let palette = Palette::fit(&[&p], 2).unwrap();
        let mut map = RegionMap::split(&p, &palette, 1);
        let blue = map.labels()[15] as usize;
        let mut keep = vec![true; map.count() as usize];
        keep[blue] = false;
        map.keep_only(&keep);
        assert_eq!(map.labels()[15], OUTSIDE);
        assert_ne!(map.labels()[0], OUTSIDE);
    }
}
