//! Paths along a figure's morphological skeleton and its distance to the outside: the
//! measurements a rig is read from.

use glam::Vec2;

use crate::matte::thinning::{endpoints, thin};
use crate::raster::Pixmap;

use super::join::{join, opaque, parts_mask};

/// A figure's opaque mask, its thinned skeleton and each pixel's distance to the outside.
pub struct Traced {
    /// Mask width in pixels.
    pub width: usize,
    /// Mask height in pixels.
    pub height: usize,
    /// Opaque pixels (alpha >= 128), row-major.
    pub mask: Vec<bool>,
    /// Skeleton pixels, row-major.
    pub skeleton: Vec<bool>,
    /// Chamfer distance (3-4 weights, in pixels) from each opaque pixel to the nearest
    /// transparent one; 0 outside.
    pub depth: Vec<f32>,
    /// Skeleton pixels with one skeleton neighbour.
    pub ends: Vec<usize>,
    /// Bounding box of the mask: x0, y0, x1, y1 (inclusive).
    pub bounds: [usize; 4],
}

impl Traced {
    /// Traces `mask` (`width x height`): its skeleton and depth; `None` when it is empty.
    pub fn new(mask: Vec<bool>, width: usize, height: usize) -> Option<Self> {
        let skeleton = thin(&mask, width, height);
        let depth = chamfer_depth(&mask, width, height);
        Self::assemble(mask, skeleton, depth, width, height)
    }

    /// Traces an outlined drawing: its opaque mask cut along the ink into parts, each
    /// part thinned to its bone and the bones joined into one tree ([`super::join`]); the
    /// depth is to the nearest outside or ink, so the narrowest place between two parts
    /// is where they meet. A drawing without fill inside its ink is traced whole.
    pub fn of_picture(picture: &Pixmap) -> Option<Self> {
        let (width, height) = (picture.width() as usize, picture.height() as usize);
        let mask = opaque(picture);
        let bounds = bounds(&mask, width)?;
        let parts = parts_mask(picture, (bounds[3] - bounds[1] + 1) as f32);
        if !parts.iter().any(|&p| p) {
            return Self::new(mask, width, height);
        }
        let mut skeleton = thin(&parts, width, height);
        join(&mut skeleton, &mask, width, height);
        let depth = chamfer_depth(&parts, width, height);
        Self::assemble(mask, skeleton, depth, width, height)
    }

    /// The traced figure from its mask, skeleton and depth; `None` when the mask is empty.
    fn assemble(
        mask: Vec<bool>,
        skeleton: Vec<bool>,
        depth: Vec<f32>,
        width: usize,
        height: usize,
    ) -> Option<Self> {
        let bounds = bounds(&mask, width)?;
        let ends = endpoints(&skeleton, width, height)
            .into_iter()
            .map(|(x, y)| y * width + x)
            .collect();
        Some(Traced {
            width,
            height,
            mask,
            skeleton,
            depth,
            ends,
            bounds,
        })
    }

    /// The figure's height in pixels: the unit every rig measure scales with.
    pub fn figure_height(&self) -> f32 {
        (self.bounds[3] - self.bounds[1] + 1) as f32
    }

    /// Pixel index `i` as a point.
    pub fn point(&self, i: usize) -> Vec2 {
        Vec2::new((i % self.width) as f32, (i / self.width) as f32)
    }

    /// The shortest 8-connected path along the skeleton from `from` to `to` (pixel
    /// indices, both ends included); `None` when they are not connected.
    pub fn path(&self, from: usize, to: usize) -> Option<Vec<usize>> {
        let parent = self.search(from);
        if parent[to] == usize::MAX {
            return None;
        }
        let mut path = vec![to];
        while *path.last()? != from {
            path.push(parent[*path.last()?]);
        }
        path.reverse();
        Some(path)
    }

    /// Breadth-first search over skeleton pixels from `from`: each reached pixel's
    /// predecessor (`from` is its own), `usize::MAX` where not reached.
    pub fn search(&self, from: usize) -> Vec<usize> {
        let (w, h) = (self.width as isize, self.height as isize);
        let mut parent = vec![usize::MAX; self.skeleton.len()];
        parent[from] = from;
        let mut queue = std::collections::VecDeque::from([from]);
        while let Some(i) = queue.pop_front() {
            let (x, y) = ((i % self.width) as isize, (i / self.width) as isize);
            for (dx, dy) in NEIGHBOURS8 {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= w || ny >= h {
                    continue;
                }
                let j = (ny * w + nx) as usize;
                if self.skeleton[j] && parent[j] == usize::MAX {
                    parent[j] = i;
                    queue.push_back(j);
                }
            }
        }
        parent
    }
}

/// Bounding box (x0, y0, x1, y1, inclusive) of the set pixels of `mask`; `None` when
/// there are none.
fn bounds(mask: &[bool], width: usize) -> Option<[usize; 4]> {
    let mut b = [usize::MAX, usize::MAX, 0, 0];
    for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        let (x, y) = (i % width, i / width);
        b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
    }
    (b[0] != usize::MAX).then_some(b)
}

const NEIGHBOURS8: [(isize, isize); 8] = [
    (-1, -1),
    (0, -1),
    (1, -1),
    (-1, 0),
    (1, 0),
    (-1, 1),
    (0, 1),
    (1, 1),
];

/// Two-pass chamfer distance transform (weights 3 and 4, divided by 3) of `mask`; pixels
/// past the picture's border count as outside.
fn chamfer_depth(mask: &[bool], w: usize, h: usize) -> Vec<f32> {
    let far = u32::MAX / 2;
    let mut d: Vec<u32> = mask.iter().map(|&m| if m { far } else { 0 }).collect();
    let at = |d: &[u32], x: isize, y: isize| -> u32 {
        if x < 0 || y < 0 || x >= w as isize || y >= h as isize {
            0
        } else {
            d[y as usize * w + x as usize]
        }
    };
    for y in 0..h as isize {
        for x in 0..w as isize {
            let i = y as usize * w + x as usize;
            if d[i] == 0 {
                continue;
            }
            let best = (at(&d, x - 1, y) + 3)
                .min(at(&d, x, y - 1) + 3)
                .min(at(&d, x - 1, y - 1) + 4)
                .min(at(&d, x + 1, y - 1) + 4);
            d[i] = d[i].min(best);
        }
    }
    for y in (0..h as isize).rev() {
        for x in (0..w as isize).rev() {
            let i = y as usize * w + x as usize;
            if d[i] == 0 {
                continue;
            }
            let best = (at(&d, x + 1, y) + 3)
                .min(at(&d, x, y + 1) + 3)
                .min(at(&d, x + 1, y + 1) + 4)
                .min(at(&d, x - 1, y + 1) + 4);
            d[i] = d[i].min(best);
        }
    }
    d.into_iter().map(|v| v as f32 / 3.0).collect()
}

/// Arc length along a pixel path.
pub fn arc_length(points: &[Vec2]) -> f32 {
    points.windows(2).map(|w| w[0].distance(w[1])).sum()
}

/// Distance from `p` to the segment `a`-`b`.
pub fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}
