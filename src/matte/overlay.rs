//! A debug picture of a matte run: what the user checks before trusting the matte.
//!
//! The background is dimmed, level-set region borders inside the rectangle are yellow, the
//! matte's edge is green, the rectangle red, and a fitted skeleton's bones and joints
//! magenta.

use glam::Vec2;

use super::Matte;
use super::image::{ColorImage, Rect, to_byte};
use super::levelset::Partition;
use super::skeleton::FittedSkeleton;
use crate::raster::Pixmap;

const YELLOW: [f32; 3] = [255.0, 220.0, 0.0];
const GREEN: [f32; 3] = [0.0, 255.0, 70.0];
const RED: [f32; 3] = [255.0, 30.0, 30.0];
const MAGENTA: [f32; 3] = [255.0, 0.0, 255.0];

/// Draws the overlay for `img` (see the module doc).
pub fn debug_overlay(
    img: &ColorImage,
    rect: Rect,
    matte: &Matte,
    partition: Option<&Partition>,
    skeleton: Option<&FittedSkeleton>,
) -> Pixmap {
    let (w, h) = (img.width(), img.height());
    let alpha = matte.alpha();
    let mut out: Vec<[f32; 3]> = img
        .pixels()
        .iter()
        .zip(alpha)
        .map(|(c, &a)| {
            let k = 0.35 + 0.65 * a as f32 / 255.0;
            c.map(|v| v * k)
        })
        .collect();
    if let Some(p) = partition {
        let (rx, ry, rw, rh) = p.rect().as_usize();
        let l = p.labels();
        for y in 0..rh {
            for x in 0..rw {
                let i = y * rw + x;
                let edge = (x + 1 < rw && l[i + 1] != l[i]) || (y + 1 < rh && l[i + rw] != l[i]);
                if edge {
                    out[(ry + y) * w + rx + x] = YELLOW;
                }
            }
        }
    }
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let fg = alpha[i] >= 128;
            let edge = (x + 1 < w && (alpha[i + 1] >= 128) != fg)
                || (y + 1 < h && (alpha[i + w] >= 128) != fg);
            if edge {
                out[i] = GREEN;
            }
        }
    }
    let (rx, ry, rw, rh) = rect.as_usize();
    for x in rx..rx + rw {
        out[ry * w + x] = RED;
        out[(ry + rh - 1) * w + x] = RED;
    }
    for y in ry..ry + rh {
        out[y * w + rx] = RED;
        out[y * w + rx + rw - 1] = RED;
    }
    if let Some(s) = skeleton {
        for b in &s.bones {
            if let (Some(a), Some(c)) = (s.joint(&b.from), s.joint(&b.to)) {
                let steps = a.distance(c).ceil().max(1.0) as usize;
                for k in 0..=steps {
                    plot(&mut out, w, h, a.lerp(c, k as f32 / steps as f32), 0);
                }
            }
        }
        for j in &s.joints {
            plot(&mut out, w, h, Vec2::from(j.at), 2);
        }
    }
    let data = out
        .iter()
        .flat_map(|c| [to_byte(c[0]), to_byte(c[1]), to_byte(c[2]), 255])
        .collect();
    Pixmap::from_premultiplied(w as u32, h as u32, data).expect("w*h*4 bytes")
}

fn plot(out: &mut [[f32; 3]], w: usize, h: usize, p: Vec2, r: i32) {
    for dy in -r..=r {
        for dx in -r..=r {
            let (x, y) = (p.x.round() as i32 + dx, p.y.round() as i32 + dy);
            if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                out[y as usize * w + x as usize] = MAGENTA;
            }
        }
    }
}
