//! Local texture: how much the colour varies around a pixel, as a feature beside its colour.
//!
//! Colour alone cannot tell a cartoon's brown shoe from the brown fur it stands on; the shoe
//! is flat and the fur is not. GrabCut's colour models therefore also see this feature, and
//! learn per model what texture the subject and the background have (a flat background
//! behind textured cloth works the same way round).
//!
//! The texture of a pixel is the smallest colour standard deviation of the 3 x 3 windows
//! that contain it (a Kuwahara-style minimum). A pixel on a clean edge between two flat
//! areas has a window on its own side and so stays flat, instead of every pixel near an edge
//! looking textured.

use super::image::ColorImage;

/// Texture (colour standard deviation, in 0..=255 levels) per pixel, row-major.
pub fn local_texture(img: &ColorImage) -> Vec<f32> {
    let (w, h) = (img.width(), img.height());
    let px = img.pixels();
    // Window variance at every centre, over the window's pixels inside the picture.
    let mut variance = vec![0.0f32; w * h];
    // Column sums over three rows, updated row by row (of colours and of squared norms).
    let mut col_sum = vec![[0.0f32; 4]; w];
    let add = |acc: &mut [f32; 4], c: [f32; 3], sign: f32| {
        acc[0] += sign * c[0];
        acc[1] += sign * c[1];
        acc[2] += sign * c[2];
        acc[3] += sign * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    };
    let mut col_count = vec![0.0f32; h];
    for y in 0..h {
        // Rows y-1..=y+1 of the columns.
        for (x, acc) in col_sum.iter_mut().enumerate() {
            *acc = [0.0; 4];
            for yy in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                add(acc, px[yy * w + x], 1.0);
            }
        }
        col_count[y] = ((y + 1).min(h - 1) - y.saturating_sub(1) + 1) as f32;
        for x in 0..w {
            let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let mut s = [0.0f32; 4];
            for acc in &col_sum[x0..=x1] {
                for k in 0..4 {
                    s[k] += acc[k];
                }
            }
            let n = col_count[y] * (x1 - x0 + 1) as f32;
            let mean2 = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]) / (n * n);
            variance[y * w + x] = (s[3] / n - mean2).max(0.0);
        }
    }
    // The smallest window variance among the windows containing each pixel: a 3 x 3 minimum
    // filter, separable.
    let mut rows = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
            rows[y * w + x] = variance[y * w + x0..=y * w + x1]
                .iter()
                .copied()
                .fold(f32::INFINITY, f32::min);
        }
    }
    let mut out = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let m = (y.saturating_sub(1)..=(y + 1).min(h - 1))
                .map(|yy| rows[yy * w + x])
                .fold(f32::INFINITY, f32::min);
            out[y * w + x] = m.sqrt();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_areas_and_their_edges_are_flat_noise_is_not() {
        // Left half: flat white beside flat black (a clean edge at x = 10); right half noise.
        let (w, h) = (30, 12);
        let rgb = (0..w * h)
            .map(|i| {
                let x = i % w;
                match x {
                    0..10 => [240.0; 3],
                    10..20 => [10.0; 3],
                    _ => {
                        let v = ((i * 7919) % 61) as f32 * 4.0;
                        [v, 255.0 - v, v * 0.5]
                    }
                }
            })
            .collect();
        let img = ColorImage::new(w, h, rgb).unwrap();
        let t = local_texture(&img);
        let at = |x: usize, y: usize| t[y * w + x];
        assert_eq!(at(3, 5), 0.0);
        // Both pixels on the edge have a window on their own side.
        assert_eq!(at(9, 5), 0.0);
        assert_eq!(at(10, 5), 0.0);
        assert!(at(25, 5) > 40.0, "noise texture {}", at(25, 5));
    }
}
