//! Thin lines and dots for debug overlays: contours, correspondences, warped grids.
//! Not anti-aliased, not fast; it only has to be readable.

use glam::Vec2;

use super::Pixmap;
use super::pixmap::mul_div_255;

/// Composites one straight-RGBA pixel over (x, y) when inside the picture.
fn plot(p: &mut Pixmap, x: i64, y: i64, rgba: [u8; 4]) {
    if x < 0 || y < 0 || x >= p.width() as i64 || y >= p.height() as i64 {
        return;
    }
    let i = (y as usize * p.width() as usize + x as usize) * 4;
    let a = rgba[3] as u32;
    let px = &mut p.data_mut()[i..i + 4];
    for c in 0..4 {
        let src = if c == 3 {
            a as u8
        } else {
            mul_div_255(rgba[c] as u32, a)
        };
        px[c] = src.saturating_add(mul_div_255(px[c] as u32, 255 - a));
    }
}

/// Draws a one-pixel line from `a` to `b` (pixel coordinates) in straight RGBA.
pub fn draw_line(p: &mut Pixmap, a: Vec2, b: Vec2, rgba: [u8; 4]) {
    if !(a.is_finite() && b.is_finite()) {
        return;
    }
    let steps = (b - a).abs().max_element().ceil().clamp(1.0, 16_384.0) as usize;
    for i in 0..=steps {
        let q = a.lerp(b, i as f32 / steps as f32);
        plot(p, q.x.floor() as i64, q.y.floor() as i64, rgba);
    }
}

/// Draws a closed polyline through `points`.
pub fn draw_closed_polyline(p: &mut Pixmap, points: &[Vec2], rgba: [u8; 4]) {
    for (i, &a) in points.iter().enumerate() {
        draw_line(p, a, points[(i + 1) % points.len()], rgba);
    }
}

/// Draws a filled square dot of side `2 r + 1` centred on `c`.
pub fn draw_dot(p: &mut Pixmap, c: Vec2, r: i64, rgba: [u8; 4]) {
    if !c.is_finite() {
        return;
    }
    let (cx, cy) = (c.x.floor() as i64, c.y.floor() as i64);
    for y in cy - r..=cy + r {
        for x in cx - r..=cx + r {
            plot(p, x, y, rgba);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_touches_both_ends_and_stays_inside() {
        let mut p = Pixmap::new(10, 10);
        draw_line(
            &mut p,
            Vec2::new(1.5, 1.5),
            Vec2::new(8.5, 5.5),
            [255, 0, 0, 255],
        );
        assert_eq!(p.pixel(1, 1), [255, 0, 0, 255]);
        assert_eq!(p.pixel(8, 5), [255, 0, 0, 255]);
        draw_line(
            &mut p,
            Vec2::new(-50.0, 3.0),
            Vec2::new(50.0, 3.0),
            [0, 0, 255, 128],
        );
        assert_eq!(p.pixel(0, 3), [0, 0, 128, 128]);
    }
}
