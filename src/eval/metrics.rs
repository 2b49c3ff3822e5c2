//! Silhouette and colour agreement between a synthesised frame and the real one.

use crate::raster::Pixmap;

/// Alpha at or above this is "inside the silhouette".
pub const SILHOUETTE_ALPHA: u8 = 128;
/// PSNR reported for identical colours (an infinite ratio would not average).
pub const PSNR_IDENTICAL_DB: f64 = 99.0;

/// How well one synthesised frame matches the real one.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct FrameScore {
    /// Intersection over union of the two silhouettes (1 is perfect).
    pub iou: f64,
    /// Symmetric Chamfer distance between the silhouettes' boundaries, in pixels
    /// (mean of the two directed mean distances; 0 is perfect).
    pub chamfer: f64,
    /// PSNR of straight RGB over pixels opaque in both, in dB (higher is better).
    pub psnr: f64,
}

/// A frame in floating point: premultiplied RGBA on the 0..=255 scale, row-major.
///
/// Scores are computed in floating point so that a baseline such as a cross-dissolve is
/// judged on its exact values (a 0/255 alpha blend is 127.5: outside the silhouette).
#[derive(Clone, Debug, PartialEq)]
pub struct FloatFrame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Premultiplied RGBA per pixel, 0..=255.
    pub pixels: Vec<[f32; 4]>,
}

impl FloatFrame {
    /// The exact float image of a pixmap.
    pub fn from_pixmap(p: &Pixmap) -> Self {
        FloatFrame {
            width: p.width() as usize,
            height: p.height() as usize,
            pixels: p
                .data()
                .chunks_exact(4)
                .map(|c| [c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32])
                .collect(),
        }
    }
}

/// Scores `got` against `want`; both must have the same size.
pub fn score(got: &FloatFrame, want: &FloatFrame) -> FrameScore {
    assert_eq!(
        (got.width, got.height),
        (want.width, want.height),
        "score needs frames of one size"
    );
    let a = silhouette(got);
    let b = silhouette(want);
    FrameScore {
        iou: iou(&a, &b),
        chamfer: chamfer(&a, &b, got.width, got.height),
        psnr: psnr(got, want),
    }
}

/// The silhouette mask (alpha >= 128) of a frame.
pub fn silhouette(p: &FloatFrame) -> Vec<bool> {
    p.pixels
        .iter()
        .map(|px| px[3] >= SILHOUETTE_ALPHA as f32)
        .collect()
}

fn iou(a: &[bool], b: &[bool]) -> f64 {
    let (mut inter, mut union) = (0u64, 0u64);
    for (&x, &y) in a.iter().zip(b) {
        inter += (x && y) as u64;
        union += (x || y) as u64;
    }
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}

/// Boundary pixels: inside pixels with a 4-neighbour outside (or on the picture's edge).
fn boundary(mask: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut out = vec![false; mask.len()];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            if !mask[i] {
                continue;
            }
            let edge = x == 0 || y == 0 || x + 1 == w || y + 1 == h;
            out[i] = edge || !mask[i - 1] || !mask[i + 1] || !mask[i - w] || !mask[i + w];
        }
    }
    out
}

fn chamfer(a: &[bool], b: &[bool], w: usize, h: usize) -> f64 {
    let ba = boundary(a, w, h);
    let bb = boundary(b, w, h);
    let (Some(da), Some(db)) = (distance_to(&ba, w, h), distance_to(&bb, w, h)) else {
        // One silhouette is empty: as far off as the frame allows, unless both are.
        return if ba.iter().any(|&x| x) || bb.iter().any(|&x| x) {
            ((w * w + h * h) as f64).sqrt()
        } else {
            0.0
        };
    };
    let directed = |from: &[bool], dist: &[f64]| {
        let (mut sum, mut n) = (0.0, 0usize);
        for (i, _) in from.iter().enumerate().filter(|(_, f)| **f) {
            sum += dist[i];
            n += 1;
        }
        sum / n as f64
    };
    0.5 * (directed(&ba, &db) + directed(&bb, &da))
}

/// Exact Euclidean distance from every pixel to the nearest set pixel (Felzenszwalb and
/// Huttenlocher's separable lower-envelope transform); `None` when no pixel is set.
pub fn distance_to(set: &[bool], w: usize, h: usize) -> Option<Vec<f64>> {
    if !set.iter().any(|&s| s) {
        return None;
    }
    let inf = 1e20;
    let mut grid: Vec<f64> = set.iter().map(|&s| if s { 0.0 } else { inf }).collect();
    let n = w.max(h);
    let mut f = vec![0.0; n];
    let mut d = vec![0.0; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0.0; n + 1];
    for x in 0..w {
        for y in 0..h {
            f[y] = grid[y * w + x];
        }
        lower_envelope(&f[..h], &mut d[..h], &mut v, &mut z);
        for y in 0..h {
            grid[y * w + x] = d[y];
        }
    }
    for y in 0..h {
        f[..w].copy_from_slice(&grid[y * w..(y + 1) * w]);
        lower_envelope(&f[..w], &mut d[..w], &mut v, &mut z);
        grid[y * w..(y + 1) * w].copy_from_slice(&d[..w]);
    }
    Some(grid.into_iter().map(f64::sqrt).collect())
}

