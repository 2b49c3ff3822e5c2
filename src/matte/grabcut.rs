//! GrabCut (Rother, Kolmogorov and Blake 2004): iterated graph cuts with colour mixture
//! models.
//!
//! In: a picture, the user's rectangle (everything outside is background for sure) and an
//! initial foreground guess inside it (the whole rectangle, or the level set's interior
//! regions). Out: a hard foreground mask of the rectangle.
//!
//! Pixels are described by their colour and their local texture ([`super::texture`]), so a
//! flat cartoon shoe differs from fur of the same brown. Each iteration assigns every pixel
//! to the likeliest Gaussian of its current label's mixture, re-learns both mixtures from those assignments, and labels the rectangle by one
//! minimum cut of the energy
//! `sum_p -ln p(z_p | label_p) + gamma * sum_{p~q, label_p != label_q} exp(-beta |z_p - z_q|^2) / dist(p, q)`
//! over the 8-connected pixel grid, `beta = 1 / (2 <|z_p - z_q|^2>)`. It stops when fewer
//! than `tolerance` of the rectangle's pixels change label, or after `max_iterations`.

use super::gmm::Gmm;
use super::image::{ColorImage, Rect};
use super::inpaint::dilate;
use super::maxflow::Graph;
use super::texture::local_texture;

/// Settings of GrabCut.
#[derive(Clone, Debug)]
pub struct GrabCutParams {
    /// Gaussians in the foreground model. Fewer than the background's: with as many, the
    /// foreground model spends a Gaussian on whatever background colour the rectangle holds
    /// (a cat's pupil next to a sprite's hair) and keeps it; 3 against 5 scored best on the
    /// composited walk frames (tests/matte_accuracy.rs).
    pub fg_components: usize,
    /// Gaussians in the background model (textured backgrounds need several; 6 against 5 or
    /// 8 scored best over the shared photos, tests/matte_accuracy.rs).
    pub bg_components: usize,
    /// Scale of the local texture feature (colour standard deviation, see [`super::texture`])
    /// against the RGB levels in the models; 0 leaves colour alone.
    pub texture_weight: f32,
    /// Exponent that compresses the texture feature before it is weighted:
    /// `TEXTURE_REFERENCE * (t / TEXTURE_REFERENCE)^exponent` (1 keeps the standard deviation
    /// as it is). A flat cartoon part has texture 0 and cat fur or grass has about 4 to 16
    /// levels; on the raw scale that gap is within two standard deviations of the fur's own
    /// spread, so a brown trunk or a dark shoe on fur or grass of its colour went to the
    /// background. Compressed (0.35: 1 level becomes 6, 8 become 12.6, 64 become 26), flat
    /// and lightly textured pixels sit apart while strong textures (gravel, grass) draw
    /// closer together and a Gaussian or two covers them. Chosen by leave-one-photo-out
    /// among 1, 0.5, 0.35 and 0.25 (tests/matte_accuracy.rs: held-out mean IoU 0.9720
    /// against 0.9696 with the raw feature).
    pub texture_exponent: f32,
    /// Weight `gamma` of the contrast-sensitive smoothness term. Rother et al. use 50; small
    /// cartoon sprites lose their feet and hands to it (a shoe of the fur's colour is
    /// cheaper to cut off at the ankle than to outline), and over grey textures (grass,
    /// gravel) the cut follows texture edges around the subject: 4 scored best over every
    /// shared cut-out and photo (tests/matte_accuracy.rs; 10 lost 0.004 mean IoU, 15 0.007).
    pub smoothness: f32,
    /// Largest number of iterations.
    pub max_iterations: usize,
    /// Converged when at most this fraction of the rectangle's pixels changed label.
    pub tolerance: f32,
    /// Rectangles above twice this many pixels run coarse to fine, the coarse level at
    /// about this many pixels (0: always full resolution).
    pub coarse_pixels: usize,
    /// Full-resolution iterations on the boundary band after the coarse level converged.
    pub refine_iterations: usize,
    /// At most this many pixels outside the rectangle train the background model (an even
    /// stride over them), so a small subject in a large picture stays fast.
    pub max_outside_samples: usize,
}

