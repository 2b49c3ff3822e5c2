//! The shared colour palette of two poses: the few flat colours the art is painted with.
//!
//! Both poses are clustered together so that a colour means the same thing in each (the
//! robot's blue is one class in pose A and in pose B). Colours are first counted in a
//! histogram of 5 bits per channel, so the clustering costs the same for a sprite and for a
//! 1080p painting, then clustered by weighted k-means from a seeded k-means++ start: the same
//! pictures always give the same palette.

use crate::raster::Pixmap;

/// Alpha from which a pixel is part of the figure (the matte threshold).
const OPAQUE: u8 = 128;
/// Bits kept per channel in the histogram.
const BITS: u32 = 5;
/// Lloyd iterations after the start (the histogram has at most a few thousand bins).
const ITERATIONS: usize = 20;

/// A handful of RGB centres; every opaque pixel belongs to the nearest.
#[derive(Clone, Debug, PartialEq)]
pub struct Palette {
    centres: Vec<[f32; 3]>,
}

impl Palette {
    /// Clusters the opaque pixels of `pictures` into at most `k` colours (fewer when the
    /// pictures hold fewer distinct colours); `None` when no pixel is opaque.
    pub fn fit(pictures: &[&Pixmap], k: usize) -> Option<Palette> {
        let bins = histogram(pictures);
        if bins.is_empty() || k == 0 {
            return None;
        }
        let mut centres = seeded_start(&bins, k.min(bins.len()));
        for _ in 0..ITERATIONS {
            let mut sums = vec![[0.0f64; 4]; centres.len()];
            for (colour, weight) in &bins {
                let c = nearest(&centres, colour);
                for ch in 0..3 {
                    sums[c][ch] += colour[ch] as f64 * *weight as f64;
                }
                sums[c][3] += *weight as f64;
            }
            let mut moved = false;
            for (centre, sum) in centres.iter_mut().zip(&sums) {
                if sum[3] > 0.0 {
                    let next = [0, 1, 2].map(|ch| (sum[ch] / sum[3]) as f32);
                    moved |= next != *centre;
                    *centre = next;
                }
            }
            if !moved {
                break;
            }
        }
        Some(Palette { centres })
    }

    /// How many colours the palette has.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// Whether it has none (never, for a fitted palette).
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// The class of a straight RGB colour: the index of the nearest centre.
    pub fn class_of(&self, rgb: [u8; 3]) -> usize {
        nearest(&self.centres, &rgb.map(f32::from))
    }
}

/// The straight RGB of a premultiplied pixel, `None` when it is not part of the figure.
pub fn opaque_colour(pixel: [u8; 4]) -> Option<[u8; 3]> {
    let a = pixel[3];
    if a < OPAQUE {
        return None;
    }
    let un = |c: u8| ((c as u32 * 255 + a as u32 / 2) / a as u32).min(255) as u8;
    Some([un(pixel[0]), un(pixel[1]), un(pixel[2])])
}

/// Opaque colours by histogram bin: the bin's mean colour and its pixel count.
fn histogram(pictures: &[&Pixmap]) -> Vec<([f32; 3], u32)> {
    let side = 1usize << BITS;
    let mut sums = vec![[0u64; 4]; side * side * side];
    for picture in pictures {
        for px in picture.data().chunks_exact(4) {
            if let Some(rgb) = opaque_colour([px[0], px[1], px[2], px[3]]) {
                let q = rgb.map(|c| (c >> (8 - BITS)) as usize);
                let bin = &mut sums[(q[0] * side + q[1]) * side + q[2]];
                for ch in 0..3 {
                    bin[ch] += rgb[ch] as u64;
                }
                bin[3] += 1;
            }
        }
    }
    sums.iter()
        .filter(|s| s[3] > 0)
        .map(|s| {
            let n = s[3] as f32;
            (
                [s[0] as f32 / n, s[1] as f32 / n, s[2] as f32 / n],
                s[3] as u32,
            )
        })
        .collect()
}

/// k-means++ over the bins with a fixed-seed generator: the first centre is the most
/// common colour, each next one drawn with probability weight x squared distance.
fn seeded_start(bins: &[([f32; 3], u32)], k: usize) -> Vec<[f32; 3]> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let first = bins.iter().max_by_key(|(_, w)| *w).map(|(c, _)| *c);
    let mut centres: Vec<[f32; 3]> = first.into_iter().collect();
    let mut dist: Vec<f64> = bins
        .iter()
        .map(|(c, _)| distance2(c, &centres[0]) as f64)
        .collect();
    while centres.len() < k {
        let total: f64 = bins
            .iter()
            .zip(&dist)
            .map(|((_, w), d)| *w as f64 * d)
            .sum();
        if total <= 0.0 {
            break;
        }
        let mut pick = uniform() * total;
        let mut chosen = bins.len() - 1;
        for (i, ((_, w), d)) in bins.iter().zip(&dist).enumerate() {
            pick -= *w as f64 * d;
            if pick <= 0.0 {
                chosen = i;
                break;
            }
        }
        let centre = bins[chosen].0;
        for (d, (c, _)) in dist.iter_mut().zip(bins) {
            *d = d.min(distance2(c, &centre) as f64);
        }
        centres.push(centre);
    }
    centres
}

fn nearest(centres: &[[f32; 3]], colour: &[f32; 3]) -> usize {
    let mut best = (0, f32::INFINITY);
    for (i, c) in centres.iter().enumerate() {
        let d = distance2(c, colour);
        if d < best.1 {
            best = (i, d);
        }
    }
    best.0
}

fn distance2(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    (0..3).map(|ch| (a[ch] - b[ch]).powi(2)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_colour_picture() -> Pixmap {
        let mut p = Pixmap::new(8, 4);
        for (i, px) in p.data_mut().chunks_exact_mut(4).enumerate() {
            let rgba = if i % 8 < 4 {
                [200, 30, 30, 255]
            } else {
                [20, 40, 220, 255]
            };
            px.copy_from_slice(&rgba);
        }
        p
    }

    #[test]
    fn two_flat_colours_make_two_classes() {
        let p = two_colour_picture();
        let palette = Palette::fit(&[&p], 6).unwrap();
        assert_eq!(palette.len(), 2, "only two distinct colours");
        assert_ne!(
            palette.class_of([200, 30, 30]),
            palette.class_of([20, 40, 220])
        );
        assert_eq!(
            palette.class_of([190, 35, 28]),
            palette.class_of([200, 30, 30])
        );
    }

    #[test]
    fn transparent_pictures_have_no_palette() {
        assert_eq!(Palette::fit(&[&Pixmap::new(4, 4)], 4), None);
    }

    #[test]
    fn premultiplied_fringe_pixels_recover_their_colour() {
        assert_eq!(opaque_colour([100, 15, 15, 128]), Some([199, 30, 30]));
        assert_eq!(opaque_colour([10, 10, 10, 100]), None);
    }
}