/// One-dimensional squared distance transform of sampled function `f` into `d`.
fn lower_envelope(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        let intersect =
            |p: usize| ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q - p) as f64);
        // z[0] is -inf, so this stops at k = 0 at the latest.
        let mut s = intersect(v[k]);
        while s <= z[k] {
            k -= 1;
            s = intersect(v[k]);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f64::INFINITY;
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate().take(n) {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        *dq = (q as f64 - p as f64).powi(2) + f[p];
    }
}

fn psnr(got: &FloatFrame, want: &FloatFrame) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0u64);
    let threshold = SILHOUETTE_ALPHA as f32;
    for (g, w) in got.pixels.iter().zip(&want.pixels) {
        if g[3] < threshold || w[3] < threshold {
            continue;
        }
        for c in 0..3 {
            let gs = g[c] as f64 * 255.0 / g[3] as f64;
            let ws = w[c] as f64 * 255.0 / w[3] as f64;
            sum += (gs - ws).powi(2);
        }
        n += 3;
    }
    if n == 0 {
        return 0.0;
    }
    let mse = sum / n as f64;
    if mse < 1e-12 {
        PSNR_IDENTICAL_DB
    } else {
        (10.0 * (255.0f64 * 255.0 / mse).log10()).min(PSNR_IDENTICAL_DB)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(w: u32, h: u32, cx: f32, cy: f32, r: f32, rgb: [u8; 3]) -> Pixmap {
        let mut data = Vec::with_capacity((w * h * 4) as usize);
        for y in 0..h {
            for x in 0..w {
                let inside = (x as f32 - cx).hypot(y as f32 - cy) <= r;
                if inside {
                    data.extend_from_slice(&[rgb[0], rgb[1], rgb[2], 255]);
                } else {
                    data.extend_from_slice(&[0, 0, 0, 0]);
                }
            }
        }
        Pixmap::from_straight(w, h, data).unwrap()
    }

    #[test]
    fn identical_frames_score_perfectly() {
        let a = disc(40, 40, 20.0, 20.0, 10.0, [200, 100, 50]);
        let a = FloatFrame::from_pixmap(&a);
        let s = score(&a, &a);
        assert_eq!(s.iou, 1.0);
        assert_eq!(s.chamfer, 0.0);
        assert_eq!(s.psnr, PSNR_IDENTICAL_DB);
    }

    #[test]
    fn a_shifted_disc_has_the_shift_as_chamfer_scale() {
        let a = disc(60, 40, 20.0, 20.0, 10.0, [200, 100, 50]);
        let b = disc(60, 40, 24.0, 20.0, 10.0, [200, 100, 50]);
        let s = score(&FloatFrame::from_pixmap(&a), &FloatFrame::from_pixmap(&b));
        // Boundary points of a disc shifted by d are between 0 and d from the other boundary.
        assert!(s.chamfer > 1.0 && s.chamfer < 4.0, "{s:?}");
        assert!(s.iou > 0.5 && s.iou < 0.9, "{s:?}");
    }

    #[test]
    fn psnr_of_a_known_error() {
        let a = disc(20, 20, 10.0, 10.0, 8.0, [100, 100, 100]);
        let b = disc(20, 20, 10.0, 10.0, 8.0, [110, 100, 100]);
        // One channel off by 10 out of three: mse = 100 / 3.
        let want = 10.0 * (255.0f64 * 255.0 / (100.0 / 3.0)).log10();
        let got = score(&FloatFrame::from_pixmap(&a), &FloatFrame::from_pixmap(&b)).psnr;
        assert!((got - want).abs() < 1e-9);
    }

    #[test]
    fn distance_transform_matches_brute_force() {
        let (w, h) = (13, 9);
        let set: Vec<bool> = (0..w * h).map(|i| i % 17 == 3 || i == 50).collect();
        let d = distance_to(&set, w, h).unwrap();
        for y in 0..h {
            for x in 0..w {
                let mut best = f64::INFINITY;
                for (j, _) in set.iter().enumerate().filter(|(_, s)| **s) {
                    let (px, py) = ((j % w) as f64, (j / w) as f64);
                    best = best.min((x as f64 - px).hypot(y as f64 - py));
                }
                assert!((d[y * w + x] - best).abs() < 1e-9, "at {x},{y}");
            }
        }
    }
}
