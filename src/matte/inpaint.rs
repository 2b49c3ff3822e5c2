//! Clean background plates by fast-marching inpainting (Telea 2004).
//!
//! In: a picture and a hole mask (everything a moving layer covers, grown by a margin).
//! Out: the picture with the hole filled from its surroundings, so a layer that moves
//! never reveals a hole or its own ghost.
//!
//! The fast-marching method visits hole pixels in order of their distance `T` from the
//! hole's edge (solving `|grad T| = 1`), so each pixel is filled from already known pixels
//! around it: a weighted mean over known pixels within `radius`, with Telea's weights for
//! direction (along the normal of the advancing front), distance and level-set closeness.
//! The first-order gradient extrapolation of Telea's paper is left out: it can overshoot on
//! painted texture, while the mean stays within the colours around the hole.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::image::ColorImage;
use crate::raster::neighbours4;

#[derive(Clone, Copy, PartialEq, Eq)]
enum State {
    Known,
    Band,
    Inside,
}

#[derive(PartialEq)]
struct Front(f32, usize);

impl Eq for Front {}

impl PartialOrd for Front {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Front {
    // Smallest distance first out of the max-heap; ties by index for determinism.
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

/// Fills the pixels of `img` where `hole` is true; `radius` is the neighbourhood (pixels)
/// each filled pixel averages over. A hole covering the whole picture is left as it is.
pub fn inpaint(img: &mut ColorImage, hole: &[bool], radius: usize) {
    let (w, h) = (img.width(), img.height());
    let mut state: Vec<State> = hole
        .iter()
        .map(|&x| if x { State::Inside } else { State::Known })
        .collect();
    let mut t = vec![0.0f32; w * h];
    let mut heap = BinaryHeap::new();
    for i in 0..w * h {
        if state[i] == State::Known && neighbours4(i, w, h).any(|j| state[j] == State::Inside) {
            state[i] = State::Band;
            heap.push(Front(0.0, i));
        } else if state[i] == State::Inside {
            t[i] = f32::INFINITY;
        }
    }
    let r = radius.max(1) as isize;
    while let Some(Front(_, i)) = heap.pop() {
        if state[i] == State::Known {
            continue;
        }
        state[i] = State::Known;
        for j in neighbours4(i, w, h).collect::<Vec<_>>() {
            if state[j] != State::Inside {
                continue;
            }
            t[j] = solve_eikonal(j, w, h, &t, &state);
            fill(img, j, r, &t, &state);
            state[j] = State::Band;
            heap.push(Front(t[j], j));
        }
    }
}

/// Distance of pixel `i` from the front given its settled neighbours.
fn solve_eikonal(i: usize, w: usize, h: usize, t: &[f32], state: &[State]) -> f32 {
    let (x, y) = (i % w, i / w);
    let settled = |j: usize| (state[j] != State::Inside).then_some(t[j]);
    let tx = [
        (x > 0).then(|| i - 1).and_then(settled),
        (x + 1 < w).then(|| i + 1).and_then(settled),
    ]
    .into_iter()
    .flatten()
    .fold(f32::INFINITY, f32::min);
    let ty = [
        (y > 0).then(|| i - w).and_then(settled),
        (y + 1 < h).then(|| i + w).and_then(settled),
    ]
    .into_iter()
    .flatten()
    .fold(f32::INFINITY, f32::min);
    let (a, b) = (tx.min(ty), tx.max(ty));
    if b.is_finite() && b - a < 1.0 {
        0.5 * (a + b + (2.0 - (a - b) * (a - b)).sqrt())
    } else {
        a + 1.0
    }
}

/// Telea's weighted mean of the settled pixels within `r` of pixel `i`.
fn fill(img: &mut ColorImage, i: usize, r: isize, t: &[f32], state: &[State]) {
    let (w, h) = (img.width() as isize, img.height() as isize);
    let (x, y) = ((i as isize) % w, (i as isize) / w);
    // Normal of the front: the gradient of T from settled neighbours.
    let tv = |xx: isize, yy: isize| -> Option<f32> {
        (xx >= 0 && yy >= 0 && xx < w && yy < h)
            .then(|| (yy * w + xx) as usize)
            .filter(|&j| state[j] != State::Inside)
            .map(|j| t[j])
    };
    let ti = t[i];
    let gx = match (tv(x + 1, y), tv(x - 1, y)) {
        (Some(a), Some(b)) => 0.5 * (a - b),
        (Some(a), None) => a - ti,
        (None, Some(b)) => ti - b,
        _ => 0.0,
    };
    let gy = match (tv(x, y + 1), tv(x, y - 1)) {
        (Some(a), Some(b)) => 0.5 * (a - b),
        (Some(a), None) => a - ti,
        (None, Some(b)) => ti - b,
        _ => 0.0,
    };
    let px = img.pixels();
    let (mut sum, mut wsum) = ([0.0f32; 3], 0.0f32);
    for dy in -r..=r {
        for dx in -r..=r {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= w || ny >= h || dx * dx + dy * dy > r * r {
                continue;
            }
            let j = (ny * w + nx) as usize;
            if state[j] == State::Inside || j == i {
                continue;
            }
            let (vx, vy) = (-dx as f32, -dy as f32);
            let len2 = vx * vx + vy * vy;
            let dir = ((vx * gx + vy * gy).abs() / len2.sqrt()).max(1e-3);
            let dst = 1.0 / len2;
            let lev = 1.0 / (1.0 + (t[j] - ti).abs());
            let wgt = dir * dst * lev;
            for c in 0..3 {
                sum[c] += wgt * px[j][c];
            }
            wsum += wgt;
        }
    }
    if wsum > 0.0 {
        img.pixels_mut()[i] = sum.map(|s| s / wsum);
    }
}

/// The clean plate: `img` with every pixel where `covered` is true, grown by `margin`
/// pixels (so a soft edge's halo goes too), filled by [`inpaint`].
pub fn clean_plate(img: &ColorImage, covered: &[bool], margin: usize, radius: usize) -> ColorImage {
    let (w, h) = (img.width(), img.height());
    let hole = dilate(covered, w, h, margin);
    let mut plate = img.clone();
    inpaint(&mut plate, &hole, radius);
    plate
}

/// Square dilation by `r` pixels (separable: rows, then columns).
pub(crate) fn dilate(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    if r == 0 {
        return mask.to_vec();
    }
    let mut rows = vec![false; w * h];
    for y in 0..h {
        let mut last: Option<usize> = None;
        let row = &mask[y * w..][..w];
        // Distance to the nearest set pixel to the left and to the right.
        let mut left = vec![usize::MAX; w];
        for x in 0..w {
            if row[x] {
                last = Some(x);
            }
            if let Some(l) = last {
                left[x] = x - l;
            }
        }
        last = None;
        for x in (0..w).rev() {
            if row[x] {
                last = Some(x);
            }
            let right = last.map_or(usize::MAX, |l| l - x);
            rows[y * w + x] = left[x].min(right) <= r;
        }
    }
    let mut out = vec![false; w * h];
    for x in 0..w {
        let mut last: Option<usize> = None;
        let mut up = vec![usize::MAX; h];
        for y in 0..h {
            if rows[y * w + x] {
                last = Some(y);
            }
            if let Some(l) = last {
                up[y] = y - l;
            }
        }
        last = None;
        for y in (0..h).rev() {
            if rows[y * w + x] {
                last = Some(y);
            }
            let down = last.map_or(usize::MAX, |l| l - y);
            out[y * w + x] = up[y].min(down) <= r;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_a_hole_in_a_gradient_with_nearby_colours() {
        // A horizontal ramp with a square hole painted black: the fill must follow the ramp.
        let (w, h) = (60, 40);
        let rgb: Vec<[f32; 3]> = (0..w * h)
            .map(|i| [(i % w) as f32 * 4.0, 100.0, 50.0])
            .collect();
        let mut img = ColorImage::new(w, h, rgb.clone()).unwrap();
        let hole: Vec<bool> = (0..w * h)
            .map(|i| (20..32).contains(&(i % w)) && (12..26).contains(&(i / w)))
            .collect();
        for (p, &m) in img.pixels_mut().iter_mut().zip(&hole) {
            if m {
                *p = [0.0; 3];
            }
        }
        inpaint(&mut img, &hole, 5);
        let mut worst = 0.0f32;
        for i in (0..w * h).filter(|&i| hole[i]) {
            let want = rgb[i];
            let got = img.pixels()[i];
            for c in 0..3 {
                worst = worst.max((want[c] - got[c]).abs());
            }
        }
        // The ramp rises 4 levels a pixel; the fill stays within a few pixels' worth.
        assert!(worst < 20.0, "worst error {worst}");
        // Known pixels are untouched.
        assert_eq!(img.pixels()[0], rgb[0]);
    }

    #[test]
    fn dilation_grows_by_the_radius() {
        let (w, h) = (9, 9);
        let mut m = vec![false; w * h];
        m[4 * w + 4] = true;
        let d = dilate(&m, w, h, 2);
        assert_eq!(d.iter().filter(|&&b| b).count(), 25);
        assert!(d[2 * w + 2] && !d[w + 1]);
    }
}
