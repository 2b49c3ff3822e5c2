//! Moving components: the connected pieces of the level-set partition inside the matte.
//!
//! In: the level-set [`Partition`] and the [`Matte`]. Out: [`Components`], a label per
//! pixel of the picture (or none), with each component's area, box and colour. A character's
//! hair, face, shirt and boots come out as separate components; the scene file merges them
//! into the units that move together (a head, an arm).

use super::levelset::{Partition, flood_labels};
use super::{Matte, Rect};

/// No component: the pixel is background.
pub const NO_COMPONENT: u32 = u32::MAX;

/// Share of the subject's area (its pixels with alpha >= 128) under which a piece is not a
/// component of its own but joins its neighbour: the shipped cat's 54 pieces at 1/500 of the
/// rectangle included 1- and 2-pixel specks and slivers along the eyes' rims; at 1 % every
/// component is a part one could name and move (an ear, an eye, the muzzle).
pub const MIN_SHARE: f32 = 0.01;

/// One moving component.
#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    /// Pixel count.
    pub area: usize,
    /// Bounding box in picture pixels.
    pub bbox: Rect,
    /// Mean colour (RGB, 0..=255), from the level-set region it came from.
    pub mean_rgb: [f32; 3],
    /// Centroid in picture pixels (x, y).
    pub centroid: [f32; 2],
}

/// A labelling of the picture's pixels by moving component.
#[derive(Clone, Debug)]
pub struct Components {
    width: usize,
    height: usize,
    labels: Vec<u32>,
    parts: Vec<Component>,
}

impl Components {
    /// The components of the subject: [`Components::find`] with pieces under [`MIN_SHARE`]
    /// of the subject's area joining their neighbour.
    pub fn of_subject(partition: &Partition, matte: &Matte) -> Components {
        let area = matte.alpha().iter().filter(|&&a| a >= 128).count();
        Components::find(partition, matte, (MIN_SHARE * area as f32).ceil() as usize)
    }

    /// Finds the components: 4-connected pieces of one level-set region with alpha >= 128.
    /// Pieces under `min_area` pixels join the neighbouring piece they share most border
    /// with; one with no neighbour (an island of the matte) joins the piece whose centroid is
    /// nearest.
    pub fn find(partition: &Partition, matte: &Matte, min_area: usize) -> Components {
        let (rx, ry, rw, rh) = partition.rect().as_usize();
        let region = partition.labels();
        let inside: Vec<bool> = (0..rw * rh)
            .map(|i| matte.alpha()[(ry + i / rw) * matte.width() + rx + i % rw] >= 128)
            .collect();
        let mut local = flood_labels(rw, rh, |a, b| {
            inside[a] == inside[b] && (!inside[a] || region[a] == region[b])
        });
        // Background pieces get no component.
        for (l, &i) in local.iter_mut().zip(&inside) {
            if !i {
                *l = NO_COMPONENT;
            }
        }
        merge_small(&mut local, rw, rh, min_area.max(1));
        let mut labels = vec![NO_COMPONENT; matte.width() * matte.height()];
        for (i, &l) in local.iter().enumerate() {
            labels[(ry + i / rw) * matte.width() + rx + i % rw] = l;
        }
        let mut c = Components {
            width: matte.width(),
            height: matte.height(),
            labels,
            parts: Vec::new(),
        };
        c.relabel_dense();
        c.measure(partition);
        c
    }

    /// Components straight from a label per pixel (no measurements), for tests.
    #[cfg(test)]
    pub(crate) fn from_labels(width: usize, height: usize, labels: Vec<u32>) -> Components {
        Components {
            width,
            height,
            labels,
            parts: Vec::new(),
        }
    }

    /// The components, indexed by label.
    pub fn parts(&self) -> &[Component] {
        &self.parts
    }

    /// Component label per picture pixel, [`NO_COMPONENT`] for background.
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// Picture width.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Picture height.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The mask of one component over the picture.
    pub fn mask(&self, id: u32) -> Vec<bool> {
        self.labels.iter().map(|&l| l == id).collect()
    }

    /// Merges each group of labels into one component (as a scene file asks, e.g. hair and
    /// face into a head). Labels are renumbered densely in order of first appearance; an
    /// unknown label is an error naming it.
    pub fn merge(&mut self, groups: &[Vec<u32>], partition: &Partition) -> Result<(), String> {
        let n = self.parts.len() as u32;
        let mut target: Vec<u32> = (0..n).collect();
        for g in groups {
            let Some(&first) = g.first() else { continue };
            for &l in g {
                if l >= n {
                    return Err(format!("component {l} does not exist (there are {n})"));
                }
                target[l as usize] = first;
            }
        }
        for l in self.labels.iter_mut() {
            if *l != NO_COMPONENT {
                *l = target[*l as usize];
            }
        }
        self.relabel_dense();
        self.measure(partition);
        Ok(())
    }

    fn relabel_dense(&mut self) {
        let mut dense = std::collections::HashMap::new();
        for l in self.labels.iter_mut() {
            if *l != NO_COMPONENT {
                let next = dense.len() as u32;
                *l = *dense.entry(*l).or_insert(next);
            }
        }
    }

