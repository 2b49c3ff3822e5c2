//! Level-set segmentation into regions of similar colour (paper section 4.1, after Chan and
//! Vese's "active contours without edges").
//!
//! In: a picture and a rectangle. Out: a [`Partition`] of the rectangle into connected
//! regions of similar colour, which seed GrabCut (regions off the rectangle's border are
//! probably the subject) and later become the moving components.
//!
//! Each two-phase evolution minimises the Chan-Vese energy
//! `mu * Length_g(C) + sum_inside |f - c1|^2 + sum_outside |f - c2|^2`
//! over a level-set function with Getreuer's semi-implicit Gauss-Seidel scheme. Three choices
//! follow the paper:
//! - `f` is the colour in HSV, embedded as the cone `(c cos h, c sin h, v)` with chroma
//!   `c = s v`: hue is an angle, so red at 359 degrees sits next to red at 1 degree (no
//!   wrap-around seam) and the hue of dark, grey pixels, which is noise, carries no weight.
//! - The length is measured with the edge-stopping weight `g = 1 / (1 + |grad f|^2 / k^2)`
//!   of the colour gradient (Di Zenzo's largest eigenvalue of the colour structure tensor),
//!   not a grey gradient: the curve is cheap where colours change, so it settles on colour
//!   edges even between colours of equal brightness.
//! - More than two colours: each phase is split again by a two-phase evolution inside it
//!   (a binary tree of depth `depth`), then connected pieces become regions and specks
//!   merge into their most similar neighbour.
//!
//! Large rectangles are segmented at a reduced size (box-filtered so the longest side is at
//! most `work_side`) and the labels scaled back: the regions only seed GrabCut, which works
//! at full resolution.

use super::image::{ColorImage, Rect};

/// Settings of the level-set segmentation.
#[derive(Clone, Debug)]
pub struct LevelSetParams {
    /// Longest side (pixels) of the rectangle at which the curves evolve.
    pub work_side: usize,
    /// Depth of the binary tree of two-phase splits (at most `2^depth` colour phases).
    pub depth: u32,
    /// Largest number of Gauss-Seidel sweeps per two-phase split.
    pub iterations: usize,
    /// Converged when the level-set function moves less than this per pixel in a sweep.
    pub tolerance: f32,
    /// Weight of the (edge-weighted) curve length against the colour terms.
    pub length_weight: f32,
    /// Colour-gradient magnitude (in cone units, 0..1) at which the length weight halves.
    pub edge_contrast: f32,
    /// Smallest region, as a fraction of the rectangle's area; smaller pieces are merged.
    pub min_region_fraction: f32,
    /// A phase whose colour variance (cone units squared) is below this is not split.
    pub min_split_variance: f32,
}

impl Default for LevelSetParams {
    fn default() -> Self {
        LevelSetParams {
            work_side: 192,
            depth: 3,
            iterations: 120,
            tolerance: 2e-3,
            length_weight: 0.3,
            edge_contrast: 0.1,
            min_region_fraction: 0.002,
            min_split_variance: 0.002,
        }
    }
}

/// A partition of a rectangle into connected regions of similar colour.
#[derive(Clone, Debug)]
pub struct Partition {
    rect: Rect,
    /// Region index per pixel of the rectangle, row-major (`rect.w * rect.h`).
    labels: Vec<u32>,
    regions: Vec<Region>,
}

/// What GrabCut and the component finder need to know about one region.
#[derive(Clone, Debug)]
pub struct Region {
    /// Pixel count at full resolution.
    pub area: usize,
    /// Mean colour (RGB, 0..=255).
    pub mean_rgb: [f32; 3],
    /// Whether the region reaches the rectangle's border: then it is probably background,
    /// since the user's rectangle encloses the subject with some margin.
    pub touches_border: bool,
}

impl Partition {
    /// The rectangle the partition covers.
    pub fn rect(&self) -> Rect {
        self.rect
    }

    /// Region index per pixel of the rectangle, row-major.
    pub fn labels(&self) -> &[u32] {
        &self.labels
    }

    /// The regions, indexed by label.
    pub fn regions(&self) -> &[Region] {
        &self.regions
    }

