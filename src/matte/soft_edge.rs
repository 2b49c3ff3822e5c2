//! A soft edge for a hard matte: alpha from local colour lines in a thin band.
//!
//! In: the picture and a hard foreground mask of the rectangle. Out: alpha per pixel, 255
//! inside, 0 outside, and fractional in a band of `band` pixels on each side of the cut.
//!
//! A pixel on a silhouette's edge is a mix `c = a F + (1 - a) B` of the subject's and the
//! background's colours. For each band pixel, `F` and `B` are the mean colours of the sure
//! foreground and sure background pixels (outside the band) in a small window around it, and
//! `a` is the projection of `c` onto the line from `B` to `F`. This is a small border matting
//! in the spirit of GrabCut's: it gives the edge its one or two pixels of softness and, since
//! a pixel the cut put on the wrong side is mostly the other colour, it also moves a
//! one-pixel error back across the half-alpha line. Where the two means are too close to
//! tell apart, or the pixel is no mix of them, the hard label stays.

use super::image::{ColorImage, Rect};

/// Means closer than this (in 0..=255 colour levels) give no reliable alpha.
const MIN_CONTRAST: f32 = 24.0;

/// Alpha (0..=255) for the rectangle `rect`, row-major over the rectangle.
pub fn soft_alpha(img: &ColorImage, rect: Rect, fg: &[bool], band: usize) -> Vec<u8> {
    let (rx, ry, rw, rh) = rect.as_usize();
    let n = rw * rh;
    let hard: Vec<u8> = fg.iter().map(|&f| if f { 255 } else { 0 }).collect();
    if band == 0 {
        return hard;
    }
    // Edge pixels have an 8-neighbour of the other label; the band is their dilation.
    let mut near = vec![false; n];
    let reach = band as isize;
    for y in 0..rh as isize {
        for x in 0..rw as isize {
            let i = y as usize * rw + x as usize;
            let has_other = (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (nx, ny) = (x + dx, y + dy);
                    nx >= 0
                        && ny >= 0
                        && nx < rw as isize
                        && ny < rh as isize
                        && fg[ny as usize * rw + nx as usize] != fg[i]
                })
            });
            if has_other {
                for dy in -(reach - 1)..=(reach - 1) {
                    for dx in -(reach - 1)..=(reach - 1) {
                        let (nx, ny) = (x + dx, y + dy);
                        if nx >= 0 && ny >= 0 && nx < rw as isize && ny < rh as isize {
                            near[ny as usize * rw + nx as usize] = true;
                        }
                    }
                }
            }
        }
    }
    // Integral images of sure-foreground and sure-background colours and counts.
    let sums = |want: bool| -> Vec<[f32; 4]> {
        let mut s = vec![[0.0f32; 4]; (rw + 1) * (rh + 1)];
        for y in 0..rh {
            let mut row = [0.0f32; 4];
            for x in 0..rw {
                let i = y * rw + x;
                if !near[i] && fg[i] == want {
                    let c = img.at(rx + x, ry + y);
                    row[0] += c[0];
                    row[1] += c[1];
                    row[2] += c[2];
                    row[3] += 1.0;
                }
                let up = s[y * (rw + 1) + x + 1];
                s[(y + 1) * (rw + 1) + x + 1] = [
                    up[0] + row[0],
                    up[1] + row[1],
                    up[2] + row[2],
                    up[3] + row[3],
                ];
            }
        }
        s
    };
    let fg_sum = sums(true);
    let bg_sum = sums(false);
    let window = band + 2;
    let box_mean = |s: &[[f32; 4]], x: usize, y: usize| -> Option<[f32; 3]> {
        let x0 = x.saturating_sub(window);
        let y0 = y.saturating_sub(window);
        let x1 = (x + window + 1).min(rw);
        let y1 = (y + window + 1).min(rh);
        let at = |xx: usize, yy: usize| s[yy * (rw + 1) + xx];
        let (a, b, c, d) = (at(x1, y1), at(x0, y1), at(x1, y0), at(x0, y0));
        let v: [f32; 4] = std::array::from_fn(|k| a[k] - b[k] - c[k] + d[k]);
        (v[3] >= 0.5).then(|| [v[0] / v[3], v[1] / v[3], v[2] / v[3]])
    };

    let mut alpha = hard;
    for y in 0..rh {
        for x in 0..rw {
            let i = y * rw + x;
            if !near[i] {
                continue;
            }
            let (Some(f), Some(b)) = (box_mean(&fg_sum, x, y), box_mean(&bg_sum, x, y)) else {
                continue;
            };
            let c = img.at(rx + x, ry + y);
            let fb = [f[0] - b[0], f[1] - b[1], f[2] - b[2]];
            let cb = [c[0] - b[0], c[1] - b[1], c[2] - b[2]];
            let len2 = fb[0] * fb[0] + fb[1] * fb[1] + fb[2] * fb[2];
            if len2 < MIN_CONTRAST * MIN_CONTRAST {
                continue;
            }
            let t = (cb[0] * fb[0] + cb[1] * fb[1] + cb[2] * fb[2]) / len2;
            let off_line2 = cb[0] * cb[0] + cb[1] * cb[1] + cb[2] * cb[2] - t * t * len2;
            if off_line2 > 0.25 * len2 {
                continue; // Not a mix of these two colours: keep the cut's label.
            }
            alpha[i] = (t.clamp(0.0, 1.0) * 255.0).round() as u8;
        }
    }
    alpha
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_mixed_edge_column_and_fixes_a_one_pixel_error() {
        // Columns 0..10 white (foreground), column 10 a 30% mix, the rest black.
        let (w, h) = (20, 8);
        let rgb = (0..w * h)
            .map(|i| match i % w {
                0..10 => [250.0; 3],
                10 => [75.0; 3],
                _ => [0.0; 3],
            })
            .collect();
        let img = ColorImage::new(w, h, rgb).unwrap();
        // The cut wrongly put column 9 in the background.
        let fg: Vec<bool> = (0..w * h).map(|i| i % w < 9).collect();
        let a = soft_alpha(&img, Rect::whole(w, h), &fg, 2);
        let row = &a[3 * w..4 * w];
        assert_eq!(row[5], 255);
        assert!(row[9] >= 250, "column 9 back to foreground: {}", row[9]);
        assert!(
            (70..=84).contains(&row[10]),
            "mixed column alpha {}",
            row[10]
        );
        assert_eq!(row[15], 0);
    }
}