    fn measure(&mut self, partition: &Partition) {
        let n = self
            .labels
            .iter()
            .filter(|&&l| l != NO_COMPONENT)
            .max()
            .map_or(0, |&m| m + 1);
        let mut acc =
            vec![(0usize, [u32::MAX, u32::MAX, 0, 0], [0.0f64; 2], [0.0f64; 3]); n as usize];
        let (rx, ry, rw, _) = partition.rect().as_usize();
        for (i, &l) in self.labels.iter().enumerate() {
            if l == NO_COMPONENT {
                continue;
            }
            let (x, y) = (i % self.width, i / self.width);
            let a = &mut acc[l as usize];
            a.0 += 1;
            a.1[0] = a.1[0].min(x as u32);
            a.1[1] = a.1[1].min(y as u32);
            a.1[2] = a.1[2].max(x as u32);
            a.1[3] = a.1[3].max(y as u32);
            a.2[0] += x as f64;
            a.2[1] += y as f64;
            let r = partition.labels()[(y - ry) * rw + (x - rx)] as usize;
            let c = partition.regions()[r].mean_rgb;
            for (sum, v) in a.3.iter_mut().zip(c) {
                *sum += v as f64;
            }
        }
        self.parts = acc
            .into_iter()
            .map(|(area, b, s, c)| {
                let d = area.max(1) as f64;
                Component {
                    area,
                    bbox: Rect {
                        x: b[0],
                        y: b[1],
                        w: b[2] - b[0] + 1,
                        h: b[3] - b[1] + 1,
                    },
                    mean_rgb: c.map(|v| (v / d) as f32),
                    centroid: [(s[0] / d) as f32, (s[1] / d) as f32],
                }
            })
            .collect();
    }
}

/// Joins pieces smaller than `min_area` to the neighbouring piece sharing the longest border
/// (an island: to the piece with the nearest centroid), until none is left.
fn merge_small(labels: &mut [u32], w: usize, h: usize, min_area: usize) {
    loop {
        let n = labels
            .iter()
            .filter(|&&l| l != NO_COMPONENT)
            .max()
            .map_or(0, |&m| m as usize + 1);
        let mut area = vec![0usize; n];
        for &l in labels.iter() {
            if l != NO_COMPONENT {
                area[l as usize] += 1;
            }
        }
        // The smallest piece below the limit that has a neighbour.
        let mut border: std::collections::HashMap<(u32, u32), usize> = Default::default();
        for y in 0..h {
            for x in 0..w {
                let a = labels[y * w + x];
                if a == NO_COMPONENT {
                    continue;
                }
                for (nx, ny) in [(x + 1, y), (x, y + 1)] {
                    if nx < w && ny < h {
                        let b = labels[ny * w + nx];
                        if b != NO_COMPONENT && b != a {
                            *border.entry((a, b)).or_default() += 1;
                            *border.entry((b, a)).or_default() += 1;
                        }
                    }
                }
            }
        }
        let mut best: Option<(usize, u32, u32)> = None;
        for (&(a, b), &len) in &border {
            let ar = area[a as usize];
            if ar >= min_area {
                continue;
            }
            let better = match best {
                None => true,
                Some((bar, ba, bb)) => {
                    ar < bar || (ar == bar && (a < ba || (a == ba && len > border[&(ba, bb)])))
                }
            };
            if better {
                best = Some((ar, a, b));
            }
        }
        let Some((_, a, _)) = best else {
            if join_island(labels, w, &area, min_area) {
                continue;
            }
            return;
        };
        let b = border
            .iter()
            .filter(|((x, _), _)| *x == a)
            .max_by_key(|((_, y), len)| (**len, std::cmp::Reverse(*y)))
            .map(|((_, y), _)| *y)
            .expect("a has a neighbour");
        for l in labels.iter_mut() {
            if *l == a {
                *l = b;
            }
        }
    }
}

/// Joins the smallest piece under `min_area` (all of which have no neighbour) to the piece
/// with the nearest centroid; false when there is no such pair.
fn join_island(labels: &mut [u32], w: usize, area: &[usize], min_area: usize) -> bool {
    let mut sum = vec![[0.0f64; 2]; area.len()];
    for (i, &l) in labels.iter().enumerate() {
        if l != NO_COMPONENT {
            sum[l as usize][0] += (i % w) as f64;
            sum[l as usize][1] += (i / w) as f64;
        }
    }
    let centre = |l: usize| [sum[l][0] / area[l] as f64, sum[l][1] / area[l] as f64];
    let live: Vec<usize> = (0..area.len()).filter(|&l| area[l] > 0).collect();
    let Some(&a) = live
        .iter()
        .filter(|&&l| area[l] < min_area)
        .min_by_key(|&&l| (area[l], l))
    else {
        return false;
    };
    let ca = centre(a);
    let dist = |l: usize| {
        let c = centre(l);
        (c[0] - ca[0]).powi(2) + (c[1] - ca[1]).powi(2)
    };
    let Some(&b) = live
        .iter()
        .filter(|&&l| l != a)
        .min_by(|&&x, &&y| dist(x).total_cmp(&dist(y)))
    else {
        return false;
    };
    for l in labels.iter_mut() {
        if *l == a as u32 {
            *l = b as u32;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_pieces_join_a_neighbour_and_islands_the_nearest_piece() {
        // Two 10 x 10 pieces side by side (labels 0 and 1), a 2-pixel piece touching piece 1
        // (label 2) and a lone pixel far right of piece 1 (label 3).
        let (w, h) = (30, 10);
        let mut labels = vec![NO_COMPONENT; w * h];
        for y in 0..10 {
            for x in 0..20 {
                labels[y * w + x] = (x / 10) as u32;
            }
        }
        labels[20] = 2;
        labels[w + 20] = 2;
        labels[5 * w + 28] = 3;
        merge_small(&mut labels, w, h, 5);
        assert_eq!(labels[20], 1, "the small piece joined the piece it touches");
        assert_eq!(labels[5 * w + 28], 1, "the island joined the nearest piece");
        assert_eq!(labels[0], 0);
        assert_eq!(labels[5 * w + 15], 1);
    }
}
