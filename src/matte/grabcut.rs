//! GrabCut (Rother, Kolmogorov and Blake 2004): iterated graph cuts with colour mixture
//! models.
//!
//! In: a picture, the user's rectangle (everything outside is background for sure) and an
//! initial foreground guess inside it (the whole rectangle, or the level set's interior
//! regions). Out: a hard foreground mask of the rectangle.
//!
//! Each iteration assigns every pixel to the likeliest Gaussian of its current label's
//! mixture, re-learns both mixtures from those assignments, and labels the rectangle by one
//! minimum cut of the energy
//! `sum_p -ln p(z_p | label_p) + gamma * sum_{p~q, label_p != label_q} exp(-beta |z_p - z_q|^2) / dist(p, q)`
//! over the 8-connected pixel grid, `beta = 1 / (2 <|z_p - z_q|^2>)`. It stops when fewer
//! than `tolerance` of the rectangle's pixels change label, or after `max_iterations`.

use super::gmm::Gmm;
use super::image::{ColorImage, Rect};
use super::maxflow::Graph;

/// Settings of GrabCut.
#[derive(Clone, Debug)]
pub struct GrabCutParams {
    /// Gaussians per colour model.
    pub components: usize,
    /// Weight `gamma` of the contrast-sensitive smoothness term.
    pub smoothness: f32,
    /// Largest number of iterations.
    pub max_iterations: usize,
    /// Converged when at most this fraction of the rectangle's pixels changed label.
    pub tolerance: f32,
    /// At most this many pixels outside the rectangle train the background model (an even
    /// stride over them), so a small subject in a large picture stays fast.
    pub max_outside_samples: usize,
}

impl Default for GrabCutParams {
    fn default() -> Self {
        GrabCutParams {
            components: 5,
            smoothness: 50.0,
            max_iterations: 12,
            tolerance: 0.0005,
            max_outside_samples: 150_000,
        }
    }
}

/// What GrabCut found.
#[derive(Clone, Debug)]
pub struct GrabCutResult {
    /// Foreground flag per pixel of the rectangle, row-major.
    pub foreground: Vec<bool>,
    /// Iterations run.
    pub iterations: usize,
    /// Pixels that changed label in each iteration (the convergence record).
    pub changes: Vec<usize>,
}

/// The 8-neighbourhood as four forward offsets (right, down, down-right, down-left) with
/// their length.
const FORWARD: [(isize, isize, f32); 4] = [
    (1, 0, 1.0),
    (0, 1, 1.0),
    (1, 1, std::f32::consts::SQRT_2),
    (-1, 1, std::f32::consts::SQRT_2),
];

/// Contrast-sensitive pairwise weights of the rectangle's pixels, fixed across iterations.
struct Pairwise {
    /// Weight to the forward neighbour `k` of each pixel (0 when it leaves the rectangle).
    forward: [Vec<f32>; 4],
    /// Sum of weights to neighbours outside the rectangle (which are background for sure).
    to_outside: Vec<f32>,
}