impl Default for GrabCutParams {
    fn default() -> Self {
        GrabCutParams {
            fg_components: 3,
            bg_components: 6,
            texture_weight: 1.0,
            texture_exponent: 0.35,
            smoothness: 4.0,
            max_iterations: 12,
            tolerance: 0.0005,
            max_outside_samples: 60_000,
            coarse_pixels: 40_000,
            refine_iterations: 4,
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
    /// Pixels that changed label in each iteration (the convergence record; coarse
    /// iterations first when it ran coarse to fine).
    pub changes: Vec<usize>,
    /// The coarse level's reduction factor (1 when it ran at full resolution only).
    pub coarse_factor: usize,
}

/// The 8-neighbourhood as four forward offsets (right, down, down-right, down-left) with
/// their length.
const FORWARD: [(isize, isize, f32); 4] = [
    (1, 0, 1.0),
    (0, 1, 1.0),
    (1, 1, std::f32::consts::SQRT_2),
    (-1, 1, std::f32::consts::SQRT_2),
];

/// Texture (in 0..=255 levels) that [`GrabCutParams::texture_exponent`] leaves unchanged.
const TEXTURE_REFERENCE: f32 = 16.0;

/// The texture feature of a pixel before weighting: its local colour standard deviation,
/// compressed by `exponent` (see [`GrabCutParams::texture_exponent`]).
fn compressed_texture(t: f32, exponent: f32) -> f32 {
    if exponent == 1.0 {
        t
    } else {
        TEXTURE_REFERENCE * (t / TEXTURE_REFERENCE).powf(exponent)
    }
}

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
/// `fg_bias` (rectangle-local, in nats; optional) is prior evidence added to the colour
/// models' on every iteration: positive favours foreground, negative background.
/// Returns `None` if either initial set is empty (no foreground guess, or a rectangle that
/// covers the whole picture with nothing marked background).
///
/// A rectangle larger than `2 * coarse_pixels` runs coarse to fine: GrabCut converges on a
/// box-filtered copy of about `coarse_pixels` pixels, then `refine_iterations` full-resolution
/// iterations re-cut only a band around the upsampled boundary (Lombaert et al.'s banded
/// graph cut), the rest keeping its coarse label.
pub fn grabcut(
    img: &ColorImage,
    rect: Rect,
    initial: &[bool],
    fg_bias: Option<&[f32]>,
    params: &GrabCutParams,
) -> Option<GrabCutResult> {
    let area = rect.area();
    if params.coarse_pixels == 0 || area <= 2 * params.coarse_pixels {
        return grabcut_level(
            img,
            rect,
            initial,
            fg_bias,
            None,
            params.max_iterations,
            params,
        );
    }
    let f = ((area as f64 / params.coarse_pixels as f64).sqrt().ceil() as usize).max(2);
    let (rx, ry, rw, rh) = rect.as_usize();
    let small = img.downsample(Rect::whole(img.width(), img.height()), f);
    let (sx0, sy0) = (rx / f, ry / f);
    let (sx1, sy1) = ((rx + rw).div_ceil(f), (ry + rh).div_ceil(f));
    let small_rect = Rect {
        x: sx0 as u32,
        y: sy0 as u32,
        w: (sx1 - sx0) as u32,
        h: (sy1 - sy0) as u32,
    };
    let (sw, sh) = (sx1 - sx0, sy1 - sy0);
    // Each coarse pixel takes the guess of the full-resolution pixel at its block's centre.
    let centre = |sx: usize, sy: usize| -> usize {
        let x = ((sx0 + sx) * f + f / 2).clamp(rx, rx + rw - 1) - rx;
        let y = ((sy0 + sy) * f + f / 2).clamp(ry, ry + rh - 1) - ry;
        y * rw + x
    };
    let s_initial: Vec<bool> = (0..sw * sh)
        .map(|i| initial[centre(i % sw, i / sw)])
        .collect();
    let s_bias: Option<Vec<f32>> =
        fg_bias.map(|b| (0..sw * sh).map(|i| b[centre(i % sw, i / sw)]).collect());
    let coarse = grabcut_level(
        &small,
        small_rect,
        &s_initial,
        s_bias.as_deref(),
        None,
        params.max_iterations,
        params,
    )?;
    let up: Vec<bool> = (0..rw * rh)
        .map(|i| {
            let (sx, sy) = ((rx + i % rw) / f - sx0, (ry + i / rw) / f - sy0);
            coarse.foreground[sy * sw + sx]
        })
        .collect();
    // Free only a band around the upsampled boundary.
    let edge: Vec<bool> = (0..rw * rh)
        .map(|i| {
            let (x, y) = (i % rw, i / rw);
            (x + 1 < rw && up[i + 1] != up[i]) || (y + 1 < rh && up[i + rw] != up[i])
        })
        .collect();
    let band = dilate(&edge, rw, rh, f + 2);
    let fixed: Vec<Fixed> = up
        .iter()
        .zip(&band)
        .map(|(&fg, &free)| match (free, fg) {
            (true, _) => Fixed::Free,
            (false, true) => Fixed::Foreground,
            (false, false) => Fixed::Background,
        })
        .collect();
    let mut fine = grabcut_level(
        img,
        rect,
        &up,
        fg_bias,
        Some(&fixed),
        params.refine_iterations,
        params,
    )?;
    let mut changes = coarse.changes;
    changes.append(&mut fine.changes);
    fine.iterations = changes.len();
    fine.changes = changes;
    fine.coarse_factor = f;
    Some(fine)
}

/// Whether a pixel takes part in a cut or keeps a label decided earlier.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Fixed {
    Free,
    Foreground,
    Background,
}

/// GrabCut at one resolution; `fixed` pixels keep their label (and only the free ones are
/// graph nodes).
fn grabcut_level(
    img: &ColorImage,
    rect: Rect,
    initial: &[bool],
    fg_bias: Option<&[f32]>,
    fixed: Option<&[Fixed]>,
    max_iterations: usize,
    params: &GrabCutParams,
) -> Option<GrabCutResult> {
    let (rx, ry, rw, rh) = rect.as_usize();
    let n = rw * rh;
    let texture: Vec<f32> = local_texture(img)
        .into_iter()
        .map(|t| params.texture_weight * compressed_texture(t, params.texture_exponent))
        .collect();
    let feature = |x: usize, y: usize| -> [f32; 4] {
        let c = img.at(x, y);
        [c[0], c[1], c[2], texture[y * img.width() + x]]
    };
    let inside: Vec<[f32; 4]> = (0..n).map(|i| feature(rx + i % rw, ry + i / rw)).collect();
    let outside = outside_samples(img, rect, params.max_outside_samples, &feature);
    let pair = pairwise(img, rect, params.smoothness);

    let mut fg_label = initial.to_vec();
    let split = |labels: &[bool], want: bool| -> Vec<[f32; 4]> {
        inside
            .iter()
            .zip(labels)
            .filter(|(_, l)| **l == want)
            .map(|(z, _)| *z)
            .collect()
    };
    let mut fg_gmm = Gmm::fit(&split(&fg_label, true), params.fg_components)?;
    let mut bg_samples = split(&fg_label, false);
    bg_samples.extend_from_slice(&outside);
    let mut bg_gmm = Gmm::fit(&bg_samples, params.bg_components)?;

    let mut changes = Vec::new();
    let mut comp_inside = vec![0u8; n];
    let mut comp_outside = vec![0u8; outside.len()];
    let mut d_fg = vec![0.0f32; n];
    let mut d_bg = vec![0.0f32; n];
    for _ in 0..max_iterations {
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
        if let Some(bias) = fg_bias {
            for ((f, b), &v) in d_fg.iter_mut().zip(d_bg.iter_mut()).zip(bias) {
                if v > 0.0 {
                    *b += v;
                } else {
                    *f -= v;
                }
            }
        }
        let labels = min_cut(rw, rh, &d_fg, &d_bg, &pair, fixed, &fg_label);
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
        coarse_factor: 1,
    })
}