    /// Rectangle-local mask of the regions that do not touch the border: the level set's
    /// own guess at the subject, and GrabCut's initial foreground.
    pub fn interior_mask(&self) -> Vec<bool> {
        self.labels
            .iter()
            .map(|&l| !self.regions[l as usize].touches_border)
            .collect()
    }
}

/// Segments `rect` of `img` into regions of similar colour.
pub fn segment(img: &ColorImage, rect: Rect, params: &LevelSetParams) -> Partition {
    let (_, _, rw, rh) = rect.as_usize();
    let factor = rw.max(rh).div_ceil(params.work_side.max(8));
    let small = img.downsample(rect, factor);
    let (w, h) = (small.width(), small.height());
    let features: Vec<[f32; 3]> = small.pixels().iter().map(|&c| hsv_cone(c)).collect();
    let g = edge_weight(&features, w, h, params.edge_contrast);
    let phases = split_phases(&features, &g, w, h, params);
    let min_area = ((params.min_region_fraction * (w * h) as f32) as usize).max(4);
    let small_labels = connected_regions(&phases, &features, w, h, min_area);

    let mut labels = vec![0u32; rw * rh];
    for y in 0..rh {
        let src = &small_labels[(y / factor) * w..][..w];
        for (x, l) in labels[y * rw..][..rw].iter_mut().enumerate() {
            *l = src[x / factor];
        }
    }
    let regions = region_stats(img, rect, &labels);
    Partition {
        rect,
        labels,
        regions,
    }
}

/// HSV as a cone: `(c cos h, c sin h, v)` with chroma `c = s v`, all in 0..1.
fn hsv_cone(rgb: [f32; 3]) -> [f32; 3] {
    let [r, g, b] = rgb.map(|c| c / 255.0);
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let chroma = max - min;
    if chroma <= 0.0 {
        return [0.0, 0.0, max];
    }
    let sector = if max == r {
        ((g - b) / chroma).rem_euclid(6.0)
    } else if max == g {
        (b - r) / chroma + 2.0
    } else {
        (r - g) / chroma + 4.0
    };
    let hue = sector * std::f32::consts::FRAC_PI_3;
    [chroma * hue.cos(), chroma * hue.sin(), max]
}

/// Edge-stopping weight `1 / (1 + lambda_max / k^2)` of the colour structure tensor.
fn edge_weight(f: &[[f32; 3]], w: usize, h: usize, k: f32) -> Vec<f32> {
    let mut g = vec![1.0f32; w * h];
    let k2 = (k * k).max(1e-12);
    for y in 0..h {
        let yn = y.saturating_sub(1);
        let ys = (y + 1).min(h - 1);
        for x in 0..w {
            let xw = x.saturating_sub(1);
            let xe = (x + 1).min(w - 1);
            let (mut gxx, mut gxy, mut gyy) = (0.0f32, 0.0f32, 0.0f32);
            let (e, wst, s, n) = (f[y * w + xe], f[y * w + xw], f[ys * w + x], f[yn * w + x]);
            for c in 0..3 {
                let dx = (e[c] - wst[c]) * 0.5;
                let dy = (s[c] - n[c]) * 0.5;
                gxx += dx * dx;
                gxy += dx * dy;
                gyy += dy * dy;
            }
            let tr = gxx + gyy;
            let disc = ((gxx - gyy) * (gxx - gyy) + 4.0 * gxy * gxy).sqrt();
            let lambda = 0.5 * (tr + disc);
            g[y * w + x] = 1.0 / (1.0 + lambda / k2);
        }
    }
    g
}

/// The binary tree of two-phase splits; returns a phase index per pixel.
fn split_phases(
    f: &[[f32; 3]],
    g: &[f32],
    w: usize,
    h: usize,
    params: &LevelSetParams,
) -> Vec<u32> {
    let mut phase = vec![0u32; w * h];
    let mut count = 1u32;
    let min_area = ((params.min_region_fraction * (w * h) as f32) as usize).max(4);
    for _ in 0..params.depth {
        let existing = count;
        for p in 0..existing {
            let domain: Vec<bool> = phase.iter().map(|&q| q == p).collect();
            let area = domain.iter().filter(|&&d| d).count();
            if area < 2 * min_area || variance(f, &domain) < params.min_split_variance {
                continue;
            }
            let inside = chan_vese(f, g, &domain, w, h, params);
            let n_in = inside.iter().filter(|&&b| b).count();
            if n_in < min_area || area - n_in < min_area {
                continue;
            }
            for (q, &i) in phase.iter_mut().zip(&inside) {
                if i {
                    *q = count;
                }
            }
            count += 1;
        }
    }
    phase
}

