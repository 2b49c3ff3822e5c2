//! The parts an outline cuts a drawing into, and their skeletons joined into one tree.
//!
//! A small figure's limbs overlap into one opaque blob (two legs side by side, an arm
//! along the trunk, the head on the shoulders), so the skeleton of its opaque mask is one
//! line with no feet or head to read. The ink between the parts still tells them apart:
//! cut along it, each part thins to its own bone, and the bones are pinned end to end,
//! nearest ends first (Kruskal's minimum spanning tree over straight runs between ends),
//! which is how the parts of a puppet are pinned at their joints.

use crate::raster::Pixmap;

use super::ink::is_ink;

/// Parts smaller than this fraction of the figure's height squared (an eye, a speck of
/// fill between two outlines) are not bones.
const MIN_PART: f32 = 0.04;

/// The opaque pixels of `picture` (alpha >= 128), row-major.
pub fn opaque(picture: &Pixmap) -> Vec<bool> {
    picture
        .data()
        .chunks_exact(4)
        .map(|px| px[3] >= 128)
        .collect()
}

/// The opaque pixels of `picture` that are neither ink nor next to ink (a 4-neighbour
/// away, so that no part touches another across a one-pixel diagonal line), without parts
/// smaller than [`MIN_PART`] of `height` squared.
pub fn parts_mask(picture: &Pixmap, height: f32) -> Vec<bool> {
    let (w, h) = (picture.width() as usize, picture.height() as usize);
    let ink: Vec<bool> = picture.data().chunks_exact(4).map(is_ink).collect();
    let opaque = opaque(picture);
    let mut fill: Vec<bool> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let near_ink = ink[i]
                || (x > 0 && ink[i - 1])
                || (x + 1 < w && ink[i + 1])
                || (y > 0 && ink[i - w])
                || (y + 1 < h && ink[i + w]);
            opaque[i] && !near_ink
        })
        .collect();
    let min_area = (MIN_PART * height).powi(2) as usize;
    for part in components(&fill, w, h) {
        if part.len() < min_area {
            for i in part {
                fill[i] = false;
            }
        }
    }
    fill
}

/// The 8-connected components of `set`, each as its pixel indices.
fn components(set: &[bool], w: usize, h: usize) -> Vec<Vec<usize>> {
    let mut seen = vec![false; set.len()];
    let mut out = Vec::new();
    for start in 0..set.len() {
        if !set[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        let mut part = vec![start];
        let mut k = 0;
        while k < part.len() {
            let i = part[k];
            k += 1;
            for j in neighbours(i, w, h) {
                if set[j] && !seen[j] {
                    seen[j] = true;
                    part.push(j);
                }
            }
        }
        out.push(part);
    }
    out
}

/// The in-picture 8-neighbours of pixel `i`.
fn neighbours(i: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (x, y) = ((i % w) as isize, (i / w) as isize);
    (-1..=1)
        .flat_map(move |dy| (-1..=1).map(move |dx| (x + dx, y + dy)))
        .filter(move |&(nx, ny)| {
            (nx, ny) != (x, y) && nx >= 0 && ny >= 0 && nx < w as isize && ny < h as isize
        })
        .map(move |(nx, ny)| ny as usize * w + nx as usize)
}

/// Joins the pieces of `skeleton` into one tree: each candidate join runs straight from
/// an end of one piece (a pixel with at most one neighbour) to the nearest end of
/// another, inside `opaque`; the shortest joins that link two unlinked pieces are drawn.
pub fn join(skeleton: &mut [bool], opaque: &[bool], w: usize, h: usize) {
    let pieces = components(skeleton, w, h);
    if pieces.len() < 2 {
        return;
    }
    let mut piece_of = vec![usize::MAX; skeleton.len()];
    for (k, p) in pieces.iter().enumerate() {
        for &i in p {
            piece_of[i] = k;
        }
    }
    let ends = |p: &[usize]| -> Vec<usize> {
        p.iter()
            .copied()
            .filter(|&i| neighbours(i, w, h).filter(|&j| skeleton[j]).count() <= 1)
            .collect()
    };
    let all_ends: Vec<usize> = pieces.iter().flat_map(|p| ends(p)).collect();
    // The shortest join between each two pieces' ends: (length², from, to).
    let mut joins: Vec<(usize, usize, usize)> = Vec::new();
    for (k, p) in pieces.iter().enumerate() {
        let mut best = vec![(usize::MAX, 0, 0); pieces.len()];
        for e in ends(p) {
            for &q in &all_ends {
                let other = piece_of[q];
                if other == k {
                    continue;
                }
                let d2 = distance2(e, q, w);
                if d2 < best[other].0 && line(e, q, w).all(|i| opaque[i]) {
                    best[other] = (d2, e, q);
                }
            }
        }
        joins.extend(best.into_iter().filter(|b| b.0 != usize::MAX));
    }
    joins.sort_unstable();
    let mut root: Vec<usize> = (0..pieces.len()).collect();
    let find = |root: &mut Vec<usize>, mut k: usize| {
        while root[k] != k {
            root[k] = root[root[k]];
            k = root[k];
        }
        k
    };
    for (_, from, to) in joins {
        let (a, b) = (
            find(&mut root, piece_of[from]),
            find(&mut root, piece_of[to]),
        );
        if a != b {
            root[a] = b;
            for i in line(from, to, w) {
                skeleton[i] = true;
            }
        }
    }
}

/// Squared distance between pixels `a` and `b`.
fn distance2(a: usize, b: usize, w: usize) -> usize {
    let (dx, dy) = ((a % w).abs_diff(b % w), (a / w).abs_diff(b / w));
    dx * dx + dy * dy
}

/// The 8-connected straight run of pixels from `a` to `b`, both included.
fn line(a: usize, b: usize, w: usize) -> impl Iterator<Item = usize> {
    let (ax, ay) = ((a % w) as f32, (a / w) as f32);
    let (bx, by) = ((b % w) as f32, (b / w) as f32);
    let steps = (bx - ax).abs().max((by - ay).abs()) as usize;
    (0..=steps).map(move |s| {
        let t = if steps == 0 {
            0.0
        } else {
            s as f32 / steps as f32
        };
        let (x, y) = (ax + (bx - ax) * t, ay + (by - ay) * t);
        y.round() as usize * w + x.round() as usize
    })
}
