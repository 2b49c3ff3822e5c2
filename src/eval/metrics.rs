//! Silhouette and colour agreement between a synthesised frame and the real one.

use crate::raster::Pixmap;
use crate::shape::Matte;

/// Alpha at or above this is "inside the silhouette".
pub const SILHOUETTE_ALPHA: u8 = 128;
/// PSNR reported for identical colours (an infinite ratio would not average).
pub const PSNR_IDENTICAL_DB: f64 = 99.0;
/// Alpha at or above this counts towards the silhouette's area in the ghost score.
pub const GHOST_MIN_ALPHA: u8 = 32;
/// Alpha at or below this (and at least [`GHOST_MIN_ALPHA`]) is "half transparent": a
/// drawn frame has such pixels only on antialiased edges, a double exposure has them
/// wherever the two poses disagree.
pub const GHOST_MAX_ALPHA: u8 = 223;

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
    /// Ghost area of the synthesised frame alone ([`ghost_area`]); judged against the real
    /// frame's, not as a distance to it.
    pub ghost: f64,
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
        iou: a.iou(&b),
        chamfer: a.chamfer_distance(&b),
        psnr: psnr(got, want),
        ghost: ghost_area(got),
    }
}

/// The share of a frame's silhouette that is half transparent (DESIGN section 7):
/// `count(32 <= alpha <= 223) / count(alpha >= 32)`, 0 for an empty frame. It measures
/// double exposure, which IoU (a threshold at 128) does not see.
pub fn ghost_area(p: &FloatFrame) -> f64 {
    let (lo, hi) = (GHOST_MIN_ALPHA as f32, GHOST_MAX_ALPHA as f32);
    let (mut half, mut area) = (0u64, 0u64);
    for px in &p.pixels {
        let a = px[3];
        if a >= lo {
            area += 1;
            half += (a <= hi) as u64;
        }
    }
    if area == 0 {
        0.0
    } else {
        half as f64 / area as f64
    }
}

/// The silhouette (alpha >= 128) of a frame as a matte, so IoU and Chamfer distance come
/// from the shape stage's [`Matte`] (one implementation of both in the project).
pub fn silhouette(p: &FloatFrame) -> Matte {
    let mut m = Matte::new(p.width as u32, p.height as u32);
    for (i, px) in p.pixels.iter().enumerate() {
        if px[3] >= SILHOUETTE_ALPHA as f32 {
            m.set((i % p.width) as u32, (i / p.width) as u32, true);
        }
    }
    m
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
    fn ghost_area_counts_half_transparent_pixels_of_the_silhouette() {
        // 10 x 10 frame: 40 opaque, 20 at alpha 128, 10 at alpha 32 and 10 at 223 (both
        // ends of the half-transparent range count), 10 at 31 (outside the silhouette), 10 at
        // 224 (opaque enough) and 0 elsewhere.
        let mut alphas = vec![255u8; 40];
        alphas.extend([128; 20]);
        alphas.extend([32; 10]);
        alphas.extend([223; 10]);
        alphas.extend([31; 10]);
        alphas.extend([224; 10]);
        let data = alphas.iter().flat_map(|&a| [a, a, a, a]).collect();
        let frame = FloatFrame::from_pixmap(&Pixmap::from_premultiplied(10, 10, data).unwrap());
        // Half transparent: 20 + 10 + 10 = 40; silhouette: 40 + 40 + 10 = 90.
        assert_eq!(ghost_area(&frame), 40.0 / 90.0);
        // A 50/50 dissolve of two disjoint opaque discs is all ghost; each disc alone none.
        let a = disc(60, 40, 15.0, 20.0, 8.0, [200, 100, 50]);
        let b = disc(60, 40, 45.0, 20.0, 8.0, [200, 100, 50]);
        let dissolve = super::super::cross_dissolve(&a, &b);
        assert_eq!(ghost_area(&dissolve), 1.0);
        assert_eq!(ghost_area(&FloatFrame::from_pixmap(&a)), 0.0);
        assert_eq!(score(&dissolve, &FloatFrame::from_pixmap(&a)).ghost, 1.0);
        let empty = FloatFrame::from_pixmap(&Pixmap::new(4, 4));
        assert_eq!(ghost_area(&empty), 0.0);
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
}