fn variance(f: &[[f32; 3]], domain: &[bool]) -> f32 {
    let (mean, n) = masked_mean(f, domain, true);
    if n == 0 {
        return 0.0;
    }
    let s: f32 = f
        .iter()
        .zip(domain)
        .filter(|(_, d)| **d)
        .map(|(z, _)| dist2(*z, mean))
        .sum();
    s / n as f32
}

fn masked_mean(f: &[[f32; 3]], mask: &[bool], want: bool) -> ([f32; 3], usize) {
    let mut s = [0.0f64; 3];
    let mut n = 0usize;
    for (z, &m) in f.iter().zip(mask) {
        if m == want {
            for c in 0..3 {
                s[c] += z[c] as f64;
            }
            n += 1;
        }
    }
    let d = n.max(1) as f64;
    ([(s[0] / d) as f32, (s[1] / d) as f32, (s[2] / d) as f32], n)
}

fn dist2(a: [f32; 3], b: [f32; 3]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// One two-phase Chan-Vese evolution restricted to `domain`; returns the inside phase.
fn chan_vese(
    f: &[[f32; 3]],
    g: &[f32],
    domain: &[bool],
    w: usize,
    h: usize,
    params: &LevelSetParams,
) -> Vec<bool> {
    const DT: f32 = 0.5;
    const ETA2: f32 = 1e-8;
    const EPS: f32 = 1.0;
    let mu = params.length_weight;
    // Getreuer's initial function: many small circles, so the evolution finds the global
    // structure instead of growing one contour.
    let mut phi: Vec<f32> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            (std::f32::consts::PI / 5.0 * x).sin() * (std::f32::consts::PI / 5.0 * y).sin()
        })
        .collect();
    let area = domain.iter().filter(|&&d| d).count();
    // Colour terms relative to the domain's spread, so a low-contrast painting evolves as
    // fast as a cartoon and `length_weight` means the same on both.
    let data_scale = 1.0 / (2.0 * variance(f, domain)).max(1e-6);
    let at = |phi: &[f32], x: isize, y: isize, centre: f32| -> f32 {
        if x < 0 || y < 0 || x >= w as isize || y >= h as isize {
            return centre;
        }
        let i = y as usize * w + x as usize;
        if domain[i] { phi[i] } else { centre }
    };
    let mut inside: Vec<bool> = phi.iter().map(|&p| p > 0.0).collect();
    for iter in 0..params.iterations {
        let (c1, _) = masked_mean_in(f, &inside, domain, true);
        let (c2, _) = masked_mean_in(f, &inside, domain, false);
        let mut moved = 0.0f32;
        for y in 0..h as isize {
            for x in 0..w as isize {
                let i = y as usize * w + x as usize;
                if !domain[i] {
                    continue;
                }
                let p0 = phi[i];
                let pe = at(&phi, x + 1, y, p0);
                let pw = at(&phi, x - 1, y, p0);
                let ps = at(&phi, x, y + 1, p0);
                let pn = at(&phi, x, y - 1, p0);
                let pen = at(&phi, x + 1, y - 1, p0);
                let pwn = at(&phi, x - 1, y - 1, p0);
                let pws = at(&phi, x - 1, y + 1, p0);
                let gi = g[i];
                let gat = |xx: isize, yy: isize| -> f32 {
                    if xx < 0 || yy < 0 || xx >= w as isize || yy >= h as isize {
                        gi
                    } else {
                        g[yy as usize * w + xx as usize]
                    }
                };
                let ce = 0.5 * (gi + gat(x + 1, y))
                    / (ETA2 + (pe - p0).powi(2) + (0.5 * (ps - pn)).powi(2)).sqrt();
                let cw = 0.5 * (gi + gat(x - 1, y))
                    / (ETA2 + (p0 - pw).powi(2) + (0.5 * (pws - pwn)).powi(2)).sqrt();
                let cs = 0.5 * (gi + gat(x, y + 1))
                    / (ETA2 + (0.5 * (pe - pw)).powi(2) + (ps - p0).powi(2)).sqrt();
                let cn = 0.5 * (gi + gat(x, y - 1))
                    / (ETA2 + (0.5 * (pen - pwn)).powi(2) + (p0 - pn).powi(2)).sqrt();
                let delta = DT * EPS / (std::f32::consts::PI * (EPS * EPS + p0 * p0));
                let data = (dist2(f[i], c2) - dist2(f[i], c1)) * data_scale;
                let num = p0 + delta * (mu * (ce * pe + cw * pw + cs * ps + cn * pn) + data);
                let den = 1.0 + delta * mu * (ce + cw + cs + cn);
                let p = num / den;
                moved += (p - p0).abs();
                phi[i] = p;
                inside[i] = p > 0.0;
            }
        }
        if iter >= 3 && moved <= params.tolerance * area as f32 {
            break;
        }
    }
    inside.iter().zip(domain).map(|(&i, &d)| i && d).collect()
}

