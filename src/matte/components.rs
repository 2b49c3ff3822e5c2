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
    /// Finds the components: 4-connected pieces of one level-set region with alpha >= 128.
    /// Pieces under `min_area` pixels join the neighbouring piece they share most border with.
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

/// Joins pieces smaller than `min_area` to the neighbouring piece sharing the longest border,
/// until none is left (or a small piece has no neighbour).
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
        let Some((_, a, _)) = best else { return };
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