/// The features of every pixel outside `rect` at a stride that keeps at most `max` of them.
fn outside_samples(
    img: &ColorImage,
    rect: Rect,
    max: usize,
    feature: &dyn Fn(usize, usize) -> [f32; 4],
) -> Vec<[f32; 4]> {
    let total = img.width() * img.height() - rect.area();
    let stride = total.div_ceil(max.max(1)).max(1);
    let w = img.width();
    (0..img.width() * img.height())
        .filter(|&i| !rect.contains(i % w, i / w))
        .step_by(stride)
        .map(|i| feature(i % w, i / w))
        .collect()
}

/// One minimum cut: source = foreground. Unaries are `-ln p`; a pixel's arcs to background
/// pixels outside the rectangle add to its cost of being foreground, and arcs to `fixed`
/// pixels to the cost of differing from their label. Fixed pixels keep `current`'s label.
fn min_cut(
    rw: usize,
    rh: usize,
    d_fg: &[f32],
    d_bg: &[f32],
    pair: &Pairwise,
    fixed: Option<&[Fixed]>,
    current: &[bool],
) -> Vec<bool> {
    let n = rw * rh;
    let is_free = |i: usize| fixed.is_none_or(|f| f[i] == Fixed::Free);
    let mut node = vec![u32::MAX; n];
    let mut count = 0usize;
    for (i, slot) in node.iter_mut().enumerate() {
        if is_free(i) {
            *slot = count as u32;
            count += 1;
        }
    }
    let mut source = vec![0.0f32; count];
    let mut sink = vec![0.0f32; count];
    for i in 0..n {
        if node[i] != u32::MAX {
            let u = node[i] as usize;
            source[u] += d_bg[i];
            sink[u] += d_fg[i] + pair.to_outside[i];
        }
    }
    let mut g = Graph::with_capacity(count, 4 * count);
    g.add_nodes(count);
    for y in 0..rh {
        for x in 0..rw {
            let i = y * rw + x;
            for (k, &(dx, dy, _)) in FORWARD.iter().enumerate() {
                let wgt = pair.forward[k][i];
                if wgt <= 0.0 {
                    continue;
                }
                let j = (y as isize + dy) as usize * rw + (x as isize + dx) as usize;
                match (node[i], node[j]) {
                    (u32::MAX, u32::MAX) => {}
                    (u32::MAX, v) => {
                        // i is fixed: j pays for differing from it.
                        if current[i] {
                            source[v as usize] += wgt;
                        } else {
                            sink[v as usize] += wgt;
                        }
                    }
                    (u, u32::MAX) => {
                        if current[j] {
                            source[u as usize] += wgt;
                        } else {
                            sink[u as usize] += wgt;
                        }
                    }
                    (u, v) => g.add_edge(u as usize, v as usize, wgt, wgt),
                }
            }
        }
    }
    for u in 0..count {
        g.add_terminal(u, source[u], sink[u]);
    }
    g.maxflow();
    (0..n)
        .map(|i| match node[i] {
            u32::MAX => current[i],
            u => g.is_source_side(u as usize),
        })
        .collect()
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
            None,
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