fn masked_mean_in(
    f: &[[f32; 3]],
    inside: &[bool],
    domain: &[bool],
    want: bool,
) -> ([f32; 3], usize) {
    let mask: Vec<bool> = inside
        .iter()
        .zip(domain)
        .map(|(&i, &d)| d && i == want)
        .collect();
    masked_mean(f, &mask, true)
}

/// 4-connected pieces of each phase become regions; pieces under `min_area` pixels merge
/// into the neighbouring region of nearest mean colour. Returns dense labels `0..n`.
fn connected_regions(
    phase: &[u32],
    f: &[[f32; 3]],
    w: usize,
    h: usize,
    min_area: usize,
) -> Vec<u32> {
    let mut label = flood_labels(w, h, |a, b| phase[a] == phase[b]);
    loop {
        let n = label.iter().max().map_or(0, |&m| m as usize + 1);
        let mut area = vec![0usize; n];
        let mut sum = vec![[0.0f32; 3]; n];
        for (i, &l) in label.iter().enumerate() {
            area[l as usize] += 1;
            for c in 0..3 {
                sum[l as usize][c] += f[i][c];
            }
        }
        let mean: Vec<[f32; 3]> = sum
            .iter()
            .zip(&area)
            .map(|(s, &a)| s.map(|v| v / a.max(1) as f32))
            .collect();
        // For each small region, its most similar neighbour.
        let mut target: Vec<Option<(u32, f32)>> = vec![None; n];
        for y in 0..h {
            for x in 0..w {
                let a = label[y * w + x];
                if area[a as usize] >= min_area {
                    continue;
                }
                for (nx, ny) in [
                    (x + 1, y),
                    (x, y + 1),
                    (x.wrapping_sub(1), y),
                    (x, y.wrapping_sub(1)),
                ] {
                    if nx >= w || ny >= h {
                        continue;
                    }
                    let b = label[ny * w + nx];
                    if b == a {
                        continue;
                    }
                    let d = dist2(mean[a as usize], mean[b as usize]);
                    let better = match target[a as usize] {
                        None => true,
                        Some((t, td)) => d < td || (d == td && b < t),
                    };
                    if better {
                        target[a as usize] = Some((b, d));
                    }
                }
            }
        }
        // Merge every small region into its target, a smaller into a larger one only.
        let mut merged_any = false;
        let mut remap: Vec<u32> = (0..n as u32).collect();
        for a in 0..n {
            if let Some((b, _)) = target[a] {
                let b = b as usize;
                // Avoid swapping two small regions into each other in one pass.
                if area[b] > area[a] || (area[b] == area[a] && b < a) {
                    remap[a] = b as u32;
                    merged_any = true;
                }
            }
        }
        if !merged_any {
            break;
        }
        // Resolve chains a -> b -> c.
        for a in 0..n {
            let mut r = remap[a];
            let mut guard = 0;
            while remap[r as usize] != r && guard < n {
                r = remap[r as usize];
                guard += 1;
            }
            remap[a] = r;
        }
        let mut dense = vec![u32::MAX; n];
        let mut next = 0u32;
        for l in label.iter_mut() {
            let r = remap[*l as usize] as usize;
            if dense[r] == u32::MAX {
                dense[r] = next;
                next += 1;
            }
            *l = dense[r];
        }
    }
    label
}