fn pairwise(img: &ColorImage, rect: Rect, gamma: f32) -> Pairwise {
    let (rx, ry, rw, rh) = rect.as_usize();
    let (w, h) = (img.width() as isize, img.height() as isize);
    let px = img.pixels();
    let diff2 = |a: [f32; 3], b: [f32; 3]| {
        (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
    };
    // beta from every pair touching the rectangle.
    let (mut sum, mut count) = (0.0f64, 0usize);
    for y in ry..ry + rh {
        for x in rx..rx + rw {
            let z = px[y * w as usize + x];
            for &(dx, dy, _) in &FORWARD {
                let (nx, ny) = (x as isize + dx, y as isize + dy);
                if nx >= 0 && ny >= 0 && nx < w && ny < h {
                    sum += diff2(z, px[ny as usize * w as usize + nx as usize]) as f64;
                    count += 1;
                }
            }
        }
    }
    let mean = if count > 0 { sum / count as f64 } else { 0.0 };
    let beta = if mean > 0.0 { (0.5 / mean) as f32 } else { 0.0 };

    let n = rw * rh;
    let mut forward = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut to_outside = vec![0.0f32; n];
    for y in 0..rh {
        for x in 0..rw {
            let i = y * rw + x;
            let (gx, gy) = ((rx + x) as isize, (ry + y) as isize);
            let z = px[gy as usize * w as usize + gx as usize];
            // All eight neighbours, to find those outside the rectangle; forward ones inside
            // the rectangle become arcs.
            for &(dx, dy, len) in &FORWARD {
                for sign in [1isize, -1] {
                    let (nx, ny) = (gx + sign * dx, gy + sign * dy);
                    if nx < 0 || ny < 0 || nx >= w || ny >= h {
                        continue;
                    }
                    let zq = px[ny as usize * w as usize + nx as usize];
                    let weight = gamma * (-beta * diff2(z, zq)).exp() / len;
                    if rect.contains(nx as usize, ny as usize) {
                        if sign == 1 {
                            let k = FORWARD.iter().position(|f| f.0 == dx && f.1 == dy);
                            forward[k.expect("offset is in FORWARD")][i] = weight;
                        }
                    } else {
                        to_outside[i] += weight;
                    }
                }
            }
        }
    }
    Pairwise {
        forward,
        to_outside,
    }
}

/// Runs GrabCut on `rect` of `img` from `initial` (rectangle-local foreground guess).
/// Returns `None` if either initial set is empty (no foreground guess, or a rectangle that
/// covers the whole picture with nothing marked background).
pub fn grabcut(
    img: &ColorImage,
    rect: Rect,
    initial: &[bool],
    params: &GrabCutParams,
) -> Option<GrabCutResult> {
    let (rx, ry, rw, rh) = rect.as_usize();
    let n = rw * rh;
    let inside: Vec<[f32; 3]> = (0..n).map(|i| img.at(rx + i % rw, ry + i / rw)).collect();
    let outside = outside_samples(img, rect, params.max_outside_samples);
    let pair = pairwise(img, rect, params.smoothness);
    let k = params.components;

    let mut fg_label = initial.to_vec();
    let split = |labels: &[bool], want: bool| -> Vec<[f32; 3]> {
        inside
            .iter()
            .zip(labels)
            .filter(|(_, l)| **l == want)
            .map(|(z, _)| *z)
            .collect()
    };
    let mut fg_gmm = Gmm::fit(&split(&fg_label, true), k)?;
    let mut bg_samples = split(&fg_label, false);
    bg_samples.extend_from_slice(&outside);
    let mut bg_gmm = Gmm::fit(&bg_samples, k)?;

    let mut changes = Vec::new();
    let mut comp_inside = vec![0u8; n];
    let mut comp_outside = vec![0u8; outside.len()];
    let mut d_fg = vec![0.0f32; n];
    let mut d_bg = vec![0.0f32; n];
    for _ in 0..params.max_iterations {
        // Assign components, then re-learn both models.
        for ((c, z), &l) in comp_inside.iter_mut().zip(&inside).zip(&fg_label) {
            *c = if l { &fg_gmm } else { &bg_gmm }.best_component(*z);
        }
        for (c, z) in comp_outside.iter_mut().zip(&outside) {
            *c = bg_gmm.best_component(*z);
        }
        let (mut fz, mut fc, mut bz, mut bc) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for ((z, &c), &l) in inside.iter().zip(&comp_inside).zip(&fg_label) {
            if l {
                fz.push(*z);
                fc.push(c);
            } else {
                bz.push(*z);
                bc.push(c);
            }
        }
        bz.extend_from_slice(&outside);
        bc.extend_from_slice(&comp_outside);
        if let Some(g) = Gmm::learn(&fz, &fc, fg_gmm.len()) {
            fg_gmm = g;
        }
        if let Some(g) = Gmm::learn(&bz, &bc, bg_gmm.len()) {
            bg_gmm = g;
        }

        for (i, z) in inside.iter().enumerate() {
            d_fg[i] = fg_gmm.neg_log_likelihood(*z);
            d_bg[i] = bg_gmm.neg_log_likelihood(*z);
        }
        let labels = min_cut(rw, rh, &d_fg, &d_bg, &pair);
        let changed = labels.iter().zip(&fg_label).filter(|(a, b)| a != b).count();
        fg_label = labels;
        changes.push(changed);
        if changed as f32 <= params.tolerance * n as f32 {
            break;
        }
    }
    Some(GrabCutResult {
        foreground: fg_label,
        iterations: changes.len(),
        changes,
    })
}

/// Every pixel outside `rect` at a stride that keeps at most `max` of them.
fn outside_samples(img: &ColorImage, rect: Rect, max: usize) -> Vec<[f32; 3]> {
    let total = img.width() * img.height() - rect.area();
    let stride = total.div_ceil(max.max(1)).max(1);
    let w = img.width();
    img.pixels()
        .iter()
        .enumerate()
        .filter(|(i, _)| !rect.contains(i % w, i / w))
        .step_by(stride)
        .map(|(_, z)| *z)
        .collect()
}

/// One minimum cut: source = foreground. Unaries are `-ln p`; a pixel's arcs to background
/// pixels outside the rectangle add to its cost of being foreground.
fn min_cut(rw: usize, rh: usize, d_fg: &[f32], d_bg: &[f32], pair: &Pairwise) -> Vec<bool> {
    let n = rw * rh;
    let mut g = Graph::with_capacity(n, 4 * n);
    g.add_nodes(n);
    for i in 0..n {
        g.add_terminal(i, d_bg[i], d_fg[i] + pair.to_outside[i]);
    }
    for y in 0..rh {
        for x in 0..rw {
            let i = y * rw + x;
            for (k, &(dx, dy, _)) in FORWARD.iter().enumerate() {
                let wgt = pair.forward[k][i];
                if wgt > 0.0 {
                    let j = (y as isize + dy) as usize * rw + (x as isize + dx) as usize;
                    g.add_edge(i, j, wgt, wgt);
                }
            }
        }
    }
    g.maxflow();
    (0..n).map(|i| g.is_source_side(i)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuts_a_disc_from_a_noisy_ground() {
        // A known answer: an orange disc on a textured blue-grey ground.
        let (w, h) = (90, 70);
        let mut truth = vec![false; w * h];
        let rgb = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                let noise = ((i * 7919) % 23) as f32 - 11.0;
                if (x - 45.0).powi(2) + (y - 35.0).powi(2) < 400.0 {
                    truth[i] = true;
                    [230.0 + noise * 0.5, 140.0 + noise, 40.0]
                } else {
                    [70.0 + noise, 90.0 + noise, 120.0 + noise]
                }
            })
            .collect();
        let img = ColorImage::new(w, h, rgb).unwrap();
        let rect = Rect {
            x: 15,
            y: 5,
            w: 60,
            h: 60,
        };
        let res = grabcut(
            &img,
            rect,
            &vec![true; rect.area()],
            &GrabCutParams::default(),
        )
        .expect("both models have samples");
        let mut wrong = 0;
        for y in 0..60 {
            for x in 0..60 {
                let t = truth[(y + 5) * w + x + 15];
                if res.foreground[y * 60 + x] != t {
                    wrong += 1;
                }
            }
        }
        assert!(wrong <= 10, "{wrong} pixels wrong");
        assert!(res.iterations >= 2, "converged after {:?}", res.changes);
    }
}