/// Labels the 4-connected components of the relation `same(a, b)` between neighbouring
/// pixel indices, densely from 0 in scan order.
pub(crate) fn flood_labels(w: usize, h: usize, same: impl Fn(usize, usize) -> bool) -> Vec<u32> {
    let mut label = vec![u32::MAX; w * h];
    let mut next = 0u32;
    let mut stack = Vec::new();
    for start in 0..w * h {
        if label[start] != u32::MAX {
            continue;
        }
        label[start] = next;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            let mut visit = |j: usize| {
                if label[j] == u32::MAX && same(i, j) {
                    label[j] = next;
                    stack.push(j);
                }
            };
            if x + 1 < w {
                visit(i + 1);
            }
            if x > 0 {
                visit(i - 1);
            }
            if y + 1 < h {
                visit(i + w);
            }
            if y > 0 {
                visit(i - w);
            }
        }
        next += 1;
    }
    label
}

fn region_stats(img: &ColorImage, rect: Rect, labels: &[u32]) -> Vec<Region> {
    let (rx, ry, rw, rh) = rect.as_usize();
    let n = labels.iter().max().map_or(0, |&m| m as usize + 1);
    let mut regions = vec![
        Region {
            area: 0,
            mean_rgb: [0.0; 3],
            touches_border: false,
        };
        n
    ];
    let mut sums = vec![[0.0f64; 3]; n];
    for y in 0..rh {
        for x in 0..rw {
            let l = labels[y * rw + x] as usize;
            let c = img.at(rx + x, ry + y);
            regions[l].area += 1;
            for k in 0..3 {
                sums[l][k] += c[k] as f64;
            }
            if x == 0 || y == 0 || x + 1 == rw || y + 1 == rh {
                regions[l].touches_border = true;
            }
        }
    }
    for (r, s) in regions.iter_mut().zip(&sums) {
        let a = r.area.max(1) as f64;
        r.mean_rgb = [(s[0] / a) as f32, (s[1] / a) as f32, (s[2] / a) as f32];
    }
    regions
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A picture with a known answer: a red disc and a blue square on a green ground.
    fn shapes() -> ColorImage {
        let (w, h) = (80, 60);
        let rgb = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32, (i / w) as f32);
                if (x - 25.0).powi(2) + (y - 30.0).powi(2) < 144.0 {
                    [220.0, 30.0, 40.0]
                } else if (50.0..70.0).contains(&x) && (20.0..40.0).contains(&y) {
                    [30.0, 40.0, 210.0]
                } else {
                    [40.0, 170.0, 60.0]
                }
            })
            .collect();
        ColorImage::new(w, h, rgb).unwrap()
    }

    #[test]
    fn hue_wraps_around() {
        let just_below = hsv_cone([255.0, 0.0, 4.0]); // hue about 359 degrees
        let just_above = hsv_cone([255.0, 4.0, 0.0]); // hue about 1 degree
        // Two degrees apart on the colour wheel, not 358.
        assert!(dist2(just_below, just_above) < 2e-3);
        let cyan = hsv_cone([0.0, 255.0, 255.0]);
        assert!(dist2(just_below, cyan) > 3.9);
        // Grey has no hue: it sits on the axis.
        let grey = hsv_cone([100.0, 100.0, 100.0]);
        assert_eq!((grey[0], grey[1]), (0.0, 0.0));
    }

    #[test]
    fn segments_shapes_of_distinct_colours() {
        let img = shapes();
        let part = segment(&img, Rect::whole(80, 60), &LevelSetParams::default());
        let l = part.labels();
        let disc = l[30 * 80 + 25];
        let square = l[30 * 80 + 60];
        let ground = l[5 * 80 + 5];
        assert!(disc != square && square != ground && disc != ground);
        assert!(!part.regions()[disc as usize].touches_border);
        assert!(part.regions()[ground as usize].touches_border);
        // The disc region matches the disc to within its boundary pixels.
        let disc_area = part.regions()[disc as usize].area as f32;
        let true_area = std::f32::consts::PI * 144.0;
        assert!(
            (disc_area - true_area).abs() < 0.1 * true_area,
            "{disc_area}"
        );
    }
}
